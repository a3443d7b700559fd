"""A circular-arc formation reached by the swarm: the target curve next to the simulation.

Run ``python examples/curved_formation.py --out out/arc``. The scenario is
``examples/arc.toml`` (an arc of radius 1 and angle 2 rad; Λ = α² D from the curve, the
anchor moved to x̄(0), K = diag(8, 8)). The script checks that the proportional law can
hold the arc (α² d below the Robin limit dμ₁(k)² per axis), simulates the chain for
N = 10, 20, 40, prints the final formation error against the arc's size (it falls like h²:
the curve is an equilibrium of the PDE, not of the chain), and writes the figure of the
target curve next to the simulated formation for the scenario's N.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from matplotlib.figure import Figure

import continuum_ctrl as cc
from continuum_ctrl.plotting import plot_formation

SCENARIO = Path(__file__).with_name("arc.toml")


def main(argv: Sequence[str] | None = None) -> int:
    """Simulate the arc scenario at several N; write formation.png under --out."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/arc"))
    args = parser.parse_args(argv)
    sc = cc.Scenario.from_toml(SCENARIO)
    curve = sc.network.formation
    limit = curve.proportional_limit(sc.network.gain)
    print(f"arc: size {curve.size():.4g}, reaction per axis {curve.reaction.diagonal()}, ")
    print(f"  proportional-law limit dμ₁(k)² per axis {limit} (must exceed the reaction)")
    for n in (10, 20, 40):
        res = sc.with_changes(n_agents=n).simulate()
        e = res.formation_error[-1]
        print(f"  N = {n:3d}: final formation error {e:.4g} = {e / curve.size():.3g} of the size")
    res = sc.simulate()
    fig = Figure(figsize=(6.4, 4.8), layout="constrained")
    plot_formation(res, ax=fig.add_subplot())
    args.out.mkdir(parents=True, exist_ok=True)
    target = args.out / "formation.png"
    fig.savefig(target, dpi=100)
    print(f"wrote {target}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
