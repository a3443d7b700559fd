r"""The spectral scheme: Legendre–Gauss–Lobatto collocation with SBP–SAT boundary terms.

A second discretisation for continuum-level numbers with few states (DESIGN.md §3). The
N + 1 Legendre–Gauss–Lobatto (LGL) points :math:`\theta_0 = 0 < \dots < \theta_N = 1`
carry the quadrature weights :math:`W` (exact to degree 2N − 1) and the collocation
derivative :math:`D_1`. Because the quadrature is exact for :math:`y\,D_1 y`, they satisfy
the summation-by-parts identity

.. math:: W D_1 + D_1^T W = e_N e_N^T - e_0 e_0^T,

the discrete :math:`\int y z' + \int y' z = [yz]_0^1`. Flux conditions are imposed weakly
(simultaneous approximation terms), so the end values stay states and the inputs enter
through columns, as on the chain (no feed-through):

.. math::

    \dot y = D D_1^2 y + B D_1 y + \Lambda y
             + D W^{-1} e_N (g_1 - e_N^T D_1 y) - D W^{-1} e_0 (g_0 - e_0^T D_1 y),

with :math:`g_1 = -R_1 y_N + u + w` at a Neumann/Robin leader and :math:`g_0 = R_0 y_0` at a
free/Robin anchor. With SBP, :math:`W(D_1^2 + \text{SAT}) = -D_1^T W D_1` (plus the Robin
terms), symmetric like the chain's W L: the discrete energy identity of the PDE. Dirichlet
ends are imposed strongly (the node is not a state; its value enters through a column).

Why Legendre and not Chebyshev points: Clenshaw–Curtis weights are exact only to degree N,
so Chebyshev collocation has no exact SBP identity and no symmetric W L; LGL has both, and
the same spectral accuracy.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp
from numpy.polynomial import legendre as leg
from numpy.typing import ArrayLike, NDArray

from ._validate import as_int, as_matrix2, frozen_array
from .discretize import Chain, EndsOperators
from .errors import ParameterError
from .terms import Boundary, OutputSpec, Profile

__all__ = ["MAX_DEGREE", "SpectralOperators", "lgl_nodes"]

FloatArray = NDArray[np.float64]

MAX_DEGREE = 200
"""Largest polynomial degree N (dense operators; the point is few states)."""


def lgl_nodes(degree: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    r"""LGL nodes on [0, 1], quadrature weights and the differentiation matrix (degree N).

    Nodes: ±1 and the roots of :math:`P_N'`, mapped by θ = (x + 1)/2. Weights
    :math:`w_j = 1/(N(N+1) P_N(x_j)^2)` (half of those on [−1, 1]). Differentiation:
    :math:`D_{ij} = 2 P_N(x_i)/(P_N(x_j)(x_i - x_j))` off the diagonal, the diagonal by
    the negative row sum (exact derivative of constants).
    """
    n = as_int("degree", degree, minimum=2)
    interior = np.sort(leg.Legendre.basis(n).deriv().roots().real)
    x = np.concatenate([[-1.0], interior, [1.0]])
    pn = leg.legval(x, np.eye(n + 1)[n])
    w = 1.0 / (n * (n + 1) * pn**2)
    diff = x[:, None] - x[None, :]
    np.fill_diagonal(diff, 1.0)
    d1 = 2.0 * (pn[:, None] / pn[None, :]) / diff
    np.fill_diagonal(d1, 0.0)
    np.fill_diagonal(d1, -d1.sum(axis=1))
    return 0.5 * (x + 1.0), w, d1


@dataclass(frozen=True, eq=False)
class SpectralOperators(EndsOperators):
    r"""Operators of the spectral scheme with the interface of the chain's operators.

    ``chain.n_agents`` is the polynomial degree N (N + 1 LGL points); see the module
    docstring for the scheme. Parameters as for
    :class:`~continuum_ctrl.discretize.ParabolicChainOperators`.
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
        if not isinstance(chain, Chain):
            chain = Chain(chain)
        if chain.n_agents > MAX_DEGREE:
            raise ParameterError(
                f"`n_agents` = {chain.n_agents} is the polynomial degree of the spectral "
                f"scheme; use at most {MAX_DEGREE} (it converges spectrally: 10–30 suffice)"
            )
        if disturbance_location == "distributed" and (
            disturbance_profile is not None and disturbance_profile.kind == "samples"
        ):
            raise ParameterError(
                "`disturbance.profile` samples sit on the chain's grid θ_j = j/N; the spectral "
                "scheme needs 'constant', 'theta' or a number"
            )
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

    # -- grid ------------------------------------------------------------------------
    @cached_property
    def _lgl(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        return lgl_nodes(self.chain.n_agents)

    @cached_property
    def theta(self) -> FloatArray:
        return frozen_array(self._lgl[0][self.nodes])

    @cached_property
    def weights(self) -> FloatArray:
        """LGL quadrature weights of the state nodes."""
        return frozen_array(self._lgl[1][self.nodes])

    # -- scalar operators on all N + 1 points ------------------------------------------
    @cached_property
    def _second_full(self) -> FloatArray:
        """D₁² plus the SAT terms of the flux ends (scalar, (N+1) × (N+1))."""
        _, w, d1 = self._lgl
        n = self.chain.n_agents
        lap = d1 @ d1
        if not self.leader.dirichlet:
            lap[n, :] -= d1[n, :] / w[n]
        if not self.anchor.dirichlet:
            lap[0, :] += d1[0, :] / w[0]
        return lap

    def _keep(self, m: FloatArray) -> FloatArray:
        return m[np.ix_(self.nodes, self.nodes)]

    def _corner(self, block: FloatArray, j: int) -> sp.csr_matrix:
        """kron(block, e_j e_jᵀ / w_j) restricted to the state nodes."""
        k = int(np.nonzero(self.nodes == j)[0][0])
        e = sp.csr_matrix(([1.0 / self._lgl[1][j]], ([k], [k])), shape=(self.n_nodes,) * 2)
        return sp.kron(sp.csr_matrix(block), e, format="csr")

    @cached_property
    def A(self) -> sp.csr_matrix:
        """Open loop: D ⊗ (D₁² + SAT) + B ⊗ D₁ + Λ ⊗ I with the Robin terms (2m × 2m)."""
        d1 = self._lgl[2]
        a = sp.kron(sp.csr_matrix(self.diffusion), sp.csr_matrix(self._keep(self._second_full)))
        if np.any(self.advection):
            a = a + sp.kron(sp.csr_matrix(self.advection), sp.csr_matrix(self._keep(d1)))
        if np.any(self.reaction):
            a = a + sp.kron(sp.csr_matrix(self.reaction), sp.identity(self.n_nodes))
        n = self.chain.n_agents
        if self.leader.kind == "robin":
            a = a - self._corner(self.diffusion @ self.leader.robin, n)
        if self.anchor.kind == "robin":
            a = a - self._corner(self.diffusion @ self.anchor.robin, 0)
        return sp.csr_matrix(a)

    def _column(self, j: int) -> FloatArray:
        """How a Dirichlet value at point j enters the state rows (2m × 2)."""
        d1 = self._lgl[2]
        col_l = self._second_full[self.nodes, j][:, None]
        out = np.kron(self.diffusion, col_l)
        if np.any(self.advection):
            out = out + np.kron(self.advection, d1[self.nodes, j][:, None])
        return np.asarray(out, dtype=float)

    @cached_property
    def B(self) -> FloatArray:
        """Leader control column: the flux u through the SAT, or the Dirichlet position u."""
        n = self.chain.n_agents
        if self.leader.dirichlet:
            return self._column(n)
        e = np.zeros((self.n_nodes, 1))
        e[-1, 0] = 1.0 / self._lgl[1][n]
        return np.asarray(np.kron(self.diffusion, e), dtype=float)

    @cached_property
    def B_w(self) -> FloatArray:
        if self.disturbance_location == "leader":
            return self.B
        p0, p1 = self.disturbance_profile.polynomial  # type: ignore[misc]
        b = p0 + p1 * np.asarray(self.theta)
        return np.asarray(np.kron(np.eye(2), b[:, None]), dtype=float)

    @cached_property
    def E(self) -> FloatArray:
        """Dirichlet anchor column; zero for a free/Robin anchor."""
        if not self.anchor.dirichlet:
            return np.zeros((self.n_states, 2))
        return self._column(0)

    def output_matrix(self, output: OutputSpec) -> sp.csr_matrix:
        if output.kind == "leader_error":
            return self.C_leader
        if output.kind == "formation_error":
            return self.C_z
        assert output.weight is not None
        poly = output.weight.polynomial
        if poly is None:
            raise ParameterError(
                f"`outputs.{output.name}.weight` samples sit on the chain's grid; the spectral "
                "scheme needs 'constant', 'theta' or a number"
            )
        c = poly[0] + poly[1] * np.asarray(self.theta)
        row = sp.csr_matrix((self.weights * c)[None, :])
        return sp.kron(sp.identity(2), row, format="csr")

    def closed_loop_A(self, gain: ArrayLike) -> sp.csr_matrix:
        """Closed loop under u = −K y_N (a Dirichlet leader: u = 0)."""
        k = as_matrix2("gain", gain)
        if self.leader.dirichlet:
            return self.A
        return sp.csr_matrix(self.A - self._corner(self.diffusion @ k, self.chain.n_agents))

