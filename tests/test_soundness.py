"""Soundness of the certificates over random D, K, N (property tests with hypothesis).

A certificate may only say "verified" when the claim is true. The truth is computed here,
independently of the package, from DESIGN.md §3:

- the closed-loop chain :math:`A = D \\otimes L - \\tfrac{2}{h}(DK) \\otimes e_N e_N^T`,
  :math:`L = \\mathrm{tridiag}(1, -2, 1)/h^2` with the ghost-node row
  :math:`(2, -2)/h^2` at the leader, the input :math:`B = D \\otimes \\tfrac{2}{h} e_N`, the
  outputs :math:`C_{\\mathrm{leader}} = I \\otimes e_N^T` and
  :math:`C_z = I \\otimes W^{1/2}`, :math:`W = h\\,\\mathrm{diag}(1, \\dots, 1, \\tfrac12)`,
  all built by hand with numpy (the package's ``closed_loop_A`` is not used);
- stability from a dense ``numpy.linalg.eigvals`` of that A;
- a lower bound of the H∞ norm: :math:`\\sigma_{\\max}(C(j\\omega I - A)^{-1}B)` at ω = 0, on a
  fine logarithmic grid spanning the spectrum, and at every :math:`|\\mathrm{Im}\\,\\lambda|`
  (each sample is a lower bound of the supremum).

Properties: (a) a verified Lyapunov certificate / stability status implies max Re λ < 0,
and an unstable chain gets "failed"; (b) a verified γ is never below the true gain's lower
bound; (c) every status that is not "verified" carries a reason; (d) the certificate JSON
has no NaN/inf.

Run size: 25 examples per property by default (block-diagonal P, a few seconds each);
``CONTINUUM_CTRL_PROPERTY_EXAMPLES=1000`` (or ``CONTINUUM_CTRL_SLOW=1``, which means 1000)
gives the nightly run, which also draws dense P.
"""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
import scipy.linalg as la
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

import continuum_ctrl as cc
from continuum_ctrl.analysis.lmi import (
    bounded_real_certificate,
    lyapunov_certificate,
    verify_bounded_real,
    verify_lyapunov,
)
from continuum_ctrl.scenario import SCHEMES

_SLOW = os.environ.get("CONTINUUM_CTRL_SLOW", "") not in ("", "0")
EXAMPLES = int(os.environ.get("CONTINUUM_CTRL_PROPERTY_EXAMPLES", "1000" if _SLOW else "25"))
NIGHTLY = EXAMPLES >= 1000
STRUCTURES = ("block-diagonal", "dense") if NIGHTLY else ("block-diagonal",)
PROPERTY = settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
    print_blob=True,
)
CHANNELS = ("w->leader_error", "w->formation_error")


# -- the independent truth ---------------------------------------------------------------
@dataclass(frozen=True)
class Truth:
    """Hand-built closed-loop matrices of the chain and what dense numpy says about them."""

    A: np.ndarray
    B: np.ndarray
    C: dict[str, np.ndarray]
    eigenvalues: np.ndarray

    @property
    def max_real(self) -> float:
        return float(self.eigenvalues.real.max())

    @property
    def eig_tolerance(self) -> float:
        """Rounding band of the computed eigenvalues' real parts (1e-9 of the spectrum size)."""
        return 1e-9 * float(np.abs(self.eigenvalues).max())

    @property
    def clearly_unstable(self) -> bool:
        return self.max_real > self.eig_tolerance

    @property
    def clearly_stable(self) -> bool:
        return self.max_real < -self.eig_tolerance

    def gain_lower_bound(self, channel: str) -> tuple[float, float]:
        """(max σ_max(H(jω)) over the sampled ω, relative rounding allowance of that value)."""
        a, b, c = self.A, self.B, self.C[channel]
        n = a.shape[0]
        mags = np.abs(self.eigenvalues)
        omega = np.concatenate(
            [
                [0.0],
                np.geomspace(1e-4 * mags.min(), 1e2 * mags.max(), 800),
                np.abs(self.eigenvalues.imag),
            ]
        )
        m = 1j * omega[:, None, None] * np.eye(n) - a
        x = np.linalg.solve(m, np.broadcast_to(b, (omega.size, *b.shape)))
        sig = np.linalg.svd(c @ x, compute_uv=False)[:, 0]
        i = int(np.argmax(sig))
        # a value computed through a solve with condition number κ is good to ~ n·ε·κ
        allowance = 1e-9 + 10.0 * n * np.finfo(float).eps * float(np.linalg.cond(m[i]))
        return float(sig[i]), allowance


