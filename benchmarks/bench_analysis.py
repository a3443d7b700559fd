"""Benchmark: our H∞ norm and certificate against the hand-written python-control / cvxpy route.

Three parts, on the paper's first example (D = 0.015 I, K = diag(5, 8)), channel
w → leader error, whose H∞ norm is exactly 1/(1 + 5) = 1/6 on the chain for every N
(DESIGN.md §2; the chain's DC profile is exact):

1. **H∞ norm** at N = 250, 500, 1000 (``--hinf-sizes``): ``continuum_ctrl``'s
   :func:`~continuum_ctrl.analysis.gains.hinf_norm` (banded frequency sweep, O(N) per
   frequency) against ``control.norm(sys, p='inf')`` on the dense closed loop, which needs
   slycot (AB13DD, O(N³)); without slycot the comparison is skipped and said so.
2. **Certificate** at N = 20, 40, 60 (``--lmi-sizes``): our verified stability + L2-gain
   certificate (:func:`~continuum_ctrl.analysis.large.natural_stability_certificate` and
   :func:`~continuum_ctrl.analysis.large.natural_bounded_real_certificate`, P = c·D⁻¹ ⊗ W,
   banded Cholesky, no solver) against the dense bounded-real LMI a user writes by hand in
   cvxpy + Clarabel (dense symmetric P, minimise γ²; the solver's γ, unverified).
3. **Ours alone** at N = 10³, 10⁴, 10⁵ (``--large-sizes``): both of the above.

Both sides run in this process, one after the other, with OPENBLAS/OMP/MKL_NUM_THREADS = 1
set before numpy is imported; times are medians over ``--repeat`` runs (``--hand-repeat``
for the slow hand route), and ratios are hand / ours. Peak memory is measured separately,
one fresh process per (route, N) (``multiprocessing`` "spawn"): the high-water mark VmHWM
after the computation minus the one after imports and set-up. ``--json FILE`` writes every
number for ``benchmarks/plot_scaling.py``.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import multiprocessing  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable, Sequence  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402
from bench_simulate import _peak_rss_mib, machine_summary, markdown_table  # noqa: E402

import continuum_ctrl as cc  # noqa: E402
from continuum_ctrl.analysis.gains import channel_operator, hinf_norm  # noqa: E402
from continuum_ctrl.analysis.large import (  # noqa: E402
    natural_bounded_real_certificate,
    natural_stability_certificate,
)

CHANNEL = "w->leader_error"
NETWORK = cc.Scenario().network
EXACT_HINF = 1.0 / (1.0 + float(np.min(np.diag(NETWORK.gain))))


def have_slycot() -> bool:
    """Whether ``control.norm(..., 'inf')`` can use slycot."""
    try:
        import slycot  # noqa: F401
    except ImportError:
        return False
    return True


# -- the routes ----------------------------------------------------------------------------
def ours_hinf(n: int) -> float:
    """Our H∞ norm of w → leader error (sweep + refinement, banded, O(N) per frequency)."""
    return hinf_norm(NETWORK, n, channel=CHANNEL).hinf


def hand_hinf(n: int) -> float:
    """The hand route: dense closed loop in python-control, ``control.norm(p='inf')``."""
    import control

    op = channel_operator(NETWORK, n, CHANNEL)
    sys_ = control.ss(op.A.toarray(), op.B, op.C.toarray(), np.zeros((2, 2)))
    return float(control.norm(sys_, p="inf"))


def ours_certificate(n: int) -> dict[str, Any]:
    """Our verified stability + L2-gain certificate (P = c·D⁻¹ ⊗ W, banded, no solver)."""
    stab = natural_stability_certificate(NETWORK, n)
    brl = natural_bounded_real_certificate(NETWORK, n, channel=CHANNEL)
    return {"stable": stab.verified, "gamma": brl.value if brl.verified else None}


def hand_lmi(n: int) -> dict[str, Any]:
    """The hand route: the dense bounded-real LMI in cvxpy + Clarabel (unverified γ)."""
    import cvxpy as cp

    op = channel_operator(NETWORK, n, CHANNEL)
    a, b, c = op.A.toarray(), op.B, op.C.toarray()
    m = a.shape[0]
    p = cp.Variable((m, m), symmetric=True)
    g2 = cp.Variable()
    block = cp.bmat([[a.T @ p + p @ a + c.T @ c, p @ b], [b.T @ p, -g2 * np.eye(2)]])
    problem = cp.Problem(cp.Minimize(g2), [p >> 1e-9 * np.eye(m), block << 0])
    problem.solve(solver=cp.CLARABEL)
    gamma = float(np.sqrt(g2.value)) if g2.value is not None and g2.value > 0 else None
    return {"status": str(problem.status), "gamma": gamma}


ROUTES: dict[str, Callable[[int], Any]] = {
    "ours_hinf": ours_hinf,
    "hand_hinf": hand_hinf,
    "ours_certificate": ours_certificate,
    "hand_lmi": hand_lmi,
}


# -- measurement -------------------------------------------------------------------------------
def timed(fn: Callable[[], Any], repeat: int) -> tuple[float, list[float], Any]:
    """Median wall time over ``repeat`` runs, all times, and the last result."""
    times, out = [], None
    for _ in range(max(1, repeat)):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times, out


def _memory_case(route: str, n: int) -> float:
    """Peak memory (MiB over the post-import baseline) of one run, in a fresh process."""
    import control  # noqa: F401  (imports count as baseline, not as the computation)
    import cvxpy  # noqa: F401

    channel_operator(NETWORK, min(n, 10), CHANNEL)
    base = _peak_rss_mib()
    ROUTES[route](n)
    return _peak_rss_mib() - base


def peak_memory(route: str, n: int) -> float:
    """:func:`_memory_case` in a spawned process."""
    ctx = multiprocessing.get_context("spawn")
    with ctx.Pool(1) as pool:
        return float(pool.apply(_memory_case, (route, n)))


def _progress(text: str) -> None:
    print(f"  {text} ...", file=sys.stderr, flush=True)


def _save(args: argparse.Namespace, data: dict[str, Any]) -> None:
    """Write the numbers so far (``--json``), so an interrupted run keeps its rows."""
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(data, fh, indent=2)
            fh.write("\n")


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Run the three parts; return every number (JSON-ready)."""
    out: dict[str, Any] = {
        "machine": machine_summary(),
        "exact_hinf": EXACT_HINF,
        "repeat": args.repeat,
        "hand_repeat": args.hand_repeat,
        "slycot": have_slycot(),
        "hinf": [],
        "certificate": [],
        "large": [],
    }
    for n in args.hinf_sizes:
        _progress(f"H∞, N = {n}")
        row: dict[str, Any] = {"n": n}
        row["ours_s"], row["ours_times"], val = timed(lambda n=n: ours_hinf(n), args.repeat)
        row["ours_value"] = val
        if out["slycot"]:
            row["hand_s"], row["hand_times"], hv = timed(
                lambda n=n: hand_hinf(n), args.hand_repeat
            )
            row["hand_value"] = hv
        if args.memory:
            row["ours_mib"] = peak_memory("ours_hinf", n)
            if out["slycot"]:
                row["hand_mib"] = peak_memory("hand_hinf", n)
        out["hinf"].append(row)
        _save(args, out)
    for n in args.lmi_sizes:
        _progress(f"certificate vs dense LMI, N = {n}")
        row = {"n": n}
        row["ours_s"], row["ours_times"], res = timed(
            lambda n=n: ours_certificate(n), args.repeat
        )
        row["ours_stable"], row["ours_gamma"] = res["stable"], res["gamma"]
        row["hand_s"], row["hand_times"], hres = timed(lambda n=n: hand_lmi(n), args.hand_repeat)
        row["hand_status"], row["hand_gamma"] = hres["status"], hres["gamma"]
        if args.memory:
            row["ours_mib"] = peak_memory("ours_certificate", n)
            row["hand_mib"] = peak_memory("hand_lmi", n)
        out["certificate"].append(row)
        _save(args, out)
    for n in args.large_sizes:
        _progress(f"ours alone, N = {n}")
        row = {"n": n}
        row["hinf_s"], row["hinf_times"], row["hinf_value"] = timed(
            lambda n=n: ours_hinf(n), args.repeat
        )
        row["certificate_s"], row["certificate_times"], res = timed(
            lambda n=n: ours_certificate(n), args.repeat
        )
        row["stable"], row["gamma"] = res["stable"], res["gamma"]
        if args.memory:
            row["hinf_mib"] = peak_memory("ours_hinf", n)
            row["certificate_mib"] = peak_memory("ours_certificate", n)
        out["large"].append(row)
        _save(args, out)
    return out


