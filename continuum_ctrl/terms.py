r"""The vocabulary of general parabolic chains: boundary conditions, profiles, outputs.

These small frozen records describe the wider class of issue 6,

.. math::

    x_t = D x_{\theta\theta} + B x_\theta + \Lambda x + b(\theta)\, w_d(t),
    \qquad \theta \in (0, 1),

with, at each end, a Dirichlet, Neumann or Robin condition. Sign convention for Robin
coefficients (2 × 2 matrices, two numbers = diagonal): the outward normal derivative is
:math:`-R\,y` plus whatever the end carries, i.e.

.. math::

    y_\theta(0, t) = R_0\, y(0, t), \qquad y_\theta(1, t) = -R_1\, y(1, t) + u + w,

so that positive R is dissipative at both ends (the paper's leader law (13) adds K to R₁).
:class:`Profile` is a spatial weight b(θ) or c(θ): constant, θ, or one sample per grid
point :math:`\theta_j = j/N`, :math:`j = 0, \dots, N` (the anchor and the leader included).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import as_float_array, as_matrix2, frozen_array
from .errors import ParameterError

__all__ = [
    "ANCHOR_BOUNDARIES",
    "DISTURBANCE_LOCATIONS",
    "LEADER_BOUNDARIES",
    "OUTPUT_KINDS",
    "Boundary",
    "OutputSpec",
    "Profile",
]

FloatArray = NDArray[np.float64]

ANCHOR_BOUNDARIES = ("dirichlet", "neumann", "robin")
"""θ = 0: fixed at a position (Dirichlet), free (Neumann), or elastically held (Robin)."""

LEADER_BOUNDARIES = ("neumann", "dirichlet", "robin")
"""θ = 1: the leader steers the flux (Neumann, the paper), its position, or a Robin flux."""

DISTURBANCE_LOCATIONS = ("leader", "distributed")
"""``leader``: w enters the leader's flux condition; ``distributed``: b(θ) w_d(t) in the PDE."""

OUTPUT_KINDS = ("leader_error", "formation_error", "integral")
"""Measured outputs: y(1), the L2[0, 1] norm of y (as z = W^{1/2} y), and ∫ c(θ) y dθ."""

PROFILE_KINDS = ("constant", "theta", "samples")


@dataclass(frozen=True, eq=False)
class Boundary:
    """One end's condition: ``kind`` in Dirichlet / Neumann / Robin and the Robin matrix R.

    Parameters
    ----------
    kind : str
        "dirichlet", "neumann" or "robin".
    robin : array_like, optional
        R (two numbers = diagonal, or 2×2); only for ``kind="robin"`` (required there).
    name : str
        The argument name used in messages (e.g. ``"leader.boundary"``).
    """

    kind: str
    robin: FloatArray

    def __init__(
        self, kind: str, robin: ArrayLike | None = None, *, name: str = "boundary"
    ) -> None:
        if not isinstance(kind, str) or kind.lower() not in ANCHOR_BOUNDARIES:
            raise ParameterError(
                f"`{name}` must be one of {list(ANCHOR_BOUNDARIES)}, got {kind!r}"
            )
        kind = kind.lower()
        if kind == "robin":
            if robin is None:
                raise ParameterError(
                    f"`{name}` = 'robin' needs its coefficient `{_robin_key(name)}`"
                )
            r = as_matrix2(_robin_key(name), robin)
        else:
            if robin is not None:
                raise ParameterError(
                    f"`{_robin_key(name)}` is only used with `{name}` = 'robin', "
                    f"but `{name}` = {kind!r}"
                )
            r = np.zeros((2, 2))
        object.__setattr__(self, "kind", kind)
        object.__setattr__(self, "robin", frozen_array(r))

    @property
    def dirichlet(self) -> bool:
        """True when the end value is prescribed (the node is not a state)."""
        return self.kind == "dirichlet"

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"boundary": self.kind}
        if self.kind == "robin":
            out["robin"] = self.robin.tolist()
        return out


def _robin_key(name: str) -> str:
    return name.rsplit(".", 1)[0] + ".robin" if "." in name else "robin"


