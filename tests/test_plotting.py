"""Figures of simulated swarms (continuum_ctrl.plotting).

The checks are structural: labels, which data each artist carries (compared with the
SimulationResult it was drawn from), subsampling limits for large swarms, files written,
and that no pyplot global state is created.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.figure import Figure

import continuum_ctrl as cc
from continuum_ctrl import plotting
from continuum_ctrl.errors import ParameterError
from continuum_ctrl.plotting import (
    MAX_DRAWN_AGENTS,
    MAX_SURFACE_GRID,
    paper_figures,
    plot_errors,
    plot_paths,
    plot_spatiotemporal,
)

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def small() -> cc.SimulationResult:
    """The paper's first example (N = 10, exact method)."""
    return cc.Scenario().simulate()


@pytest.fixture(scope="module")
def large() -> cc.SimulationResult:
    """The paper's example with N = 2000 agents (Radau), on a coarser time grid."""
    return cc.Scenario(n_agents=2000, method="radau", samples=201).simulate()


def _faces(ax: Any) -> int:
    """Number of polygons of the (only) surface on a 3-D Axes, after drawing it."""
    ax.figure.draw_without_rendering()
    (surface,) = ax.collections
    return len(surface.get_paths())


@pytest.mark.parametrize(("coordinate", "j", "label"), [(0, 0, "x₁"), (1, 1, "x₂"),
                                                         ("x1", 0, "x₁"), ("x2", 1, "x₂")])
def test_spatiotemporal_labels_and_lines(
    small: cc.SimulationResult, coordinate: int | str, j: int, label: str
) -> None:
    """Axes are labelled; N ≤ 50 draws the anchor line (θ = 0) and one line per agent."""
    ax = plot_spatiotemporal(small, coordinate)
    assert ax.name == "3d"
    assert ax.get_xlabel() == "time t"
    assert ax.get_ylabel() == "agent index θ"
    assert ax.get_zlabel() == label
    lines = ax.get_lines()
    assert len(lines) == small.n_agents + 1
    t, th, z = lines[0].get_data_3d()
    np.testing.assert_array_equal(th, 0.0)
    np.testing.assert_array_equal(z, small.anchor[j])
    t, th, z = lines[-1].get_data_3d()  # the leader
    np.testing.assert_array_equal(th, 1.0)
    np.testing.assert_array_equal(t, small.time)
    np.testing.assert_array_equal(z, small.positions[:, -1, j])
    # the surface spans the anchor and all agents: (T' − 1)(N + 1 − 1) faces
    n_times = min(small.time.size, MAX_SURFACE_GRID)
    assert _faces(ax) == (n_times - 1) * small.n_agents


def test_spatiotemporal_large_n_is_subsampled(large: cc.SimulationResult) -> None:
    """N = 2000: the surface has at most 200 × 200 points and only the leader's line."""
    ax = plot_spatiotemporal(large, 0)
    assert 0 < _faces(ax) <= (MAX_SURFACE_GRID - 1) ** 2
    (leader,) = ax.get_lines()
    np.testing.assert_array_equal(leader.get_data_3d()[2], large.positions[:, -1, 0])


def test_spatiotemporal_uses_given_axes(small: cc.SimulationResult) -> None:
    fig = Figure()
    ax3 = fig.add_subplot(projection="3d")
    assert plot_spatiotemporal(small, 1, ax=ax3) is ax3
    with pytest.raises(ParameterError, match="3-D Axes"):
        plot_spatiotemporal(small, 0, ax=Figure().add_subplot())


@pytest.mark.parametrize("coordinate", [2, -1, "x3", True, None])
def test_spatiotemporal_bad_coordinate(small: cc.SimulationResult, coordinate: object) -> None:
    with pytest.raises(ParameterError, match="`coordinate`"):
        plot_spatiotemporal(small, coordinate)  # type: ignore[arg-type]


def test_plots_refuse_non_results() -> None:
    with pytest.raises(ParameterError, match="`result` must be a SimulationResult"):
        plot_paths(np.zeros((3, 2)))  # type: ignore[arg-type]


def _labelled(ax: Any) -> dict[str, Any]:
    return {line.get_label(): line for line in ax.get_lines()}


def test_paths_markers_target_and_anchor(small: cc.SimulationResult) -> None:
    """Start/end markers sit at x(0)/x(T); the target line is x̄(0) then x̄(θ_i)."""
    ax = plot_paths(small)
    assert ax.get_xlabel() == "x₁"
    assert ax.get_ylabel() == "x₂"
    lines = _labelled(ax)
    start, end = lines["start"], lines["end"]
    np.testing.assert_array_equal(np.column_stack(start.get_data()), small.positions[0])
    np.testing.assert_array_equal(np.column_stack(end.get_data()), small.positions[-1])
    target = np.column_stack(lines["target x̄(θ)"].get_data())
    np.testing.assert_allclose(target[0], small.network.formation.offset)
    np.testing.assert_allclose(target[1:], small.target)
    anchor = np.column_stack(lines["anchor θ = 0"].get_data())
    np.testing.assert_array_equal(anchor[0], small.anchor)
    assert "settled line" not in lines
    paths = [ln for ln in ax.get_lines() if ln.get_label().startswith("_")]
    assert len(paths) == small.n_agents