def truth(d: np.ndarray, k: np.ndarray, n: int) -> Truth:
    """DESIGN.md §3 by hand: A = D⊗L − (2/h)(DK)⊗e_N e_Nᵀ, B = D⊗(2/h)e_N, C's."""
    h = 1.0 / n
    lap = np.diag(-2.0 * np.ones(n)) + np.diag(np.ones(n - 1), 1) + np.diag(np.ones(n - 1), -1)
    lap[n - 1, n - 2] = 2.0  # ghost node y_{N+1} = y_{N-1} + 2h(U + w)
    lap /= h * h
    e_n = np.zeros(n)
    e_n[-1] = 1.0
    a = np.kron(d, lap) - (2.0 / h) * np.kron(d @ k, np.outer(e_n, e_n))
    b = np.kron(d, (2.0 / h) * e_n[:, None])
    w = np.full(n, h)
    w[-1] = 0.5 * h
    c = {
        "w->leader_error": np.kron(np.eye(2), e_n[None, :]),
        "w->formation_error": np.kron(np.eye(2), np.diag(np.sqrt(w))),
    }
    return Truth(a, b, c, np.linalg.eigvals(a))


# -- strategies -----------------------------------------------------------------------------
@st.composite
def diffusions(draw: st.DrawFn) -> np.ndarray:
    """SPD 2×2: eigenvalues log-uniform in [1e-3, 1], a random rotation."""
    e1, e2 = (10.0 ** draw(st.floats(-3.0, 0.0)) for _ in range(2))
    phi = draw(st.floats(0.0, np.pi))
    r = np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])
    d = r @ np.diag([e1, e2]) @ r.T
    return 0.5 * (d + d.T)


entries = st.floats(-3.0, 10.0, allow_nan=False, allow_infinity=False)


@st.composite
def gains(draw: st.DrawFn) -> np.ndarray:
    """K: diagonal, symmetric or general (non-symmetric), entries in [-3, 10]."""
    kind = draw(st.sampled_from(["diagonal", "symmetric", "general", "near-limit"]))
    if kind == "diagonal":
        return np.diag([draw(entries), draw(entries)])
    if kind == "symmetric":
        a, b, c = draw(entries), draw(entries), draw(entries)
        return np.array([[a, b], [b, c]])
    if kind == "general":
        return np.array([[draw(entries), draw(entries)], [draw(entries), draw(entries)]])
    # near k = −1, the chain's stability limit for a diagonal gain (DESIGN §2)
    eps = draw(st.sampled_from([-1e-2, -1e-3, 1e-3, 1e-2]))
    return np.diag([-1.0 + eps, draw(entries)])


@dataclass(frozen=True)
class Case:
    d: np.ndarray
    k: np.ndarray
    n: int
    structure: str
    scheme: str

    def network(self) -> cc.FormationNetwork:
        return cc.FormationNetwork(self.d, self.k)

    def __repr__(self) -> str:  # a failing example that can be pasted back in
        return (
            f"Case(d=np.array({self.d.tolist()!r}), k=np.array({self.k.tolist()!r}), "
            f"n={self.n}, structure={self.structure!r}, scheme={self.scheme!r})"
        )


cases = st.builds(
    Case,
    d=diffusions(),
    k=gains(),
    n=st.integers(2, 12),
    structure=st.sampled_from(STRUCTURES),
    scheme=st.sampled_from(SCHEMES),
)

# hand-picked cases every run includes (hypothesis runs explicit examples first)
PAPER = Case(np.diag([0.015, 0.015]), np.diag([5.0, 8.0]), 10, "block-diagonal", "chain")
UNSTABLE = Case(np.diag([0.015, 0.015]), np.diag([-2.0, 5.0]), 6, "block-diagonal", "chain")
MARGINAL = Case(np.diag([0.1, 0.01]), np.diag([-1.0, 5.0]), 5, "block-diagonal", "chain")
SKEW = Case(np.diag([0.5, 0.001]), np.array([[0.0, 10.0], [-10.0, 0.0]]), 8,
            "block-diagonal", "chain")
ALL_NEGATIVE = Case(np.array([[0.5, 0.2], [0.2, 0.1]]), np.full((2, 2), -3.0), 3,
                    "block-diagonal", "chain")


@contextmanager
def _scipy_optimize_nan_tolerated() -> Iterator[None]:
    """Tolerate NaN arithmetic *inside scipy.optimize only* (bug: functional_gain_bound feeds
    inf into minimize_scalar, see test_functional_gain_bound_keeps_away_from_inf); NaN
    anywhere else still raises, and the JSON is still checked for NaN/inf."""
    with warnings.catch_warnings(), np.errstate(invalid="warn"):
        warnings.filterwarnings("ignore", category=RuntimeWarning, module=r"scipy\.optimize")
        yield


