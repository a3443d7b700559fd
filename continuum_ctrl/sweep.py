r"""Parameter sweeps: stability and gain maps over leader gains K, diffusions D and sizes N.

:func:`sweep` evaluates a grid of closed loops with the O(N) paths of the toolbox — the
spectral decay rate, the H∞ norms of the frequency sweep (:mod:`.analysis.gains`) and the
natural-functional certificates (:mod:`.analysis.large`) — and returns a
:class:`SweepResult` that writes CSV/JSON and draws the stability/gain map.

Grids:

- ``gains=(K1_values, K2_values)`` (a *tuple* of two 1-D sequences): the diagonal gains
  K = diag(k1, k2) over the product K1 × K2 — for diagonal D each axis is the scalar chain
  of DESIGN.md §2, exponentially stable exactly when k > −1;
- ``gains=[K, K, …]`` (a *list*): those gains, each two numbers (diagonal) or a 2 × 2 matrix;
- ``diffusions`` and ``n_agents``: further axes (default: the scenario's D and N);
- ``reactions``: reaction terms Λ of the general class (issue 6), combined with each D on
  the first axis (the "models"); a general scenario (boundary types, advection,
  distributed disturbance, outputs) keeps all its other settings at every point.

Execution: every grid point is a plain, picklable :class:`SweepPoint`; chunks of points are
evaluated by :func:`evaluate_points` through any :class:`concurrent.futures.Executor` —
local processes by default (a ``ProcessPoolExecutor(max_workers=2)`` of spawned workers
that start with single-threaded BLAS, one per core), ``executor="serial"`` in this
process, or any executor given — e.g. a multi-machine engine such as Dask's
(``dask.distributed.Client(...).get_executor()``; install the optional extra
``continuum_ctrl[dask]``), which is not shut down. Executors given by the caller keep
their own BLAS thread counts: export ``OPENBLAS_NUM_THREADS=1`` for their workers to avoid
oversubscribing the cores (small banded problems run several times slower with
competing BLAS threads).

A failure at one grid point (e.g. an eigenvalue solver that does not converge) is recorded
in that point's ``error`` field, and the other points are still evaluated.
"""

from __future__ import annotations

import concurrent.futures as cf
import csv
import json
import math
import multiprocessing
import os
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._json import json_ready as _json_ready
from ._validate import as_matrix2
from .discretize import Chain
from .errors import ParameterError
from .model import FormationNetwork

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes
    from matplotlib.cm import ScalarMappable

    from .scenario import Scenario

__all__ = [
    "DEFAULT_METRICS",
    "METRICS",
    "SweepPoint",
    "SweepResult",
    "evaluate_point",
    "evaluate_points",
    "run_sweep_from_scenario",
    "sweep",
]

METRICS = (
    "decay_rate",
    "stable",
    "hinf_leader",
    "hinf_formation",
    "certified_stable",
    "certified_decay_rate",
    "gamma_leader",
    "gamma_formation",
)
"""What a sweep can record per point.

``decay_rate``
    −max Re λ of the closed-loop chain (symmetric K: banded Cholesky bisection and subspace
    iteration, :func:`~continuum_ctrl.analysis.large.self_adjoint_decay_rate`; otherwise
    eigenvalues, dense up to 400 states and shift-invert beyond).
``stable``
    decay_rate > 0 (numerical).
``hinf_leader``, ``hinf_formation``
    H∞ norms of w → leader error and w → formation error (frequency sweep; ``inf`` when
    unstable).
``certified_stable``
    P = D⁻¹ ⊗ W verified by banded Cholesky (a proof; False means "not proved").
``certified_decay_rate``, ``gamma_leader``, ``gamma_formation``
    The verified decay rate and L2-gain bounds of the natural functional (None when not
    verified).
"""

DEFAULT_METRICS = ("decay_rate", "hinf_leader", "stable")
_DENSE_SPECTRUM_MAX_STATES = 400
_LOG_METRICS = ("hinf_leader", "hinf_formation", "gamma_leader", "gamma_formation")
_NATURAL_METRICS = {"certified_stable", "certified_decay_rate", "gamma_leader", "gamma_formation"}

