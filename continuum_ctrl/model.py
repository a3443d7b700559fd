r"""The continuum network: diffusion protocol, anchor, leader law and target formation.

The swarm (Qian & Cui 2023, eqs. (1)–(4), (9)) is

.. math::

    x_t = D x_{\theta\theta}, \qquad x(0, t) = p_{\mathrm{anchor}}, \qquad
    x_\theta(1, t) = u(t) + w(t),

with the leader law (9) :math:`u = -K x(1,t) + K \bar x(1) + \bar x'(1)`. In the error
:math:`y = x - \bar x` this is (10)–(13): :math:`y_t = D y_{\theta\theta}`,
:math:`y(0,t) = p_{\mathrm{anchor}} - \bar x(0)`, :math:`y_\theta(1,t) = -K y(1,t) + w`.
The paper takes :math:`p_{\mathrm{anchor}} = 0` and then needs :math:`\bar x(0) = 0`
(``a1 = a3 = 0``); otherwise the swarm settles on the line given by
:meth:`FormationNetwork.settled_formation`.
"""

from __future__ import annotations

import copy
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import as_matrix2, as_spd_matrix2, as_vector2, frozen_array
from .discretize import Chain, ChainOperators, Operators
from .errors import FormationWarning, ParameterError
from .formation import LinearFormation
from .terms import OutputSpec