def _certify(case: Case) -> Any:
    scenario = cc.Scenario(network=case.network(), n_agents=case.n, scheme=case.scheme)
    with _scipy_optimize_nan_tolerated():
        return scenario.certify(structure=case.structure, simulate=False)


def _reason_given(status: str, reason: Any, where: str) -> None:
    if status != "verified":
        assert isinstance(reason, str) and reason.strip(), (
            f"{where}: status {status} without reason"
        )


# -- (a), (b), (c): the LMI functions ---------------------------------------------------
@PROPERTY
@given(case=cases)
@example(case=PAPER)
@example(case=UNSTABLE)
@example(case=MARGINAL)
@example(case=SKEW)
@example(case=ALL_NEGATIVE)
def test_lmi_certificates_are_sound(case: Case) -> None:
    """verified ⇒ true (dense eigenvalues / frequency sweep); otherwise a reason is given."""
    net = case.network()
    tr = truth(net.diffusion, net.gain, case.n)
    lyap = lyapunov_certificate(net, case.n, structure=case.structure)
    assert lyap.status in ("verified", "failed", "inconclusive")
    _reason_given(lyap.status, lyap.reason, "lyapunov")
    if lyap.verified:
        assert tr.clearly_stable, f"Lyapunov verified but max Re λ = {tr.max_real:.3g}"
    if tr.clearly_unstable:
        assert lyap.status == "failed", (lyap.status, lyap.reason, tr.max_real)
    json.dumps(lyap.to_dict(), allow_nan=False)
    for ch in CHANNELS:
        cert = bounded_real_certificate(net, case.n, channel=ch, structure=case.structure)
        assert cert.status in ("verified", "failed", "inconclusive")
        _reason_given(cert.status, cert.reason, ch)
        json.dumps(cert.to_dict(), allow_nan=False)
        if not cert.verified:
            continue
        assert tr.clearly_stable, f"{ch}: γ verified, but max Re λ = {tr.max_real:.3g}"
        assert cert.value is not None and np.isfinite(cert.value)
        lower, allowance = tr.gain_lower_bound(ch)
        assert cert.value >= lower * (1.0 - allowance), (
            f"{ch}: verified γ = {cert.value!r} below the true gain ≥ {lower!r}"
        )


# -- (a)–(d): the assembled certificate -----------------------------------------------------
@PROPERTY
@given(case=cases)
@example(case=PAPER)
@example(case=UNSTABLE)
@example(case=SKEW)
def test_scenario_certificate_is_sound(case: Case) -> None:
    """Scenario.certify(simulate=False): stability and gains agree with the truth; JSON clean.

    Marginal loops (max Re λ within rounding of 0, e.g. det(I + K) = 0) are left to
    :func:`test_marginal_loop_is_not_certified_and_does_not_crash`, which fails today.
    """
    tr = truth(case.d, case.k, case.n)
    assume(tr.clearly_stable or tr.clearly_unstable)
    cert = _certify(case)
    data = cert.to_dict()
    text = json.dumps(data, allow_nan=False)  # (d)
    assert json.loads(text) == data

    stab = data["stability_certificate"]
    assert stab["status"] in ("verified", "failed", "inconclusive")
    _reason_given(stab["status"], stab["reason"], "stability_certificate")
    if stab["status"] == "verified":
        assert tr.clearly_stable, f"stability verified but max Re λ = {tr.max_real:.3g}"
        assert cert.certified_stable
    if tr.clearly_unstable:
        assert stab["status"] == "failed"
        assert not data["spectrum"]["stable"]
    if tr.clearly_stable:
        assert data["spectrum"]["stable"]

    for entry in data["lmi"]:
        assert entry["status"] in ("verified", "failed", "inconclusive")
        _reason_given(entry["status"], entry["reason"], f"lmi {entry['kind']}")
        if entry["status"] == "verified":
            assert tr.clearly_stable, entry
    for ch in CHANNELS:
        g = data["gains"][ch]
        assert g["status"] in ("verified", "inconclusive", "unbounded")
        _reason_given(g["status"], g["reason"], ch)
        if g["status"] == "verified":
            assert tr.clearly_stable, g
            lower, allowance = tr.gain_lower_bound(ch)
            assert g["upper_bound"] >= lower * (1.0 - allowance), (ch, g, lower)
            assert g["upper_bound"] >= g["hinf"] * (1.0 - 1e-9)
        if tr.clearly_unstable:
            assert g["status"] == "unbounded" and g["upper_bound"] is None


