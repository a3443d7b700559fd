"""Shared fixtures: numpy raises on invalid floating point; figures are closed after tests."""

from __future__ import annotations

import os
from collections.abc import Iterator

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

SLOW = os.environ.get("CONTINUUM_CTRL_SLOW", "") not in ("", "0")


@pytest.fixture(autouse=True)
def _strict_numpy() -> Iterator[None]:
    """Invalid operations and division by zero raise instead of producing NaN/inf silently."""
    with np.errstate(invalid="raise", divide="raise"):
        yield


@pytest.fixture(autouse=True)
def _close_figures() -> Iterator[None]:
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Tests marked ``slow`` run only with CONTINUUM_CTRL_SLOW=1 (or ``-m slow``)."""
    if SLOW or "slow" in (config.getoption("-m") or ""):
        return
    skip = pytest.mark.skip(reason="slow; set CONTINUUM_CTRL_SLOW=1 to run")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)
