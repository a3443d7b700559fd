r"""O(N) certificates from the natural functional (``analysis.large``).

References used below (each test's docstring says which and derives it):

* the dense, solver-free verification of ``analysis.lmi`` (``verify_lyapunov``,
  ``verify_bounded_real``: eigenvalues of the full LMI matrices with a rounding margin),
  applied to the P that the banded path certifies;
* the closed form of the natural bounded-real search for the leader channel,
  γ = 1/(1 + ½λmin(K + Kᵀ)) (derived in ``natural_bounded_real_certificate``'s docstring
  and again below), which for diagonal K is the chain's exact H∞ norm 1/(1 + k_min)
  (DESIGN.md §2: the chain's DC profile is exact);
* the tight condition λmin(K + Kᵀ) > −2 (DESIGN.md §2) and P₀-self-adjointness of the
  closed loop for symmetric K (module docstring of ``analysis.large``);
* dense eigenvalues (``numpy.linalg.eigvals``) and the analytic eigenvalues
  2 − 2cos(jπ/(n+1)) of tridiag(−1, 2, −1).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from _refusal import refused

from continuum_ctrl import FormationNetwork
from continuum_ctrl.analysis.gains import CHANNELS, channel_operator, hinf_norm
from continuum_ctrl.analysis.large import (
    agent_major_order,
    natural_bounded_real_certificate,
    natural_decay_estimate,
    natural_decay_rate_certificate,
    natural_lyapunov_matrix,
    natural_stability_certificate,
    self_adjoint_decay_rate,
    verify_banded_positive_definite,
)
from continuum_ctrl.analysis.lmi import verify_bounded_real, verify_lyapunov
from continuum_ctrl.discretize import ChainOperators
from continuum_ctrl.errors import ParameterError

D_PAPER = np.array([[0.015, 0.0], [0.0, 0.015]])
K_PAPER = np.array([[5.0, 0.0], [0.0, 8.0]])
D_FULL = np.array([[0.02, 0.005], [0.005, 0.01]])
K_FULL = np.array([[2.0, 0.5], [-0.3, 1.0]])
K_SYM = np.array([[3.0, -1.5], [-1.5, 0.5]])  # symmetric, not diagonal: λmin(K+Kᵀ) ≈ −1.24
K_SHEAR = np.array([[1.0, 10.0], [0.0, 1.0]])  # stable (eigenvalues 1, 1); λmin(K+Kᵀ) = −8
CASES = [(D_PAPER, K_PAPER), (D_FULL, K_FULL), (D_FULL, K_SYM), (D_PAPER, K_SYM)]
IDS = ["paper", "full", "full-D-sym-K", "paper-D-sym-K"]


def _dense_decay_rate(net: FormationNetwork, n: int) -> float:
    a = ChainOperators(n, net.diffusion).closed_loop_A(net.gain).toarray()
    return float(-np.linalg.eigvals(a).real.max())


def test_agent_major_order_makes_the_lmi_banded() -> None:
    r"""In agent-major order −(AᵀP₀ + P₀A) has bandwidth 2; axis-major it has bandwidth N.

    Reference: AᵀP₀ + P₀A = 2 I ⊗ WL − (K + Kᵀ) ⊗ e_N e_Nᵀ (module docstring): the axes
    couple only at the leader, so interleaving the axes gives neighbours at offset 2 and
    the leader's 2 × 2 block at offset 1. The identity itself is checked entrywise.
    """
    n = 7
    net = FormationNetwork(D_FULL, K_FULL)
    ops = ChainOperators(n, D_FULL)
    a = ops.closed_loop_A(K_FULL).toarray()
    p = natural_lyapunov_matrix(net, n).toarray()
    s = a.T @ p + p @ a
    e = np.zeros((n, n))
    e[-1, -1] = 1.0
    wl = np.diag(ops.chain.weights) @ ops.chain.laplacian.toarray()
    expected = 2.0 * np.kron(np.eye(2), wl) - np.kron(K_FULL + K_FULL.T, e)
    np.testing.assert_allclose(s, expected, atol=1e-12 * np.abs(expected).max())
    perm = agent_major_order(n)
    np.testing.assert_array_equal(perm[:4], [0, n, 1, n + 1])
    rows, cols = np.nonzero(np.abs(s[perm][:, perm]) > 1e-12)
    assert np.abs(rows - cols).max() == 2
    rows, cols = np.nonzero(np.abs(s) > 1e-12)
    assert np.abs(rows - cols).max() == n


@pytest.mark.parametrize(("d", "k"), CASES, ids=IDS)
@pytest.mark.parametrize("n", [4, 15])
def test_stability_agrees_with_dense_verification(d: np.ndarray, k: np.ndarray, n: int) -> None:
    """The banded proof and the dense eigenvalue check agree on P = D⁻¹ ⊗ W.

    Reference: ``analysis.lmi.verify_lyapunov`` (dense eigenvalues with a rounding margin)
    on the returned dense P, and the proved lower bound μ must not exceed the true
    λmin(−(AᵀP + PA)) from ``numpy.linalg.eigvalsh``.
    """
    net = FormationNetwork(d, k)
    cert = natural_stability_certificate(net, n)
    assert cert.kind == "lyapunov" and cert.structure == "natural (D⁻¹⊗W)"
    assert cert.solver == "none" and cert.status == "verified", cert.reason
    assert cert.P is not None
    a = ChainOperators(n, d).closed_loop_A(k).toarray()
    assert verify_lyapunov(a, cert.P).ok
    q = -(a.T @ cert.P + cert.P @ a)
    lam = float(np.linalg.eigvalsh(0.5 * (q + q.T))[0])
    assert cert.margin is not None
    assert 0.0 < cert.margin * np.abs(q).sum(axis=1).max() <= lam


@pytest.mark.parametrize(("d", "k"), CASES, ids=IDS)
@pytest.mark.parametrize("channel", CHANNELS)
def test_bounded_real_agrees_with_dense_verification(
    d: np.ndarray, k: np.ndarray, channel: str
) -> None:
    """The verified γ is a true bound: dense verification of the same P proves ≈ the same γ.

    Reference: ``analysis.lmi.verify_bounded_real`` (dense Cholesky and eigenvalues of the
    block LMI, its own δ ladder from 1e-9) on the returned P; and γ ≥ the H∞ norm from the
    frequency sweep (every LMI bound is above the gain).
    """
    n = 12
    net = FormationNetwork(d, k)
    cert = natural_bounded_real_certificate(net, n, channel=channel)
    assert cert.status == "verified", cert.reason
    assert cert.structure == "natural (c·D⁻¹⊗W)" and cert.kind == "bounded_real"
    assert cert.value is not None and cert.solver_value is not None and cert.P is not None
    assert cert.value >= cert.solver_value
    op = channel_operator(net, n, channel)
    dense = verify_bounded_real(op.A, op.B, op.C, cert.P)
    assert dense.ok and dense.value is not None
    assert dense.value == pytest.approx(cert.value, rel=1e-7)
    assert cert.value >= hinf_norm(net, n, channel=channel).hinf * (1 - 1e-12)


@pytest.mark.parametrize(("d", "k"), [(D_PAPER, K_PAPER), (D_FULL, K_FULL), (D_PAPER, [0, 0])])
@pytest.mark.parametrize("channel", CHANNELS)
def test_paper_weighting_agrees_with_the_dense_functional_bound(
    d: np.ndarray, k: object, channel: str
) -> None:
    r"""weighting="paper" (P = c·(I ⊗ W)): the banded search gives the dense search's γ.

    Reference: an independent computation, ``analysis.paper.functional_gain_bound`` below
    its dense threshold (a grid plus Brent search over log c, each γ(c) verified by dense
    eigenvalues in ``analysis.lmi.verify_bounded_real``, δ ladder from 1e-9): both are
    verified upper bounds of the same optimum over c, so they agree to ~1e-7 relative
    (δ and the searches' tolerances). Both must be ≥ the chain's H∞ norm.
    """
    from continuum_ctrl.analysis.paper import functional_gain_bound

    n = 30
    net = FormationNetwork(d, k)
    cert = natural_bounded_real_certificate(net, n, channel=channel, weighting="paper")
    assert cert.status == "verified", cert.reason
    assert cert.structure == "natural (c·I⊗W)"
    dense = functional_gain_bound(net, n, channel=channel, weighting="paper")
    assert dense is not None and cert.value is not None
    assert cert.value == pytest.approx(dense, rel=1e-6)
    assert min(cert.value, dense) >= hinf_norm(net, n, channel=channel).hinf * (1 - 1e-12)


@pytest.mark.parametrize(("d", "k"), [*CASES, (D_FULL, [[1.0, 4.0], [-4.0, 1.0]])])
def test_leader_bound_has_the_closed_form(d: np.ndarray, k: np.ndarray) -> None:
    r"""Leader channel: the optimal c gives γ = 1/(1 + ½λmin(K + Kᵀ)), for any D and N.

    Reference (derivation): P₀B = I ⊗ e_N, CᵀC = I ⊗ e_Ne_Nᵀ and
    −(cS₀ + CᵀC) = c(I ⊗ M) + (c(K+Kᵀ) − I) ⊗ e_Ne_Nᵀ with M = −2WL, (M⁻¹)_NN = ½ (the
    discrete Green's function of Σ|Δy|²/h at the leader is θ_N = 1). The Woodbury identity
    gives the leader block [c(2I + K + Kᵀ) − I]⁻¹, so γ²(c) = c²/(c s − 1),
    s = λmin(2I + K + Kᵀ), minimal at c = 2/s: γ = 2/s.
    """
    net = FormationNetwork(d, k)
    ks = np.asarray(k, dtype=float)
    s = float(np.linalg.eigvalsh(2 * np.eye(2) + ks + ks.T)[0])
    for n in (3, 40):
        cert = natural_bounded_real_certificate(net, n)
        assert cert.verified, cert.reason
        assert cert.value == pytest.approx(2.0 / s, rel=1e-9)
        assert cert.value >= 2.0 / s * (1 - 1e-13)
        fixed = natural_bounded_real_certificate(net, n, scale=2.0 / s)
        assert fixed.value == pytest.approx(2.0 / s, rel=1e-9)


def test_leader_bound_is_tight_at_ten_thousand_agents() -> None:
    """N = 10⁴, paper gains: verified γ ≥ H∞ = 1/6 and within 1e-5 relative (target 1e-3).

    Reference: DESIGN.md §2 — for diagonal K the chain's H∞ norm w → leader error is its
    exact DC gain 1/(1 + k_min) = 1/6; the H∞ sweep gives it to 1e-9, and the closed form of
    the previous test says the natural functional attains it; only the rounding allowance
    (δ ∝ ε·N²) separates the verified γ from it.
    """
    net = FormationNetwork(D_PAPER, K_PAPER)
    n = 10_000
    cert = natural_bounded_real_certificate(net, n)
    g = hinf_norm(net, n)
    assert cert.verified, cert.reason
    assert g.hinf == pytest.approx(1.0 / 6.0, rel=1e-9)
    assert cert.value is not None and cert.value >= g.hinf
    assert (cert.value - g.hinf) / g.hinf < 1e-5
    assert cert.P is None  # no dense matrices at this size
    stab = natural_stability_certificate(net, n)
    assert stab.verified and stab.margin is not None and stab.margin > 0


def test_formation_bound_is_a_bound() -> None:
    """Formation channel: verified γ above the H∞ norm (the scalar family is conservative).

    Reference: the H∞ sweep (DC profile: ‖H‖∞ = √(1/3 + h²/6)/(1 + k_min), DESIGN.md §2);
    any verified bounded-real γ is ≥ it.
    """
    net = FormationNetwork(D_PAPER, K_PAPER)
    n = 200
    cert = natural_bounded_real_certificate(net, n, channel="w->formation_error")
    h = 1.0 / n
    exact = np.sqrt(1 / 3 + h**2 / 6) / 6.0
    assert cert.verified and cert.value is not None
    assert cert.value > exact
    assert cert.value < 2.0 * exact


def test_non_symmetric_gain_is_inconclusive_not_verified() -> None:
    """K = [[1, 10], [0, 1]]: the loop is stable but P₀ cannot prove it → "inconclusive".

    Reference: for D = dI the closed loop is block-triangular in K's Schur basis, so its
    eigenvalues are those of the scalar chains with k = 1 (stable, dense eigenvalues
    below); λmin(K + Kᵀ) = 2 − 10 = −8 < −2 violates the tight condition, so
    −(AᵀP₀ + P₀A) is indefinite and no c·P₀ satisfies any of the LMIs.
    """
    net = FormationNetwork(D_PAPER, K_SHEAR)
    n = 30
    assert _dense_decay_rate(net, n) > 0
    certs = [
        natural_stability_certificate(net, n),
        natural_decay_rate_certificate(net, n),
        *(natural_bounded_real_certificate(net, n, channel=ch) for ch in CHANNELS),
    ]
    for cert in certs:
        assert cert.status == "inconclusive"
        assert cert.value is None and cert.margin is None
        assert cert.reason
    assert "λmin(K + Kᵀ) = -8 > −2" in certs[0].reason
    assert natural_decay_estimate(net, n) is None


@pytest.mark.parametrize("k", [(-2.0, 5.0), (-1.0, 5.0), (-20.0, 3.0)])
def test_unstable_or_marginal_gain_is_never_verified(k: tuple[float, float]) -> None:
    """k ≤ −1 on an axis: unstable (k < −1) or marginal (k = −1); nothing is verified.

    Reference: DESIGN.md §2 (exponentially stable exactly when k > −1); for the chain the
    dense eigenvalues confirm a non-negative real part (k = −1: the chain's zero
    eigenvalue, the linear profile).
    """
    net = FormationNetwork(D_PAPER, k)
    n = 20
    assert _dense_decay_rate(net, n) <= 1e-9
    for cert in (
        natural_stability_certificate(net, n),
        natural_decay_rate_certificate(net, n),
        natural_bounded_real_certificate(net, n),
        natural_bounded_real_certificate(net, n, channel="w->formation_error"),
    ):
        assert not cert.verified
        assert cert.status == "inconclusive"


@pytest.mark.parametrize(("d", "k"), CASES, ids=IDS)
def test_decay_rate_certificate(d: np.ndarray, k: np.ndarray) -> None:
    """The verified α is ≤ the spectral decay rate, and equal to it for symmetric K.

    Reference: dense eigenvalues. ‖y(t)‖_P ≤ e^{−αt}‖y(0)‖_P forces α ≤ −max Re λ; for
    symmetric K the loop is P₀-self-adjoint, so the P₀-norm decays exactly at the spectral
    rate (up to the verification's relative δ = 1e-9 at this N).
    """
    n = 20
    net = FormationNetwork(d, k)
    cert = natural_decay_rate_certificate(net, n)
    exact = _dense_decay_rate(net, n)
    assert cert.verified and cert.value is not None, cert.reason
    assert 0 < cert.value <= exact
    estimate = natural_decay_estimate(net, n)
    assert estimate is not None and cert.value <= estimate
    if np.array_equal(np.asarray(k), np.asarray(k).T):
        assert cert.value == pytest.approx(exact, rel=1e-8)
        assert estimate == pytest.approx(exact, rel=1e-10)


@pytest.mark.parametrize("k", [(5.0, 8.0), (-0.5, 2.0), (-1.5, 2.0), (-20.0, 1.0), K_SYM])
def test_self_adjoint_decay_rate_matches_dense_eigenvalues(k: object) -> None:
    """Symmetric K: −λmax(A) by Cholesky bisection + subspace iteration = dense value.

    Reference: ``numpy.linalg.eigvals`` of the dense closed loop (N = 60), including
    unstable gains whose eigenvalue lies far from 0 (k = −20: ≈ +dν², ν ≈ 20).
    """
    net = FormationNetwork(D_FULL, k)
    n = 60
    assert self_adjoint_decay_rate(net, n) == pytest.approx(_dense_decay_rate(net, n), rel=1e-9)


def test_self_adjoint_decay_rate_refuses_non_symmetric_gain() -> None:
    """Non-symmetric K is refused naming the argument (STYLE.md §6)."""
    with refused(ParameterError, "`network.gain`"):
        self_adjoint_decay_rate(FormationNetwork(D_PAPER, K_FULL), 10)


def test_banded_check_is_sound_near_singularity() -> None:
    r"""tridiag(−1, 2, −1) − s·I: proved PD when s is below λmin by more than rounding only.

    Reference: the eigenvalues of tridiag(−1, 2, −1) of order n are 2 − 2cos(jπ/(n+1)),
    so λmin = 2 − 2cos(π/(n+1)). Shifted by λmin(1 + 1e-6) the matrix is indefinite and
    must be refused; by λmin(1 − 1e-3) it is PD with a margin far above rounding and must
    be proved, with a lower bound below the true λmin − s; a matrix whose λmin is 1e-18
    (below any rounding allowance) must not be claimed.
    """
    n = 500
    lam = 2.0 - 2.0 * np.cos(np.pi / (n + 1))
    t = sp.diags([-np.ones(n - 1), 2.0 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1], format="csr")
    eye = sp.identity(n, format="csr")
    bad = verify_banded_positive_definite(t - lam * (1 + 1e-6) * eye, None, 1)
    assert not bad.ok and bad.lower_bound is None
    good = verify_banded_positive_definite(t - lam * (1 - 1e-3) * eye, None, 1)
    assert good.ok and good.lower_bound is not None
    assert 0 < good.lower_bound <= lam * 1e-3
    shifted = verify_banded_positive_definite(t, None, 1, shift=0.5 * lam)
    assert shifted.ok and shifted.lower_bound is not None
    assert 0.5 * lam < shifted.lower_bound <= lam
    near = verify_banded_positive_definite(t - (lam - 1e-18) * eye, None, 1)
    assert not near.ok


def test_large_certificate_arguments_refused() -> None:
    """Unknown channel and a non-positive scale are refused naming the argument."""
    net = FormationNetwork(D_PAPER, K_PAPER)
    with refused(ParameterError, "`channel`"):
        natural_bounded_real_certificate(net, 5, channel="w->y")
    with refused(ParameterError, "`scale`"):
        natural_bounded_real_certificate(net, 5, scale=-1.0)


def test_natural_paths_refuse_general_networks() -> None:
    """Reference: P = D⁻¹ ⊗ W is the paper chain's functional; for a network with a reaction
    term (issue 6) these O(N) paths would analyse the wrong operator, so certificates come
    back inconclusive with the reason, the estimate is None and the exact rate is refused.
    (With Λ = 0.2 > dπ²/4 ≈ 0.037 and K = 0 the wider loop is even unstable.)"""
    from continuum_ctrl.parabolic import ParabolicNetwork

    net = ParabolicNetwork([0.015, 0.015], [0.0, 0.0], reaction=[0.2, 0.2])
    for cert in (
        natural_stability_certificate(net, 20),
        natural_decay_rate_certificate(net, 20),
        natural_bounded_real_certificate(net, 20),
    ):
        assert cert.status == "inconclusive" and "paper's chain" in cert.reason
    assert natural_decay_estimate(net, 20) is None
    with pytest.raises(ParameterError, match="paper's chain"):
        self_adjoint_decay_rate(net, 20)
