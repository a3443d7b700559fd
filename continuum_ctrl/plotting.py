r"""Figures of simulated swarms: spatio-temporal surfaces, 2-D paths and error decay.

The functions reproduce the paper's figures (Qian & Cui 2023, §5): Figures 1 and 3 show
each coordinate :math:`x_j(\theta, t)` as a surface over time and agent index, Figures 2
and 4 the agents' paths in the plane. Each function takes an optional ``ax`` and returns
the Axes it drew on; without one it makes a new :class:`matplotlib.figure.Figure` (never
through ``pyplot``, so library code leaves no global figure state and works on any
backend, Agg included). :func:`paper_figures` writes the whole set to PNG files.

Large swarms are subsampled for drawing only (the data are not changed): surfaces use at
most :data:`MAX_SURFACE_GRID` points per direction, and at most :data:`MAX_DRAWN_AGENTS`
paths are drawn, always including the first agent and the leader.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib
import numpy as np
from matplotlib.figure import Figure
from numpy.typing import NDArray

from .errors import ParameterError

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from mpl_toolkits.mplot3d.axes3d import Axes3D

    from .simulate import SimulationResult

__all__ = [
    "MAX_DRAWN_AGENTS",
    "MAX_SURFACE_GRID",
    "TRAJECTORY_LINES_MAX_AGENTS",
    "bode_frequencies",
    "paper_figures",
    "plot_bode",
    "plot_convergence",
    "plot_errors",
    "plot_formation",
    "plot_law_comparison",
    "plot_paths",
    "plot_spatiotemporal",
]

IntArray = NDArray[np.intp]

MAX_SURFACE_GRID = 200
"""Largest number of agent indices (anchor included) and of times drawn on a surface."""

MAX_DRAWN_AGENTS = 40
"""Largest number of agents whose paths :func:`plot_paths` draws."""

TRAJECTORY_LINES_MAX_AGENTS = 50
""":func:`plot_spatiotemporal` draws every agent's trajectory on the surface up to this N."""

_MAX_LINE_POINTS = 2000
_COORDINATES = {0: 0, 1: 1, "x1": 0, "x2": 1}
_SUBSCRIPTS = ("₁", "₂")


def _subsample(n: int, m: int) -> IntArray:
    """At most ``m`` evenly spread indices of ``range(n)``, always the first and the last."""
    if n <= m:
        return np.arange(n)
    return np.unique(np.round(np.linspace(0, n - 1, m)).astype(np.intp))


def _coordinate(coordinate: int | str) -> int:
    if isinstance(coordinate, bool) or coordinate not in _COORDINATES:
        raise ParameterError(f"`coordinate` must be 0 or 1 (or 'x1', 'x2'), got {coordinate!r}")
    return _COORDINATES[coordinate]


def _check_result(result: Any) -> SimulationResult:
    from .simulate import SimulationResult

    if not isinstance(result, SimulationResult):
        raise ParameterError(f"`result` must be a SimulationResult, got {type(result).__name__}")
    return result


def _gain_label(result: SimulationResult) -> str:
    """``N = 10, K = diag(5, 8)`` (a full matrix is written out when K is not diagonal)."""
    k = result.network.gain
    if np.count_nonzero(k - np.diag(np.diag(k))) == 0:
        gain = "diag({:g}, {:g})".format(*np.diag(k))
    else:
        gain = "[[{:g}, {:g}], [{:g}, {:g}]]".format(*k.ravel())
    return f"N = {result.n_agents}, K = {gain}"


def _new_axes(projection: str | None = None, **kwargs: Any) -> Any:
    figsize = (7.0, 5.2) if projection == "3d" else (6.4, 4.8)
    fig = Figure(figsize=figsize, layout=None if projection == "3d" else "constrained")
    if projection == "3d":
        fig.subplots_adjust(left=0.0, right=0.95, bottom=0.02, top=0.98)
    return fig.add_subplot(projection=projection, **kwargs)