@dataclass(frozen=True, eq=False)
class Profile:
    r"""A spatial profile on [0, 1]: ``constant`` c, ``theta`` c·θ, or grid ``samples``.

    Parameters
    ----------
    spec : str, float or array_like
        ``"constant"`` (≡ 1), ``"theta"`` (θ), a number c (≡ c), or samples
        ``[p_0, …, p_N]`` at the grid points :math:`\theta_j = j/N` (N + 1 values).
    name : str
        The argument name used in messages.
    """

    kind: str
    values: FloatArray

    def __init__(self, spec: Any = "constant", *, name: str = "profile") -> None:
        if isinstance(spec, Profile):
            kind, values = spec.kind, np.array(spec.values)
        elif isinstance(spec, str):
            if spec not in ("constant", "theta"):
                raise ParameterError(
                    f"`{name}` must be 'constant', 'theta', a number or a list of samples, "
                    f"got {spec!r}"
                )
            kind, values = spec, np.ones(1)
        else:
            arr = as_float_array(name, spec)
            if arr.ndim == 0:
                kind, values = "constant", arr.reshape(1)
            elif arr.ndim == 1 and arr.size >= 3:
                kind, values = "samples", arr
            else:
                raise ParameterError(
                    f"`{name}` samples must be a flat list of at least 3 numbers (one per grid "
                    f"point θ_j = j/N, j = 0..N), got shape {arr.shape}"
                )
        object.__setattr__(self, "kind", kind)
        object.__setattr__(self, "values", frozen_array(values))

    @property
    def is_constant_one(self) -> bool:
        return self.kind == "constant" and float(self.values[0]) == 1.0

    @property
    def polynomial(self) -> tuple[float, float] | None:
        """(p0, p1) with profile = p0 + p1 θ, or None for samples."""
        if self.kind == "constant":
            return float(self.values[0]), 0.0
        if self.kind == "theta":
            return 0.0, float(self.values[0])
        return None

    def check_grid(self, n_agents: int, name: str = "profile") -> None:
        """Refuse samples whose count is not N + 1 (one per grid point θ_0..θ_N)."""
        if self.kind == "samples" and self.values.size != n_agents + 1:
            raise ParameterError(
                f"`{name}` has {self.values.size} samples; it needs one per grid point "
                f"θ_j = j/N, j = 0..N, i.e. n_agents + 1 = {n_agents + 1}"
            )

    def at_nodes(
        self, nodes: NDArray[np.intp], n_agents: int, name: str = "profile"
    ) -> FloatArray:
        """The profile at the grid points θ_j = j/N for the given indices j."""
        if self.kind == "samples":
            self.check_grid(n_agents, name)
            return np.asarray(self.values[nodes], dtype=float)
        p0, p1 = self.polynomial  # type: ignore[misc]
        return p0 + p1 * (np.asarray(nodes, dtype=float) / n_agents)

    def to_json(self) -> Any:
        if self.kind == "samples":
            return self.values.tolist()
        if self.is_constant_one:
            return "constant"
        if self.kind == "theta" and float(self.values[0]) == 1.0:
            return "theta"
        return float(self.values[0])


@dataclass(frozen=True, eq=False)
class OutputSpec:
    """One measured output: its kind, weight c(θ) (integral outputs only) and name.

    Parameters
    ----------
    kind : str
        One of :data:`OUTPUT_KINDS`.
    weight : Profile or spec, optional
        c(θ) of an ``integral`` output (default constant 1); refused for other kinds.
    name : str, optional
        The channel is keyed ``"w->NAME"`` (default: the kind).
    """

    kind: str
    weight: Profile | None
    name: str

    def __init__(
        self, kind: str, *, weight: Any = None, name: str | None = None, where: str = "outputs"
    ) -> None:
        if not isinstance(kind, str) or kind not in OUTPUT_KINDS:
            raise ParameterError(
                f"`{where}.kind` must be one of {list(OUTPUT_KINDS)}, got {kind!r}"
            )
        if kind == "integral":
            prof: Profile | None = Profile(
                "constant" if weight is None else weight, name=f"{where}.weight"
            )
        elif weight is not None:
            raise ParameterError(
                f"`{where}.weight` is only used with kind = 'integral', got kind = {kind!r}"
            )
        else:
            prof = None
        if name is None:
            name = kind
        if not isinstance(name, str) or not name or any(c in name for c in "[]> "):
            raise ParameterError(
                f"`{where}.name` must be a non-empty string without spaces, '[', ']' or '>', "
                f"got {name!r}"
            )
        object.__setattr__(self, "kind", kind)
        object.__setattr__(self, "weight", prof)
        object.__setattr__(self, "name", name)

    @property
    def channel(self) -> str:
        return f"w->{self.name}"

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"kind": self.kind}
        if self.weight is not None:
            out["weight"] = self.weight.to_json()
        if self.name != self.kind:
            out["name"] = self.name
        return out
