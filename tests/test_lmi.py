r"""LMI certificates (``analysis.lmi``): solve with cvxpy + Clarabel, then verify without it.

References: the P-normality of the chain under P = D⁻¹ ⊗ W (derived below), the dense
eigenvalues and H∞ norm of the same chain, independent eigenvalue checks of the LMI
matrices written out here, and the rule of DESIGN.md §4 that a certificate is only what
was checked independently of the solver. Solver failures are simulated by monkeypatching
``cvxpy.Problem.solve`` and ``cvxpy.installed_solvers``.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
import scipy.linalg as la
from _refusal import refused

from continuum_ctrl import FormationNetwork
from continuum_ctrl.analysis.gains import channel_operator, hinf_norm
from continuum_ctrl.analysis.lmi import (
    LMICertificate,
    bounded_real_certificate,
    decay_rate_certificate,
    lyapunov_certificate,
    verify_bounded_real,
    verify_decay_rate,
    verify_lyapunov,
)
from continuum_ctrl.discretize import ChainOperators
from continuum_ctrl.errors import ParameterError

cp = pytest.importorskip("cvxpy")

D_PAPER = np.array([[0.015, 0.0], [0.0, 0.015]])
K_PAPER = np.array([[5.0, 0.0], [0.0, 8.0]])
D_FULL = np.array([[0.02, 0.005], [0.005, 0.01]])
K_FULL = np.array([[2.0, 0.5], [-0.3, 1.0]])
PAPER = FormationNetwork(D_PAPER, K_PAPER)


def _closed_loop(d: Any, k: Any, n: int) -> np.ndarray:
    return ChainOperators(n, d).closed_loop_A(k).toarray()


def _natural_p(d: Any, n: int) -> np.ndarray:
    """P = D⁻¹ ⊗ W, W = h·diag(1, …, 1, ½) (DESIGN.md §3), written out here."""
    w = np.full(n, 1.0 / n)
    w[-1] = 0.5 / n
    return np.kron(np.linalg.inv(np.asarray(d, dtype=float)), np.diag(w))


def _decay(a: np.ndarray) -> float:
    return float(-np.linalg.eigvals(a).real.max())


def _lam_max(m: np.ndarray) -> float:
    return float(np.linalg.eigvalsh(0.5 * (m + m.T))[-1])


def _brl_block(a: Any, b: Any, c: Any, p: np.ndarray, gamma: float) -> np.ndarray:
    """The bounded-real matrix [[AᵀP + PA + CᵀC, PB], [BᵀP, −γ²I]] written out here."""
    a = a.toarray() if hasattr(a, "toarray") else a
    c = c.toarray() if hasattr(c, "toarray") else c
    top = a.T @ p + p @ a + c.T @ c
    return np.block([[top, p @ b], [(p @ b).T, -(gamma**2) * np.eye(b.shape[1])]])


# ---------------------------------------------------------------------------------------
# verification without a solver
# ---------------------------------------------------------------------------------------


def test_verify_lyapunov_accepts_the_natural_functional() -> None:
    r"""P = D⁻¹ ⊗ W proves stability whenever λmin(K + Kᵀ) > −2 (DESIGN.md §2).

    Reference: PA = I ⊗ WL − K ⊗ e_N e_Nᵀ (W e_N = (h/2) e_N, B = D ⊗ (2/h) e_N), so
    AᵀP + PA = 2 I ⊗ WL − (K + Kᵀ) ⊗ e_N e_Nᵀ, the form −2(Σ|Δy|²/h + y_Nᵀ sym(K) y_N);
    negative definite by the discrete Agmon inequality |y_N|² ≤ Σ|Δy|²/h. Checked also by
    an eigenvalue computation written out here.
    """
    for d, k in [
        (D_PAPER, K_PAPER),
        (D_FULL, K_FULL),
        (D_PAPER, [-0.9, 3.0]),
        (D_FULL, [0.0, 0.0]),
    ]:
        n = 9
        a = _closed_loop(d, k, n)
        p = _natural_p(d, n)
        check = verify_lyapunov(a, p)
        assert check.ok, check.reason
        assert check.margin is not None and check.margin > 0
        assert _lam_max(a.T @ p + p @ a) < 0


def test_verify_lyapunov_refuses_bad_witnesses() -> None:
    """Indefinite P, non-finite P, an unstable A and a marginal A are refused.

    Reference: Lyapunov's theorem — no P ≻ 0 has AᵀP + PA ≺ 0 when A has an eigenvalue with
    Re ≥ 0. K = diag(−2, 5) is unstable (k < −1, DESIGN.md §2); K = diag(−1, 5) has the
    chain eigenvalue 0 exactly (g(0) = 1 + k = 0 in tests/_chain_reference.py), where the
    natural P gives AᵀP + PA singular: the rounding margin must reject it, not accept λmax ≈
    −1e−18.
    """
    n = 8
    a = _closed_loop(D_PAPER, K_PAPER, n)
    p = _natural_p(D_PAPER, n)
    indefinite = p.copy()
    indefinite[0, 0] = -indefinite[0, 0]
    check = verify_lyapunov(a, indefinite)
    assert not check.ok and "positive definite" in check.reason
    with_nan = p.copy()
    with_nan[2, 3] = np.nan
    check = verify_lyapunov(a, with_nan)
    assert not check.ok and "non-finite" in check.reason
    assert not verify_lyapunov(a, np.zeros_like(p)).ok

    rng = np.random.default_rng(1)
    m = rng.standard_normal((2 * n, 2 * n))
    spd = m @ m.T + 2 * n * np.eye(2 * n)
    for k in ([-2.0, 5.0], [-1.0, 5.0]):
        a_bad = _closed_loop(D_PAPER, k, n)
        assert _decay(a_bad) <= 1e-12
        for cand in (p, np.eye(2 * n), spd):
            check = verify_lyapunov(a_bad, cand)
            assert not check.ok
        # the best the solver can do for an unstable loop: P solving AᵀP + PA = −I is indefinite
        if k[0] < -1:
            lyap = la.solve_continuous_lyapunov(a_bad.T, -np.eye(2 * n))
            assert not verify_lyapunov(a_bad, lyap).ok


@pytest.mark.parametrize(
    ("d", "k"),
    [
        (D_PAPER, K_PAPER),
        (D_PAPER, [0.0, 0.0]),
        (D_PAPER, [-0.5, 3.0]),
        (D_FULL, [[2.0, 0.5], [0.5, 1.0]]),  # non-diagonal D, symmetric K: still P-normal
    ],
)
def test_verify_decay_rate_equals_spectral_rate_when_p_normal(d: Any, k: Any) -> None:
    r"""With P = D⁻¹ ⊗ W and symmetric K the proved α is the spectral decay rate (to 1e-8).

    Reference (derived): PA = I ⊗ WL − K ⊗ e_N e_Nᵀ is symmetric when K is (W L is
    symmetric, §3), so A is self-adjoint in the P inner product: A = P⁻¹S, S = Sᵀ. Then
    AᵀP + PA = 2S and λmin(−(AᵀP + PA), P) = 2 min(−λ(P⁻¹S)) = 2·(decay rate), so
    α = ½λmin = −max Re λ(A) exactly; the package shrinks it by ≤ 1e-9 for rounding. The
    returned α must never exceed the dense spectral rate, and AᵀP + PA + 2αP ≺ 0 is
    re-checked here.
    """
    n = 12
    a = _closed_loop(d, k, n)
    p = _natural_p(d, n)
    np.testing.assert_allclose(p @ a, (p @ a).T, atol=1e-12 * np.abs(p @ a).max())
    true = _decay(a)
    check = verify_decay_rate(a, p)
    assert check.ok, check.reason
    assert check.value is not None
    assert check.value <= true
    assert check.value >= true * (1 - 1e-8)
    assert _lam_max(a.T @ p + p @ a + 2 * check.value * p) < 0


def test_verify_decay_rate_is_a_lower_bound_for_non_normal_loops() -> None:
    """Non-symmetric K: any P proves α ≤ the spectral decay rate; a bad P proves nothing.

    Reference: if AᵀP + PA + 2αP ≺ 0 then every eigenvector v gives 2(Re λ + α) vᴴPv < 0,
    so α < −max Re λ (dense eigenvalues). P from the Lyapunov equation AᵀP + PA = −I and the
    natural P are both tried; an indefinite P is refused as in verify_lyapunov.
    """
    n = 10
    a = _closed_loop(D_FULL, K_FULL, n)
    true = _decay(a)
    for p in (_natural_p(D_FULL, n), la.solve_continuous_lyapunov(a.T, -np.eye(2 * n))):
        check = verify_decay_rate(a, p)
        assert check.ok and check.value is not None
        assert 0 < check.value < true
        assert _lam_max(a.T @ p + p @ a + 2 * check.value * p) < 0
    assert not verify_decay_rate(a, -_natural_p(D_FULL, n)).ok
    assert not verify_decay_rate(_closed_loop(D_PAPER, [-2.0, 5.0], n), _natural_p(D_PAPER, n)).ok


@pytest.fixture(scope="module")
def paper_brl() -> dict[str, Any]:
    """Dense bounded-real certificates for the paper's chain, N = 10, both channels."""
    out = {}
    for ch in ("w->leader_error", "w->formation_error"):
        out[ch] = (
            bounded_real_certificate(PAPER, 10, channel=ch, structure="dense"),
            hinf_norm(PAPER, 10, channel=ch).hinf,
            channel_operator(PAPER, 10, ch),
        )
    return out


