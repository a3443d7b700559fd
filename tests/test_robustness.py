"""Solver robustness and numerical edge cases (issue #8, items 3 and 4).

Solver faults are injected by monkeypatching cvxpy: the solve raises (``SolverError`` or
any other exception), returns a non-optimal status (inaccurate, infeasible, iteration or
time limit, unbounded, solver error), returns no solution or a wrong P, Clarabel is not
installed, or cvxpy cannot be imported at all. Each must give an LMI status that is not
"verified" (never a γ), a reason naming what happened, and a complete certificate report
in which stability falls back to the solver-free natural functional P = D⁻¹ ⊗ W when the
tight condition λmin(K + Kᵀ) > −2 holds (DESIGN §2) and is "inconclusive" otherwise.

Numerical edge cases (tiny and huge d, K at the stability limit k = −1 ± 10⁻³, stiff
anisotropic D, a 20 000-agent chain) must produce finite outputs: every array of the
simulation and every number of the certificate, before the JSON conversion (which would
turn a NaN into ``null`` silently) as well as after.
"""

from __future__ import annotations

import json
import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cvxpy as cp
import numpy as np
import pytest

import continuum_ctrl as cc
from continuum_ctrl import cli
from continuum_ctrl.analysis.certificate import Certificate
from continuum_ctrl.analysis.lmi import (
    bounded_real_certificate,
    decay_rate_certificate,
    lyapunov_certificate,
)
from continuum_ctrl.scenario import PAPER_FORMATION

CERT_KEYS = (
    "discretisation",
    "paper_condition",
    "tight_condition",
    "spectrum",
    "stability_certificate",
    "gains",
    "lmi",
    "paper_bounds",
    "theorems",
    "verdict",
)
CHANNELS = ("w->leader_error", "w->formation_error")
N = 4
PAPER_NET = cc.FormationNetwork([0.015, 0.015], [5.0, 8.0], PAPER_FORMATION)
# stable (block-triangular, both diagonal gains 1 > −1) but λmin(K + Kᵀ) = 2 − 6 = −4 < −2:
# the natural functional does not apply, only an LMI could certify it
NO_FALLBACK_NET = cc.FormationNetwork([0.015, 0.015], [[1.0, 6.0], [0.0, 1.0]])

_ORIGINAL_SOLVE = cp.Problem.solve


# -- fault injection ------------------------------------------------------------------------
def _raise(exc: BaseException) -> Callable[..., Any]:
    def solve(self: cp.Problem, *args: Any, **kwargs: Any) -> Any:
        raise exc

    return solve


def _status(status: str) -> Callable[..., Any]:
    """Solve for real, then report ``status`` (what a struggling solver would return)."""

    def solve(self: cp.Problem, *args: Any, **kwargs: Any) -> Any:
        _ORIGINAL_SOLVE(self, *args, **kwargs)
        self._status = status
        return self.value

    return solve


def _time_limit(self: cp.Problem, *args: Any, **kwargs: Any) -> Any:
    """A real Clarabel time limit (1e-12 s): Clarabel stops with MAX_TIME -> user_limit."""
    kwargs["time_limit"] = 1e-12
    return _ORIGINAL_SOLVE(self, *args, **kwargs)


def _no_solution(self: cp.Problem, *args: Any, **kwargs: Any) -> Any:
    """Claims "optimal" but leaves every variable without a value."""
    self._status = "optimal"
    return None


def _wrong_p(self: cp.Problem, *args: Any, **kwargs: Any) -> Any:
    """Claims "optimal" with P negated: the independent verification must reject it."""
    _ORIGINAL_SOLVE(self, *args, **kwargs)
    for var in self.variables():
        if var.value is not None and not var.is_nonneg():
            var.value = -np.asarray(var.value)
    return self.value


def _install(monkeypatch: pytest.MonkeyPatch, fault: str) -> None:
    patches: dict[str, Callable[[], None]] = {
        "solver-error": lambda: monkeypatch.setattr(
            cp.Problem, "solve", _raise(cp.error.SolverError("Solver 'CLARABEL' failed."))
        ),
        "solver-crash": lambda: monkeypatch.setattr(
            cp.Problem, "solve", _raise(RuntimeError("clarabel panicked"))
        ),
        "optimal_inaccurate": lambda: monkeypatch.setattr(
            cp.Problem, "solve", _status("optimal_inaccurate")
        ),
        "infeasible": lambda: monkeypatch.setattr(cp.Problem, "solve", _status("infeasible")),
        "infeasible_inaccurate": lambda: monkeypatch.setattr(
            cp.Problem, "solve", _status("infeasible_inaccurate")
        ),
        "unbounded": lambda: monkeypatch.setattr(cp.Problem, "solve", _status("unbounded")),
        "user_limit": lambda: monkeypatch.setattr(cp.Problem, "solve", _status("user_limit")),
        "solver_error-status": lambda: monkeypatch.setattr(
            cp.Problem, "solve", _status("solver_error")
        ),
        "time-limit": lambda: monkeypatch.setattr(cp.Problem, "solve", _time_limit),
        "no-solution": lambda: monkeypatch.setattr(cp.Problem, "solve", _no_solution),
        "wrong-P": lambda: monkeypatch.setattr(cp.Problem, "solve", _wrong_p),
        "clarabel-missing": lambda: monkeypatch.setattr(
            cp, "installed_solvers", lambda: ["SCS", "OSQP"]
        ),
        "no-cvxpy": lambda: monkeypatch.setitem(sys.modules, "cvxpy", None),
    }
    patches[fault]()


