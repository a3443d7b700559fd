"""Certificate reports: one self-contained HTML file, Markdown with PNGs, and the JSON.

:func:`build_report` turns a :class:`~continuum_ctrl.analysis.certificate.Certificate`
into a :class:`Report` — the certificate's JSON plus a convergence study in N and the
figures (simulation, Bode / singular values, convergence). :meth:`Report.write` writes
``report.html`` (figures embedded as data URIs: no network access needed to view it, no
external URL), ``report.md`` with the PNG files beside it, and ``certificate.json``.
Markdown and HTML are rendered from the same rows with the same number formatting, so
they say the same numbers as each other and as the JSON.
"""

from __future__ import annotations

import base64
import html
import io
import itertools
import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import __version__
from .errors import ParameterError

if TYPE_CHECKING:
    from .analysis.certificate import Certificate
    from .scenario import Scenario

__all__ = ["CONVERGENCE_SIZES", "Report", "build_report", "convergence_table", "fmt"]

CONVERGENCE_SIZES = (10, 20, 40, 80, 160)
"""Chain sizes of the convergence study (DESIGN: the N → ∞ limit is supported, not proved)."""

Progress = Callable[[str, int, int], None]


def fmt(value: Any, digits: int = 6) -> str:
    """The one number format of the reports (Markdown and HTML alike)."""
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        if not np.isfinite(value):
            return "unbounded" if value > 0 else "−unbounded"
        return f"{float(value):.{digits}g}"
    if isinstance(value, dict) and set(value) == {"re", "im"}:
        return (
            f"{value['re']:.{digits}g} {'+' if value['im'] >= 0 else '−'} {abs(value['im']):.3g}i"
        )
    return str(value)


def convergence_table(
    scenario: Scenario, sizes: Sequence[int] = CONVERGENCE_SIZES, progress: Progress | None = None
) -> list[dict[str, Any]]:
    """Decay rate and H∞ of both channels for the chain at each N, beside the PDE values.

    Observed orders log₂(e_N / e_{2N}) are added when the sizes double. Beyond the paper's
    case (issue 6) every channel ``"w->NAME"`` of the network is tabulated
    (:func:`general_convergence_table`).
    """
    from .analysis.gains import hinf_norm
    from .analysis.spectrum import closed_loop_spectrum

    if not scenario.network.is_paper_case:
        return general_convergence_table(scenario, sizes, progress)
    rows: list[dict[str, Any]] = []
    for i, n in enumerate(sizes):
        if progress is not None:
            progress(f"convergence N = {n}", i, len(sizes))
        spec = closed_loop_spectrum(scenario.network, n)
        lead = hinf_norm(scenario.network, n, decay_rate=spec.decay_rate)
        form = hinf_norm(
            scenario.network, n, channel="w->formation_error", decay_rate=spec.decay_rate
        )
        rows.append(
            {
                "n_agents": int(n),
                "decay_rate": spec.decay_rate,
                "decay_rate_analytic": spec.analytic_decay_rate,
                "hinf_leader": lead.hinf if np.isfinite(lead.hinf) else None,
                "hinf_leader_analytic": lead.analytic,
                "hinf_formation": form.hinf if np.isfinite(form.hinf) else None,
                "hinf_formation_analytic": form.analytic,
            }
        )
    if progress is not None:
        progress("convergence done", len(sizes), len(sizes))
    for key in ("decay_rate", "hinf_formation"):
        for a, b in itertools.pairwise(rows):
            ref = a.get(f"{key}_analytic")
            ok = ref is not None and a[key] is not None and b[key] is not None
            if ok and b["n_agents"] == 2 * a["n_agents"]:
                ea, eb = abs(a[key] - ref), abs(b[key] - ref)
                b[f"{key}_order"] = float(np.log2(ea / eb)) if ea > 0 and eb > 0 else None
    return rows


