r"""General parabolic networks: reaction, advection, boundary types, distributed inputs.

:class:`ParabolicNetwork` widens the paper's :class:`~continuum_ctrl.model.FormationNetwork`
to the class of issue 6, written in the error coordinates :math:`y = x - \bar x`:

.. math::

    y_t = D y_{\theta\theta} + B y_\theta + \Lambda y + b(\theta)\, w_d(t),

with the anchor θ = 0 Dirichlet (fixed at ``anchor``), Neumann (free) or Robin, and the
leader θ = 1 Neumann (the paper: :math:`y_\theta(1) = u + w`), Robin
(:math:`y_\theta(1) = -R_1 y(1) + u + w`) or Dirichlet (:math:`y(1) = u`, the leader
places itself). The leader law (13) closes the loop as :math:`u = -K y(1)` at a
Neumann/Robin leader and as :math:`u = 0` (the leader sits at :math:`\bar x(1)`) at a
Dirichlet one. The disturbance enters with the leader's flux (``"leader"``, the paper) or
in the PDE with the profile b(θ) (``"distributed"``). Outputs: the leader error, the L2
formation error, and weighted integrals :math:`\int_0^1 c(\theta) y\,d\theta`.

Every analysis reads the network through :meth:`ParabolicNetwork.operators` (the same
interface as the paper's chain), so spectrum, gains, LMIs and reports work unchanged.
With the defaults it is the paper's case (:attr:`ParabolicNetwork.is_paper_case`).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import as_matrix2, frozen_array
from .curves import CurvedFormation
from .discretize import Chain, Operators, ParabolicChainOperators
from .errors import FormationWarning, ParameterError
from .formation import LinearFormation
from .leaders import BacksteppingLeader, LawOperators, PILeader, law_summary
from .model import FormationNetwork
from .terms import DISTURBANCE_LOCATIONS, LEADER_BOUNDARIES, Boundary, OutputSpec, Profile

__all__ = ["ParabolicNetwork"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class ParabolicNetwork(FormationNetwork):
    r"""A continuum network :math:`x_t = D x_{\theta\theta} + B x_\theta + \Lambda x + b w_d`.

    Parameters
    ----------
    diffusion : array_like
        D, symmetric positive definite.
    gain : array_like, optional
        Leader gain K (law (13), u = −K y(1)); must be zero (the default) for a Dirichlet
        leader, whose position is the control.
    formation : LinearFormation, CurvedFormation or array_like, optional
        The target: a straight segment (coefficients, as for
        :class:`~continuum_ctrl.model.FormationNetwork`) or a
        :class:`~continuum_ctrl.curves.CurvedFormation` (issue 7). A curve carries its own
        D, B and Λ (it is an equilibrium of exactly that protocol): D must equal
        ``diffusion``; B and Λ are taken from the curve when not given, and refused when
        given and different.
    anchor
        As for :class:`~continuum_ctrl.model.FormationNetwork`.
    advection, reaction : array_like, optional
        B and Λ (two numbers = diagonal, or 2×2). Default 0 (the curve's with a curve).
    anchor_boundary, leader_boundary : Boundary or str
        The ends (default Dirichlet anchor, Neumann leader: the paper).
    disturbance_location : {"leader", "distributed"}
    disturbance_profile : Profile or spec
        b(θ) of a distributed disturbance (default constant 1); refused with "leader".
    outputs : sequence of OutputSpec or str, optional
        Default: leader error (unless the leader is Dirichlet) and formation error.
    scheme : {"chain", "spectral"}
        The discretisation :meth:`operators` builds: the N-agent chain, or
        Legendre–Gauss–Lobatto collocation of degree N (:mod:`continuum_ctrl.spectral`).
    anchor_leader : bool
        θ = 0 is a second leader (issue 7, item 3; chain scheme, free/Robin anchor): its
        agent applies the flux :math:`x_\theta(0) = R_0 (x(0) - \bar x(0)) + \bar x'(0)`,
        which in error coordinates is the Robin anchor :math:`y_\theta(0) = R_0 y(0)`
        (``anchor_boundary``), so any formation is an equilibrium, wherever x̄(0) is.
        Default False: a free/Robin anchor is uncontrolled and x̄ must meet its condition.
    leader_law : PILeader or BacksteppingLeader, optional
        A leader law other than the paper's (9) (None, the default: u = −K y(1)). A PI law
        needs a leader that measures y(1) (Neumann/Robin) and its K equal to ``gain``; the
        backstepping law a fixed (Dirichlet) anchor, a Neumann leader, no advection, the
        chain scheme, K = 0, and its D, Λ equal to the network's. :meth:`operators` then
        returns :class:`~continuum_ctrl.leaders.LawOperators` (the augmented loop).
    """

    advection: FloatArray
    reaction: FloatArray
    anchor_boundary: Boundary
    leader_boundary: Boundary
    disturbance_location: str
    disturbance_profile: Profile
    output_specs: tuple[OutputSpec, ...]
    scheme: str
    curve: CurvedFormation | None
    anchor_leader: bool
    leader_law: PILeader | BacksteppingLeader | None

    def __init__(
        self,
        diffusion: ArrayLike,
        gain: ArrayLike = (0.0, 0.0),
        formation: LinearFormation | CurvedFormation | ArrayLike | None = None,
        *,
        anchor: ArrayLike = (0.0, 0.0),
        advection: ArrayLike | None = None,
        reaction: ArrayLike | None = None,
        anchor_boundary: Boundary | str = "dirichlet",
        leader_boundary: Boundary | str = "neumann",
        disturbance_location: str = "leader",
        disturbance_profile: Profile | Any = None,
        outputs: Sequence[OutputSpec | str] | None = None,
        scheme: str = "chain",
        anchor_leader: bool = False,
        leader_law: PILeader | BacksteppingLeader | None = None,
    ) -> None:
        curve = formation if isinstance(formation, CurvedFormation) else None
        line = None if isinstance(formation, CurvedFormation) else formation
        super().__init__(diffusion, gain, line, anchor=anchor)
        advection, reaction = _curve_terms(curve, self.diffusion, advection, reaction)
        if scheme not in ("chain", "spectral"):
            raise ParameterError(f"`network.scheme` must be 'chain' or 'spectral', got {scheme!r}")
        anchor_b = _boundary(anchor_boundary, "anchor.boundary")
        leader_b = _boundary(leader_boundary, "leader.boundary")
        if leader_b.kind not in LEADER_BOUNDARIES:  # pragma: no cover - same set today
            raise ParameterError(f"`leader.boundary` must be one of {list(LEADER_BOUNDARIES)}")
        if leader_b.dirichlet and np.any(self.gain):
            raise ParameterError(
                f"`leader.K` = {self.gain.tolist()} has no effect with `leader.boundary` = "
                "'dirichlet': the leader's position is the control (u = 0 puts it at x̄(1)); "
                "leave K out"
            )
        if disturbance_location not in DISTURBANCE_LOCATIONS:
            raise ParameterError(
                f"`disturbance.location` must be one of {list(DISTURBANCE_LOCATIONS)}, "
                f"got {disturbance_location!r}"
            )
        if disturbance_location == "leader":
            if leader_b.dirichlet:
                raise ParameterError(
                    "`disturbance.location` = 'leader' is a flux disturbance "
                    "(y_θ(1) = … + w, Neumann/Robin only), but `leader.boundary` = "
                    "'dirichlet'; use location = 'distributed' or a Neumann/Robin leader"
                )
            if disturbance_profile is not None:
                raise ParameterError(
                    "`disturbance.profile` is only used with `disturbance.location` = "
                    "'distributed', got location = 'leader'"
                )
        profile = Profile(
            "constant" if disturbance_profile is None else disturbance_profile,
            name="disturbance.profile",
        )
        specs = _outputs(outputs, leader_b)
        if anchor_leader and (anchor_b.dirichlet or scheme != "chain"):
            raise ParameterError(
                "a second leader at θ = 0 (`anchor.fix` = 'lead') applies a flux: it needs "
                f"`anchor.boundary` = 'neumann' or 'robin' (robin = its gain K0) and the chain "
                f"scheme, got `anchor.boundary` = {anchor_b.kind!r}, `network.scheme` = "
                f"{scheme!r}"
            )
        object.__setattr__(
            self, "advection", frozen_array(as_matrix2("network.advection", advection))
        )
        object.__setattr__(
            self, "reaction", frozen_array(as_matrix2("network.reaction", reaction))
        )
        object.__setattr__(self, "anchor_boundary", anchor_b)
        object.__setattr__(self, "leader_boundary", leader_b)
        object.__setattr__(self, "disturbance_location", disturbance_location)
        object.__setattr__(self, "disturbance_profile", profile)
        object.__setattr__(self, "output_specs", specs)
        object.__setattr__(self, "scheme", scheme)
        object.__setattr__(self, "curve", curve)
        object.__setattr__(self, "anchor_leader", bool(anchor_leader))
        _check_law(self, leader_law)
        object.__setattr__(self, "leader_law", leader_law)
        if leader_law is not None and (curve is not None or anchor_leader):
            raise ParameterError(
                "`leader.law` = "
                f"{leader_law.to_dict()['law']!r} is not combined with a curved formation "
                "(`formation.family`) or a second leader at the anchor (`anchor.fix` = "
                "'lead') yet: use the proportional law (9) for those"
            )

    # -- the target formation (straight segment or curve) ---------------------------------
    @property
    def formation(self) -> LinearFormation | CurvedFormation:  # type: ignore[override]
        """The target x̄: the curve when one was given, else the straight segment (8)."""
        return self.curve if self.curve is not None else self.leader.formation

    @property
    def anchor_mismatch(self) -> bool:
        if self.anchor_leader:  # the second leader steers the anchor agent to x̄(0)
            return False
        if self.curve is None:
            return super().anchor_mismatch
        if not self.anchor_boundary.dirichlet:  # a free/Robin anchor has no position
            return False
        scale = max(1.0, self.curve.size())
        return bool(np.abs(self.anchor_offset).max() > 1e-12 * scale)

    def settled_formation(self) -> Any:
        """The equilibrium reached under the proportional law with w = 0 (see the base class);
        for a curve, :meth:`~continuum_ctrl.curves.CurvedFormation.settled` (Dirichlet
        anchor, Neumann leader only)."""
        if self.curve is None:
            return super().settled_formation()
        self._require_paper_ends("the settled curve")
        return self.curve.settled(self.anchor, self.gain)

    def settled_error(self) -> float:
        """‖x_settled − x̄‖ in L2(0, 1) (closed form for lines and curves alike)."""
        if self.curve is None:
            return super().settled_error()
        return self.settled_formation().l2_distance(self.curve)

    def check_anchor(self) -> None:
        """Warn (FormationWarning) when the anchor is off x̄(0), naming what is reached."""
        if self.curve is None:
            super().check_anchor()
            return
        if not self.anchor_mismatch:
            return
        try:
            err = f"it settles on a curve {self.settled_error():.4g} away from x̄ (L2)"
        except ParameterError as exc:
            err = f"the settled curve is not available ({exc})"
        warnings.warn(
            f"the anchor sits at {self.anchor.tolist()} but the {self.curve.family!r} formation "
            f"puts agent θ=0 at x̄(0) = {self.curve.offset.tolist()}; {err} (`anchor.fix` = "
            "'move' puts the anchor at x̄(0))",
            FormationWarning,
            stacklevel=3,
        )

    def _require_paper_ends(self, what: str) -> None:
        if self.anchor_boundary.kind != "dirichlet" or self.leader_boundary.kind != "neumann":
            raise ParameterError(
                f"{what} is derived for a Dirichlet anchor and a Neumann leader, got "
                f"`anchor.boundary` = {self.anchor_boundary.kind!r}, `leader.boundary` = "
                f"{self.leader_boundary.kind!r}"
            )

    def leader_feedforward(self) -> FloatArray:
        r"""The leader's feed-forward f in the positions' law (u_x = f − K (x(1) − x̄(1))).

        Neumann leader :math:`x_\theta(1) = u_x + w`: :math:`f = \bar x'(1)` (the paper's
        (9)); Robin :math:`x_\theta(1) = -R_1 x(1) + u_x + w`:
        :math:`f = \bar x'(1) + R_1 \bar x(1)`; Dirichlet :math:`x(1) = u_x`:
        :math:`f = \bar x(1)`. Each makes y = x − x̄ obey the error end condition.
        """
        f = self.formation
        slope = f.leader_slope if isinstance(f, CurvedFormation) else f.slope
        if self.leader_boundary.dirichlet:
            return np.asarray(f.at_leader, dtype=float)
        if self.leader_boundary.kind == "robin":
            return np.asarray(slope + self.leader_boundary.robin @ f.at_leader, dtype=float)
        return np.asarray(slope, dtype=float)

    def chain_residual(self, n_agents: int | Chain) -> FloatArray | None:
        r"""The forcing r that a curve leaves on the discretised chain (None for a line).

        A curve solves the PDE's equilibrium equation exactly, but not the chain's: in the
        positions :math:`\dot x = A x + E\,p + B(u_x + w)`, so in
        :math:`y = x - \bar x_h` (:math:`\bar x_h` the curve at the nodes)

        .. math:: \dot y = (A - BKC)\,y + B w + E\,(p - \bar x(0)) + r, \qquad
                  r = A\bar x_h + E\,\bar x(0) + B f,

        with f the leader's feed-forward (:meth:`leader_feedforward`). r is the local
        truncation error of the scheme on x̄ (O(h²) inside, O(h) in the ghost-node row of
        a flux end, which still gives an O(h²) steady error), so the chain settles O(h²)
        from the curve and the simulation reports that true error. On a straight line r
        is 0 in exact arithmetic; lines skip it, which keeps the paper's numbers
        bit-identical. A second leader at θ = 0 (``anchor_leader``) adds its feed-forward
        :math:`B_0 (\bar x'(0) - R_0 \bar x(0))` through the anchor's flux column B_0.
        """
        if self.curve is None and not self.anchor_leader:
            return None
        ops = self.operators(n_agents)
        # leader laws are refused with curves and a second leader (see __init__)
        assert not isinstance(ops, LawOperators)
        f = self.formation
        xbar = ops.join(f.position(ops.theta))
        r = ops.A @ xbar + ops.B @ self.leader_feedforward()
        if self.anchor_boundary.dirichlet:
            r = r + ops.E @ f.offset
        if self.anchor_leader:  # the second leader's feed-forward x̄'(0) − R0 x̄(0)
            assert isinstance(ops, ParabolicChainOperators)
            slope0 = f.start_slope if isinstance(f, CurvedFormation) else f.slope
            r = r + ops.B_anchor @ (slope0 - self.anchor_boundary.robin @ f.offset)
        return np.asarray(r, dtype=float)

    @property
    def is_paper_case(self) -> bool:
        """True when B = Λ = 0, Dirichlet anchor, Neumann leader, w at the leader, and the
        paper's two outputs: then every number equals the paper network's."""
        return (
            self.scheme == "chain"
            and self.curve is None
            and self.leader_law is None
            and not np.any(self.advection)
            and not np.any(self.reaction)
            and self.anchor_boundary.kind == "dirichlet"
            and self.leader_boundary.kind == "neumann"
            and self.disturbance_location == "leader"
            and tuple(o.to_dict() for o in self.output_specs)
            == ({"kind": "leader_error"}, {"kind": "formation_error"})
        )

    @property
    def outputs(self) -> tuple[OutputSpec, ...]:
        return self.output_specs

    def with_gain(self, gain: ArrayLike) -> ParabolicNetwork:
        """The same network (terms, ends, disturbance, outputs, scheme) under another K."""
        return self.replace(gain=gain)

    def replace(self, **changes: Any) -> ParabolicNetwork:
        """A copy with constructor arguments replaced (validated again)."""
        kwargs: dict[str, Any] = {
            "diffusion": self.diffusion,
            "gain": self.gain,
            "formation": self.formation,
            "anchor": self.anchor,
            "advection": self.advection,
            "reaction": self.reaction,
            "anchor_boundary": self.anchor_boundary,
            "leader_boundary": self.leader_boundary,
            "disturbance_location": self.disturbance_location,
            "disturbance_profile": self.disturbance_profile
            if self.disturbance_location == "distributed"
            else None,
            "outputs": self.output_specs,
            "scheme": self.scheme,
            "anchor_leader": self.anchor_leader,
            "leader_law": self.leader_law,
        }
        unknown = sorted(set(changes) - set(kwargs))
        if unknown:
            raise ParameterError(f"unknown network argument(s) {unknown}; valid: {sorted(kwargs)}")
        law = kwargs["leader_law"]
        if isinstance(law, PILeader) and "gain" in changes and "leader_law" not in changes:
            kwargs["leader_law"] = PILeader(changes["gain"], law.integral_gain)
        if isinstance(law, BacksteppingLeader) and "leader_law" not in changes:
            if "diffusion" in changes or "reaction" in changes:  # the kernel follows D, Λ
                kwargs["leader_law"] = BacksteppingLeader(
                    changes.get("diffusion", self.diffusion),
                    changes.get("reaction", self.reaction),
                    law.damping,
                )
        kwargs.update(changes)
        d, k = kwargs.pop("diffusion"), kwargs.pop("gain")
        return ParabolicNetwork(d, k, kwargs.pop("formation"), **kwargs)

    def operators(self, n_agents: int | Chain) -> Operators:
        """:class:`~continuum_ctrl.discretize.ParabolicChainOperators` on N agents, or
        :class:`~continuum_ctrl.spectral.SpectralOperators` of degree N."""
        cls: Any = ParabolicChainOperators
        if self.scheme == "spectral":
            from .spectral import SpectralOperators

            cls = SpectralOperators
        base = cls(
            n_agents,
            self.diffusion,
            advection=self.advection,
            reaction=self.reaction,
            anchor=self.anchor_boundary,
            leader=self.leader_boundary,
            disturbance_location=self.disturbance_location,
            disturbance_profile=self.disturbance_profile,
        )
        if self.leader_law is None:
            return base
        return LawOperators(base, self.leader_law)

    @property
    def leader_summary(self) -> dict[str, Any]:
        """The leader law and its gains (``law``, ``K``, ``K_I``, ``designed_decay_rate``…)."""
        return law_summary(self.leader_law, self.gain)

    def check_grid(self, n_agents: int) -> None:
        """Refuse profiles whose sample count does not fit N agents (naming the key)."""
        if self.scheme == "spectral":
            self.operators(n_agents)  # the spectral scheme refuses samples and large N
            for o in self.output_specs:
                if o.weight is not None and o.weight.polynomial is None:
                    raise ParameterError(
                        f"`outputs.{o.name}.weight` samples sit on the chain's grid; the "
                        "spectral scheme needs 'constant', 'theta' or a number"
                    )
            return
        if self.disturbance_location == "distributed":
            self.disturbance_profile.check_grid(n_agents, "disturbance.profile")
        for o in self.output_specs:
            if o.weight is not None:
                o.weight.check_grid(n_agents, f"outputs.{o.name}.weight")

    def equilibrium_residual(self) -> float:
        r"""How far x̄ is from an equilibrium of the PDE (0 when the error model is exact).

        The error coordinates assume that x̄ solves the PDE and the non-controlled end
        conditions. A curve solves the PDE's equilibrium equation by construction (its D, B,
        Λ are the network's); a free/Robin anchor needs :math:`\bar x'(0) = R_0\,\bar x(0)`.
        For :math:`\bar x = a + c\theta`,
        :math:`D\bar x'' + B\bar x' + \Lambda\bar x = Bc + \Lambda a + \Lambda c\,\theta`
        must vanish, and a free/Robin anchor needs :math:`c = R_0\,\bar x(0)`. (The
        leader's feed-forward absorbs its own end condition; a Dirichlet anchor's offset
        is carried as an affine term.)
        """
        if self.curve is not None:
            if self.anchor_boundary.dirichlet or self.anchor_leader:
                return 0.0
            gap = self.curve.start_slope - self.anchor_boundary.robin @ self.curve.offset
            return float(np.abs(gap).max())
        a, c = self.leader.formation.offset, self.leader.formation.slope
        res = [self.advection @ c + self.reaction @ a, self.reaction @ c]
        if not self.anchor_boundary.dirichlet and not self.anchor_leader:
            res.append(c - self.anchor_boundary.robin @ a)
        return float(max(np.abs(r).max() for r in res))

    def to_dict(self) -> dict[str, Any]:
        out = super().to_dict()
        out.update(
            {
                "advection": self.advection.tolist(),
                "reaction": self.reaction.tolist(),
                "anchor_boundary": self.anchor_boundary.to_dict(),
                "leader_boundary": self.leader_boundary.to_dict(),
                "disturbance": self.disturbance_spec(),
                "outputs": [o.to_dict() for o in self.output_specs],
            }
        )
        if self.anchor_leader:
            out["anchor_leader"] = True
        if self.leader_law is not None:  # the paper's law keeps its dictionary unchanged
            out["leader_law"] = self.leader_summary
        return out

    def disturbance_spec(self) -> dict[str, Any]:
        """The spatial part of the disturbance in the scenario file's keys."""
        if self.disturbance_location == "leader":
            return {"location": "leader"}
        return {"location": "distributed", "profile": self.disturbance_profile.to_json()}


def _curve_terms(
    curve: CurvedFormation | None,
    diffusion: FloatArray,
    advection: ArrayLike | None,
    reaction: ArrayLike | None,
) -> tuple[ArrayLike, ArrayLike]:
    """B and Λ of the network: the curve's (refusing given ones that differ), else 0."""
    if curve is None:
        return (
            (0.0, 0.0) if advection is None else advection,
            (0.0, 0.0) if reaction is None else reaction,
        )
    if not np.allclose(diffusion, curve.diffusion, rtol=1e-12, atol=0.0):
        raise ParameterError(
            f"`network.D` = {diffusion.tolist()} differs from the D = "
            f"{curve.diffusion.tolist()} the {curve.family!r} formation was designed for "
            "(`formation.family`); build the curve with the network's D"
        )
    out = []
    for key, given, own in (
        ("network.advection", advection, curve.advection),
        ("network.reaction", reaction, curve.reaction),
    ):
        if given is not None:
            g = as_matrix2(key, given)
            scale = max(1.0, float(np.abs(own).max()))
            if not np.allclose(g, own, rtol=1e-12, atol=1e-14 * scale):
                raise ParameterError(
                    f"`{key}` = {g.tolist()} does not match the {curve.family!r} formation "
                    f"(`formation.family`), which is an equilibrium only with {own.tolist()}; "
                    f"leave `{key}` out to take it from the curve"
                )
        out.append(own)
    return out[0], out[1]
def _check_law(net: ParabolicNetwork, law: Any) -> None:
    """Refuse a leader law the network cannot carry, naming the scenario key."""
    if law is None:
        return
    if isinstance(law, PILeader):
        if net.leader_boundary.dirichlet:
            raise ParameterError(
                "`leader.law` = 'pi' integrates the leader's error y(1), which a Dirichlet "
                "leader prescribes (`leader.boundary` = 'dirichlet'); use a Neumann/Robin leader"
            )
        if not np.array_equal(law.gain, net.gain):
            raise ParameterError(
                f"the PI law's K = {law.gain.tolist()} must equal `leader.K` = {net.gain.tolist()}"
            )
        return
    if isinstance(law, BacksteppingLeader):
        checks = [
            (
                net.leader_boundary.kind == "neumann",
                "`leader.boundary`",
                f"must be 'neumann' (the kernel targets y_θ(1) = u + w), got "
                f"{net.leader_boundary.kind!r}",
            ),
            (
                net.anchor_boundary.dirichlet,
                "`anchor.boundary`",
                f"must be 'dirichlet' (the kernel has k(θ, 0) = 0 for y(0) fixed), got "
                f"{net.anchor_boundary.kind!r}",
            ),
            (
                not np.any(net.advection),
                "`network.advection`",
                f"must be 0 (the kernel is for y_t = D y_θθ + Λ y), got {net.advection.tolist()}",
            ),
            (
                net.scheme == "chain",
                "`network.scheme`",
                f"must be 'chain' (the law's integral is the chain's trapezoid rule), got "
                f"{net.scheme!r}",
            ),
            (
                not np.any(net.gain),
                "`leader.K`",
                f"is not used by the backstepping law (its gains are the kernel's); leave it "
                f"out, got {net.gain.tolist()}",
            ),
            (
                np.array_equal(law.diffusion, net.diffusion)
                and np.array_equal(law.reaction, net.reaction),
                "`network.D`/`network.reaction`",
                "must be the ones the backstepping kernel was designed for",
            ),
        ]
        for ok, key, what in checks:
            if not ok:
                raise ParameterError(f"`leader.law` = 'backstepping': {key} {what}")
        return
    raise ParameterError(
        f"`leader_law` must be a PILeader, a BacksteppingLeader or None (the paper's law), "
        f"got {type(law).__name__}"
    )


def _boundary(value: Boundary | str, name: str) -> Boundary:
    if isinstance(value, Boundary):
        return value
    return Boundary(value, name=name)


def _outputs(
    outputs: Sequence[OutputSpec | str] | None, leader: Boundary
) -> tuple[OutputSpec, ...]:
    if outputs is None:
        kinds = ("formation_error",) if leader.dirichlet else ("leader_error", "formation_error")
        return tuple(OutputSpec(k) for k in kinds)
    if isinstance(outputs, (str, OutputSpec)):
        outputs = [outputs]
    specs = tuple(o if isinstance(o, OutputSpec) else OutputSpec(o) for o in outputs)
    if not specs:
        raise ParameterError("`outputs` must list at least one output")
    names = [o.name for o in specs]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ParameterError(
            f"`outputs` names must be unique (gains are keyed 'w->NAME'), {dup} repeats; "
            "give each a `name`"
        )
    if leader.dirichlet and any(o.kind == "leader_error" for o in specs):
        raise ParameterError(
            "`outputs` kind = 'leader_error' is not available with `leader.boundary` = "
            "'dirichlet': the leader's position is prescribed (y(1) = u), not a state"
        )
    return specs
