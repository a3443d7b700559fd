"""Certificate reports (continuum_ctrl.report) and the ``certify --out`` / ``bode`` commands."""

from __future__ import annotations

import html
import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import continuum_ctrl as cc
from continuum_ctrl import cli
from continuum_ctrl.report import Report, build_report, convergence_table, fmt

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture(scope="module")
def paper_report() -> Report:
    cert = cc.Scenario().certify()
    return build_report(cert, convergence_sizes=(10, 20, 40))


def test_report_has_every_section(paper_report) -> None:  # type: ignore[no-untyped-def]
    md = paper_report.to_markdown()
    page = paper_report.to_html()
    for title in (
        "Verdict",
        "Model and scenario",
        "The paper's condition",
        "Spectrum",
        "Gains",
        "LMI certificates",
        "L2-gain bounds",
        "The paper's claims",
        "Convergence in N",
        "Figures",
    ):
        assert title in md
        assert html.escape(title) in page
    assert "Certified for the chain of N = 10 agents" in paper_report.data["verdict"]
    assert set(paper_report.figures) >= {"bode.png", "convergence.png", "simulation_paths.png"}


def test_html_is_self_contained(paper_report) -> None:  # type: ignore[no-untyped-def]
    """No external URL: every image is a data URI, and there are no links or remote CSS."""
    page = paper_report.to_html()
    assert "http://" not in page and "https://" not in page
    sources = re.findall(r'(?:src|href)="([^"]*)"', page)
    assert sources and all(s.startswith("data:image/png;base64,") for s in sources)


def test_markdown_html_and_json_say_the_same_numbers(paper_report) -> None:  # type: ignore[no-untyped-def]
    """Every table cell is rendered once and appears identically in Markdown and HTML; the
    headline numbers are the JSON's, formatted by the one formatter."""
    md = paper_report.to_markdown()
    page = paper_report.to_html()
    for _title, _header, rows, _text in paper_report.sections():
        for row in rows:
            for cell in row:
                assert cell.replace("|", "\\|") in md
                assert html.escape(cell) in page
    data = paper_report.data
    for ch, gain in data["gains"].items():
        for key in ("hinf", "upper_bound", "analytic"):
            text = fmt(gain[key])
            assert text in md and text in page, (ch, key, text)
    assert fmt(data["spectrum"]["decay_rate"]) in md
    assert fmt(data["spectrum"]["decay_rate"]) in page


def test_convergence_orders_are_two() -> None:
    """Reference: the chain's slowest eigenvalue and its DC profile converge at O(h²)
    (second-order differences, second-order ghost node), so log₂(e_N/e_2N) → 2."""
    rows = convergence_table(cc.Scenario(), (20, 40, 80))
    for r in rows[1:]:
        assert abs(r["decay_rate_order"] - 2.0) < 0.05
        assert abs(r["hinf_formation_order"] - 2.0) < 0.05
        assert abs(r["hinf_leader"] - 1 / 6) < 1e-12


@pytest.mark.parametrize(
    ("toml", "phrases"),
    [
        (
            "[leader]\nK = [0.0, 0.0]\n",
            ("The paper's condition does not hold", "but the system is certified stable by"),
        ),
        (
            "[leader]\nK = [-0.5, 3.0]\n",
            ("The paper's condition does not hold", "but the system is certified stable by"),
        ),
        (
            '[disturbance]\nkind = "constant"\nvalue = [0.1, -0.05]\n',
            ("Theorem 2 does not hold for this disturbance",),
        ),
    ],
)
def test_report_says_it_plainly(tmp_path: Path, toml: str, phrases: tuple[str, ...]) -> None:
    """The verdict names the paper's failures where they apply (K = 0: σ1 = 0 ≤ σ2, yet
    k = 0 > −1 is stable; a constant w leaves the offset θ(I + K)⁻¹w̄)."""
    path = tmp_path / "s.toml"
    path.write_text(toml)
    report = build_report(
        cc.Scenario.from_toml(path).certify(), convergence_sizes=None, figures=False
    )
    for phrase in phrases:
        assert phrase in report.data["verdict"]
        assert phrase in report.to_markdown()
        assert html.escape(phrase) in report.to_html()


