r"""Boundary disturbances w(t) at the leader, :math:`x_\theta(1,t) = u(t) + w(t)`.

A disturbance is any callable that maps times of shape ``(T,)`` to values of shape
``(T, 2)``. The classes here are vectorised, validated, frozen and JSON-describable;
:func:`evaluate_disturbance` checks user callables (shape, finiteness) with a clear error.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import as_float_array, as_positive_float, as_vector2, frozen_array
from .errors import ParameterError

__all__ = [
    "ConstantDisturbance",
    "Disturbance",
    "NoDisturbance",
    "PaperDisturbance",
    "SampledDisturbance",
    "SineDisturbance",
    "StepDisturbance",
    "disturbance_from_spec",
    "evaluate_disturbance",
]

FloatArray = NDArray[np.float64]
DisturbanceLike = Callable[[Any], ArrayLike]


class Disturbance:
    """Base class: subclasses implement :meth:`_values` for a 1-D float array of times."""

    kind: str = "custom"

    def __call__(self, t: ArrayLike) -> FloatArray:
        tt = np.asarray(t, dtype=float)
        out = self._values(np.atleast_1d(tt).ravel())
        return out.reshape((*tt.shape, 2))

    def _values(self, t: FloatArray) -> FloatArray:  # pragma: no cover - abstract
        raise NotImplementedError

    def breakpoints(self) -> FloatArray:
        """Times where w is not smooth (integrators land on them); none by default."""
        return np.empty(0)

    def jumps(self) -> FloatArray:
        """Times where w is discontinuous (a stiff transient restarts there); a subset of
        :meth:`breakpoints`, none by default."""
        return np.empty(0)

    def square_integrable(self) -> bool | None:
        """Whether ∫₀^∞ |w|² dt < ∞ (the paper's assumption (5)); None if unknown."""
        return None

    def limit(self) -> FloatArray | None:
        """lim_{t→∞} w(t) when it exists, else None."""
        return None

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind}


@dataclass(frozen=True, eq=False)
class PaperDisturbance(Disturbance):
    r"""The paper's w(t) = [e^{−t/2}, 1/(2t+1)] (§5)."""

    kind = "paper"

    def _values(self, t: FloatArray) -> FloatArray:
        return np.column_stack([np.exp(-0.5 * t), 1.0 / (2.0 * t + 1.0)])

    def square_integrable(self) -> bool:
        return True  # ∫ e^{-t} + (2t+1)^{-2} dt = 1 + 1/2

    def limit(self) -> FloatArray:
        return np.zeros(2)


@dataclass(frozen=True, eq=False)
class NoDisturbance(Disturbance):
    """w ≡ 0."""

    kind = "none"

    def _values(self, t: FloatArray) -> FloatArray:
        return np.zeros((t.size, 2))

    def square_integrable(self) -> bool:
        return True

    def limit(self) -> FloatArray:
        return np.zeros(2)


@dataclass(frozen=True, eq=False)
class ConstantDisturbance(Disturbance):
    """w ≡ value (bounded, not square integrable unless zero: Theorem 2's counterexample)."""

    value: FloatArray
    kind = "constant"

    def __init__(self, value: ArrayLike) -> None:
        object.__setattr__(self, "value", frozen_array(as_vector2("value", value)))

    def _values(self, t: FloatArray) -> FloatArray:
        return np.broadcast_to(self.value, (t.size, 2)).copy()

    def square_integrable(self) -> bool:
        return not bool(np.any(self.value))

    def limit(self) -> FloatArray:
        return self.value.copy()

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "value": self.value.tolist()}


@dataclass(frozen=True, eq=False)
class StepDisturbance(Disturbance):
    """w = 0 before ``time``, ``value`` from ``time`` on."""

    value: FloatArray
    time: float
    kind = "step"

    def __init__(self, value: ArrayLike, time: float = 0.0) -> None:
        object.__setattr__(self, "value", frozen_array(as_vector2("value", value)))
        object.__setattr__(self, "time", as_positive_float("time", time, allow_zero=True))

    def breakpoints(self) -> FloatArray:
        return np.array([self.time])

    def jumps(self) -> FloatArray:
        return np.array([self.time])

    def _values(self, t: FloatArray) -> FloatArray:
        on = (t >= self.time).astype(float)
        return on[:, None] * self.value

    def square_integrable(self) -> bool:
        return not bool(np.any(self.value))

    def limit(self) -> FloatArray:
        return self.value.copy()

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "value": self.value.tolist(), "time": self.time}


@dataclass(frozen=True, eq=False)
class SineDisturbance(Disturbance):
    """w_j(t) = amplitude_j · sin(frequency · t + phase_j), frequency in rad/s."""

    amplitude: FloatArray
    frequency: float
    phase: FloatArray
    kind = "sine"

    def __init__(
        self, amplitude: ArrayLike, frequency: float, phase: ArrayLike = (0.0, 0.0)
    ) -> None:
        object.__setattr__(self, "amplitude", frozen_array(as_vector2("amplitude", amplitude)))
        object.__setattr__(
            self, "frequency", as_positive_float("frequency", frequency, allow_zero=True)
        )
        object.__setattr__(self, "phase", frozen_array(as_vector2("phase", phase)))

    def _values(self, t: FloatArray) -> FloatArray:
        return self.amplitude * np.sin(self.frequency * t[:, None] + self.phase)

    def square_integrable(self) -> bool:
        s = self.amplitude * np.sin(self.phase)
        return not bool(np.any(self.amplitude)) or (self.frequency == 0 and not np.any(s))

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "amplitude": self.amplitude.tolist(),
            "frequency": self.frequency,
            "phase": self.phase.tolist(),
        }


