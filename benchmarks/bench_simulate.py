"""Benchmark: ``continuum_ctrl.simulate`` against the hand-written python-control route.

Part 1 runs, side by side in one process and on the same problem (the paper's first
example, Qian & Cui 2023 §5: D = 0.015 I, K = diag(5, 8), w(t) = [e^{−t/2}, 1/(2t+1)],
x₀ ~ N(0, 1) with seed 0, T = linspace(0, 40, 401)):

- the python-control route a user would write by hand: the dense closed loop
  ``control.ss(A, B, C, D)`` from the chain's sparse matrices, then
  ``control.forced_response(sys, T, U, X0)`` with U the disturbance sampled on T;
- ``continuum_ctrl.simulate(..., method="auto")`` and ``method="radau"``.

``forced_response`` joins the samples of U by straight lines (first-order hold), so it does
not solve the problem with the smooth w(t) exactly. The benchmark therefore reports two
differences: against our run with the smooth w (the size of that interpolation error) and
against our run with the *same samples* passed as the disturbance array, which solves the
same piecewise-linear problem and must agree to integrator accuracy (≈1e-14 for "exact",
≈1e-9 for "radau" at its default rtol = 1e-7).

Part 2 times the radau path alone at large N (10⁴ … 10⁶ agents, 41 output samples on
[0, 40]), each size in a fresh process so that its peak resident memory is its own.

Run ``python benchmarks/bench_simulate.py --help`` for the options; see
``benchmarks/README.md`` for the caveats (shared machine: read medians and ratios).
"""

from __future__ import annotations

import os

# Single-threaded BLAS/LAPACK for both routes, set before numpy is first imported; the
# machine is shared, and threads would mostly measure the neighbours.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import multiprocessing  # noqa: E402
import platform  # noqa: E402
import resource  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable, Sequence  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from typing import Any, TypeVar  # noqa: E402

import control  # noqa: E402
import numpy as np  # noqa: E402
import scipy  # noqa: E402
from numpy.typing import NDArray  # noqa: E402

import continuum_ctrl as cc  # noqa: E402

FloatArray = NDArray[np.float64]
R = TypeVar("R")

RAW: dict[str, list[dict[str, Any]]] = {"compare": [], "large": []}
"""Every measured number, for ``--json`` (read by ``benchmarks/plot_scaling.py``)."""

DEFAULT_SIZES = (100, 500, 1000)
DEFAULT_LARGE_SIZES = (10**4, 10**5, 10**6)


@dataclass(frozen=True)
class Problem:
    """The paper's first example at N agents, sampled for python-control.

    Attributes
    ----------
    scenario : continuum_ctrl.Scenario
        The paper's scenario with ``n_agents`` replaced.
    time : ndarray (T,)
        Output times.
    x0 : ndarray (N, 2)
        Initial positions, N(0, 1) with seed 0.
    samples : ndarray (T, 2)
        The paper's w(t) at ``time`` (python-control's input U, transposed).
    target : ndarray (N, 2)
        The target formation x̄(θ_i).
    """

    scenario: cc.Scenario
    time: FloatArray
    x0: FloatArray
    samples: FloatArray
    target: FloatArray

    @classmethod
    def paper(cls, n_agents: int, *, samples: int = 401, t_final: float = 40.0) -> Problem:
        """Build the paper's problem for ``n_agents`` agents and ``samples`` output times."""
        sc = cc.Scenario(n_agents=n_agents, samples=samples, t_final=t_final)
        t = sc.time
        return cls(
            scenario=sc,
            time=t,
            x0=sc.initial_positions(),
            samples=sc.disturbance(t),
            target=sc.network.formation.position(sc.chain.theta),
        )