@PROPERTY
@given(case=cases)
@example(case=PAPER)
def test_tight_condition_with_margin_is_certified(case: Case) -> None:
    """λmin(K + Kᵀ) > −2 (with margin) proves stability for any D > 0 (DESIGN §2), so the
    certificate must come out "verified" there, solver or not (completeness where the
    natural functional P = D⁻¹ ⊗ W applies)."""
    k_sym_min = float(np.linalg.eigvalsh(case.k + case.k.T)[0])
    if k_sym_min <= -2.0 + 1e-2:
        return
    cert = _certify(case)
    tr = truth(case.d, case.k, case.n)
    assert tr.max_real < 0.0  # the theorem itself, checked independently
    assert cert.stability.status == "verified", cert.stability.reason


# -- the verifiers on their own, with an adversarial P -------------------------------------
@st.composite
def candidate_p(draw: st.DrawFn) -> tuple[Case, np.ndarray]:
    """A case and a symmetric P that an (inaccurate or wrong) solver might return: the
    solution of AᵀP + PA = −Q for a random Q ≻ 0, possibly sign-flipped or perturbed."""
    case = draw(cases)
    tr = truth(case.d, case.k, case.n)
    n = tr.A.shape[0]
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    g = rng.standard_normal((n, n))
    q = g @ g.T + n * np.eye(n)
    try:
        with warnings.catch_warnings():
            # a marginal A (eigenvalue pair summing to ~0) makes scipy warn and perturb;
            # treat it like a failed solve, deterministically (not only under pytest's
            # error::RuntimeWarning filter, where the warning escaped the strategy)
            warnings.simplefilter("error", RuntimeWarning)
            p = la.solve_continuous_lyapunov(tr.A.T, -q)
    except (la.LinAlgError, ValueError, RuntimeWarning):
        p = np.eye(n)
    if not np.all(np.isfinite(p)):
        p = np.eye(n)
    p = 0.5 * (p + p.T)
    if draw(st.booleans()):
        p = -p
    scale = draw(st.sampled_from([1e-3, 1.0, 1e3]))
    return case, scale * p


# the counterexample of the bug below (found by this test): K = diag(-3, -3), N = 4, and
# P = 10·X with AᵀX + XA = −I (X indefinite because A is unstable)
_UNSTABLE_P_CASE = Case(np.diag([0.015, 0.015]), np.diag([-3.0, -3.0]), 4,
                        "block-diagonal", "chain")


def _unstable_p() -> np.ndarray:
    tr = truth(_UNSTABLE_P_CASE.d, _UNSTABLE_P_CASE.k, _UNSTABLE_P_CASE.n)
    return 10.0 * la.solve_continuous_lyapunov(tr.A.T, -np.eye(tr.A.shape[0]))


@PROPERTY
@given(cp=candidate_p())
def test_verify_lyapunov_is_sound_for_any_p(cp: tuple[Case, np.ndarray]) -> None:
    """verify_lyapunov(A, P).ok ⇒ A is Hurwitz (checked by dense eigenvalues)."""
    case, p = cp
    tr = truth(case.d, case.k, case.n)
    check = verify_lyapunov(tr.A, p)
    if check.ok:
        assert tr.clearly_stable, (check, tr.max_real)
    else:
        assert check.reason


@pytest.mark.xfail(
    strict=True,
    reason="BUG continuum_ctrl/analysis/lmi.py verify_bounded_real: P ≻ 0 is never checked, "
    "so an indefinite P 'proves' a finite γ for an unstable loop (K = diag(-3, -3), N = 4: "
    "γ ≈ 1.41 reported verified, true gain infinite)",
)
@PROPERTY
@given(cp=candidate_p())
@example(cp=(_UNSTABLE_P_CASE, _unstable_p()))
def test_verify_bounded_real_is_sound_for_any_p(cp: tuple[Case, np.ndarray]) -> None:
    """verify_bounded_real(A, B, C, P).ok ⇒ A Hurwitz and γ ≥ the true gain (lower bound)."""
    case, p = cp
    tr = truth(case.d, case.k, case.n)
    for ch in CHANNELS:
        check = verify_bounded_real(tr.A, tr.B, tr.C[ch], p)
        if not check.ok:
            assert check.reason
            continue
        assert tr.clearly_stable, f"{ch}: γ = {check.value} 'proved', max Re λ = {tr.max_real}"
        lower, allowance = tr.gain_lower_bound(ch)
        assert check.value is not None and check.value >= lower * (1.0 - allowance)