def general_convergence_table(
    scenario: Scenario, sizes: Sequence[int] = CONVERGENCE_SIZES, progress: Progress | None = None
) -> list[dict[str, Any]]:
    """Per N: decay rate and, for every channel, ``hinf[ch]``, ``hinf_analytic[ch]`` and the
    observed order ``hinf_order[ch]`` = log₂(e_N/e_2N) when the sizes double."""
    from .analysis.gains import hinf_norm
    from .analysis.spectrum import closed_loop_spectrum

    net = scenario.network
    rows: list[dict[str, Any]] = []
    for i, n in enumerate(sizes):
        if progress is not None:
            progress(f"convergence N = {n}", i, len(sizes))
        spec = closed_loop_spectrum(net, n)
        gains = {
            ch: hinf_norm(net, n, channel=ch, decay_rate=spec.decay_rate) for ch in net.channels
        }
        row: dict[str, Any] = {}
        if getattr(net, "leader_law", None) is not None:
            row["certified_decay_rate"] = _certified_decay_rate(net, n, spec)
        rows.append(
            {
                "n_agents": int(n),
                "decay_rate": spec.decay_rate,
                "decay_rate_analytic": spec.analytic_decay_rate,
                **row,
                "hinf": {ch: g.hinf if np.isfinite(g.hinf) else None for ch, g in gains.items()},
                "hinf_analytic": {ch: g.analytic for ch, g in gains.items()},
                "hinf_order": dict.fromkeys(gains),
            }
        )
    if progress is not None:
        progress("convergence done", len(sizes), len(sizes))
    for a, b in itertools.pairwise(rows):
        if b["n_agents"] != 2 * a["n_agents"]:
            continue
        ref = a["decay_rate_analytic"]
        b["decay_rate_order"] = _order(a["decay_rate"], b["decay_rate"], ref)
        if "certified_decay_rate" in b:
            b["certified_decay_rate_order"] = _order(
                a["certified_decay_rate"], b["certified_decay_rate"], ref
            )
        for ch in net.channels:
            b["hinf_order"][ch] = _order(a["hinf"][ch], b["hinf"][ch], a["hinf_analytic"][ch])
    return rows


CERTIFIED_DECAY_MAX_AGENTS = 160
"""The convergence table's certified decay rate (a dense Lyapunov equation) up to this N."""


def _certified_decay_rate(net: Any, n: int, spec: Any) -> float | None:
    """The decay rate a Lyapunov-equation P proves (verified with its rounding margin) for
    α = (1 − 10⁻⁶)·(the chain's spectral rate); None beyond
    :data:`CERTIFIED_DECAY_MAX_AGENTS`, for an unstable loop, or if not verified."""
    from .analysis.lmi import lyapunov_equation_certificate

    if n > CERTIFIED_DECAY_MAX_AGENTS or not spec.stable:
        return None
    cert = lyapunov_equation_certificate(net, n, target=spec.decay_rate * (1.0 - 1e-6))
    return cert.value if cert.verified else None


def _order(a: float | None, b: float | None, ref: float | None) -> float | None:
    if a is None or b is None or ref is None or not np.isfinite(ref):
        return None
    ea, eb = abs(a - ref), abs(b - ref)
    return float(np.log2(ea / eb)) if ea > 0 and eb > 0 else None


