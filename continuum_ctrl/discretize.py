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

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from ._validate import as_int, as_matrix2, as_spd_matrix2, frozen_array
from .errors import ParameterError

__all__ = ["Chain", "ChainOperators"]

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