Matrix2 = tuple[tuple[float, float], tuple[float, float]]


def _as_tuple(m: NDArray[np.float64]) -> Matrix2:
    return ((float(m[0, 0]), float(m[0, 1])), (float(m[1, 0]), float(m[1, 1])))


@dataclass(frozen=True)
class SweepPoint:
    """One grid point as plain data (picklable for any executor).

    Attributes
    ----------
    index : int
        Position in the sweep's flat order.
    diffusion, gain : tuple of tuples
        D and K as 2 × 2 nested tuples.
    n_agents : int
    metrics : tuple of str
        Names from :data:`METRICS`.
    reaction : tuple of tuples
        Λ (2 × 2); zero for the paper's system.
    template : FormationNetwork or None
    """

    index: int
    diffusion: Matrix2
    gain: Matrix2
    n_agents: int
    metrics: tuple[str, ...]
    reaction: Matrix2 = ((0.0, 0.0), (0.0, 0.0))
    template: Any = None
    """A general network (issue 6) whose other settings the point keeps, or None for the
    paper's FormationNetwork(D, K) (Λ = 0) / ParabolicNetwork(D, K, reaction=Λ)."""


def evaluate_point(point: SweepPoint) -> dict[str, Any]:
    """Evaluate one grid point; returns a JSON-ready record (``error`` set on failure)."""
    from .analysis.gains import hinf_norm
    from .analysis.large import (
        natural_bounded_real_certificate,
        natural_decay_rate_certificate,
        natural_stability_certificate,
    )

    t0 = time.perf_counter()
    record: dict[str, Any] = {
        "index": point.index,
        "n_agents": point.n_agents,
        "D": [list(r) for r in point.diffusion],
        "K": [list(r) for r in point.gain],
    }
    if point.template is not None or np.any(point.reaction):
        record["reaction"] = [list(r) for r in point.reaction]
    wanted = set(point.metrics)
    try:
        net = _network(point)
        n = point.n_agents
        decay: float | None = None
        if wanted & {"decay_rate", "stable", "hinf_leader", "hinf_formation"}:
            decay, record["decay_method"] = _decay_rate(net, n)
        if "decay_rate" in wanted:
            record["decay_rate"] = decay
        if "stable" in wanted:
            record["stable"] = bool(decay is not None and decay > 0.0)
        for name, channel in (
            ("hinf_leader", "w->leader_error"),
            ("hinf_formation", "w->formation_error"),
        ):
            if name in wanted:
                record[name] = (
                    hinf_norm(net, n, channel=channel, decay_rate=decay).hinf
                    if channel in net.channels
                    else None  # e.g. no leader error at a Dirichlet leader
                )
        if "certified_stable" in wanted:
            record["certified_stable"] = natural_stability_certificate(net, n).verified
        if "certified_decay_rate" in wanted:
            record["certified_decay_rate"] = natural_decay_rate_certificate(net, n).value
        for name, channel in (
            ("gamma_leader", "w->leader_error"),
            ("gamma_formation", "w->formation_error"),
        ):
            if name in wanted:
                cert = natural_bounded_real_certificate(net, n, channel=channel)
                record[name] = cert.value if cert.verified else None
        record["error"] = None
    except Exception as exc:  # a failure is data: the other grid points go on
        record["error"] = f"{type(exc).__name__}: {exc}"
    record["seconds"] = time.perf_counter() - t0
    return record


def _network(point: SweepPoint) -> FormationNetwork:
    """The point's network: the paper's when Λ = 0 and no template, else a general one."""
    d, k, lam = np.array(point.diffusion), np.array(point.gain), np.array(point.reaction)
    t = point.template
    if t is None:
        if not np.any(lam):
            return FormationNetwork(d, k)
        from .parabolic import ParabolicNetwork

        return ParabolicNetwork(d, k, reaction=lam)
    from .parabolic import ParabolicNetwork

    return ParabolicNetwork(
        d,
        k,
        t.curve if t.curve is not None else t.formation,
        anchor=t.anchor,
        advection=t.advection,
        reaction=lam,
        anchor_boundary=t.anchor_boundary,
        leader_boundary=t.leader_boundary,
        disturbance_location=t.disturbance_location,
        disturbance_profile=t.disturbance_profile if t.disturbance_location != "leader" else None,
        outputs=t.output_specs,
        scheme=t.scheme,
        anchor_leader=t.anchor_leader,
        leader_law=_law(t.leader_law, d, k, lam),
    )