@pytest.mark.parametrize("channel", ["w->leader_error", "w->formation_error"])
def test_verify_bounded_real_returns_what_p_proves(
    paper_brl: dict[str, Any], channel: str
) -> None:
    r"""A verified P proves a γ ≥ H∞; a γ claimed below H∞ fails the LMI; bad P are refused.

    Reference: the bounded-real lemma — if the block LMI holds with γ then ‖H‖∞ < γ, so no P
    satisfies it for γ < ‖H‖∞ (H∞ from the frequency sweep, equal to slycot in
    test_gains). Claiming γ = 0.999·H∞ with the verified P is checked here by the block
    matrix's largest eigenvalue (> 0: the claim is false). Scaling P by 2 gives another
    witness, again with γ ≥ H∞; −P, 10⁻⁹P (CᵀC dominates) and a NaN entry prove nothing.
    """
    cert, hinf, op = paper_brl[channel]
    assert cert.verified and cert.P is not None
    p = cert.P
    check = verify_bounded_real(op.A, op.B, op.C, p)
    assert check.ok and check.value is not None
    assert check.value >= hinf
    assert _lam_max(_brl_block(op.A, op.B, op.C, p, check.value)) < 0
    assert _lam_max(_brl_block(op.A, op.B, op.C, p, 0.999 * hinf)) > 0  # the false claim
    doubled = verify_bounded_real(op.A, op.B, op.C, 2.0 * p)
    if doubled.ok:
        assert doubled.value is not None and doubled.value >= hinf
    for bad in (-p, 1e-9 * p):
        assert not verify_bounded_real(op.A, op.B, op.C, bad).ok
    p_nan = p.copy()
    p_nan[0, 1] = p_nan[1, 0] = np.nan
    check = verify_bounded_real(op.A, op.B, op.C, p_nan)
    assert not check.ok and "non-finite" in check.reason


