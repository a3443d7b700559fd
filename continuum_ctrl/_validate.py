"""Small validators shared by the parameter classes: they name the argument in the message."""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import ParameterError

FloatArray = NDArray[np.float64]


def as_float_array(name: str, value: Any) -> FloatArray:
    """Return ``value`` as a finite float array, or raise naming ``name``."""
    if isinstance(value, (str, bytes)) or value is None:
        raise ParameterError(f"`{name}` must be numeric, got {value!r}")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"`{name}` must be numeric, got {_short(value)}") from exc
    if raw.dtype.kind in "bUSOV" and not (raw.dtype.kind == "O" and _all_real_numbers(raw)):
        what = {"b": "booleans", "U": "strings", "S": "bytes"}.get(raw.dtype.kind, "non-numbers")
        raise ParameterError(f"`{name}` must be numbers, got {what}: {_short(value)}")
    if raw.dtype.kind == "c":
        raise ParameterError(f"`{name}` must be real, got complex values: {_short(value)}")
    try:
        arr = np.array(raw, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"`{name}` must be numeric, got {_short(value)}") from exc
    bad = ~np.isfinite(arr)
    if np.any(bad):
        where = "" if arr.ndim == 0 else f" at index {tuple(int(i) for i in np.argwhere(bad)[0])}"
        raise ParameterError(f"`{name}` must be finite, got a non-finite value{where}")
    return arr


def _all_real_numbers(arr: Any) -> bool:
    return all(isinstance(v, numbers.Real) and not isinstance(v, bool) for v in np.ravel(arr))


def as_vector2(name: str, value: Any) -> FloatArray:
    """A 2-vector (one value per plane coordinate)."""
    arr = as_float_array(name, value)
    if arr.shape != (2,):
        raise ParameterError(f"`{name}` must have 2 entries, got shape {arr.shape}")
    return arr


def as_matrix2(name: str, value: Any) -> FloatArray:
    """A 2×2 matrix; two numbers mean the diagonal matrix ``diag(value)``."""
    arr = as_float_array(name, value)
    if arr.shape == (2,):
        return np.diag(arr)
    if arr.shape != (2, 2):
        raise ParameterError(
            f"`{name}` must be two numbers (a diagonal) or a 2x2 matrix, got shape {arr.shape}"
        )
    return arr


def as_spd_matrix2(name: str, value: Any) -> FloatArray:
    """A symmetric positive definite 2×2 matrix (two positive numbers = diagonal)."""
    arr = as_matrix2(name, value)
    if not np.allclose(arr, arr.T, rtol=1e-12, atol=1e-14 * max(1.0, float(np.abs(arr).max()))):
        raise ParameterError(f"`{name}` must be symmetric, got {arr.tolist()}")
    arr = 0.5 * (arr + arr.T)
    eigs = np.linalg.eigvalsh(arr)
    if eigs[0] <= 0.0:
        raise ParameterError(
            f"`{name}` must be positive definite, got eigenvalues {eigs.tolist()}"
        )
    return arr


def as_int(name: str, value: Any, *, minimum: int | None = None) -> int:
    """An integer (bools refused) with an optional lower bound."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        else:
            raise ParameterError(f"`{name}` must be an integer, got {value!r}")
    value = int(value)
    if minimum is not None and value < minimum:
        raise ParameterError(f"`{name}` must be >= {minimum}, got {value}")
    return value


def as_positive_float(name: str, value: Any, *, allow_zero: bool = False) -> float:
    """A finite positive (or non-negative) scalar."""
    if isinstance(value, bool):
        raise ParameterError(f"`{name}` must be a number, got {value!r}")
    arr = as_float_array(name, value)
    if arr.shape != ():
        raise ParameterError(f"`{name}` must be a scalar, got shape {arr.shape}")
    x = float(arr)
    if x < 0.0 or (x == 0.0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ParameterError(f"`{name}` must be {bound}, got {x}")
    return x


def frozen_array(arr: Any) -> FloatArray:
    """A read-only copy, so that frozen dataclasses stay frozen."""
    out = np.array(arr, dtype=float)
    out.setflags(write=False)
    return out


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."