@dataclass
class Report:
    """The report's data (JSON-ready) and its figures (PNG bytes by file name)."""

    data: dict[str, Any]
    figures: dict[str, bytes] = field(default_factory=dict)

    # -- rendering -----------------------------------------------------------------
    def sections(self) -> list[tuple[str, list[str], list[list[str]], str]]:
        """(title, header, rows, text) for each table section, shared by MD and HTML."""
        d = self.data
        out: list[tuple[str, list[str], list[list[str]], str]] = []
        sc = d["scenario"]
        out.append(
            (
                "Model and scenario",
                ["quantity", "value"],
                [
                    ["agents N (chain)", fmt(d["discretisation"]["n_agents"])],
                    ["states", fmt(d["discretisation"]["n_states"])],
                    ["scheme", sc["network"]["scheme"]],
                    ["D", fmt(sc["network"]["D"])],
                    ["K", fmt(sc["leader"].get("K"))],
                    *_law_rows(d.get("leader_law")),
                    *_general_rows(sc),
                    _formation_row(sc["formation"]),
                    [
                        "anchor",
                        fmt(sc["anchor"]["position"])
                        + (f" (fix = {sc['anchor']['fix']})" if "fix" in sc["anchor"] else ""),
                    ],
                    ["disturbance", _describe_disturbance(sc["disturbance"])],
                    [
                        "simulation",
                        f"t ∈ [0, {fmt(sc['simulation']['t_final'])}], "
                        f"{sc['simulation']['samples']} samples",
                    ],
                ],
                "The PDE x_t = D x_θθ, x(0) = anchor, x_θ(1) = u + w with the leader law (9), "
                "discretised as the chain of the paper's Remark 2."
                if "outputs" not in sc
                else "The PDE x_t = D x_θθ + B x_θ + Λ x + b(θ) w_d with the end conditions "
                "above and the leader law u = −K y(1) (u = 0 at a Dirichlet leader), "
                "discretised by the chain with second-order ghost nodes (issue 6)."
                if "leader_law" not in d
                else "The PDE x_t = D x_θθ + B x_θ + Λ x + b(θ) w_d with the end conditions "
                f"above under the {_LAW_TEXT[d['leader_law']['law']]}, discretised by the "
                "chain with second-order ghost nodes (issues 6, 7).",
            )
        )
        if d.get("formation"):
            out.append(_formation_section(d["formation"]))
        if d.get("anchor_offset"):
            out.append(_anchor_section(d["anchor_offset"]))
        pc, tc = d["paper_condition"], d["tight_condition"]
        out.append(
            (
                "The paper's condition and the tight condition",
                ["condition", "values", "holds"],
                [
                    [
                        "paper: σ2 < σ1",
                        f"σ1 = {fmt(pc['sigma1'])}, σ2 = {fmt(pc['sigma2'])}, "
                        f"σ3 = {fmt(pc['sigma3'])}",
                        fmt(pc["holds"]),
                    ],
                    [
                        "tight: λmin(K + Kᵀ) > −2",
                        f"λmin(K + Kᵀ) = {fmt(tc['lambda_min_K_sym'])}",
                        fmt(tc["holds"]),
                    ],
                    [
                        "tight, on the chain: P = D⁻¹ ⊗ W verified",
                        f"margin {fmt(tc['chain_margin'])}",
                        fmt(tc["chain_verified"]),
                    ],
                ],
                pc.get("note", ""),
            )
        )
        sp = d["spectrum"]
        slow = sp["slowest"]
        ana = sp.get("analytic_slowest") or []
        rows = [
            [str(i + 1), fmt(slow[i]), fmt(ana[i]) if i < len(ana) else "—"]
            for i in range(len(slow))
        ]
        out.append(
            (
                "Spectrum",
                ["mode", "chain eigenvalue", "PDE eigenvalue −dμ²"],
                rows,
                f"Decay rate of the chain {fmt(sp['decay_rate'])} (PDE: "
                f"{fmt(sp['analytic_decay_rate'])}); computed {sp['method']}."
                + (
                    ""
                    if sp["stable"]
                    else f" Unstable: the chain's slowest mode grows like e^(γt), "
                    f"γ = {fmt(-sp['decay_rate'])}."
                ),
            )
        )
        grows = []
        for ch, g in d["gains"].items():
            grows.append(
                [
                    ch,
                    fmt(g["hinf"]),
                    fmt(g["peak_frequency"]),
                    fmt(g["upper_bound"]),
                    g["status"],
                    fmt(g["analytic"]),
                ]
            )
        out.append(
            (
                "Gains (disturbance rejection)",
                [
                    "channel",
                    "H∞ (chain)",
                    "peak ω (rad/s)",
                    "verified bound",
                    "status",
                    "PDE value",
                ],
                grows,
                "H∞ from a frequency sweep with refinement (a lower bound); the verified bound "
                "comes from the bounded-real LMI re-checked without the solver.",
            )
        )
        lrows = [
            [
                c["kind"],
                c["channel"] or "—",
                c["structure"],
                c["status"],
                fmt(c["value"]),
                fmt(c["solver_value"]),
                fmt(c["margin"]),
                c["reason"],
            ]
            for c in d["lmi"]
        ]
        out.append(
            (
                "LMI certificates",
                [
                    "kind",
                    "channel",
                    "P",
                    "status",
                    "verified value",
                    "solver's raw value",
                    "margin",
                    "reason",
                ],
                lrows,
                "The solver's raw value is shown for comparison only; it is never a bound.",
            )
        )
        pb = d["paper_bounds"]
        brows = []
        for ch in d["gains"]:
            b = pb.get(ch, {})
            brows.append(
                [
                    ch,
                    fmt(b.get("paper_formula_bound")),
                    fmt(b.get("paper_V_bound")),
                    fmt(b.get("D_inverse_V_bound")),
                    fmt(b.get("lmi_optimal_bound")),
                    fmt(b.get("hinf")),
                ]
            )
        out.append(
            (
                "L2-gain bounds: the paper's against the LMI and the truth",
                [
                    "channel",
                    "paper (15) + Lemma 1",
                    "paper's V, best scale",
                    "D⁻¹-weighted V",
                    "LMI optimum (verified)",
                    "H∞ (chain)",
                ],
                brows,
                pb.get("note", ""),
            )
        )
        out.append(
            (
                "The paper's claims" if "outputs" not in sc else "Claims",
                ["claim", "holds", "evidence"],
                [[c["claim"], fmt(c["holds"]), c["evidence"]] for c in d["theorems"]],
                "",
            )
        )
        skipped = d.get("skipped") or []
        if skipped:
            out.append(
                (
                    "Not computed at this size",
                    ["part", "reason"],
                    [[s["part"], s["reason"]] for s in skipped],
                    "Dense-only parts are skipped or replaced by the O(N) route at large N.",
                )
            )
        cd = (d.get("leader_law") or {}).get("constant_disturbance")
        if cd is not None:
            law = d["leader_law"]["law"]
            out.append(
                (
                    f"Leader laws at a constant disturbance w → {fmt(cd['w_limit'])}",
                    ["leader law", "steady ‖y_∞‖ (chain)", "simulated ‖y(T)‖", "PDE offset"],
                    [
                        [
                            law,
                            fmt(cd["steady_formation_error"]),
                            fmt(cd["final_formation_error"]),
                            "0" if law == "pi" else "—",
                        ],
                        [
                            "proportional (9), same K",
                            fmt(cd["steady_formation_error_proportional"]),
                            fmt(cd["final_formation_error_proportional"]),
                            fmt(cd["proportional_offset_pde"]),
                        ],
                    ],
                    cd["note"] + " (figure law_comparison.png).",
                )
            )
        conv = d.get("convergence") or []
        if conv and "hinf" in conv[0]:
            out.append(_general_convergence_section(conv))
        elif conv:
            crows = [
                [
                    fmt(r["n_agents"]),
                    fmt(r["decay_rate"]),
                    fmt(r.get("decay_rate_order")),
                    fmt(r["hinf_leader"]),
                    fmt(r["hinf_formation"]),
                    fmt(r.get("hinf_formation_order")),
                ]
                for r in conv
            ]
            last = conv[-1]
            out.append(
                (
                    "Convergence in N (towards the PDE)",
                    ["N", "decay rate", "order", "H∞ leader", "H∞ formation", "order"],
                    crows,
                    f"PDE values: decay rate {fmt(last['decay_rate_analytic'])}, H∞ leader "
                    f"{fmt(last['hinf_leader_analytic'])}, H∞ formation "
                    f"{fmt(last['hinf_formation_analytic'])}. Orders log₂(e_N/e_2N) near 2 "
                    "support the continuum reading; they are not a certificate of the PDE.",
                )
            )
        return out

    def to_markdown(self, figure_dir: str = ".") -> str:
        d = self.data
        lines = [
            f"# Certificate report: {d['scenario']['name']}",
            "",
            "## Verdict",
            "",
            d["verdict"],
            "",
        ]
        for title, header, rows, text in self.sections():
            lines += [f"## {title}", ""]
            if text:
                lines += [text, ""]
            lines.append("| " + " | ".join(header) + " |")
            lines.append("|" + "---|" * len(header))
            for r in rows:
                lines.append("| " + " | ".join(c.replace("|", "\\|") for c in r) + " |")
            lines.append("")
        if self.figures:
            lines += ["## Figures", ""]
            for name in self.figures:
                lines += [f"![{name}]({figure_dir}/{name})", ""]
        lines.append(f"_continuum_ctrl {__version__}_")
        return "\n".join(lines) + "\n"

    def to_html(self) -> str:
        d = self.data
        esc = html.escape
        parts = [
            "<!DOCTYPE html>",
            '<html lang="en"><head><meta charset="utf-8">',
            f"<title>Certificate report: {esc(d['scenario']['name'])}</title>",
            f"<style>{_CSS}</style></head><body>",
            f"<h1>Certificate report: {esc(d['scenario']['name'])}</h1>",
            f'<section class="verdict" id="verdict"><h2>Verdict</h2><p>{esc(d["verdict"])}'
            "</p></section>",
        ]
        for title, header, rows, text in self.sections():
            parts.append(f"<section><h2>{esc(title)}</h2>")
            if text:
                parts.append(f"<p>{esc(text)}</p>")
            parts.append(
                "<table><thead><tr>"
                + "".join(f"<th>{esc(h)}</th>" for h in header)
                + "</tr></thead><tbody>"
            )
            for r in rows:
                parts.append("<tr>" + "".join(f"<td>{esc(c)}</td>" for c in r) + "</tr>")
            parts.append("</tbody></table></section>")
        if self.figures:
            parts.append("<section><h2>Figures</h2>")
            for name, png in self.figures.items():
                b64 = base64.b64encode(png).decode("ascii")
                parts.append(
                    f'<figure><img alt="{esc(name)}" src="data:image/png;base64,{b64}">'
                    f"<figcaption>{esc(name)}</figcaption></figure>"
                )
            parts.append("</section>")
        parts.append(f"<footer>continuum_ctrl {esc(__version__)}</footer></body></html>")
        return "\n".join(parts) + "\n"

    def write(self, out_dir: str | Path) -> list[Path]:
        """Write report.html, report.md, certificate.json and the PNGs; return the paths."""
        out = Path(out_dir)
        if out.exists() and not out.is_dir():
            raise ParameterError(f"`out_dir` {out} exists and is not a directory")
        out.mkdir(parents=True, exist_ok=True)
        written = []
        for name, png in self.figures.items():
            p = out / name
            p.write_bytes(png)
            written.append(p)
        for name, text in (
            ("report.md", self.to_markdown()),
            ("report.html", self.to_html()),
            (
                "certificate.json",
                json.dumps(self.data, indent=2, allow_nan=False, ensure_ascii=False) + "\n",
            ),
        ):
            p = out / name
            p.write_text(text, encoding="utf-8")
            written.append(p)
        return written


