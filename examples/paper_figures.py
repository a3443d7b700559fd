"""Reproduce Figures 1–4 of Qian & Cui (Axioms 2023, §5) with continuum_ctrl.

Two runs of the paper's swarm (10 agents, D = 0.015 I, w(t) = [e^(−t/2), 1/(2t+1)],
x₀ ~ N(0, 1), t ∈ [0, 40]), read from the scenario files next to this script:

- ``paper.toml``: leader gain K = diag(5, 8); the agents converge onto the straight
  target segment x̄(θ) (Figures 1 and 2) -> files ``fig1_2_*.png``;
- ``paper_no_leader.toml``: K = 0 and x̄ ≡ 0, no leader control; the agents drift to
  the anchor (Corollary 1, Figures 3 and 4) -> files ``fig3_4_*.png``.

Each run writes ``spatiotemporal_x1.png`` and ``spatiotemporal_x2.png`` (Figures 1/3),
``paths.png`` (Figures 2/4) and ``errors.png`` (the decay of ‖y(t)‖). Run it as::

    MPLBACKEND=Agg python examples/paper_figures.py --out out/paper
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from continuum_ctrl import Scenario
from continuum_ctrl.plotting import paper_figures

__all__ = ["RUNS", "main"]

HERE = Path(__file__).resolve().parent

RUNS: tuple[tuple[str, str, str], ...] = (
    ("paper.toml", "fig1_2_", "Figures 1-2: K = diag(5, 8), agents converge to x̄(θ)"),
    ("paper_no_leader.toml", "fig3_4_", "Figures 3-4: K = 0, agents drift to the anchor"),
)
"""(scenario file, figure-file prefix, description) of each run."""


def main(argv: Sequence[str] | None = None) -> int:
    """Simulate both scenarios, write their figures into ``--out`` and print a summary.

    Parameters
    ----------
    argv : sequence of str, optional
        Command-line arguments without the program name (default ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status, 0 on success.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out", type=Path, default=Path("out/paper"), metavar="DIR",
        help="directory for the PNG files (default: out/paper)",
    )
    args = parser.parse_args(argv)
    for file_name, prefix, description in RUNS:
        scenario = Scenario.from_toml(HERE / file_name)
        result = scenario.simulate()
        files = paper_figures(result, args.out, prefix=prefix)
        err = result.formation_error
        print(f"{description}")
        print(f"  formation error ‖y‖: {err[0]:.4f} at t = {result.time[0]:g}, "
              f"{err[-1]:.4f} at t = {result.time[-1]:g}")
        print(f"  wrote {', '.join(str(p) for p in files)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
