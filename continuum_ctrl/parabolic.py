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

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import as_matrix2, frozen_array
from .discretize import Chain, Operators, ParabolicChainOperators
from .errors import ParameterError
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
    formation, anchor
        As for :class:`~continuum_ctrl.model.FormationNetwork`.
    advection, reaction : array_like
        B and Λ (two numbers = diagonal, or 2×2). Default 0.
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
    leader_law: PILeader | BacksteppingLeader | None

    def __init__(
        self,
        diffusion: ArrayLike,
        gain: ArrayLike = (0.0, 0.0),
        formation: LinearFormation | ArrayLike | None = None,
        *,
        anchor: ArrayLike = (0.0, 0.0),
        advection: ArrayLike = (0.0, 0.0),
        reaction: ArrayLike = (0.0, 0.0),
        anchor_boundary: Boundary | str = "dirichlet",
        leader_boundary: Boundary | str = "neumann",
        disturbance_location: str = "leader",
        disturbance_profile: Profile | Any = None,
        outputs: Sequence[OutputSpec | str] | None = None,
        scheme: str = "chain",
        leader_law: PILeader | BacksteppingLeader | None = None,
    ) -> None:
        super().__init__(diffusion, gain, formation, anchor=anchor)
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
        _check_law(self, leader_law)
        object.__setattr__(self, "leader_law", leader_law)

    @property
    def is_paper_case(self) -> bool:
        """True when B = Λ = 0, Dirichlet anchor, Neumann leader, w at the leader, and the
        paper's two outputs: then every number equals the paper network's."""
        return (
            self.scheme == "chain"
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
        conditions: for :math:`\bar x = a + c\theta`,
        :math:`D\bar x'' + B\bar x' + \Lambda\bar x = Bc + \Lambda a + \Lambda c\,\theta`
        must vanish, and a free/Robin anchor needs :math:`c = R_0\,\bar x(0)`. (The
        leader's feed-forward absorbs its own end condition; a Dirichlet anchor's offset
        is carried as an affine term.)
        """
        a, c = self.formation.offset, self.formation.slope
        res = [self.advection @ c + self.reaction @ a, self.reaction @ c]
        if not self.anchor_boundary.dirichlet:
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
        if self.leader_law is not None:  # the paper's law keeps its dictionary unchanged
            out["leader_law"] = self.leader_summary
        return out

    def disturbance_spec(self) -> dict[str, Any]:
        """The spatial part of the disturbance in the scenario file's keys."""
        if self.disturbance_location == "leader":
            return {"location": "leader"}
        return {"location": "distributed", "profile": self.disturbance_profile.to_json()}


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