def _law(
    law: Any, d: NDArray[np.float64], k: NDArray[np.float64], lam: NDArray[np.float64]
) -> Any:
    """The template's leader law at this point's D, K, Λ (None: the paper's law (9))."""
    from .leaders import BacksteppingLeader, PILeader

    if law is None:
        return None
    if isinstance(law, PILeader):
        return PILeader(k, law.integral_gain)
    assert isinstance(law, BacksteppingLeader)
    return BacksteppingLeader(d, lam, law.damping)


def _decay_rate(net: FormationNetwork, n: int) -> tuple[float, str]:
    from .analysis.large import self_adjoint_decay_rate
    from .analysis.spectrum import closed_loop_spectrum

    k = net.gain
    if not net.is_paper_case:  # the banded self-adjoint route is the paper chain's
        method = "dense" if 2 * n <= _DENSE_SPECTRUM_MAX_STATES else "shift-invert"
        return closed_loop_spectrum(net, n, method=method).decay_rate, method
    if np.array_equal(k, k.T):
        return self_adjoint_decay_rate(net, n), "self-adjoint (banded Cholesky)"
    method = "dense" if 2 * n <= _DENSE_SPECTRUM_MAX_STATES else "shift-invert"
    return closed_loop_spectrum(net, n, method=method).decay_rate, method


def evaluate_points(points: Sequence[SweepPoint]) -> list[dict[str, Any]]:
    """Evaluate a chunk of grid points (the unit of work sent to an executor)."""
    return [evaluate_point(p) for p in points]


