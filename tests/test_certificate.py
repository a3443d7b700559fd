r"""The certificate of a scenario (``analysis.certificate``, ``Scenario.certify``).

References: the JSON layout of DESIGN.md §6; the analytic gains 1/(1 + k) and
1/(√3(1 + k)) of §2 with the chain's exact DC profile (Σ W_iθ_i² = 1/3 + h²/6, see
test_gains); the Robin stability region k > −1 and the tight condition λmin(K + Kᵀ) > −2;
the rule of §4 that only independently verified evidence is "verified".
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest
from _refusal import refused

import continuum_ctrl.analysis.certificate as certificate_module
from continuum_ctrl import FormationNetwork, Scenario
from continuum_ctrl.analysis.gains import GainResult, hinf_norm
from continuum_ctrl.errors import ParameterError

cp = pytest.importorskip("cvxpy")

D_PAPER = np.array([[0.015, 0.0], [0.0, 0.015]])
D_FULL = np.array([[0.02, 0.005], [0.005, 0.01]])
K_FULL = np.array([[2.0, 0.5], [-0.3, 1.0]])
CHANNELS = ("w->leader_error", "w->formation_error")

SECTIONS = {
    "discretisation": {"scheme", "n_agents", "n_states"},
    "paper_condition": {"sigma1", "sigma2", "sigma3", "holds"},
    "tight_condition": {"lambda_min_K_sym", "holds"},
    "spectrum": {"decay_rate", "analytic_decay_rate", "slowest"},
    "stability_certificate": {"status", "method", "margin"},
    "paper_bounds": {"l2_gain_bound"},
}
GAIN_KEYS = {"hinf", "peak_frequency", "upper_bound", "status", "analytic"}


def _json(cert: Any) -> dict[str, Any]:
    """The certificate through a strict JSON round trip (no NaN/inf allowed)."""
    return json.loads(json.dumps(cert.to_dict(), allow_nan=False))


def _scenario(k: Any, d: Any = D_PAPER, n: int = 10) -> Scenario:
    return Scenario(network=FormationNetwork(d, k, ((0.0, 1.0), (0.0, 0.5))), n_agents=n)


@pytest.fixture(scope="module")
def paper() -> Any:
    return Scenario().certify()


def test_paper_certificate_has_every_section(paper: Any) -> None:
    """Scenario(): every DESIGN.md §6 section and key, JSON with allow_nan=False.

    Reference: DESIGN.md §6 (the certificate JSON layout); the paper's chain has N = 10
    agents and 2N = 20 states, and is certified stable (exit status 0).
    """
    out = _json(paper)
    for section, keys in SECTIONS.items():
        assert keys <= set(out[section]), (section, set(out[section]))
    assert out["discretisation"] == {"scheme": "chain", "n_agents": 10, "n_states": 20}
    assert set(out["gains"]) >= set(CHANNELS)
    for ch in CHANNELS:
        assert GAIN_KEYS <= set(out["gains"][ch])
    assert out["theorems"] and all(
        set(c) == {"claim", "holds", "evidence"} and c["holds"] in (True, False, None)
        for c in out["theorems"]
    )
    assert isinstance(out["spectrum"]["slowest"], list) and out["spectrum"]["slowest"]
    assert out["stability_certificate"]["status"] == "verified"
    assert out["paper_condition"]["holds"] is True and out["tight_condition"]["holds"] is True
    assert paper.exit_status == 0 and paper.certified_stable
    assert "Certified for the chain of N = 10 agents" in out["verdict"]


def test_paper_gains(paper: Any) -> None:
    r"""Leader gain = 1/(1 + 5) to 1e-6; formation gain = √(1/3 + h²/6)/6; bounds verified.

    Reference: DESIGN.md §2 (‖G‖∞ = 1/(1 + k), k = min diagonal gain = 5 gives the larger
    gain) and the chain's exact DC profile θ_i w̄/(1 + k) (test_gains). The verified upper
    bound must be ≥ the frequency-domain value and, with the dense P of N ≤ 12, within 1e-3
    relative of it for the leader channel.
    """
    gains = _json(paper)["gains"]
    lead, form = gains["w->leader_error"], gains["w->formation_error"]
    assert lead["hinf"] == pytest.approx(1 / 6, abs=1e-6)
    assert lead["analytic"] == pytest.approx(1 / 6, rel=1e-12)
    assert lead["peak_frequency"] == 0.0
    assert form["hinf"] == pytest.approx(np.sqrt(1 / 3 + 0.01 / 6) / 6, rel=1e-9)
    assert form["analytic"] == pytest.approx(1 / (6 * np.sqrt(3)), rel=1e-12)
    for g in (lead, form):
        assert g["status"] == "verified"
        assert g["upper_bound"] >= g["hinf"]
    assert lead["upper_bound"] <= lead["hinf"] * (1 + 1e-3)
    brl = [c for c in paper.lmis if c.kind == "bounded_real"]
    assert {c.structure for c in brl} == {"dense"}
    assert paper.spectrum.decay_rate > 0
    assert _json(paper)["spectrum"]["analytic_decay_rate"] == pytest.approx(
        paper.spectrum.analytic_decay_rate
    )


def test_formation_gain_converges_second_order(paper: Any) -> None:
    r"""The certified formation gain → 1/(√3(1 + k)) with observed order 2 over N = 10, 20, 40.

    Reference: DESIGN.md §2 (continuum 1/(√3(1+k))) and the exact chain value
    √(1/3 + h²/6)/(1 + k), whose error is ≈ h²/(4√3(1+k)): order log2(e_N/e_2N) = 2 ± 0.05.
    N = 10 and 20 are full certificates (N = 20 with the block-diagonal P, whose verified
    bound must still be ≥ H∞); N = 40 uses the same ``hinf_norm`` that certify calls, to
    keep the LMI solves out of the loop.
    """
    limit = 1 / (6 * np.sqrt(3))
    errors = [abs(paper.gains["w->formation_error"].hinf - limit)]
    cert = Scenario(n_agents=20).certify(simulate=False)
    g = _json(cert)["gains"]["w->formation_error"]
    assert g["status"] == "verified" and g["upper_bound"] >= g["hinf"]
    assert {c.structure for c in cert.lmis} == {"block-diagonal"}
    errors.append(abs(g["hinf"] - limit))
    errors.append(
        abs(hinf_norm(Scenario().network, 40, channel="w->formation_error").hinf - limit)
    )
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    np.testing.assert_allclose(orders, 2.0, atol=0.05)


@pytest.mark.parametrize("n", [10])
def test_unstable_gains_are_never_certified(n: int) -> None:
    """K = diag(−2, 5): stability "failed", decay rate < 0, gains "unbounded", exit status 3.

    Reference: DESIGN.md §2 — k = −2 < −1 gives the unstable Robin mode, eigenvalue
    ≈ +dν² (ν = 1.915, +0.055 for d = 0.015); an unstable loop has no finite L2 gain, which
    JSON writes as null.
    """
    cert = _scenario([-2.0, 5.0], n=n).certify()
    out = _json(cert)
    assert out["stability_certificate"]["status"] == "failed"
    assert out["spectrum"]["decay_rate"] < 0
    assert out["spectrum"]["stable"] is False
    for ch in CHANNELS:
        g = out["gains"][ch]
        assert g["status"] == "unbounded"
        assert g["hinf"] is None and g["upper_bound"] is None
    assert all(c["status"] != "verified" for c in out["lmi"])
    assert cert.exit_status == 3 and not cert.certified_stable
    theorem3 = [c for c in out["theorems"] if c["claim"].startswith("Theorem 3")]
    assert theorem3 and theorem3[0]["holds"] is False
    assert "Not stable" in out["verdict"]


def test_unstable_gains_are_never_certified_for_large_chains() -> None:
    """N = 1500 (shift-invert spectrum), K = diag(−20, 5): still "failed", never "stable".

    Reference: the chain's unstable eigenvalue for k = −20 is ≈ dν² ≈ 6.0 (dispersion
    relation, tests/_chain_reference.py; ν ≈ 20 from tanh ν = ν/20). Nothing about this
    loop may be reported as stable or as a finite gain, for any N.
    """
    cert = _scenario([-20.0, 5.0], n=1500).certify(simulate=False)
    out = _json(cert)
    assert out["spectrum"]["decay_rate"] < 0
    assert out["stability_certificate"]["status"] == "failed"
    for ch in CHANNELS:
        assert out["gains"][ch]["status"] == "unbounded"
    assert cert.exit_status == 3


@pytest.mark.parametrize("k", [[0.0, 0.0], [-0.5, 3.0]], ids=["K=0", "K=diag(-0.5,3)"])
def test_stable_outside_the_paper_condition(k: list[float]) -> None:
    r"""K = 0 and K = diag(−0.5, 3): σ1 ≤ σ2 (paper's condition fails), yet certified stable.

    Reference: DESIGN.md §2 — stable exactly when every k > −1; λmin(K + Kᵀ) = 0 or −1 > −2
    (tight condition) with P = D⁻¹ ⊗ W verified on the chain; σ1 = λmin(DK) = 0 or −0.0075
    ≤ σ2 = 0.000225. The gains are 1/(1 + k_min) = 1 or 2 (exact on the chain).
    """
    cert = _scenario(k).certify(simulate=False)
    out = _json(cert)
    assert out["stability_certificate"]["status"] == "verified"
    assert out["stability_certificate"]["method"].startswith("Lyapunov LMI")
    assert out["tight_condition"]["holds"] is True
    assert out["tight_condition"]["chain_verified"] is True
    assert out["paper_condition"]["holds"] is False
    assert "The paper's condition does not hold" in out["verdict"]
    assert "certified stable" in out["verdict"]
    assert cert.exit_status == 0
    lead = out["gains"]["w->leader_error"]
    assert lead["hinf"] == pytest.approx(1 / (1 + min(k)), rel=1e-9)
    assert lead["status"] == "verified" and lead["upper_bound"] >= lead["hinf"]
    needed = [c for c in out["theorems"] if c["claim"].startswith("σ2 < σ1 is needed")]
    assert needed and needed[0]["holds"] is False


def test_non_diagonal_d_and_non_symmetric_k() -> None:
    r"""D = [[0.02, 0.005], [0.005, 0.01]], K = [[2, 0.5], [−0.3, 1]]: certified, no analytic.

    Reference: analytic values exist only for diagonal D and K (DESIGN.md §2), so they are
    null; the verified bounds must be ≥ the chain's H∞ (checked against slycot and a dense
    grid in test_gains). Corollary 1's K = 0 rate is governed by λmin(D) (eigenvalues of
    D ⊗ L are λ(D)·λ(L)), so the evidence names λmin(D)·π²/4.
    """
    cert = _scenario(K_FULL, d=D_FULL).certify(simulate=False)
    out = _json(cert)
    assert out["stability_certificate"]["status"] == "verified"
    assert out["spectrum"]["analytic_decay_rate"] is None
    assert out["spectrum"]["decay_rate"] > 0
    for ch in CHANNELS:
        g = out["gains"][ch]
        assert g["analytic"] is None
        assert g["status"] == "verified" and g["upper_bound"] >= g["hinf"] > 0
    assert "note" in out["paper_condition"]
    corollary = next(c for c in out["theorems"] if c["claim"].startswith("Corollary 1"))
    dmin = np.linalg.eigvalsh(D_FULL)[0]
    assert f"{dmin * np.pi**2 / 4:.6g}" in corollary["evidence"]


def _raise_solver_error(self: Any, *args: Any, **kwargs: Any) -> Any:
    raise cp.error.SolverError("mock: no progress")


def test_certify_with_a_failing_solver(monkeypatch: pytest.MonkeyPatch) -> None:
    r"""Every solve raises SolverError: no bound is reported; stability only by P = D⁻¹ ⊗ W.

    Reference: DESIGN.md §4 (only checked evidence is verified). With the paper's K the
    natural functional proves stability without a solver (tight condition); with
    K = [[0, 3], [0, 0]] (stable: the K = 0 spectrum, but λmin(K + Kᵀ) = −3 < −2) nothing
    independent is left, so stability is "inconclusive" and the exit status 3.
    """
    monkeypatch.setattr(cp.Problem, "solve", _raise_solver_error)
    cert = Scenario().certify(simulate=False)
    out = _json(cert)
    assert out["stability_certificate"]["status"] == "verified"
    assert "natural functional" in out["stability_certificate"]["method"]
    for ch in CHANNELS:
        g = out["gains"][ch]
        assert g["status"] == "inconclusive" and g["upper_bound"] is None
        assert g["hinf"] == pytest.approx(cert.gains[ch].hinf)
        assert out["paper_bounds"][ch]["lmi_optimal_bound"] is None
    assert all(c["status"] == "inconclusive" and "solver error" in c["reason"] for c in out["lmi"])

    cert = _scenario([[0.0, 3.0], [0.0, 0.0]]).certify(simulate=False)
    out = _json(cert)
    assert cert.spectrum.stable
    assert out["stability_certificate"]["status"] == "inconclusive"
    assert cert.exit_status == 3


def test_verified_bound_below_the_computed_gain_is_withdrawn(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """If a verified γ contradicts the frequency sweep (γ < H∞), it is not reported as a bound.

    Reference: the bounded-real lemma (γ ≥ ‖H‖∞ for every verified γ); the sweep is made to
    report twice the true gain, so the genuine verified γ ≈ H∞ now "contradicts" it and the
    certificate must downgrade to "inconclusive" with upper_bound null.
    """
    real = certificate_module.hinf_norm

    def inflated(*args: Any, **kwargs: Any) -> GainResult:
        g = real(*args, **kwargs)
        return GainResult(
            g.channel,
            2 * g.hinf,
            g.peak_frequency,
            g.analytic,
            g.status,
            g.n_evaluations,
            g.n_agents,
        )

    monkeypatch.setattr(certificate_module, "hinf_norm", inflated)
    out = _json(Scenario(n_agents=6).certify(simulate=False))
    for ch in CHANNELS:
        g = out["gains"][ch]
        assert g["status"] == "inconclusive" and g["upper_bound"] is None
        assert "below the computed gain" in g["reason"]


def test_certify_structure_refused() -> None:
    """An unknown ``structure`` is refused naming the argument (STYLE.md §6)."""
    with refused(ParameterError, "`structure`", "'sparse'"):
        Scenario(n_agents=4).certify(structure="sparse", simulate=False)


def test_large_chain_uses_the_natural_certificates() -> None:
    r"""N = 1200 (structure "auto"): O(N) natural certificates; every section present.

    References: DESIGN.md §2 — ‖w → leader error‖∞ = 1/(1 + k_min) = 1/6 exactly on the
    chain (its DC profile is exact), and the closed form of the natural bounded-real search
    for the leader channel, γ = 1/(1 + ½λmin(K + Kᵀ)) = 1/6 (``analysis.large``): the
    verified bound must be ≥ the H∞ value and within 1e-3 relative of it (issue 5). The
    formation bound must be ≥ its H∞ value √(1/3 + h²/6)/6 (the chain's exact DC profile).
    The tight condition is checked on this chain (n_agents = N), and the parts that are not
    computed at this size are listed with a reason.
    """
    n = 1200
    cert = Scenario(n_agents=n).certify(simulate=False)
    out = _json(cert)
    for section, keys in SECTIONS.items():
        assert keys <= set(out[section]), section
    assert out["stability_certificate"]["status"] == "verified"
    assert "banded Cholesky" in out["stability_certificate"]["method"]
    assert cert.exit_status == 0
    assert {c["structure"] for c in out["lmi"]} == {"natural (D⁻¹⊗W)", "natural (c·D⁻¹⊗W)"}
    assert all(c["status"] == "verified" and c["solver"] == "none" for c in out["lmi"])
    lead, form = out["gains"]["w->leader_error"], out["gains"]["w->formation_error"]
    assert lead["hinf"] == pytest.approx(1 / 6, rel=1e-9)
    assert lead["status"] == "verified"
    assert lead["hinf"] <= lead["upper_bound"] <= lead["hinf"] * (1 + 1e-3)
    assert form["hinf"] == pytest.approx(np.sqrt(1 / 3 + 1 / (6 * n**2)) / 6, rel=1e-9)
    assert form["status"] == "verified" and form["upper_bound"] >= form["hinf"]
    assert out["tight_condition"]["n_agents"] == n
    assert out["tight_condition"]["chain_verified"] is True
    pb = out["paper_bounds"]["w->leader_error"]
    assert pb["D_inverse_V_bound"] == lead["upper_bound"] and pb["lmi_optimal_bound"] is None
    parts = {s["part"]: s["reason"] for s in out["skipped"]}
    assert "N = 1200 > 200" in parts["lmi: cvxpy + Clarabel (dense or block-diagonal P)"]
    assert "N = 1000" in parts["theorems: (15) as a matrix inequality"]
    claim15 = next(c for c in out["theorems"] if c["claim"].startswith("(15)"))
    assert claim15["holds"] is None and claim15["evidence"].startswith("not evaluated")


def test_small_chains_keep_the_solver_route_and_report_nothing_skipped(paper: Any) -> None:
    """N ≤ 200 under "auto": the cvxpy LMIs as before (dense P at N = 10), nothing skipped.

    Reference: the thresholds of ``analysis.certificate`` (DENSE_LMI_MAX_AGENTS = 12,
    BLOCK_LMI_MAX_AGENTS = 200).
    """
    assert _json(paper)["skipped"] == []
    assert {c.solver for c in paper.lmis} == {"CLARABEL"}


def test_natural_structure_on_request_and_its_limits() -> None:
    r"""structure="natural" at N = 20: verified for the paper's K, never for λmin(K + Kᵀ) ≤ −2.

    References: the natural functional proves stability exactly when
    λmin(K + Kᵀ) > −2 (DESIGN.md §2; ``analysis.large`` module docstring). K = [[1, 10],
    [0, 1]] is stable (triangular, eigenvalues 1: the chain's spectrum has decay rate > 0,
    dense eigenvalues) but λmin(K + Kᵀ) = −8, so this route must leave stability
    "inconclusive" (exit status 3), not "verified". The leader bound is the closed form
    1/(1 + ½·10) = 1/6 for the paper's K.
    """
    cert = Scenario(n_agents=20).certify(structure="natural", simulate=False)
    out = _json(cert)
    assert out["stability_certificate"]["status"] == "verified"
    assert "structure 'natural' was asked for" in out["skipped"][0]["reason"]
    lead = out["gains"]["w->leader_error"]
    assert lead["upper_bound"] == pytest.approx(1 / 6, rel=1e-9)
    assert lead["upper_bound"] >= lead["hinf"]

    shear = _scenario([[1.0, 10.0], [0.0, 1.0]], n=20).certify(
        structure="natural", simulate=False
    )
    out = _json(shear)
    assert shear.spectrum.stable and shear.spectrum.method == "dense"
    assert out["stability_certificate"]["status"] == "inconclusive"
    assert all(c["status"] != "verified" for c in out["lmi"])  # γ too: needs S₀ ≺ 0
    assert shear.exit_status == 3
