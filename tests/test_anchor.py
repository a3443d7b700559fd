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
    with refused(ScenarioError, "`anchor.fix`", "'move'"):
        _scenario(fix="lead")
    with refused(ScenarioError, "`anchor.fix`", "dirichlet"):
        _scenario(fix="move", boundary="neumann")