@PROPERTY
@given(cp=candidate_p())
def test_verify_bounded_real_is_sound_for_stable_loops(cp: tuple[Case, np.ndarray]) -> None:
    """For a Hurwitz A, AᵀP + PA ≺ 0 forces P ≻ 0, so the bounded-real check is sound there:
    verified γ ≥ the true gain (frequency-sweep lower bound)."""
    case, p = cp
    tr = truth(case.d, case.k, case.n)
    if not tr.clearly_stable:
        return
    for ch in CHANNELS:
        check = verify_bounded_real(tr.A, tr.B, tr.C[ch], p)
        if check.ok:
            lower, allowance = tr.gain_lower_bound(ch)
            assert check.value is not None and check.value >= lower * (1.0 - allowance)
        else:
            assert check.reason


def test_truth_matches_the_analytic_dc_gain() -> None:
    """The hand-built truth is itself right: the chain's leader-error DC gain is exactly
    (I + K)⁻¹ (straight lines are exact for finite differences, DESIGN §2), and k = −2 < −1
    is unstable."""
    d, k = np.diag([0.015, 0.03]), np.diag([5.0, 8.0])
    tr = truth(d, k, 7)
    h0 = tr.C["w->leader_error"] @ np.linalg.solve(-tr.A, tr.B)
    np.testing.assert_allclose(h0, np.linalg.inv(np.eye(2) + k), rtol=1e-10)
    lower, _ = tr.gain_lower_bound("w->leader_error")
    assert lower == pytest.approx(1.0 / 6.0, rel=1e-9)  # ‖G‖∞ = G(0) = 1/(1 + k_min)
    assert truth(d, np.diag([-2.0, 5.0]), 7).clearly_unstable
    assert truth(d, k, 7).clearly_stable


@pytest.mark.xfail(
    strict=True,
    raises=(AssertionError, cc.errors.ContinuumCtrlError, np.linalg.LinAlgError),
    reason="BUG continuum_ctrl/analysis/spectrum.py SpectrumResult.stable is decay_rate > 0 "
    "with no rounding band: a marginal loop (K = diag(-1, 5): eigenvalue exactly 0, computed "
    "as -6.5e-17) counts as stable; then hinf_norm's ω = 0 factorisation raises "
    "SimulationError (D = diag(0.1, 0.01), N = 5; the CLI calls it bad input, exit 2) or "
    "certificate._theorem2 solves with the singular I + K (LinAlgError traceback, exit 1)",
)
@pytest.mark.parametrize(
    ("d", "n"), [(np.diag([0.1, 0.01]), 5), (np.diag([0.015, 0.015]), 10)], ids=["lu", "solve"]
)
def test_marginal_loop_is_not_certified_and_does_not_crash(d: np.ndarray, n: int) -> None:
    """K = diag(−1, 5): k = −1 is the stability limit; the chain has the straight-line
    equilibrium y = θc with (I + K)c = 0 (DESIGN §2), i.e. the eigenvalue 0 exactly, so
    it is not exponentially stable and nothing may be certified — but a report is due."""
    k = np.diag([-1.0, 5.0])
    tr = truth(d, k, n)
    assert not tr.clearly_stable and not tr.clearly_unstable  # 0 up to rounding
    cert = cc.Scenario(network=cc.FormationNetwork(d, k), n_agents=n).certify(simulate=False)
    data = cert.to_dict()
    json.dumps(data, allow_nan=False)
    assert data["stability_certificate"]["status"] != "verified"
    assert data["spectrum"]["stable"] is False
    for ch in CHANNELS:
        assert data["gains"][ch]["status"] != "verified"


@pytest.mark.xfail(
    strict=True,
    raises=FloatingPointError,
    reason="BUG continuum_ctrl/analysis/paper.py functional_gain_bound (line ~231): the "
    "bounded minimize_scalar is bracketed next to grid points where γ(c) = inf, so scipy "
    "computes inf − inf (RuntimeWarning 'invalid value' in production: the CLI prints it "
    "as warning lines; FloatingPointError under the test suite's strict errstate)",
)
def test_functional_gain_bound_keeps_away_from_inf() -> None:
    """K = 0, D = diag(1, 0.01), N = 2: certify() must not do NaN arithmetic anywhere."""
    net = cc.FormationNetwork(np.diag([1.0, 0.01]), np.zeros((2, 2)))
    cc.Scenario(network=net, n_agents=2).certify(structure="block-diagonal", simulate=False)
