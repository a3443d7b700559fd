r"""The chain discretisation: N agents talking to their nearest neighbours (Remark 2).

Agents sit at :math:`\theta_i = i h`, :math:`h = 1/N`, :math:`i = 1, \dots, N`; agent N
is the leader and :math:`\theta_0 = 0` the anchor. Central differences are exactly the
nearest-neighbour protocol of the paper's Remark 2, scaled by :math:`D/h^2`:

.. math::

    \dot y_i = \frac{D}{h^2}\,(y_{i+1} - 2 y_i + y_{i-1}), \qquad i = 1, \dots, N-1,

with :math:`y_0` the anchor. At the leader a ghost agent :math:`y_{N+1}` enforces
:math:`y_\theta(1) = U + w` to second order, :math:`y_{N+1} = y_{N-1} + 2h(U + w)`:

.. math:: \dot y_N = \frac{D}{h^2}\,(2y_{N-1} - 2y_N) + \frac{2}{h} D\,(U + w).

With the trapezoid weights :math:`W = h\,\mathrm{diag}(1, \dots, 1, \tfrac12)` the matrix
:math:`W L` is symmetric, :math:`y^T W y` is the trapezoid rule for :math:`\int_0^1 |y|^2`,
and :math:`P = D^{-1} \otimes W` (or :math:`\tfrac12 I \otimes W`) are the discrete
Lyapunov functionals.

States are stored axis-major: the 2N-vector is ``[y¹₁ … y¹_N, y²₁ … y²_N]`` so that the
two-axis operator is the Kronecker product :math:`D \otimes L`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Union

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from ._validate import as_int, as_matrix2, as_spd_matrix2, frozen_array
from .errors import ParameterError
from .terms import Boundary, OutputSpec, Profile

if TYPE_CHECKING:
    from .leaders import LawOperators
    from .spectral import SpectralOperators

__all__ = ["Chain", "ChainOperators", "EndsOperators", "Operators", "ParabolicChainOperators"]

FloatArray = NDArray[np.float64]

MAX_AGENTS = 50_000_000
"""Largest chain built: beyond this the sparse operators alone need several GB."""


@dataclass(frozen=True)
class Chain:
    """The N-agent chain on θ ∈ (0, 1] (anchor at θ = 0 excluded, leader at θ = 1).

    Parameters
    ----------
    n_agents : int
        Number of agents N ≥ 2, the leader included and the anchor not.
    """

    n_agents: int

    def __post_init__(self) -> None:
        n = as_int("n_agents", self.n_agents, minimum=2)
        if n > MAX_AGENTS:
            gib = 2 * n * 8 * 12 / 2**30
            raise ParameterError(
                f"`n_agents` = {n} is too large: the chain's operators alone would need about "
                f"{gib:.0f} GiB (limit {MAX_AGENTS} agents)"
            )
        object.__setattr__(self, "n_agents", n)

    @property
    def h(self) -> float:
        """Grid spacing 1/N."""
        return 1.0 / self.n_agents

    @cached_property
    def theta(self) -> FloatArray:
        """Agent indices θ_i = i h, i = 1..N."""
        return frozen_array(np.arange(1, self.n_agents + 1) * self.h)

    @cached_property
    def weights(self) -> FloatArray:
        """Trapezoid weights h·(1, …, 1, ½) (the anchor's weight multiplies y₀ = 0)."""
        w = np.full(self.n_agents, self.h)
        w[-1] = 0.5 * self.h
        return frozen_array(w)

    @cached_property
    def laplacian(self) -> sp.csr_matrix:
        """The scalar operator L (N×N, already divided by h²) with the leader's ghost node."""
        n, h2 = self.n_agents, self.h**2
        lower = np.ones(n - 1)
        lower[-1] = 2.0
        main = -2.0 * np.ones(n)
        upper = np.ones(n - 1)
        return sp.diags([lower, main, upper], [-1, 0, 1], format="csr") / h2

    @cached_property
    def anchor_vector(self) -> FloatArray:
        """Column through which the anchor value y₀ enters agent 1: e₁/h²."""
        e = np.zeros(self.n_agents)
        e[0] = 1.0 / self.h**2
        return frozen_array(e)

    @cached_property
    def leader_vector(self) -> FloatArray:
        """Column through which the leader's boundary flux enters agent N: (2/h) e_N."""
        e = np.zeros(self.n_agents)
        e[-1] = 2.0 / self.h
        return frozen_array(e)


@dataclass(frozen=True, eq=False)
class ChainOperators:
    r"""Two-axis operators of the chain: :math:`\dot y = A y + B (U + w) + E\,y_0`.

    Parameters
    ----------
    chain : Chain
        The grid.
    diffusion : array_like
        D (two numbers or a symmetric positive definite 2×2 matrix).

    Attributes are sparse (``A``, ``C_z``) or thin dense (``B``, ``E``, ``C_leader``)
    matrices in axis-major state order.
    """

    chain: Chain
    diffusion: FloatArray

    def __init__(self, chain: Chain | int, diffusion: ArrayLike) -> None:
        if not isinstance(chain, Chain):
            chain = Chain(chain)
        object.__setattr__(self, "chain", chain)
        object.__setattr__(self, "diffusion", frozen_array(as_spd_matrix2("diffusion", diffusion)))

    @property
    def n_states(self) -> int:
        return 2 * self.chain.n_agents

    @property
    def n_nodes(self) -> int:
        """State nodes per axis: the agents 1..N."""
        return self.chain.n_agents

    @property
    def nodes(self) -> NDArray[np.intp]:
        """Grid indices j of the state nodes θ_j = j h."""
        return np.arange(1, self.chain.n_agents + 1)

    @property
    def theta(self) -> FloatArray:
        """θ of the state nodes."""
        return self.chain.theta

    @property
    def weights(self) -> FloatArray:
        """Trapezoid weights of the state nodes."""
        return self.chain.weights

    @property
    def B_w(self) -> FloatArray:
        """Disturbance column: the paper's w enters with the leader's flux, so B_w = B."""
        return self.B

    def output_matrix(self, output: OutputSpec) -> sp.csr_matrix:
        """C of one output: ``leader_error`` (C_leader) or ``formation_error`` (C_z)."""
        if output.kind == "leader_error":
            return self.C_leader
        if output.kind == "formation_error":
            return self.C_z
        return _integral_matrix(self, output)

    @cached_property
    def A(self) -> sp.csr_matrix:
        """Open-loop operator D ⊗ L (2N × 2N, sparse)."""
        return sp.kron(sp.csr_matrix(self.diffusion), self.chain.laplacian, format="csr")

    @cached_property
    def B(self) -> FloatArray:
        """Leader boundary column D ⊗ (2/h) e_N (2N × 2): takes U + w."""
        return np.asarray(np.kron(self.diffusion, self.chain.leader_vector[:, None]), dtype=float)

    @cached_property
    def E(self) -> FloatArray:
        """Anchor column D ⊗ e₁/h² (2N × 2): takes the anchor's error y₀."""
        return np.asarray(np.kron(self.diffusion, self.chain.anchor_vector[:, None]), dtype=float)

    @cached_property
    def C_leader(self) -> sp.csr_matrix:
        """Picks the leader's error y_N (2 × 2N)."""
        n = self.chain.n_agents
        return sp.csr_matrix((np.ones(2), ([0, 1], [n - 1, 2 * n - 1])), shape=(2, 2 * n))

    @cached_property
    def C_z(self) -> sp.csr_matrix:
        """Weighted formation error z = (I ⊗ W^{1/2}) y, so |z|² = Σ W_i |y_i|² (2N × 2N)."""
        return sp.diags(np.tile(np.sqrt(self.chain.weights), 2), format="csr")

    def closed_loop_A(self, gain: ArrayLike) -> sp.csr_matrix:
        r"""Closed-loop operator :math:`A - B K C_{\mathrm{leader}}` under U = −K y_N (13)."""
        k = as_matrix2("gain", gain)
        n = self.chain.n_agents
        idx = np.array([n - 1, 2 * n - 1])
        bk = (self.B[idx] @ k).ravel()  # (2x2) block at the leader rows/cols
        rows = np.repeat(idx, 2)
        cols = np.tile(idx, 2)
        corr = sp.csr_matrix((bk, (rows, cols)), shape=(2 * n, 2 * n))
        return (self.A - corr).tocsr()

    def split(self, state: ArrayLike) -> FloatArray:
        """Axis-major state(s) (..., 2N) → agent positions (..., N, 2)."""
        s = np.asarray(state)
        n = self.chain.n_agents
        return np.swapaxes(s.reshape((*s.shape[:-1], 2, n)), -1, -2)

    def join(self, agents: ArrayLike) -> FloatArray:
        """Agent values (..., N, 2) → axis-major state(s) (..., 2N)."""
        a = np.asarray(agents, dtype=float)
        return np.swapaxes(a, -1, -2).reshape((*a.shape[:-2], 2 * self.chain.n_agents))


def _integral_matrix(
    ops: ChainOperators | ParabolicChainOperators, output: OutputSpec
) -> sp.csr_matrix:
    r"""C of :math:`\int_0^1 c(\theta)\,y\,d\theta` by the trapezoid rule (2 × 2m)."""
    assert output.weight is not None
    c = output.weight.at_nodes(ops.nodes, ops.chain.n_agents, f"outputs.{output.name}.weight")
    row = sp.csr_matrix((ops.weights * c)[None, :])
    return sp.kron(sp.identity(2), row, format="csr")


@dataclass(frozen=True, eq=False)
class EndsOperators:
    """What the general schemes share: the grid's size, the PDE's coefficients, the two
    ends and the disturbance's place; the node layout (a Dirichlet end is not a state)
    and the axis-major state ↔ node-values maps. :class:`ParabolicChainOperators` and
    :class:`~continuum_ctrl.spectral.SpectralOperators` add the discretisation itself.
    """

    chain: Chain
    diffusion: FloatArray
    advection: FloatArray
    reaction: FloatArray
    anchor: Boundary
    leader: Boundary
    disturbance_location: str
    disturbance_profile: Profile

    def _set_common(
        self,
        chain: Chain | int,
        diffusion: ArrayLike,
        advection: ArrayLike,
        reaction: ArrayLike,
        anchor: Boundary | None,
        leader: Boundary | None,
        disturbance_location: str,
        disturbance_profile: Profile | None,
    ) -> None:
        """Validate and store the shared fields."""
        if not isinstance(chain, Chain):
            chain = Chain(chain)
        anchor = Boundary("dirichlet") if anchor is None else anchor
        leader = Boundary("neumann") if leader is None else leader
        profile = Profile("constant") if disturbance_profile is None else disturbance_profile
        if disturbance_location not in ("leader", "distributed"):
            raise ParameterError(
                "`disturbance_location` must be 'leader' or 'distributed', "
                f"got {disturbance_location!r}"
            )
        if disturbance_location == "leader" and leader.dirichlet:
            raise ParameterError(
                "`disturbance_location` = 'leader' is a flux disturbance (Neumann/Robin leader "
                "only), but the leader end is Dirichlet"
            )
        object.__setattr__(self, "chain", chain)
        object.__setattr__(self, "diffusion", frozen_array(as_spd_matrix2("diffusion", diffusion)))
        object.__setattr__(self, "advection", frozen_array(as_matrix2("advection", advection)))
        object.__setattr__(self, "reaction", frozen_array(as_matrix2("reaction", reaction)))
        object.__setattr__(self, "anchor", anchor)
        object.__setattr__(self, "leader", leader)
        object.__setattr__(self, "disturbance_location", disturbance_location)
        object.__setattr__(self, "disturbance_profile", profile)

    @cached_property
    def nodes(self) -> NDArray[np.intp]:
        """Grid indices j of the state nodes (Dirichlet ends excluded)."""
        n = self.chain.n_agents
        first = 1 if self.anchor.dirichlet else 0
        last = n - 1 if self.leader.dirichlet else n
        return np.arange(first, last + 1)

    @property
    def n_nodes(self) -> int:
        return int(self.nodes.size)

    @property
    def n_states(self) -> int:
        return 2 * self.n_nodes

    @property
    def weights(self) -> FloatArray:
        """Quadrature weights of the state nodes (each scheme defines its own)."""
        raise NotImplementedError

    @cached_property
    def C_leader(self) -> sp.csr_matrix:
        """Picks the leader's error y_N (2 × 2m); refused for a Dirichlet leader."""
        if self.leader.dirichlet:
            raise ParameterError(
                "output 'leader_error' is the leader's position, which a Dirichlet leader "
                "prescribes (y(1) = u): it is not a state; measure 'formation_error' or "
                "'integral' instead"
            )
        m = self.n_nodes
        return sp.csr_matrix((np.ones(2), ([0, 1], [m - 1, 2 * m - 1])), shape=(2, 2 * m))

    @cached_property
    def C_z(self) -> sp.csr_matrix:
        """z = (I ⊗ W^{1/2}) y with the scheme's quadrature weights W (trapezoid on the
        chain, LGL for the spectral scheme): |z|² is the quadrature of ∫|y|² (2m × 2m)."""
        return sp.diags(np.tile(np.sqrt(self.weights), 2), format="csr")

    def split(self, state: ArrayLike) -> FloatArray:
        """Axis-major state(s) (..., 2m) → node values (..., m, 2)."""
        s = np.asarray(state)
        m = self.n_nodes
        return np.swapaxes(s.reshape((*s.shape[:-1], 2, m)), -1, -2)

    def join(self, agents: ArrayLike) -> FloatArray:
        """Node values (..., m, 2) → axis-major state(s) (..., 2m)."""
        a = np.asarray(agents, dtype=float)
        return np.swapaxes(a, -1, -2).reshape((*a.shape[:-2], 2 * self.n_nodes))


@dataclass(frozen=True, eq=False)
class ParabolicChainOperators(EndsOperators):
    r"""Chain operators of the general parabolic class (issue 6), second order at every end.

    The PDE in error coordinates is

    .. math::

        y_t = D y_{\theta\theta} + B y_\theta + \Lambda y + b(\theta)\,w_d(t),

    with the ends of :mod:`continuum_ctrl.terms`. Grid points :math:`\theta_j = jh`,
    :math:`h = 1/N`, :math:`j = 0..N`; a Dirichlet end is not a state (its value enters
    through a column), a Neumann/Robin end is, with a ghost node that enforces the flux
    condition to second order. Interior rows are central differences,

    .. math::

        \dot y_j = \frac{D}{h^2}(y_{j+1} - 2y_j + y_{j-1})
                   + \frac{B}{2h}(y_{j+1} - y_{j-1}) + \Lambda y_j .

    At the leader (Neumann/Robin) the ghost value :math:`y_{N+1} = y_{N-1} + 2h g`,
    :math:`g = -R_1 y_N + u + w`, gives

    .. math::

        \dot y_N = \frac{D}{h^2}(2y_{N-1} - 2y_N) + \Lambda y_N
                   + \left(\tfrac{2}{h} D + B\right) g ,

    and at a free or Robin anchor :math:`y_{-1} = y_1 - 2h R_0 y_0` gives
    :math:`\dot y_0 = \tfrac{D}{h^2}(2y_1 - 2y_0) + \Lambda y_0 + (-\tfrac2h D + B) R_0 y_0`.
    A Dirichlet leader value :math:`y_N = u` enters row N−1 through
    :math:`(D/h^2 + B/(2h))\,u`; a Dirichlet anchor value through
    :math:`E = D/h^2 - B/(2h)` in row 1. With B = Λ = 0, a Dirichlet anchor and a Neumann
    leader these are exactly :class:`ChainOperators` (checked in the tests).

    Trapezoid weights are h inside and h/2 at a Neumann/Robin end, so ``W L`` is symmetric
    as in the paper's chain.

    Parameters
    ----------
    chain : Chain or int
    diffusion, advection, reaction : array_like
        D (symmetric positive definite), B and Λ (2×2, two numbers = diagonal).
    anchor, leader : Boundary
    disturbance_location : {"leader", "distributed"}
    disturbance_profile : Profile
        b(θ) for a distributed disturbance.
    """

    def __init__(
        self,
        chain: Chain | int,
        diffusion: ArrayLike,
        *,
        advection: ArrayLike = (0.0, 0.0),
        reaction: ArrayLike = (0.0, 0.0),
        anchor: Boundary | None = None,
        leader: Boundary | None = None,
        disturbance_location: str = "leader",
        disturbance_profile: Profile | None = None,
    ) -> None:
        self._set_common(
            chain,
            diffusion,
            advection,
            reaction,
            anchor,
            leader,
            disturbance_location,
            disturbance_profile,
        )
        if disturbance_location == "distributed":
            self.disturbance_profile.check_grid(self.chain.n_agents, "disturbance.profile")

    # -- grid ------------------------------------------------------------------------
    @cached_property
    def theta(self) -> FloatArray:
        return frozen_array(self.nodes * self.chain.h)

    @cached_property
    def weights(self) -> FloatArray:
        """Trapezoid weights: h inside, h/2 at a Neumann/Robin end node."""
        w = np.full(self.n_nodes, self.chain.h)
        if not self.anchor.dirichlet:
            w[0] = 0.5 * self.chain.h
        if not self.leader.dirichlet:
            w[-1] = 0.5 * self.chain.h
        return frozen_array(w)

    def _unit(self, index: int) -> FloatArray:
        e = np.zeros(self.n_nodes)
        e[index] = 1.0
        return e

    # -- scalar stencils -------------------------------------------------------------
    @cached_property
    def _second(self) -> sp.csr_matrix:
        """Scalar second difference L (divided by h²) with the ghost nodes eliminated."""
        m, h2 = self.n_nodes, self.chain.h**2
        lower, upper = np.ones(m - 1), np.ones(m - 1)
        if not self.leader.dirichlet:
            lower[-1] = 2.0
        if not self.anchor.dirichlet:
            upper[0] = 2.0
        return sp.diags([lower, -2.0 * np.ones(m), upper], [-1, 0, 1], format="csr") / h2

    @cached_property
    def _first(self) -> sp.csr_matrix:
        """Scalar central first difference G (divided by 2h); ghost-node rows carry none."""
        m, h = self.n_nodes, self.chain.h
        lower, upper = -np.ones(m - 1), np.ones(m - 1)
        if not self.leader.dirichlet:
            lower[-1] = 0.0
        if not self.anchor.dirichlet:
            upper[0] = 0.0
        return sp.diags([lower, upper], [-1, 1], format="csr") / (2.0 * h)

    def _corner(self, block: FloatArray, index: int) -> sp.csr_matrix:
        e = sp.csr_matrix(([1.0], ([index], [index])), shape=(self.n_nodes, self.n_nodes))
        return sp.kron(sp.csr_matrix(block), e, format="csr")

    @cached_property
    def _flux_gain(self) -> FloatArray:
        """(2/h) D + B: how the leader's flux g = y_θ(1) enters row N."""
        return (2.0 / self.chain.h) * self.diffusion + self.advection

    # -- operators -------------------------------------------------------------------
    @cached_property
    def A(self) -> sp.csr_matrix:
        """Open loop: D ⊗ L + B ⊗ G + Λ ⊗ I with the Robin terms of both ends."""
        d, b, lam = self.diffusion, self.advection, self.reaction
        a = sp.kron(sp.csr_matrix(d), self._second, format="csr")
        if np.any(b):
            a = a + sp.kron(sp.csr_matrix(b), self._first, format="csr")
        if np.any(lam):
            a = a + sp.kron(sp.csr_matrix(lam), sp.identity(self.n_nodes), format="csr")
        if self.leader.kind == "robin":
            a = a - self._corner(self._flux_gain @ self.leader.robin, self.n_nodes - 1)
        if self.anchor.kind == "robin":
            gain0 = -(2.0 / self.chain.h) * d + b
            a = a + self._corner(gain0 @ self.anchor.robin, 0)
        return a.tocsr()

    @cached_property
    def B(self) -> FloatArray:
        """Leader control column (2m × 2): the flux u (Neumann/Robin) or the position u."""
        if self.leader.dirichlet:
            col = (self.diffusion / self.chain.h**2) + self.advection / (2.0 * self.chain.h)
        else:
            col = self._flux_gain
        return np.asarray(np.kron(col, self._unit(self.n_nodes - 1)[:, None]), dtype=float)

    @cached_property
    def B_w(self) -> FloatArray:
        """Disturbance column (2m × 2): with the leader's flux, or b(θ_j) at every node."""
        if self.disturbance_location == "leader":
            return self.B
        n = self.chain.n_agents
        b = self.disturbance_profile.at_nodes(self.nodes, n, "disturbance.profile")
        return np.asarray(np.kron(np.eye(2), b[:, None]), dtype=float)

    @cached_property
    def E(self) -> FloatArray:
        """Dirichlet anchor column (D/h² − B/(2h)) ⊗ e₁; zero for a free/Robin anchor."""
        if not self.anchor.dirichlet:
            return np.zeros((self.n_states, 2))
        e1 = self._unit(0)[:, None]
        col = np.kron(self.diffusion, e1 / self.chain.h**2)  # as ChainOperators.E, bit for bit
        if np.any(self.advection):
            col = col - np.kron(self.advection, e1 / (2.0 * self.chain.h))
        return np.asarray(col, dtype=float)

    @cached_property
    def B_anchor(self) -> FloatArray:
        r"""Flux input of a free/Robin anchor (2m × 2): :math:`y_\theta(0) = R_0 y(0) + u_0`
        enters row 0 through :math:`(-\tfrac2h D + B) u_0` (the ghost node
        :math:`y_{-1} = y_1 - 2h\,y_\theta(0)`); zero for a Dirichlet anchor."""
        if self.anchor.dirichlet:
            return np.zeros((self.n_states, 2))
        col = -(2.0 / self.chain.h) * self.diffusion + self.advection
        return np.asarray(np.kron(col, self._unit(0)[:, None]), dtype=float)

    def output_matrix(self, output: OutputSpec) -> sp.csr_matrix:
        """C of one output (``leader_error``, ``formation_error`` or ``integral``)."""
        if output.kind == "leader_error":
            return self.C_leader
        if output.kind == "formation_error":
            return self.C_z
        return _integral_matrix(self, output)

    def closed_loop_A(self, gain: ArrayLike) -> sp.csr_matrix:
        r"""Closed loop under u = −K y_N; a Dirichlet leader's law is u = 0 (A unchanged)."""
        k = as_matrix2("gain", gain)
        if self.leader.dirichlet:
            return self.A
        return (self.A - self._corner(self._flux_gain @ k, self.n_nodes - 1)).tocsr()



Operators = Union[ChainOperators, ParabolicChainOperators, "SpectralOperators", "LawOperators"]
"""Any operator class: each exposes B_w, E, C_leader, C_z, weights, nodes, theta and
closed_loop_A; the open-loop A, B are the chain's (``LawOperators.base`` for a leader law)."""