def test_certify_out_writes_report(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "rep"
    rc = cli.main(
        [
            "certify",
            str(EXAMPLES / "paper.toml"),
            "--out",
            str(out),
            "--convergence",
            "10,20",
            "--quiet",
        ]
    )
    assert rc == 0
    for name in ("report.html", "report.md", "certificate.json", "bode.png"):
        assert (out / name).stat().st_size > 0
    data = json.loads((out / "certificate.json").read_text())
    assert [r["n_agents"] for r in data["convergence"]] == [10, 20]
    assert fmt(data["gains"]["w->leader_error"]["hinf"]) in (out / "report.html").read_text()
    assert capsys.readouterr().out == ""


def test_certify_needs_an_output(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["certify", str(EXAMPLES / "paper.toml")]) == 2
    assert "--json" in capsys.readouterr().err


def test_bode_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "b.png"
    rc = cli.main(
        [
            "bode",
            str(EXAMPLES / "paper.toml"),
            "--out",
            str(target),
            "--K",
            "5 8",
            "--K",
            "1,1",
            "--K",
            "2 0.5 0 3",
        ]
    )
    assert rc == 0
    assert target.stat().st_size > 20_000
    assert "3 leader gain(s)" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("extra", "fragment"),
    [(["--K", "5 8 1"], "--K"), (["--K", "a b"], "--K"), (["--agents", "1"], "--agents")],
)
def test_bode_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], fragment: str
) -> None:
    rc = cli.main(["bode", str(EXAMPLES / "paper.toml"), "--out", str(tmp_path / "b.png"), *extra])
    assert rc == 2
    assert fragment in capsys.readouterr().err


