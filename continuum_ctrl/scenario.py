"""Scenario files (TOML) and the :class:`Scenario` entry point.

Every key has a default; an empty file is the paper's first example (§5): 10 agents,
D = 0.015 I, K = diag(5, 8), w(t) = [e^{−t/2}, 1/(2t+1)], x₀ ~ N(0, 1), t ∈ [0, 40]. The
paper does not print its formation coefficients; the default is the straight segment
x̄(θ) = (θ, θ/2) from the anchor at the origin (a1 = a3 = 0, as the anchor requires).

Files are parsed with the standard library's ``tomllib`` and never evaluated. Unknown or
misspelt keys are refused with the closest valid key.

.. code-block:: toml

    [network]
    n_agents = 10
    D = [0.015, 0.015]        # two numbers = diagonal, or [[d11, d12], [d21, d22]]
    scheme = "chain"          # "chain" (N agents) | "spectral" (LGL collocation, degree N)
    reaction = [0.0, 0.0]     # Λ in x_t = D x_θθ + B x_θ + Λ x + b(θ) w_d (issue 6)
    advection = [0.0, 0.0]    # B

    [anchor]
    position = [0.0, 0.0]
    boundary = "dirichlet"    # "dirichlet" (fixed) | "neumann" (free) | "robin" (+ robin = R0)
    fix = "none"              # "none" | "move": put the anchor at x̄(0) (issue 7, item 3)
                              # | "lead": θ = 0 is a second leader (boundary = "robin" with
                              # robin = K0, or "neumann"): x_θ(0) = K0 (x(0) − x̄(0)) + x̄'(0);
                              # the report shows the error the requested position leaves

    [leader]
    K = [5.0, 8.0]            # two numbers = diagonal, or a 2x2 matrix
    boundary = "neumann"      # "neumann" | "robin" (+ robin = R1) | "dirichlet" (no K)
    law = "proportional"      # "proportional" (9) | "pi" (+ K_I) | "backstepping" (+ damping)
    K_I = [0.5, 1.0]          # pi only: u = -K y(1) - K_I ∫ y(1) dt (two numbers or 2x2)
    damping = 0.1             # backstepping only: c >= 0 (one or two numbers); no K; needs a
                              # Dirichlet anchor, Neumann leader, no advection, diagonal D, Λ;
                              # designed decay rate min_j c_j + d_j π²/4

    [formation]
    coefficients = [[0.0, 1.0], [0.0, 0.5]]   # [[a1, a2], [a3, a4]], eq. (8)
    family = "line"           # curved formations (issue 7; continuum_ctrl.curves), each with
                              # its keys; B and Λ come from the curve (given ones must match):
    # "arc":        radius, angle (rad), start_angle = 0, ratio = 1   (Λ = α² D)
    # "sinusoid":   amplitude = [A1, A2], frequency, phase = [0, 0]   (Λ = ω² D)
    # "modulated":  amplitude, growth, frequency, phase               (B = −2σD, Λ = (σ²+ω²)D)
    # "hyperbolic": rate, cosh_part = [a1, a2], sinh_part = [b1, b2]  (Λ = −κ² D)

    [disturbance]
    kind = "paper"            # "paper" | "none" | "constant" | "step" | "sine"
    location = "leader"       # "leader" (flux at θ = 1) | "distributed" (b(θ) w_d in the PDE)
    profile = "constant"      # b(θ), distributed only: "constant" | "theta" | c | [b_0..b_N]

    [[outputs]]               # default: leader_error (unless Dirichlet leader), formation_error
    kind = "integral"         # "leader_error" | "formation_error" | "integral"
    weight = "constant"       # c(θ) of ∫ c(θ) y dθ, integral only (same forms as profile)
    name = "mean"             # optional: gains are keyed "w->NAME" (default: the kind)

    [simulation]
    t_final = 40.0
    samples = 401
    method = "auto"           # "auto" | "exact" | "radau"
    initial = { kind = "gaussian", seed = 0, std = 1.0 }
"""

from __future__ import annotations

import difflib
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ._validate import as_int, as_positive_float
from .discretize import Chain
from .disturbances import Disturbance, disturbance_from_spec
from .errors import ParameterError, ScenarioError
from .formation import LinearFormation
from .model import FormationNetwork
from .plant import (
    DEFAULT_MAX_DENSE_BYTES,
    SparseStateSpace,
    closed_loop,
    interconnected_closed_loop,
    open_loop,
)
from .simulate import MAX_RESULT_BYTES, SimulationResult, gaussian_positions, simulate

