"""Scenario files (DESIGN.md §6): defaults, every documented key, and clear refusals.

Positive half: ``Scenario()`` and an empty file are the paper's first example (Qian & Cui
2023, §5: N = 10, D = 0.015 I, K = diag(5, 8), w = [e^{−t/2}, 1/(2t+1)], t ∈ [0, 40],
x₀ ~ N(0, 1)); every documented key survives a round trip through a TOML file; D and K
take two numbers or a 2×2 matrix; each disturbance kind can be written in a file.

Negative half: a catalogue of malformed files. Each is refused with a
:class:`~continuum_ctrl.errors.ScenarioError` raised by our own code (checked by
:func:`_refusal.refused`) whose message names the file and the key, suggests the closest
valid key for a misspelling, and gives the line of a TOML syntax error. The file is data,
never code: a Python expression in a numeric field is a type error, and is not run.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from _refusal import check_refusal, refused

import continuum_ctrl as cc
from continuum_ctrl.errors import ScenarioError

PAPER_DICT: dict[str, Any] = {
    "network": {"n_agents": 10, "D": [[0.015, 0.0], [0.0, 0.015]], "scheme": "chain"},
    "anchor": {"position": [0.0, 0.0]},
    "leader": {"K": [[5.0, 0.0], [0.0, 8.0]]},
    "formation": {"coefficients": [[0.0, 1.0], [0.0, 0.5]]},
    "disturbance": {"kind": "paper"},
    "simulation": {
        "t_final": 40.0,
        "samples": 401,
        "method": "auto",
        "initial": {"kind": "gaussian", "seed": 0, "std": 1.0, "mean": 0.0},
    },
}
"""The paper's first example in the scenario layout (what ``to_dict`` must give)."""


# -- a tiny TOML writer for the round trips (the standard library only reads TOML) ---------
def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, Mapping):
        return "{ " + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + " }"
    return "[" + ", ".join(_toml_value(v) for v in value) + "]"


def _to_toml(data: Mapping[str, Mapping[str, Any]]) -> str:
    lines = []
    for section, table in data.items():
        lines.append(f"[{section}]")
        lines += [f"{key} = {_toml_value(value)}" for key, value in table.items()]
        lines.append("")
    return "\n".join(lines)