def test_verify_bounded_real_never_below_hinf_for_any_scale() -> None:
    """Over 49 scales c of c·(D⁻¹ ⊗ W), every verified γ is ≥ H∞ (non-diagonal D, K).

    Reference: the bounded-real lemma (previous test); H∞ by the sweep (checked against
    slycot and a brute-force grid in test_gains). At least one scale must verify, or the
    test would not test anything.
    """
    n = 8
    net = FormationNetwork(D_FULL, K_FULL)
    for ch in ("w->leader_error", "w->formation_error"):
        op = channel_operator(net, n, ch)
        hinf = hinf_norm(net, n, channel=ch).hinf
        base = _natural_p(D_FULL, n)
        proved = []
        for c in np.geomspace(1e-6, 1e6, 49):
            check = verify_bounded_real(op.A, op.B, op.C, c * base)
            if check.ok:
                assert check.value is not None
                proved.append(check.value)
        assert proved
        assert min(proved) >= hinf


# ---------------------------------------------------------------------------------------
# the solved certificates
# ---------------------------------------------------------------------------------------


def test_paper_certificates_dense(paper_brl: dict[str, Any]) -> None:
    r"""Paper chain, N = 10, dense P: Lyapunov, decay rate and both bounded-real LMIs verify.

    Reference: the dense spectrum (decay rate) and H∞ by the sweep. The reported γ is the
    verified one: ≥ H∞, within 1e-3 relative of it for the leader channel (the LMI optimum
    is H∞ itself); the decay α ≤ the spectral rate and ≥ the target aimed for, up to the
    1e-6 shrink of the verification. The returned P are re-checked here by eigenvalues.
    """
    n = 10
    a = _closed_loop(D_PAPER, K_PAPER, n)
    lyap = lyapunov_certificate(PAPER, n, structure="dense")
    assert lyap.verified and lyap.kind == "lyapunov" and lyap.value is None
    assert lyap.P is not None
    assert np.linalg.eigvalsh(lyap.P)[0] > 0 and _lam_max(a.T @ lyap.P + lyap.P @ a) < 0
    true = _decay(a)
    dec = decay_rate_certificate(PAPER, n, target=0.999 * true, structure="dense")
    assert dec.verified and dec.value is not None
    assert 0.999 * true * (1 - 1e-6) <= dec.value <= true
    for ch, (cert, hinf, _) in paper_brl.items():
        assert cert.verified, cert.reason
        assert cert.channel == ch and cert.structure == "dense"
        assert cert.value is not None and cert.value >= hinf
        if ch == "w->leader_error":
            assert cert.value <= hinf * (1 + 1e-3)
        assert cert.solver_status == "optimal" and cert.solver == "CLARABEL"
        assert cert.margin is not None and cert.margin > 0
        json.dumps(cert.to_dict(), allow_nan=False)


