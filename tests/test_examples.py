"""The examples/ directory: scenario files load, and the paper-figures script runs.

``examples/paper.toml`` must be the default scenario written out key by key, and
``examples/paper_no_leader.toml`` the paper's second run (K = 0, x̄ ≡ 0, Corollary 1).
"""

from __future__ import annotations

import importlib.util
import json
import sys
import tomllib
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

import continuum_ctrl as cc

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
TOML_FILES = sorted(EXAMPLES.glob("*.toml"))


def _load_script(name: str) -> ModuleType:
    path = EXAMPLES / name
    spec = importlib.util.spec_from_file_location(f"examples_{path.stem}", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def test_there_are_examples() -> None:
    names = {p.name for p in TOML_FILES}
    assert {"paper.toml", "paper_no_leader.toml"} <= names


@pytest.mark.parametrize("path", TOML_FILES, ids=lambda p: p.name)
def test_every_scenario_file_loads(path: Path) -> None:
    scenario = cc.Scenario.from_toml(path)
    assert scenario.name == path.stem


def _keys(table: dict[str, object]) -> dict[str, object]:
    return {k: _keys(v) if isinstance(v, dict) else None for k, v in table.items()}


def test_paper_toml_is_the_default_scenario_written_out() -> None:
    """Every key of the scenario layout is present, and the values equal ``Scenario()``."""
    path = EXAMPLES / "paper.toml"
    with path.open("rb") as fh:
        raw = tomllib.load(fh)
    default = cc.Scenario().to_dict()
    default.pop("name")
    assert _keys(raw) == _keys(default)
    assert cc.Scenario.from_toml(path).to_dict() == cc.Scenario().to_dict()


def test_no_leader_toml_has_no_leader_control() -> None:
    """K = 0 and x̄ ≡ 0, so law (9) gives u = −K x(1) + K x̄(1) + x̄'(1) = 0."""
    scenario = cc.Scenario.from_toml(EXAMPLES / "paper_no_leader.toml")
    np.testing.assert_array_equal(scenario.network.gain, 0.0)
    np.testing.assert_array_equal(scenario.network.formation.coefficients, 0.0)
    np.testing.assert_array_equal(scenario.network.leader.control(np.ones((3, 2))), 0.0)
    rest = scenario.to_dict()
    paper = cc.Scenario().to_dict()
    for section in ("network", "anchor", "disturbance", "simulation"):
        assert rest[section] == paper[section]


def test_paper_figures_script(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``examples/paper_figures.py --out DIR`` writes both runs' figures and a summary."""
    module = _load_script("paper_figures.py")
    assert module.main(["--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    written = sorted(p.name for p in tmp_path.iterdir())
    expected = sorted(
        f"{prefix}{name}.png"
        for _, prefix, _ in module.RUNS
        for name in ("spatiotemporal_x1", "spatiotemporal_x2", "paths", "errors")
    )
    assert written == expected
    for _, _, description in module.RUNS:
        assert description in out
    assert out.count("at t = 0") == 2 and out.count("at t = 40") == 2


def test_disturbance_rejection_script(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``examples/disturbance_rejection.py`` prints H∞ per gain and writes the Bode figure.

    Reference: for diagonal K the chain's leader-error H∞ is its DC gain max_j 1/(1 + k_j)
    exactly (the chain's steady state is the straight line θ(I + K)⁻¹w̄).
    """
    module = _load_script("disturbance_rejection.py")
    assert module.main(["--out", str(tmp_path), "--agents", "12"]) == 0
    out = capsys.readouterr().out
    assert (tmp_path / "bode.png").stat().st_size > 10_000
    for k in module.GAINS:
        assert f"{1.0 / (1.0 + min(k)):.6g}" in out


@pytest.mark.parametrize(
    ("name", "exit_status", "phrase"),
    [
        ("constant_disturbance.toml", 0, "Theorem 2 does not hold for this disturbance"),
        ("unstable_gain.toml", 3, "unstable"),
    ],
)
def test_certify_example_scenarios(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str, exit_status: int, phrase: str
) -> None:
    """The counterexample scenarios say what they are meant to show, with the right exit code."""
    from continuum_ctrl import cli

    target = tmp_path / "c.json"
    assert cli.main(["certify", str(EXAMPLES / name), "--json", str(target), "--quiet"]) == (
        exit_status
    )
    assert phrase in json.loads(target.read_text())["verdict"]


def test_curved_formation_script(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``examples/curved_formation.py`` reaches the arc within 1e-3 of its size at N = 20,
    and the error falls like h² (reference: the scheme's order, e_N/e_2N ≈ 4)."""
    import re

    module = _load_script("curved_formation.py")
    assert module.main(["--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert (tmp_path / "formation.png").stat().st_size > 10_000
    rel = [float(x) for x in re.findall(r"= ([0-9.e+-]+) of the size", out)]
    assert len(rel) == 3 and rel[1] < 1e-3
    np.testing.assert_allclose(np.log2(np.array(rel[:-1]) / np.array(rel[1:])), 2.0, atol=0.1)


def test_arc_and_anchor_offset_scenarios_certify(tmp_path: Path) -> None:
    """``arc.toml`` is certified stable and its arc reached (claim holds); ``anchor_offset.toml``
    reports the paper setting's error (closed form > 0) and the fixed setting's (0)."""
    from continuum_ctrl import cli

    target = tmp_path / "arc.json"
    assert cli.main(["certify", str(EXAMPLES / "arc.toml"), "--json", str(target), "--quiet"]) == 0
    data = json.loads(target.read_text())
    assert data["stability_certificate"]["status"] == "verified"
    assert data["formation"]["simulated_final_error"] < 1e-3 * data["formation"]["size"]
    assert all(c["holds"] for c in data["theorems"])
    target = tmp_path / "anchor.json"
    args = ["certify", str(EXAMPLES / "anchor_offset.toml"), "--json", str(target), "--quiet"]
    assert cli.main(args) == 0
    study = json.loads(target.read_text())["anchor_offset"]
    assert study["paper_setting"]["settled_error"] > 0.3
    assert study["fixed_setting"]["settled_error"] == 0.0


def test_leader_laws_script(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``examples/leader_laws.py`` writes both figures; its backstepping table is the
    certified decay rate (verified P) against N = 10..80, converging to the designed
    c + dπ²/4 at second order (reference: the target system's slowest eigenvalue), and the
    open loop grows at λ − dπ²/4 up to O(h²) (Neumann leader, u = 0)."""
    module = _load_script("leader_laws.py")
    assert module.main(["--out", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "backstepping_decay.png",
        "pi_vs_proportional.png",
    ]
    assert "PI" in capsys.readouterr().out
    rows = module.backstepping_table((10, 20, 40, 80))
    designed = 0.1 + 0.015 * np.pi**2 / 4
    err = np.array([abs(r["certified"] - designed) for r in rows])
    np.testing.assert_allclose(np.log2(err[:-1] / err[1:]), 2.0, atol=0.05)
    np.testing.assert_allclose([r["growth"] for r in rows], 0.2 - 0.015 * np.pi**2 / 4, rtol=1e-3)
