"""Benchmark: ``Scenario.certify()`` against the hand-written python-control + cvxpy route.

Both sides run in one process, single-threaded BLAS, on the paper's first example with N
agents. Ours is the whole certificate (spectrum, two H∞ norms, Lyapunov, decay-rate and two
bounded-real LMIs, each re-verified, the paper's claims with a simulation). The hand route
is what a user writes without the toolbox for *less*: the dense closed loop in python-control,
``control.norm(sys, 'inf')`` for the leader channel (slycot) and one dense bounded-real LMI
in cvxpy + Clarabel, unverified. Medians over ``--repeat`` runs and the ratio are printed.

The issue's target: the full certify at N = 50 within 10 s on the 2-core machine.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable, Sequence  # noqa: E402

import numpy as np  # noqa: E402

import continuum_ctrl as cc  # noqa: E402


def _median_time(fn: Callable[[], object], repeat: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def hand_route(n_agents: int, *, lmi: bool) -> dict[str, float | None]:
    """Dense python-control model, control.norm (slycot), a dense BRL in cvxpy + Clarabel."""
    import control
    import cvxpy as cp

    sparse = cc.Scenario().with_changes(n_agents=n_agents).sparse_closed_loop(
        outputs=("leader_error",)
    )
    a, b, c = sparse.A.toarray(), np.array(sparse.B), sparse.C.toarray()
    sys = control.ss(a, b, c, np.zeros((2, 2)))
    try:
        hinf = float(control.norm(sys, "inf"))
    except Exception:  # slycot missing: the hand route has no H∞ then
        hinf = None
    gamma = None
    if lmi:
        n = a.shape[0]
        p = cp.Variable((n, n), symmetric=True)
        g = cp.Variable()
        m = cp.bmat([[a.T @ p + p @ a + c.T @ c, p @ b], [b.T @ p, -g * np.eye(2)]])
        prob = cp.Problem(cp.Minimize(g), [p >> 0, m << 0])
        prob.solve(solver=cp.CLARABEL)
        gamma = float(np.sqrt(g.value)) if g.value is not None else None
    return {"hinf": hinf, "gamma": gamma}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark and print a markdown table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 50])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument(
        "--hand-lmi-max", type=int, default=30,
        help="largest N for the hand route's dense LMI (it grows like N^6)",
    )
    args = parser.parse_args(argv)
    print("| N | ours: full certify (s) | hand: norm + dense BRL (s) | ratio | "
          "our γ bound | hand raw γ | H∞ |")
    print("|---|---|---|---|---|---|---|")
    for n in args.sizes:
        scenario = cc.Scenario().with_changes(n_agents=n)
        t_ours, cert = _median_time(lambda s=scenario: s.certify(), args.repeat)
        do_lmi = n <= args.hand_lmi_max
        t_hand, hand = _median_time(lambda n=n, d=do_lmi: hand_route(n, lmi=d), args.repeat)
        gains = cert.to_dict()["gains"]["w->leader_error"]  # type: ignore[attr-defined]
        hand_d: dict = hand  # type: ignore[assignment]
        label = "" if do_lmi else " (no LMI)"
        print(f"| {n} | {t_ours:.2f} | {t_hand:.2f}{label} | {t_hand / t_ours:.2f} | "
              f"{gains['upper_bound']} | {hand_d['gamma']} | {gains['hinf']} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
