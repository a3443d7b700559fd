r"""The paper's claims (Qian & Cui 2023, §4), checked on the chain and against the PDE.

What the paper assumes and what holds:

- Its condition: :math:`\sigma_2 < \sigma_1` with :math:`\sigma_1 = \lambda_{\min}(DK)`,
  :math:`\sigma_2 = \lambda_{\max}(D^2)`, :math:`\sigma_3 = \lambda_{\min}(D)`. When DK is
  not symmetric only its symmetric part enters :math:`y^T DK y`, so σ1 uses it.
- The dissipation inequality (15) follows from (10)–(13) by valid steps; on the chain the
  same identity holds exactly (trapezoid weights: :math:`y^T W L y = -\sum |y_i - y_{i-1}|^2/h`),
  so (15) is a matrix inequality that can be checked for each N.
- The tight condition: with :math:`V_D = \tfrac12\int y^T D^{-1} y`,
  :math:`\dot V_D = -y(1)^T K y(1) - \int |y_\theta|^2 + y(1)^T w` and
  :math:`|y(1)|^2 \le \int|y_\theta|^2`, so :math:`\lambda_{\min}(K + K^T) > -2` proves
  stability for any D > 0 — for diagonal K exactly the stability region k > −1.
- Theorem 2 (bounded w ⇒ ∫|y|² → 0) does not hold: a constant w̄ gives the steady state
  :math:`y = \theta (I + K)^{-1}\bar w`.
- Corollary 1 needs σ2 < σ1, which K = 0 cannot meet (σ1 = 0), yet K = 0 is stable.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as la
from numpy.typing import NDArray
from scipy.integrate import quad

from ..discretize import ChainOperators
from ..disturbances import Disturbance
from ..errors import ParameterError
from ..model import FormationNetwork
from .lmi import verify_bounded_real, verify_lyapunov

__all__ = [
    "DENSE_MAX_STATES",
    "Claim",
    "PaperCondition",
    "TightCondition",
    "dissipation_inequality",
    "functional_gain_bound",
    "paper_condition",
    "paper_gain_bounds",
    "square_integral",
    "tight_condition",
]

FloatArray = NDArray[np.float64]

DENSE_MAX_STATES = 400
"""Solver-free checks of a fixed functional are dense (eigenvalues) up to this many
states and banded (O(N), :mod:`.large`) beyond."""


@dataclass(frozen=True)
class Claim:
    """One statement of the paper and what the toolbox found: {claim, holds, evidence}."""

    claim: str
    holds: bool | None
    evidence: str

    def to_dict(self) -> dict[str, Any]:
        return {"claim": self.claim, "holds": self.holds, "evidence": self.evidence}


@dataclass(frozen=True)
class PaperCondition:
    """σ1 = λmin(sym(DK)), σ2 = λmax(D²), σ3 = λmin(D), and whether σ2 < σ1."""

    sigma1: float
    sigma2: float
    sigma3: float
    holds: bool
    dk_symmetric: bool

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "sigma1": self.sigma1,
            "sigma2": self.sigma2,
            "sigma3": self.sigma3,
            "holds": self.holds,
            "dk_symmetric": self.dk_symmetric,
        }
        if not self.dk_symmetric:
            out["note"] = (
                "DK is not symmetric: sigma1 is the smallest eigenvalue of (DK + (DK)^T)/2"
            )
        return out


def paper_condition(network: FormationNetwork) -> PaperCondition:
    """The paper's σ1, σ2, σ3 and its condition σ2 < σ1 (Theorems 1–3, Corollary 1)."""
    d, k = network.diffusion, network.gain
    dk = d @ k
    sym = 0.5 * (dk + dk.T)
    s1 = float(np.linalg.eigvalsh(sym)[0])
    s2 = float(np.linalg.eigvalsh(d @ d)[-1])
    s3 = float(np.linalg.eigvalsh(d)[0])
    return PaperCondition(s1, s2, s3, s2 < s1, bool(np.allclose(dk, dk.T, rtol=0, atol=1e-15)))


@dataclass(frozen=True)
class TightCondition:
    """λmin(K + Kᵀ) > −2, and the D⁻¹-weighted functional verified on the chain."""

    lambda_min_K_sym: float
    holds: bool
    chain_verified: bool | None
    chain_margin: float | None
    n_agents: int

    def to_dict(self) -> dict[str, Any]:
        return {
            "lambda_min_K_sym": self.lambda_min_K_sym,
            "holds": self.holds,
            "functional": "V_D = 1/2 ∫ yᵀ D⁻¹ y  (chain: P = D⁻¹ ⊗ W)",
            "chain_verified": self.chain_verified,
            "chain_margin": self.chain_margin,
            "n_agents": self.n_agents,
        }


