"""Leader laws beyond the paper's (9): PI against a constant disturbance, backstepping
against an unstable reaction. One figure each, and the numbers behind them.

Run ``python examples/leader_laws.py --out docs/figures``. It writes

- ``pi_vs_proportional.png``: the formation error ‖y(t)‖ of ``examples/pi_leader.toml``
  under its PI law and under the proportional law (9) with the same K; the PI error decays
  to zero, the proportional one settles on ‖θ(I + K)⁻¹w̄‖ (printed next to its PDE value
  |(I + K)⁻¹w̄|/√3);
- ``backstepping_decay.png``: for ``examples/backstepping.toml``, the certified decay rate
  of the chain (a verified Lyapunov-equation P) for N = 10, 20, 40, 80 against the designed
  c + dπ²/4, beside the unstable open loop's growth rate; and the error decay in time.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import continuum_ctrl as cc
from continuum_ctrl.analysis.lmi import lyapunov_equation_certificate
from continuum_ctrl.analysis.spectrum import closed_loop_spectrum
from continuum_ctrl.plotting import plot_law_comparison

EXAMPLES = Path(__file__).resolve().parent
SIZES = (10, 20, 40, 80)


def pi_comparison(out: Path) -> Path:
    """Simulate the PI scenario under both laws; write pi_vs_proportional.png."""
    sc = cc.Scenario.from_toml(EXAMPLES / "pi_leader.toml")
    net = sc.network
    prop = sc.with_changes(network=net.replace(leader_law=None))
    pi_sim, prop_sim = sc.simulate(), prop.simulate()
    wbar = np.asarray(sc.disturbance.limit())
    offset_pde = np.linalg.norm(np.linalg.solve(np.eye(2) + net.gain, wbar)) / np.sqrt(3)
    print(f"constant w = {wbar.tolist()}, N = {sc.n_agents}, t = {sc.t_final:g}:")
    print(f"  PI           ‖y(T)‖ = {pi_sim.formation_error[-1]:.3e}")
    print(
        f"  proportional ‖y(T)‖ = {prop_sim.formation_error[-1]:.6f} "
        f"(PDE offset |(I + K)⁻¹w̄|/√3 = {offset_pde:.6f})"
    )
    fig = Figure(figsize=(6.4, 4.0), layout="constrained")
    plot_law_comparison(
        {"PI (K, K_I)": pi_sim, "proportional (9), same K": prop_sim}, ax=fig.add_subplot()
    )
    target = out / "pi_vs_proportional.png"
    fig.savefig(target, dpi=100)
    return target


def backstepping_table(sizes: Sequence[int] = SIZES) -> list[dict[str, float]]:
    """Per N: the spectral and the certified decay rate, and the open loop's growth rate."""
    sc = cc.Scenario.from_toml(EXAMPLES / "backstepping.toml")
    net = sc.network
    rows = []
    for n in sizes:
        spec = closed_loop_spectrum(net, n)
        cert = lyapunov_equation_certificate(net, n, target=spec.decay_rate * (1 - 1e-6))
        if not cert.verified or cert.value is None:
            raise RuntimeError(f"N = {n}: decay rate not certified: {cert.reason}")
        growth = float(np.linalg.eigvals(net.operators(n).base.A.toarray()).real.max())
        rows.append(
            {"n": n, "spectral": spec.decay_rate, "certified": cert.value, "growth": growth}
        )
    return rows


def backstepping_figure(out: Path) -> Path:
    """Write backstepping_decay.png: certified rate vs N, and the simulated error decay."""
    sc = cc.Scenario.from_toml(EXAMPLES / "backstepping.toml")
    designed = sc.network.leader_law.designed_decay_rate
    rows = backstepping_table()
    print(f"backstepping, designed decay rate c + dπ²/4 = {designed:.6f}:")
    print("      N | certified (verified P) | error     | order | open-loop growth")
    prev = None
    for r in rows:
        err = abs(r["certified"] - designed)
        order = "   —" if prev is None else f"{np.log2(prev / err):5.2f}"
        print(f"  {r['n']:5d} | {r['certified']:22.8f} | {err:.3e} | {order} | {r['growth']:.6f}")
        prev = err
    sim = sc.simulate()
    fig = Figure(figsize=(10.0, 4.0), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2)
    ns = [r["n"] for r in rows]
    ax1.loglog(
        ns, [abs(r["certified"] - designed) for r in rows], "o-", label="|certified − designed|"
    )
    ax1.loglog(
        ns,
        [abs(rows[0]["certified"] - designed) * (ns[0] / n) ** 2 for n in ns],
        "k--",
        label="O(N⁻²)",
    )
    ax1.set_xlabel("agents N")
    ax1.set_ylabel("decay-rate error")
    ax1.set_title(f"certified decay rate → designed {designed:.4f}")
    ax1.legend(fontsize="small")
    ax1.grid(True, which="both", alpha=0.3)
    ax2.semilogy(sim.time, sim.formation_error, label="backstepping: ‖y(t)‖")
    y0 = sim.formation_error[0]
    ax2.semilogy(sim.time, y0 * np.exp(-designed * sim.time), "k--", label="e^(−designed·t)")
    ax2.semilogy(
        sim.time, y0 * np.exp(rows[1]["growth"] * sim.time), ":", label="open loop growth"
    )
    ax2.set_ylim(1e-4 * y0, 1e2 * y0)
    ax2.set_xlabel("time t")
    ax2.set_title(f"λ = 0.2 > dπ²/4, N = {sc.n_agents}")
    ax2.legend(fontsize="small")
    ax2.grid(True, which="both", alpha=0.3)
    target = out / "backstepping_decay.png"
    fig.savefig(target, dpi=100)
    return target


def main(argv: Sequence[str] | None = None) -> int:
    """Write both figures under --out and print their numbers."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/leader_laws"))
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    for path in (pi_comparison(args.out), backstepping_figure(args.out)):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