@dataclass(frozen=True, eq=False)
class SampledDisturbance(Disturbance):
    """Samples (times, values) joined by straight lines, held constant outside the range.

    Linear interpolation between samples is exactly how python-control's
    ``forced_response`` reads an input array (first-order hold).
    """

    times: FloatArray
    values: FloatArray
    kind = "samples"

    def __init__(self, times: ArrayLike, values: ArrayLike) -> None:
        tt = as_float_array("times", times)
        vv = as_float_array("values", values)
        if tt.ndim != 1 or tt.size < 1:
            raise ParameterError(f"`times` must be a non-empty 1-D array, got shape {tt.shape}")
        if tt.size > 1 and np.any(np.diff(tt) <= 0):
            raise ParameterError("`times` must be strictly increasing")
        if vv.shape == (2, tt.size) and tt.size != 2:
            vv = vv.T
        if vv.shape != (tt.size, 2):
            raise ParameterError(
                f"`values` must have shape ({tt.size}, 2) to match `times`, got {vv.shape}"
            )
        object.__setattr__(self, "times", frozen_array(tt))
        object.__setattr__(self, "values", frozen_array(vv))

    def breakpoints(self) -> FloatArray:
        return self.times.copy()

    def _values(self, t: FloatArray) -> FloatArray:
        return np.column_stack([np.interp(t, self.times, self.values[:, j]) for j in range(2)])

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "n_samples": int(self.times.size)}


def evaluate_disturbance(
    w: DisturbanceLike, t: ArrayLike, *, name: str = "disturbance"
) -> FloatArray:
    """Evaluate ``w`` at times ``t`` (shape (T,)) and check the result has shape (T, 2).

    A callable that only accepts scalars is evaluated point by point. Raises
    :class:`ParameterError` naming ``name`` when the shape is wrong or a value is not finite.
    """
    tt = np.atleast_1d(np.asarray(t, dtype=float))
    if not callable(w):
        raise ParameterError(f"`{name}` must be callable w(t) -> (2,), got {type(w).__name__}")
    try:
        raw = np.asarray(w(tt), dtype=float)
        if raw.shape == (2, tt.size) and tt.size != 2:
            raw = raw.T
        vectorised = raw.shape == (tt.size, 2)
    except (TypeError, ValueError):
        vectorised = False
    if not vectorised:
        try:
            raw = np.array([np.asarray(w(float(s)), dtype=float) for s in tt])
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"`{name}` could not be evaluated at t={tt[0]}: {exc}") from exc
        if raw.shape != (tt.size, 2):
            one = raw.shape[1:] if raw.ndim > 1 else ()
            raise ParameterError(
                f"`{name}` must return 2 values per time (w(t) of shape (2,)), got shape {one}"
            )
    bad = ~np.isfinite(raw)
    if np.any(bad):
        first = tt[np.nonzero(bad.any(axis=1))[0][0]]
        raise ParameterError(f"`{name}` returned a non-finite value at t={first}")
    return raw


_SPECS: dict[str, tuple[type[Disturbance], tuple[str, ...]]] = {
    "paper": (PaperDisturbance, ()),
    "none": (NoDisturbance, ()),
    "constant": (ConstantDisturbance, ("value",)),
    "step": (StepDisturbance, ("value", "time")),
    "sine": (SineDisturbance, ("amplitude", "frequency", "phase")),
}


def disturbance_from_spec(spec: Mapping[str, Any], *, where: str = "disturbance") -> Disturbance:
    """Build a disturbance from a scenario table such as ``{"kind": "constant", "value": [1, 0]}``.

    Unknown kinds and keys are refused with the key's name (no value is ever evaluated).
    """
    from .errors import ScenarioError

    kind = spec.get("kind", "paper")
    if not isinstance(kind, str) or kind not in _SPECS:
        raise ScenarioError(f"`{where}.kind` must be one of {sorted(_SPECS)}, got {kind!r}")
    cls, allowed = _SPECS[kind]
    extra = sorted(set(spec) - {"kind", *allowed})
    if extra:
        raise ScenarioError(
            f"`{where}` of kind {kind!r} does not take {extra}; "
            f"it takes {list(allowed) or 'no keys'}"
        )
    kwargs = {k: spec[k] for k in allowed if k in spec}
    required = {"constant": ("value",), "step": ("value",), "sine": ("amplitude", "frequency")}
    missing = [k for k in required.get(kind, ()) if k not in spec]
    if missing:
        raise ScenarioError(f"`{where}` of kind {kind!r} needs {missing}")
    try:
        return cls(**kwargs)
    except ParameterError as exc:
        raise ScenarioError(f"`{where}`: {exc}") from exc
