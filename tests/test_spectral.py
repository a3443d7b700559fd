r"""The spectral scheme (Legendre–Gauss–Lobatto collocation with SBP–SAT ends).

References: the summation-by-parts identity W D₁ + D₁ᵀ W = e_N e_Nᵀ − e₀ e₀ᵀ (LGL
quadrature is exact to degree 2N − 1, and y D₁z is of degree 2N − 1); the closed-form
eigenvalues and DC gains of ``tests/test_parabolic.py`` / ``tests/test_general_gains.py``;
spectral convergence (errors falling faster than any power of N); and exactness of DC
gains whose BVP solution is a polynomial of degree ≤ N (collocation is exact there).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import continuum_ctrl as cc
from continuum_ctrl.analysis.gains import hinf_norm
from continuum_ctrl.analysis.spectrum import closed_loop_spectrum
from continuum_ctrl.errors import ParameterError
from continuum_ctrl.spectral import SpectralOperators, lgl_nodes
from continuum_ctrl.terms import Boundary, Profile

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@pytest.mark.parametrize("n", [2, 5, 16, 40])
def test_lgl_summation_by_parts_and_quadrature(n: int) -> None:
    """Reference: SBP identity above, Σw = 1, and ∫θ^(2N−1) = 1/(2N) exactly."""
    theta, w, d1 = lgl_nodes(n)
    b = np.zeros((n + 1, n + 1))
    b[0, 0], b[-1, -1] = -1.0, 1.0
    sbp = np.diag(w) @ d1 + d1.T @ np.diag(w)
    np.testing.assert_allclose(sbp, b, rtol=0, atol=1e-12 * n**2)
    assert w.sum() == pytest.approx(1.0, rel=1e-14)
    assert np.dot(w, theta ** (2 * n - 1)) == pytest.approx(1 / (2 * n), rel=1e-12)
    np.testing.assert_allclose(d1 @ theta**n, n * theta ** (n - 1), rtol=0, atol=1e-10 * n**2)


def test_weighted_operator_is_symmetric() -> None:
    """Reference: with SBP, W(D₁² + SAT) = −D₁ᵀ W D₁ (+ Robin/gain terms on the diagonal)."""
    ops = SpectralOperators(
        12, [0.02, 0.01], anchor=Boundary("robin", [0.3, 0.3]), leader=Boundary("neumann")
    )
    w = np.kron(np.eye(2), np.diag(ops.weights))
    wa = w @ ops.closed_loop_A(np.diag([1.0, 2.0])).toarray()
    np.testing.assert_allclose(wa, wa.T, rtol=0, atol=1e-11 * np.abs(wa).max())


def test_eigenvalues_converge_spectrally() -> None:
    r"""Reference: Dirichlet–Dirichlet :math:`s_1 = \lambda - b^2/(4d) - d\pi^2`. The error
    falls faster than any power: from N = 6 to 12 by more than 2⁸, and to rounding at 16."""
    d, b, lam = 0.02, 0.01, 0.05
    ref = lam - b**2 / (4 * d) - d * np.pi**2
    errs = []
    for n in (6, 12, 16):
        ops = SpectralOperators(
            n,
            [d, 2 * d],
            advection=[b, b],
            reaction=[lam, lam],
            leader=Boundary("dirichlet"),
            disturbance_location="distributed",
        )
        m = ops.n_nodes
        eig = np.linalg.eigvals(ops.A.toarray()[:m, :m])
        errs.append(abs(float(np.max(eig.real)) - ref))
    assert errs[0] / max(errs[1], 1e-300) > 2**8
    assert errs[2] < 1e-12 * abs(ref)


@pytest.mark.parametrize("name", ["paper", "reaction", "distributed_integral", "dirichlet_leader"])
def test_examples_reach_the_closed_forms_with_few_states(name: str) -> None:
    """Reference: the closed forms of tests/test_general_gains.py (paper: 1/(1 + k) and
    1/(√3(1 + k)), decay rate from μ cos μ + k sin μ = 0); at degree N = 12 (26 states or
    fewer) the decay rate and every H∞ agree with them to 1e-10 relative."""
    sc = cc.Scenario.from_toml(EXAMPLES / f"{name}.toml").with_changes(
        scheme="spectral", n_agents=12
    )
    net = sc.network
    assert not net.is_paper_case and net.operators(12).n_states <= 26
    spec = closed_loop_spectrum(net, 12)
    assert spec.decay_rate == pytest.approx(spec.analytic_decay_rate, rel=1e-10)
    for ch in net.channels:
        g = hinf_norm(net, 12, channel=ch, decay_rate=spec.decay_rate)
        assert g.analytic is not None
        assert g.hinf == pytest.approx(g.analytic, rel=1e-10), ch


def test_spectral_certificate_from_the_scenario_file(tmp_path: Path) -> None:
    """Reference: the bounded-real lemma (verified bound ≥ H∞ of the discretisation), the
    closed form (4 + k)/(12d(1 + k)) = 8.33333 of the integral channel, exact here."""
    from continuum_ctrl import cli

    text = (EXAMPLES / "distributed_integral.toml").read_text()
    path = tmp_path / "s.toml"
    path.write_text("[network]\nscheme = 'spectral'\nn_agents = 8\n" + text)
    target = tmp_path / "c.json"
    assert cli.main(["certify", str(path), "--json", str(target), "--quiet"]) == 0
    data = json.loads(target.read_text())
    assert data["discretisation"] == {"scheme": "spectral", "n_agents": 8, "n_states": 16}
    g = data["gains"]["w->mean_error"]
    assert g["hinf"] == pytest.approx(9 / (12 * 0.015 * 6), rel=1e-10)
    assert g["status"] == "verified" and g["upper_bound"] >= g["hinf"] * (1 - 1e-9)
    sc = cc.Scenario.from_toml(path)
    assert cc.Scenario.from_dict(sc.to_dict()) == sc


def test_spectral_refuses_grid_samples() -> None:
    """Reference: samples are defined on the chain's grid θ_j = j/N, not on LGL points."""
    with pytest.raises(ParameterError, match=r"`disturbance.profile` samples"):
        SpectralOperators(
            4,
            [0.1, 0.1],
            disturbance_location="distributed",
            disturbance_profile=Profile([0, 1, 2, 3, 4]),
        )