_CSS = (
    "body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;max-width:72rem;margin:2rem "
    "auto;padding:0 1rem;color:#1a1a1a;line-height:1.45}h1{font-size:1.6rem}h2{font-size:1.2rem;"
    "border-bottom:1px solid #ccc;padding-bottom:.2rem;margin-top:2rem}table{border-collapse:"
    "collapse;width:100%;font-size:.9rem;margin:.5rem 0}th,td{border:1px solid #ccc;padding:"
    ".3rem .5rem;text-align:left;vertical-align:top}th{background:#f2f2f2}.verdict{background:"
    "#eef6ee;border-left:.4rem solid #3a7d3a;padding:.5rem 1rem}figure{margin:1rem 0}img{max-"
    "width:100%;border:1px solid #ddd}figcaption{font-size:.85rem;color:#555}footer{margin-top:"
    "3rem;font-size:.8rem;color:#777}"
)


def _formation_row(form: dict[str, Any]) -> list[str]:
    """The target: the line's coefficients (the paper) or a curve's family and parameters."""
    if "family" not in form:
        return ["formation [[a1, a2], [a3, a4]]", fmt(form["coefficients"])]
    params = ", ".join(f"{k} = {fmt(v)}" for k, v in form.items() if k != "family")
    return ["formation", f"{form['family']} ({params})"]