def tight_condition(network: FormationNetwork, n_agents: int) -> TightCondition:
    """The sufficient condition λmin(K + Kᵀ) > −2, and P = D⁻¹ ⊗ W checked on the chain.

    On the chain, with P = D⁻¹ ⊗ W, ``AᵀP + PA`` is the quadratic form of
    −2(Σ|Δy|²/h + y_Nᵀ sym(K) y_N); it is verified (no solver) with the rounding margin of
    :func:`continuum_ctrl.analysis.lmi.verify_lyapunov` up to :data:`DENSE_MAX_STATES`
    states, and by the banded Cholesky check of
    :func:`continuum_ctrl.analysis.large.natural_stability_certificate` (O(N)) beyond.
    """
    k = network.gain
    lam = float(np.linalg.eigvalsh(k + k.T)[0])
    if not network.is_paper_case:  # D⁻¹ ⊗ W is the paper chain's functional, not checked here
        return TightCondition(lam, lam > -2.0, None, None, int(n_agents))
    ops = ChainOperators(n_agents, network.diffusion)
    if ops.n_states <= DENSE_MAX_STATES:
        p = np.kron(np.linalg.inv(network.diffusion), np.diag(ops.chain.weights))
        check = verify_lyapunov(ops.closed_loop_A(k), p)
        verified, margin = check.ok, check.margin
    else:
        from .large import natural_stability_certificate

        cert = natural_stability_certificate(network, ops.chain)
        verified, margin = cert.verified, cert.margin
    return TightCondition(lam, lam > -2.0, verified, margin, ops.chain.n_agents)


def _require_paper_case(network: FormationNetwork) -> None:
    if not network.is_paper_case:
        raise ParameterError(
            "`network`: the paper's (15) and its functionals concern y_t = D y_θθ with a fixed "
            "anchor and a Neumann leader on the chain; this network is wider (issue 6)"
        )


def _difference_operator(ops: ChainOperators) -> FloatArray:
    """G with ‖G y‖² = Σ_{i=1}^{N} |y_i − y_{i−1}|²/h (y₀ = 0): the discrete ∫|y_θ|²."""
    n, h = ops.chain.n_agents, ops.chain.h
    g1 = (np.eye(n) - np.eye(n, k=-1)) / np.sqrt(h)
    return np.kron(np.eye(2), g1)


def dissipation_inequality(network: FormationNetwork, n_agents: int) -> tuple[bool, float]:
    r"""Evaluate (15) on the chain as a matrix inequality; return (holds, λmax).

    With the paper's :math:`V = \tfrac12 y^T (I \otimes W) y`, (15) reads, for all y, w,

    .. math::

        \begin{bmatrix} y \\ w \end{bmatrix}^T
        \begin{bmatrix} \mathrm{sym}((I\otimes W)A) + (\sigma_1-\sigma_2) C_l^TC_l
            + \sigma_3 G^TG & \tfrac12 (I\otimes W)B \\ \cdot & -\tfrac14 I \end{bmatrix}
        \begin{bmatrix} y \\ w \end{bmatrix} \le 0,

    so it holds iff the largest eigenvalue of that matrix is ≤ 0 (up to rounding).
    """
    _require_paper_case(network)
    pc = paper_condition(network)
    ops = ChainOperators(n_agents, network.diffusion)
    a = ops.closed_loop_A(network.gain).toarray()
    iw = np.kron(np.eye(2), np.diag(ops.chain.weights))
    cl = ops.C_leader.toarray()
    g = _difference_operator(ops)
    top = 0.5 * (iw @ a + a.T @ iw) + (pc.sigma1 - pc.sigma2) * cl.T @ cl
    top += pc.sigma3 * g.T @ g
    off = 0.5 * iw @ ops.B
    m = np.block([[top, off], [off.T, -0.25 * np.eye(2)]])
    m = 0.5 * (m + m.T)
    lam = float(la.eigvalsh(m)[-1])
    tol = 100 * m.shape[0] * np.finfo(float).eps * float(np.abs(m).sum(axis=1).max())
    return lam <= tol, lam