if TYPE_CHECKING:
    import control

__all__ = ["PAPER_FORMATION", "InitialCondition", "Scenario"]

FloatArray = NDArray[np.float64]

PAPER_FORMATION = ((0.0, 1.0), (0.0, 0.5))
"""Default formation coefficients [[a1, a2], [a3, a4]] (the paper does not print its own)."""

_SCHEMA: dict[str, dict[str, Any]] = {
    "network": {"n_agents": 10, "D": [0.015, 0.015], "scheme": "chain"},
    "anchor": {"position": [0.0, 0.0]},
    "leader": {"K": [5.0, 8.0]},
    "formation": {"coefficients": [list(r) for r in PAPER_FORMATION]},
    "disturbance": {"kind": "paper"},
    "simulation": {
        "t_final": 40.0,
        "samples": 401,
        "method": "auto",
        "initial": {"kind": "gaussian", "seed": 0, "std": 1.0, "mean": 0.0},
    },
}
_DISTURBANCE_KEYS = {"kind", "value", "time", "amplitude", "frequency", "phase"}
_GENERAL_DEFAULTS: dict[str, dict[str, Any]] = {
    "network": {"reaction": [0.0, 0.0], "advection": [0.0, 0.0]},
    "anchor": {"boundary": "dirichlet"},
    "leader": {"boundary": "neumann"},
    "disturbance": {"location": "leader"},
}
"""Keys of the general parabolic class (issue 6) and their defaults (the paper's case)."""
_CURVE_KEYS = {
    "arc": {"radius", "angle", "start_angle", "ratio"},
    "sinusoid": {"amplitude", "frequency", "phase"},
    "modulated": {"amplitude", "growth", "frequency", "phase"},
    "hyperbolic": {"rate", "cosh_part", "sinh_part"},
}
"""Keys of each curved family of ``[formation] family`` (issue 7)."""
ANCHOR_FIXES = ("none", "move", "lead")
_GENERAL_OPTIONAL = {
    "anchor": {"robin"},
    "leader": {"robin", "law", "K_I", "damping"},
    "disturbance": {"profile"},
    "formation": {"family"} | set().union(*_CURVE_KEYS.values()),
}
"""Keys of the general class without a default (they need a non-default companion)."""
_OUTPUT_KEYS = {"kind", "weight", "name"}
_INITIAL_KINDS = {"gaussian": {"seed", "std", "mean"}, "zero": set(), "formation": set()}
SCHEMES = ("chain", "spectral")

MAX_T_FINAL = 1e12
"""Largest ``simulation.t_final``: far beyond the settling times of practical scenarios
(the paper's settles in about 40 time units), and small enough that a float64 output grid
and its figures keep their resolution."""


def _suggest(key: object, options: list[str]) -> str:
    lower = {o.lower(): o for o in options}
    close = difflib.get_close_matches(str(key).lower(), list(lower), n=1)
    return f" (did you mean {lower[close[0]]!r}?)" if close else ""


def _check_keys(table: Mapping[str, Any], allowed: set[str], where: str) -> None:
    for key in table:
        if not isinstance(key, str) or key not in allowed:
            raise ScenarioError(
                f"unknown key `{where}{key}`{_suggest(key, sorted(allowed))}; "
                f"valid keys: {sorted(allowed)}"
            )