# -- output ----------------------------------------------------------------------------------
def _f(x: Any, spec: str = ".3g") -> str:
    return "—" if x is None else format(x, spec)


def _rel(x: float | None) -> str:
    return "—" if x is None else f"{abs(x - EXACT_HINF) / EXACT_HINF:.1e}"


def print_tables(data: dict[str, Any]) -> None:
    """Markdown tables of :func:`run`'s numbers on stdout."""
    print(f"_{data['machine']}_\n")
    rep, hrep = data["repeat"], data["hand_repeat"]
    if data["hinf"]:
        print(
            f"### H∞ of w → leader error: ours vs control.norm(p='inf') "
            f"(medians of {rep} / {hrep} runs)\n"
        )
        if not data["slycot"]:
            print("slycot is not installed: control.norm(p='inf') was not run.\n")
        rows = [
            [
                f"{r['n']:,}",
                _f(r["ours_s"]),
                _f(r.get("hand_s")),
                _f(r["hand_s"] / r["ours_s"], ".0f") if "hand_s" in r else "—",
                _rel(r["ours_value"]),
                _rel(r.get("hand_value")),
                _f(r.get("ours_mib"), ".0f"),
                _f(r.get("hand_mib"), ".0f"),
            ]
            for r in data["hinf"]
        ]
        print(
            markdown_table(
                [
                    "N",
                    "ours (s)",
                    "control.norm (s)",
                    "ratio",
                    "ours: rel. error vs 1/6",
                    "control.norm: rel. error",
                    "ours peak (MiB)",
                    "control.norm peak (MiB)",
                ],
                rows,
            )
        )
        print()
    if data["certificate"]:
        print(
            "### Verified stability + L2-gain certificate vs the dense bounded-real LMI "
            f"in cvxpy + Clarabel (medians of {rep} / {hrep} runs)\n"
        )
        rows = [
            [
                f"{r['n']:,}",
                _f(r["ours_s"]),
                _f(r["hand_s"]),
                _f(r["hand_s"] / r["ours_s"], ".0f"),
                _f(r["ours_gamma"], ".10g"),
                f"{_f(r['hand_gamma'], '.10g')} ({r['hand_status']})",
                _f(r.get("ours_mib"), ".0f"),
                _f(r.get("hand_mib"), ".0f"),
            ]
            for r in data["certificate"]
        ]
        print(
            markdown_table(
                [
                    "N",
                    "ours (s)",
                    "dense LMI (s)",
                    "ratio",
                    "ours: verified γ",
                    "dense LMI: solver's γ (unverified)",
                    "ours peak (MiB)",
                    "dense LMI peak (MiB)",
                ],
                rows,
            )
        )
        print(f"\nThe chain's H∞ norm is exactly {EXACT_HINF:.10g} for every N.\n")
    if data["large"]:
        print(f"### Ours alone at large N (medians of {rep} runs)\n")
        rows = [
            [
                f"{r['n']:,}",
                _f(r["hinf_s"]),
                _rel(r["hinf_value"]),
                _f(r["certificate_s"]),
                "yes" if r["stable"] else "no",
                _f(r["gamma"], ".10g"),
                _f(None if r["gamma"] is None else (r["gamma"] - EXACT_HINF) / EXACT_HINF, ".1e"),
                _f(r.get("hinf_mib"), ".0f"),
                _f(r.get("certificate_mib"), ".0f"),
            ]
            for r in data["large"]
        ]
        print(
            markdown_table(
                [
                    "N",
                    "H∞ (s)",
                    "H∞ rel. error vs 1/6",
                    "certificate (s)",
                    "stability verified",
                    "verified γ",
                    "(γ − H∞)/H∞",
                    "H∞ peak (MiB)",
                    "certificate peak (MiB)",
                ],
                rows,
            )
        )
        print()
    print(
        "Peak memory: VmHWM of a fresh process after the run minus after imports and set-up "
        "(one process per route and N)."
    )


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    """Command-line options (see ``--help``)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--hinf-sizes", type=int, nargs="*", default=[250, 500, 1000])
    parser.add_argument("--lmi-sizes", type=int, nargs="*", default=[20, 40, 60])
    parser.add_argument(
        "--large-sizes", type=int, nargs="*", default=[10**3, 10**4, 10**5], metavar="N"
    )
    parser.add_argument("--repeat", type=int, default=5, help="runs of ours (median)")
    parser.add_argument(
        "--hand-repeat", type=int, default=3, help="runs of the hand route (median)"
    )
    parser.add_argument(
        "--no-memory", dest="memory", action="store_false", help="skip the peak-memory runs"
    )
    parser.add_argument("--json", metavar="FILE", help="also write every number as JSON")
    parser.add_argument(
        "--tables-from",
        metavar="FILE",
        help="only print the tables of JSON files written by --json (several: merged)",
        nargs="+",
    )
    args = parser.parse_args(argv)
    if any(n < 2 for n in [*args.hinf_sizes, *args.lmi_sizes, *args.large_sizes]):
        parser.error("agent counts must be >= 2")
    return args


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark, print markdown tables (and write JSON); returns the exit status."""
    args = parse_args(argv)
    if args.tables_from:
        parts = [json.loads(open(f, encoding="utf-8").read()) for f in args.tables_from]
        data = dict(parts[0])
        for other in parts[1:]:
            for key in ("hinf", "certificate", "large"):
                data[key] = data[key] + other[key]
        print_tables(data)
        return 0
    data = run(args)
    print_tables(data)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