def test_paths_large_n_is_subsampled(large: cc.SimulationResult) -> None:
    ax = plot_paths(large)
    paths = [ln for ln in ax.get_lines() if ln.get_label().startswith("_")]
    assert len(paths) == MAX_DRAWN_AGENTS
    end = np.column_stack(_labelled(ax)["end"].get_data())
    assert any(np.array_equal(p, large.positions[-1, -1]) for p in end)  # the leader
    assert f"{MAX_DRAWN_AGENTS} of 2000 drawn" in ax.get_title()


def test_paths_show_settled_line_when_anchor_mismatch() -> None:
    """With x̄(0) ≠ anchor the swarm settles elsewhere; that line is drawn too."""
    network = cc.FormationNetwork([0.015, 0.015], [5.0, 8.0], [[1.0, 1.0], [0.0, 0.5]])
    time = np.linspace(0.0, 5.0, 11)
    result = cc.simulate(network, 10, time, x0=np.zeros((10, 2)))
    lines = _labelled(plot_paths(result))
    settled = np.column_stack(lines["settled line"].get_data())
    expected = network.settled_formation().position(np.array([0.0, 1.0]))
    np.testing.assert_allclose(settled, expected)


def test_errors_plot(small: cc.SimulationResult) -> None:
    """Log axis; the two lines carry ‖y(t)‖ and |x_N(t) − x̄(1)|."""
    ax = plot_errors(small)
    assert ax.get_yscale() == "log"
    assert ax.get_xlabel() == "time t"
    assert ax.get_ylabel() == "error"
    formation, leader = ax.get_lines()
    np.testing.assert_array_equal(formation.get_xdata(), small.time)
    np.testing.assert_allclose(formation.get_ydata(), small.formation_error)
    np.testing.assert_allclose(leader.get_ydata(), np.linalg.norm(small.leader_error, axis=1))


def test_result_plot_uses_given_axes(small: cc.SimulationResult) -> None:
    """``SimulationResult.plot(ax=...)`` draws via plot_errors and returns that Axes."""
    ax = Figure().add_subplot()
    assert small.plot(ax=ax) is ax
    assert ax.get_yscale() == "log"
    assert small.plot().get_yscale() == "log"


def test_errors_plot_with_zero_error() -> None:
    """A swarm that starts on x̄ with w = 0 has zero error: nothing to draw, no failure."""
    scenario = cc.Scenario(
        disturbance=cc.NoDisturbance(), initial=cc.InitialCondition(kind="formation"), samples=5
    )
    result = scenario.simulate()
    ax = plot_errors(result)
    ax.figure.draw_without_rendering()
    assert np.all(np.isnan(ax.get_lines()[0].get_ydata()) | (result.formation_error > 0))


@pytest.mark.parametrize("which", ["small", "large"])
def test_paper_figures_writes_pngs(
    which: str, request: pytest.FixtureRequest, tmp_path: Path
) -> None:
    """Four PNG files with the documented names, in a created directory, modest size."""
    import matplotlib.pyplot as plt

    result = request.getfixturevalue(which)
    before = plt.get_fignums()
    out = tmp_path / "nested" / "figures"
    files = paper_figures(result, out, prefix="run_", dpi=80)
    assert [p.name for p in files] == [
        "run_spatiotemporal_x1.png",
        "run_spatiotemporal_x2.png",
        "run_paths.png",
        "run_errors.png",
    ]
    for path in files:
        assert path.parent == out
        data = path.read_bytes()
        assert data.startswith(PNG_SIGNATURE)
        assert 5_000 < len(data) < 400_000
    assert plt.get_fignums() == before  # no pyplot figures were created


def test_paper_figures_bad_prefix(small: cc.SimulationResult, tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match="`prefix`"):
        paper_figures(small, tmp_path, prefix="../x")


def test_package_import_does_not_load_plotting() -> None:
    """``import continuum_ctrl`` leaves the plotting module (and its figure code) unloaded."""
    code = "import sys, continuum_ctrl; print('continuum_ctrl.plotting' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_public_names() -> None:
    for name in plotting.__all__:
        assert hasattr(plotting, name)


def test_formation_plot_draws_the_exact_curve_and_the_final_agents(tmp_path: Path) -> None:
    """plot_formation: the target on 401 points of θ (exactly x̄(θ), here |x̄| = 1 on the
    arc), the agents at the last time from the anchor, and the error in the title; the
    simulate CLI's figures gain ``formation.png`` for a curve (and only then)."""
    sc = cc.Scenario.from_dict(
        {
            "network": {"n_agents": 12, "D": [1.0, 1.0]},
            "anchor": {"fix": "move"},
            "leader": {"K": [8.0, 8.0]},
            "formation": {"family": "arc", "radius": 1.0, "angle": 2.0},
            "disturbance": {"kind": "none"},
            "simulation": {"t_final": 10.0, "samples": 11},
        }
    )
    res = sc.simulate()
    ax = plotting.plot_formation(res)
    target = ax.lines[0].get_xydata()
    assert target.shape == (401, 2)
    np.testing.assert_allclose(np.hypot(target[:, 0], target[:, 1]), 1.0, rtol=1e-12)
    final = ax.lines[2].get_xydata()
    np.testing.assert_allclose(final[1:], res.positions[-1])
    np.testing.assert_allclose(final[0], res.anchor)
    assert f"{res.formation_error[-1]:.3g}" in ax.get_title()
    names = [p.name for p in plotting.paper_figures(res, tmp_path)]
    assert "formation.png" in names
