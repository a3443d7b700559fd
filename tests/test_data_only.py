"""Inputs are data only (issue #8, item 5).

Scenario files are parsed by :mod:`tomllib` and checked key by key: a value that looks like
code stays a string and is refused by the key's validation, never evaluated. Nothing in the
package unpickles or evaluates (checked on the source), and the command line writes only
under the directory or file the user names.
"""

from __future__ import annotations

import ast
import os
from pathlib import Path

import pytest

import continuum_ctrl
from continuum_ctrl import cli

PACKAGE = Path(continuum_ctrl.__file__).parent

# calls that evaluate or deserialize code-bearing input
FORBIDDEN_CALLS = {"eval", "exec", "compile", "__import__"}
FORBIDDEN_MODULES = {"pickle", "cPickle", "dill", "shelve", "marshal", "joblib", "yaml"}


def _sources() -> list[Path]:
    files = sorted(PACKAGE.rglob("*.py"))
    assert len(files) > 20  # the whole package, not an empty glob
    return files


@pytest.mark.parametrize("path", _sources(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_package_never_evaluates_or_unpickles(path: Path) -> None:
    """Static check of the syntax tree: no eval/exec/compile/__import__ call, no import of
    a deserializer that can run code, and numpy loaders never with allow_pickle=True."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            func = node.func
            name = func.id if isinstance(func, ast.Name) else getattr(func, "attr", None)
            assert name not in FORBIDDEN_CALLS, f"{path}:{node.lineno}: {name}()"
            for kw in node.keywords:
                if kw.arg == "allow_pickle":
                    assert isinstance(kw.value, ast.Constant) and kw.value.value is False, (
                        f"{path}:{node.lineno}: allow_pickle"
                    )
        elif isinstance(node, ast.Import):
            for alias in node.names:
                assert alias.name.split(".")[0] not in FORBIDDEN_MODULES, (
                    f"{path}:{node.lineno}: import {alias.name}"
                )
        elif isinstance(node, ast.ImportFrom) and node.module:
            assert node.module.split(".")[0] not in FORBIDDEN_MODULES, (
                f"{path}:{node.lineno}: from {node.module} import"
            )


CODE = "__import__('os').system('touch {marker}')"


@pytest.mark.parametrize(
    ("table", "key", "named"),
    [
        ("network", "D", "`network.D`"),
        ("network", "n_agents", "`network.n_agents`"),
        ("leader", "K", "`leader.K`"),
        ("simulation", "t_final", "`simulation.t_final`"),
        ("formation", "coefficients", "`formation.coefficients`"),
    ],
)
def test_code_in_a_scenario_value_is_refused_not_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], table: str, key: str, named: str
) -> None:
    marker = tmp_path / "evaluated"
    scen = tmp_path / "s.toml"
    scen.write_text(f'[{table}]\n{key} = "{CODE.format(marker=marker)}"\n')
    rc = cli.main(["simulate", str(scen), "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2
    assert named in err
    assert not marker.exists(), "a scenario value was evaluated"
    assert not (tmp_path / "out").exists()


def test_code_in_a_disturbance_kind_is_refused_not_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    marker = tmp_path / "evaluated"
    scen = tmp_path / "s.toml"
    scen.write_text(f'[disturbance]\nkind = "{CODE.format(marker=marker)}"\n')
    assert cli.main(["certify", str(scen), "--json", str(tmp_path / "c.json")]) == 2
    assert "`disturbance.kind`" in capsys.readouterr().err
    assert not marker.exists()


def _snapshot(root: Path) -> dict[str, float]:
    return {str(p.relative_to(root)): p.stat().st_mtime for p in root.rglob("*")}


def test_outputs_stay_under_the_named_directory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """simulate, certify --out/--json and bode write only the files they report, and only
    under the named paths; the current directory and the scenario's directory are untouched
    (a scenario name with path separators does not steer any file name)."""
    scen_dir = tmp_path / "scenarios"
    scen_dir.mkdir()
    scen = scen_dir / "s.toml"
    scen.write_text(
        'name = "../../escaped"\n[network]\nn_agents = 6\n[simulation]\nt_final = 2.0\n'
        "samples = 5\n"
    )
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    before = _snapshot(tmp_path)
    outs = tmp_path / "outs"
    runs = [
        ["simulate", str(scen), "--out", str(outs / "sim"), "--quiet"],
        [
            "certify",
            str(scen),
            "--out",
            str(outs / "rep"),
            "--json",
            str(outs / "c.json"),
            "--convergence",
            "4,8",
            "--quiet",
        ],
        ["bode", str(scen), "--out", str(outs / "bode.png"), "--quiet"],
    ]
    for argv in runs:
        assert cli.main(argv) in (0, 3), argv
    after = _snapshot(tmp_path)
    new = sorted(set(after) - set(before))
    assert new, "nothing was written"
    assert all(p == "outs" or p.startswith("outs" + os.sep) for p in new), new
    assert {k: v for k, v in after.items() if not k.startswith("outs")} == before
    assert not list(tmp_path.parent.glob("escaped*"))