@pytest.mark.parametrize(("d", "k"), [(D_PAPER, K_PAPER), (D_FULL, K_FULL)])
def test_block_diagonal_certificates(d: Any, k: Any) -> None:
    """Block-diagonal P (N = 16): verified, γ ≥ H∞ for both channels, α ≤ spectral rate.

    Reference: H∞ by the sweep, dense eigenvalues; the block-diagonal family contains the
    natural P = D⁻¹ ⊗ W, so Lyapunov must be feasible whenever λmin(K + Kᵀ) > −2.
    """
    n = 16
    net = FormationNetwork(d, k)
    assert lyapunov_certificate(net, n, structure="block-diagonal").verified
    true = _decay(_closed_loop(d, k, n))
    dec = decay_rate_certificate(net, n, target=0.5 * true, structure="block-diagonal")
    assert dec.verified and dec.value is not None and 0.5 * true * (1 - 1e-6) <= dec.value <= true
    for ch in ("w->leader_error", "w->formation_error"):
        cert = bounded_real_certificate(net, n, channel=ch, structure="block-diagonal")
        assert cert.verified, cert.reason
        assert cert.value is not None and cert.value >= hinf_norm(net, n, channel=ch).hinf


def test_unstable_loop_is_never_verified() -> None:
    """K = diag(−2, 5): every LMI is infeasible ("failed"), never "verified".

    Reference: Lyapunov's theorem and the unstable Robin mode for k < −1 (DESIGN.md §2).
    """
    net = FormationNetwork(D_PAPER, [-2.0, 5.0])
    certs = [
        lyapunov_certificate(net, 6),
        decay_rate_certificate(net, 6, target=0.01),
        bounded_real_certificate(net, 6),
        lyapunov_certificate(net, 6, structure="block-diagonal"),
    ]
    for cert in certs:
        assert cert.status in ("failed", "inconclusive")
        assert not cert.verified and cert.value is None and cert.reason