def _formation_section(f: dict[str, Any]) -> tuple[str, list[str], list[list[str]], str]:
    limit = f.get("proportional_limit")
    rows = [
        ["family", f["family"]],
        ["x̄(0) (where the anchor must sit)", fmt(f["start"])],
        ["x̄'(0)", fmt(f["start_slope"])],
        ["size (bounding-box diameter)", fmt(f["size"])],
        ["reaction Λ (from the curve)", fmt(f["reaction"])],
        ["proportional law's limit dμ₁(k)² per axis", fmt(limit)],
        ["simulated final formation error ‖y(T)‖", fmt(f["simulated_final_error"])],
    ]
    text = (
        "The curve is an equilibrium of the PDE; on the chain it is not (finite differences "
        "are exact only on lines), so the simulation adds the chain's residual forcing and "
        "reports the true distance, which is O(h²). The proportional law holds the curve only "
        "if each axis' reaction is below dμ₁(k)² (tan μ = −μ/k; μ₁ < π for every k)."
    )
    return ("Curved formation (issue 7)", ["quantity", "value"], rows, text)


def _anchor_section(a: dict[str, Any]) -> tuple[str, list[str], list[list[str]], str]:
    rows = []
    for key, label in (("paper_setting", "anchor as requested"), ("fixed_setting", "fixed")):
        s = a[key]
        rows.append(
            [
                label,
                fmt(s["anchor"]),
                fmt(s["settled_error"]),
                fmt(s["simulated_final_error"]),
            ]
        )
    text = (
        f"The formation puts agent θ = 0 at x̄(0) = {fmt(a['formation_start'])}; the requested "
        f"anchor is {fmt(a['requested_anchor'])} (fix = {a['fix']}: 'move' puts the anchor at "
        "x̄(0)). " + a["note"] + "."
    )
    return (
        "Anchor offset (issue 7, item 3)",
        ["setting", "anchor", "settled error (closed form)", "simulated ‖y(T)‖"],
        rows,
        text,
    )