def _without_name(d: Mapping[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in d.items() if k != "name"}


def _write(tmp_path: Path, text: str, name: str = "scenario.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# == positive tests ==========================================================================
def test_default_scenario_is_the_papers_first_example() -> None:
    """Scenario() = paper §5: N=10, D=0.015 I, K=diag(5,8), paper w, t∈[0,40], x₀~N(0,1) seed 0."""
    sc = cc.Scenario()
    assert sc.n_agents == 10
    np.testing.assert_array_equal(sc.network.diffusion, 0.015 * np.eye(2))
    np.testing.assert_array_equal(sc.network.gain, np.diag([5.0, 8.0]))
    np.testing.assert_array_equal(sc.network.anchor, [0.0, 0.0])
    # the anchor requires a1 = a3 = 0 (DESIGN.md §1): the default formation satisfies it
    np.testing.assert_array_equal(sc.network.formation.offset, [0.0, 0.0])
    assert not sc.network.anchor_mismatch
    assert isinstance(sc.disturbance, cc.PaperDisturbance)
    t = np.array([0.0, 1.0, 2.5, 40.0])
    expected_w = np.column_stack([np.exp(-t / 2), 1.0 / (2 * t + 1)])
    np.testing.assert_allclose(sc.disturbance(t), expected_w, rtol=1e-15)
    np.testing.assert_array_equal(sc.time, np.linspace(0.0, 40.0, 401))
    assert (sc.initial.kind, sc.initial.seed, sc.initial.std, sc.initial.mean) == (
        "gaussian",
        0,
        1.0,
        0.0,
    )
    np.testing.assert_array_equal(
        sc.initial_positions(), np.random.default_rng(0).standard_normal((10, 2))
    )
    assert _without_name(sc.to_dict()) == PAPER_DICT


@pytest.mark.parametrize(
    "text",
    [
        pytest.param("", id="empty"),
        pytest.param("# nothing but a comment\n\n", id="comment-only"),
        pytest.param("[network]\n[leader]\n[disturbance]\n[simulation]\n", id="empty-tables"),
    ],
)
def test_empty_file_is_the_default_scenario(tmp_path: Path, text: str) -> None:
    """Every key has a default, so an empty file gives Scenario()'s values (DESIGN.md §6)."""
    sc = cc.Scenario.from_toml(_write(tmp_path, text, "empty.toml"))
    assert sc.name == "empty"  # the file's stem labels reports
    assert _without_name(sc.to_dict()) == _without_name(cc.Scenario().to_dict()) == PAPER_DICT
    np.testing.assert_array_equal(sc.initial_positions(), cc.Scenario().initial_positions())


FULL_SCENARIOS = {
    "sine-gaussian-nondiagonal": {
        "network": {
            "n_agents": 25,
            "D": [[0.02, 0.005], [0.005, 0.03]],
            "scheme": "chain",
        },
        "anchor": {"position": [1.0, -0.5]},
        "leader": {"K": [[4.0, 1.0], [0.0, 6.0]]},
        "formation": {"coefficients": [[1.0, 2.0], [-0.5, 0.25]]},
        "disturbance": {
            "kind": "sine",
            "amplitude": [0.3, -0.2],
            "frequency": 1.5,
            "phase": [0.1, 0.2],
        },
        "simulation": {
            "t_final": 12.5,
            "samples": 26,
            "method": "radau",
            "initial": {"kind": "gaussian", "seed": 7, "std": 0.5, "mean": 0.25},
        },
    },
    "step-zero": {
        "network": {"n_agents": 3, "D": [[1.0, 0.0], [0.0, 2.0]], "scheme": "chain"},
        "anchor": {"position": [0.0, 0.0]},
        "leader": {"K": [[0.0, 0.0], [0.0, 0.0]]},
        "formation": {"coefficients": [[0.0, -1.0], [0.0, 3.0]]},
        "disturbance": {"kind": "step", "value": [0.5, -1.0], "time": 2.0},
        "simulation": {
            "t_final": 5.0,
            "samples": 2,
            "method": "exact",
            "initial": {"kind": "zero"},
        },
    },
    "constant-formation": {
        "network": {"n_agents": 1000, "D": [[0.1, 0.0], [0.0, 0.1]], "scheme": "chain"},
        "anchor": {"position": [0.0, 0.0]},
        "leader": {"K": [[5.0, 0.0], [0.0, 8.0]]},
        "formation": {"coefficients": [[0.0, 1.0], [0.0, 0.5]]},
        "disturbance": {"kind": "constant", "value": [1.0, 2.0]},
        "simulation": {
            "t_final": 40.0,
            "samples": 401,
            "method": "auto",
            "initial": {"kind": "formation"},
        },
    },
    "none": {**PAPER_DICT, "disturbance": {"kind": "none"}},
}


@pytest.mark.parametrize("data", FULL_SCENARIOS.values(), ids=FULL_SCENARIOS.keys())
def test_every_documented_key_round_trips_through_a_file(
    tmp_path: Path, data: dict[str, Any]
) -> None:
    """A file that sets every documented key reads back to exactly those values.

    Reference: the file itself; ``to_dict`` writes D and K as full matrices, which is also
    the form the file uses here, so the comparison is exact. Reading ``to_dict`` again gives
    the same scenario (a fixed point).
    """
    sc = cc.Scenario.from_toml(_write(tmp_path, _to_toml(data)))
    assert _without_name(sc.to_dict()) == data
    text = _to_toml(_without_name(sc.to_dict()))
    again = cc.Scenario.from_toml(_write(tmp_path, text, "b.toml"))
    assert _without_name(again.to_dict()) == data


def test_from_dict_reads_to_dict() -> None:
    """``to_dict`` is documented as the TOML layout, so ``from_dict`` should accept it."""
    sc = cc.Scenario.from_dict(cc.Scenario().to_dict())
    assert sc.to_dict() == cc.Scenario().to_dict()


def test_scenarios_compare_by_value() -> None:
    """Two scenarios built from the same values are equal; a changed value makes them differ."""
    assert cc.Scenario() == cc.Scenario()
    assert cc.Scenario() != cc.Scenario(n_agents=11)
    assert cc.Scenario() != cc.Scenario(disturbance=cc.ConstantDisturbance([1.0, 0.0]))


@pytest.mark.parametrize(
    ("key", "section", "as_numbers", "as_matrix"),
    [
        ("D", "network", [0.02, 0.03], [[0.02, 0.0], [0.0, 0.03]]),
        ("K", "leader", [4.0, 7.0], [[4.0, 0.0], [0.0, 7.0]]),
    ],
)
def test_d_and_k_as_two_numbers_or_a_matrix(
    tmp_path: Path, key: str, section: str, as_numbers: list[float], as_matrix: list[list[float]]
) -> None:
    """Two numbers mean the diagonal matrix: both spellings give the same network."""
    a = cc.Scenario.from_toml(_write(tmp_path, f"[{section}]\n{key} = {as_numbers}\n", "a.toml"))
    b = cc.Scenario.from_toml(_write(tmp_path, f"[{section}]\n{key} = {as_matrix}\n", "b.toml"))
    for sc in (a, b):
        matrix = sc.network.diffusion if key == "D" else sc.network.gain
        np.testing.assert_array_equal(matrix, np.array(as_matrix))


def test_full_matrices_are_kept(tmp_path: Path) -> None:
    """A symmetric non-diagonal D and a non-symmetric K are used as written."""
    text = "[network]\nD = [[0.02, 0.01], [0.01, 0.03]]\n[leader]\nK = [[4, 1], [-2, 6]]\n"
    sc = cc.Scenario.from_toml(_write(tmp_path, text))
    np.testing.assert_array_equal(sc.network.diffusion, [[0.02, 0.01], [0.01, 0.03]])
    np.testing.assert_array_equal(sc.network.gain, [[4.0, 1.0], [-2.0, 6.0]])


T_PROBE = np.array([0.0, 0.5, 1.0, 2.0, 3.0, 10.0])

DISTURBANCE_FILES = [
    pytest.param(
        'kind = "paper"',
        cc.PaperDisturbance,
        np.column_stack([np.exp(-T_PROBE / 2), 1 / (2 * T_PROBE + 1)]),
        id="paper",
    ),
    pytest.param('kind = "none"', cc.NoDisturbance, np.zeros((6, 2)), id="none"),
    pytest.param(
        'kind = "constant"\nvalue = [1.5, -2]',
        cc.ConstantDisturbance,
        np.tile([1.5, -2.0], (6, 1)),
        id="constant",
    ),
    pytest.param(
        'kind = "step"\nvalue = [1, 2]\ntime = 1.0',
        cc.StepDisturbance,
        np.outer(T_PROBE >= 1.0, [1.0, 2.0]),
        id="step",
    ),
    pytest.param(
        'kind = "step"\nvalue = [1, 2]',
        cc.StepDisturbance,
        np.tile([1.0, 2.0], (6, 1)),
        id="step-default-time-0",
    ),
    pytest.param(
        'kind = "sine"\namplitude = [1, 0.5]\nfrequency = 2.0',
        cc.SineDisturbance,
        np.column_stack([np.sin(2 * T_PROBE), 0.5 * np.sin(2 * T_PROBE)]),
        id="sine",
    ),
    pytest.param(
        'kind = "sine"\namplitude = [1, 0.5]\nfrequency = 2.0\nphase = [0.5, 1.0]',
        cc.SineDisturbance,
        np.column_stack([np.sin(2 * T_PROBE + 0.5), 0.5 * np.sin(2 * T_PROBE + 1.0)]),
        id="sine-phase",
    ),
]


@pytest.mark.parametrize(("body", "cls", "expected"), DISTURBANCE_FILES)
def test_each_disturbance_kind_from_a_file(
    tmp_path: Path, body: str, cls: type, expected: np.ndarray
) -> None:
    """Each documented kind (DESIGN.md §6) is built from its table; values by formula."""
    sc = cc.Scenario.from_toml(_write(tmp_path, f"[disturbance]\n{body}\n"))
    assert type(sc.disturbance) is cls
    np.testing.assert_allclose(sc.disturbance(T_PROBE), expected, rtol=1e-14, atol=1e-15)
    json.dumps(sc.disturbance.to_dict())


def test_simulate_uses_the_scenario_by_default() -> None:
    """Scenario().simulate(): the paper's grid, x₀ and w; 'auto' is 'exact' at N = 10."""
    sc = cc.Scenario()
    res = sc.simulate()
    np.testing.assert_array_equal(res.time, sc.time)
    assert res.positions.shape == (401, 10, 2)
    np.testing.assert_allclose(res.positions[0], sc.initial_positions(), rtol=0, atol=1e-14)
    np.testing.assert_allclose(res.disturbance, sc.disturbance(sc.time), rtol=1e-15)
    assert res.stats.method == "exact"


def test_simulate_keywords_override_the_scenario() -> None:
    """time, x0, disturbance, method and rtol given to simulate() win over the scenario's."""
    sc = cc.Scenario(method="exact")
    t = np.linspace(0.0, 2.0, 5)
    x0 = np.ones((10, 2))
    res = sc.simulate(time=t, x0=x0, disturbance=cc.NoDisturbance(), method="radau", rtol=1e-6)
    np.testing.assert_array_equal(res.time, t)
    np.testing.assert_array_equal(res.positions[0], x0)
    np.testing.assert_array_equal(res.disturbance, np.zeros((5, 2)))
    assert res.stats.method == "radau"
    assert "rtol=1e-06" in res.stats.message
    assert sc.method == "exact"  # the scenario itself is unchanged (frozen)


def test_with_changes_revalidates() -> None:
    """with_changes() builds a new, validated scenario."""
    sc = cc.Scenario().with_changes(n_agents=50)
    assert sc.n_agents == 50 and sc.chain.n_agents == 50
    with refused(cc.ParameterError, "`n_agents`"):
        cc.Scenario().with_changes(n_agents=1)


@pytest.mark.parametrize(
    "sc",
    [
        pytest.param(cc.Scenario(), id="paper"),
        pytest.param(cc.Scenario(disturbance=cc.StepDisturbance([1, 0], 3.0)), id="step"),
        pytest.param(cc.Scenario(disturbance=cc.SineDisturbance([1, 0], 2.0)), id="sine"),
        pytest.param(cc.Scenario(initial=cc.InitialCondition(kind="zero")), id="zero"),
        pytest.param(cc.Scenario(initial=cc.InitialCondition(seed=None)), id="seed-None"),
    ],
)
def test_to_dict_is_json_serialisable(sc: cc.Scenario) -> None:
    """to_dict() contains only JSON types: json round-trips it unchanged."""
    d = sc.to_dict()
    assert json.loads(json.dumps(d, allow_nan=False)) == d


# == the scenario file is data, never code ===================================================
PAYLOAD_FIELDS = [
    ("network", "n_agents", "`network.n_agents`"),
    ("network", "D", "`network.D`"),
    ("leader", "K", "`leader.K`"),
    ("anchor", "position", "`anchor.position`"),
    ("formation", "coefficients", "`formation.coefficients`"),
    ("simulation", "t_final", "`simulation.t_final`"),
    ("simulation", "samples", "`simulation.samples`"),
]


@pytest.mark.parametrize(("section", "key", "named"), PAYLOAD_FIELDS)
def test_python_in_a_numeric_field_is_a_type_error_and_is_not_run(
    tmp_path: Path, section: str, key: str, named: str
) -> None:
    """A Python expression where a number belongs is refused as a wrong type, never evaluated.

    The payload would create a canary file if anything ran it; the canary must not exist.
    """
    canary = tmp_path / "pwned"
    payload = f"__import__('pathlib').Path({str(canary)!r}).touch()"
    text = f"[{section}]\n{key} = {json.dumps(payload)}\n"
    with refused(ScenarioError, named, "__import__"):
        cc.Scenario.from_toml(_write(tmp_path, text))
    assert not canary.exists()
    # the same expression inside a list of numbers is refused too
    text = f"[{section}]\n{key} = [{json.dumps(payload)}, 1.0]\n"
    with refused(ScenarioError, named):
        cc.Scenario.from_toml(_write(tmp_path, text))
    assert not canary.exists()


@pytest.mark.parametrize(
    ("body", "named"),
    [
        (
            "[disturbance]\nkind = \"constant\"\nvalue = \"__import__('os').system('x')\"",
            "`value`",
        ),
        (
            '[disturbance]\nkind = "sine"\namplitude = [1, 1]\nfrequency = "__import__(\'os\')"',
            "`frequency`",
        ),
        (
            "[simulation]\ninitial = { seed = \"__import__('os').getpid()\" }",
            "`simulation.initial.seed`",
        ),
        (
            "[simulation]\ninitial = { std = \"__import__('os').getpid()\" }",
            "`simulation.initial.std`",
        ),
    ],
)
def test_python_in_other_fields_is_refused(
    tmp_path: Path, body: str, named: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Disturbance and initial-condition parameters are not evaluated either."""
    calls: list[str] = []
    monkeypatch.setattr(os, "system", lambda cmd: calls.append(cmd) or 0)
    with refused(ScenarioError, named):
        cc.Scenario.from_toml(_write(tmp_path, body + "\n"))
    assert calls == []


# == the catalogue of malformed files =======================================================

BAD_FILES = [
    # unknown or misspelt keys: the message suggests the valid one
    pytest.param(
        "[netwrok]\nn_agents = 5", ("`netwrok`", "did you mean 'network'"), id="table-misspelt"
    ),
    pytest.param("[plotting]\ndpi = 100", ("`plotting`", "valid keys"), id="table-unknown"),
    pytest.param(
        "[network]\nn_agent = 10",
        ("`network.n_agent`", "did you mean 'n_agents'"),
        id="n_agent-misspelt",
    ),
    pytest.param(
        "[network]\nd = [1, 1]",
        ("`network.d`", "did you mean 'D'"),
        id="network-d-lowercase",
    ),
    pytest.param(
        "[leader]\nk = [5, 8]",
        ("`leader.k`", "did you mean 'K'"),
        id="leader-k-lowercase",
    ),
    pytest.param(
        "[leader]\ngain = [5, 8]",
        ("`leader.gain`", "valid keys: ['K', 'K_I', 'boundary', 'damping', 'law', 'robin']"),
        id="leader-gain",
    ),
    pytest.param(
        "[simulation]\nt_finale = 4",
        ("`simulation.t_finale`", "did you mean 't_final'"),
        id="t_final-misspelt",
    ),
    pytest.param(
        "[simulation]\ninitial = { kind = 'gaussian', sed = 1 }",
        ("`simulation.initial.sed`", "did you mean 'seed'"),
        id="initial-seed-misspelt",
    ),
    pytest.param(
        "[simulation]\ninitial = { kind = 'zero', seed = 1 }",
        ("`simulation.initial.seed`",),
        id="initial-zero-takes-no-seed",
    ),
    pytest.param(
        "[disturbance]\nkind = 'constant'\nvaleu = [1, 0]",
        ("`disturbance.valeu`", "did you mean 'value'"),
        id="disturbance-value-misspelt",
    ),
    pytest.param("network = 5", ("`network`", "table"), id="section-not-a-table"),
    pytest.param(
        "disturbance = 'paper'", ("`disturbance`", "table"), id="disturbance-not-a-table"
    ),
    pytest.param(
        "[simulation]\ninitial = 5", ("`simulation.initial`", "table"), id="initial-not-a-table"
    ),
    # wrong types and values
    pytest.param(
        "[network]\nn_agents = 'ten'", ("`network.n_agents`", "integer"), id="n_agents-string"
    ),
    pytest.param(
        "[network]\nn_agents = 10.5", ("`network.n_agents`", "integer"), id="n_agents-float"
    ),
    pytest.param(
        "[network]\nn_agents = true", ("`network.n_agents`", "integer"), id="n_agents-bool"
    ),
    pytest.param("[network]\nn_agents = 1", ("`network.n_agents`", ">= 2"), id="n_agents-1"),
    pytest.param(
        "[network]\nn_agents = 1_000_000_000_000",
        ("`network.n_agents`", "GiB"),
        id="n_agents-10**12",
    ),
    pytest.param(
        "[simulation]\nsamples = 1.5", ("`simulation.samples`", "integer"), id="samples-float"
    ),
    pytest.param("[simulation]\nsamples = 1", ("`simulation.samples`", ">= 2"), id="samples-1"),
    pytest.param(
        "[simulation]\nt_final = -1", ("`simulation.t_final`", "> 0"), id="t_final-negative"
    ),
    pytest.param(
        "[simulation]\nt_final = '40'", ("`simulation.t_final`", "numeric"), id="t_final-string"
    ),
    pytest.param(
        "[simulation]\nt_final = inf", ("`simulation.t_final`", "finite"), id="t_final-inf"
    ),
    pytest.param(
        "[simulation]\nt_final = [1, 2]", ("`simulation.t_final`", "scalar"), id="t_final-list"
    ),
    pytest.param(
        "[simulation]\nmethod = 'euler'", ("`simulation.method`", "'euler'"), id="method-unknown"
    ),
    pytest.param(
        "[network]\nscheme = 'galerkin'", ("`network.scheme`", "'galerkin'"), id="scheme-unknown"
    ),
    pytest.param(
        "[network]\nD = [1, -1]", ("`network.D`", "positive definite"), id="D-indefinite"
    ),
    pytest.param(
        "[network]\nD = [[1, 0.5], [0, 1]]", ("`network.D`", "symmetric"), id="D-not-symmetric"
    ),
    pytest.param("[network]\nD = [1, 2, 3]", ("`network.D`", "2x2"), id="D-3-numbers"),
    pytest.param("[network]\nD = 0.015", ("`network.D`", "2x2"), id="D-one-number"),
    pytest.param("[network]\nD = '0.015'", ("`network.D`", "numbers"), id="D-string"),
    pytest.param("[network]\nD = [nan, 1.0]", ("`network.D`", "finite"), id="D-nan"),
    pytest.param("[network]\nD = { d1 = 1, d2 = 1 }", ("`network.D`", "numbers"), id="D-table"),
    pytest.param(
        "[network]\nD = [true, true]",
        ("`network.D`",),
        id="D-booleans",
    ),
    pytest.param(
        "[network]\nD = ['0.1', '0.2']",
        ("`network.D`",),
        id="D-strings-in-list",
    ),
    pytest.param("[leader]\nK = [1, 2, 3]", ("`leader.K`", "2x2"), id="K-3-numbers"),
    pytest.param("[leader]\nK = [inf, 1]", ("`leader.K`", "finite"), id="K-inf"),
    pytest.param(
        "[formation]\ncoefficients = [1, 2]",
        ("`formation.coefficients`", "2x2"),
        id="coefficients-shape",
    ),
    pytest.param(
        "[anchor]\nposition = [0, 0, 0]", ("`anchor.position`", "2 entries"), id="anchor-3-entries"
    ),
    # disturbances
    pytest.param(
        "[disturbance]\nkind = 'gust'",
        ("`disturbance.kind`", "'gust'", "'sine'"),
        id="disturbance-kind-unknown",
    ),
    pytest.param(
        "[disturbance]\nkind = 3", ("`disturbance.kind`", "got 3"), id="disturbance-kind-int"
    ),
    pytest.param(
        "[disturbance]\nkind = ['paper']",
        ("`disturbance.kind`",),
        id="disturbance-kind-list",
    ),
    pytest.param(
        "[disturbance]\nkind = 'constant'\nvalue = [1, 0]\nfrequency = 1",
        ("`disturbance`", "'constant'", "frequency", "value"),
        id="disturbance-key-of-other-kind",
    ),
    pytest.param(
        "[disturbance]\nkind = 'paper'\nvalue = [1, 0]",
        ("`disturbance`", "'paper'", "value"),
        id="paper-takes-no-value",
    ),
    pytest.param(
        "[disturbance]\nkind = 'constant'",
        ("`disturbance`", "needs", "value"),
        id="constant-without-value",
    ),
    pytest.param(
        "[disturbance]\nkind = 'sine'\namplitude = [1, 1]",
        ("`disturbance`", "needs", "frequency"),
        id="sine-without-frequency",
    ),
    pytest.param(
        "[disturbance]\nkind = 'constant'\nvalue = [1, 2, 3]",
        ("`disturbance`", "`value`", "2 entries"),
        id="constant-value-3-entries",
    ),
    pytest.param(
        "[disturbance]\nkind = 'step'\nvalue = [1, 0]\ntime = -1",
        ("`disturbance`", "`time`", ">= 0"),
        id="step-time-negative",
    ),
    pytest.param(
        "[disturbance]\nkind = 'sine'\namplitude = [1, 1]\nfrequency = -2",
        ("`disturbance`", "`frequency`", ">= 0"),
        id="sine-frequency-negative",
    ),
    # initial condition
    pytest.param(
        "[simulation]\ninitial = { kind = 'uniform' }",
        ("`simulation.initial.kind`", "'uniform'", "'gaussian'"),
        id="initial-kind-unknown",
    ),
    pytest.param(
        "[simulation]\ninitial = { kind = ['zero'] }",
        ("`simulation.initial.kind`",),
        id="initial-kind-list",
    ),
    pytest.param(
        "[simulation]\ninitial = { seed = -1 }",
        ("`simulation.initial.seed`", ">= 0"),
        id="initial-seed-negative",
    ),
    pytest.param(
        "[simulation]\ninitial = { seed = 1.5 }",
        ("`simulation.initial.seed`", "integer"),
        id="initial-seed-float",
    ),
    pytest.param(
        "[simulation]\ninitial = { std = -1 }",
        ("`simulation.initial.std`", ">= 0"),
        id="initial-std-negative",
    ),
    pytest.param(
        "[simulation]\ninitial = { mean = '0' }",
        ("`simulation.initial.mean`", "number"),
        id="initial-mean-string",
    ),
    pytest.param(
        "[simulation]\ninitial = { mean = nan }",
        ("`simulation.initial.mean`", "finite"),
        id="initial-mean-nan",
    ),
    # TOML syntax: the message gives the line
    pytest.param(
        "[network]\nn_agents 10\n", ("TOML syntax error", "line 2"), id="syntax-missing-equals"
    ),
    pytest.param(
        "# ok\n[network]\nn_agents = 10\nn_agents = 12\n",
        ("TOML syntax error", "line 4"),
        id="syntax-duplicate-key",
    ),
    pytest.param(
        "[network]\nD = [0.1, 0.2\n[leader]\n",
        ("TOML syntax error", "line"),
        id="syntax-unclosed-array",
    ),
    pytest.param("[network\n", ("TOML syntax error", "line 1"), id="syntax-unclosed-header"),
    pytest.param(
        "[network]\nD = [0.1,\n",
        ("TOML syntax error", "line"),
        id="syntax-error-at-end-of-file",
    ),
]


@pytest.mark.parametrize(("text", "fragments"), BAD_FILES)
def test_bad_scenario_file_is_refused(
    tmp_path: Path, text: str, fragments: tuple[str, ...]
) -> None:
    """Each malformed file gets a ScenarioError from our code naming the file and the key."""
    path = _write(tmp_path, text + "\n")
    with refused(ScenarioError, str(path), *fragments):
        cc.Scenario.from_toml(path)


def test_bad_mapping_is_refused_without_a_file() -> None:
    """from_dict gives the same messages (without a file name) for the same mistakes."""
    with refused(ScenarioError, "`network.n_agent`", "did you mean 'n_agents'"):
        cc.Scenario.from_dict({"network": {"n_agent": 10}})
    with refused(ScenarioError, "`network.D`", "positive definite"):
        cc.Scenario.from_dict({"network": {"D": [1, -1]}})
    with refused(ScenarioError, "table", "list"):
        cc.Scenario.from_dict([("network", {})])  # type: ignore[arg-type]


def test_mapping_with_non_string_key_is_refused() -> None:
    """Python callers can pass keys that TOML cannot: they are unknown keys too."""
    with refused(ScenarioError, "1"):
        cc.Scenario.from_dict({1: {}})  # type: ignore[dict-item]


def test_missing_file(tmp_path: Path) -> None:
    """A missing file is named in the message (not a bare FileNotFoundError)."""
    path = tmp_path / "no_such_scenario.toml"
    with refused(ScenarioError, "not found", str(path)) as excinfo:
        cc.Scenario.from_toml(path)
    assert isinstance(excinfo.value.__cause__, FileNotFoundError)


def test_directory_instead_of_file(tmp_path: Path) -> None:
    """A directory is refused as such."""
    with refused(ScenarioError, "directory", str(tmp_path)):
        cc.Scenario.from_toml(tmp_path)


def test_non_utf8_file(tmp_path: Path) -> None:
    """Bytes that are not UTF-8 (here Latin-1 'é') are refused with the file's name."""
    path = tmp_path / "latin1.toml"
    path.write_bytes('[network]\nscheme = "chaîne"\n'.encode("latin-1"))
    with refused(ScenarioError, "UTF-8", str(path)):
        cc.Scenario.from_toml(path)


@pytest.mark.skipif(
    not hasattr(os, "geteuid") or os.geteuid() == 0, reason="root can read any file"
)
def test_unreadable_file(tmp_path: Path) -> None:
    """A file without read permission is refused with the OS reason."""
    path = _write(tmp_path, "")
    path.chmod(0)
    try:
        with refused(ScenarioError, "cannot read", str(path)):
            cc.Scenario.from_toml(path)
    finally:
        path.chmod(0o644)


def test_syntax_error_message_is_ours_but_keeps_the_cause(tmp_path: Path) -> None:
    """The TOML error is wrapped (ours, with the file name) and chained for debugging."""
    import tomllib

    path = _write(tmp_path, "[network]\nn_agents = = 3\n")
    with pytest.raises(ScenarioError) as excinfo:
        cc.Scenario.from_toml(path)
    check_refusal(excinfo, "line 2")
    assert isinstance(excinfo.value.__cause__, tomllib.TOMLDecodeError)


# -- the general parabolic class (issue 6) ---------------------------------------------------
@pytest.mark.parametrize(
    ("text", "phrases"),
    [
        pytest.param(
            "[anchor]\nboundary = 'dirichlet'\n[leader]\nboundary = 'dirichlet'",
            ("`disturbance.location` = 'leader' is a flux disturbance", "'dirichlet'"),
            id="dirichlet-both-ends-with-leader-disturbance",
        ),
        pytest.param(
            "[disturbance]\nlocation = 'distributed'\nprofile = [1.0, 2.0, 3.0]",
            ("`disturbance.profile` has 3 samples", "n_agents + 1 = 11"),
            id="profile-sample-count",
        ),
        pytest.param(
            "[[outputs]]\nkind = 'integral'\nweight = [1.0, 2.0, 3.0, 4.0]",
            ("`outputs.integral.weight` has 4 samples",),
            id="weight-sample-count",
        ),
        pytest.param(
            "[leader]\nboundary = 'dirichlet'\nK = [1.0, 2.0]\n"
            "[disturbance]\nlocation = 'distributed'",
            ("`leader.K`", "no effect with `leader.boundary` = 'dirichlet'"),
            id="gain-with-dirichlet-leader",
        ),
        pytest.param(
            "[leader]\nboundary = 'robin'", ("`leader.robin`",), id="robin-without-coefficient"
        ),
        pytest.param(
            "[anchor]\nrobin = [1.0, 1.0]",
            ("`anchor.robin` is only used with `anchor.boundary` = 'robin'",),
            id="robin-coefficient-on-dirichlet",
        ),
        pytest.param(
            "[disturbance]\nprofile = 'theta'",
            ("`disturbance.profile` is only used with `disturbance.location` = 'distributed'",),
            id="profile-at-the-leader",
        ),
        pytest.param(
            "[[outputs]]\nkind = 'formation_error'\nweight = 'theta'",
            ("`outputs[0].weight` is only used with kind = 'integral'",),
            id="weight-on-l2-output",
        ),
        pytest.param(
            "[[outputs]]\nkind = 'mean'", ("`outputs[0].kind` must be one of",), id="output-kind"
        ),
        pytest.param(
            "[[outputs]]\nkind = 'integral'\nwieght = 'theta'",
            ("unknown key `outputs[0].wieght`", "did you mean 'weight'"),
            id="output-key-typo",
        ),
        pytest.param(
            "[network]\nreaction = 'big'", ("`network.reaction` must be numbers",), id="reaction"
        ),
        pytest.param(
            "[leader]\nboundary = 'periodic'", ("`leader.boundary` must be one of",), id="leader"
        ),
    ],
)
def test_general_class_bad_combinations_are_refused(
    tmp_path: Path, text: str, phrases: tuple[str, ...]
) -> None:
    """Reference: the refusal rules of issue 6 — each message names the scenario key."""
    path = tmp_path / "s.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as info:
        cc.Scenario.from_toml(path)
    for phrase in phrases:
        assert phrase in str(info.value)


def test_general_scenario_with_paper_defaults_gives_the_paper_numbers() -> None:
    """Reference: identity — writing the new keys with their defaults changes nothing."""
    text = (
        "[network]\nreaction = [0.0, 0.0]\nadvection = [0.0, 0.0]\n[anchor]\nboundary = "
        "'dirichlet'\n[leader]\nboundary = 'neumann'\n[disturbance]\nlocation = 'leader'\n"
    )
    import tomllib

    general = cc.Scenario.from_dict(tomllib.loads(text))
    assert general.network.is_paper_case
    a = general.network.operators(10).closed_loop_A(general.network.gain).toarray()
    b = cc.Scenario().network.operators(10).closed_loop_A(cc.Scenario().network.gain).toarray()
    assert np.array_equal(a, b)


def test_dirichlet_leader_simulation_settles_on_the_bvp_profile() -> None:
    r"""Reference: constant w̄ distributed with b ≡ 1, y(0) = y(1) = 0: the chain's steady
    state solves its own linear system −A y = B_w w̄, whose nodal values are exactly the
    BVP's θ(1 − θ) w̄/(2d) (central differences are exact on quadratics)."""
    import tomllib

    text = (
        "[network]\nn_agents = 8\n[leader]\nboundary = 'dirichlet'\n[disturbance]\n"
        "location = 'distributed'\nkind = 'constant'\nvalue = [0.01, 0.02]\n"
        "[simulation]\nt_final = 400.0\nsamples = 3\n"
    )
    sc = cc.Scenario.from_dict(tomllib.loads(text))
    res = sc.simulate()
    theta = res.theta
    assert theta.size == 8 and theta[-1] == 1.0  # agents 1..N-1 move, the leader is placed
    np.testing.assert_array_equal(res.positions[:, -1], np.tile(res.target[-1], (3, 1)))
    y_inf = np.outer(theta * (1 - theta) / (2 * 0.015), [0.01, 0.02])
    np.testing.assert_allclose(res.errors[-1], y_inf, rtol=1e-8, atol=1e-12)
    np.testing.assert_array_equal(res.leader_error[-1], [0.0, 0.0])


def test_simulating_a_formation_that_is_no_equilibrium_is_refused() -> None:
    """Reference: with Λ ≠ 0 the straight line x̄ has D x̄'' + Λ x̄ = Λ x̄ ≠ 0."""
    import tomllib

    sc = cc.Scenario.from_dict(tomllib.loads("[network]\nreaction = [0.05, 0.05]\n"))
    with pytest.raises(cc.ParameterError, match=r"`formation.coefficients`.*not an equilibrium"):
        sc.simulate()


def test_dirichlet_both_ends_with_one_moving_agent() -> None:
    """Reference: N = 2 with y(0) = y(1) = 0 leaves one agent at θ = ½; for a constant
    distributed w̄ its steady state is the BVP's θ(1 − θ)w̄/(2d) = w̄/(8d), exact on the
    chain (central differences are exact on quadratics)."""
    import tomllib

    text = (
        "[network]\nn_agents = 2\n[leader]\nboundary = 'dirichlet'\n[disturbance]\n"
        "location = 'distributed'\nkind = 'constant'\nvalue = [0.01, 0.02]\n"
        "[simulation]\nt_final = 200.0\nsamples = 2\n"
    )
    res = cc.Scenario.from_dict(tomllib.loads(text)).simulate()
    np.testing.assert_allclose(res.errors[-1, 0], [0.01 / 0.12, 0.02 / 0.12], rtol=1e-9)
