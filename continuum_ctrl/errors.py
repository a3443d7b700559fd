"""Exception and warning classes of continuum_ctrl.

Every class subclasses a builtin, as python-control does (``ControlDimension(ValueError)``),
so ``except ValueError`` keeps working for callers that do not know this package. Messages
name the offending argument or scenario key and the bad value.
"""

from __future__ import annotations

__all__ = [
    "ContinuumCtrlError",
    "DenseSizeError",
    "FormationWarning",
    "ParameterError",
    "ScenarioError",
    "SimulationError",
]


class ContinuumCtrlError(Exception):
    """Base class of every error raised on purpose by continuum_ctrl."""


class ParameterError(ContinuumCtrlError, ValueError):
    """An argument has the wrong value, shape or type (the message names it)."""


class ScenarioError(ParameterError):
    """A scenario file or mapping is malformed: unknown key, bad value, TOML syntax."""


class DenseSizeError(ContinuumCtrlError, MemoryError):
    """A dense matrix was requested that would not fit in the allowed memory."""


class SimulationError(ContinuumCtrlError, RuntimeError):
    """A time integration could not be completed (the message says why)."""


class FormationWarning(UserWarning):
    """The target formation cannot be reached as stated (e.g. the anchor is elsewhere)."""