# ---------------------------------------------------------------------------------------
# a solver that lies or fails
# ---------------------------------------------------------------------------------------


@pytest.fixture
def patch_solve(monkeypatch: pytest.MonkeyPatch) -> Callable[[Callable[..., Any]], None]:
    """Replace cvxpy.Problem.solve by ``fake(problem, real_solve, *args, **kwargs)``."""
    real = cp.Problem.solve

    def install(fake: Callable[..., Any]) -> None:
        def solve(self: Any, *args: Any, **kwargs: Any) -> Any:
            return fake(self, real, *args, **kwargs)

        monkeypatch.setattr(cp.Problem, "solve", solve)

    return install


def _scalar_variables(problem: Any) -> list[Any]:
    return [v for v in problem.variables() if v.ndim == 0]


def test_optimistic_solver_gamma_is_not_a_bound(
    patch_solve: Callable[[Callable[..., Any]], None],
) -> None:
    r"""The solver reports γ² four times too small: the certificate still reports what P proves.

    Reference: DESIGN.md §4 — "the reported γ is the verified one, never the solver's raw
    value". After a genuine solve the γ² variable is overwritten with a quarter of its value
    (raw γ = half the true gain); the certificate must keep ``solver_value`` below H∞ for
    comparison only, and ``value`` (the bound) must be the γ the returned P proves: ≥ H∞.
    """

    def optimistic(problem: Any, real: Any, *args: Any, **kwargs: Any) -> Any:
        out = real(problem, *args, **kwargs)
        for v in _scalar_variables(problem):
            v.value = 0.25 * v.value
        return out

    patch_solve(optimistic)
    n = 8
    for ch in ("w->leader_error", "w->formation_error"):
        hinf = hinf_norm(PAPER, n, channel=ch).hinf
        cert = bounded_real_certificate(PAPER, n, channel=ch)
        assert cert.solver_value is not None and cert.solver_value < 0.6 * hinf
        assert cert.verified
        assert cert.value is not None and cert.value >= hinf
        assert cert.value != cert.solver_value


@pytest.mark.parametrize("kind", ["lyapunov", "bounded_real"])
def test_solver_p_that_fails_the_lmi_is_not_verified(
    patch_solve: Callable[[Callable[..., Any]], None], kind: str
) -> None:
    """The solver says "optimal" but returns a P that violates the LMI: "inconclusive".

    Reference: Lyapunov / bounded-real lemma; P̃ = −I is not positive definite, and
    P̃ = 10⁻⁹I leaves CᵀC ⪰ 0 uncompensated, so AᵀP + PA + CᵀC has a positive eigenvalue.
    """
    bad = -1.0 if kind == "lyapunov" else 1e-9

    def corrupt(problem: Any, real: Any, *args: Any, **kwargs: Any) -> Any:
        out = real(problem, *args, **kwargs)
        for v in problem.variables():
            if v.ndim == 2:
                v.value = bad * np.eye(v.shape[0])
        return out

    patch_solve(corrupt)
    if kind == "lyapunov":
        cert = lyapunov_certificate(PAPER, 6, structure="dense")
    else:
        cert = bounded_real_certificate(PAPER, 6, structure="dense")
    assert cert.status == "inconclusive"
    assert cert.solver_status == "optimal"
    assert "does not pass" in cert.reason
    assert cert.value is None


