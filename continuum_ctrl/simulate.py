r"""Time responses of the N-agent chain under the leader law (9).

The chain is integrated in the error coordinates :math:`y = x - \bar x` of (10)–(13),

.. math::

    \dot y = (A - B K C_{\mathrm{leader}})\,y + B\,w(t)
              + E\,(p_{\mathrm{anchor}} - \bar x(0)) + r,

where r = 0 for straight lines and, for a curved formation (issue 7), the chain's residual
:math:`r = A\bar x_h + E\bar x(0) + B\bar x'(1)` on the curve
(:meth:`~continuum_ctrl.parabolic.ParabolicNetwork.chain_residual`): finite differences are
exact only on lines, so the chain settles O(h²) away from the curve, and that true error
is what is reported. Positions are returned as :math:`x_i = \bar x(\theta_i) + y_i`. Two methods
(``method=``, a name or an integrator class, as in ``scipy.integrate.solve_ivp``):

``"exact"``
    matrix exponentials with the disturbance interpolated by a degree-5 polynomial on each
    output interval (exact for piecewise-polynomial w); dense, for small N.
``"radau"``
    adaptive Radau IIA(5) with banded LU, O(N) per step, L-stable (no ringing on rough
    initial data); for large N.

``"auto"`` (default) picks ``"exact"`` up to :data:`EXACT_MAX_STATES` states.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import as_float_array, as_int, as_positive_float
from .discretize import Chain
from .disturbances import (
    Disturbance,
    NoDisturbance,
    SampledDisturbance,
    evaluate_disturbance,
)
from .errors import ParameterError, SimulationError
from .integrators import METHODS, IntegrationStats, LinearIntegrator
from .model import FormationNetwork

if TYPE_CHECKING:
    import control

__all__ = [
    "EXACT_MAX_STATES",
    "MAX_RESULT_BYTES",
    "SimulationResult",
    "gaussian_positions",
    "simulate",
]

FloatArray = NDArray[np.float64]

EXACT_MAX_STATES = 400
"""``method="auto"`` uses matrix exponentials up to this many states (N = 200 agents);
beyond it Radau is faster (measured in benchmarks/bench_simulate.py)."""

MAX_RESULT_BYTES = 4 * 2**30
"""Largest positions array (T × N × 2 floats) a simulation will allocate by default."""


def gaussian_positions(
    n_agents: int, *, seed: int | None = 0, mean: float = 0.0, std: float = 1.0
) -> FloatArray:
    """Initial positions drawn from N(mean, std²) per agent and coordinate (the paper's §5).

    Returns an array of shape (N, 2) from ``numpy.random.default_rng(seed)``.
    """
    chain = Chain(n_agents)
    if seed is not None:
        seed = as_int("seed", seed, minimum=0)
    std = as_positive_float("std", std, allow_zero=True)
    mean_f = float(as_float_array("mean", mean))
    rng = np.random.default_rng(seed)
    return mean_f + std * rng.standard_normal((chain.n_agents, 2))


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """A simulated swarm: time, every agent's position, the leader error and the L2 error.

    Attributes
    ----------
    time : ndarray (T,)
    theta : ndarray (N,)
        Agent indices θ_i = i/N (the anchor θ = 0 is not included).
    positions : ndarray (T, N, 2)
        x_i(t) for every agent, the leader last.
    leader_error : ndarray (T, 2)
        x_N(t) − x̄(1).
    formation_error : ndarray (T,)
        ‖y(t)‖ = (Σ_i W_i |x_i − x̄(θ_i)|²)^{1/2}, the discrete L2[0, 1] norm of the error.
    disturbance : ndarray (T, 2)
        w(t) at the output times.
    target : ndarray (N, 2)
        x̄(θ_i).
    anchor : ndarray (2,)
    stats : IntegrationStats
    """

    time: FloatArray
    theta: FloatArray
    positions: FloatArray
    leader_error: FloatArray
    formation_error: FloatArray
    disturbance: FloatArray
    target: FloatArray
    anchor: FloatArray
    network: FormationNetwork
    stats: IntegrationStats = field(compare=False)

    @property
    def n_agents(self) -> int:
        return int(self.theta.size)

    @property
    def errors(self) -> FloatArray:
        """x_i(t) − x̄(θ_i), shape (T, N, 2)."""
        return self.positions - self.target

    def to_time_response(self) -> control.TimeResponseData:
        """The leader error and L2 error as a python-control ``TimeResponseData`` (inputs w)."""
        import control

        outputs = np.vstack([self.leader_error.T, self.formation_error[None, :]])
        return control.TimeResponseData(
            self.time,
            outputs,
            inputs=self.disturbance.T,
            output_labels=["leader_error[0]", "leader_error[1]", "formation_error"],
            input_labels=["w[0]", "w[1]"],
            sysname="chain",
            title=f"chain of {self.n_agents} agents",
        )

    def plot(self, ax: Any = None) -> Any:
        """Plot the formation error ‖y(t)‖ and |leader error| against time; returns the Axes."""
        from .plotting import plot_errors

        return plot_errors(self, ax=ax)

    def to_dict(self) -> dict[str, Any]:
        """Summary numbers, JSON-ready (the full trajectories are left out)."""
        return {
            "n_agents": self.n_agents,
            "t_initial": float(self.time[0]),
            "t_final": float(self.time[-1]),
            "samples": int(self.time.size),
            "formation_error_initial": float(self.formation_error[0]),
            "formation_error_final": float(self.formation_error[-1]),
            "leader_error_final": self.leader_error[-1].tolist(),
            "network": self.network.to_dict(),
            "integration": self.stats.to_dict(),
        }


def _check_equilibrium(network: FormationNetwork) -> None:
    """Refuse a target x̄ that is not an equilibrium of a general network (issue 6).

    The simulation integrates the error y = x − x̄, which obeys the error PDE only when x̄
    solves the PDE and the uncontrolled end conditions
    (:meth:`continuum_ctrl.parabolic.ParabolicNetwork.equilibrium_residual`).
    """
    residual = getattr(network, "equilibrium_residual", None)
    if residual is None:
        return
    r = float(residual())
    curve = getattr(network, "curve", None)
    if curve is not None:
        kind = getattr(network, "anchor_boundary", None)
        if r > 1e-12 * max(1.0, curve.size()):
            raise ParameterError(
                f"the {curve.family!r} formation (`formation.family`) is not an equilibrium "
                f"with `anchor.boundary` = {getattr(kind, 'kind', '?')!r} "
                f"(residual "
                f"{r:.3g}: a free/Robin anchor needs x̄'(0) = R0 x̄(0)); use a Dirichlet "
                "anchor at x̄(0)"
            )
        return
    scale = max(1.0, float(np.abs(network.formation.coefficients).max()))
    if r > 1e-12 * scale:
        raise ParameterError(
            f"`formation.coefficients` = {network.formation.coefficients.tolist()} is not an "
            f"equilibrium of this network (residual {r:.3g}: B x̄' + Λ x̄ ≠ 0, or a free/Robin "
            "anchor's condition fails), so the error coordinates do not apply; use the "
            "rendezvous [[0, 0], [0, 0]] or a formation the network can hold"
        )


def _check_time(time: ArrayLike) -> FloatArray:
    t = as_float_array("time", time)
    if t.ndim != 1 or t.size < 2:
        raise ParameterError(
            f"`time` must be a 1-D array of at least 2 times, got shape {t.shape}"
        )
    if np.any(np.diff(t) <= 0):
        k = int(np.nonzero(np.diff(t) <= 0)[0][0])
        raise ParameterError(
            f"`time` must be strictly increasing, but time[{k + 1}] = {t[k + 1]} <= "
            f"time[{k}] = {t[k]}"
        )
    return t


def _resolve_method(method: str | type[LinearIntegrator], n_states: int) -> type[LinearIntegrator]:
    if isinstance(method, type) and issubclass(method, LinearIntegrator):
        return method
    if method == "auto":
        return METHODS["exact" if n_states <= EXACT_MAX_STATES else "radau"]
    if not isinstance(method, str) or method not in METHODS:
        raise ParameterError(
            f"`method` must be 'auto', one of {sorted(METHODS)} or a LinearIntegrator class, "
            f"got {method!r}"
        )
    return METHODS[method]


def simulate(
    network: FormationNetwork,
    n_agents: int | Chain,
    time: ArrayLike,
    *,
    x0: ArrayLike,
    disturbance: Disturbance | Callable[[FloatArray], ArrayLike] | ArrayLike | None = None,
    method: str | type[LinearIntegrator] = "auto",
    rtol: float = 1e-7,
    atol: float | None = None,
    max_result_bytes: int = MAX_RESULT_BYTES,
    **options: Any,
) -> SimulationResult:
    """Simulate the N-agent chain under the leader law (9) with a boundary disturbance.

    Parameters
    ----------
    network : FormationNetwork
        D, K, the target formation and the anchor.
    n_agents : int or Chain
        Number of agents N ≥ 2 (the leader included, the anchor not).
    time : array_like (T,)
        Strictly increasing output times.
    x0 : array_like (N, 2)
        Initial positions of the agents (see :func:`gaussian_positions`).
    disturbance : callable, Disturbance, array_like (T, 2) or None
        w(t): a callable returning shape (2,) (or (T, 2) for an array of times), or samples
        at ``time`` joined by straight lines. None means w = 0.
    method : {"auto", "exact", "radau"} or LinearIntegrator subclass
    rtol, atol : float
        Tolerances of the adaptive method (``atol`` defaults to ``rtol`` times the largest
        initial error, at least ``rtol``).
    max_result_bytes : int
        Refuse to allocate a positions array larger than this.
    **options
        Passed to the integrator (``degree`` for "exact"; ``max_steps``, ``first_step`` for
        "radau").

    Returns
    -------
    SimulationResult
    """
    if not isinstance(network, FormationNetwork):
        raise ParameterError(f"`network` must be a FormationNetwork, got {type(network).__name__}")
    chain = n_agents if isinstance(n_agents, Chain) else Chain(n_agents)
    ops = network.operators(chain)
    _check_equilibrium(network)
    n = ops.n_nodes  # the agents that move: N for the paper's chain
    t = _check_time(time)
    need = t.size * n * 2 * 8
    if need > max_result_bytes:
        raise ParameterError(
            f"storing {t.size} samples of {n} agents needs {need / 2**30:.1f} GiB, above "
            f"`max_result_bytes` = {max_result_bytes / 2**30:.1f} GiB; use fewer samples in `time`"
        )
    x0_arr = as_float_array("x0", x0)
    if x0_arr.shape != (n, 2):
        what = "n_agents" if n == chain.n_agents else "moving agents"
        raise ParameterError(f"`x0` must have shape ({what}, 2) = ({n}, 2), got {x0_arr.shape}")
    rtol = as_positive_float("rtol", rtol)

    if disturbance is None:
        w: Callable[[FloatArray], ArrayLike] = NoDisturbance()
    elif callable(disturbance):
        w = disturbance
    else:
        try:
            w = SampledDisturbance(t, disturbance)
        except ParameterError as exc:
            raise ParameterError(f"`disturbance` samples: {exc}") from exc
    w_out = evaluate_disturbance(w, t)  # validates shape and finiteness once, up front
    breakpoints = w.breakpoints() if isinstance(w, Disturbance) else np.empty(0)
    jumps = w.jumps() if isinstance(w, Disturbance) else np.empty(0)

    target = network.formation.position(ops.theta)
    y0 = ops.join(x0_arr - target)
    a_cl = ops.closed_loop_A(network.gain)
    anchor_forcing = ops.E @ network.anchor_offset
    residual = getattr(network, "chain_residual", None)
    curve_forcing = None if residual is None else residual(chain)
    if curve_forcing is not None:  # a curve is not an exact equilibrium of the chain
        anchor_forcing = anchor_forcing + curve_forcing
    g = np.column_stack([ops.B_w, anchor_forcing])
    leader_is_state = ops.nodes[-1] == chain.n_agents  # a Dirichlet leader sits at x̄(1)
    # reported agents: the moving ones, plus a Dirichlet leader placed at x̄(1)
    theta_out = np.asarray(ops.theta) if leader_is_state else np.append(ops.theta, 1.0)
    target_out = network.formation.position(theta_out)

    def inputs(ts: FloatArray) -> FloatArray:
        vals = evaluate_disturbance(w, ts)
        return np.column_stack([vals, np.ones(ts.size)])

    if atol is None:
        atol = rtol * max(1.0, float(np.abs(y0).max(initial=0.0)))
    atol = as_positive_float("atol", atol)
    cls = _resolve_method(method, ops.n_states)
    try:
        integrator = cls(a_cl, g, rtol=rtol, atol=atol, **options)
    except TypeError as exc:
        raise ParameterError(f"bad integrator option for method {cls.name!r}: {exc}") from exc

    positions = np.empty((t.size, theta_out.size, 2))
    leader = np.empty((t.size, 2))
    l2 = np.empty(t.size)
    wts = ops.weights

    def record(k: int, y: FloatArray) -> None:
        if not np.isfinite(y).all():  # never hand back a silent NaN or inf
            raise SimulationError(
                f"{cls.name}: the state is not finite at t = {t[k]:.6g}; the time span or "
                "the step is beyond what float64 resolves (try method='radau' or a shorter "
                "`time`)"
            )
        err = ops.split(y)
        positions[k, :n] = err + target
        if not leader_is_state:
            positions[k, n:] = target_out[n:]
        leader[k] = err[-1] if leader_is_state else 0.0
        l2[k] = np.sqrt(np.dot(wts, np.einsum("ij,ij->i", err, err)))

    stats = integrator.integrate(
        y0, t, inputs, breakpoints=breakpoints, jumps=jumps, record=record
    )
    return SimulationResult(
        time=t,
        theta=theta_out,
        positions=positions,
        leader_error=leader,
        formation_error=l2,
        disturbance=w_out,
        target=target_out,
        anchor=np.array(network.anchor),
        network=network,
        stats=stats,
    )
