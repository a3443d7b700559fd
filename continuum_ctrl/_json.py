"""JSON conversion shared by certificates, reports and sweeps (internal)."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["json_ready"]


def json_ready(obj: Any) -> Any:
    """Replace non-finite floats by None (JSON has no inf/NaN; the status fields say why)
    and numpy scalars by Python ones, recursively through dicts, lists and tuples."""
    if isinstance(obj, dict):
        return {k: json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj
