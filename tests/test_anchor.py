r"""The anchor-offset fix (issue 7, item 3): both settings side by side.

References: the settled line x = p + θc, (I + K) c = (I + K) x̄' + K (x̄(0) − p), and its
L2 distance ‖e‖² = |e0|² + e0·e1 + |e1|²/3 (derived again in the first test); the chain is
exact on straight lines, so its equilibrium *is* that line at the nodes, and the simulated
error at late times (w = 0) is the trapezoid sum Σ W_i |e(θ_i)|² over the agents (the
anchor node, where y₀ = p − x̄(0), carries no weight in the chain's norm).
"""

from __future__ import annotations

import numpy as np
import pytest
from _refusal import refused

from continuum_ctrl import Chain, Scenario, ScenarioError
from continuum_ctrl.analysis.anchor import anchor_offset_study

COEFFS = [[0.5, 1.0], [0.2, 0.5]]
K = np.diag([5.0, 8.0])


def _scenario(**anchor: object) -> Scenario:
    return Scenario.from_dict(
        {
            "anchor": {"position": [0.0, 0.0], **anchor},
            "formation": {"coefficients": COEFFS},
            "disturbance": {"kind": "none"},
            "network": {"D": [0.5, 0.5]},
            "simulation": {"t_final": 40.0, "samples": 5},
        }
    )


def test_both_settings_against_the_closed_form() -> None:
    """Paper setting: e = e0 + e1 θ with e0 = p − x̄(0), e1 = c − x̄', c from
    (I + K) c = (I + K) x̄' + K (x̄(0) − p); ∫|e|² = |e0|² + e0·e1 + |e1|²/3. The chain is exact
    on lines, so at t = 40 (decay e^{−0.5·μ₁²·40}) the simulated error is the trapezoid sum
    over the agents. Fixed setting: 0 (w = 0)."""
    sc = _scenario(fix="move")
    np.testing.assert_array_equal(sc.network.anchor, [0.5, 0.2])
    study = anchor_offset_study(sc)
    assert study is not None
    a = np.array(COEFFS)
    p = np.zeros(2)
    c = np.linalg.solve(np.eye(2) + K, (np.eye(2) + K) @ a[:, 1] + K @ (a[:, 0] - p))
    e0, e1 = p - a[:, 0], c - a[:, 1]
    closed = np.sqrt(e0 @ e0 + e0 @ e1 + e1 @ e1 / 3.0)
    paper = study["paper_setting"]
    assert paper["anchor"] == [0.0, 0.0]
    assert paper["settled_error"] == pytest.approx(closed, rel=1e-12)
    chain = Chain(10)
    e = e0 + np.outer(chain.theta, e1)
    discrete = np.sqrt(np.dot(chain.weights, (e**2).sum(axis=1)))
    assert paper["simulated_final_error"] == pytest.approx(discrete, rel=1e-8)
    fixed = study["fixed_setting"]
    assert fixed["anchor"] == [0.5, 0.2] and fixed["settled_error"] == 0.0
    assert fixed["simulated_final_error"] < 1e-8


def test_round_trip_and_the_papers_case_has_no_study() -> None:
    sc = _scenario(fix="move")
    d = sc.to_dict()
    assert d["anchor"] == {"position": [0.0, 0.0], "fix": "move"}
    assert Scenario.from_dict(d) == sc
    assert anchor_offset_study(Scenario()) is None
    assert "anchor_offset" not in Scenario().certify(simulate=False).to_dict()
    unfixed = _scenario()  # the offset alone is reported too (no fix)
    study = anchor_offset_study(unfixed, simulate=False)
    assert study is not None and study["fix"] == "none"


def test_bad_fixes_are_refused() -> None:
    with refused(ScenarioError, "`anchor.fix`", "'move'", "'lead'"):
        _scenario(fix="pin")
    with refused(ScenarioError, "`anchor.fix`", "dirichlet"):
        _scenario(fix="move", boundary="neumann")


def _lead(n: int, formation: dict, **extra: object) -> Scenario:
    return Scenario.from_dict(
        {
            "network": {"n_agents": n, "D": [1.0, 1.0]},
            "anchor": {"position": [0.0, 0.0], "fix": "lead", "boundary": "robin"}
            | {"robin": [8.0, 8.0]},
            "leader": {"K": [8.0, 8.0]},
            "formation": formation,
            "disturbance": {"kind": "none"},
            "simulation": {"t_final": 20.0, "samples": 5},
            **extra,
        }
    )


def test_second_leader_holds_an_offset_line_exactly() -> None:
    """θ = 0 as a second leader, x_θ(0) = K0 (x(0) − x̄(0)) + x̄'(0): x̄ is an equilibrium
    wherever x̄(0) is, and the chain is exact on lines, so the error decays to rounding
    (reference: the decay rate 6.39 of the Robin–Robin chain, e^{−6.39·20} ≈ 1e-56; a wrong
    feed-forward column would leave an O(1) offset)."""
    sc = _lead(10, {"coefficients": COEFFS})
    assert sc.certify(simulate=False).stability.status == "verified"
    res = sc.simulate()
    assert res.formation_error[0] > 1.0 and res.formation_error[-1] < 1e-12
    np.testing.assert_allclose(res.positions[-1, 0], [0.5, 0.2], atol=1e-12)  # agent θ = 0
    assert Scenario.from_dict(sc.to_dict()) == sc
    study = anchor_offset_study(sc, simulate=False)
    assert study is not None and study["fixed_setting"]["anchor"] == "second leader"
    assert study["paper_setting"]["settled_error"] > 0.3


def test_second_leader_on_an_arc_converges_at_second_order() -> None:
    """On a curve the chain settles O(h²) from x̄ (reference: observed order
    log₂(e_N/e_2N) within 0.1 of 2 for N = 10, 20, 40)."""
    errs = [
        _lead(n, {"family": "arc", "radius": 1.0, "angle": 1.5}).simulate().formation_error[-1]
        for n in (10, 20, 40)
    ]
    np.testing.assert_allclose(np.log2(np.array(errs[:-1]) / np.array(errs[1:])), 2.0, atol=0.1)


def test_second_leader_needs_a_flux_anchor() -> None:
    with refused(ScenarioError, "`anchor.fix` = 'lead'", "`anchor.boundary`"):
        _scenario(fix="lead")