@dataclass(frozen=True)
class InitialCondition:
    """How x₀ is made: ``gaussian`` (seeded N(mean, std²), the paper), ``zero``, ``formation``."""

    kind: str = "gaussian"
    seed: int | None = 0
    std: float = 1.0
    mean: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.kind, str) or self.kind not in _INITIAL_KINDS:
            raise ScenarioError(
                f"`simulation.initial.kind` must be one of {sorted(_INITIAL_KINDS)}, "
                f"got {self.kind!r}"
            )
        if self.seed is not None:
            object.__setattr__(
                self, "seed", as_int("simulation.initial.seed", self.seed, minimum=0)
            )
        object.__setattr__(
            self, "std", as_positive_float("simulation.initial.std", self.std, allow_zero=True)
        )
        if isinstance(self.mean, bool) or not isinstance(self.mean, (int, float)):
            raise ScenarioError(f"`simulation.initial.mean` must be a number, got {self.mean!r}")
        if not np.isfinite(self.mean):
            raise ScenarioError(f"`simulation.initial.mean` must be finite, got {self.mean!r}")

    def positions(self, network: FormationNetwork, chain: Chain) -> FloatArray:
        """x₀ of the moving agents (the chain's state nodes: agents 1..N in the paper)."""
        ops = network.operators(chain)
        if self.kind == "gaussian":  # (a Dirichlet–Dirichlet chain of N = 2 moves one agent)
            m = ops.n_nodes
            x0 = gaussian_positions(max(m, 2), seed=self.seed, mean=self.mean, std=self.std)
            return x0[:m]  # the first m rows of the same seeded stream
        if self.kind == "zero":
            return np.zeros((ops.n_nodes, 2))
        return network.formation.position(ops.theta)

    def to_dict(self) -> dict[str, Any]:
        if self.kind == "gaussian":
            return {"kind": self.kind, "seed": self.seed, "std": self.std, "mean": self.mean}
        return {"kind": self.kind}


