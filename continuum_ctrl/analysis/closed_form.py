r"""Closed-form references for constant-coefficient parabolic chains (the PDE, N → ∞).

For diagonal D, B, Λ, K and Robin matrices the two axes decouple into scalar problems

.. math::

    y_t = d\,y_{\theta\theta} + b\,y_\theta + \lambda y + \beta(\theta) w, \qquad
    y_\theta(0) = r_0 y(0) \ \text{or}\ y(0) = 0, \qquad
    y_\theta(1) = -k\,y(1) + w_1 \ \text{or}\ y(1) = 0,

with k = K + R₁ (the leader law adds K to the Robin coefficient) and :math:`w_1` the
leader's flux disturbance. Two references are exact:

Eigenvalues.
    :math:`y = e^{-b\theta/(2d)} v` turns the operator into :math:`d v'' + \sigma_0 v`,
    :math:`\sigma_0 = \lambda - b^2/(4d)`, with Robin coefficients
    :math:`r_0' = r_0 + b/(2d)` and :math:`k' = k - b/(2d)`; so the spectrum is real,
    :math:`s = \sigma_0 - d\mu^2` where μ solves the characteristic equation
    :math:`F(\mu) = 0` of :func:`characteristic` (v = sin μθ/μ for a Dirichlet anchor,
    v = cos μθ + r₀' sin μθ/μ otherwise; F = v(1) for a Dirichlet leader,
    v'(1) + k' v(1) otherwise), plus :math:`s = \sigma_0 + d\nu^2` for imaginary μ = iν.
    Dirichlet at both ends: :math:`s_n = \lambda - b^2/(4d) - d n^2\pi^2`, so with b = 0 the
    chain is stable exactly when :math:`\lambda < d\pi^2`.
Steady state (DC gain).
    The two-point boundary value problem :math:`d y'' + b y' + \lambda y + \beta = 0` with
    the end conditions is linear with constant coefficients: writing
    :math:`Z = (y, y', 1, \theta)` for :math:`\beta = \beta_0 + \beta_1\theta`,
    :math:`Z' = MZ` and :math:`Z(\theta) = e^{M\theta} Z(0)`; the two end conditions fix
    :math:`y(0), y'(0)` (a 2 × 2 solve). Integrals of the exact y (∫y², ∫c y for
    polynomial c) are taken by 48-point Gauss–Legendre quadrature, exact to rounding for
    these entire functions.

When the H∞ norm is the DC gain. For b = 0 the operator is self-adjoint in L2(0, 1) with
real eigenvalues :math:`p_n < 0` (when stable) and orthonormal eigenfunctions φₙ, so

- w → L2 formation error: :math:`\|H(j\omega)w\|^2 = \sum |\langle\beta,\varphi_n\rangle|^2
  /(\omega^2 + p_n^2)` decreases in ω (any input profile, leader flux included);
- leader flux → y(1) (collocated, any b, in the weight :math:`e^{b\theta/d}`):
  :math:`G(s) = \sum r_n/(s - p_n)` with :math:`r_n \ge 0`, so
  :math:`|G(j\omega)| \le \sum r_n/|p_n| = G(0)`;
- distributed β → ∫cy with c a positive multiple of β (collocated): the same argument.

Only in these cases :func:`analytic_hinf` returns a value; otherwise None (the DC gain is
still available from :func:`steady_state`). For the 2-D diagonal system each channel's
H(0) is block-diagonal over the axes, so its largest singular value is the largest axis
value.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as la
from numpy.typing import NDArray
from scipy.optimize import brentq

from ..model import FormationNetwork

__all__ = [
    "Axis",
    "analytic_eigenvalues_general",
    "analytic_hinf",
    "axes",
    "axis_eigenvalues",
    "characteristic",
    "steady_state",
]

FloatArray = NDArray[np.float64]

_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(48)
_THETA_Q = 0.5 * (_GL_NODES + 1.0)
_W_Q = 0.5 * _GL_WEIGHTS


@dataclass(frozen=True)
class Axis:
    """One decoupled axis: coefficients and the two end conditions."""

    d: float
    b: float
    lam: float
    anchor: str  # "dirichlet" | "neumann" | "robin"
    r0: float
    leader: str  # "dirichlet" | "neumann" | "robin"
    k: float  # K + R1 at a Neumann/Robin leader


def _is_diag(m: NDArray[np.float64]) -> bool:
    return bool(np.all(m == np.diag(np.diag(m))))


def axes(network: FormationNetwork) -> list[Axis] | None:
    """The two scalar axes of a network with diagonal coefficients, else None."""
    from ..parabolic import ParabolicNetwork

    d, k = network.diffusion, network.gain
    if isinstance(network, ParabolicNetwork):
        b, lam = network.advection, network.reaction
        ab, lb = network.anchor_boundary, network.leader_boundary
        r0, r1 = ab.robin, lb.robin
        a_kind, l_kind = ab.kind, lb.kind
    else:
        b = lam = r0 = r1 = np.zeros((2, 2))
        a_kind, l_kind = "dirichlet", "neumann"
    if not all(_is_diag(m) for m in (d, k, b, lam, r0, r1)):
        return None
    return [
        Axis(
            float(d[j, j]),
            float(b[j, j]),
            float(lam[j, j]),
            a_kind,
            float(r0[j, j]),
            l_kind,
            float(k[j, j] + r1[j, j]),
        )
        for j in range(2)
    ]


# -- eigenvalues ---------------------------------------------------------------------
def characteristic(ax: Axis, mu: float, *, imaginary: bool = False) -> float:
    r"""F(μ) of the module docstring (F(iν) when ``imaginary``); its roots give s = σ₀ ∓ dμ²."""
    shift = ax.b / (2.0 * ax.d)
    r0, kk = ax.r0 + shift, ax.k - shift
    if imaginary:
        c, s_over, s_times = np.cosh(mu), _sinhc(mu), mu * np.sinh(mu)  # cos→cosh, −μ sin→ν sinh
    else:
        c, s_over, s_times = np.cos(mu), _sinc(mu), -mu * np.sin(mu)
    if ax.anchor == "dirichlet":
        v1, dv1 = s_over, c  # v = sin μθ / μ
    else:
        v1, dv1 = c + r0 * s_over, s_times + r0 * c  # v = cos μθ + r0' sin μθ / μ
    if ax.leader == "dirichlet":
        return float(v1)
    return float(dv1 + kk * v1)


def _sinc(mu: float) -> float:
    return 1.0 if mu == 0.0 else float(np.sin(mu) / mu)


def _sinhc(nu: float) -> float:
    return 1.0 if nu == 0.0 else float(np.sinh(nu) / nu)


def axis_eigenvalues(ax: Axis, count: int = 6) -> FloatArray:
    """The ``count`` largest eigenvalues of one axis (real), largest first.

    Roots of F on the imaginary μ axis (growing modes) are searched in
    0 < ν ≤ 2(1 + |r₀'| + |k'|) + 2 — a Robin coefficient −κ supports one mode with
    ν ≈ κ, so the window contains them — and real roots in 0 ≤ μ ≤ (count + 2)π, by sign
    changes on a grid of π/256 refined with Brent's method (the roots of a Sturm–Liouville
    problem are simple).
    """
    shift = ax.b / (2.0 * ax.d)
    sigma0 = ax.lam - ax.b**2 / (4.0 * ax.d)
    r0 = ax.r0 + shift if ax.anchor != "dirichlet" else 0.0
    kk = ax.k - shift if ax.leader != "dirichlet" else 0.0
    found: list[float] = []
    nu_max = 2.0 * (1.0 + abs(r0) + abs(kk)) + 2.0
    found += [sigma0 + ax.d * nu**2 for nu in _roots(ax, 0.0, nu_max, imaginary=True)]
    found += [
        sigma0 - ax.d * mu**2 for mu in _roots(ax, 0.0, (count + 2) * np.pi, imaginary=False)
    ]
    vals = np.unique(np.round(np.array(found), 14))[::-1]
    return np.asarray(vals[:count], dtype=float)


def _roots(ax: Axis, lo: float, hi: float, *, imaginary: bool) -> list[float]:
    grid = np.arange(lo, hi + np.pi / 256, np.pi / 256)
    vals = np.array([characteristic(ax, float(x), imaginary=imaginary) for x in grid])
    roots: list[float] = []
    for i in range(grid.size - 1):
        a, b = float(grid[i]), float(grid[i + 1])
        fa, fb = vals[i], vals[i + 1]
        if fa == 0.0:
            roots.append(a)  # e.g. μ = 0 for Neumann–Neumann (v ≡ 1)
        elif fa * fb < 0.0:
            roots.append(
                brentq(lambda x: characteristic(ax, x, imaginary=imaginary), a, b, xtol=1e-15)
            )
    return roots


def analytic_eigenvalues_general(network: FormationNetwork, count: int = 6) -> FloatArray | None:
    """The PDE's ``count`` slowest eigenvalues (both axes merged) for diagonal coefficients."""
    ax = axes(network)
    if ax is None:
        return None
    vals = np.concatenate([axis_eigenvalues(a, count) for a in ax])
    return np.sort(vals)[::-1][:count]