def _general_rows(sc: dict[str, Any]) -> list[list[str]]:
    """Model rows of the general class (only for scenarios that use it)."""
    if "outputs" not in sc:
        return []
    net, anchor, leader = sc["network"], sc["anchor"], sc["leader"]
    return [
        ["reaction Λ", fmt(net["reaction"])],
        ["advection B", fmt(net["advection"])],
        [
            "anchor end",
            anchor["boundary"] + (f", R₀ = {fmt(anchor['robin'])}" if "robin" in anchor else ""),
        ],
        [
            "leader end",
            leader["boundary"] + (f", R₁ = {fmt(leader['robin'])}" if "robin" in leader else ""),
        ],
        ["outputs", ", ".join(f"w->{o.get('name', o['kind'])}" for o in sc["outputs"])],
    ]


_LAW_TEXT = {
    "pi": "proportional-integral leader law u = −K y(1) − K_I ξ, ξ̇ = y(1) (2 integrator "
    "states ξ(0) = 0 appended to the chain's)",
    "backstepping": "backstepping leader law u = k(1, 1) y(1) + ∫ k_θ(1, s) y(s) ds "
    "(modified-Bessel kernel, the integral the chain's trapezoid rule)",
}


def _law_rows(law: dict[str, Any] | None) -> list[list[str]]:
    """The leader law's rows of the model section (none for the paper's law (9))."""
    if law is None:
        return []
    rows = [["leader law", law["law"]]]
    if law["law"] == "pi":
        rows.append(["K_I", fmt(law["K_I"])])
    else:
        rows += [
            ["damping c", fmt(law["damping"])],
            ["designed decay rate min c + dπ²/4", fmt(law["designed_decay_rate"])],
        ]
    rows.append(
        [
            "certified decay rate (verified P)",
            f"{fmt(law['certified_decay_rate'])} ({law['scope']}; chain spectrum "
            f"{fmt(law['chain_decay_rate'])})",
        ]
    )
    return rows