@dataclass(frozen=True, eq=False)
class Scenario:
    """A complete, validated experiment: network, leader, formation, disturbance, simulation.

    ``Scenario()`` is the paper's first example; :meth:`from_toml` reads a scenario file.

    Parameters
    ----------
    network : FormationNetwork
    n_agents : int
        Agents N in the chain (the leader included, the anchor not).
    disturbance : Disturbance
    t_final : float
    samples : int
        Output times ``linspace(0, t_final, samples)``.
    initial : InitialCondition
    method : str
        Integrator name for :meth:`simulate`.
    scheme : str
        Discretisation (``"chain"``).
    name : str
        A label used in reports and figure titles.
    """

    network: FormationNetwork = field(
        default_factory=lambda: FormationNetwork([0.015, 0.015], [5.0, 8.0], PAPER_FORMATION)
    )
    n_agents: int = 10
    disturbance: Disturbance = field(default_factory=lambda: disturbance_from_spec({}))
    t_final: float = 40.0
    samples: int = 401
    initial: InitialCondition = field(default_factory=InitialCondition)
    method: str = "auto"
    scheme: str = "chain"
    name: str = "paper"
    anchor_fix: str = "none"
    requested_anchor: FloatArray | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.network, FormationNetwork):
            raise ParameterError(
                f"`network` must be a FormationNetwork, got {type(self.network).__name__}"
            )
        object.__setattr__(self, "n_agents", Chain(self.n_agents).n_agents)
        if not isinstance(self.disturbance, Disturbance):
            raise ParameterError(
                f"`disturbance` must be a Disturbance, got {type(self.disturbance).__name__}"
            )
        object.__setattr__(self, "t_final", as_positive_float("t_final", self.t_final))
        if self.t_final > MAX_T_FINAL:
            raise ParameterError(
                f"`t_final` must be at most {MAX_T_FINAL:g} (model time units), got "
                f"{self.t_final:g}: beyond that the output grid and its figures lose "
                "float64 resolution"
            )
        object.__setattr__(self, "samples", as_int("samples", self.samples, minimum=2))
        if self.scheme not in SCHEMES:
            raise ParameterError(f"`scheme` must be one of {list(SCHEMES)}, got {self.scheme!r}")
        if getattr(self.network, "scheme", "chain") != self.scheme:
            object.__setattr__(self, "network", _with_scheme(self.network, self.scheme))
        check_grid = getattr(self.network, "check_grid", None)
        if check_grid is not None:  # profiles sampled on the grid must fit N
            check_grid(self.n_agents)
        if self.method not in ("auto", "exact", "radau"):
            raise ParameterError(
                f"`method` must be 'auto', 'exact' or 'radau', got {self.method!r}"
            )
        if self.anchor_fix not in ANCHOR_FIXES:
            raise ParameterError(
                f"`anchor.fix` must be one of {list(ANCHOR_FIXES)}, got {self.anchor_fix!r}"
            )
        if self.anchor_fix == "move":
            if self.requested_anchor is None:
                object.__setattr__(self, "requested_anchor", np.array(self.network.anchor))
            boundary = getattr(self.network, "anchor_boundary", None)
            if boundary is not None and boundary.kind != "dirichlet":
                raise ParameterError(
                    "`anchor.fix` = 'move' moves a fixed (Dirichlet) anchor to x̄(0); "
                    "`anchor.boundary` is not 'dirichlet'"
                )
            object.__setattr__(self, "network", self.network.with_anchor_at_formation())
        elif self.anchor_fix == "lead":
            if self.requested_anchor is None:
                object.__setattr__(self, "requested_anchor", np.array(self.network.anchor))
            replace_net = getattr(self.network, "replace", None)
            if replace_net is None:
                raise ParameterError(
                    "`anchor.fix` = 'lead' makes θ = 0 a second leader applying a flux: set "
                    "`anchor.boundary` = 'robin' (robin = its gain K0) or 'neumann'"
                )
            object.__setattr__(self, "network", replace_net(anchor_leader=True))
        elif self.requested_anchor is not None:
            raise ParameterError(
                "`requested_anchor` is only used with `anchor_fix` = 'move' or 'lead'"
            )

    # -- construction ---------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, name: str = "scenario") -> Scenario:
        """Build from a mapping with the TOML file's layout (all keys optional)."""
        if not isinstance(data, Mapping):
            raise ScenarioError(f"a scenario must be a table, got {type(data).__name__}")
        if "name" in data:  # as written by to_dict()
            if not isinstance(data["name"], str):
                raise ScenarioError(f"`name` must be a string, got {data['name']!r}")
            name = data["name"]
            data = {k: v for k, v in data.items() if k != "name"}
        _check_keys(data, {*_SCHEMA, "outputs"}, "")
        data, anchor_fix = _split_plain_options(data)
        tables: dict[str, dict[str, Any]] = {}
        general: dict[str, dict[str, Any]] = {}
        for section, defaults in _SCHEMA.items():
            given = data.get(section, {})
            if not isinstance(given, Mapping):
                raise ScenarioError(f"`{section}` must be a table, got {given!r}")
            extra = {*_GENERAL_DEFAULTS.get(section, {}), *_GENERAL_OPTIONAL.get(section, set())}
            allowed = _DISTURBANCE_KEYS if section == "disturbance" else set(defaults)
            _check_keys(given, allowed | extra, f"{section}.")
            tables[section] = {**defaults, **{k: v for k, v in given.items() if k not in extra}}
            general[section] = {k: v for k, v in given.items() if k in extra}
        outputs = data.get("outputs")
        try:
            spectral = tables["network"]["scheme"] == "spectral"
            if outputs is not None or any(general.values()) or spectral:
                sc = cls._general_from_tables(tables, general, outputs, data, name)
            else:
                sc = cls._from_tables(tables, name)
            return sc if anchor_fix == "none" else sc.with_changes(anchor_fix=anchor_fix)
        except ScenarioError:
            raise
        except ParameterError as exc:
            raise ScenarioError(str(exc)) from exc

    @classmethod
    def _from_tables(cls, t: dict[str, dict[str, Any]], name: str) -> Scenario:
        net, leader, form = t["network"], t["leader"], t["formation"]
        try:
            network = FormationNetwork(
                _named("network.D", net["D"]),
                _named("leader.K", leader["K"]),
                LinearFormation(_named("formation.coefficients", form["coefficients"])),
                anchor=_named("anchor.position", t["anchor"]["position"]),
            )
        except ParameterError as exc:
            raise ScenarioError(_rename(str(exc))) from exc
        dist_spec = {k: v for k, v in t["disturbance"].items()}
        disturbance = disturbance_from_spec(dist_spec, where="disturbance")
        sim = t["simulation"]
        init = sim["initial"]
        if not isinstance(init, Mapping):
            raise ScenarioError(f"`simulation.initial` must be a table, got {init!r}")
        kind = init.get("kind", "gaussian")
        if not isinstance(kind, str) or kind not in _INITIAL_KINDS:
            raise ScenarioError(
                f"`simulation.initial.kind` must be one of {sorted(_INITIAL_KINDS)}, got {kind!r}"
            )
        _check_keys(init, {"kind", *_INITIAL_KINDS[kind]}, "simulation.initial.")
        initial = InitialCondition(
            **{"kind": kind, **{k: v for k, v in init.items() if k != "kind"}}
        )
        for key in ("n_agents",):
            if isinstance(net[key], bool) or not isinstance(net[key], int):
                raise ScenarioError(f"`network.n_agents` must be an integer, got {net[key]!r}")
        if isinstance(sim["samples"], bool) or not isinstance(sim["samples"], int):
            raise ScenarioError(f"`simulation.samples` must be an integer, got {sim['samples']!r}")
        try:
            return cls(
                network=network,
                n_agents=net["n_agents"],
                disturbance=disturbance,
                t_final=sim["t_final"],
                samples=sim["samples"],
                initial=initial,
                method=sim["method"],
                scheme=net["scheme"],
                name=name,
            )
        except ParameterError as exc:
            raise ScenarioError(_rename(str(exc))) from exc

    @classmethod
    def _general_from_tables(
        cls,
        t: dict[str, dict[str, Any]],
        general: dict[str, dict[str, Any]],
        outputs: Any,
        data: Mapping[str, Any],
        name: str,
    ) -> Scenario:
        """A scenario of the general class: build the paper's, then widen its network."""
        from .parabolic import ParabolicNetwork

        g = {s: {**_GENERAL_DEFAULTS.get(s, {}), **general.get(s, {})} for s in _SCHEMA}
        leader_kind = g["leader"]["boundary"]
        k_given = "K" in (data.get("leader") or {})
        law_name = _law_name(g["leader"])
        if (leader_kind == "dirichlet" or law_name == "backstepping") and not k_given:
            t = {**t, "leader": {**t["leader"], "K": [0.0, 0.0]}}
        specs = _output_specs(outputs)
        base = cls._from_tables(t, name)
        net = base.network
        curve = _curve_spec(general.get("formation", {}), data, net.diffusion)
        given = general.get("network", {})
        try:
            wide = ParabolicNetwork(
                net.diffusion,
                net.gain,
                net.formation if curve is None else curve,
                anchor=net.anchor,
                advection=_named("network.advection", given["advection"])
                if "advection" in given
                else None,
                reaction=_named("network.reaction", given["reaction"])
                if "reaction" in given
                else None,
                anchor_boundary=_boundary_spec("anchor", g["anchor"]),
                leader_boundary=_boundary_spec("leader", g["leader"]),
                disturbance_location=_string("disturbance.location", g["disturbance"]["location"]),
                disturbance_profile=g["disturbance"].get("profile"),
                outputs=specs,
                scheme=_string("network.scheme", t["network"]["scheme"]),
            )
            if law_name != "proportional":
                wide = wide.replace(leader_law=_leader_law(law_name, g["leader"], wide))
        except ScenarioError:
            raise
        except ParameterError as exc:
            raise ScenarioError(_rename(str(exc))) from exc
        return base.with_changes(network=wide)

    @classmethod
    def from_toml(cls, path: str | Path) -> Scenario:
        """Read a scenario file. Errors name the file, and the line for TOML syntax errors."""
        p = Path(path)
        try:
            raw = p.read_bytes()
        except FileNotFoundError as exc:
            raise ScenarioError(f"scenario file not found: {p}") from exc
        except IsADirectoryError as exc:
            raise ScenarioError(f"scenario path is a directory, not a file: {p}") from exc
        except OSError as exc:
            raise ScenarioError(f"cannot read scenario file {p}: {exc.strerror}") from exc
        try:
            data = tomllib.loads(raw.decode("utf-8"))
        except UnicodeDecodeError as exc:
            raise ScenarioError(f"{p}: not UTF-8 text ({exc.reason})") from exc
        except tomllib.TOMLDecodeError as exc:
            message = str(exc)
            if "line" not in message:
                last = raw.decode("utf-8").count("\n") + 1
                message += f" (line {last}, end of file)"
            raise ScenarioError(f"{p}: TOML syntax error: {message}") from exc
        try:
            return cls.from_dict(data, name=p.stem)
        except ScenarioError as exc:
            raise ScenarioError(f"{p}: {exc}") from exc

    def with_changes(self, **changes: Any) -> Scenario:
        """A copy with fields replaced (validated again)."""
        return replace(self, **changes)

    # -- the user API -----------------------------------------------------------------
    @property
    def chain(self) -> Chain:
        return Chain(self.n_agents)

    @property
    def time(self) -> FloatArray:
        """Output times linspace(0, t_final, samples)."""
        self.check_simulation_size()
        return np.linspace(0.0, self.t_final, self.samples)

    @property
    def result_bytes(self) -> int:
        """Memory the simulation result's positions need: samples × N × 2 float64."""
        return self.samples * self.n_agents * 2 * 8

    def check_simulation_size(self, max_result_bytes: int = MAX_RESULT_BYTES) -> None:
        """Refuse, before any work, a simulation whose result would not fit.

        Raises
        ------
        ParameterError
            Naming ``simulation.samples`` and ``network.n_agents`` with the estimate.
        """
        need = self.result_bytes
        if need > max_result_bytes:
            raise ParameterError(
                f"storing {self.samples} samples (`simulation.samples`) of {self.n_agents} "
                f"agents (`network.n_agents`) needs {need / 2**30:.3g} GiB, above the "
                f"{max_result_bytes / 2**30:.3g} GiB limit; use fewer `simulation.samples` "
                "or agents"
            )

    def sparse_plant(self, *, outputs: tuple[str, ...] | None = None) -> SparseStateSpace:
        """The open-loop chain (inputs u, w) in sparse form, any N."""
        return open_loop(self.network, self.chain, outputs=outputs)

    def sparse_closed_loop(self, *, outputs: tuple[str, ...] | None = None) -> SparseStateSpace:
        """The closed loop under the leader law (input w) in sparse form, any N."""
        return closed_loop(self.network, self.chain, outputs=outputs)

    def plant(
        self,
        *,
        outputs: tuple[str, ...] | None = None,
        max_dense_bytes: int = DEFAULT_MAX_DENSE_BYTES,
    ) -> control.StateSpace:
        """The open-loop plant as a python-control ``StateSpace``.

        Inputs ``u[0], u[1]`` (leader control, relative to its feed-forward x̄'(1)) and
        ``w[0], w[1]`` (boundary disturbance); outputs ``leader_error[0..1]`` and
        ``z[0..2N-1]`` (|z|² = discrete ∫|y|²dθ), plus ``agent_error[...]`` if asked.
        """
        return self.sparse_plant(outputs=outputs).to_statespace(max_dense_bytes=max_dense_bytes)

    def closed_loop(
        self,
        *,
        outputs: tuple[str, ...] | None = None,
        max_dense_bytes: int = DEFAULT_MAX_DENSE_BYTES,
    ) -> control.StateSpace:
        """The closed loop under the leader law (9), built with ``control.interconnect``."""
        return interconnected_closed_loop(
            self.network, self.chain, outputs=outputs, max_dense_bytes=max_dense_bytes
        )

    def initial_positions(self) -> FloatArray:
        """x₀ (N × 2) as the scenario's ``initial`` table describes it."""
        return self.initial.positions(self.network, self.chain)

    def simulate(self, **options: Any) -> SimulationResult:
        """Simulate the chain; keywords override ``time``, ``x0``, ``method``, ``rtol``…"""
        if "time" not in options:
            self.check_simulation_size(options.get("max_result_bytes", MAX_RESULT_BYTES))
        self.network.check_anchor()
        kwargs: dict[str, Any] = {
            "x0": self.initial_positions(),
            "disturbance": self.disturbance,
            "method": self.method,
        }
        kwargs.update(options)
        time = kwargs.pop("time", self.time)
        return simulate(self.network, self.chain, time, **kwargs)

    def certify(self, **options: Any) -> Any:
        """Certificates of the closed-loop chain and the paper's claims checked.

        Returns a :class:`continuum_ctrl.analysis.certificate.Certificate`; keywords go to
        :func:`continuum_ctrl.analysis.certificate.certify` (``structure``, ``solver``,
        ``simulate``).
        """
        from .analysis.certificate import certify

        return certify(self, **options)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Scenario):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    __hash__ = None  # type: ignore[assignment]

    def to_dict(self) -> dict[str, Any]:
        """The scenario as a TOML-layout mapping (JSON-ready).

        The keys of the general class (issue 6) appear only for a
        :class:`~continuum_ctrl.parabolic.ParabolicNetwork`, so the paper's scenario
        reads exactly as before.
        """
        out = self._paper_dict()
        from .leaders import PILeader
        from .parabolic import ParabolicNetwork

        net = self.network
        if isinstance(net, ParabolicNetwork):
            out["network"]["reaction"] = net.reaction.tolist()
            out["network"]["advection"] = net.advection.tolist()
            out["anchor"].update(net.anchor_boundary.to_dict())
            out["leader"].update(net.leader_boundary.to_dict())
            if net.leader_boundary.dirichlet:
                del out["leader"]["K"]
            out["disturbance"].update(net.disturbance_spec())
            out["outputs"] = [o.to_dict() for o in net.outputs]
            if net.curve is not None:
                out["formation"] = {"family": net.curve.family, **dict(net.curve.parameters)}
            law = net.leader_law
            if law is not None:  # the paper's law (9) writes no `law` key
                out["leader"]["law"] = net.leader_summary["law"]
                if isinstance(law, PILeader):
                    out["leader"]["K_I"] = law.integral_gain.tolist()
                else:
                    out["leader"]["damping"] = law.damping.tolist()
                    del out["leader"]["K"]
        if self.anchor_fix != "none":
            out["anchor"]["position"] = np.asarray(self.requested_anchor).tolist()
            out["anchor"]["fix"] = self.anchor_fix
        return out

    def _paper_dict(self) -> dict[str, Any]:
        net = self.network
        return {
            "name": self.name,
            "network": {
                "n_agents": self.n_agents,
                "D": net.diffusion.tolist(),
                "scheme": self.scheme,
            },
            "anchor": {"position": net.anchor.tolist()},
            "leader": {"K": net.gain.tolist()},
            "formation": net.formation.to_dict(),
            "disturbance": self.disturbance.to_dict(),
            "simulation": {
                "t_final": self.t_final,
                "samples": self.samples,
                "method": self.method,
                "initial": self.initial.to_dict(),
            },
        }