__all__ = ["FormationNetwork", "ProportionalLeader"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class ProportionalLeader:
    r"""The paper's leader law (9): :math:`u = -K x(1,t) + K\bar x(1) + \bar x'(1)`.

    In error coordinates it is the boundary feedback (13), :math:`U = -K y(1, t)`.

    Parameters
    ----------
    gain : array_like
        K: two numbers (a diagonal gain) or any real 2×2 matrix.
    formation : LinearFormation, optional
        The target formation; default the rendezvous at the origin.
    """

    gain: FloatArray
    formation: LinearFormation

    def __init__(self, gain: ArrayLike, formation: LinearFormation | None = None) -> None:
        object.__setattr__(self, "gain", frozen_array(as_matrix2("gain", gain)))
        if formation is None:
            formation = LinearFormation.zero()
        if not isinstance(formation, LinearFormation):
            raise ParameterError(
                f"`formation` must be a LinearFormation, got {type(formation).__name__}"
            )
        object.__setattr__(self, "formation", formation)

    @property
    def feedforward(self) -> FloatArray:
        r"""The constant part of (9): :math:`K\bar x(1) + \bar x'(1)`."""
        return self.gain @ self.formation.at_leader + self.formation.slope

    def control(self, leader_position: ArrayLike) -> FloatArray:
        """The leader's control u for leader positions of shape (..., 2), eq. (9)."""
        x1 = np.asarray(leader_position, dtype=float)
        return -(x1 @ self.gain.T) + self.feedforward

    def to_dict(self) -> dict[str, Any]:
        return {"law": "proportional (9)", "K": self.gain.tolist()}


@dataclass(frozen=True, eq=False)
class FormationNetwork:
    r"""A continuum of mobile sensors with an anchor at θ = 0 and a leader at θ = 1.

    Parameters
    ----------
    diffusion : array_like
        D of the protocol :math:`v = D x_{\theta\theta}` (2): two positive numbers
        (diagonal) or a symmetric positive definite 2×2 matrix.
    gain : array_like
        Leader gain K of law (9): two numbers or any 2×2 matrix.
    formation : LinearFormation or array_like, optional
        The target formation (8), or its coefficients ``[[a1, a2], [a3, a4]]``.
        Default: rendezvous at the origin.
    anchor : array_like, optional
        Position of the anchor agent θ = 0 (the paper: the origin).
    """

    diffusion: FloatArray
    leader: ProportionalLeader
    anchor: FloatArray

    def __init__(
        self,
        diffusion: ArrayLike,
        gain: ArrayLike,
        formation: LinearFormation | ArrayLike | None = None,
        *,
        anchor: ArrayLike = (0.0, 0.0),
    ) -> None:
        if formation is not None and not isinstance(formation, LinearFormation):
            formation = LinearFormation(formation)
        object.__setattr__(self, "diffusion", frozen_array(as_spd_matrix2("diffusion", diffusion)))
        object.__setattr__(self, "leader", ProportionalLeader(gain, formation))
        object.__setattr__(self, "anchor", frozen_array(as_vector2("anchor", anchor)))

    # -- the discretisation and the measured channels ---------------------------------
    @property
    def is_paper_case(self) -> bool:
        """True for the paper's system (10)–(13); :class:`ParabolicNetwork` may be wider."""
        return True

    @property
    def outputs(self) -> tuple[OutputSpec, ...]:
        """Measured outputs: the leader error and the L2 formation error."""
        return (OutputSpec("leader_error"), OutputSpec("formation_error"))

    @property
    def channels(self) -> tuple[str, ...]:
        """Closed-loop channels ``"w->NAME"``, one per output."""
        return tuple(o.channel for o in self.outputs)

    def output(self, channel: str) -> OutputSpec:
        """The output of a channel ``"w->NAME"`` (ParameterError naming the valid ones)."""
        for o in self.outputs:
            if o.channel == channel:
                return o
        raise ParameterError(f"`channel` must be one of {list(self.channels)}, got {channel!r}")

    def operators(self, n_agents: int | Chain) -> Operators:
        """The chain operators of this network on N agents."""
        return ChainOperators(n_agents, self.diffusion)

    def with_gain(self, gain: ArrayLike) -> FormationNetwork:
        """The same network under another leader gain K."""
        return FormationNetwork(self.diffusion, gain, self.formation, anchor=self.anchor)

    # -- convenience accessors -------------------------------------------------------
    @property
    def gain(self) -> FloatArray:
        """The leader gain K."""
        return self.leader.gain

    @property
    def formation(self) -> LinearFormation:
        """The target formation x̄."""
        return self.leader.formation

    @property
    def anchor_offset(self) -> FloatArray:
        """``anchor − x̄(0)``: the Dirichlet value of the error y at θ = 0 (zero in the paper)."""
        return self.anchor - self.formation.offset

    @property
    def anchor_mismatch(self) -> bool:
        """True when the anchor does not sit at x̄(0), so x̄ is not an equilibrium."""
        scale = max(1.0, float(np.abs(self.formation.coefficients).max()))
        return bool(np.abs(self.anchor_offset).max() > 1e-12 * scale)

    def settled_formation(self) -> LinearFormation:
        r"""The line the swarm settles on under law (9) with w = 0.

        The equilibrium solves :math:`x'' = 0`, :math:`x(0) = p`,
        :math:`x'(1) = -K x(1) + K\bar x(1) + \bar x'(1)`, so :math:`x = p + \theta c` with

        .. math:: (I + K) c = (I + K)\,\bar x' + K(\bar x(0) - p).

        It equals x̄ exactly when the anchor sits at x̄(0). The same line is the equilibrium
        of the chain discretisation (finite differences are exact on straight lines).

        Raises
        ------
        ParameterError
            If I + K is singular (then there is no unique equilibrium).
        """
        k = self.gain
        ik = np.eye(2) + k
        if abs(np.linalg.det(ik)) < 1e-12 * max(1.0, float(np.abs(ik).max()) ** 2):
            raise ParameterError(
                f"`gain` K = {k.tolist()} makes I + K singular: no unique equilibrium"
            )
        rhs = ik @ self.formation.slope + k @ (self.formation.offset - self.anchor)
        slope = np.linalg.solve(ik, rhs)
        return LinearFormation(np.column_stack([self.anchor, slope]))

    def check_anchor(self) -> None:
        """Warn (FormationWarning) when the anchor and x̄(0) disagree, naming the line reached."""
        if not self.anchor_mismatch:
            return
        try:
            line = self.settled_formation().coefficients.tolist()
            where = f"the swarm settles on the line with coefficients {line} instead"
        except ParameterError:
            where = "and I + K is singular, so there is no unique equilibrium"
        warnings.warn(
            f"the anchor sits at {self.anchor.tolist()} but the formation puts agent θ=0 at "
            f"x̄(0) = {self.formation.offset.tolist()} (a1, a3 must match the anchor); "
            f"{where}",
            FormationWarning,
            stacklevel=3,
        )

    def settled_error(self) -> float:
        r"""‖x_settled − x̄‖ in L2(0, 1): the formation error the anchor offset leaves.

        Both lines are straight, so with :math:`e(	heta) = e_0 + e_1	heta` the integral is
        :math:`\int_0^1 |e|^2 d	heta = |e_0|^2 + e_0\cdot e_1 + |e_1|^2/3` (zero when the
        anchor sits at x̄(0)).
        """
        settled = self.settled_formation()
        e0 = settled.offset - self.formation.offset
        e1 = settled.slope - self.formation.slope
        square = float(e0 @ e0 + e0 @ e1 + e1 @ e1 / 3.0)
        return float(np.sqrt(max(square, 0.0)))

    def with_anchor_at_formation(self) -> FormationNetwork:
        """The anchor-offset fix: the same network with the anchor moved to x̄(0), so the
        swarm settles on x̄ itself (:meth:`settled_error` is 0)."""
        moved = copy.copy(self)
        object.__setattr__(moved, "anchor", frozen_array(self.formation.offset))
        return moved

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "D": self.diffusion.tolist(),
            "K": self.gain.tolist(),
            "formation": self.formation.to_dict(),
            "anchor": self.anchor.tolist(),
            "anchor_mismatch": self.anchor_mismatch,
        }
        if self.anchor_mismatch:
            try:
                out["settled_formation"] = self.settled_formation().to_dict()
            except ParameterError:
                out["settled_formation"] = None
        return out
