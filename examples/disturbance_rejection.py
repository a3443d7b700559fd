"""How does the leader gain K change disturbance rejection? Bode plots and H∞ for several K.

Run ``python examples/disturbance_rejection.py --out out/rejection``. For each gain the
script prints the H∞ norm of w → leader error and w → formation error on the chain (the
PDE values are 1/(1 + k) and 1/(√3 (1 + k)) per axis) and writes one Bode /
singular-value figure with every gain on it.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

import continuum_ctrl as cc
from continuum_ctrl.analysis.gains import hinf_norm
from continuum_ctrl.plotting import plot_bode

GAINS = ((5.0, 8.0), (2.0, 2.0), (1.0, 1.0), (0.0, 0.0), (-0.5, -0.5))


def main(argv: Sequence[str] | None = None) -> int:
    """Compare the gains in GAINS on the paper's network; write bode.png under --out."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/rejection"))
    parser.add_argument("--agents", type=int, default=40)
    args = parser.parse_args(argv)
    base = cc.Scenario().network
    nets = [cc.FormationNetwork(base.diffusion, k, base.formation) for k in GAINS]
    print(f"{'K':>16} | H∞ w→leader error | H∞ w→formation error | PDE leader")
    for k, net in zip(GAINS, nets, strict=True):
        lead = hinf_norm(net, args.agents)
        form = hinf_norm(net, args.agents, channel="w->formation_error")
        print(f"{f'diag{k}':>16} | {lead.hinf:17.6g} | {form.hinf:21.6g} | {lead.analytic:.6g}")
    args.out.mkdir(parents=True, exist_ok=True)
    fig = plot_bode(nets, args.agents)
    target = args.out / "bode.png"
    fig.savefig(target, dpi=100)
    print(f"wrote {target}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