# -- the result ---------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class SweepResult:
    """The records of a sweep, the grid's axes, and how it was run.

    Attributes
    ----------
    records : tuple of dict
        One JSON-ready record per grid point, in flat order (model (D, Λ), N, gain).
    metrics : tuple of str
    k1_values, k2_values : tuple of float or None
        The diagonal-gain axes (``gains=(K1, K2)``), else None.
    gains : tuple of 2 × 2 tuples
        The gains in sweep order (per diffusion and N).
    diffusions : tuple of 2 × 2 tuples
        D of each model on the first axis (the product of the swept D and Λ, D major).
    n_values : tuple of int
    scenario : str
        The scenario's name.
    executor : str
        How it was run.
    seconds : float
        Wall time of the whole sweep.
    """

    records: tuple[dict[str, Any], ...]
    metrics: tuple[str, ...]
    k1_values: tuple[float, ...] | None
    k2_values: tuple[float, ...] | None
    gains: tuple[Matrix2, ...]
    diffusions: tuple[Matrix2, ...]
    n_values: tuple[int, ...]
    scenario: str
    executor: str
    seconds: float
    reactions: tuple[Matrix2, ...] | None = None
    """Λ of each model on the first axis (aligned with :attr:`diffusions`), or None when
    every point has Λ = 0."""

    @property
    def shape(self) -> tuple[int, ...]:
        """(diffusions, N values, K1, K2) for axis sweeps, (diffusions, N values, gains) else."""
        if self.k1_values is not None and self.k2_values is not None:
            return (
                len(self.diffusions),
                len(self.n_values),
                len(self.k1_values),
                len(self.k2_values),
            )
        return (len(self.diffusions), len(self.n_values), len(self.gains))

    def column(self, name: str) -> NDArray[np.float64]:
        """A metric over the flat grid as floats (NaN where missing, 0/1 for booleans)."""
        if name not in self.metrics:
            raise ParameterError(f"`name` must be one of the swept metrics {list(self.metrics)}")
        out = np.full(len(self.records), np.nan)
        for i, rec in enumerate(self.records):
            v = rec.get(name)
            if v is not None:
                out[i] = float(v)
        return out

    def grid(self, name: str, *, diffusion: int = 0, n_index: int = 0) -> NDArray[np.float64]:
        """A metric as a K1 × K2 array (axis sweeps) or per gain, for one D and one N."""
        values = self.column(name).reshape(self.shape)
        return np.asarray(values[diffusion, n_index])

    @property
    def errors(self) -> list[dict[str, Any]]:
        """Records whose evaluation failed."""
        return [r for r in self.records if r.get("error")]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (non-finite numbers become null; ``stable`` says why)."""
        return _json_ready(
            {
                "continuum_ctrl_sweep": 1,
                "scenario": self.scenario,
                "metrics": list(self.metrics),
                "axes": {
                    "k1": None if self.k1_values is None else list(self.k1_values),
                    "k2": None if self.k2_values is None else list(self.k2_values),
                    "D": [[list(r) for r in d] for d in self.diffusions],
                    **(
                        {}
                        if self.reactions is None
                        else {"reaction": [[list(r) for r in m] for m in self.reactions]}
                    ),
                    "n_agents": list(self.n_values),
                },
                "shape": list(self.shape),
                "order": "model (D, or the (D, Λ) pairs of axes.D and axes.reaction), "
                "n_agents, gain (k1 major, k2 minor for axis sweeps)",
                "executor": self.executor,
                "seconds": self.seconds,
                "points": list(self.records),
                "scope": "each point: the chain of n_agents agents (certificates: verified "
                "for that chain only)",
            }
        )

    def to_json(self, path: str | Path) -> Path:
        """Write :meth:`to_dict` as JSON (no NaN/inf); return the path."""
        p = Path(path)
        p.write_text(json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n")
        return p

    def to_csv(self, path: str | Path) -> Path:
        """One row per point: index, N, D and K entries, the metrics, seconds, error."""
        p = Path(path)
        head = ["index", "n_agents", "D11", "D12", "D21", "D22", "K11", "K12", "K21", "K22"]
        lam = self.reactions is not None
        if lam:
            head += ["L11", "L12", "L21", "L22"]
        extra = ["decay_method"] if "decay_method" in _keys(self.records) else []
        fields = [*head, *self.metrics, *extra, "seconds", "error"]
        with p.open("w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(fields)
            for r in self.records:
                d, k = np.asarray(r["D"]).ravel(), np.asarray(r["K"]).ravel()
                row: list[Any] = [r["index"], r["n_agents"], *d.tolist(), *k.tolist()]
                if lam:
                    row += np.asarray(r.get("reaction", np.zeros((2, 2)))).ravel().tolist()
                row += [_csv_value(r.get(m)) for m in (*self.metrics, *extra)]
                row += [f"{r['seconds']:.6g}", r.get("error") or ""]
                writer.writerow(row)
        return p

    def plot(
        self,
        ax: Axes | None = None,
        *,
        metric: str | None = None,
        diffusion: int = 0,
        n_index: int = 0,
    ) -> Axes:
        """The stability/gain map for one D and one N; returns the Axes.

        Axis sweeps: the metric (default ``hinf_leader`` if swept, log colour scale for
        gains) over the K1 × K2 grid, unstable points hatched grey, and the PDE stability
        boundary k = −1 of each axis (DESIGN.md §2) dashed. Gain lists: a scatter over
        (K11, K22), unstable points as crosses.
        """
        import matplotlib.pyplot as plt
        from matplotlib.colors import LogNorm
        from matplotlib.lines import Line2D
        from matplotlib.patches import Patch

        if ax is None:
            _, ax = plt.subplots(figsize=(6.0, 4.8))
        if metric is None:
            preferred = [m for m in ("hinf_leader", "gamma_leader") if m in self.metrics]
            others = [m for m in self.metrics if m != "stable"]
            metric = (preferred or others or list(self.metrics))[0]
        values = self.grid(metric, diffusion=diffusion, n_index=n_index)
        stable = self._stable_grid(diffusion, n_index)
        shown = np.where(stable & np.isfinite(values), values, np.nan)
        finite = shown[np.isfinite(shown)]
        use_log = metric in _LOG_METRICS and finite.size > 0 and bool(np.all(finite > 0))
        norm = LogNorm(vmin=finite.min(), vmax=finite.max()) if use_log else None
        n = self.n_values[n_index]
        d = np.asarray(self.diffusions[diffusion])
        mesh: ScalarMappable
        if self.k1_values is not None and self.k2_values is not None:
            k1, k2 = np.asarray(self.k1_values), np.asarray(self.k2_values)
            mesh = ax.pcolormesh(
                _edges(k1), _edges(k2), np.ma.masked_invalid(shown.T), norm=norm, shading="flat"
            )
            unstable = np.where(~stable, 1.0, np.nan).T
            if np.any(~stable):
                ax.pcolor(
                    _edges(k1),
                    _edges(k2),
                    np.ma.masked_invalid(unstable),
                    hatch="xx",
                    cmap="Greys",
                    vmin=0.0,
                    vmax=2.0,
                    edgecolor="0.4",
                    linewidth=0.0,
                )
            handles: list[Artist] = [
                Patch(facecolor="0.75", edgecolor="0.4", hatch="xx", label="unstable (chain)")
            ]
            if self.reactions is None:  # k = −1 is the paper system's boundary (DESIGN §2)
                for line in (ax.axvline, ax.axhline):
                    line(-1.0, color="k", linestyle="--", linewidth=1.0)
                handles.insert(
                    0,
                    Line2D(
                        [], [], color="k", linestyle="--", label="k = −1 (PDE stability boundary)"
                    ),
                )
            ax.set_xlabel("k1 (K = diag(k1, k2))")
            ax.set_ylabel("k2")
            ax.legend(handles=handles, loc="upper right", fontsize="small")
        else:
            ks = np.array([np.asarray(g) for g in self.gains])
            mesh = ax.scatter(ks[stable, 0, 0], ks[stable, 1, 1], c=values[stable], norm=norm)
            ax.scatter(ks[~stable, 0, 0], ks[~stable, 1, 1], marker="x", c="k", label="unstable")
            ax.set_xlabel("K11")
            ax.set_ylabel("K22")
            if np.any(~stable):
                ax.legend(loc="upper right", fontsize="small")
        fig = ax.get_figure(root=True)
        assert fig is not None
        fig.colorbar(mesh, ax=ax, label=metric)
        lam_text = (
            ""
            if self.reactions is None
            else f", Λ = {np.round(np.asarray(self.reactions[diffusion]), 6).tolist()}"
        )
        ax.set_title(
            f"{metric}, chain of N = {n}, D = {np.round(d, 6).tolist()}{lam_text}",
            fontsize="medium",
        )
        return ax

    def _stable_grid(self, diffusion: int, n_index: int) -> NDArray[np.bool_]:
        if "stable" in self.metrics:
            s = self.grid("stable", diffusion=diffusion, n_index=n_index)
            return np.asarray(s == 1.0)
        if "decay_rate" in self.metrics:
            return np.asarray(self.grid("decay_rate", diffusion=diffusion, n_index=n_index) > 0)
        for m in ("hinf_leader", "hinf_formation"):
            if m in self.metrics:
                return np.asarray(np.isfinite(self.grid(m, diffusion=diffusion, n_index=n_index)))
        return np.ones(self.shape[2:], dtype=bool)


def _keys(records: Sequence[dict[str, Any]]) -> set[str]:
    out: set[str] = set()
    for r in records:
        out.update(r)
    return out


def _csv_value(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v) if np.isfinite(v) else ("inf" if v > 0 else "-inf" if v < 0 else "nan")
    return str(v)


def _edges(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Cell edges around sorted centres (midpoints; half a step beyond the ends)."""
    if x.size == 1:
        return np.array([x[0] - 0.5, x[0] + 0.5])
    mid = 0.5 * (x[1:] + x[:-1])
    return np.concatenate([[2 * x[0] - mid[0]], mid, [2 * x[-1] - mid[-1]]])


