r"""Frequency responses and H∞ norms of the closed-loop channels.

Channels of the closed loop (input w = (w[0], w[1])):

``"w->leader_error"``
    :math:`H(s) = C_{\mathrm{leader}} (sI - A_{cl})^{-1} B`, 2 × 2.
``"w->formation_error"``
    :math:`H(s) = (I \otimes W^{1/2}) (sI - A_{cl})^{-1} B`, 2N × 2; its largest singular
    value is the gain from w to the discrete L2[0, 1] norm of the error.

Each frequency costs one banded complex factorisation and two solves, O(N). The H∞ norm
is located by a logarithmic sweep that spans the chain's time scales (and ω = 0), then
refined by bounded scalar optimisation around the best sample. Every evaluated
:math:`\sigma_{\max}(H(j\omega))` is a lower bound of the H∞ norm; the reported value is the
largest one found, and certified upper bounds come from the LMIs (:mod:`.lmi`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize_scalar

from .._linalg import ShiftedSolverFactory
from ..discretize import Chain
from ..errors import ParameterError
from ..model import FormationNetwork
from .robin import robin_hinf_l2, robin_hinf_leader

if TYPE_CHECKING:
    import control

__all__ = [
    "CHANNELS",
    "ChannelOperator",
    "GainResult",
    "channel_operator",
    "frequency_response",
    "hinf_norm",
]

CHANNELS = ("w->leader_error", "w->formation_error")


@dataclass(frozen=True)
class ChannelOperator:
    """(A, B, C) of one closed-loop channel, sparse A and C."""

    name: str
    A: Any
    B: NDArray[np.float64]
    C: Any
    output_labels: tuple[str, ...]
    n_agents: int


def channel_operator(
    network: FormationNetwork, n_agents: int | Chain, channel: str
) -> ChannelOperator:
    """The closed-loop (A, B, C) of ``channel`` (one of ``network.channels``).

    B is the disturbance column (the leader's flux, or b(θ) for a distributed w) and C
    the output's matrix; the operators come from ``network.operators``.
    """
    out = network.output(channel)
    ops = network.operators(n_agents)
    a = ops.closed_loop_A(network.gain)
    c = ops.output_matrix(out)
    if out.kind == "leader_error":
        labels: tuple[str, ...] = ("leader_error[0]", "leader_error[1]")
    elif out.kind == "formation_error":
        labels = tuple(f"z[{i}]" for i in range(c.shape[0]))
    else:
        labels = (f"{out.name}[0]", f"{out.name}[1]")
    return ChannelOperator(channel, a, np.array(ops.B_w), c, labels, ops.chain.n_agents)


class _Evaluator:
    """σ_max(H(jω)) and H(jω) with one shifted factorisation per frequency."""

    def __init__(self, op: ChannelOperator) -> None:
        self.op = op
        self.factory = ShiftedSolverFactory(op.A)
        perm = self.factory.perm
        self.B = op.B[perm]
        self._B_complex = np.asfortranarray(self.B, dtype=complex)  # no copy per solve
        self.C = op.C.tocsc()[:, perm]
        self.count = 0

    def response(self, omega: float) -> NDArray[np.complex128]:
        solve = self.factory.factor(complex(0.0, omega) if omega != 0.0 else 0.0)
        x = np.asarray(solve(self._B_complex if omega != 0.0 else self.B))  # one LAPACK call
        if x.ndim == 1:
            x = x[:, None]
        self.count += 1
        return np.asarray(self.C @ x, dtype=complex)

    def sigma_max(self, omega: float) -> float:
        h = self.response(omega)
        return float(np.linalg.svd(h, compute_uv=False)[0])


def frequency_response(
    network: FormationNetwork,
    n_agents: int | Chain,
    omega: ArrayLike,
    *,
    channel: str = "w->leader_error",
    reduce: bool | None = None,
) -> control.FrequencyResponseData:
    """The channel's frequency response as a python-control ``FrequencyResponseData``.

    Parameters
    ----------
    omega : array_like
        Frequencies in rad/s (≥ 0).
    channel : str
        One of ``network.channels`` (:data:`CHANNELS` for the paper's network).
    reduce : bool, optional
        For the 2N-output formation-error channel, return the 2 × 2 factor R of
        H(jω) = Q R instead (same singular values, so the same gains; phases are not those
        of individual outputs). Default: reduce when 2N > 64.
    """
    import control

    w = np.atleast_1d(np.asarray(omega, dtype=float))
    if w.ndim != 1 or np.any(~np.isfinite(w)) or np.any(w < 0):
        raise ParameterError("`omega` must be a 1-D array of finite frequencies >= 0")
    op = channel_operator(network, n_agents, channel)
    ev = _Evaluator(op)
    p = len(op.output_labels)
    if reduce is None:
        reduce = p > 64
    if reduce and p > 2:
        data = np.empty((2, 2, w.size), dtype=complex)
        for i, om in enumerate(w):
            data[:, :, i] = np.linalg.qr(ev.response(float(om)), mode="r")
        outputs = [f"{channel.split('->')[1]}_R[{i}]" for i in range(2)]
    else:
        data = np.empty((p, 2, w.size), dtype=complex)
        for i, om in enumerate(w):
            data[:, :, i] = ev.response(float(om))
        outputs = list(op.output_labels)
    return control.FrequencyResponseData(
        data, w, inputs=["w[0]", "w[1]"], outputs=outputs, name=channel
    )


@dataclass(frozen=True)
class GainResult:
    """The H∞ norm of one channel, where it peaks, and the analytic value if known."""

    channel: str
    hinf: float
    peak_frequency: float | None
    analytic: float | None
    status: str
    n_evaluations: int
    n_agents: int

    def to_dict(self) -> dict[str, Any]:
        return {
            "hinf": None if not np.isfinite(self.hinf) else self.hinf,
            "peak_frequency": self.peak_frequency,
            "analytic": self.analytic,
            "status": self.status,
            "n_evaluations": self.n_evaluations,
        }


def analytic_gain(network: FormationNetwork, channel: str) -> float | None:
    """Continuum H∞ of the channel for diagonal D, K: max over axes of 1/(1+k) or 1/(√3(1+k)).

    Beyond the paper's case: :func:`continuum_ctrl.analysis.closed_form.analytic_hinf`
    (the DC gain of the two-point BVP where the peak provably sits at ω = 0).
    """
    if getattr(network, "leader_law", None) is not None:
        return None  # no closed form for the PI / backstepping loops here
    if not network.is_paper_case:
        from .closed_form import analytic_hinf

        return analytic_hinf(network, channel)
    d, k = network.diffusion, network.gain
    if np.any(d != np.diag(np.diag(d))) or np.any(k != np.diag(np.diag(k))):
        return None
    ks = np.diag(k)
    f = robin_hinf_leader if channel == "w->leader_error" else robin_hinf_l2
    return float(max(f(float(kk)) for kk in ks))


def hinf_norm(
    network: FormationNetwork,
    n_agents: int | Chain,
    *,
    channel: str = "w->leader_error",
    decay_rate: float | None = None,
    points: int = 97,
) -> GainResult:
    """H∞ norm of a closed-loop channel by a log sweep plus local refinement.

    An unstable (or marginally stable) closed loop has an unbounded L2 gain: then
    ``hinf`` is ``inf`` and ``status`` is "unbounded".

    Parameters
    ----------
    decay_rate : float, optional
        The closed loop's decay rate if already known. Else it is estimated in O(N) from
        the natural functional D⁻¹ ⊗ W when that proves stability
        (:func:`continuum_ctrl.analysis.large.natural_decay_estimate`: a lower bound of
        the decay rate, exact for symmetric K), and from the slowest eigenvalues otherwise.
        It only sets the sweep's lowest frequency and decides "unbounded".
    points : int
        Sweep points per run (logarithmic, plus ω = 0).

    Notes
    -----
    Cost: at most ``points`` + 1 + about 10–30 banded complex factorisations of size 2N
    (the sweep stops where a resolvent bound proves every higher frequency below the best
    sample, see :func:`_high_frequency_bound`). The
    refinement is a bounded Brent search between the best sample's neighbours to 1e-6 of
    that bracket (σ_max is flat to second order at an interior peak). When ω = 0 is the
    best sample the bracket [0, ω₁] lies a thousand times below the slowest decay rate,
    where σ_max is flat to O((ω₁/α)²) ≈ 1e-6, and 1e-2 of it suffices.
    """
    op = channel_operator(network, n_agents, channel)
    analytic = analytic_gain(network, channel)
    if decay_rate is None:
        decay_rate = _decay_rate(network, op.n_agents)
    if not decay_rate > 0.0:
        return GainResult(channel, float("inf"), None, analytic, "unbounded", 0, op.n_agents)
    ev = _Evaluator(op)
    # the chain's time scales: slowest decay rate up to the largest eigenvalue bound
    fastest = float(abs(op.A).sum(axis=1).max())  # Gershgorin bound on |λ|
    lo = max(1e-3 * decay_rate, 1e-12)
    grid = np.concatenate([[0.0], np.geomspace(lo, 10.0 * fastest, points)])
    ceiling = _high_frequency_bound(network, op)
    vals = np.zeros(grid.size)
    for j, w in enumerate(grid):
        if j > 1 and ceiling(float(w)) < 0.5 * vals[:j].max():
            grid = grid[: j + 1]  # every later sample is provably below the best one
            vals = vals[: j + 1]
            vals[j] = ev.sigma_max(float(w))
            break
        vals[j] = ev.sigma_max(float(w))
    i = int(np.argmax(vals))
    best_w, best = float(grid[i]), float(vals[i])
    left = grid[max(i - 1, 0)]
    right = grid[min(i + 1, grid.size - 1)]
    if right > left:
        res = minimize_scalar(
            lambda w: -ev.sigma_max(float(w)),
            bounds=(float(left), float(right)),
            method="bounded",
            options={"xatol": (1e-2 if i == 0 else 1e-6) * max(float(right - left), 1e-300)},
        )
        if -res.fun > best:
            best, best_w = float(-res.fun), float(res.x)
    return GainResult(channel, best, best_w, analytic, "finite", ev.count, op.n_agents)


def _high_frequency_bound(network: FormationNetwork, op: ChannelOperator) -> Any:
    r"""ω ↦ an upper bound of σ_max(H(jω)) that decays like 1/ω (inf where it does not apply).

    In the norm of :math:`P_0 = D^{-1} \otimes W` the numerical range of A has imaginary
    parts within ±ν, :math:`\nu = \tfrac1h \|D^{1/2}(K - K^T)D^{1/2}\|_2`, because the
    skew part of :math:`P_0A = I \otimes WL - K \otimes e_Ne_N^T` is
    :math:`-\tfrac12(K - K^T) \otimes e_Ne_N^T` (:mod:`.large`). Hence for ω > ν,
    :math:`\|(j\omega - A)^{-1}\|_{P_0} \le 1/(\omega - \nu)` and
    :math:`\sigma_{\max}(H(j\omega)) \le \|C\|_{P_0 \to 2}\|B\|_{2 \to P_0}/(\omega - \nu)`
    with :math:`\|B\|^2 = \lambda_{\max}(B^TP_0B) = \tfrac2h\lambda_{\max}(D)`,
    :math:`\|C_{\mathrm{leader}}\|^2 = \lambda_{\max}(C P_0^{-1} C^T) = \tfrac2h\lambda_{\max}(D)`
    and :math:`\|C_z\|^2 = \lambda_{\max}(D)`. The sweep stops once this bound is below
    half of the best sample (it cannot hold the maximum beyond that point).
    """
    if not network.is_paper_case:  # the bound uses the paper chain's natural functional
        return lambda omega: float("inf")
    n = op.n_agents
    d = network.diffusion
    vals, vecs = np.linalg.eigh(d)
    d_half = (vecs * np.sqrt(vals)) @ vecs.T
    k = network.gain
    nu = float(n * np.linalg.norm(d_half @ (k - k.T) @ d_half, 2))
    d_max = float(vals.max())
    b_norm = np.sqrt(2.0 * n * d_max)
    c_norm = b_norm if op.name == "w->leader_error" else np.sqrt(d_max)
    const = float(b_norm * c_norm)

    def bound(omega: float) -> float:
        return const / (omega - nu) if omega > 2.0 * nu else float("inf")

    return bound


_SPECTRUM_DENSE_MAX_STATES = 400
"""Beyond this many states the fallback decay rate uses shift-invert, not dense eig."""


def _decay_rate(network: FormationNetwork, n_agents: int) -> float:
    """The decay rate for :func:`hinf_norm`: natural functional first, else the spectrum."""
    from .large import natural_decay_estimate
    from .spectrum import closed_loop_spectrum

    est = natural_decay_estimate(network, n_agents) if network.is_paper_case else None
    if est is not None and est > 0.0:
        return est
    method = "auto" if 2 * n_agents <= _SPECTRUM_DENSE_MAX_STATES else "shift-invert"
    return closed_loop_spectrum(network, n_agents, method=method).decay_rate
