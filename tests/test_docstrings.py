"""Every public name of every module is documented (python-control checks its docstrings too)."""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import pytest

import continuum_ctrl

MODULES = sorted(
    m.name
    for m in pkgutil.walk_packages(continuum_ctrl.__path__, prefix="continuum_ctrl.")
    if not m.name.split(".")[-1].startswith("_")
)


@pytest.mark.parametrize("name", MODULES)
def test_module_has_docstring_and_all(name: str) -> None:
    module = importlib.import_module(name)
    assert (module.__doc__ or "").strip(), f"{name} has no module docstring"
    assert hasattr(module, "__all__"), f"{name} has no __all__"
    for public in module.__all__:
        assert hasattr(module, public), f"{name}.__all__ lists missing {public!r}"


@pytest.mark.parametrize("name", MODULES)
def test_public_callables_are_documented(name: str) -> None:
    module = importlib.import_module(name)
    undocumented = []
    for public in module.__all__:
        obj = getattr(module, public)
        if (inspect.isfunction(obj) or inspect.isclass(obj)) and not (obj.__doc__ or "").strip():
            undocumented.append(public)
    assert not undocumented, f"{name}: no docstring for {undocumented}"


def test_import_is_light() -> None:
    """Importing the package does not load matplotlib, python-control or cvxpy (STYLE §2)."""
    import subprocess
    import sys

    code = (
        "import sys, continuum_ctrl; "
        "print(','.join(m for m in ('matplotlib', 'control', 'cvxpy') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