def plot_spatiotemporal(
    result: SimulationResult, coordinate: int | str, ax: Axes3D | None = None
) -> Axes3D:
    r"""Surface of one coordinate :math:`x_j(\theta, t)` over time and agent index (Fig. 1, 3).

    The surface spans θ ∈ [0, 1] with the anchor's (constant) position at θ = 0 and the
    agents θ_i = i/N. Up to :data:`TRAJECTORY_LINES_MAX_AGENTS` agents, each agent's
    trajectory :math:`t \mapsto x_j(\theta_i, t)` is drawn as a line on the surface; the
    leader's (θ = 1, red) is always drawn. Larger swarms and long time grids are
    subsampled to at most :data:`MAX_SURFACE_GRID` points per direction.

    Parameters
    ----------
    result : SimulationResult
        A simulated swarm (:func:`continuum_ctrl.simulate`).
    coordinate : {0, 1, "x1", "x2"}
        Which plane coordinate to draw: 0 (or ``"x1"``) for x₁, 1 (or ``"x2"``) for x₂.
    ax : mpl_toolkits.mplot3d.axes3d.Axes3D, optional
        Axes with ``projection="3d"`` to draw on; default a new Figure.

    Returns
    -------
    mpl_toolkits.mplot3d.axes3d.Axes3D
        The Axes drawn on (its figure is ``ax.figure``).

    Raises
    ------
    ParameterError
        If ``coordinate`` is not one of the above or ``ax`` is not a 3-D Axes.
    """
    res = _check_result(result)
    j = _coordinate(coordinate)
    if ax is None:
        ax = _new_axes("3d", computed_zorder=False)
        ax.view_init(elev=28, azim=-58)
    elif not hasattr(ax, "plot_surface"):
        raise ParameterError(f"`ax` must be a 3-D Axes (projection='3d'), got {type(ax).__name__}")
    theta = np.concatenate([[0.0], res.theta])  # column 0 is the anchor

    def values(rows: IntArray, columns: IntArray) -> NDArray[np.float64]:
        """x_j at times ``rows`` and θ-columns ``columns``, copying only what is drawn."""
        agents = np.maximum(columns - 1, 0)
        out = res.positions[:, :, j][np.ix_(rows, agents)]  # a view, then a small copy
        out[:, columns == 0] = res.anchor[j]
        return out

    it = _subsample(res.time.size, MAX_SURFACE_GRID)
    ik = _subsample(theta.size, MAX_SURFACE_GRID)
    tt, th = np.meshgrid(res.time[it], theta[ik], indexing="ij")
    zz = values(it, ik)
    ax.plot_surface(
        tt,
        th,
        zz,
        rcount=tt.shape[0],
        ccount=tt.shape[1],
        cmap="viridis",
        linewidth=0,
        antialiased=False,
        alpha=0.75,
        zorder=1,
    )
    lines = _subsample(res.time.size, _MAX_LINE_POINTS)
    t_line = res.time[lines]
    if res.n_agents <= TRAJECTORY_LINES_MAX_AGENTS:
        drawn = np.arange(theta.size)
    else:
        drawn = np.array([theta.size - 1])
    line_values = values(lines, drawn)
    for col, i in enumerate(drawn):
        leader = i == theta.size - 1
        ax.plot(
            t_line,
            np.full(t_line.size, theta[i]),
            line_values[:, col],
            color="tab:red" if leader else "k",
            linewidth=1.2 if leader else 0.7,
            zorder=3 if leader else 2,
            label="leader θ = 1" if leader else ("agents" if i == 1 else None),
        )
    ax.legend(loc="upper right", fontsize="small")
    sub = _SUBSCRIPTS[j]
    ax.set_xlabel("time t")
    ax.set_ylabel("agent index θ")
    ax.set_zlabel(f"x{sub}")
    ax.set_ylim(0.0, 1.0)
    ax.set_title(f"x{sub}(θ, t), {_gain_label(res)}")
    return ax


def _draw_anchor(ax: Axes, res: SimulationResult) -> None:
    """The anchor agent θ = 0 as a red star (paths and formation figures)."""
    ax.plot(
        *res.anchor,
        "*",
        color="tab:red",
        markersize=13,
        markeredgecolor="k",
        label="anchor θ = 0",
        zorder=5,
    )