def _with_scheme(network: FormationNetwork, scheme: str) -> FormationNetwork:
    """The same network discretised by ``scheme`` (the scheme lives on the network, where
    every analysis reads its operators)."""
    from .parabolic import ParabolicNetwork

    if not isinstance(network, ParabolicNetwork):
        network = ParabolicNetwork(
            network.diffusion, network.gain, network.formation, anchor=network.anchor
        )
    return network.replace(scheme=scheme)


def _split_plain_options(data: Mapping[str, Any]) -> tuple[Mapping[str, Any], str]:
    """Take ``anchor.fix`` (valid for every scenario) and a ``formation.family = "line"``
    (the paper's default) out of the tables."""
    anchor = data.get("anchor")
    fix = "none"
    if isinstance(anchor, Mapping) and "fix" in anchor:
        fix = _string("anchor.fix", anchor["fix"])
        if fix not in ANCHOR_FIXES:
            raise ScenarioError(f"`anchor.fix` must be one of {list(ANCHOR_FIXES)}, got {fix!r}")
        data = {**data, "anchor": {k: v for k, v in anchor.items() if k != "fix"}}
    form = data.get("formation")
    if isinstance(form, Mapping) and form.get("family") == "line":
        data = {**data, "formation": {k: v for k, v in form.items() if k != "family"}}
    return data, fix