def python_control_route(problem: Problem) -> FloatArray:
    """Simulate with ``control.forced_response`` on the dense closed loop.

    The closed loop ẏ = (A − B K C_leader) y + B w is in the error coordinates
    y = x − x̄, states ordered axis-major ``[y¹₁ … y¹_N, y²₁ … y²_N]``.

    Parameters
    ----------
    problem : Problem
        The problem to solve.

    Returns
    -------
    ndarray (T, N, 2)
        Agent positions x_i(t) = x̄(θ_i) + y_i(t).
    """
    loop = problem.scenario.sparse_closed_loop(outputs=("leader_error",))
    sys_cl = control.ss(loop.A.toarray(), loop.B, loop.C.toarray(), loop.D)
    err0 = problem.x0 - problem.target
    y0 = np.concatenate([err0[:, 0], err0[:, 1]])
    resp = control.forced_response(sys_cl, problem.time, problem.samples.T, X0=y0, return_x=True)
    states = np.asarray(resp.states)  # (2N, T)
    n = problem.target.shape[0]
    return problem.target + np.stack([states[:n].T, states[n:].T], axis=-1)


def continuum_route(
    problem: Problem, *, method: str, sampled: bool = False
) -> cc.SimulationResult:
    """Simulate with ``continuum_ctrl.simulate``.

    Parameters
    ----------
    problem : Problem
        The problem to solve.
    method : str
        ``"auto"``, ``"exact"`` or ``"radau"``.
    sampled : bool
        Pass the disturbance as the sample array (the same piecewise-linear input that
        ``forced_response`` sees) instead of the smooth paper disturbance.

    Returns
    -------
    continuum_ctrl.SimulationResult
    """
    sc = problem.scenario
    w = problem.samples if sampled else sc.disturbance
    return cc.simulate(
        sc.network, sc.chain, problem.time, x0=problem.x0, disturbance=w, method=method
    )


def timed(fn: Callable[[], R], repeat: int) -> tuple[float, R]:
    """Run ``fn`` ``repeat`` times; return the median wall time (s) and the last result.

    Parameters
    ----------
    fn : callable
        The work to time, without arguments.
    repeat : int
        Number of runs (at least 1).

    Returns
    -------
    tuple of (float, object)
    """
    times = []
    result: R | None = None
    for _ in range(max(1, repeat)):
        start = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - start)
    assert result is not None
    return statistics.median(times), result


def relative_difference(ours: FloatArray, reference: FloatArray) -> float:
    """max|ours − reference| / max|reference| over all times, agents and coordinates."""
    return float(np.abs(ours - reference).max() / np.abs(reference).max())


def compare(sizes: Sequence[int], repeat: int) -> tuple[list[list[str]], list[list[str]]]:
    """Part 1: python-control vs. continuum_ctrl on the paper's problem for each N.

    Parameters
    ----------
    sizes : sequence of int
        Agent counts N.
    repeat : int
        Runs per timing (the median is reported).

    Returns
    -------
    timing_rows, agreement_rows : list of list of str
        Rows of the two markdown tables.
    """
    timing, agreement = [], []
    for n in sizes:
        problem = Problem.paper(n)
        print(f"  N = {n}: python-control ...", file=sys.stderr, flush=True)
        t_pc, x_pc = timed(lambda p=problem: python_control_route(p), repeat)
        print(f"  N = {n}: continuum_ctrl ...", file=sys.stderr, flush=True)
        t_auto, r_auto = timed(lambda p=problem: continuum_route(p, method="auto"), repeat)
        auto_is = r_auto.stats.method
        if auto_is == "radau":
            t_radau, r_radau = t_auto, r_auto
        else:
            t_radau, r_radau = timed(lambda p=problem: continuum_route(p, method="radau"), repeat)
        s_auto = continuum_route(problem, method="auto", sampled=True)
        s_radau = (
            s_auto
            if auto_is == "radau"
            else continuum_route(problem, method="radau", sampled=True)
        )
        RAW["compare"].append(
            {
                "n": n,
                "python_control_s": t_pc,
                "auto_s": t_auto,
                "auto_method": auto_is,
                "radau_s": t_radau,
                "auto_rel_diff_same_samples": relative_difference(s_auto.positions, x_pc),
                "radau_rel_diff_same_samples": relative_difference(s_radau.positions, x_pc),
                "auto_rel_diff_smooth_w": relative_difference(r_auto.positions, x_pc),
            }
        )
        timing.append(
            [
                f"{n}",
                f"{2 * n}",
                f"{t_pc:.3f}",
                f"{t_auto:.3f} ({auto_is})",
                f"{t_pc / t_auto:.1f}x",
                f"{t_radau:.3f}",
                f"{t_pc / t_radau:.1f}x",
            ]
        )
        agreement.append(
            [
                f"{n}",
                f"{relative_difference(r_auto.positions, x_pc):.1e}",
                f"{relative_difference(s_auto.positions, x_pc):.1e} ({auto_is})",
                f"{relative_difference(r_radau.positions, x_pc):.1e}",
                f"{relative_difference(s_radau.positions, x_pc):.1e}",
            ]
        )
    return timing, agreement