def plot_paths(result: SimulationResult, ax: Axes | None = None) -> Axes:
    r"""Every agent's path in the x₁–x₂ plane with the target formation (Fig. 2, 4).

    Draws the paths :math:`t \mapsto x(\theta_i, t)` (at most :data:`MAX_DRAWN_AGENTS`,
    evenly spread in θ, the leader always among them), a circle where each starts and a
    square where it ends, the target segment :math:`\bar x(\theta)`, θ ∈ [0, 1], and the
    anchor (a star). When the anchor does not sit at :math:`\bar x(0)`, the line the swarm
    settles on instead (:meth:`FormationNetwork.settled_formation`) is drawn dotted.

    Parameters
    ----------
    result : SimulationResult
        A simulated swarm.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; default a new Figure.

    Returns
    -------
    matplotlib.axes.Axes
    """
    res = _check_result(result)
    if ax is None:
        ax = _new_axes()
    agents = _subsample(res.n_agents, MAX_DRAWN_AGENTS)
    times = _subsample(res.time.size, _MAX_LINE_POINTS)
    pos = res.positions[np.ix_(times, agents)]
    colours = matplotlib.colormaps["viridis"]
    for col, i in enumerate(agents):
        ax.plot(
            pos[:, col, 0],
            pos[:, col, 1],
            color=colours(0.9 * res.theta[i]),
            linewidth=0.9,
            alpha=0.85,
        )
    ax.plot(pos[0, :, 0], pos[0, :, 1], "o", color="tab:blue", markersize=4, label="start")
    ax.plot(pos[-1, :, 0], pos[-1, :, 1], "s", color="tab:orange", markersize=4, label="end")
    formation = res.network.formation
    target = np.vstack([formation.offset, res.target])
    ax.plot(target[:, 0], target[:, 1], "--", color="k", linewidth=1.5, label="target x̄(θ)")
    if res.network.anchor_mismatch:
        try:
            points = 2 if getattr(res.network, "curve", None) is None else 201  # line or curve
            settled = res.network.settled_formation().position(np.linspace(0.0, 1.0, points))
            ax.plot(
                settled[:, 0],
                settled[:, 1],
                ":",
                color="tab:red",
                linewidth=1.5,
                label="settled line",
            )
        except ParameterError:
            pass
    _draw_anchor(ax, res)
    drawn = "" if agents.size == res.n_agents else f" ({agents.size} of {res.n_agents} drawn)"
    ax.set_xlabel("x₁")
    ax.set_ylabel("x₂")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(f"agent paths, {_gain_label(res)}{drawn}")
    ax.legend(loc="best", fontsize="small")
    ax.grid(True, alpha=0.3)
    return ax


def plot_formation(
    result: SimulationResult, ax: Axes | None = None, *, time_index: int = -1
) -> Axes:
    r"""The target curve :math:`\bar x(\theta)` next to the simulated formation (issue 7).

    Draws the target on a fine grid of θ ∈ [0, 1] (exact, not the agents' polyline), the
    agents' positions at ``time_index`` (default: the final time) joined in θ order from
    the anchor, their initial positions (faint), and the anchor. The title gives the
    formation error ‖y‖ at that time.

    Parameters
    ----------
    result : SimulationResult
    ax : matplotlib.axes.Axes, optional
    time_index : int
        Which output time to draw (default the last).

    Returns
    -------
    matplotlib.axes.Axes
    """
    res = _check_result(result)
    if ax is None:
        ax = _new_axes()
    fine = res.network.formation.position(np.linspace(0.0, 1.0, 401))
    family = getattr(res.network.formation, "family", "line")
    ax.plot(fine[:, 0], fine[:, 1], "-", color="k", linewidth=2.0, label=f"target x̄(θ) ({family})")
    start = res.positions[0]
    ax.plot(start[:, 0], start[:, 1], ".", color="0.6", markersize=5, label="agents at t = 0")
    now = np.vstack([res.anchor, res.positions[time_index]])
    t = res.time[time_index]
    ax.plot(
        now[:, 0],
        now[:, 1],
        "o-",
        color="tab:orange",
        markersize=4,
        linewidth=0.8,
        label=f"agents at t = {t:g}",
    )
    _draw_anchor(ax, res)
    ax.set_xlabel("x₁")
    ax.set_ylabel("x₂")
    ax.set_aspect("equal", adjustable="datalim")
    err = res.formation_error[time_index]
    ax.set_title(f"target and simulated formation, {_gain_label(res)}\n‖y({t:g})‖ = {err:.3g}")
    ax.legend(loc="best", fontsize="small")
    ax.grid(True, alpha=0.3)
    return ax


