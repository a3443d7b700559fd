"""Log-log scaling figure of the benchmarks: docs/figures/benchmarks_scaling.png.

Reads the JSON written by ``bench_analysis.py --json`` (several files are merged) and
``bench_simulate.py --json`` (default: ``benchmarks/results/``) and draws wall time
against N for our routes and the hand-written ones — H∞ norm, verified certificate vs the
dense LMI, simulation — with O(N) and O(N³) guide lines through our / their first point.

.. code-block:: console

    $ python benchmarks/plot_scaling.py            # after running both benchmarks with --json
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
DEFAULT_OUT = HERE.parent / "docs" / "figures" / "benchmarks_scaling.png"
HEADINGS = ("hinf", "certificate", "large")


def _series(rows: list[dict[str, Any]], key: str) -> tuple[list[int], list[float]]:
    """(N, value) sorted by N; the first measurement of an N wins (parts may overlap)."""
    seen: dict[int, float] = {}
    for r in rows:
        if r.get(key) is not None and r["n"] not in seen:
            seen[r["n"]] = r[key]
    pts = sorted(seen.items())
    return [p[0] for p in pts], [p[1] for p in pts]


def _guide(ax: Any, n: list[int], t: list[float], power: int, label: str) -> None:
    """A guide line ∝ N^power through the first point of a series."""
    if not n:
        return
    n0, t0 = n[0], t[0]
    xs = [n0, n[-1]]
    style = ":" if power == 1 else "--"
    color = "k" if power == 1 else "0.5"
    ax.plot(xs, [t0 * (x / n0) ** power for x in xs], style, color=color, linewidth=0.8,
            label=label)


def plot(analysis: dict[str, Any], simulate: dict[str, Any] | None, out: Path) -> Path:
    """Draw the three panels and save the PNG; returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(14.0, 4.4), layout="constrained")
    # H∞
    ax = axes[0]
    ours = analysis["hinf"] + [{"n": r["n"], "ours_s": r["hinf_s"]} for r in analysis["large"]]
    n, t = _series(ours, "ours_s")
    ax.loglog(n, t, "o-", label="ours: hinf_norm (banded sweep)")
    _guide(ax, n, t, 1, "O(N)")
    nh, th = _series(analysis["hinf"], "hand_s")
    if nh:
        ax.loglog(nh, th, "s-", label="control.norm(p='inf') (slycot)")
        _guide(ax, nh, th, 3, "O(N³)")
    ax.set_title("H∞ of w → leader error")
    # certificate
    ax = axes[1]
    ours = analysis["certificate"] + [
        {"n": r["n"], "ours_s": r["certificate_s"]} for r in analysis["large"]
    ]
    n, t = _series(ours, "ours_s")
    ax.loglog(n, t, "o-", label="ours: verified P = c·D⁻¹⊗W (banded)")
    _guide(ax, n, t, 1, "O(N)")
    nh, th = _series(analysis["certificate"], "hand_s")
    ax.loglog(nh, th, "s-", label="dense bounded-real LMI (cvxpy + Clarabel)")
    ax.set_title("Stability + L2-gain certificate")
    # simulation
    ax = axes[2]
    if simulate is not None:
        n, t = _series(simulate["compare"], "radau_s")
        ax.loglog(n, t, "o-", label="ours, radau, 401 samples")
        nh, th = _series(simulate["compare"], "python_control_s")
        ax.loglog(nh, th, "s-", label="control.forced_response, 401 samples")
        if nh:
            _guide(ax, nh, th, 3, "O(N³)")
        rows = [{"n": r["n"], "radau_s": r["seconds"]} for r in simulate["large"]]
        n, t = _series(rows, "radau_s")
        ax.loglog(n, t, "^-", label="ours, radau, 41 samples (fresh process)")
        _guide(ax, n, t, 1, "O(N)")
    ax.set_title("Simulation of the paper scenario, t ∈ [0, 40]")
    for ax in axes:
        ax.set_xlabel("agents N")
        ax.set_ylabel("wall time (s), median")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize="small")
    fig.suptitle(
        "continuum_ctrl vs the hand-written route, one core "
        "(OPENBLAS_NUM_THREADS=1), same process",
        fontsize="medium",
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Read the JSON results and write the figure."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--analysis",
        type=Path,
        nargs="+",
        default=sorted(RESULTS.glob("ba_*.json")),
        help="bench_analysis.py --json files (merged; default benchmarks/results/ba_*.json)",
    )
    parser.add_argument("--simulate", type=Path, default=RESULTS / "bench_simulate.json")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args(argv)
    parts = [json.loads(p.read_text()) for p in args.analysis]
    analysis = {k: [row for part in parts for row in part[k]] for k in HEADINGS}
    simulate = json.loads(args.simulate.read_text()) if args.simulate.exists() else None
    print(plot(analysis, simulate, args.out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