# -- building and running the grid ---------------------------------------------------------
def _axis(name: str, values: ArrayLike) -> tuple[float, ...]:
    arr = np.asarray(values, dtype=float) if not isinstance(values, str) else None
    if arr is None or arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
        raise ParameterError(
            f"`{name}` must be a non-empty 1-D sequence of finite numbers, got {values!r}"
        )
    return tuple(float(v) for v in arr)


def _gains(
    gains: Any, default: NDArray[np.float64]
) -> tuple[tuple[Matrix2, ...], tuple[float, ...] | None, tuple[float, ...] | None]:
    if gains is None:
        return (_as_tuple(default),), None, None
    if isinstance(gains, tuple):
        if len(gains) != 2:
            raise ParameterError(
                "`gains` as a tuple must be (K1_values, K2_values), two 1-D sequences; "
                f"got a tuple of length {len(gains)}"
            )
        k1, k2 = _axis("gains[0]", gains[0]), _axis("gains[1]", gains[1])
        grid = tuple(_as_tuple(np.diag([a, b])) for a in k1 for b in k2)
        return grid, k1, k2
    if isinstance(gains, (list, np.ndarray)) and len(gains) > 0:
        out = []
        for i, g in enumerate(gains):
            try:
                out.append(_as_tuple(as_matrix2(f"gains[{i}]", g)))
            except ParameterError:
                raise
            except (TypeError, ValueError) as exc:
                raise ParameterError(f"`gains[{i}]` must be two numbers or 2×2: {exc}") from exc
        return tuple(out), None, None
    raise ParameterError(
        "`gains` must be None, a tuple (K1_values, K2_values) or a non-empty list of gains, "
        f"got {gains!r}"
    )