def plot_errors(result: SimulationResult, ax: Axes | None = None) -> Axes:
    r"""Formation error ‖y(t)‖ and leader error :math:`|x_N(t) - \bar x(1)|` on a log axis.

    ‖y(t)‖ is ``result.formation_error``, the discrete :math:`L^2(0, 1)` norm of
    :math:`x - \bar x` (the square root of twice the paper's V). Exact zeros are not drawn
    (the axis is logarithmic).

    Parameters
    ----------
    result : SimulationResult
        A simulated swarm.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; default a new Figure.

    Returns
    -------
    matplotlib.axes.Axes
    """
    res = _check_result(result)
    if ax is None:
        ax = _new_axes()
    times = _subsample(res.time.size, 20 * _MAX_LINE_POINTS)
    t = res.time[times]
    leader = np.linalg.norm(res.leader_error[times], axis=1)
    formation = res.formation_error[times]
    ax.plot(t, np.where(formation > 0, formation, np.nan), label="formation error ‖y(t)‖")
    ax.plot(t, np.where(leader > 0, leader, np.nan), label="leader error |x_N(t) − x̄(1)|")
    ax.set_yscale("log")
    ax.set_xlabel("time t")
    ax.set_ylabel("error")
    ax.set_title(f"error decay, {_gain_label(res)}")
    ax.legend(loc="best", fontsize="small")
    ax.grid(True, which="both", alpha=0.3)
    return ax


def plot_law_comparison(results: Mapping[str, SimulationResult], ax: Axes | None = None) -> Axes:
    """Formation error ‖y(t)‖ of one scenario under several leader laws, on a log axis.

    Parameters
    ----------
    results : mapping of str to SimulationResult
        A label (e.g. the law) for each simulated swarm.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; default a new Figure.

    Returns
    -------
    matplotlib.axes.Axes
    """
    if ax is None:
        ax = _new_axes()
    for label, result in results.items():
        res = _check_result(result)
        times = _subsample(res.time.size, 20 * _MAX_LINE_POINTS)
        err = res.formation_error[times]
        ax.plot(res.time[times], np.where(err > 0, err, np.nan), label=f"{label}: ‖y(t)‖")
    ax.set_yscale("log")
    ax.set_xlabel("time t")
    ax.set_ylabel("formation error ‖y(t)‖")
    ax.set_title("leader laws under the same disturbance")
    ax.legend(loc="best", fontsize="small")
    ax.grid(True, which="both", alpha=0.3)
    return ax


def paper_figures(
    result: SimulationResult,
    out_dir: str | Path,
    *,
    prefix: str = "",
    dpi: float = 110,
) -> list[Path]:
    """Write the paper's figure set for one simulation as PNG files.

    Files, in this order: ``{prefix}spatiotemporal_x1.png`` and
    ``{prefix}spatiotemporal_x2.png`` (Figures 1/3), ``{prefix}paths.png`` (Figures 2/4)
    and ``{prefix}errors.png`` (error decay). Each figure is a fresh
    :class:`matplotlib.figure.Figure`, released after saving; nothing of the caller's is
    touched.

    Parameters
    ----------
    result : SimulationResult
        A simulated swarm.
    out_dir : str or pathlib.Path
        Directory to write into; created (with parents) if missing.
    prefix : str, optional
        Prepended to every file name.
    dpi : float, optional
        Resolution of the PNG files.

    Returns
    -------
    list of pathlib.Path
        The files written.

    Raises
    ------
    OSError
        If the directory cannot be created or a file cannot be written.
    """
    res = _check_result(result)
    if not isinstance(prefix, str) or any(sep in prefix for sep in ("/", "\\")):
        raise ParameterError(f"`prefix` must be a file-name prefix without '/', got {prefix!r}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    drawings: tuple[tuple[str, Callable[[], Any]], ...] = (
        ("spatiotemporal_x1", lambda: plot_spatiotemporal(res, 0)),
        ("spatiotemporal_x2", lambda: plot_spatiotemporal(res, 1)),
        ("paths", lambda: plot_paths(res)),
        ("errors", lambda: plot_errors(res)),
    )
    if getattr(res.network, "curve", None) is not None:  # a curved formation (issue 7)
        drawings = (*drawings, ("formation", lambda: plot_formation(res)))
    written: list[Path] = []
    for name, draw in drawings:
        fig: Figure = draw().figure
        path = out / f"{prefix}{name}.png"
        fig.savefig(path, dpi=dpi, bbox_inches="tight", pad_inches=0.15)
        written.append(path)
    return written


# -- frequency domain -----------------------------------------------------------------------
def bode_frequencies(networks: Any, n_agents: int, points: int = 240) -> NDArray[np.float64]:
    """A frequency grid spanning the chains' time scales: slowest rate/100 … fastest·10."""
    from .analysis.spectrum import closed_loop_spectrum

    nets = list(networks)
    rates = [abs(closed_loop_spectrum(net, n_agents).decay_rate) for net in nets]
    lo = max(min(r for r in rates if r > 0) if any(r > 0 for r in rates) else 1e-3, 1e-9)
    dmax = max(float(np.linalg.eigvalsh(net.diffusion)[-1]) for net in nets)
    hi = 10.0 * 4.0 * dmax * n_agents**2
    return np.geomspace(lo / 100.0, hi, points)