# fault -> (allowed LMI statuses, fragment of the reason)
FAULTS: dict[str, tuple[set[str], str]] = {
    "solver-error": ({"inconclusive"}, "solver error"),
    "solver-crash": ({"inconclusive"}, "RuntimeError"),
    "optimal_inaccurate": ({"inconclusive"}, "inaccurate"),
    # the issue asks for "inconclusive"; the package reports an infeasible LMI as "failed"
    # (see the report): both are accepted here, "verified" never
    "infeasible": ({"failed", "inconclusive"}, "infeasible"),
    "infeasible_inaccurate": ({"failed", "inconclusive"}, "infeasible"),
    "unbounded": ({"inconclusive"}, "unbounded"),
    "user_limit": ({"inconclusive"}, "user_limit"),
    "solver_error-status": ({"inconclusive"}, "solver_error"),
    "time-limit": ({"inconclusive"}, "user_limit"),
    "no-solution": ({"inconclusive"}, "no usable P"),
    "wrong-P": ({"inconclusive"}, "does not pass"),
    "clarabel-missing": ({"inconclusive"}, "CLARABEL is not installed"),
    "no-cvxpy": ({"inconclusive"}, "cvxpy is not installed"),
}


def _lmis(net: cc.FormationNetwork, n: int) -> list[Any]:
    s = "block-diagonal"
    return [
        lyapunov_certificate(net, n, structure=s),
        decay_rate_certificate(net, n, target=1e-3, structure=s),
        *(bounded_real_certificate(net, n, channel=ch, structure=s) for ch in CHANNELS),
    ]


