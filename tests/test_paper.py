r"""The paper's claims (``analysis.paper`` and the claims that ``certify`` assembles).

References: σ1, σ2, σ3 computed here from their definitions (DESIGN.md §1); the chain's
exact energy identity (summation by parts, derived below) from which (15) follows for every
(D, K); the hand derivations of the paper's gain bounds; the steady state y = θ(I + K)⁻¹w̄
of DESIGN.md §2 (Theorem 2's counterexample); the paper's w with its closed-form
∫|w|² (Theorem 1); the K = 0 spectrum (Corollary 1).
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import pytest
from _chain_reference import chain_eigenvalues

from continuum_ctrl import FormationNetwork, Scenario
from continuum_ctrl.analysis.gains import hinf_norm
from continuum_ctrl.analysis.paper import (
    dissipation_inequality,
    functional_gain_bound,
    paper_condition,
    paper_gain_bounds,
    square_integral,
    tight_condition,
)
from continuum_ctrl.discretize import ChainOperators
from continuum_ctrl.disturbances import disturbance_from_spec

D_PAPER = np.array([[0.015, 0.0], [0.0, 0.015]])
K_PAPER = np.array([[5.0, 0.0], [0.0, 8.0]])
D_FULL = np.array([[0.02, 0.005], [0.005, 0.01]])
K_FULL = np.array([[2.0, 0.5], [-0.3, 1.0]])
CASES = [
    (D_PAPER, K_PAPER),
    (D_PAPER, np.zeros((2, 2))),
    (D_PAPER, np.diag([-0.5, 3.0])),
    (D_PAPER, np.diag([-2.0, 5.0])),  # unstable: (15) is an identity-based inequality anyway
    (D_FULL, K_FULL),
    (np.diag([0.5, 0.02]), np.array([[1.0, -3.0], [2.0, 0.5]])),
]


def _weights(n: int) -> np.ndarray:
    w = np.full(n, 1.0 / n)
    w[-1] = 0.5 / n
    return w


# ---------------------------------------------------------------------------------------
# σ1, σ2, σ3 and the two conditions
# ---------------------------------------------------------------------------------------


def test_paper_condition_for_the_paper() -> None:
    """D = 0.015 I, K = diag(5, 8): σ1 = 0.075, σ2 = 0.000225, σ3 = 0.015; σ2 < σ1 holds.

    Reference: σ1 = λmin(DK) = 0.015·5, σ2 = λmax(D²) = 0.015², σ3 = λmin(D) (DESIGN.md §1).
    """
    pc = paper_condition(FormationNetwork(D_PAPER, K_PAPER))
    assert pc.sigma1 == pytest.approx(0.075, rel=1e-14)
    assert pc.sigma2 == pytest.approx(0.000225, rel=1e-14)
    assert pc.sigma3 == pytest.approx(0.015, rel=1e-14)
    assert pc.holds and pc.dk_symmetric
    out = pc.to_dict()
    assert {"sigma1", "sigma2", "sigma3", "holds"} <= set(out) and "note" not in out


@pytest.mark.parametrize(
    ("d", "k"),
    [
        (D_FULL, K_FULL),
        (D_FULL, np.diag([5.0, 8.0])),
        (D_PAPER, np.array([[3.0, 1.0], [0.0, 2.0]])),
    ],
)
def test_paper_condition_non_symmetric_dk(d: np.ndarray, k: np.ndarray) -> None:
    r"""DK not symmetric: σ1 is λmin of its symmetric part, and the JSON says so in a note.

    Reference: yᵀDKy = yᵀ sym(DK) y, so the paper's σ1 = λmin(sym(DK)); σ2 = λmax(D)² and
    σ3 = λmin(D) (D symmetric), computed here with numpy.
    """
    dk = d @ k
    assert not np.allclose(dk, dk.T)
    s1 = np.linalg.eigvalsh(0.5 * (dk + dk.T))[0]
    s2 = np.linalg.eigvalsh(d)[-1] ** 2
    s3 = np.linalg.eigvalsh(d)[0]
    pc = paper_condition(FormationNetwork(d, k))
    assert pc.sigma1 == pytest.approx(s1, rel=1e-13)
    assert pc.sigma2 == pytest.approx(s2, rel=1e-13)
    assert pc.sigma3 == pytest.approx(s3, rel=1e-13)
    assert pc.holds == (s2 < s1)
    assert not pc.dk_symmetric
    assert "symmetric" in pc.to_dict()["note"]


@pytest.mark.parametrize(
    ("k", "holds"),
    [
        (K_PAPER, True),
        (np.zeros((2, 2)), True),
        (np.diag([-0.9, 3.0]), True),
        (np.array([[0.0, 3.0], [0.0, 0.0]]), False),  # λmin(K + Kᵀ) = −3: condition fails
    ],
)
def test_tight_condition(k: np.ndarray, holds: bool) -> None:
    r"""λmin(K + Kᵀ) > −2, and P = D⁻¹ ⊗ W verified on the chain exactly when it holds.

    Reference: DESIGN.md §2 and the derivation in test_lmi (AᵀP + PA = −2(Σ|Δy|²/h +
    y_Nᵀ sym(K) y_N) ≺ 0 iff the form is negative; for K = [[0, 3], [0, 0]] the leader's
    direction (1, −1)/√2 gives y_Nᵀ sym(K) y_N = −1.5|y_N|² < −|y_N|², so the natural P fails
    even though that loop may still be stable).
    """
    tc = tight_condition(FormationNetwork(D_FULL, k), 10)
    assert tc.lambda_min_K_sym == pytest.approx(np.linalg.eigvalsh(k + k.T)[0], abs=1e-14)
    assert tc.holds is holds
    assert tc.chain_verified is holds
    assert tc.n_agents == 10
    if holds:
        assert tc.chain_margin is not None and tc.chain_margin > 0


# ---------------------------------------------------------------------------------------
# (15) on the chain and the gain bounds it gives
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize(("d", "k"), CASES)
def test_dissipation_inequality_holds(d: np.ndarray, k: np.ndarray) -> None:
    r"""(15) holds on the chain for every (D, K), tightly (λmax = 0) when D = cI.

    Reference (derived): with V = ½yᵀ(I ⊗ W)y, W L symmetric and W e_N = (h/2)e_N,
    V̇ = −Σ Δy_iᵀ D Δy_i/h − y_Nᵀ DK y_N + y_Nᵀ D w exactly (summation by parts; checked
    here on random y, w). (15) then follows from ΔyᵀDΔy ≥ σ3|Δy|², yᵀDKy ≥ σ1|y|² and
    Young's y·Dw ≤ |Dy|² + ¼|w|² ≤ σ2|y|² + ¼|w|² — for any D > 0 and any K, stable or
    not. For D = cI every step can be an equality (Δy, y_N along the minimising direction,
    w = 2Dy_N), so the largest eigenvalue is 0 up to rounding, not merely ≤ 0.
    """
    n = 11
    ops = ChainOperators(n, d)
    a = ops.closed_loop_A(k).toarray()
    iw = np.kron(np.eye(2), np.diag(_weights(n)))
    rng = np.random.default_rng(7)
    for _ in range(5):
        y = rng.standard_normal(2 * n)
        w = rng.standard_normal(2)
        vdot = y @ iw @ (a @ y + ops.B @ w)
        yy = ops.split(y)  # (N, 2)
        dy = np.diff(np.vstack([np.zeros(2), yy]), axis=0)
        ident = -n * np.einsum("ij,jk,ik->", dy, d, dy) - yy[-1] @ d @ k @ yy[-1]
        ident += yy[-1] @ d @ w
        assert vdot == pytest.approx(ident, rel=1e-12, abs=1e-12)
    ok, lam = dissipation_inequality(FormationNetwork(d, k), n)
    assert ok
    scale = max(1.0, float(np.abs(iw @ a).sum(axis=1).max()))
    assert lam <= 1e-12 * scale
    if np.allclose(d, d[0, 0] * np.eye(2)):
        assert abs(lam) <= 1e-12 * scale


def test_paper_gain_bound_formulas() -> None:
    r"""l2_gain_bound = 1/(2√(σ1 − σ2 + σ3)), formation bound 1/√(8σ3), None when unfounded.

    Reference (hand derivation, docstring of paper_gain_bounds): (15) with Lemma 1's
    |y(1)|² ≤ ∫|y_θ|² gives V̇ ≤ −(σ1 − σ2 + σ3)|y(1)|² + ¼|w|²; with σ1 ≥ σ2 and
    ∫|y|² ≤ ½∫|y_θ|², V̇ ≤ −2σ3∫|y|² + ¼|w|². Both inequalities hold on the chain too
    (|y_N|² ≤ Σ|Δy|²/h by Cauchy–Schwarz, Σ W_i|y_i|² ≤ Σ W_iθ_i·Σ|Δy|²/h = ½Σ|Δy|²/h),
    so each bound must be ≥ the chain's H∞ (the sweep) and the PDE's 1/(1+k), 1/(√3(1+k)).
    """
    paper = paper_gain_bounds(FormationNetwork(D_PAPER, K_PAPER))
    assert paper["l2_gain_bound"] == pytest.approx(1 / (2 * np.sqrt(0.075 - 0.000225 + 0.015)))
    assert paper["formation_l2_gain_bound"] == pytest.approx(1 / np.sqrt(8 * 0.015))
    assert paper["l2_gain_bound_channel"] == "w->leader_error"

    k_neg = np.diag([-0.5, 3.0])  # σ1 = −0.0075 < σ2: only the leader bound survives
    out = paper_gain_bounds(FormationNetwork(D_PAPER, k_neg))
    assert out["l2_gain_bound"] == pytest.approx(1 / (2 * np.sqrt(-0.0075 - 0.000225 + 0.015)))
    assert out["formation_l2_gain_bound"] is None

    out = paper_gain_bounds(FormationNetwork(D_PAPER, np.diag([-2.0, 5.0])))
    assert out["l2_gain_bound"] is None and out["formation_l2_gain_bound"] is None

    for k, kmin in [(K_PAPER, 5.0), (k_neg, -0.5)]:
        net = FormationNetwork(D_PAPER, k)
        b = paper_gain_bounds(net)
        for n in (10, 40):
            assert b["l2_gain_bound"] >= hinf_norm(net, n).hinf
            if b["formation_l2_gain_bound"] is not None:
                form = hinf_norm(net, n, channel="w->formation_error").hinf
                assert b["formation_l2_gain_bound"] >= form
        assert b["l2_gain_bound"] >= 1 / (1 + kmin)


@pytest.mark.parametrize(("d", "k"), [(D_PAPER, K_PAPER), (D_FULL, K_FULL)])
def test_functional_gain_bound(d: np.ndarray, k: np.ndarray) -> None:
    r"""The γ that c·(I ⊗ W) or c·(D⁻¹ ⊗ W) proves is ≥ H∞; exact for the paper's leader.

    Reference: the bounded-real lemma (no P proves γ < H∞; H∞ by the sweep). Derivation for
    diagonal K, P = c D⁻¹ ⊗ W: V̇ + |y_N|² − γ²|w|² ≤ Σ_axes [1 − 2c(1 + k)]y_N² + 2c y_N w
    − γ²w² (Agmon), ≤ 0 iff c² ≤ γ²(2c(1+k) − 1); the best is c = 1/(1 + k_min),
    γ = 1/(1 + k_min) = H∞. For D = cI the two weightings are the same family of P.
    """
    net = FormationNetwork(d, k)
    n = 10
    for ch in ("w->leader_error", "w->formation_error"):
        hinf = hinf_norm(net, n, channel=ch).hinf
        vals = {}
        for weighting in ("paper", "D-inverse"):
            g = functional_gain_bound(net, n, channel=ch, weighting=weighting)
            assert g is not None and g >= hinf
            vals[weighting] = g
        if d is D_PAPER:
            assert vals["paper"] == pytest.approx(vals["D-inverse"], rel=1e-7)
            if ch == "w->leader_error":
                assert vals["D-inverse"] == pytest.approx(1 / 6, rel=1e-6)


def test_square_integral_of_the_paper_disturbance() -> None:
    r"""∫₀ᵗ|w|² for w = [e^{−s/2}, 1/(2s+1)] equals 1 − e^{−t} + ½(1 − 1/(2t+1)).

    Reference: ∫e^{−s} ds and ∫(2s+1)^{−2} ds in closed form.
    """
    t = np.linspace(0.0, 40.0, 81)
    got = square_integral(disturbance_from_spec({"kind": "paper"}), t)
    ref = 1 - np.exp(-t) + 0.5 * (1 - 1 / (2 * t + 1))
    np.testing.assert_allclose(got, ref, rtol=1e-10, atol=1e-14)


# ---------------------------------------------------------------------------------------
# Theorems 1–2 and Corollary 1 as certify() reports them
# ---------------------------------------------------------------------------------------


def _claim(cert: Any, prefix: str) -> dict[str, Any]:
    found = [c for c in cert.to_dict()["theorems"] if c["claim"].startswith(prefix)]
    assert len(found) == 1, [c["claim"] for c in cert.to_dict()["theorems"]]
    return found[0]


@pytest.fixture(scope="module")
def paper_certificate() -> Any:
    return Scenario().certify()


def test_theorem1_along_the_paper_trajectory(paper_certificate: Any) -> None:
    r"""Theorem 1, ∫|y(t)|² ≤ ∫|y₀|² + ½∫₀ᵗ|w|², holds along the paper's simulated trajectory.

    Reference: the inequality is re-evaluated here from the simulation's discrete L2 error
    and the closed-form ∫|w|² of the paper's w (previous test); it holds for this scenario
    (σ2 < σ1), and the claim must agree.
    """
    sim = paper_certificate.simulation
    assert sim is not None and sim.n_agents == 10
    e2 = sim.formation_error**2
    t = sim.time
    rhs = e2[0] + 0.5 * (1 - np.exp(-t) + 0.5 * (1 - 1 / (2 * t + 1)))
    assert np.all(e2 <= rhs * (1 + 1e-9))
    claim = _claim(paper_certificate, "Theorem 1")
    assert claim["holds"] is True
    assert "N = 10" in claim["evidence"]


def test_theorem2_paper_disturbance_holds(paper_certificate: Any) -> None:
    """The paper's w → 0 and the loop is stable, so ∫|y|² → 0: Theorem 2 holds here.

    Reference: DESIGN.md §2 (the only steady state for w̄ = 0 is y = 0) and the stable
    spectrum; the simulated error at t = 40 is well below its initial value.
    """
    claim = _claim(paper_certificate, "Theorem 2")
    assert claim["holds"] is True
    sim = paper_certificate.simulation
    assert sim.formation_error[-1] < 0.05 * sim.formation_error[0]


def test_theorem2_fails_for_a_constant_disturbance() -> None:
    r"""w ≡ w̄ = (0.1, −0.05): the error settles at θ(I + K)⁻¹w̄, not 0; Theorem 2 holds=False.

    Reference: DESIGN.md §2, y(θ) = θ(I + K)⁻¹w̄, whose discrete L2 norm on the chain is
    √(Σ W_i θ_i²)·|(I + K)⁻¹w̄| (W, θ written out here) and √(1/3)·|(I+K)⁻¹w̄| on the PDE.
    A simulation to t = 300 (decay rate 0.105, transient ~e^{−31}) must end at that offset.
    """
    wbar = np.array([0.1, -0.05])
    sc = Scenario(disturbance=disturbance_from_spec({"kind": "constant", "value": wbar.tolist()}))
    cert = sc.certify(simulate=False)
    claim = _claim(cert, "Theorem 2")
    assert claim["holds"] is False
    assert "does not converge to zero" in claim["evidence"]
    n = 10
    theta = np.arange(1, n + 1) / n
    steady = np.linalg.solve(np.eye(2) + K_PAPER, wbar)
    offset = np.sqrt(np.sum(_weights(n) * theta**2)) * np.linalg.norm(steady)
    assert f"{offset:.6g}" in claim["evidence"]
    assert f"{np.linalg.norm(steady) / np.sqrt(3):.6g}" in claim["evidence"]
    sim = sc.simulate(time=np.linspace(0.0, 300.0, 31))
    assert sim.formation_error[-1] == pytest.approx(offset, rel=1e-8)
    assert "does not converge" in cert.verdict


def test_theorem2_fails_for_a_sine_disturbance() -> None:
    r"""w = a sin(0.3 t): bounded, the error keeps oscillating; Theorem 2 holds=False.

    Reference: the steady periodic response z = Im(H(jω)a e^{jωt}) has mean-square ½|H a|²;
    the claim's RMS is compared with the RMS of a simulation over 5 whole periods after the
    transient (t ≥ 250, decay rate 0.105), to the 4 digits printed. The simulation's output
    grid is fine (step 0.1) because the exact integrator interpolates w per output interval.
    """
    omega = 0.3
    amp = [0.1, 0.2]
    sc = Scenario(
        disturbance=disturbance_from_spec({"kind": "sine", "amplitude": amp, "frequency": omega})
    )
    claim = _claim(sc.certify(simulate=False), "Theorem 2")
    assert claim["holds"] is False
    assert "does not hold" in claim["evidence"]
    match = re.search(r"RMS ‖y‖ ≈ ([0-9.eE+-]+)", claim["evidence"])
    assert match is not None
    period = 2 * np.pi / omega
    last = 250.0 + np.linspace(0.0, 5 * period, 1001)  # 5 whole periods
    t = np.concatenate([np.linspace(0.0, 250.0, 2501)[:-1], last])  # step ≈ 0.1
    sim = sc.simulate(time=t)
    e2 = sim.formation_error[-last.size :] ** 2
    rms = np.sqrt(np.sum(0.5 * (e2[1:] + e2[:-1])) / (e2.size - 1))
    assert float(match.group(1)) == pytest.approx(rms, rel=1e-3)


def test_corollary1_k_zero_decay_rate(paper_certificate: Any) -> None:
    r"""Corollary 1's evidence: K = 0 is stable with decay rate ≈ d π²/4 (holds=False as stated).

    Reference: for K = 0, μ₁ = π/2 (DESIGN.md §2), so the PDE's decay rate is dπ²/4 =
    0.0370110; the chain's (N = 10) is −max λ of the dispersion relation
    (tests/_chain_reference.py), within h² ≈ 1% of it. σ1 = λmin(D·0) = 0 ≤ σ2 always.
    """
    claim = _claim(paper_certificate, "Corollary 1")
    assert claim["holds"] is False
    rate = -chain_eigenvalues(10, 0.0, 0.015).max()
    assert rate == pytest.approx(0.015 * np.pi**2 / 4, rel=1e-2)
    assert f"{rate:.6g}" in claim["evidence"]
    assert f"{0.015 * np.pi**2 / 4:.6g}" in claim["evidence"]