def plot_bode(
    networks: Any,
    n_agents: int,
    *,
    labels: Any = None,
    omega: Any = None,
    fig: Figure | None = None,
) -> Figure:
    """Bode and singular-value plots of disturbance rejection for one or several leaders.

    Columns: w[0] → leader_error[0] and w[1] → leader_error[1] (magnitude above, phase
    below; the cross terms vanish for diagonal D and K), and the MIMO singular values of
    w → leader error (above) and w → formation error z (below). Each network (typically the
    same D with different gains K) has one colour in every panel; for diagonal D and K the
    PDE's transfer function sinh q/(q cosh q + k sinh q) is drawn dotted.

    Parameters
    ----------
    networks : FormationNetwork or sequence of them
    n_agents : int
        Agents N of the chain.
    labels : sequence of str, optional
        Legend entries (default "K = …").
    omega : array_like, optional
        Frequencies in rad/s (default :func:`bode_frequencies`).
    fig : matplotlib Figure, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    from .analysis.gains import frequency_response
    from .analysis.robin import robin_transfer
    from .analysis.spectrum import closed_loop_spectrum
    from .model import FormationNetwork

    nets = [networks] if isinstance(networks, FormationNetwork) else list(networks)
    if not nets or not all(isinstance(n, FormationNetwork) for n in nets):
        raise ParameterError("`networks` must be a FormationNetwork or a sequence of them")
    if labels is None:
        labels = [f"K = {_matrix_label(n.gain)}" for n in nets]
    labels = list(labels)
    if len(labels) != len(nets):
        raise ParameterError(f"`labels` must have {len(nets)} entries, got {len(labels)}")
    w = bode_frequencies(nets, n_agents) if omega is None else np.asarray(omega, dtype=float)
    if not all(n.is_paper_case for n in nets):
        return _plot_channel_gains(nets, labels, n_agents, w, fig)
    if fig is None:
        fig = Figure(figsize=(13, 7), layout="constrained")
    axes = fig.subplots(2, 3, sharex=True)
    colors = matplotlib.colormaps["tab10"](np.arange(len(nets)) % 10)
    for net, label, color in zip(nets, labels, colors, strict=True):
        stable = closed_loop_spectrum(net, n_agents).stable
        tag = label if stable else f"{label} (unstable)"
        lead = np.asarray(frequency_response(net, n_agents, w).frdata)
        form = np.asarray(
            frequency_response(net, n_agents, w, channel="w->formation_error", reduce=True).frdata
        )
        diagonal = not np.any(net.diffusion - np.diag(np.diag(net.diffusion))) and not np.any(
            net.gain - np.diag(np.diag(net.gain))
        )
        for j in range(2):
            h = lead[j, j, :]
            axes[0, j].loglog(w, np.abs(h), color=color, label=tag)
            axes[1, j].semilogx(w, np.degrees(np.unwrap(np.angle(h))), color=color)
            if diagonal and stable:
                g = robin_transfer(1j * w, float(net.diffusion[j, j]), float(net.gain[j, j]))
                axes[0, j].loglog(w, np.abs(g), ":", color=color, lw=1)
        sv_lead = np.linalg.svd(np.moveaxis(lead, -1, 0), compute_uv=False)
        sv_form = np.linalg.svd(np.moveaxis(form, -1, 0), compute_uv=False)
        axes[0, 2].loglog(w, sv_lead[:, 0], color=color, label=tag)
        axes[0, 2].loglog(w, sv_lead[:, 1], "--", color=color, lw=1)
        axes[1, 2].loglog(w, sv_form[:, 0], color=color)
        axes[1, 2].loglog(w, sv_form[:, 1], "--", color=color, lw=1)
    for j in range(2):
        axes[0, j].set_title(f"w[{j}] → leader_error[{j}]")
        axes[0, j].set_ylabel("magnitude")
        axes[1, j].set_ylabel("phase (deg)")
    axes[0, 2].set_title("w → leader error: σ_max, σ_min (--)")
    axes[0, 2].set_ylabel("singular value")
    axes[1, 2].set_title("w → formation error z: σ_max, σ_min (--)")
    axes[1, 2].set_ylabel("singular value")
    for ax in axes[1]:
        ax.set_xlabel("frequency ω (rad/s)")
    for ax in axes.ravel():
        ax.grid(True, which="both", alpha=0.3)
    axes[0, 0].legend(fontsize=8, loc="lower left")
    fig.suptitle(
        f"Disturbance rejection, chain of N = {n_agents} agents (dotted: PDE transfer function)"
    )
    return fig


def _plot_channel_gains(
    nets: list[Any], labels: list[str], n_agents: int, w: Any, fig: Figure | None
) -> Figure:
    """General networks (issue 6): σ_max and σ_min of every channel ``w->NAME``, one panel
    per channel; the PDE's DC gain (where known) is drawn as a dotted level."""
    from .analysis.gains import frequency_response
    from .analysis.spectrum import closed_loop_spectrum

    channels = list(nets[0].channels)
    if any(list(n.channels) != channels for n in nets):
        raise ParameterError("`networks` must all measure the same outputs (channels)")
    if fig is None:
        fig = Figure(figsize=(4.5 * len(channels), 4.2), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(channels), sharex=True))
    colors = matplotlib.colormaps["tab10"](np.arange(len(nets)) % 10)
    for net, label, color in zip(nets, labels, colors, strict=True):
        stable = closed_loop_spectrum(net, n_agents).stable
        tag = label if stable else f"{label} (unstable)"
        for ax, ch in zip(axes, channels, strict=True):
            data = frequency_response(net, n_agents, w, channel=ch, reduce=True).frdata
            sv = np.linalg.svd(np.moveaxis(np.asarray(data), -1, 0), compute_uv=False)
            ax.loglog(w, sv[:, 0], color=color, label=tag)
            ax.loglog(w, sv[:, -1], "--", color=color, lw=1)
            from .analysis.gains import analytic_gain

            ref = analytic_gain(net, ch) if stable else None
            if ref is not None and np.isfinite(ref):
                ax.axhline(ref, ls=":", color=color, lw=1)
    for ax, ch in zip(axes, channels, strict=True):
        ax.set_title(f"{ch}: σ_max, σ_min (--)")
        ax.set_xlabel("frequency ω (rad/s)")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("singular value")
    axes[0].legend(fontsize=8, loc="lower left")
    fig.suptitle(
        f"Disturbance rejection, chain of N = {n_agents} agents (dotted: PDE H∞ = DC gain)"
    )
    return fig


