r"""Radau IIA (order 5) for ẏ = A y + G v(t) with banded LU: L-stable, O(N) per step.

Radau IIA is L-stable and stiffly accurate: the stability function vanishes at
:math:`-\infty`, so rough initial data (x₀ ~ N(0, 1) per agent) is damped the way the heat
equation damps it, instead of ringing as with Crank–Nicolson (whose stability function
tends to −1). It is also algebraically stable, so a chain that is dissipative in a weighted
norm stays dissipative in that norm numerically.

Because the problem is linear with an exact Jacobian, the collocation system is solved
exactly with one real and one complex shifted solve (the transformation of Hairer &
Wanner, as in ``scipy.integrate.Radau``, whose constants are used here). The local error
estimate and the step-size controller follow the same source.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from .._linalg import ShiftedSolverFactory
from .._validate import as_int, as_positive_float
from ..errors import SimulationError
from .base import InputFunction, IntegrationStats, LinearIntegrator

__all__ = ["RadauIntegrator"]

FloatArray = NDArray[np.float64]

S6 = 6**0.5
C = np.array([(4 - S6) / 10, (4 + S6) / 10, 1.0])
E = np.array([-13 - 7 * S6, -13 + 7 * S6, -1]) / 3
MU_REAL = 3 + 3 ** (2 / 3) - 3 ** (1 / 3)
MU_COMPLEX = 3 + 0.5 * (3 ** (1 / 3) - 3 ** (2 / 3)) - 0.5j * (3 ** (5 / 6) + 3 ** (7 / 6))
T = np.array(
    [
        [0.09443876248897524, -0.14125529502095421, 0.03002919410514742],
        [0.25021312296533332, 0.20412935229379994, -0.38294211275726192],
        [1, 1, 0],
    ]
)
TI = np.array(
    [
        [4.17871859155190428, 0.32768282076106237, 0.52337644549944951],
        [-4.17871859155190428, -0.32768282076106237, 0.47662355450055044],
        [0.50287263494578682, -2.57192694985560522, 0.59603920482822492],
    ]
)
TI_REAL = TI[0]
TI_COMPLEX = TI[1] + 1j * TI[2]
TI_REAL_SUM = float(TI_REAL.sum())
TI_COMPLEX_SUM = complex(TI_COMPLEX.sum())
ET = E @ T  # E·Z = ET · W
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
SAFETY = 0.9


TRANSIENT_BOUNDS = {8: 4.5e-7, 12: 6.0e-8, 16: 1.5e-8, 24: 2.0e-9, 32: 4.7e-10, 48: 6.2e-11}
"""max over z ≤ 0 of |R(z)^M − e^{Mz}| for Radau IIA's R (checked in the tests)."""


def _transient_steps_for(rtol: float) -> int:
    for m, bound in TRANSIENT_BOUNDS.items():
        if bound <= rtol / 4:
            return m
    return max(TRANSIENT_BOUNDS)


def _rms(x: FloatArray) -> float:
    """Root mean square of a real vector (one BLAS dot, no temporaries)."""
    return float(np.sqrt(np.dot(x, x) / x.size))


