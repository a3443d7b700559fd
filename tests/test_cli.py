"""The ``continuum-ctrl`` command line (continuum_ctrl.cli).

In-process runs of :func:`continuum_ctrl.cli.main` check exit codes, files and output;
one subprocess run of the installed console script checks the real process exit status.
"""

from __future__ import annotations

import csv
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import continuum_ctrl as cc
from continuum_ctrl import cli
from continuum_ctrl.errors import ScenarioError

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
FIGURES = ("spatiotemporal_x1.png", "spatiotemporal_x2.png", "paths.png", "errors.png")


def _write(tmp_path: Path, text: str, name: str = "scenario.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _one_error_line(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("continuum-ctrl: error: "), err
    assert "Traceback" not in err
    return lines[0]


def test_simulate_writes_figures_and_summary(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "new" / "out"
    rc = cli.main(["simulate", str(EXAMPLES / "paper.toml"), "--out", str(out)])
    captured = capsys.readouterr()
    assert rc == 0
    assert captured.err == ""
    for name in (*FIGURES, "summary.json"):
        assert (out / name).stat().st_size > 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario"] == cc.Scenario().to_dict()
    result = summary["result"]
    assert result["n_agents"] == 10
    assert result["formation_error_final"] < result["formation_error_initial"]
    assert summary["files"] == list(FIGURES)
    assert "N = 10" in captured.out
    assert f"{result['formation_error_initial']:.4g}" in captured.out
    assert str(out) in captured.out


def test_simulate_overrides_and_quiet(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``--agents`` and ``--method`` replace the scenario's values; ``--quiet`` prints nothing."""
    rc = cli.main(["simulate", str(EXAMPLES / "paper.toml"), "--out", str(tmp_path),
                   "--agents", "20", "--method", "radau", "--quiet"])
    captured = capsys.readouterr()
    assert rc == 0
    assert captured.out == captured.err == ""
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["scenario"]["network"]["n_agents"] == 20
    assert summary["scenario"]["simulation"]["method"] == "radau"
    assert summary["result"]["integration"]["method"] == "radau"


def test_anchor_mismatch_is_one_warning_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """FormationWarning becomes one ``continuum-ctrl: warning:`` line, not a warning dump."""
    path = _write(tmp_path, "[formation]\ncoefficients = [[1.0, 1.0], [0.0, 0.5]]\n"
                            "[simulation]\nsamples = 11\nt_final = 1.0\n")
    rc = cli.main(["simulate", str(path), "--out", str(tmp_path / "out"), "--quiet"])
    captured = capsys.readouterr()
    assert rc == 0
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("continuum-ctrl: warning: the anchor sits at")
    assert "FormationWarning" not in captured.err


_BAD_SCENARIOS = {
    "toml-syntax": ("[network]\nn_agents = = 3\n", "line 2"),
    "unknown-key": ("[network]\nn_agent = 10\n", "did you mean 'n_agents'"),
    "bad-D": ("[network]\nD = [-1.0, 0.015]\n", "`network.D` must be positive definite"),
    "bad-kind": ('[disturbance]\nkind = "wind"\n', "`disturbance.kind`"),
}


@pytest.mark.parametrize("case", sorted(_BAD_SCENARIOS))
def test_bad_scenario_is_one_line_exit_2(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text, expected = _BAD_SCENARIOS[case]
    path = _write(tmp_path, text)
    rc = cli.main(["simulate", str(path), "--out", str(tmp_path / "out")])
    captured = capsys.readouterr()
    assert rc == 2
    assert captured.out == ""
    line = _one_error_line(captured.err)
    assert expected in line
    assert str(path) in line
    assert not (tmp_path / "out").exists()  # nothing was written


def test_missing_scenario_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    missing = tmp_path / "nope.toml"
    assert cli.main(["simulate", str(missing), "--out", str(tmp_path / "out")]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "not found" in line and str(missing) in line


@pytest.mark.parametrize("where", ["under-a-file", "is-a-file"])
def test_unwritable_out_dir(
    where: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """An --out path under (or equal to) a regular file is bad input, reported before work."""
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    out = blocker / "out" if where == "under-a-file" else blocker
    rc = cli.main(["simulate", str(EXAMPLES / "paper.toml"), "--out", str(out)])
    captured = capsys.readouterr()
    assert rc == 2
    line = _one_error_line(captured.err)
    assert "--out" in line and str(out) in line
    assert captured.out == ""


def test_bad_agents_override(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc = cli.main(["simulate", str(EXAMPLES / "paper.toml"), "--out", str(tmp_path),
                   "--agents", "1"])
    assert rc == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "--agents" in line and ">= 2" in line


def test_debug_reraises(tmp_path: Path) -> None:
    path = _write(tmp_path, "[network]\nn_agent = 10\n")
    with pytest.raises(ScenarioError, match="n_agent"):
        cli.main(["simulate", str(path), "--out", str(tmp_path / "out"), "--debug"])
    with pytest.raises(ScenarioError, match="n_agent"):
        cli.main(["--debug", "simulate", str(path), "--out", str(tmp_path / "out")])


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"continuum-ctrl {cc.__version__}"


def test_help_lists_every_command_with_an_example(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["--help"]) == 0
    out = capsys.readouterr().out
    assert "examples:" in out
    for command in cli.COMMANDS:
        assert command.name in out
        assert command.examples
        for example in command.examples:
            assert example in out
        assert cli.main([command.name, "--help"]) == 0
        sub = capsys.readouterr().out
        assert all(example in sub for example in command.examples)


def test_simulate_help_shows_options(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["simulate", "--help"]) == 0
    out = capsys.readouterr().out
    for option in ("--out", "--agents", "--method", "--quiet", "--debug"):
        assert option in out


@pytest.mark.parametrize("argv", [[], ["simulate"], ["frobnicate"],
                                  ["simulate", "x.toml", "--out", "o", "--agents", "ten"]])
def test_usage_errors_exit_2(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    """argparse's own errors (missing or malformed arguments) also exit with status 2."""
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert "error:" in err and "Traceback" not in err


def _console_script() -> str | None:
    beside = Path(sys.executable).with_name("continuum-ctrl")
    return str(beside) if beside.exists() else shutil.which("continuum-ctrl")


def test_console_script_exit_status(tmp_path: Path) -> None:
    """The installed ``continuum-ctrl`` script exits with 2 and one stderr line."""
    script = _console_script()
    if script is None:
        pytest.skip("the continuum-ctrl console script is not installed")
    proc = subprocess.run(
        [script, "simulate", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "out")],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert "not found" in _one_error_line(proc.stderr)


# -- certify -------------------------------------------------------------------------------
CERT_KEYS = (
    "discretisation",
    "paper_condition",
    "tight_condition",
    "spectrum",
    "stability_certificate",
    "gains",
    "paper_bounds",
    "theorems",
)


def test_certify_paper_writes_json_exit_0(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The paper scenario is certified (exit 0); the JSON has every DESIGN §6 section.

    Reference: the leader-error H∞ of the chain equals (I + K)⁻¹'s largest entry 1/(1 + 5)
    exactly (the chain's DC gain is exact and the peak is at ω = 0).
    """
    target = tmp_path / "deep" / "cert.json"
    rc = cli.main(["certify", str(EXAMPLES / "paper.toml"), "--json", str(target)])
    out = capsys.readouterr()
    assert rc == 0, out.err
    data = json.loads(target.read_text())
    for key in CERT_KEYS:
        assert key in data
    assert data["stability_certificate"]["status"] == "verified"
    lead = data["gains"]["w->leader_error"]
    assert abs(lead["hinf"] - 1 / 6) < 1e-12
    assert lead["upper_bound"] >= lead["hinf"]
    assert "verified" in out.out


def test_certify_ten_thousand_agents_uses_the_natural_route(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """--agents 10000: certified (exit 0) by the O(N) route; the skipped parts say why.

    Reference: the leader channel's H∞ is 1/(1 + 5) on the chain for every N (DESIGN.md
    §2, exact DC profile) and the natural bound's closed form is the same 1/6
    (``analysis.large``); the bound must be ≥ H∞ and within 1e-3 relative (issue 5).
    """
    target = tmp_path / "cert.json"
    argv = ["certify", str(EXAMPLES / "paper.toml"), "--json", str(target), "--agents", "10000"]
    rc = cli.main([*argv, "--no-simulate"])
    assert rc == 0, capsys.readouterr().err
    data = json.loads(target.read_text())
    for key in CERT_KEYS:
        assert key in data
    assert data["discretisation"]["n_agents"] == 10000
    assert data["stability_certificate"]["status"] == "verified"
    lead = data["gains"]["w->leader_error"]
    assert lead["hinf"] == pytest.approx(1 / 6, rel=1e-9)
    assert lead["hinf"] <= lead["upper_bound"] <= lead["hinf"] * (1 + 1e-3)
    assert data["skipped"] and all(s["reason"] for s in data["skipped"])


def test_certify_unstable_gain_exit_3(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """k = −2 < −1 is unstable (an eigenvalue +dν² with ν cosh ν = 2 sinh ν): exit 3."""
    scen = _write(tmp_path, "[leader]\nK = [-2.0, 5.0]\n")
    target = tmp_path / "cert.json"
    rc = cli.main(["certify", str(scen), "--json", str(target), "--quiet"])
    assert rc == 3
    data = json.loads(target.read_text())
    assert data["stability_certificate"]["status"] == "failed"
    assert data["spectrum"]["decay_rate"] < 0
    for gain in data["gains"].values():
        assert gain["status"] == "unbounded" and gain["hinf"] is None
    assert capsys.readouterr().out == ""


@pytest.mark.parametrize(
    ("text", "fragment"),
    [("[leader]\nK = [1, 2, 3]\n", "`leader.K`"), ("[network\n", "line")],
)
def test_certify_bad_input_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, fragment: str
) -> None:
    scen = _write(tmp_path, text)
    rc = cli.main(["certify", str(scen), "--json", str(tmp_path / "c.json")])
    assert rc == 2
    assert fragment in _one_error_line(capsys.readouterr().err)
    assert not (tmp_path / "c.json").exists()


def test_certify_json_is_a_directory(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc = cli.main(["certify", str(EXAMPLES / "paper.toml"), "--json", str(tmp_path)])
    assert rc == 2
    assert "--json" in _one_error_line(capsys.readouterr().err)


# -- sweep -------------------------------------------------------------------------------
def test_sweep_writes_the_map_csv_and_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """k1 × k2 = {−2, 0, 4} × {−0.5, 3}: stable ⇔ both k > −1; H∞ = 1/(1 + min k).

    Reference: DESIGN.md §2 (per-axis Robin stability k > −1, and ‖G‖∞ = 1/(1 + k) exactly
    on the chain's DC profile, so the 2 × 2 diagonal loop has 1/(1 + min(k1, k2))).
    """
    out = tmp_path / "sweep"
    argv = ["sweep", str(EXAMPLES / "paper.toml"), "--out", str(out), "--k1=-2,0,4"]
    argv += ["--k2=-0.5:3:2", "--agents", "8", "--executor", "serial"]
    assert cli.main(argv) == 0, capsys.readouterr().err
    printed = capsys.readouterr().out
    assert "4 of 6 stable" in printed and "sweep.png" in printed
    assert {p.name for p in out.iterdir()} == {"sweep.png", "sweep.csv", "sweep.json"}
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    assert [(float(r["K11"]), float(r["K22"])) for r in rows] == [
        (a, b) for a in (-2.0, 0.0, 4.0) for b in (-0.5, 3.0)
    ]
    for r in rows:
        kmin = min(float(r["K11"]), float(r["K22"]))
        assert (r["stable"] == "true") == (kmin > -1)
        if kmin > -1:
            assert float(r["hinf_leader"]) == pytest.approx(1 / (1 + kmin), rel=1e-9)
        else:
            assert r["hinf_leader"] == "inf"
    data = json.loads((out / "sweep.json").read_text())
    assert data["shape"] == [1, 1, 3, 2] and data["axes"]["n_agents"] == [8]
    assert (out / "sweep.png").stat().st_size > 1000


def test_sweep_over_d_and_n_with_metrics(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Two D × two N × 2 × 1 gains; the certified bound is ≥ H∞ at every stable point.

    Reference: the bounded-real lemma (a verified γ bounds the H∞ norm) and DESIGN.md §2
    (leader H∞ independent of D and N for diagonal K).
    """
    out = tmp_path / "s"
    argv = ["sweep", str(EXAMPLES / "paper.toml"), "--out", str(out), "--k1", "1,5"]
    argv += ["--k2", "8", "--D", "0.015 0.015", "--D", "0.02 0.005 0.005 0.01"]
    argv += ["--agents", "6,12", "--metrics", "stable,hinf_leader,gamma_leader"]
    argv += ["--executor", "serial", "--quiet"]
    assert cli.main(argv) == 0
    assert capsys.readouterr().out == ""
    data = json.loads((out / "sweep.json").read_text())
    assert data["shape"] == [2, 2, 2, 1] and len(data["points"]) == 8
    for p in data["points"]:
        assert p["stable"] is True
        assert p["hinf_leader"] == pytest.approx(1 / (1 + p["K"][0][0]), rel=1e-9)
        assert p["gamma_leader"] >= p["hinf_leader"]


@pytest.mark.parametrize(
    ("extra", "fragment"),
    [
        (["--metrics", "hinf"], "--metrics"),
        (["--D", "-1 1"], "--D"),
        (["--scheduler", "tcp://127.0.0.1:1"], "--scheduler"),
        (["--agents", "1"], "--agents"),
    ],
    ids=["metric", "negative-D", "scheduler-without-dask", "agents"],
)
def test_sweep_bad_options_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], fragment: str
) -> None:
    """Bad option values: exit 2 naming the option, and nothing is written."""
    out = tmp_path / "never"
    argv = ["sweep", str(EXAMPLES / "paper.toml"), "--out", str(out), "--executor", "serial"]
    assert cli.main([*argv, *extra]) == 2
    assert fragment in capsys.readouterr().err
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize("extra", [["--metrics", "hinf"], ["--D", "-1 1"]])
def test_sweep_refusals_of_ours_are_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str]
) -> None:
    """Values that parse but are invalid are refused by us: one line, like the others."""
    argv = ["sweep", str(EXAMPLES / "paper.toml"), "--out", str(tmp_path / "o")]
    assert cli.main([*argv, "--executor", "serial", *extra]) == 2
    assert extra[0] in _one_error_line(capsys.readouterr().err)


def test_sweep_bad_scenario_and_missing_dask(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """A malformed scenario, and --executor dask without dask: one line, exit 2."""
    scen = _write(tmp_path, "[leader]\nK = [1, 2, 3]\n")
    assert cli.main(["sweep", str(scen), "--out", str(tmp_path / "o")]) == 2
    assert "`leader.K`" in _one_error_line(capsys.readouterr().err)
    monkeypatch.setitem(sys.modules, "dask.distributed", None)  # import fails
    argv = ["sweep", str(EXAMPLES / "paper.toml"), "--out", str(tmp_path / "o")]
    assert cli.main([*argv, "--executor", "dask", "--k1", "1", "--k2", "1"]) == 2
    assert "continuum_ctrl[dask]" in _one_error_line(capsys.readouterr().err)


def test_sweep_progress_on_a_terminal(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """On a terminal stderr shows a progress bar ending in the point count; not otherwise."""
    argv = ["sweep", str(EXAMPLES / "paper.toml"), "--out", str(tmp_path / "o")]
    argv += ["--k1", "1,2", "--k2", "3", "--agents", "6", "--executor", "serial"]
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    assert cli.main(argv) == 0
    err = capsys.readouterr().err
    assert "2/2 grid points" in err and "[####" in err
    monkeypatch.setattr(sys.stderr, "isatty", lambda: False, raising=False)
    assert cli.main(argv) == 0
    assert capsys.readouterr().err == ""


def test_sweep_with_a_dask_local_cluster(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """--executor dask (in-process local cluster) writes the same points as --executor serial.

    Reference: the serial run (the evaluation is deterministic). Skipped without the
    optional ``dask`` extra.
    """
    pytest.importorskip("dask.distributed")
    base = ["sweep", str(EXAMPLES / "paper.toml"), "--k1=-2,3", "--k2", "5", "--agents", "6"]
    points = {}
    for executor in ("serial", "dask"):
        out = tmp_path / executor
        assert cli.main([*base, "--out", str(out), "--executor", executor, "--quiet"]) == 0
        data = json.loads((out / "sweep.json").read_text())
        points[executor] = [{k: v for k, v in p.items() if k != "seconds"} for p in data["points"]]
        assert data["executor"] == ("serial" if executor == "serial" else "ClientExecutor")
    assert points["dask"] == points["serial"]


def test_sweep_over_reaction(tmp_path: Path) -> None:
    """--reaction adds Λ to the first axis. Reference: with Λ = λI and K = diag(k, k) the
    chain is stable iff λ < dμ₁(k)² (Robin root, tan μ = −μ/k): for d = 0.015, λ = 0.1 that
    holds at k = 8 (dμ₁² = 0.123) and fails at k = 2 (0.079); Λ = 0 is stable for both."""
    out = tmp_path / "s"
    argv = ["sweep", str(EXAMPLES / "paper.toml"), "--out", str(out), "--k1", "2,8"]
    argv += ["--k2", "8", "--reaction", "0 0", "--reaction", "0.1 0.1", "--agents", "30"]
    argv += ["--metrics", "stable", "--executor", "serial", "--quiet"]
    assert cli.main(argv) == 0
    data = json.loads((out / "sweep.json").read_text())
    assert data["shape"] == [2, 1, 2, 1]
    assert [p["stable"] for p in data["points"]] == [True, True, False, True]
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    assert [float(r["L11"]) for r in rows] == [0.0, 0.0, 0.1, 0.1]


def test_sweep_reaction_needs_two_or_four_numbers(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["sweep", str(EXAMPLES / "paper.toml"), "--out", str(tmp_path / "s")]
    assert cli.main([*argv, "--reaction", "1 2 3"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--reaction" in err