def _diffusions(diffusions: Any, default: NDArray[np.float64]) -> tuple[Matrix2, ...]:
    if diffusions is None:
        return (_as_tuple(default),)
    if not isinstance(diffusions, (list, tuple, np.ndarray)) or len(diffusions) == 0:
        raise ParameterError(f"`diffusions` must be a non-empty list of D, got {diffusions!r}")
    out = []
    for i, d in enumerate(diffusions):
        try:
            net = FormationNetwork(d, np.zeros((2, 2)))
        except ParameterError as exc:
            raise ParameterError(f"`diffusions[{i}]`: {exc}") from exc
        out.append(_as_tuple(net.diffusion))
    return tuple(out)


def _reactions(reactions: Any, default: NDArray[np.float64]) -> tuple[Matrix2, ...]:
    if reactions is None:
        return (_as_tuple(np.asarray(default, dtype=float)),)
    if not isinstance(reactions, (list, tuple)) or len(reactions) == 0:
        raise ParameterError(
            f"`reactions` must be a non-empty list of Λ (two numbers or 2 × 2 each), got "
            f"{reactions!r}"
        )
    out = []
    for i, lam in enumerate(reactions):
        try:
            out.append(_as_tuple(as_matrix2(f"reactions[{i}]", lam)))
        except ParameterError as exc:
            raise ParameterError(f"`reactions[{i}]`: {exc}") from exc
    return tuple(out)


def _sizes(n_agents: Any, default: int) -> tuple[int, ...]:
    if n_agents is None:
        return (default,)
    values = [n_agents] if isinstance(n_agents, (int, np.integer)) else list(n_agents)
    if not values:
        raise ParameterError("`n_agents` must be an integer or a non-empty list of integers")
    out = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
            raise ParameterError(f"`n_agents` must be integers, got {v!r}")
        out.append(Chain(int(v)).n_agents)
    return tuple(out)


def _metrics(metrics: Any) -> tuple[str, ...]:
    if isinstance(metrics, str):
        metrics = (metrics,)
    out = tuple(metrics)
    bad = [m for m in out if m not in METRICS]
    if bad or not out:
        raise ParameterError(f"`metrics` must be a non-empty subset of {list(METRICS)}, got {out}")
    return out


_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