def test_bode_refuses_non_png(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc = cli.main(["bode", str(EXAMPLES / "paper.toml"), "--out", str(tmp_path / "b.txt")])
    assert rc == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "PNG" in err


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.mark.skipif(CHROMIUM is None, reason="no headless Chromium on this machine")
def test_html_report_renders_in_a_real_browser(paper_report, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """Headless Chromium renders report.html offline into a screenshot that is not blank.

    (Looked at by eye when this test was written: verdict box, tables and figures.)
    """
    paths = paper_report.write(tmp_path / "rep")
    page = next(p for p in paths if p.name == "report.html")
    shot = tmp_path / "shot.png"
    subprocess.run(
        [
            CHROMIUM,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            f"--user-data-dir={tmp_path / 'profile'}",
            "--window-size=1280,2400",
            f"--screenshot={shot}",
            page.as_uri(),
        ],
        check=True,
        capture_output=True,
        timeout=120,
    )
    import matplotlib.image as mpimg

    pixels = mpimg.imread(shot)
    assert pixels.shape[0] >= 2000 and pixels.shape[1] == 1280
    assert float(np.std(pixels[..., :3])) > 0.05  # text, tables and figures, not a blank page


@pytest.mark.parametrize("name", ["reaction", "distributed_integral", "dirichlet_leader"])
def test_general_scenario_report(name: str) -> None:
    """Reference: the chain's decay rate and the H∞ of every channel converge at O(h²) to the
    closed forms (issue 6; the integral's chain value is exactly I − h²/(12d), order 2),
    except the Dirichlet leader's L2 gain, whose chain value (1 − h⁴)^{1/2}/(2d√30)
    converges at order 4; the report renders every channel ``w->NAME``, with the same
    cells in Markdown and HTML."""
    path = Path(__file__).resolve().parent.parent / "examples" / f"{name}.toml"
    scenario = cc.Scenario.from_toml(path)
    report = build_report(scenario.certify(), convergence_sizes=(20, 40, 80))
    md, page = report.to_markdown(), report.to_html()
    for _title, _header, rows, _text in report.sections():
        for row in rows:
            for cell in row:
                assert cell.replace("|", "\\|") in md and html.escape(cell) in page
    for ch in scenario.network.channels:
        assert f"H∞ {ch}" in md
    for r in report.data["convergence"][1:]:
        assert abs(r["decay_rate_order"] - 2.0) < 0.1
        for ch, order in r["hinf_order"].items():
            expected = 4.0 if name == "dirichlet_leader" else 2.0
            assert order is not None and abs(order - expected) < 0.1, (ch, order)
    assert "bode.png" in report.figures and "convergence.png" in report.figures


@pytest.mark.parametrize(
    "text",
    [
        "[leader]\nK = [-2.0, 5.0]\n",  # the paper's chain with k < -1
        "[network]\nreaction = [0.16, 0.16]\n[leader]\nboundary = 'dirichlet'\n"
        "[disturbance]\nlocation = 'distributed'\n",  # λ = 0.16 > dπ² = 0.148
    ],
)
def test_unstable_report_says_so_without_crashing(tmp_path: Path, text: str) -> None:
    """Reference: an unstable PDE has H∞ = ∞ (JSON null, "unbounded" in the text); for
    Dirichlet–Dirichlet reaction the growth rate is λ − dπ² = 0.16 − 0.015π² > 0 (closed form),
    and for k = −2 the Robin root of the paper's case. The report is written and says
    "unstable" with the chain's growth rate."""
    import tomllib

    scenario = cc.Scenario.from_dict(tomllib.loads(text))
    report = build_report(scenario.certify(simulate=False), convergence_sizes=(10, 20))
    md = report.to_markdown()
    growth = report.data["stability_certificate"]["growth_rate"]
    assert growth > 0 and f"γ = {fmt(growth)}" in md
    assert "Not stable" in report.data["verdict"] and "unbounded" in md
    if "reaction" in text:
        pde = 0.16 - 0.015 * np.pi**2
        assert report.data["spectrum"]["analytic_decay_rate"] == pytest.approx(-pde, rel=1e-12)
    json.dumps(report.data, allow_nan=False)


def test_certify_convergence_without_report(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Reference: the distributed-integral chain value is exactly (4 + k)/(12d(1 + k)) −
    h²/(12d) (tests/test_general_gains.py), so its observed order is 2 to rounding; the table
    goes to the JSON and to stdout."""
    from continuum_ctrl import cli

    path = Path(__file__).resolve().parent.parent / "examples" / "distributed_integral.toml"
    target = tmp_path / "c.json"
    assert (
        cli.main(["certify", str(path), "--json", str(target), "--convergence", "10,20,40"]) == 0
    )
    rows = json.loads(target.read_text())["convergence"]
    assert [r["n_agents"] for r in rows] == [10, 20, 40]
    for r in rows[1:]:
        assert r["hinf_order"]["w->mean_error"] == pytest.approx(2.0, abs=1e-6)
    out = capsys.readouterr().out
    assert "H∞ w->mean_error" in out and "PDE" in out
def test_large_chain_report_states_what_was_skipped() -> None:
    """N = 1200 (natural route): the report lists every skipped part with its reason.

    Reference: ``Certificate.skipped`` (the JSON's "skipped"), rendered as one table in both
    Markdown and HTML; no skipped section at N = 10 (``test_report_has_every_section``'s
    report has none).
    """
    cert = cc.Scenario(n_agents=1200).certify(simulate=False)
    report = build_report(cert, convergence_sizes=None, figures=False)
    md, page = report.to_markdown(), report.to_html()
    assert "Not computed at this size" in md and "Not computed at this size" in page
    for item in report.data["skipped"]:
        assert item["reason"] in md and html.escape(item["reason"]) in page


def test_small_chain_report_has_no_skipped_section(paper_report) -> None:  # type: ignore[no-untyped-def]
    """N = 10: nothing is skipped, so no such section (reference: DESIGN.md §6 at N = 10)."""
    assert paper_report.data["skipped"] == []
    assert "Not computed at this size" not in paper_report.to_markdown()


def test_curve_and_anchor_sections_say_the_json_numbers() -> None:
    """The 'Curved formation' and 'Anchor offset' sections print the JSON's own numbers
    (rendering check: same fmt() of the same values in Markdown and HTML)."""
    from continuum_ctrl import Scenario
    from continuum_ctrl.report import build_report, fmt

    sc = Scenario.from_dict(
        {
            "network": {"n_agents": 10, "D": [1.0, 1.0]},
            "leader": {"K": [8.0, 8.0]},
            "formation": {"family": "arc", "radius": 1.0, "angle": 2.0},
            "disturbance": {"kind": "none"},
            "simulation": {"t_final": 10.0, "samples": 11},
        }
    )  # anchor at the origin, x̄(0) = (1, 0): the offset is reported without a fix
    from continuum_ctrl.errors import FormationWarning

    with pytest.warns(FormationWarning, match="settles on a curve"):
        cert = sc.certify()
    report = build_report(cert, convergence_sizes=None, figures=False)
    md, page = report.to_markdown(), report.to_html()
    study = report.data["anchor_offset"]
    for text in (md, page):
        assert "Curved formation (issue 7)" in text and "Anchor offset (issue 7, item 3)" in text
        assert fmt(report.data["formation"]["simulated_final_error"]) in text
        assert fmt(study["paper_setting"]["settled_error"]) in text
        assert fmt(study["fixed_setting"]["simulated_final_error"]) in text
    assert study["fix"] == "none" and study["fixed_setting"]["settled_error"] == 0.0
