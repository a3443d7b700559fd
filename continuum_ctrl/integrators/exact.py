r"""Exact integration for small chains: matrix exponentials with a polynomial input.

On each interval :math:`[t_k, t_k + \Delta]` the input is the degree-p polynomial
interpolating v at the (interior) Chebyshev points,
:math:`v(t_k + \sigma\Delta) = \sum_j c_j \sigma^j`; for that input the step

.. math::

    y_{k+1} = e^{A\Delta} y_k + \sum_{j=0}^{p} j!\,\Gamma_j c_j, \qquad
    \Gamma_j = \int_0^1 e^{A\Delta(1-\sigma)} B\Delta\,\frac{\sigma^j}{j!}\,d\sigma,

is exact, and all :math:`\Gamma_j` come from one exponential of the block matrix
``[[AΔ, GΔ, 0, …], [0, 0, I, …], …]`` (Van Loan's construction). With p ≥ 1 this is exact
for piecewise-linear (sampled) inputs, as ``control.forced_response`` assumes; for a smooth
v the interpolation error is :math:`O(\Delta^{p+1} \|v^{(p+1)}\|)`, and intervals are halved
until the interpolant matches v to ``rtol`` at check points (:meth:`ExactIntegrator.refine`),
so a coarse output grid does not coarsen the input.
"""

from __future__ import annotations

from collections.abc import Callable
from math import factorial
from typing import Any

import numpy as np
import scipy.linalg as la
from numpy.typing import NDArray

from .._validate import as_int
from ..errors import SimulationError
from .base import InputFunction, IntegrationStats, LinearIntegrator

__all__ = ["MAX_HALVINGS", "MAX_SUBINTERVALS", "ExactIntegrator"]

MAX_HALVINGS = 64
"""Most times an output interval is halved to resolve the disturbance (down to 2⁻⁶⁴ of it:
an output interval of 10¹² resolves a disturbance varying on the scale 10⁻⁷)."""

MAX_SUBINTERVALS = 1_000_000
"""Most intervals the refined grid may hold; beyond, the input is refused as unresolved."""

FloatArray = NDArray[np.float64]


