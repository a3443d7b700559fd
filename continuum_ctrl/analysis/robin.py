r"""Analytic references for one axis of the PDE: y_t = d y_θθ, y(0) = 0, y_θ(1) = −k y(1) + w.

Separation of variables gives eigenfunctions :math:`\sin(\mu\theta)` with eigenvalues
:math:`-d\mu^2`, where

.. math:: \mu\cos\mu + k\sin\mu = 0 \qquad (\tan\mu = -\mu/k).

For k = 0, :math:`\mu_n = (n - \tfrac12)\pi`. For k < −1 there is also an imaginary root
:math:`\mu = i\nu`, :math:`\nu\cosh\nu + k\sinh\nu = 0`, i.e. an unstable eigenvalue
:math:`+d\nu^2`; at k = −1 the slowest eigenvalue is 0. So the axis is exponentially stable
exactly when k > −1.

The transfer function w → y(1) is :math:`G(s) = \sinh q / (q\cosh q + k\sinh q)`,
:math:`q = \sqrt{s/d}`; :math:`|G(j\omega)|` decreases in ω, so
:math:`\|G\|_\infty = G(0) = 1/(1+k)`. The DC profile is :math:`y = \theta\,\bar w/(1+k)`,
so the gain w → ‖y‖_{L2} is :math:`1/(\sqrt3 (1+k))`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

__all__ = [
    "robin_eigenvalues",
    "robin_hinf_l2",
    "robin_hinf_leader",
    "robin_roots",
    "robin_transfer",
]

FloatArray = NDArray[np.float64]


def robin_roots(k: float, count: int) -> FloatArray:
    r"""The first ``count`` roots of μ cos μ + k sin μ = 0 in the slowest-first order.

    Real roots μ > 0 are returned as they are. For k < −1 the first entry is the imaginary
    root μ = iν, returned as ``-ν`` (negative) with ν cosh ν + k sinh ν = 0, so that
    ``-d * mu * abs(mu)`` = +dν² is the unstable eigenvalue. For k = −1 the first is 0.
    """
    if count < 1:
        return np.empty(0)
    roots: list[float] = []
    if k < -1.0:
        # ν cosh ν + k sinh ν = 0 ⇔ tanh ν = −ν/k: one positive root, below −k
        def g(nu: float) -> float:
            return float(nu * np.cosh(nu) + k * np.sinh(nu))

        roots.append(-brentq(g, 1e-9, -k + 1.0, xtol=1e-15))
    elif k == -1.0:
        roots.append(0.0)

    def f(mu: float) -> float:
        return float(mu * np.cos(mu) + k * np.sin(mu))

    step = np.pi / 64
    a = step / 4 if k == -1.0 else 1e-9  # k = −1: skip the (triple) root at μ = 0
    fa = f(a)
    while len(roots) < count:
        b = a + step
        fb = f(b)
        if fa == 0.0:
            roots.append(a)
        elif fa * fb < 0.0:
            roots.append(brentq(f, a, b, xtol=1e-15))
        a, fa = b, fb
    return np.array(roots[:count])


def robin_eigenvalues(d: float, k: float, count: int = 5) -> FloatArray:
    """The ``count`` slowest eigenvalues −dμ² of one axis (positive ones first if k < −1)."""
    mu = robin_roots(k, count)
    return -d * mu * np.abs(mu)


def robin_transfer(s: complex | NDArray[np.complexfloating], d: float, k: float) -> NDArray:
    r"""G(s) = sinh q / (q cosh q + k sinh q), q = √(s/d): w → y(1) of one axis."""
    s_arr = np.asarray(s, dtype=complex)
    q = np.sqrt(s_arr / d)
    small = np.abs(q) < 1e-6
    q_safe = np.where(small, 1.0, q)
    # divide by cosh q to avoid overflow: tanh q / (q + k tanh q)
    th = np.tanh(q_safe)
    g = th / (q_safe + k * th)
    return np.where(small, 1.0 / (1.0 + k), g)


def robin_hinf_leader(k: float) -> float:
    """‖w → y(1)‖∞ = 1/(1 + k) for k > −1 (infinite otherwise)."""
    return 1.0 / (1.0 + k) if k > -1.0 else float("inf")


def robin_hinf_l2(k: float) -> float:
    """‖w → y‖_{L2(0,1)} peak gain = 1/(√3 (1 + k)) for k > −1 (DC profile θ/(1+k))."""
    return 1.0 / (np.sqrt(3.0) * (1.0 + k)) if k > -1.0 else float("inf")