class RadauIntegrator(LinearIntegrator):
    """Adaptive Radau IIA(5) with cached banded factorisations of (μ/h) I − A.

    Parameters
    ----------
    max_steps : int
        Give up (SimulationError) after this many steps.
    first_step : float, optional
        Initial step of the adaptive phase; default from the first interval.
    transient_steps : int, optional
        Equal steps M taken, without error control, across the first interval and every
        interval that starts at a breakpoint of the input (default 16). Rough data decays
        there through a stiff transient that per-step error control would resolve with
        hundreds of tiny steps. It needs none: for every mode z = λh ≤ 0 the M-step
        propagator R(z)^M of Radau IIA differs from e^{Mz} by at most 1.5e-8 for M = 16
        (2e-9 for M = 24), whatever the stiffness, because R is L-stable and the bound is
        scale-invariant. Default: the smallest M of :data:`TRANSIENT_BOUNDS` whose bound is
        below rtol / 4.
    """

    name = "radau"

    def __init__(
        self,
        A: Any,
        G: FloatArray,
        *,
        rtol: float,
        atol: float,
        max_steps: int = 100_000,
        first_step: float | None = None,
        transient_steps: int | None = None,
    ) -> None:
        super().__init__(A, G, rtol=rtol, atol=atol)
        self.max_steps = as_int("max_steps", max_steps, minimum=1)
        self.first_step = (
            None if first_step is None else as_positive_float("first_step", first_step)
        )
        if transient_steps is None:
            transient_steps = _transient_steps_for(rtol)
        self.transient_steps = as_int("transient_steps", transient_steps, minimum=1)
        self._factory = ShiftedSolverFactory(self.A)
        # work in the factory's (narrow-band) order; un-permute only when recording
        perm = self._factory.perm
        self._perm = perm
        self._inv = np.empty_like(perm)
        self._inv[perm] = np.arange(perm.size)
        self.A = self._factory.matrix
        g = sp.csr_matrix(self.G[perm])
        # only the boundary rows of G are non-zero: add G·v there instead of a full matvec
        self._g_rows = np.unique(g.nonzero()[0]).astype(np.intp)
        self._g_block = np.asarray(g[self._g_rows].toarray())
        self.G = g
        self._lu: dict[float, tuple[Callable, Callable]] = {}

    def _solvers(self, h: float, stats: IntegrationStats) -> tuple[Callable, Callable]:
        if h not in self._lu:
            if len(self._lu) >= 2:  # each entry holds a real and a complex factorisation
                self._lu.pop(next(iter(self._lu)))
            self._lu[h] = (
                # every right-hand side below is a temporary: solve in place
                self._factory.factor(MU_REAL / h, overwrite_b=True),
                self._factory.factor(complex(MU_COMPLEX / h), overwrite_b=True),
            )
            stats.n_factorizations += 1
        return self._lu[h]

    def _stage_solve(
        self,
        t: float,
        y: FloatArray,
        h: float,
        inputs: InputFunction,
        stats: IntegrationStats,
        ay: FloatArray | None = None,
        *,
        estimate: bool = True,
    ) -> tuple[FloatArray, FloatArray | None, Callable]:
        """One Radau step of size h: return (y_new, (E·Z)/h for the error estimate, solver).

        The stage right-hand sides share A·y (F_i = A y + G v(t_i)), so only the
        combinations the transformed system needs are formed: Σ_i TI[r, i] F_i. ``ay`` is
        A·y when the caller has it already; ``estimate=False`` skips (E·Z)/h (returns
        None). Vector arithmetic is done in place (at N = 10⁶ every temporary is a fresh
        16–32 MB allocation), in the same order of operations as the plain expressions, so
        the results are the same.
        """
        solve_real, solve_complex = self._solvers(h, stats)
        ts = t + h * C
        ts[-1] = np.nextafter(t + h, t)  # left limit: inputs may jump at a breakpoint
        v = np.asarray(inputs(ts), dtype=float)  # (3, m)
        if ay is None:
            ay = np.asarray(self.A @ y)
        rows, block = self._g_rows, self._g_block
        # linear problem, exact Jacobian: one Newton step solves the collocation system
        rhs_real = TI_REAL_SUM * ay
        rhs_real[rows] += block @ (TI_REAL @ v)
        w_real = solve_real(rhs_real)
        rhs_complex = TI_COMPLEX_SUM * ay
        rhs_complex[rows] += block @ (TI_COMPLEX @ v)
        w_complex = solve_complex(rhs_complex)
        wc_real, wc_imag = w_complex.real, w_complex.imag
        # Z = T W; y_new = y + Z[2] and E·Z need only these combinations of W
        y_new = np.multiply(w_real, T[2, 0])
        np.add(y, y_new, out=y_new)
        tmp = np.multiply(wc_real, T[2, 1])
        y_new += tmp
        if not estimate:
            return y_new, None, solve_real
        ze = np.multiply(w_real, ET[0])
        np.multiply(wc_real, ET[1], out=tmp)
        ze += tmp
        np.multiply(wc_imag, ET[2], out=tmp)
        ze += tmp
        ze /= h
        return y_new, ze, solve_real

    def _rhs_parts(
        self, t: float, y: FloatArray, inputs: InputFunction
    ) -> tuple[FloatArray, FloatArray]:
        """(A·y, A·y + G·v(t)): the right-hand side and the A·y it shares with the stages."""
        ay = np.asarray(self.A @ y)
        f = ay.copy()
        f[self._g_rows] += self._g_block @ np.asarray(inputs(np.array([t])), dtype=float)[0]
        return ay, f

    def _rhs(self, t: float, y: FloatArray, inputs: InputFunction) -> FloatArray:
        return self._rhs_parts(t, y, inputs)[1]

    def _run(
        self,
        y0: FloatArray,
        grid: FloatArray,
        inputs: InputFunction,
        record: Callable[[int, FloatArray], None],
        restart: NDArray[np.bool_],
    ) -> IntegrationStats:
        stats = IntegrationStats(method=self.name)
        rtol, atol = self.rtol, self.atol
        identity = bool(np.array_equal(self._perm, np.arange(self._perm.size)))
        inv = None if identity else self._inv  # no gather per recorded sample if unpermuted
        t, y = float(grid[0]), (y0.copy() if identity else y0[self._perm])
        record(0, y0)
        h_ctrl = float(self.first_step) if self.first_step is not None else 0.0
        h_old: float | None = None
        err_old: float | None = None
        for j in range(1, grid.size):
            t_end = float(grid[j])
            if restart[j - 1]:
                # stiff transient: M equal steps, accurate for every mode (see class doc)
                m = self.transient_steps
                h = (t_end - t) / m
                for i in range(m):
                    self._check_budget(stats, t)
                    y, _, _ = self._stage_solve(t, y, h, inputs, stats, estimate=False)
                    t = t_end if i == m - 1 else t + h
                    stats.n_steps += 1
                    stats.extra["transient_steps"] = stats.extra.get("transient_steps", 0) + 1
                if self.first_step is None or h_ctrl == 0.0:
                    h_ctrl = h
                h_old = err_old = None
                record(j, y if inv is None else y[inv])
                continue
            ay, f = self._rhs_parts(t, y, inputs)
            while t < t_end:
                remaining = t_end - t
                # equal sub-steps to the next grid time: few distinct step sizes, so cached
                # factorisations are reused (one per step size on a uniform output grid)
                n_sub = max(1, int(np.ceil(remaining / h_ctrl * (1 - 1e-9))))
                h = remaining / n_sub
                self._check_budget(stats, t)
                if t + h == t:
                    raise SimulationError(f"radau: step size underflow at t={t:.6g}")
                y_new, ze_or_none, solve_real = self._stage_solve(t, y, h, inputs, stats, ay)
                assert ze_or_none is not None
                ZE = ze_or_none
                err = solve_real(f + ZE)
                scale = np.abs(y)  # atol + max(|y|, |y_new|)·rtol, in place
                np.maximum(scale, np.abs(y_new), out=scale)
                scale *= rtol
                scale += atol
                err_norm = _rms(err / scale)
                if not np.isfinite(err_norm):
                    raise SimulationError(f"radau: non-finite state at t={t:.6g}")
                if err_norm > 1.0 and stats.n_rejected > 0:
                    err = solve_real(self._rhs(t, y + err, inputs) + ZE)
                    err_norm = _rms(err / scale)
                if err_norm > 1.0:
                    factor = self._predict(h, h_old, err_norm, err_old)
                    h_ctrl = h * max(MIN_FACTOR, SAFETY * factor)
                    stats.n_rejected += 1
                    continue
                stats.n_steps += 1
                y = y_new
                t = t_end if n_sub == 1 else t + h
                ay, f = self._rhs_parts(t, y, inputs)
                factor = min(MAX_FACTOR, SAFETY * self._predict(h, h_old, err_norm, err_old))
                h_old, err_old = h, err_norm
                if not 1.0 <= factor < 1.2:  # hysteresis keeps the factorisation
                    h_ctrl = h * factor
            record(j, y if inv is None else y[inv])
        stats.message = f"radau IIA(5), rtol={rtol:g}, atol={atol:g}"
        stats.extra["bandwidth"] = [self._factory.kl, self._factory.ku]
        stats.extra["linear_solver"] = self._factory.kind
        return stats

    def _check_budget(self, stats: IntegrationStats, t: float) -> None:
        if stats.n_steps + stats.n_rejected >= self.max_steps:
            raise SimulationError(
                f"radau: {self.max_steps} steps reached at t={t:.6g}; raise `max_steps` "
                "or loosen `rtol`/`atol`"
            )

    @staticmethod
    def _predict(h: float, h_old: float | None, err: float, err_old: float | None) -> float:
        """Gustafsson's predictive controller, as in scipy.integrate.Radau."""
        if err == 0:
            return MAX_FACTOR
        if err_old is None or h_old is None:
            multiplier = 1.0
        else:
            multiplier = h / h_old * (err_old / err) ** 0.25
        return min(1.0, multiplier) * err**-0.25