@contextmanager
def _single_threaded_children() -> Iterator[None]:
    """Spawned workers start with one BLAS thread each (unless the caller chose a count).

    BLAS reads these variables when it is loaded, so they must be in the environment the
    child process starts with; the parent's environment is restored afterwards.
    """
    added = [v for v in _THREAD_VARIABLES if v not in os.environ]
    for v in added:
        os.environ[v] = "1"
    try:
        yield
    finally:
        for v in added:
            os.environ.pop(v, None)


Progress = Callable[[str, int, int], None]


def _run(
    points: list[SweepPoint],
    executor: Any,
    chunksize: int | None,
    progress: Progress | None = None,
) -> tuple[list[dict[str, Any]], str]:
    if executor is None:
        workers = 2
    elif executor == "serial":
        workers = 1
    elif isinstance(executor, cf.Executor):
        workers = 4
    else:
        raise ParameterError(
            "`executor` must be None (local processes), 'serial' or a "
            f"concurrent.futures.Executor, got {executor!r}"
        )
    if chunksize is None:
        chunksize = max(1, math.ceil(len(points) / (4 * workers)))
    elif isinstance(chunksize, bool) or not isinstance(chunksize, int) or chunksize < 1:
        raise ParameterError(f"`chunksize` must be an integer >= 1, got {chunksize!r}")
    chunks = [points[i : i + chunksize] for i in range(0, len(points), chunksize)]
    total = len(points)

    def report(count: int) -> None:
        if progress is not None:
            progress(f"{count}/{total} grid points", count, total)

    report(0)
    done: list[list[dict[str, Any]]] = []
    if executor == "serial":
        for c in chunks:
            done.append(evaluate_points(c))
            report(sum(len(d) for d in done))
        how = "serial"
    elif executor is None:
        with (
            _single_threaded_children(),
            cf.ProcessPoolExecutor(
                max_workers=2, mp_context=multiprocessing.get_context("spawn")
            ) as pool,
        ):
            done = _collect([pool.submit(evaluate_points, c) for c in chunks], report)
        how = "ProcessPoolExecutor(max_workers=2, spawn, single-threaded BLAS)"
    else:
        done = _collect([executor.submit(evaluate_points, c) for c in chunks], report)
        how = type(executor).__name__
    records = [r for chunk in done for r in chunk]
    records.sort(key=lambda r: int(r["index"]))
    return records, how


def _collect(
    futures: list[cf.Future[list[dict[str, Any]]]], report: Callable[[int], None]
) -> list[list[dict[str, Any]]]:
    """Results of the futures as they complete (reporting the count of points done)."""
    done: list[list[dict[str, Any]]] = []
    count = 0
    for fut in cf.as_completed(futures):
        chunk = fut.result()
        done.append(chunk)
        count += len(chunk)
        report(count)
    return done