def _peak_rss_mib() -> float:
    """Peak resident set size of this process image so far, in MiB.

    On Linux this is ``VmHWM`` from ``/proc/self/status``, which starts afresh at ``exec``;
    ``ru_maxrss`` would not do, as Linux carries it over from the parent across fork and
    exec (so a child of a big parent would report the parent's peak). Elsewhere it falls
    back to ``ru_maxrss`` (KiB on Linux, bytes on macOS).
    """
    try:
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 2**10
    except OSError:
        pass
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 2**20 if sys.platform == "darwin" else peak / 2**10


def _large_case(n_agents: int, samples: int) -> dict[str, Any]:
    """One large-N radau run, meant to execute in a fresh process (see :func:`large_n`)."""
    problem = Problem.paper(n_agents, samples=samples)
    base = _peak_rss_mib()
    start = time.perf_counter()
    res = continuum_route(problem, method="radau")
    elapsed = time.perf_counter() - start
    return {
        "n": n_agents,
        "seconds": elapsed,
        "steps": res.stats.n_steps,
        "rejected": res.stats.n_rejected,
        "factorizations": res.stats.n_factorizations,
        "base_mib": base,
        "peak_mib": _peak_rss_mib(),
        "result_mib": res.positions.nbytes / 2**20,
        "final_error": float(res.formation_error[-1]),
    }


def large_n(sizes: Sequence[int], repeat: int, samples: int = 41) -> list[list[str]]:
    """Part 2: the radau path alone at large N, one fresh process per run.

    Parameters
    ----------
    sizes : sequence of int
        Agent counts N.
    repeat : int
        Runs per size (the median time and the largest peak memory are reported).
    samples : int
        Output times on [0, 40].

    Returns
    -------
    list of list of str
        Rows of the markdown table.
    """
    ctx = multiprocessing.get_context("spawn")
    rows = []
    for n in sizes:
        runs = []
        for _ in range(max(1, repeat)):
            print(f"  N = {n}: radau in a fresh process ...", file=sys.stderr, flush=True)
            with ctx.Pool(1) as pool:
                runs.append(pool.apply(_large_case, (n, samples)))
        seconds = statistics.median(r["seconds"] for r in runs)
        last = runs[-1]
        peak = max(r["peak_mib"] for r in runs)
        RAW["large"].append({**last, "seconds": seconds, "peak_mib": peak, "runs": len(runs)})
        rows.append(
            [
                f"{n:,}",
                f"{2 * n:,}",
                f"{seconds:.2f}",
                f"{1e6 * seconds / n:.1f}",
                f"{last['steps']} / {last['rejected']} / {last['factorizations']}",
                f"{peak:.0f}",
                f"{peak - last['base_mib']:.0f}",
                f"{last['result_mib']:.0f}",
                f"{last['final_error']:.3e}",
            ]
        )
    return rows