def _curve_spec(table: Mapping[str, Any], data: Mapping[str, Any], diffusion: Any) -> Any:
    """``[formation] family = …`` with its keys → a CurvedFormation (None without family)."""
    from .curves import FAMILIES

    if not table:
        return None
    if "family" not in table:
        raise ScenarioError(
            f"`formation` keys {sorted(table)} need `formation.family` (one of "
            f"{sorted(FAMILIES)})"
        )
    family = _string("formation.family", table["family"])
    if family not in _CURVE_KEYS:
        raise ScenarioError(
            f"`formation.family` must be one of {sorted(FAMILIES)}, got {family!r}"
            f"{_suggest(family, sorted(FAMILIES))}"
        )
    if "coefficients" in (data.get("formation") or {}):
        raise ScenarioError(
            f"`formation.coefficients` is for straight lines; `formation.family` = {family!r} "
            f"takes {sorted(_CURVE_KEYS[family])}"
        )
    params = {k: v for k, v in table.items() if k != "family"}
    wrong = sorted(set(params) - _CURVE_KEYS[family])
    if wrong:
        raise ScenarioError(
            f"`formation.{wrong[0]}` is not a key of `formation.family` = {family!r}; "
            f"valid keys: {sorted(_CURVE_KEYS[family])}"
        )
    for key, value in params.items():
        _named(f"formation.{key}", value)
    try:
        build: Any = FAMILIES[family]
        return build(**params, diffusion=diffusion)
    except TypeError as exc:
        raise ScenarioError(
            f"`formation.family` = {family!r} needs the keys {sorted(_CURVE_KEYS[family])} "
            f"(optional ones have defaults): {exc}"
        ) from exc
    except ParameterError as exc:
        msg = str(exc)
        for key in _CURVE_KEYS[family]:
            msg = msg.replace(f"`{key}`", f"`formation.{key}`")
        raise ScenarioError(msg) from exc