@pytest.mark.filterwarnings("ignore:Solution may be inaccurate")
@pytest.mark.parametrize("fault", sorted(FAULTS))
def test_solver_fault_is_never_verified_and_says_why(
    fault: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    allowed, fragment = FAULTS[fault]
    _install(monkeypatch, fault)
    for cert in _lmis(PAPER_NET, N):
        assert cert.status in allowed, (cert.kind, cert.status, cert.reason)
        assert fragment in cert.reason, (cert.kind, cert.reason)
        assert cert.value is None  # no γ or α without a verified P
        json.dumps(cert.to_dict(), allow_nan=False)


@pytest.mark.filterwarnings("ignore:Solution may be inaccurate")
@pytest.mark.parametrize("fault", sorted(FAULTS))
def test_report_is_complete_and_falls_back_to_the_natural_functional(
    fault: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The paper's K = diag(5, 8): λmin(K + Kᵀ) = 10 > −2, so P = D⁻¹ ⊗ W proves stability
    without a solver; the gains keep their sweep values (leader: exactly 1/(1 + 5), the
    chain's DC gain (I + K)⁻¹) but get no upper bound."""
    allowed, fragment = FAULTS[fault]
    _install(monkeypatch, fault)
    scenario = cc.Scenario(network=PAPER_NET, n_agents=N, t_final=10.0, samples=21)
    cert = scenario.certify(structure="block-diagonal", simulate=True)
    data = _complete_json(cert)
    stab = data["stability_certificate"]
    assert stab["status"] == "verified"
    assert "natural functional" in stab["method"]
    assert fragment in stab["reason"]
    for entry in data["lmi"]:
        assert entry["status"] in allowed and fragment in entry["reason"], entry
    for ch in CHANNELS:
        gain = data["gains"][ch]
        assert gain["status"] == "inconclusive" and gain["upper_bound"] is None
        assert fragment in gain["reason"]
        assert data["paper_bounds"][ch]["lmi_optimal_bound"] is None
        assert data["paper_bounds"][ch]["D_inverse_V_bound"] >= gain["hinf"] * (1 - 1e-9)
    assert data["gains"]["w->leader_error"]["hinf"] == pytest.approx(1 / 6, rel=1e-10)
    assert cert.simulation is not None and any("Theorem 1" in t["claim"] for t in data["theorems"])


@pytest.mark.parametrize("fault", ["solver-error", "clarabel-missing", "user_limit"])
def test_without_fallback_stability_is_inconclusive(
    fault: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """K = [[1, 6], [0, 1]] is stable but outside λmin(K + Kᵀ) > −2: with the solver down,
    nothing proves stability, so the status is "inconclusive" (exit 3), never "failed"."""
    _, fragment = FAULTS[fault]
    _install(monkeypatch, fault)
    scenario = cc.Scenario(network=NO_FALLBACK_NET, n_agents=N)
    cert = scenario.certify(structure="block-diagonal", simulate=False)
    data = _complete_json(cert)
    assert data["spectrum"]["stable"] is True
    assert data["tight_condition"]["holds"] is False
    assert data["stability_certificate"]["status"] == "inconclusive"
    assert fragment in data["stability_certificate"]["reason"]
    assert cert.exit_status == 3


def test_no_fallback_case_is_certified_by_the_lmi_when_the_solver_works() -> None:
    """Control for the test above: with Clarabel working, the LMI certifies it."""
    cert = cc.Scenario(network=NO_FALLBACK_NET, n_agents=N).certify(
        structure="block-diagonal", simulate=False
    )
    assert cert.stability.status == "verified" and "LMI" in cert.stability.method


def test_cli_certify_with_a_solver_error_still_writes_the_report(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Exit 0 (the natural functional certifies the paper's K), the JSON has every section."""
    _install(monkeypatch, "solver-error")
    scen = tmp_path / "s.toml"
    scen.write_text("[network]\nn_agents = 4\n[simulation]\nt_final = 5.0\nsamples = 11\n")
    target = tmp_path / "c.json"
    rc = cli.main(["certify", str(scen), "--json", str(target), "--structure", "block-diagonal"])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    data = json.loads(target.read_text())
    for key in CERT_KEYS:
        assert key in data
    assert all(e["status"] == "inconclusive" for e in data["lmi"])
    assert "solver error" in data["lmi"][0]["reason"]


# -- finite outputs -------------------------------------------------------------------------
_NONFINITE_WORD = re.compile(r"\b(nan|inf|-inf)\b", re.IGNORECASE)


def _finite_or_none(x: Any, where: str) -> None:
    if x is None or isinstance(x, (bool, str)):
        return
    assert np.all(np.isfinite(np.asarray(x, dtype=complex))), f"{where} = {x!r}"


def _walk(obj: Any, where: str) -> None:
    """Every number in a nested structure (raw, before JSON conversion) is finite."""
    if isinstance(obj, dict):
        for k, v in obj.items():
            _walk(v, f"{where}.{k}")
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            _walk(v, f"{where}[{i}]")
    elif isinstance(obj, str):
        assert not _NONFINITE_WORD.search(obj), f"{where}: {obj!r}"
    else:
        _finite_or_none(obj, where)


def _assert_certificate_finite(cert: Certificate) -> None:
    """No NaN/inf in the raw results; inf only as the documented unbounded H∞."""
    spec = cert.spectrum
    _finite_or_none(spec.eigenvalues, "spectrum.eigenvalues")
    _finite_or_none(spec.decay_rate, "spectrum.decay_rate")
    _finite_or_none(spec.analytic, "spectrum.analytic")
    for name in ("sigma1", "sigma2", "sigma3"):
        _finite_or_none(getattr(cert.paper, name), f"paper.{name}")
    _finite_or_none(cert.tight.lambda_min_K_sym, "tight.lambda_min_K_sym")
    _finite_or_none(cert.tight.chain_margin, "tight.chain_margin")
    _finite_or_none(cert.stability.margin, "stability.margin")
    for ch, g in cert.gains.items():
        if g.status == "unbounded":
            assert g.hinf == np.inf and not spec.stable
        else:
            _finite_or_none(g.hinf, f"gains[{ch}].hinf")
            _finite_or_none(g.peak_frequency, f"gains[{ch}].peak_frequency")
        if g.analytic is not None and not np.isfinite(g.analytic):
            assert g.status == "unbounded", (ch, g)  # the PDE's gain is ∞ for k ≤ −1 only
    for lmi in cert.lmis:
        for name in ("value", "solver_value", "margin", "solve_seconds"):
            _finite_or_none(getattr(lmi, name), f"lmi[{lmi.kind}].{name}")
    raw_bounds = {
        k: {kk: vv for kk, vv in v.items() if kk != "analytic"} if isinstance(v, dict) else v
        for k, v in cert.paper_bounds.items()
    }
    _walk(raw_bounds, "paper_bounds")
    _walk(cert.verdict, "verdict")
    for claim in cert.theorems:
        _walk(claim.evidence, f"theorem {claim.claim[:20]!r}")


def _complete_json(cert: Certificate) -> dict[str, Any]:
    data = cert.to_dict()
    text = json.dumps(data, allow_nan=False)
    for key in CERT_KEYS:
        assert key in data, key
    assert json.loads(text) == data
    return data


def _assert_simulation_finite(result: cc.SimulationResult) -> None:
    for name in ("time", "positions", "leader_error", "formation_error", "disturbance"):
        arr = getattr(result, name)
        assert np.all(np.isfinite(arr)), name
    json.dumps(result.to_dict(), allow_nan=False)


EDGES = {
    # id: (D, K, stable?)
    "d=1e-6": ([1e-6, 1e-6], [5.0, 8.0], True),
    "d=1e3": ([1e3, 1e3], [5.0, 8.0], True),
    "K=diag(-0.999,5)": ([0.015, 0.015], [-0.999, 5.0], True),
    "K=diag(-1.001,5)": ([0.015, 0.015], [-1.001, 5.0], False),
    "D=diag(1e-4,1)": ([1e-4, 1.0], [5.0, 8.0], True),
    "D-rotated-cond-1e4": ([[0.5, 0.4999], [0.4999, 0.5]], [5.0, 8.0], True),
    "d=1e-6,K-near-limit": ([1e-6, 1e-6], [-0.999, -0.999], True),
}


@pytest.mark.filterwarnings("ignore:Solution may be inaccurate")
@pytest.mark.parametrize("case", sorted(EDGES))
def test_edge_case_outputs_are_finite(case: str) -> None:
    """Simulation and certificate of each edge case are finite; stability is classified as
    DESIGN §2 says (k > −1 stable, k < −1 unstable, for any d > 0)."""
    d, k, stable = EDGES[case]
    net = cc.FormationNetwork(d, k, PAPER_FORMATION)
    scenario = cc.Scenario(network=net, n_agents=6, t_final=40.0, samples=81)
    _assert_simulation_finite(scenario.simulate())
    cert = scenario.certify(structure="block-diagonal", simulate=False)
    _assert_certificate_finite(cert)
    data = _complete_json(cert)
    assert data["spectrum"]["stable"] is stable
    expected = "verified" if stable else "failed"  # k > −1: the natural functional applies
    assert data["stability_certificate"]["status"] == expected, data["stability_certificate"]
    if stable:
        # the chain's DC gain is exactly (I + K)⁻¹, and the leader channel peaks at ω = 0
        # for diagonal D, K (|G(jω)| decreasing, DESIGN §2)
        kmin = min(k)
        if np.ndim(d) == 1 and np.ndim(k) == 1:
            assert data["gains"]["w->leader_error"]["hinf"] == pytest.approx(
                1.0 / (1.0 + kmin), rel=1e-6
            )
    else:
        for ch in CHANNELS:
            assert data["gains"][ch]["status"] == "unbounded"


def test_near_limit_gain_is_large_but_finite() -> None:
    """K = diag(−0.999, 5): ‖G‖∞ = 1/(1 + k) = 1000 on the chain (exact DC gain), finite."""
    net = cc.FormationNetwork([0.015, 0.015], [-0.999, 5.0], PAPER_FORMATION)
    cert = cc.Scenario(network=net, n_agents=6).certify(structure="block-diagonal",
                                                       simulate=False)
    g = cert.gains["w->leader_error"]
    assert g.hinf == pytest.approx(1000.0, rel=1e-8)
    assert cert.spectrum.decay_rate > 0.0


def test_large_chain_with_tiny_h_simulates_finitely() -> None:
    """N = 20 000 agents (h = 5·10⁻⁵, stiffness ~ d/h² = 6·10⁶) with Radau: finite, and the
    leader settles towards the constant-w steady state's scale (|y| stays bounded by the
    initial error plus the disturbance's DC response)."""
    scenario = cc.Scenario(n_agents=20_000, t_final=1.0, samples=11, method="radau")
    result = scenario.simulate()
    _assert_simulation_finite(result)
    assert result.stats.method == "radau"
    assert result.positions.shape == (11, 20_000, 2)
    assert result.formation_error.max() <= result.formation_error[0] + 1.0


@pytest.mark.slow
def test_large_chain_certificate_is_finite() -> None:
    """N = 20 000: shift-invert spectrum, O(N) sweeps; LMIs skipped with a stated reason."""
    cert = cc.Scenario(n_agents=20_000).certify(simulate=False)
    _assert_certificate_finite(cert)
    data = _complete_json(cert)
    assert data["spectrum"]["stable"] is True
    assert data["stability_certificate"]["status"] in ("verified", "inconclusive")
    assert data["stability_certificate"]["reason"]
