"""Test helper: assert that bad input was refused by continuum_ctrl's own validation.

"Refused by us" means three things, all checked by :func:`refused`:

1. the exception is one of the classes of :mod:`continuum_ctrl.errors` (which subclass
   ``ValueError``, ``MemoryError`` or ``RuntimeError``), not a numpy/scipy/tomllib error;
2. the frame that raised it is a file of the ``continuum_ctrl`` package, so the user does
   not see a traceback ending deep inside numpy;
3. the message names the offending parameter or scenario key (the ``fragments``).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

import continuum_ctrl
from continuum_ctrl.errors import ContinuumCtrlError

PACKAGE_DIR = Path(continuum_ctrl.__file__).resolve().parent


def check_refusal(excinfo: pytest.ExceptionInfo[BaseException], *fragments: str) -> str:
    """Check an already-caught exception (see the module docstring); return its message."""
    exc = excinfo.value
    assert isinstance(exc, ContinuumCtrlError), f"not one of our errors: {exc!r}"
    assert type(exc).__module__ == "continuum_ctrl.errors", type(exc).__module__
    raised_in = Path(str(excinfo.traceback[-1].path)).resolve()
    assert raised_in.is_relative_to(PACKAGE_DIR), f"raised in {raised_in}, not in continuum_ctrl"
    message = str(exc)
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in message {message!r}"
    assert "Traceback" not in message
    assert len(message) < 600, f"message too long to read: {message!r}"
    return message


@contextmanager
def refused(
    cls: type[BaseException] | tuple[type[BaseException], ...], *fragments: str
) -> Iterator[pytest.ExceptionInfo[BaseException]]:
    """``pytest.raises(cls)`` plus the three checks of the module docstring."""
    with pytest.raises(cls) as excinfo:
        yield excinfo
    check_refusal(excinfo, *fragments)