def paper_gain_bounds(network: FormationNetwork) -> dict[str, Any]:
    r"""The L2-gain bounds that (15) and Lemma 1 give (hand derivation, PDE level).

    From (15) and Lemma 1's :math:`|y(1)|^2 \le \int |y_\theta|^2`:
    :math:`\dot V \le -(\sigma_1 - \sigma_2 + \sigma_3)|y(1)|^2 + \tfrac14|w|^2`, so from rest
    :math:`\|y(1)\|_{L_2} \le \|w\|_{L_2} / (2\sqrt{\sigma_1 - \sigma_2 + \sigma_3})` when the
    root is real. With σ1 ≥ σ2 and :math:`\int|y|^2 \le \tfrac12\int|y_\theta|^2`:
    :math:`\dot V \le -2\sigma_3 \int|y|^2 + \tfrac14|w|^2`, so
    :math:`\|y\|_{L_2(L_2)} \le \|w\|_{L_2} / \sqrt{8\sigma_3}`.
    """
    pc = paper_condition(network)
    lead_den = pc.sigma1 - pc.sigma2 + pc.sigma3
    lead = 1.0 / (2.0 * np.sqrt(lead_den)) if lead_den > 0 else None
    form = 1.0 / np.sqrt(8.0 * pc.sigma3) if pc.holds or pc.sigma1 >= pc.sigma2 else None
    return {
        "l2_gain_bound": None if lead is None else float(lead),
        "l2_gain_bound_channel": "w->leader_error",
        "l2_gain_bound_formula": "1/(2 sqrt(sigma1 - sigma2 + sigma3)), from (15) and Lemma 1",
        "formation_l2_gain_bound": None if form is None else float(form),
        "formation_l2_gain_bound_formula": (
            "1/sqrt(8 sigma3), from (15) and Lemma 1 (needs sigma1 >= sigma2)"
        ),
    }


def functional_gain_bound(
    network: FormationNetwork, n_agents: int, *, channel: str, weighting: str
) -> float | None:
    """The best γ a fixed functional c·P₀ proves on the chain (no solver, verified).

    ``weighting`` is "paper" (P₀ = I ⊗ W, the paper's V) or "D-inverse" (P₀ = D⁻¹ ⊗ W).
    Up to :data:`DENSE_MAX_STATES` states the scale c > 0 is optimised by a bounded scalar
    search on log c, each γ(c) the verified value of
    :func:`continuum_ctrl.analysis.lmi.verify_bounded_real` (dense); beyond, the O(N)
    search and banded check of
    :func:`continuum_ctrl.analysis.large.natural_bounded_real_certificate` give it.
    """
    _require_paper_case(network)
    from scipy.optimize import minimize_scalar

    from .gains import channel_operator

    op = channel_operator(network, n_agents, channel)
    if op.A.shape[0] > DENSE_MAX_STATES:
        from .large import natural_bounded_real_certificate

        cert = natural_bounded_real_certificate(
            network, n_agents, channel=channel, weighting=weighting
        )
        return cert.value if cert.verified else None
    ops = ChainOperators(n_agents, network.diffusion)
    w = np.diag(ops.chain.weights)
    base = np.kron(np.eye(2) if weighting == "paper" else np.linalg.inv(network.diffusion), w)
    a, b, c = op.A.toarray(), op.B, op.C.toarray()

    def gamma(logc: float) -> float:
        v = verify_bounded_real(a, b, c, np.exp(logc) * base)
        return v.value if v.ok and v.value is not None else np.inf

    grid = np.linspace(-12, 12, 49)
    vals = np.array([gamma(x) for x in grid])
    if not np.isfinite(vals).any():
        return None
    i = int(np.argmin(vals))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    # Brent's parabolic steps subtract function values: an unproved scale (γ = inf) next to
    # the bracket would make inf − inf. Inside the search it counts as a finite value above
    # every proved γ, so it is never chosen.
    cap = 2.0 * float(vals[np.isfinite(vals)].max()) + 1.0

    def capped(logc: float) -> float:
        return min(gamma(logc), cap)

    res = minimize_scalar(capped, bounds=(lo, hi), method="bounded", options={"xatol": 1e-6})
    best = min(float(vals[i]), float(res.fun) if res.fun < cap else np.inf)
    return best if np.isfinite(best) else None


def square_integral(w: Disturbance, times: FloatArray) -> FloatArray:
    """∫₀ᵗ |w|² ds at each time (adaptive quadrature interval by interval)."""
    out = np.zeros(times.size)
    acc = 0.0
    for i in range(1, times.size):
        val, _ = quad(
            lambda s: float(np.sum(w(np.array([s]))[0] ** 2)),
            times[i - 1],
            times[i],
            limit=200,
            points=_inside(w, times[i - 1], times[i]),
        )
        acc += val
        out[i] = acc
    return out


def _inside(w: Disturbance, a: float, b: float) -> list[float] | None:
    bp = w.breakpoints()
    pts = [float(x) for x in bp if a < x < b]
    return pts or None