# -- steady state --------------------------------------------------------------------
@dataclass(frozen=True)
class SteadyState:
    """The exact DC response of one axis to a unit input: y(1), ‖y‖_{L2}, and y on a grid."""

    leader: float
    l2: float
    theta: FloatArray
    values: FloatArray

    def integral(self, c0: float, c1: float) -> float:
        """∫ (c0 + c1 θ) y dθ of the exact profile."""
        return float(np.dot(self.weights, (c0 + c1 * self.theta) * self.values))

    @property
    def weights(self) -> FloatArray:
        return _W_Q


def steady_state(
    ax: Axis, *, leader_flux: float = 0.0, profile: tuple[float, float] = (0.0, 0.0)
) -> SteadyState | None:
    r"""Exact solution of :math:`d y'' + b y' + \lambda y + \beta_0 + \beta_1\theta = 0`.

    End conditions of ``ax``, with the leader's flux condition
    :math:`y'(1) + k y(1) = ` ``leader_flux``. Returns None when the problem is singular
    (a zero eigenvalue: no unique steady state).
    """
    b0, b1 = profile
    m = np.zeros((4, 4))
    m[0, 1] = 1.0
    m[1, :] = [-ax.lam / ax.d, -ax.b / ax.d, -b0 / ax.d, -b1 / ax.d]
    m[3, 2] = 1.0
    phi1 = la.expm(m)
    zp = np.array([0.0, 0.0, 1.0, 0.0])
    row0 = np.array([1.0, 0.0]) if ax.anchor == "dirichlet" else np.array([-_r0(ax), 1.0])
    ell = (
        np.array([1.0, 0.0, 0.0, 0.0])
        if ax.leader == "dirichlet"
        else np.array([ax.k, 1.0, 0.0, 0.0])
    )
    rhs1 = (0.0 if ax.leader == "dirichlet" else leader_flux) - ell @ phi1 @ zp
    mat = np.array([row0, [ell @ phi1[:, 0], ell @ phi1[:, 1]]])
    if abs(np.linalg.det(mat)) < 1e-13 * max(1.0, float(np.abs(mat).max()) ** 2):
        return None
    alpha, beta = np.linalg.solve(mat, np.array([0.0, rhs1]))
    z0 = zp + alpha * np.eye(4)[0] + beta * np.eye(4)[1]
    vals = np.array([(la.expm(m * t) @ z0)[0] for t in _THETA_Q])
    leader = float((phi1 @ z0)[0])
    l2 = float(np.sqrt(np.dot(_W_Q, vals**2)))
    return SteadyState(leader, l2, _THETA_Q, vals)