def _law_name(leader: Mapping[str, Any]) -> str:
    """``leader.law`` (default the paper's proportional law), its companions checked."""
    from .leaders import LEADER_LAWS

    law = _string("leader.law", leader.get("law", "proportional"))
    if law not in LEADER_LAWS:
        raise ScenarioError(
            f"`leader.law` must be one of {list(LEADER_LAWS)}, got {law!r}"
            + _suggest(law, list(LEADER_LAWS))
        )
    for key, owner in (("K_I", "pi"), ("damping", "backstepping")):
        if key in leader and law != owner:
            raise ScenarioError(
                f"`leader.{key}` belongs to `leader.law` = {owner!r}, got law = {law!r}"
            )
    if law == "pi" and "K_I" not in leader:
        raise ScenarioError("`leader.law` = 'pi' needs `leader.K_I` (two numbers or a 2x2 matrix)")
    return law


def _leader_law(name: str, leader: Mapping[str, Any], net: Any) -> Any:
    """The PI or backstepping law object of ``[leader]`` on the network ``net``."""
    from .leaders import BacksteppingLeader, PILeader

    if name == "pi":
        try:
            return PILeader(net.gain, _named("leader.K_I", leader["K_I"]))
        except ParameterError as exc:
            raise ScenarioError(_rename(str(exc))) from exc
    try:
        return BacksteppingLeader(
            net.diffusion, net.reaction, _named("leader.damping", leader.get("damping", 0.0))
        )
    except ParameterError as exc:
        raise ScenarioError(f"`leader.law` = 'backstepping': {_rename(str(exc))}") from exc