def _general_convergence_section(
    conv: list[dict[str, Any]],
) -> tuple[str, list[str], list[list[str]], str]:
    channels = list(conv[0]["hinf"])
    certified = "certified_decay_rate" in conv[0]
    header = ["N", "decay rate", "order"]
    if certified:
        header += ["certified decay rate (verified P)", "order"]
    for ch in channels:
        header += [f"H∞ {ch}", "order"]
    rows = []
    for r in conv:
        row = [fmt(r["n_agents"]), fmt(r["decay_rate"]), fmt(r.get("decay_rate_order"))]
        if certified:
            row += [fmt(r["certified_decay_rate"]), fmt(r.get("certified_decay_rate_order"))]
        for ch in channels:
            row += [fmt(r["hinf"][ch]), fmt(r["hinf_order"][ch])]
        rows.append(row)
    last = conv[-1]
    refs = ", ".join(f"{ch} {fmt(last['hinf_analytic'][ch])}" for ch in channels)
    text = (
        f"PDE values: decay rate {fmt(last['decay_rate_analytic'])}; H∞ {refs}. Orders "
        "log₂(e_N/e_2N) support the continuum reading; they are not a certificate of the PDE."
    )
    return ("Convergence in N (towards the PDE)", header, rows, text)


def _describe_disturbance(spec: dict[str, Any]) -> str:
    kind = spec.get("kind", "?")
    rest = ", ".join(f"{k} = {fmt(v)}" for k, v in spec.items() if k != "kind")
    names = {"paper": "paper: w = [exp(−t/2), 1/(2t + 1)]", "none": "none: w = 0"}
    return names.get(kind, kind) + (f" ({rest})" if rest else "")


def _png(fig: Any) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    return buf.getvalue()


def build_report(
    certificate: Certificate,
    *,
    convergence_sizes: Sequence[int] | None = CONVERGENCE_SIZES,
    figures: bool = True,
    progress: Progress | None = None,
) -> Report:
    """The report of a certificate: its JSON, a convergence study and the figures."""
    from matplotlib.figure import Figure

    from .plotting import (
        plot_bode,
        plot_convergence,
        plot_errors,
        plot_formation,
        plot_law_comparison,
        plot_paths,
        plot_spatiotemporal,
    )

    scenario = certificate.scenario
    data = certificate.to_dict()
    from .analysis.certificate import _json_ready

    conv = convergence_table(scenario, convergence_sizes, progress) if convergence_sizes else []
    conv = _json_ready(conv)  # an unstable PDE has H∞ = inf: JSON null, "unbounded" in text
    data["convergence"] = conv
    data = json.loads(json.dumps(data, allow_nan=False))  # exactly what the JSON file holds
    report = Report(data)
    if not figures:
        return report
    sim = certificate.simulation
    if sim is not None:
        for name, draw in (
            ("simulation_x1.png", lambda ax: plot_spatiotemporal(sim, 0, ax=ax)),
            ("simulation_x2.png", lambda ax: plot_spatiotemporal(sim, 1, ax=ax)),
            ("simulation_paths.png", lambda ax: plot_paths(sim, ax=ax)),
            ("simulation_errors.png", lambda ax: plot_errors(sim, ax=ax)),
        ):
            fig = Figure(figsize=(6.4, 4.8), layout="constrained")
            proj = "3d" if "x" in name.split("_")[1][:2] else None
            draw(fig.add_subplot(projection=proj))
            report.figures[name] = _png(fig)
        if getattr(scenario.network, "curve", None) is not None:
            fig = Figure(figsize=(6.4, 4.8), layout="constrained")
            plot_formation(sim, ax=fig.add_subplot())
            report.figures["simulation_formation.png"] = _png(fig)
    if sim is not None and certificate.comparison is not None:
        fig = Figure(figsize=(6.4, 4.8), layout="constrained")
        law = data["leader_law"]["law"]
        plot_law_comparison(
            {law: sim, "proportional (9), same K": certificate.comparison}, ax=fig.add_subplot()
        )
        report.figures["law_comparison.png"] = _png(fig)
    report.figures["bode.png"] = _png(plot_bode(scenario.network, scenario.n_agents))
    if conv:
        fig = Figure(figsize=(6.4, 4.8), layout="constrained")
        plot_convergence(conv, ax=fig.add_subplot())
        report.figures["convergence.png"] = _png(fig)
    return report