def _r0(ax: Axis) -> float:
    return ax.r0  # zero for a Neumann anchor


def analytic_hinf(network: FormationNetwork, channel: str) -> float | None:
    """The PDE's H∞ norm of ``channel`` where it provably equals the DC gain, else None.

    ``inf`` when some axis is not exponentially stable (largest eigenvalue ≥ 0).
    """
    from ..parabolic import ParabolicNetwork

    ax = axes(network)
    if ax is None:
        return None
    out = network.output(channel)
    location = network.disturbance_location if isinstance(network, ParabolicNetwork) else "leader"
    profile = (
        network.disturbance_profile.polynomial if isinstance(network, ParabolicNetwork) else None
    )
    if location == "distributed" and profile is None:
        return None  # sampled b(θ): no closed form
    if any(axis_eigenvalues(a, 1)[0] >= 0.0 for a in ax):
        return float("inf")
    advection = any(a.b != 0.0 for a in ax)
    if out.kind == "leader_error":
        proven = location == "leader"
    elif out.kind == "formation_error":
        proven = not advection
    else:
        assert out.weight is not None
        c = out.weight.polynomial
        proven = (
            not advection
            and location == "distributed"
            and c is not None
            and profile is not None
            and _positive_multiple(c, profile)
        )
    if not proven:
        return None
    vals = []
    for a in ax:
        if location == "leader":
            ss = steady_state(a, leader_flux=1.0)
        else:
            assert profile is not None
            ss = steady_state(a, profile=profile)
        if ss is None:
            return float("inf")
        if out.kind == "leader_error":
            vals.append(abs(ss.leader))
        elif out.kind == "formation_error":
            vals.append(ss.l2)
        else:
            c0, c1 = out.weight.polynomial  # type: ignore[union-attr,misc]
            vals.append(abs(ss.integral(c0, c1)))
    return float(max(vals))


def _positive_multiple(c: tuple[float, float], beta: tuple[float, float]) -> bool:
    """c = t·β for some t > 0 (both as p0 + p1 θ)."""
    cv, bv = np.array(c), np.array(beta)
    if not np.any(bv):
        return False
    t = float(np.dot(cv, bv) / np.dot(bv, bv))
    return t > 0.0 and bool(np.allclose(cv, t * bv, rtol=1e-12, atol=0.0))