def _string(key: str, value: Any) -> str:
    if not isinstance(value, str):
        raise ScenarioError(f"`{key}` must be a string, got {value!r}")
    return value


def _boundary_spec(section: str, table: Mapping[str, Any]) -> Any:
    from .terms import Boundary

    kind = _string(f"{section}.boundary", table["boundary"])
    robin = table.get("robin")
    if robin is not None:
        robin = _named(f"{section}.robin", robin)
    if section == "leader" and kind not in ("neumann", "dirichlet", "robin"):
        raise ScenarioError(
            f"`leader.boundary` must be one of ['neumann', 'dirichlet', 'robin'], got {kind!r}"
        )
    return Boundary(kind, robin, name=f"{section}.boundary")


def _output_specs(outputs: Any) -> Any:
    """``[[outputs]]``: a list of tables {kind, weight, name} → OutputSpec tuple (or None)."""
    from .terms import OUTPUT_KINDS, OutputSpec

    if outputs is None:
        return None
    if not isinstance(outputs, list) or not outputs:
        raise ScenarioError(
            f"`outputs` must be a non-empty array of tables ([[outputs]]), got {outputs!r}"
        )
    specs = []
    for i, table in enumerate(outputs):
        where = f"outputs[{i}]"
        if not isinstance(table, Mapping):
            raise ScenarioError(f"`{where}` must be a table with `kind`, got {table!r}")
        _check_keys(table, _OUTPUT_KEYS, f"{where}.")
        if "kind" not in table:
            raise ScenarioError(f"`{where}.kind` is missing; one of {list(OUTPUT_KINDS)}")
        try:
            specs.append(
                OutputSpec(
                    table["kind"], weight=table.get("weight"), name=table.get("name"), where=where
                )
            )
        except ParameterError as exc:
            raise ScenarioError(str(exc)) from exc
    return tuple(specs)


def _named(key: str, value: Any) -> Any:
    if isinstance(value, (str, bool)) or value is None:
        raise ScenarioError(f"`{key}` must be numbers, got {value!r}")
    return value


_RENAMES = {
    "`diffusion`": "`network.D`",
    "`gain`": "`leader.K`",
    "`coefficients`": "`formation.coefficients`",
    "`anchor`": "`anchor.position`",
    "`n_agents`": "`network.n_agents`",
    "`t_final`": "`simulation.t_final`",
    "`samples`": "`simulation.samples`",
    "`method`": "`simulation.method`",
    "`scheme`": "`network.scheme`",
    "`reaction`": "`network.reaction`",
    "`damping`": "`leader.damping`",
    "`integral_gain`": "`leader.K_I`",
}


def _rename(message: str) -> str:
    """Map Python parameter names in a message to the scenario file's keys."""
    for old, new in _RENAMES.items():
        message = message.replace(old, new)
    return message
