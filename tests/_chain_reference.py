r"""Package-independent references for the chain and its continuum limit (numpy/scipy only).

Nothing here imports ``continuum_ctrl``: these are the analytic formulas the tests compare
the package against.

The scalar chain (one axis, diagonal D and K) is :math:`\dot y = d\,M y` with

.. math::

    (M y)_i = \frac{y_{i+1} - 2y_i + y_{i-1}}{h^2} \ (i < N), \qquad
    (M y)_N = \frac{2y_{N-1} - 2y_N}{h^2} - \frac{2k}{h} y_N, \qquad y_0 = 0,

(the ghost node :math:`y_{N+1} = y_{N-1} + 2h(-k y_N)` folded into row N).

Discrete dispersion relation. Try :math:`y_i = \sin(i\varphi)` (it satisfies
:math:`y_0 = 0`). Interior rows:
:math:`\sin((i+1)\varphi) + \sin((i-1)\varphi) = 2\cos\varphi\,\sin(i\varphi)`, so
:math:`M y = \lambda y` row-wise with
:math:`\lambda = (2\cos\varphi - 2)/h^2 = -(4/h^2)\sin^2(\varphi/2)`. Row N:

.. math:: 2\sin((N-1)\varphi) - 2\sin(N\varphi) - 2hk\sin(N\varphi)
          = (2\cos\varphi - 2)\sin(N\varphi);

with :math:`\sin((N-1)\varphi) = \sin N\varphi\cos\varphi - \cos N\varphi\sin\varphi` this is

.. math:: -\cos(N\varphi)\sin\varphi = hk\,\sin(N\varphi)
          \quad\Longleftrightarrow\quad \tan(N\varphi) = -\frac{\sin\varphi}{hk}.

Dividing by :math:`\sin\varphi` gives
:math:`g(\varphi) = \cos N\varphi + hk\,\sin N\varphi/\sin\varphi`
with :math:`g(0) = 1 + k` and :math:`g(\pi) = (-1)^N (1 - k)`; at :math:`\varphi = j\pi/N`,
:math:`g = (-1)^j`. So for k > −1 there is one root in each of :math:`(0, \pi/N)` and
:math:`(j\pi/N, (j+1)\pi/N)`, j = 1..N−2 (N − 1 real roots, root n in ((n−1)π/N, nπ/N)), and
the N-th root lies in ((N−1)π/N, π) when k < 1. For k > 1 it leaves the real axis:
:math:`\varphi = \pi + i\psi`, :math:`y_i = (-1)^i\sinh(i\psi)`,
:math:`\lambda = -(4/h^2)\cosh^2(\psi/2)` with :math:`\tanh(N\psi) = \sinh\psi/(hk)`.
For k < −1 the first root leaves through 0: :math:`\varphi = i\psi`,
:math:`y_i = \sinh(i\psi)`, :math:`\lambda = +(4/h^2)\sinh^2(\psi/2) > 0` with
:math:`\tanh(N\psi) = \sinh\psi/(h|k|)` (the same computation with sin → sinh).

Continuum: :math:`y_t = d y_{\theta\theta}`, :math:`y(0) = 0`, :math:`y_\theta(1) = -k y(1)`
has eigenfunctions :math:`\sin\mu\theta` with :math:`\mu\cos\mu + k\sin\mu = 0`, eigenvalues
:math:`-d\mu^2`; for k < −1 also an unstable :math:`\sinh\nu\theta` with
:math:`\tanh\nu = \nu/|k|`, eigenvalue :math:`+d\nu^2`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.optimize import brentq

__all__ = [
    "chain_eigenvalues",
    "chain_phis",
    "continuum_mu1",
    "continuum_unstable_nu",
    "dispersion",
    "radau_stability_function",
]


def dispersion(phi: float, n: int, k: float) -> float:
    """g(φ) = cos Nφ + (k/N) sin Nφ / sin φ, with its limits at φ = 0 and φ = π."""
    if phi == 0.0:
        return 1.0 + k
    if phi == np.pi:
        return (-1.0) ** n * (1.0 - k)
    return float(np.cos(n * phi) + (k / n) * np.sin(n * phi) / np.sin(phi))


def _root(f: Callable[[float], float], lo: float, hi: float) -> float:
    return float(brentq(f, lo, hi, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=500))


def chain_phis(n: int, k: float, count: int | None = None) -> np.ndarray:
    """The real roots φ_1 < φ_2 < … of g in (0, π), bracketed as in the module docstring.

    Only the first ``count`` are computed when given (cheap for huge N).
    """
    edges = np.arange(n + 1) * np.pi / n
    last = n if count is None else min(count, n)
    out = []
    for j in range(last):
        lo, hi = float(edges[j]), float(edges[j + 1])
        if j == n - 1:
            hi = np.pi
        g_lo, g_hi = dispersion(lo, n, k), dispersion(hi, n, k)
        if g_lo * g_hi < 0:
            out.append(_root(lambda p: dispersion(p, n, k), lo, hi))
    return np.array(out)


def _hyperbolic_psi(n: int, k_abs: float) -> float:
    """ψ > 0 with tanh(Nψ) = sinh ψ / (h|k|), for |k| > 1 (h = 1/N)."""
    hk = k_abs / n

    def q(p: float) -> float:
        return float(np.tanh(n * p) / np.sinh(p) - 1.0 / hk)

    # q → N(1 − 1/|k|) > 0 as ψ → 0; q < 0 once sinh ψ > h|k| (tanh ≤ 1)
    return _root(q, 1e-12, float(np.arcsinh(hk)) + 1.0)


def chain_eigenvalues(n: int, k: float, d: float) -> np.ndarray:
    """All N eigenvalues of d·M from the dispersion relation, ascending (k ≠ ±1)."""
    h = 1.0 / n
    lam = list(-4.0 * d / h**2 * np.sin(chain_phis(n, k) / 2) ** 2)
    if k > 1:
        lam.append(-4.0 * d / h**2 * np.cosh(_hyperbolic_psi(n, k) / 2) ** 2)
    if k < -1:
        lam.append(4.0 * d / h**2 * np.sinh(_hyperbolic_psi(n, -k) / 2) ** 2)
    return np.sort(np.array(lam))


def continuum_mu1(k: float) -> float:
    """Smallest μ > 0 with μ cos μ + k sin μ = 0 (k > −1): root of cos μ + k sin μ/μ on (0, π)."""
    # the function is 1 + k at μ = 0 and −1 at μ = π
    return _root(lambda m: float(np.cos(m) + k * np.sinc(m / np.pi)), 0.0, np.pi)


def continuum_unstable_nu(k: float) -> float:
    """ν > 0 with tanh ν = ν/|k| (k < −1): the continuum's unstable mode sinh(νθ)."""
    a = -k
    return _root(lambda v: float(np.tanh(v) - v / a), 1e-6, 2 * a)


def radau_stability_function(z: np.ndarray) -> np.ndarray:
    """R(z) = (1 + 2z/5 + z²/20) / (1 − 3z/5 + 3z²/20 − z³/60), Radau IIA order 5."""
    z = np.asarray(z, dtype=float)
    return (1 + 2 * z / 5 + z**2 / 20) / (1 - 3 * z / 5 + 3 * z**2 / 20 - z**3 / 60)
