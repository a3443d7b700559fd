"""The CLI's bad-input catalogue (issue #8, item 1).

Every case runs :func:`continuum_ctrl.cli.main` in-process on one bad input and checks the
contract of the CLI's module docstring:

- exit status 2;
- nothing on stdout and exactly one stderr line, starting ``continuum-ctrl: error:``, that
  names the offending scenario key or command-line argument (the ``fragments``);
- no traceback;
- nothing is written anywhere: the listing of the test's temporary directory (which holds
  the scenario files and every output path) is the same before and after.

One subprocess case checks that ``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from continuum_ctrl import cli

GOOD = "[network]\nn_agents = 4\n[simulation]\nt_final = 1.0\nsamples = 5\n"


def _listing(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


def _one_error_line(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1, f"expected one stderr line, got {len(lines)}:\n{err}"
    assert lines[0].startswith("continuum-ctrl: error: "), err
    assert "Traceback" not in err
    return lines[0]


def _write(tmp: Path, text: str | bytes, name: str = "scenario.toml") -> Path:
    path = tmp / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return path


Argv = Callable[[Path], list[str]]


def _sim(text: str | bytes, *extra: str) -> Argv:
    """``simulate <scenario with text> --out <tmp>/out [extra]``."""
    return lambda tmp: ["simulate", str(_write(tmp, text)), "--out", str(tmp / "out"), *extra]


def _cert(text: str | bytes, *extra: str) -> Argv:
    """``certify <scenario with text> --json <tmp>/out/c.json --no-simulate [extra]``."""
    return lambda tmp: [
        "certify", str(_write(tmp, text)), "--json", str(tmp / "out" / "c.json"),
        "--no-simulate", *extra,
    ]


def _blocked(tmp: Path) -> Path:
    """A regular file, so that any path under it cannot be created."""
    return _write(tmp, "not a directory", "a_file")


CATALOGUE: list = [
    # -- the scenario file itself -----------------------------------------------------
    pytest.param(
        lambda tmp: ["simulate", str(tmp / "missing.toml"), "--out", str(tmp / "out")],
        ("not found", "missing.toml"),
        id="simulate-missing-file",
    ),
    pytest.param(
        lambda tmp: ["certify", str(tmp / "missing.toml"), "--json", str(tmp / "c.json")],
        ("not found", "missing.toml"),
        id="certify-missing-file",
    ),
    pytest.param(
        lambda tmp: ["simulate", str(tmp), "--out", str(tmp / "out")],
        ("scenario path is a directory",),
        id="directory-as-scenario",
    ),
    pytest.param(_sim("[network]\nn_agents = = 3\n"), ("TOML", "line 2"), id="toml-syntax"),
    pytest.param(_cert("[leader]\nK = [5.0, 8.0\n"), ("TOML", "line"), id="toml-unclosed-list"),
    pytest.param(_sim(b"[network]\nD = [0.1, 0.1] # \xff\xfe\n"), ("UTF-8",), id="not-utf8"),
    # -- keys ------------------------------------------------------------------------
    pytest.param(
        _sim("[network]\nn_agent = 10\n"),
        ("`network.n_agent`", "did you mean 'n_agents'"),
        id="misspelt-key",
    ),
    pytest.param(
        _cert("[netwrok]\nn_agents = 10\n"),
        ("`netwrok`", "did you mean 'network'"),
        id="misspelt-table",
    ),
    pytest.param(_sim("[plot]\ndpi = 100\n"), ("`plot`", "valid keys"), id="unknown-table"),
    pytest.param(
        _sim("[simulation]\ninitial = { kind = \"gaussian\", sed = 1 }\n"),
        ("`simulation.initial.sed`", "did you mean 'seed'"),
        id="misspelt-nested-key",
    ),
    pytest.param(_sim("network = 3\n"), ("`network`", "table"), id="section-not-a-table"),
    # -- D, K ------------------------------------------------------------------------
    pytest.param(
        _cert("[network]\nD = [[1.0, 2.0], [2.0, 1.0]]\n"),
        ("`network.D`", "positive definite"),
        id="D-indefinite",
    ),
    pytest.param(
        _cert("[network]\nD = [[1.0, 0.5], [0.0, 1.0]]\n"),
        ("`network.D`", "symmetric"),
        id="D-not-symmetric",
    ),
    pytest.param(_sim("[network]\nD = [-0.015, 0.015]\n"), ("`network.D`",), id="D-negative"),
    pytest.param(_sim("[network]\nD = [nan, 0.015]\n"), ("`network.D`", "finite"), id="D-nan"),
    pytest.param(_cert("[leader]\nK = [inf, 8.0]\n"), ("`leader.K`", "finite"), id="K-inf"),
    pytest.param(_cert("[leader]\nK = [1.0, 2.0, 3.0]\n"), ("`leader.K`",), id="K-3-numbers"),
    pytest.param(_sim('[leader]\nK = "diag(5, 8)"\n'), ("`leader.K`",), id="K-string"),
    pytest.param(
        _sim("[formation]\ncoefficients = [1.0, 2.0]\n"),
        ("`formation.coefficients`",),
        id="formation-shape",
    ),
    # -- sizes -----------------------------------------------------------------------
    pytest.param(
        _sim("[network]\nn_agents = 1000000000000\n"),
        ("`network.n_agents`", "GiB"),
        id="n_agents-1e12-in-file",
    ),
    pytest.param(
        _cert("[network]\nn_agents = 10.5\n"),
        ("`network.n_agents`", "integer"),
        id="n_agents-float",
    ),
    pytest.param(_sim(GOOD, "--agents", "1"), ("--agents", ">= 2"), id="simulate-agents-1"),
    pytest.param(_cert(GOOD, "--agents", "1"), ("--agents", ">= 2"), id="certify-agents-1"),
    pytest.param(
        _sim(GOOD, "--agents", str(10**12)), ("--agents", "GiB"), id="simulate-agents-1e12"
    ),
    pytest.param(
        _cert(GOOD, "--agents", str(10**12)), ("--agents", "GiB"), id="certify-agents-1e12"
    ),
    # -- times and samples -------------------------------------------------------------
    pytest.param(
        _sim("[simulation]\nsamples = 1\n"), ("`simulation.samples`", ">= 2"), id="samples-1"
    ),
    pytest.param(
        _cert("[simulation]\nsamples = 1\n"), ("`simulation.samples`",), id="certify-samples-1"
    ),
    pytest.param(
        _sim("[simulation]\nt_final = -1.0\n"), ("`simulation.t_final`", "> 0"), id="t_final<0"
    ),
    pytest.param(
        _sim("[simulation]\nt_final = inf\n"), ("`simulation.t_final`", "finite"), id="t_final-inf"
    ),
    pytest.param(
        _sim('[simulation]\nmethod = "rk45"\n'), ("`simulation.method`", "rk45"), id="method-typo"
    ),
    pytest.param(
        _sim('[simulation]\ninitial = { kind = "gauss" }\n'),
        ("`simulation.initial.kind`",),
        id="initial-kind-typo",
    ),
    # -- disturbances ------------------------------------------------------------------
    pytest.param(
        _sim('[disturbance]\nkind = "constnat"\nvalue = [1.0, 0.0]\n'),
        ("`disturbance.kind`", "constnat"),
        id="disturbance-kind-typo",
    ),
    pytest.param(
        _cert('[disturbance]\nkind = "sine"\namplitude = [1.0, 1.0]\n'),
        ("`disturbance`", "frequency"),
        id="sine-without-frequency",
    ),
    pytest.param(
        _sim('[disturbance]\nkind = "step"\nvalue = [1.0, 1.0]\ntime = -1.0\n'),
        ("`disturbance`", "`time`"),
        id="step-time<0",
    ),
    # -- outputs -----------------------------------------------------------------------
    pytest.param(
        lambda tmp: ["simulate", str(_write(tmp, GOOD)), "--out", str(_blocked(tmp) / "out")],
        ("--out",),
        id="simulate-out-under-a-file",
    ),
    pytest.param(
        lambda tmp: ["simulate", str(_write(tmp, GOOD)), "--out", str(_blocked(tmp))],
        ("--out", "not a directory"),
        id="simulate-out-is-a-file",
    ),
    pytest.param(
        lambda tmp: ["certify", str(_write(tmp, GOOD)), "--json", str(tmp), "--no-simulate"],
        ("--json", "directory"),
        id="certify-json-is-a-directory",
    ),
    pytest.param(
        lambda tmp: ["certify", str(_write(tmp, GOOD)), "--out", str(_blocked(tmp) / "rep")],
        ("--out",),
        id="certify-out-under-a-file",
    ),
    pytest.param(
        lambda tmp: ["certify", str(_write(tmp, GOOD))],
        ("--json", "--out"),
        id="certify-without-output",
    ),
    pytest.param(
        lambda tmp: ["bode", str(_write(tmp, GOOD)), "--out", str(tmp / "bode.txt")],
        ("--out", "PNG"),
        id="bode-out-not-png",
    ),
]


@pytest.mark.parametrize(("argv", "fragments"), CATALOGUE)
def test_bad_input_is_one_line_exit_2_and_writes_nothing(
    argv: Argv, fragments: tuple[str, ...], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = argv(tmp_path)  # writes the scenario (and blocker) files
    before = _listing(tmp_path)
    rc = cli.main(args)
    captured = capsys.readouterr()
    assert rc == 2, captured
    assert captured.out == ""
    line = _one_error_line(captured.err)
    for fragment in fragments:
        assert fragment in line, f"{fragment!r} not in {line!r}"
    assert _listing(tmp_path) == before, "bad input wrote something"


def test_catalogue_size(tmp_path: Path) -> None:
    """The issue asks for at least 15 CLI cases across simulate and certify; we have more."""
    ids = [p.id for p in CATALOGUE]
    assert len(ids) == len(set(ids)) >= 30
    commands = [p.values[0](tmp_path)[0] for p in CATALOGUE]
    assert commands.count("simulate") >= 15 and commands.count("certify") >= 10


# -- known failures (bugs reported to the lead; each keeps its failing input) ----------------
def test_certify_json_under_a_file_names_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scen = _write(tmp_path, GOOD)
    target = _blocked(tmp_path) / "sub" / "c.json"
    before = _listing(tmp_path)
    rc = cli.main(["certify", str(scen), "--json", str(target), "--no-simulate"])
    line = _one_error_line(capsys.readouterr().err)
    assert rc == 2
    assert _listing(tmp_path) == before
    assert "--json" in line, line


def test_absurd_sample_count_is_refused_with_an_estimate(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scen = _write(tmp_path, "[simulation]\nsamples = 1000000000000000\n")
    before = _listing(tmp_path)
    rc = cli.main(["simulate", str(scen), "--out", str(tmp_path / "out")])
    line = _one_error_line(capsys.readouterr().err)
    assert rc == 2
    assert "`simulation.samples`" in line and "GiB" in line
    assert _listing(tmp_path) == before


def test_result_too_large_names_scenario_keys_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scen = _write(tmp_path, "[network]\nn_agents = 10000000\n")
    before = _listing(tmp_path)
    rc = cli.main(["simulate", str(scen), "--out", str(tmp_path / "out")])
    line = _one_error_line(capsys.readouterr().err)
    assert rc == 2 and "GiB" in line
    assert "`simulation.samples`" in line, line
    assert _listing(tmp_path) == before, "the --out directory was created before the refusal"


def test_absurd_t_final_is_refused_or_finite(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scen = _write(tmp_path, "[simulation]\nt_final = 1e308\nsamples = 3\n")
    rc = cli.main(["simulate", str(scen), "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err
    assert rc in (0, 2), err
    if rc == 2:
        assert "`simulation.t_final`" in _one_error_line(err)


def test_empty_out_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    scen = _write(tmp_path, GOOD)
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    rc = cli.main(["simulate", str(scen), "--out", "", "--quiet"])
    err = capsys.readouterr().err
    assert list(cwd.iterdir()) == [], "wrote into the current directory"
    assert rc == 2
    assert "--out" in _one_error_line(err)


_PROC = Path("/proc")
_ROOT = hasattr(os, "geteuid") and os.geteuid() == 0


@pytest.mark.skipif(not _PROC.is_dir(), reason="needs Linux /proc (a directory refusing files)")
def test_certify_json_in_a_directory_refusing_files_names_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scen = _write(tmp_path, GOOD)
    rc = cli.main(["certify", str(scen), "--json", str(_PROC / "c.json"), "--no-simulate"])
    line = _one_error_line(capsys.readouterr().err)
    assert rc == 2
    assert "--json" in line, line


@pytest.mark.skipif(not _PROC.is_dir(), reason="needs Linux /proc (a directory refusing files)")
def test_simulate_out_refusing_files_names_out(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scen = _write(tmp_path, GOOD)
    rc = cli.main(["simulate", str(scen), "--out", str(_PROC), "--quiet"])
    line = _one_error_line(capsys.readouterr().err)
    assert rc == 2
    assert "--out" in line, line


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["simulate", "s.toml", "--out", "o", "--method", "rk4"], "--method"),
        (["simulate", "s.toml", "--out", "o", "--agents", "ten"], "--agents"),
        (["certify", "s.toml", "--json", "c.json", "--structure", "full"], "--structure"),
        (["simulate", "s.toml"], "--out"),
    ],
    ids=["method-choice", "agents-not-int", "structure-choice", "out-missing"],
)
def test_usage_errors_are_one_line(
    argv: list[str], fragment: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert cli.main(argv) == 2
    assert fragment in _one_error_line(capsys.readouterr().err)


# -- --debug --------------------------------------------------------------------------------
def test_debug_shows_the_traceback_and_default_does_not(tmp_path: Path) -> None:
    """The real process: without --debug one line and exit 2; with it the traceback."""
    scen = _write(tmp_path, "[network]\nn_agent = 10\n")
    cmd = [sys.executable, "-m", "continuum_ctrl.cli"]
    args = ["simulate", str(scen), "--out", str(tmp_path / "out")]
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    plain = subprocess.run([*cmd, *args], capture_output=True, text=True, timeout=120, env=env)
    assert plain.returncode == 2
    assert "`network.n_agent`" in _one_error_line(plain.stderr)
    debug = subprocess.run(
        [*cmd, "--debug", *args], capture_output=True, text=True, timeout=120, env=env
    )
    assert debug.returncode not in (0, 2)
    assert "Traceback (most recent call last)" in debug.stderr
    assert "ScenarioError" in debug.stderr and "`network.n_agent`" in debug.stderr
    assert not (tmp_path / "out").exists()