def markdown_table(headers: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """Format ``rows`` under ``headers`` as a GitHub markdown table."""
    lines = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def machine_summary() -> str:
    """One line describing the interpreter, libraries, CPU count and thread settings."""
    return (
        f"Python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}, "
        f"python-control {control.__version__}, continuum_ctrl {cc.__version__}; "
        f"{platform.machine()} with {os.cpu_count()} CPUs; "
        f"OPENBLAS/OMP/MKL_NUM_THREADS = {os.environ['OPENBLAS_NUM_THREADS']}"
    )


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    """Command-line options (see ``--help``)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--sizes",
        type=int,
        nargs="*",
        default=list(DEFAULT_SIZES),
        metavar="N",
        help="agent counts for the side-by-side comparison (none: skip it); "
        f"default {' '.join(map(str, DEFAULT_SIZES))}. forced_response is dense: "
        "N = 2000 takes minutes single-threaded",
    )
    parser.add_argument(
        "--repeat",
        type=int,
        default=3,
        help="runs per timing in the comparison; the median is reported (default 3)",
    )
    parser.add_argument(
        "--large-sizes",
        type=int,
        nargs="*",
        default=list(DEFAULT_LARGE_SIZES),
        metavar="N",
        help="agent counts for the large-N radau scaling (none: skip it); default "
        "10000 100000 1000000 (N = 10^6 takes ~40-60 s and ~2.5 GiB)",
    )
    parser.add_argument(
        "--large-repeat",
        type=int,
        default=1,
        help="runs per size in the large-N part (default 1)",
    )
    parser.add_argument("--json", metavar="FILE", help="also write every number as JSON")
    args = parser.parse_args(argv)
    if any(n < 2 for n in [*args.sizes, *args.large_sizes]):
        parser.error("agent counts must be >= 2")
    return args


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark and print markdown tables; returns the exit status.

    Parameters
    ----------
    argv : sequence of str, optional
        Command-line arguments (default ``sys.argv[1:]``).
    """
    args = parse_args(argv)
    print(f"_{machine_summary()}_\n")
    if args.sizes:
        print("Part 1 ...", file=sys.stderr, flush=True)
        timing, agreement = compare(args.sizes, args.repeat)
        print(f"### Paper scenario, T = linspace(0, 40, 401): median of {args.repeat} run(s)\n")
        print(
            markdown_table(
                [
                    "N",
                    "states",
                    "python-control (s)",
                    "ours auto (s)",
                    "speed-up",
                    "ours radau (s)",
                    "speed-up",
                ],
                timing,
            )
        )
        print("\n### Agreement with forced_response: max|x_ours − x_pc| / max|x_pc|\n")
        print(
            markdown_table(
                [
                    "N",
                    "auto, smooth w",
                    "auto, same samples",
                    "radau, smooth w",
                    "radau, same samples",
                ],
                agreement,
            )
        )
        print(
            "\n'smooth w' differs by forced_response's linear interpolation of the samples; "
            "'same samples' solves the identical piecewise-linear problem.\n"
        )
    if args.large_sizes:
        print("Part 2 ...", file=sys.stderr, flush=True)
        rows = large_n(args.large_sizes, args.large_repeat)
        print("### Large N, radau, 41 samples on [0, 40], one fresh process per run\n")
        print(
            markdown_table(
                [
                    "N",
                    "states",
                    "time (s)",
                    "µs / agent",
                    "steps / rejected / LU",
                    "peak RSS (MiB)",
                    "over baseline (MiB)",
                    "result array (MiB)",
                    "‖y(40)‖",
                ],
                rows,
            )
        )
        print(
            "\nPeak RSS is the whole process's high-water mark (VmHWM); 'over baseline' "
            "subtracts the peak after imports and problem set-up, and includes the result "
            "array."
        )
    if args.json:
        import json

        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({"machine": machine_summary(), "repeat": args.repeat, **RAW}, fh, indent=2)
            fh.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
