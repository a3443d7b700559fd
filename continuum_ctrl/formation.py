r"""Target formations and the paper's design procedure (Qian & Cui 2023, §3, steps i–v).

For the diffusion protocol :math:`x_t = D x_{\theta\theta}` the equilibria solve (7),

.. math:: D \bar x''(\theta) = 0 \quad\Longleftrightarrow\quad \bar x''(\theta) = 0,

whose solutions are the straight segments (8)

.. math:: \bar x(\theta) = \begin{bmatrix} a_1 & a_2 \\ a_3 & a_4 \end{bmatrix}
          \begin{bmatrix} 1 \\ \theta \end{bmatrix}.

:class:`FormationDesign` walks through the five steps of the paper explicitly;
:func:`design_formation` runs them in one call.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import as_float_array, as_spd_matrix2, frozen_array
from .errors import ParameterError

__all__ = [
    "CurveComponent",
    "FormationDesign",
    "LinearFormation",
    "design_formation",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class LinearFormation:
    r"""A straight-segment formation :math:`\bar x(\theta) = A\,[1, \theta]^T`, eq. (8).

    Parameters
    ----------
    coefficients : array_like, shape (2, 2)
        The formation coefficients ``[[a1, a2], [a3, a4]]``: row ``j`` gives coordinate
        ``j`` as ``offset + slope * θ``.
    """

    coefficients: FloatArray

    def __init__(self, coefficients: ArrayLike) -> None:
        arr = as_float_array("coefficients", coefficients)
        if arr.shape != (2, 2):
            raise ParameterError(
                f"`coefficients` must be a 2x2 matrix [[a1, a2], [a3, a4]], got shape {arr.shape}"
            )
        object.__setattr__(self, "coefficients", frozen_array(arr))

    @classmethod
    def zero(cls) -> LinearFormation:
        """Rendezvous at the origin: every coefficient zero."""
        return cls(np.zeros((2, 2)))

    @property
    def offset(self) -> FloatArray:
        """x̄(0) = (a1, a3): where the formation puts the anchor agent."""
        return self.coefficients[:, 0].copy()

    @property
    def slope(self) -> FloatArray:
        """x̄'(θ) = (a2, a4), constant along a straight segment."""
        return self.coefficients[:, 1].copy()

    @property
    def at_leader(self) -> FloatArray:
        """x̄(1) = (a1 + a2, a3 + a4): the leader's target position."""
        return self.offset + self.slope

    @property
    def length(self) -> float:
        """Arc length of the segment θ ∈ [0, 1]."""
        return float(np.hypot(*self.slope))

    def position(self, theta: ArrayLike) -> FloatArray:
        """Target positions at agent indices ``theta``, shape ``theta.shape + (2,)``."""
        th = np.asarray(theta, dtype=float)
        return self.offset + th[..., None] * self.slope

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description."""
        return {"coefficients": self.coefficients.tolist()}


@dataclass(frozen=True)
class CurveComponent:
    """One coordinate of the target curve: ``offset * 1 + slope * θ`` (step iii)."""

    offset: float
    slope: float

    def __call__(self, theta: ArrayLike) -> FloatArray:
        return self.offset + self.slope * np.asarray(theta, dtype=float)


@dataclass(frozen=True, eq=False)
class FormationDesign:
    r"""The paper's design procedure for the diffusion protocol, step by step (§3, i–v).

    Parameters
    ----------
    diffusion : array_like
        The diffusion matrix D (two numbers for a diagonal, or a symmetric positive
        definite 2×2 matrix).

    Examples
    --------
    >>> design = FormationDesign(diffusion=[0.015, 0.015])
    >>> design.equilibrium_equation()          # step i
    "D x̄''(θ) = 0  (7)"
    >>> [f(0.5) for f in design.basis()]       # step ii: the basis (1, θ)
    [1.0, 0.5]
    >>> x1 = design.component(offset=0.0, slope=1.0)    # step iii
    >>> x2 = design.component(offset=0.0, slope=0.5)
    >>> formation = design.synthesize(x1, x2)           # step iv
    >>> law = design.leader_law(formation, gain=[5, 8]) # step v
    """

    diffusion: FloatArray = field()

    def __init__(self, diffusion: ArrayLike) -> None:
        object.__setattr__(self, "diffusion", frozen_array(as_spd_matrix2("diffusion", diffusion)))

    def equilibrium_equation(self) -> str:
        """Step i: the equilibrium equation of the dynamics, eq. (7)."""
        return "D x̄''(θ) = 0  (7)"

    def basis(self) -> tuple[Callable[[ArrayLike], FloatArray], Callable[[ArrayLike], FloatArray]]:
        """Step ii: a basis of the solutions of (7). D is invertible, so x̄'' = 0: (1, θ)."""

        def one(theta: ArrayLike) -> FloatArray:
            return np.ones_like(np.asarray(theta, dtype=float))[()]

        def identity(theta: ArrayLike) -> FloatArray:
            return np.asarray(theta, dtype=float)[()]

        return one, identity

    def component(self, offset: float, slope: float) -> CurveComponent:
        """Step iii: pick the coefficients of one coordinate, ``offset + slope θ``."""
        off = as_float_array("offset", offset)
        slp = as_float_array("slope", slope)
        if off.shape != () or slp.shape != ():
            raise ParameterError("`offset` and `slope` must be scalars")
        return CurveComponent(float(off), float(slp))

    def synthesize(self, first: CurveComponent, second: CurveComponent) -> LinearFormation:
        """Step iv: combine the two coordinates orthogonally into a target formation (8)."""
        return LinearFormation([[first.offset, first.slope], [second.offset, second.slope]])

    def leader_law(self, formation: LinearFormation, gain: ArrayLike) -> Any:
        """Step v: the leader's control law (9) for this formation and gain K."""
        from .model import ProportionalLeader

        return ProportionalLeader(gain=gain, formation=formation)


def design_formation(
    coefficients: ArrayLike, *, diffusion: ArrayLike, gain: ArrayLike
) -> tuple[LinearFormation, Any]:
    """Run steps i–v at once: return the formation (8) and the leader law (9).

    Parameters
    ----------
    coefficients : array_like, shape (2, 2)
        ``[[a1, a2], [a3, a4]]`` of eq. (8).
    diffusion : array_like
        D, two numbers or a symmetric positive definite 2×2 matrix.
    gain : array_like
        The leader gain K, two numbers (diagonal) or any 2×2 matrix.
    """
    design = FormationDesign(diffusion)
    coeffs = LinearFormation(coefficients).coefficients
    first = design.component(coeffs[0, 0], coeffs[0, 1])
    second = design.component(coeffs[1, 0], coeffs[1, 1])
    formation = design.synthesize(first, second)
    return formation, design.leader_law(formation, gain)