def _raise_solver_error(problem: Any, real: Any, *args: Any, **kwargs: Any) -> Any:
    raise cp.error.SolverError("mock: Clarabel gave up")


def _crash(problem: Any, real: Any, *args: Any, **kwargs: Any) -> Any:
    raise RuntimeError("mock: segfault-like crash")


def _inaccurate(problem: Any, real: Any, *args: Any, **kwargs: Any) -> Any:
    out = real(problem, *args, **kwargs)
    problem._status = "optimal_inaccurate"
    return out


def _infeasible(problem: Any, real: Any, *args: Any, **kwargs: Any) -> Any:
    problem._status = "infeasible"
    return None


def _optimal_without_solution(problem: Any, real: Any, *args: Any, **kwargs: Any) -> Any:
    problem._status = "optimal"
    return None


def _unbounded(problem: Any, real: Any, *args: Any, **kwargs: Any) -> Any:
    problem._status = "unbounded"
    return None


SOLVER_FAILURES = [
    (_raise_solver_error, "inconclusive", "solver error"),
    (_crash, "inconclusive", "RuntimeError"),
    (_inaccurate, "inconclusive", "optimal_inaccurate"),
    (_infeasible, "failed", "infeasible"),
    (_optimal_without_solution, "inconclusive", "no usable P"),
    (_unbounded, "inconclusive", "unbounded"),
]


def _all_certificates(net: FormationNetwork, n: int) -> list[LMICertificate]:
    return [
        lyapunov_certificate(net, n),
        decay_rate_certificate(net, n, target=0.05),
        bounded_real_certificate(net, n, channel="w->leader_error"),
        bounded_real_certificate(net, n, channel="w->formation_error", structure="block-diagonal"),
    ]


@pytest.mark.parametrize(
    ("fake", "status", "fragment"), SOLVER_FAILURES, ids=[f[0].__name__ for f in SOLVER_FAILURES]
)
def test_solver_failures_are_never_verified(
    patch_solve: Callable[[Callable[..., Any]], None],
    fake: Callable[..., Any],
    status: str,
    fragment: str,
) -> None:
    """SolverError, a crash, optimal_inaccurate, infeasible, no solution: never "verified".

    Reference: DESIGN.md §4 — status verified | failed | inconclusive with its reason;
    failure comes back as data (STYLE.md), not as an exception and never as a bound.
    """
    patch_solve(fake)
    for cert in _all_certificates(PAPER, 5):
        assert cert.status == status, (cert.kind, cert.reason)
        assert fragment in cert.reason
        assert cert.value is None and cert.P is None
        json.dumps(cert.to_dict(), allow_nan=False)


def test_missing_solver_is_inconclusive(monkeypatch: pytest.MonkeyPatch) -> None:
    """Clarabel reported missing by cvxpy.installed_solvers: "inconclusive", solver named.

    Reference: DESIGN.md §4 (no solver ⇒ nothing certified, with the reason).
    """
    installed = [s for s in cp.installed_solvers() if s != "CLARABEL"]
    monkeypatch.setattr(cp, "installed_solvers", lambda: installed)
    for cert in _all_certificates(PAPER, 5):
        assert cert.status == "inconclusive"
        assert "CLARABEL" in cert.reason and "not installed" in cert.reason
        assert cert.value is None and cert.solver_value is None


def test_lmi_arguments_refused() -> None:
    """Unknown ``structure`` and ``channel`` are refused naming the argument (STYLE.md §6)."""
    with refused(ParameterError, "`structure`", "'sparse'"):
        lyapunov_certificate(PAPER, 4, structure="sparse")
    with refused(ParameterError, "`channel`"):
        bounded_real_certificate(PAPER, 4, channel="u->y")
