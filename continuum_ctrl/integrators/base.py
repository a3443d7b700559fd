"""Common interface of the time integrators for ẏ = A y + G v(t).

Like ``scipy.integrate.OdeSolver``: the public :meth:`LinearIntegrator.integrate` does the
bookkeeping (grid checks, breakpoints, output buffer) and subclasses implement ``_run``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

__all__ = ["IntegrationStats", "LinearIntegrator"]

FloatArray = NDArray[np.float64]
InputFunction = Callable[[FloatArray], FloatArray]
"""v(t): times of shape (M,) → inputs of shape (M, m)."""


@dataclass
class IntegrationStats:
    """What an integration did: method, step counts, factorisations, a message."""

    method: str
    n_steps: int = 0
    n_rejected: int = 0
    n_factorizations: int = 0
    message: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "method": self.method,
            "n_steps": self.n_steps,
            "n_rejected": self.n_rejected,
            "n_factorizations": self.n_factorizations,
            "message": self.message,
            **self.extra,
        }


class LinearIntegrator:
    """Integrate ẏ = A y + G v(t) and return the states at the requested times.

    Parameters
    ----------
    A : sparse matrix, shape (n, n)
    G : ndarray, shape (n, m)
    rtol, atol : float
        Tolerances (used by adaptive methods; exact methods ignore them).
    """

    name = "base"

    def __init__(self, A: sp.spmatrix, G: FloatArray, *, rtol: float, atol: float) -> None:
        self.A = sp.csr_matrix(A)
        self.G = np.asarray(G, dtype=float)
        self.rtol = float(rtol)
        self.atol = float(atol)

    def integrate(
        self,
        y0: FloatArray,
        time: FloatArray,
        inputs: InputFunction,
        *,
        breakpoints: FloatArray | None = None,
        jumps: FloatArray | None = None,
        record: Callable[[int, FloatArray], None],
    ) -> IntegrationStats:
        """March from ``time[0]`` to ``time[-1]``; call ``record(k, y)`` at each ``time[k]``.

        ``breakpoints`` are times where v is not smooth (steps, sample instants): every
        integrator lands on them exactly. ``jumps`` (a subset) are discontinuities, where a
        stiff transient starts again like at ``time[0]``.
        """
        time = np.asarray(time, dtype=float)
        grid = time
        if breakpoints is not None and breakpoints.size:
            inside = breakpoints[(breakpoints > time[0]) & (breakpoints < time[-1])]
            grid = np.union1d(time, inside)
        # positions of the output times in the internal grid
        out_at = np.searchsorted(grid, time)
        is_output = np.full(grid.size, -1, dtype=np.intp)
        is_output[out_at] = np.arange(time.size)

        def record_grid(j: int, y: FloatArray) -> None:
            k = is_output[j]
            if k >= 0:
                record(int(k), y)

        # intervals that start a stiff transient: the initial time and every breakpoint
        restart = np.zeros(grid.size, dtype=bool)
        restart[0] = True
        if jumps is not None and jumps.size:
            restart[np.isin(grid, jumps)] = True
        return self._run(np.asarray(y0, dtype=float), grid, inputs, record_grid, restart)

    def _run(
        self,
        y0: FloatArray,
        grid: FloatArray,
        inputs: InputFunction,
        record: Callable[[int, FloatArray], None],
        restart: NDArray[np.bool_],
    ) -> IntegrationStats:  # pragma: no cover - abstract
        raise NotImplementedError