class ExactIntegrator(LinearIntegrator):
    """Matrix-exponential stepping (dense): exact for polynomial inputs on each interval.

    Parameters
    ----------
    degree : int
        Degree p of the input interpolant on each interval (default 5).
    """

    name = "exact"

    def __init__(
        self, A: Any, G: FloatArray, *, rtol: float, atol: float, degree: int = 5
    ) -> None:
        super().__init__(A, G, rtol=rtol, atol=atol)
        self.degree = as_int("degree", degree, minimum=0)
        p = self.degree
        # Chebyshev points of the first kind: interior, so a jump at a breakpoint is never
        # sampled from the wrong side
        self.nodes = 0.5 * (1.0 - np.cos(np.pi * (2 * np.arange(p + 1) + 1) / (2 * p + 2)))
        vander = np.vander(self.nodes, p + 1, increasing=True)
        self.vinv = np.linalg.inv(vander)
        self._dense = self.A.toarray()

    def propagators(self, delta: float) -> tuple[FloatArray, FloatArray]:
        """(Φ, Γ) for a step Δ: Φ = e^{AΔ} (n×n), Γ = [0!Γ_0 … p!Γ_p] (n × m(p+1))."""
        n, m = self.G.shape
        p = self.degree
        size = n + m * (p + 1)
        big = np.zeros((size, size))
        big[:n, :n] = self._dense * delta
        big[:n, n : n + m] = self.G * delta
        for j in range(p):
            r = n + j * m
            big[r : r + m, r + m : r + 2 * m] = np.eye(m)
        ex = la.expm(big)
        if not np.isfinite(ex).all():
            norm = float(np.abs(self._dense).sum(axis=1).max())
            raise SimulationError(
                f"exact: the matrix exponential of a step Δ = {delta:.6g} overflows "
                f"(‖A‖Δ = {norm * delta:.3g}); use method='radau' or more output times"
            )
        phi = ex[:n, :n]
        gam = ex[:n, n:].copy()
        for j in range(p + 1):
            gam[:, j * m : (j + 1) * m] *= factorial(j)
        return phi, gam

    def refine(self, grid: FloatArray, inputs: InputFunction) -> FloatArray:
        """Split intervals until the degree-p interpolant of v matches v to ``rtol``.

        On each interval the interpolant is compared with v at 2p + 1 interior check points,
        the left end and points 2⁻⁴ … 2⁻⁴⁰ of the interval away from either end;
        an interval whose largest deviation exceeds ``rtol · max|v|`` is halved, at most
        :data:`MAX_HALVINGS` times. The grid's own points are kept exactly.

        Raises
        ------
        SimulationError
            If v is not resolved within :data:`MAX_HALVINGS` halvings or
            :data:`MAX_SUBINTERVALS` intervals (a stepping that would silently integrate a
            wrong input instead).
        """
        p = self.degree
        # 2p + 1 equispaced interior points, the left end (a jump at a breakpoint starts an
        # interval: v is right-continuous there) and points geometrically close to both
        # ends, so that a feature much shorter than the interval (a fast transient at its
        # start, say) is not missed by the check
        near = 2.0 ** -np.arange(4.0, 41.0, 6.0)
        checks = np.concatenate(
            [[0.0], near, np.arange(1, 2 * p + 2) / (2 * p + 2), 1.0 - near]
        )[None, :]
        vander_c = np.vander(checks.ravel(), p + 1, increasing=True)  # (c, p+1)
        a, b = grid[:-1].copy(), grid[1:].copy()
        done_a: list[FloatArray] = []
        scale = None
        for _ in range(MAX_HALVINGS + 1):
            if a.size == 0:
                break
            d = b - a
            tn = (a[:, None] + d[:, None] * self.nodes[None, :]).ravel()
            tc = (a[:, None] + d[:, None] * checks).ravel()
            m = self.G.shape[1]
            vn = np.asarray(inputs(tn), dtype=float).reshape(a.size, p + 1, m)
            vc = np.asarray(inputs(tc), dtype=float).reshape(a.size, checks.size, m)
            if scale is None:
                scale = max(float(np.abs(vn).max()), 1e-300)
            coef = np.einsum("jl,klm->kjm", self.vinv, vn)
            approx = np.einsum("cj,kjm->kcm", vander_c, coef)
            err = np.abs(approx - vc).max(axis=(1, 2))
            bad = err > self.rtol * scale
            done_a.append(a[~bad])
            a, b = a[bad], b[bad]
            if a.size == 0:
                break
            total = sum(x.size for x in done_a) + 2 * a.size
            mid = 0.5 * (a + b)
            if total > MAX_SUBINTERVALS or not np.all((a < mid) & (mid < b)):
                break  # unresolved: refused below
            a, b = np.concatenate([a, mid]), np.concatenate([mid, b])
        # left over: intervals still failing the check, or never checked after the last halving
        if a.size:
            k = int(np.argmax(b - a))
            raise SimulationError(
                f"exact: the disturbance is not resolved to rtol = {self.rtol:g} by its "
                f"degree-{p} interpolant on [{a[k]:.6g}, {b[k]:.6g}] within "
                f"{MAX_HALVINGS} halvings / {MAX_SUBINTERVALS} intervals; use "
                "method='radau', fewer output times over a shorter span, or a larger rtol"
            )
        return np.union1d(grid, np.concatenate(done_a))

    def _run(
        self,
        y0: FloatArray,
        grid: FloatArray,
        inputs: InputFunction,
        record: Callable[[int, FloatArray], None],
        restart: NDArray[np.bool_],
    ) -> IntegrationStats:
        stats = IntegrationStats(method=self.name)
        record(0, y0)
        if grid.size == 1:
            return stats
        fine = self.refine(grid, inputs)
        output_at = np.full(fine.size, -1, dtype=np.intp)
        output_at[np.searchsorted(fine, grid)] = np.arange(grid.size)
        deltas = np.diff(fine)
        m = self.G.shape[1]
        p = self.degree
        # one evaluation of v at every interpolation node of every interval
        tnodes = (fine[:-1, None] + deltas[:, None] * self.nodes[None, :]).ravel()
        vals = np.asarray(inputs(tnodes), dtype=float).reshape(deltas.size, p + 1, m)
        coeffs = np.einsum("jl,klm->kjm", self.vinv, vals).reshape(deltas.size, (p + 1) * m)
        # group equal step lengths (np.linspace grids differ only by rounding)
        # key: binary exponent and a 33-bit mantissa, i.e. equal to ~1e-10 relative (a key
        # absolute in Δ would lump every step below its unit together)
        mant, expo = np.frexp(deltas)
        keys = expo.astype(np.int64) * (1 << 34) + np.round(mant * (1 << 33)).astype(np.int64)
        cache: dict[int, tuple[FloatArray, FloatArray]] = {}
        y = y0.copy()
        for k, key in enumerate(keys):
            if key not in cache:
                cache[int(key)] = self.propagators(float(deltas[k]))
                stats.n_factorizations += 1
            phi, gam = cache[int(key)]
            y = phi @ y + gam @ coeffs[k]
            stats.n_steps += 1
            if output_at[k + 1] >= 0:
                record(int(output_at[k + 1]), y)
        stats.message = f"exact exponential steps, input degree {p}, rtol {self.rtol:g}"
        stats.extra["substeps"] = int(fine.size - grid.size)
        return stats