def _matrix_label(m: NDArray[np.float64]) -> str:
    if not np.any(m - np.diag(np.diag(m))):
        return f"diag({m[0, 0]:g}, {m[1, 1]:g})"
    return (
        "[["
        + ", ".join(f"{v:g}" for v in m[0])
        + "], ["
        + ", ".join(f"{v:g}" for v in m[1])
        + "]]"
    )


def plot_convergence(rows: Any, ax: Axes | None = None) -> Axes:
    """Relative distance to the continuum value against N (log-log), one line per quantity.

    ``rows`` are dicts with ``n_agents`` and, per quantity, ``<name>`` and
    ``<name>_analytic`` (as :func:`continuum_ctrl.report.convergence_table` returns).
    """
    if ax is None:
        ax = _new_axes()
    ns = np.array([r["n_agents"] for r in rows], dtype=float)
    series = [
        (
            "decay rate",
            [r.get("decay_rate") for r in rows],
            [r.get("decay_rate_analytic") for r in rows],
        )
    ]
    if rows and "hinf" in rows[0]:  # general networks: one line per channel "w->NAME"
        for ch in rows[0]["hinf"]:
            series.append(
                (f"H∞ {ch}", [r["hinf"][ch] for r in rows], [r["hinf_analytic"][ch] for r in rows])
            )
    else:
        for name, label in (
            ("hinf_leader", "H∞ w→leader error"),
            ("hinf_formation", "H∞ w→formation error"),
        ):
            series.append(
                (label, [r.get(name) for r in rows], [r.get(f"{name}_analytic") for r in rows])
            )
    for label, vals, refs in series:
        if any(v is None or ref is None or ref == 0 for v, ref in zip(vals, refs, strict=True)):
            continue
        err = np.abs(np.array(vals, float) - np.array(refs, float)) / np.abs(np.array(refs, float))
        if np.all(err > 0):
            ax.loglog(ns, err, "o-", label=label)
    if ns.size > 1:
        ax.loglog(ns, (ns[0] / ns) ** 2 * 0.5 * ax.get_ylim()[1], "k:", lw=1, label="slope −2")
    ax.set_xlabel("agents N")
    ax.set_ylabel("relative distance to the PDE value")
    ax.set_title("convergence of the chain to the continuum")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return ax
