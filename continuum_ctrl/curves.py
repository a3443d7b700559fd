r"""Curved target formations: the equilibria of reaction–advection–diffusion protocols.

The paper reaches only straight segments because the equilibria of :math:`x_t = D
x_{\theta\theta}` solve :math:`\bar x'' = 0`. With an advection term B and a reaction term
Λ (the agent protocol :math:`x_t = D x_{\theta\theta} + B x_\theta + \Lambda x`) the
equilibria solve the second-order ODE

.. math:: D \bar x'' + B \bar x' + \Lambda \bar x = 0, \qquad \theta \in (0, 1),

i.e. the first-order system :math:`z' = M z` for :math:`z = (\bar x, \bar x')`,

.. math:: M = \begin{bmatrix} 0 & I \\ -D^{-1}\Lambda & -D^{-1}B \end{bmatrix},
          \qquad z(\theta) = e^{\theta M} z(0).

A formation is reachable when it is such a solution: the anchor sits at :math:`\bar x(0)`
and the leader is steered with the feed-forward slope :math:`\bar x'(1)` (the paper's step
iv generalised: :math:`u = \bar x'(1) - K (x(\cdot, 1) - \bar x(1))` for a Neumann leader).
The families below choose (B, Λ) from the curve (the paper's steps i–iii generalised:
pick the family, its characteristic roots give the protocol, the two boundary values fix
the curve). Writing :math:`r` for the characteristic roots of each coordinate,
:math:`\bar x_j(\theta) = \mathrm{Re}\sum c\,e^{r\theta}` solves the ODE for every D when
:math:`B = -(r_1 + r_2) D` and :math:`\Lambda = r_1 r_2 D`, since then the ODE is
:math:`D(\bar x'' - (r_1 + r_2)\bar x' + r_1 r_2 \bar x) = 0`:

============================  =====================  ================  ================
family                        coordinates            B                 Λ
============================  =====================  ================  ================
:func:`line`                  a + bθ                 0                 0
:func:`arc` (circle/ellipse)  R(cos, ρ sin)(φ + αθ)   0                 α² D
:func:`sinusoid`              A sin(ωθ + φ)          0                 ω² D
:func:`modulated`             A e^{σθ} sin(ωθ + φ)   −2σ D             (σ² + ω²) D
:func:`hyperbolic`            a cosh κθ + b sinh κθ  0                 −κ² D
============================  =====================  ================  ================

Arcs and sinusoids are centred at the origin (the class has no constant forcing term):
place the coordinates so that the curve's centre is the origin.

A reaction term Λ = α² D is destabilising: with the proportional leader law and a
Neumann leader end each axis of the error obeys the Robin problem with eigenvalues
:math:`\lambda - d\mu^2`, :math:`\tan\mu = -\mu/k`, so the loop is stable only for
:math:`\alpha < \mu_1(k) < \pi` — less than half a circle, however large k
(:meth:`CurvedFormation.proportional_limit`). Longer arcs need a stabilising leader law.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as la
from numpy.typing import ArrayLike, NDArray

from ._validate import as_float_array, as_matrix2, as_spd_matrix2, as_vector2, frozen_array
from .errors import ParameterError

__all__ = [
    "FAMILIES",
    "CurvedFormation",
    "arc",
    "hyperbolic",
    "line",
    "modulated",
    "sinusoid",
]

FloatArray = NDArray[np.float64]


def _finite(name: str, value: Any) -> float:
    arr = as_float_array(name, value)
    if arr.shape != ():
        raise ParameterError(f"`{name}` must be a number, got shape {arr.shape}")
    return float(arr)


def _positive(name: str, value: Any) -> float:
    x = _finite(name, value)
    if not x > 0.0:
        raise ParameterError(f"`{name}` must be > 0, got {x:g}")
    return x


@dataclass(frozen=True, eq=False)
class CurvedFormation:
    r"""A target formation x̄(θ) = first block of :math:`e^{\theta M} (\bar x(0), \bar x'(0))`.

    Parameters
    ----------
    diffusion : array_like
        D: two numbers (diagonal) or a symmetric positive definite 2 × 2.
    advection, reaction : array_like
        B and Λ: two numbers (diagonal) or any 2 × 2.
    start : array_like, shape (2,)
        x̄(0), where the anchor must sit.
    start_slope : array_like, shape (2,)
        x̄'(0).
    family : str
        The family's name (for reports).
    parameters : mapping, optional
        The family's own parameters (radius, angle, …) as given to its constructor, kept
        for reports and scenario files (:meth:`to_dict`).
    """

    diffusion: FloatArray
    advection: FloatArray
    reaction: FloatArray
    start: FloatArray
    start_slope: FloatArray
    family: str = "custom"
    parameters: tuple[tuple[str, Any], ...] = ()

    def __init__(
        self,
        diffusion: ArrayLike,
        advection: ArrayLike,
        reaction: ArrayLike,
        start: ArrayLike,
        start_slope: ArrayLike,
        family: str = "custom",
        parameters: dict[str, Any] | None = None,
    ) -> None:
        object.__setattr__(self, "diffusion", frozen_array(as_spd_matrix2("diffusion", diffusion)))
        object.__setattr__(self, "advection", frozen_array(as_matrix2("advection", advection)))
        object.__setattr__(self, "reaction", frozen_array(as_matrix2("reaction", reaction)))
        object.__setattr__(self, "start", frozen_array(as_vector2("start", start)))
        object.__setattr__(
            self, "start_slope", frozen_array(as_vector2("start_slope", start_slope))
        )
        object.__setattr__(self, "family", str(family))
        object.__setattr__(self, "parameters", tuple((parameters or {}).items()))

    # -- the ODE ------------------------------------------------------------------------
    @property
    def system_matrix(self) -> FloatArray:
        """M (4 × 4) of z' = M z, z = (x̄, x̄')."""
        dinv = np.linalg.inv(self.diffusion)
        return np.block(
            [[np.zeros((2, 2)), np.eye(2)], [-dinv @ self.reaction, -dinv @ self.advection]]
        )

    def state(self, theta: ArrayLike) -> FloatArray:
        """z(θ) = (x̄(θ), x̄'(θ)) at each θ, shape (n, 4); exact exponentials, no stepping."""
        th = as_float_array("theta", theta).reshape(-1)
        z0 = np.concatenate([self.start, self.start_slope])
        m = self.system_matrix
        # one 4 × 4 exponential per θ (batched); exact for every family, defective M included
        ex = la.expm(th[:, None, None] * m[None, :, :])
        return np.asarray(ex @ z0)

    def position(self, theta: ArrayLike) -> FloatArray:
        """x̄(θ), shape (n, 2)."""
        return self.state(theta)[:, :2]

    def derivative(self, theta: ArrayLike) -> FloatArray:
        """x̄'(θ), shape (n, 2)."""
        return self.state(theta)[:, 2:]

    # -- what the design needs ---------------------------------------------------------
    @property
    def offset(self) -> FloatArray:
        """x̄(0): where the anchor must sit."""
        return self.start.copy()

    @property
    def at_leader(self) -> FloatArray:
        """x̄(1): the leader's target position."""
        return self.position([1.0])[0]

    @property
    def leader_slope(self) -> FloatArray:
        """x̄'(1): the leader's feed-forward for a Neumann leader end."""
        return self.derivative([1.0])[0]

    def size(self, samples: int = 2001) -> float:
        """The diameter of the curve's bounding box (a length scale for error tolerances)."""
        p = self.position(np.linspace(0.0, 1.0, samples))
        return float(np.linalg.norm(p.max(axis=0) - p.min(axis=0)))

    def proportional_limit(self, gain: ArrayLike) -> FloatArray | None:
        r"""Per axis, the largest reaction λ the proportional law with a Neumann leader
        stabilises, :math:`d\mu_1(k)^2` (tan μ = −μ/k), next to this Λ's; None when D, K, B
        or Λ are not all diagonal (no per-axis closed form)."""
        from .analysis.robin import robin_eigenvalues

        k = as_matrix2("gain", gain)
        mats = (self.diffusion, k, self.advection, self.reaction)
        if any(np.any(m != np.diag(np.diag(m))) for m in mats) or np.any(self.advection):
            return None
        # robin_eigenvalues gives −dμ² for the pure diffusion: the limit of λ is dμ₁²
        return np.array(
            [-robin_eigenvalues(self.diffusion[j, j], k[j, j], 1)[0] for j in range(2)]
        )

    def with_start(self, start: ArrayLike, start_slope: ArrayLike) -> CurvedFormation:
        """The solution of the same ODE (same D, B, Λ) with other x̄(0), x̄'(0)."""
        return CurvedFormation(
            self.diffusion, self.advection, self.reaction, start, start_slope, "custom"
        )

    def l2_distance(self, other: CurvedFormation) -> float:
        r"""‖x̄ − x̃‖ in L2(0, 1) to a solution of the same ODE, in closed form.

        The difference solves the same ODE, :math:`e(\theta) = S e^{\theta M} \delta z_0`
        (S picks the position block), so :math:`\int_0^1 |e|^2 = \delta z_0^T G \delta z_0`
        with the Gramian :math:`G = \int_0^1 e^{M^T\theta} S^T S e^{M\theta} d\theta`,
        computed exactly by Van Loan's block exponential
        :math:`\exp\begin{bmatrix}-M^T & S^T S\\ 0 & M\end{bmatrix} =
        \begin{bmatrix}\cdot & F_{12}\\ 0 & e^M\end{bmatrix}`, :math:`G = e^{M^T} F_{12}`.
        """
        m = self.system_matrix
        if not np.array_equal(m, other.system_matrix):
            raise ParameterError(
                "`other` must solve the same ODE (same D, B, Λ) for the closed-form distance"
            )
        s = np.diag([1.0, 1.0, 0.0, 0.0])
        big = la.expm(np.block([[-m.T, s], [np.zeros((4, 4)), m]]))
        gram = big[4:, 4:].T @ big[:4, 4:]
        dz = np.concatenate([self.start - other.start, self.start_slope - other.start_slope])
        return float(np.sqrt(max(float(dz @ gram @ dz), 0.0)))

    def settled(self, anchor: ArrayLike, gain: ArrayLike) -> CurvedFormation:
        r"""The curve the swarm settles on when the anchor sits at ``anchor`` instead of x̄(0).

        Under the proportional law with a Neumann leader and w = 0 the equilibrium solves
        the same ODE with :math:`x(0) = p` and
        :math:`x'(1) = -K x(1) + K\bar x(1) + \bar x'(1)`. With
        :math:`e^{M} = [\Phi_{ij}]` (2 × 2 blocks), :math:`x(1) = \Phi_{11} p + \Phi_{12} s`,
        :math:`x'(1) = \Phi_{21} p + \Phi_{22} s`, so the unknown slope s = x'(0) solves

        .. math:: (\Phi_{22} + K\Phi_{12})\, s = K\bar x(1) + \bar x'(1)
                  - (\Phi_{21} + K\Phi_{11})\, p .

        For B = Λ = 0 this is :meth:`continuum_ctrl.model.FormationNetwork.settled_formation`.

        Raises
        ------
        ParameterError
            If the matrix is singular (no unique equilibrium: the loop is marginal).
        """
        p = as_vector2("anchor", anchor)
        k = as_matrix2("gain", gain)
        phi = la.expm(self.system_matrix)
        lhs = phi[2:, 2:] + k @ phi[:2, 2:]
        rhs = k @ self.at_leader + self.leader_slope - (phi[2:, :2] + k @ phi[:2, :2]) @ p
        if abs(np.linalg.det(lhs)) < 1e-12 * max(1.0, float(np.abs(lhs).max()) ** 2):
            raise ParameterError(
                f"`gain` K = {k.tolist()}: Φ22 + KΦ12 is singular, no unique equilibrium"
            )
        return self.with_start(p, np.linalg.solve(lhs, rhs))

    def to_dict(self) -> dict[str, Any]:
        return {
            "family": self.family,
            "parameters": dict(self.parameters),
            "diffusion": self.diffusion.tolist(),
            "advection": self.advection.tolist(),
            "reaction": self.reaction.tolist(),
            "start": self.start.tolist(),
            "start_slope": self.start_slope.tolist(),
        }


# -- families -------------------------------------------------------------------------------
def _from_roots(
    diffusion: ArrayLike, sum_roots: float, product_roots: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    d = as_spd_matrix2("diffusion", diffusion)
    return d, -sum_roots * d + 0.0, product_roots * d + 0.0  # + 0.0: no signed zeros


def line(coefficients: ArrayLike, diffusion: ArrayLike = (1.0, 1.0)) -> CurvedFormation:
    """x̄(θ) = A [1, θ]ᵀ (the paper's (8)): B = Λ = 0."""
    a = as_float_array("coefficients", coefficients)
    if a.shape != (2, 2):
        raise ParameterError(f"`coefficients` must be 2 × 2 [[a1, a2], [a3, a4]], got {a.shape}")
    d = as_spd_matrix2("diffusion", diffusion)
    return CurvedFormation(
        d, np.zeros((2, 2)), np.zeros((2, 2)), a[:, 0], a[:, 1], "line",
        {"coefficients": a.tolist()},
    )


def arc(
    radius: float,
    angle: float,
    *,
    start_angle: float = 0.0,
    ratio: float = 1.0,
    diffusion: ArrayLike = (1.0, 1.0),
) -> CurvedFormation:
    r"""A circular (ratio = 1) or elliptic arc about the origin:
    x̄(θ) = (R cos(φ + αθ), ρR sin(φ + αθ)), φ = ``start_angle``, α = ``angle`` (radians,
    negative for clockwise). Both coordinates solve x'' = −α² x, so B = 0, Λ = α² D."""
    r = _positive("radius", radius)
    alpha = _finite("angle", angle)
    if alpha == 0.0:
        raise ParameterError("`angle` must be non-zero (a point is not an arc)")
    phi = _finite("start_angle", start_angle)
    rho = _positive("ratio", ratio)
    d, b, lam = _from_roots(diffusion, 0.0, alpha**2)
    start = [r * np.cos(phi), rho * r * np.sin(phi)]
    slope = [-r * alpha * np.sin(phi), rho * r * alpha * np.cos(phi)]
    params = {"radius": r, "angle": alpha, "start_angle": phi, "ratio": rho}
    return CurvedFormation(d, b, lam, start, slope, "arc", params)


def sinusoid(
    amplitude: ArrayLike,
    frequency: float,
    *,
    phase: ArrayLike = (0.0, 0.0),
    diffusion: ArrayLike = (1.0, 1.0),
) -> CurvedFormation:
    """x̄_j(θ) = A_j sin(ωθ + φ_j): B = 0, Λ = ω² D."""
    amp = as_vector2("amplitude", amplitude)
    w = _positive("frequency", frequency)
    ph = as_vector2("phase", phase)
    d, b, lam = _from_roots(diffusion, 0.0, w**2)
    params = {"amplitude": amp.tolist(), "frequency": w, "phase": ph.tolist()}
    return CurvedFormation(
        d, b, lam, amp * np.sin(ph), amp * w * np.cos(ph), "sinusoid", params
    )


def modulated(
    amplitude: ArrayLike,
    growth: float,
    frequency: float,
    *,
    phase: ArrayLike = (0.0, 0.0),
    diffusion: ArrayLike = (1.0, 1.0),
) -> CurvedFormation:
    """x̄_j(θ) = A_j e^{σθ} sin(ωθ + φ_j) (roots σ ± iω): B = −2σ D, Λ = (σ² + ω²) D."""
    amp = as_vector2("amplitude", amplitude)
    s = _finite("growth", growth)
    w = _positive("frequency", frequency)
    ph = as_vector2("phase", phase)
    d, b, lam = _from_roots(diffusion, 2.0 * s, s**2 + w**2)
    start = amp * np.sin(ph)
    slope = amp * (s * np.sin(ph) + w * np.cos(ph))
    params = {"amplitude": amp.tolist(), "growth": s, "frequency": w, "phase": ph.tolist()}
    return CurvedFormation(d, b, lam, start, slope, "modulated", params)


def hyperbolic(
    rate: float,
    cosh_part: ArrayLike,
    sinh_part: ArrayLike,
    *,
    diffusion: ArrayLike = (1.0, 1.0),
) -> CurvedFormation:
    """x̄_j(θ) = a_j cosh κθ + b_j sinh κθ (roots ±κ): B = 0, Λ = −κ² D (stabilising)."""
    k = _positive("rate", rate)
    a = as_vector2("cosh_part", cosh_part)
    b_ = as_vector2("sinh_part", sinh_part)
    d, b, lam = _from_roots(diffusion, 0.0, -(k**2))
    params = {"rate": k, "cosh_part": a.tolist(), "sinh_part": b_.tolist()}
    return CurvedFormation(d, b, lam, a, k * b_, "hyperbolic", params)


FAMILIES = {
    "line": line,
    "arc": arc,
    "sinusoid": sinusoid,
    "modulated": modulated,
    "hyperbolic": hyperbolic,
}
"""Family name → constructor (the scenario key ``[formation] family``)."""
