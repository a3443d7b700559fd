"""Time integrators for the linear chain ẏ = A y + G v(t), selectable by name or class."""

from __future__ import annotations

from .base import IntegrationStats, LinearIntegrator
from .exact import ExactIntegrator
from .radau import RadauIntegrator

__all__ = ["METHODS", "ExactIntegrator", "IntegrationStats", "LinearIntegrator", "RadauIntegrator"]

METHODS: dict[str, type[LinearIntegrator]] = {
    "exact": ExactIntegrator,
    "radau": RadauIntegrator,
}