def sweep(
    scenario: Scenario,
    *,
    gains: Any = None,
    diffusions: Any = None,
    reactions: Any = None,
    n_agents: int | Sequence[int] | None = None,
    metrics: Sequence[str] = DEFAULT_METRICS,
    executor: Any = None,
    chunksize: int | None = None,
    progress: Progress | None = None,
) -> SweepResult:
    """Evaluate the closed loop over a grid of gains, diffusions and sizes.

    Parameters
    ----------
    scenario : Scenario
        Supplies the defaults (its K, D and N) and the name.
    gains : tuple (K1_values, K2_values) or list of gains, optional
        A tuple of two 1-D sequences sweeps K = diag(k1, k2) over K1 × K2; a list gives the
        gains themselves (two numbers or 2 × 2 each). Default: the scenario's K.
    diffusions : list of D, optional
        Default: the scenario's D.
    reactions : list of Λ, optional
        Reaction terms (two numbers or 2 × 2 each; issue 6): each D is combined with each
        Λ on the first axis. Default: the scenario's Λ (zero for the paper's system).
    n_agents : int or list of int, optional
        Default: the scenario's N.
    metrics : sequence of str
        Names from :data:`METRICS`.
    executor : None, "serial" or concurrent.futures.Executor
        None: a local ``ProcessPoolExecutor(max_workers=2)``, created and shut down here.
        Any other executor (e.g. ``dask.distributed.Client().get_executor()``) is used as
        given and left running.
    chunksize : int, optional
        Points per task (default: about four tasks per worker).
    progress : callable, optional
        ``progress(message, done, total)`` after every finished chunk (points done of all).

    Returns
    -------
    SweepResult
    """
    net = scenario.network
    # a general network keeps its boundary types, advection, disturbance and outputs at
    # every point; only D, K (and Λ) change
    template = None if net.is_paper_case else net
    from .leaders import BacksteppingLeader

    if isinstance(getattr(net, "leader_law", None), BacksteppingLeader) and gains is not None:
        zero = _gains(gains, net.gain)[0] == (((0.0, 0.0), (0.0, 0.0)),)
        if not zero:
            raise ParameterError(
                "`gains`: the backstepping law has no K to sweep (its gains are the kernel's); "
                "sweep `diffusions`, `reactions` or `n_agents` instead"
            )
    grid, k1, k2 = _gains(gains, net.gain)
    ds = _diffusions(diffusions, net.diffusion)
    default_lam = getattr(net, "reaction", np.zeros((2, 2)))
    lams = _reactions(reactions, default_lam)
    models = [(d, lam) for d in ds for lam in lams]
    ns = _sizes(n_agents, scenario.n_agents)
    wanted = _metrics(metrics)
    general = template is not None or any(np.any(np.asarray(lam)) for lam in lams)
    natural = sorted(set(wanted) & _NATURAL_METRICS)
    if general and natural:
        raise ParameterError(
            f"`metrics` {natural} use the paper chain's O(N) natural functional D⁻¹ ⊗ W, "
            "which does not apply to this scenario (reaction, boundary types, disturbance "
            "location, outputs, scheme or leader law); use decay_rate, stable, hinf_*"
        )
    for d, lam in models:  # refuse axes the scenario cannot take before any work
        try:
            _network(SweepPoint(0, d, grid[0], ns[0], wanted, lam, template))
        except ParameterError as exc:
            raise ParameterError(
                f"sweep point D = {np.asarray(d).tolist()}, Λ = {np.asarray(lam).tolist()}: {exc}"
            ) from exc
    points = [
        SweepPoint(i, d, k, n, wanted, lam, template)
        for i, ((d, lam), n, k) in enumerate((m, n, k) for m in models for n in ns for k in grid)
    ]
    t0 = time.perf_counter()
    records, how = _run(points, executor, chunksize, progress)
    return SweepResult(
        records=tuple(records),
        metrics=wanted,
        k1_values=k1,
        k2_values=k2,
        gains=grid,
        diffusions=tuple(d for d, _ in models),
        n_values=ns,
        scenario=scenario.name,
        executor=how,
        seconds=time.perf_counter() - t0,
        reactions=tuple(lam for _, lam in models) if general else None,
    )


def run_sweep_from_scenario(
    path: str | Path,
    *,
    k1: ArrayLike,
    k2: ArrayLike,
    out_dir: str | Path,
    executor: Any = None,
    diffusions: Any = None,
    reactions: Any = None,
    n_agents: int | Sequence[int] | None = None,
    metrics: Sequence[str] = DEFAULT_METRICS,
    progress: Progress | None = None,
) -> SweepResult:
    """Read a scenario file, sweep K = diag(k1, k2) over k1 × k2, write the map.

    Writes ``sweep.csv``, ``sweep.json`` and ``sweep.png`` (the map for the first D and N)
    under ``out_dir`` (created if needed) and returns the result. This is what
    ``continuum-ctrl sweep`` calls; ``progress`` is passed to :func:`sweep`.
    """
    import matplotlib.pyplot as plt

    from .scenario import Scenario

    scenario = Scenario.from_toml(path)
    result = sweep(
        scenario,
        gains=(k1, k2),
        diffusions=diffusions,
        reactions=reactions,
        n_agents=n_agents,
        metrics=metrics,
        executor=executor,
        progress=progress,
    )
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    result.to_csv(out / "sweep.csv")
    result.to_json(out / "sweep.json")
    ax = result.plot()
    fig = ax.get_figure(root=True)
    assert fig is not None
    fig.savefig(out / "sweep.png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    return result
