r"""The continuum network, the leader law (9), the design procedure (§3 i–v) and the settled line.

References: the paper's equations (7)–(9), (13); the equilibrium of the boundary-value
problem derived in the docstrings; the chain's exactness on straight lines (DESIGN.md §3).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from continuum_ctrl import (
    FormationDesign,
    FormationNetwork,
    FormationWarning,
    LinearFormation,
    ProportionalLeader,
    design_formation,
)
from continuum_ctrl.discretize import ChainOperators
from continuum_ctrl.errors import ParameterError

D_FULL = np.array([[0.02, 0.005], [0.005, 0.01]])
K_FULL = np.array([[2.0, 0.5], [-0.3, 1.0]])
EPS = np.finfo(float).eps


# ---------------------------------------------------------------------------------------
# design procedure, steps i–v
# ---------------------------------------------------------------------------------------


def test_design_steps_i_to_v() -> None:
    r"""Steps i–v build x̄(θ) = [[a1, a2], [a3, a4]]·[1, θ]ᵀ (8) and the leader law (9).

    Reference: the paper's §3. Step i: D x̄'' = 0 (7). Step ii: D invertible ⇒ x̄'' = 0,
    basis (1, θ). Step iii: each coordinate is offset + slope·θ. Step iv: stacking the two
    coordinates gives the coefficient matrix row by row. Step v: the law (9) with that
    formation and the chosen K.
    """
    design = FormationDesign(diffusion=D_FULL)
    assert "x̄''(θ) = 0" in design.equilibrium_equation()
    assert "(7)" in design.equilibrium_equation()
    one, ident = design.basis()
    theta = np.linspace(0.0, 1.0, 7)
    np.testing.assert_array_equal(one(theta), np.ones(7))
    np.testing.assert_array_equal(ident(theta), theta)
    assert float(one(0.25)) == 1.0 and float(ident(0.25)) == 0.25
    x1 = design.component(offset=0.2, slope=1.0)
    x2 = design.component(offset=-0.1, slope=0.5)
    np.testing.assert_allclose(x1(theta), 0.2 + theta, rtol=0, atol=4 * EPS)
    formation = design.synthesize(x1, x2)
    assert isinstance(formation, LinearFormation)
    np.testing.assert_array_equal(formation.coefficients, [[0.2, 1.0], [-0.1, 0.5]])
    np.testing.assert_array_equal(formation.offset, [0.2, -0.1])
    np.testing.assert_array_equal(formation.slope, [1.0, 0.5])
    np.testing.assert_array_equal(formation.at_leader, [1.2, 0.4])
    assert formation.length == pytest.approx(np.hypot(1.0, 0.5), rel=1e-15)
    np.testing.assert_allclose(
        formation.position(theta), np.column_stack([x1(theta), x2(theta)]), rtol=0, atol=4 * EPS
    )
    law = design.leader_law(formation, gain=K_FULL)
    assert isinstance(law, ProportionalLeader)
    np.testing.assert_array_equal(law.gain, K_FULL)
    assert law.formation == formation


@pytest.mark.parametrize("n", [3, 20])
def test_design_basis_solves_equilibrium_equation(n: int) -> None:
    r"""Every synthesised formation is an equilibrium: D x̄'' = 0, on the chain exactly.

    Reference: (7); the chain is exact on straight lines (interior second differences of a
    line vanish; the ghost flux is the slope), so A x̄ + B x̄'(1) + E x̄(0) = 0 to rounding.
    """
    design = FormationDesign(D_FULL)
    formation = design.synthesize(design.component(0.3, -1.0), design.component(2.0, 0.25))
    ops = ChainOperators(n, D_FULL)
    x = ops.join(formation.position(ops.chain.theta))
    residual = ops.A @ x + ops.B @ formation.slope + ops.E @ formation.offset
    scale = float(np.abs(ops.A).max() * np.abs(x).max())
    np.testing.assert_allclose(residual, 0.0, atol=64 * EPS * scale)


def test_design_formation_in_one_call() -> None:
    """design_formation runs steps i–v and returns the same formation and law.

    Reference: the step-by-step construction of test_design_steps_i_to_v.
    """
    coeffs = [[0.2, 1.0], [-0.1, 0.5]]
    formation, law = design_formation(coeffs, diffusion=[0.015, 0.015], gain=[5, 8])
    np.testing.assert_array_equal(formation.coefficients, coeffs)
    np.testing.assert_array_equal(law.gain, np.diag([5.0, 8.0]))
    assert law.formation == formation


def test_design_rejects_non_scalars_and_bad_diffusion() -> None:
    """Step iii takes scalars; D must be SPD (messages name the argument)."""
    design = FormationDesign([0.015, 0.015])
    with pytest.raises(ParameterError, match="scalars"):
        design.component(offset=[0.0, 1.0], slope=1.0)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="diffusion"):
        FormationDesign([[0.01, 0.02], [0.02, 0.01]])  # indefinite
    with pytest.raises(ParameterError, match="coefficients"):
        LinearFormation([1.0, 2.0, 3.0])


# ---------------------------------------------------------------------------------------
# leader law (9)
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("gain", [[5.0, 8.0], K_FULL.tolist()])
def test_leader_law_equation_9(gain: list) -> None:
    r"""u = −K x(1) + K x̄(1) + x̄'(1) (9); at x(1) = x̄(1) the leader applies u = x̄'(1).

    Reference: (9) evaluated with numpy for a batch of leader positions; in error
    coordinates U = u − x̄'(1) = −K (x(1) − x̄(1)) = −K y(1), the boundary feedback (13).
    """
    formation = LinearFormation([[0.2, 1.0], [-0.1, 0.5]])
    law = ProportionalLeader(gain, formation)
    k = np.asarray(gain, dtype=float)
    k = np.diag(k) if k.ndim == 1 else k
    xbar1 = formation.at_leader
    slope = formation.slope
    np.testing.assert_allclose(law.control(xbar1), slope, rtol=0, atol=8 * EPS)
    np.testing.assert_allclose(law.feedforward, k @ xbar1 + slope, rtol=0, atol=8 * EPS)
    x1 = np.random.default_rng(0).standard_normal((4, 3, 2))
    expected = -np.einsum("ij,abj->abi", k, x1) + k @ xbar1 + slope
    got = law.control(x1)
    assert got.shape == x1.shape
    np.testing.assert_allclose(got, expected, rtol=0, atol=32 * EPS)
    np.testing.assert_allclose(
        got - slope, -np.einsum("ij,abj->abi", k, x1 - xbar1), rtol=0, atol=32 * EPS
    )


def test_leader_default_formation_is_rendezvous() -> None:
    """Without a formation the target is the origin: u = −K x(1) (x̄ ≡ 0)."""
    law = ProportionalLeader(K_FULL)
    x1 = np.array([0.3, -2.0])
    np.testing.assert_allclose(law.control(x1), -K_FULL @ x1, rtol=0, atol=8 * EPS)
    with pytest.raises(ParameterError, match="formation"):
        ProportionalLeader(K_FULL, formation=[[0, 1], [0, 1]])  # type: ignore[arg-type]


# ---------------------------------------------------------------------------------------
# the settled line when the anchor is not at x̄(0)
# ---------------------------------------------------------------------------------------


def _settled_by_hand(k: np.ndarray, coeffs: np.ndarray, anchor: np.ndarray) -> np.ndarray:
    r"""Coefficients [p | c] of the equilibrium x = p + θ c (derivation in the test docstring)."""
    ik = np.eye(2) + k
    offset, slope = coeffs[:, 0], coeffs[:, 1]
    c = np.linalg.solve(ik, ik @ slope + k @ (offset - anchor))
    return np.column_stack([anchor, c])


@pytest.mark.parametrize("gain", [[5.0, 8.0], K_FULL.tolist(), [0.0, 0.0]])
@pytest.mark.parametrize(
    ("coeffs", "anchor"),
    [
        ([[0.3, 1.0], [-0.2, 0.5]], [0.0, 0.0]),
        ([[0.0, 1.0], [0.0, 0.5]], [0.4, -0.7]),
        ([[1.0, -2.0], [0.5, 0.5]], [1.0, 0.5]),  # anchor at x̄(0): settles on x̄
    ],
)
def test_settled_formation_formula(gain: list, coeffs: list, anchor: list) -> None:
    r"""settled_formation(): x = p + θc with (I + K)c = (I + K)x̄' + K(x̄(0) − p).

    Reference (the equilibrium of (1)–(4) under (9), w = 0): x'' = 0 and x(0) = p give
    x = p + θc. The leader's boundary condition x'(1) = u reads
    c = −K(p + c) + K(x̄(0) + x̄') + x̄', i.e. (I + K)c = (I + K)x̄' + K(x̄(0) − p). When the
    anchor sits at x̄(0) the right side is (I + K)x̄' and the line is x̄ itself.
    """
    net = FormationNetwork(D_FULL, gain, coeffs, anchor=anchor)
    got = net.settled_formation().coefficients
    expected = _settled_by_hand(net.gain, np.asarray(coeffs, float), np.asarray(anchor, float))
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-14)
    mismatch = not np.allclose(np.asarray(coeffs)[:, 0], anchor)
    assert net.anchor_mismatch is mismatch
    np.testing.assert_allclose(net.anchor_offset, np.asarray(anchor) - np.asarray(coeffs)[:, 0])
    if not mismatch:
        np.testing.assert_allclose(got, coeffs, rtol=0, atol=1e-14)


@pytest.mark.parametrize("n", [2, 9, 40])
def test_settled_formation_is_chain_equilibrium(n: int) -> None:
    r"""The settled line is the chain's equilibrium with the anchor elsewhere (w = 0).

    Reference: in error coordinates the chain is ẏ = A_cl y + E y₀ with the anchor's error
    y₀ = p − x̄(0) (DESIGN.md §3, simulate.py). With x the settled line,
    y = x − x̄ = (p − x̄(0)) + θ(c − x̄') is a straight line, on which the chain is exact, so
    A_cl y + E y₀ = 0 to rounding — an independent check of the formula via the operators.
    """
    net = FormationNetwork(D_FULL, K_FULL, [[0.3, 1.0], [-0.2, 0.5]], anchor=[0.0, 0.0])
    ops = ChainOperators(n, net.diffusion)
    line = net.settled_formation()
    y = ops.join(line.position(ops.chain.theta) - net.formation.position(ops.chain.theta))
    residual = ops.closed_loop_A(net.gain) @ y + ops.E @ net.anchor_offset
    scale = float(np.abs(ops.closed_loop_A(net.gain)).max() * max(np.abs(y).max(), 1.0))
    np.testing.assert_allclose(residual, 0.0, atol=64 * EPS * scale)


def test_settled_formation_singular_gain() -> None:
    """I + K singular (K = −I): no unique equilibrium, ParameterError naming the gain.

    Reference: (I + K)c = … has no unique solution when det(I + K) = 0; the warning then
    says so instead of naming a line.
    """
    net = FormationNetwork(D_FULL, [-1.0, -1.0], [[0.3, 1.0], [0.0, 0.5]])
    with pytest.raises(ParameterError, match="singular"):
        net.settled_formation()
    with pytest.warns(FormationWarning, match="singular"):
        net.check_anchor()


def test_check_anchor_warns_only_on_mismatch() -> None:
    """FormationWarning (naming the settled line) iff the anchor is not at x̄(0).

    Reference: the paper needs a1 = a3 = 0 with the anchor at the origin (§1).
    """
    bad = FormationNetwork(D_FULL, K_FULL, [[0.3, 1.0], [-0.2, 0.5]])
    with pytest.warns(FormationWarning, match="settles on the line") as rec:
        bad.check_anchor()
    line = bad.settled_formation().coefficients
    assert str(line.tolist()) in str(rec[0].message)
    good = FormationNetwork(D_FULL, K_FULL, [[0.0, 1.0], [0.0, 0.5]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        good.check_anchor()
    assert good.to_dict()["anchor_mismatch"] is False
    assert "settled_formation" in bad.to_dict()


def test_anchor_offset_error_and_its_fix() -> None:
    """Anchor at the origin, x̄ = (0.3 + θ, −0.2 + 0.5θ): the settled line solves
    (I + K)c = (I + K)x̄' + K(x̄(0) − p) (DESIGN §2), so e₀ = −x̄(0), e₁ = (I+K)⁻¹K x̄(0),
    and ∫|e₀ + e₁θ|² = |e₀|² + e₀·e₁ + |e₁|²/3. Cross-checked by quadrature of the two
    lines; moving the anchor to x̄(0) removes the error."""
    coeffs = np.array([[0.3, 1.0], [-0.2, 0.5]])
    k = np.diag([5.0, 8.0])
    net = FormationNetwork([0.015, 0.015], k, LinearFormation(coeffs))
    theta = np.linspace(0.0, 1.0, 20001)
    gap = net.settled_formation().position(theta) - net.formation.position(theta)
    quad = np.sqrt(np.trapezoid(np.sum(gap**2, axis=1), theta))
    assert net.settled_error() == pytest.approx(quad, rel=1e-8)
    e0 = -coeffs[:, 0]
    e1 = np.linalg.solve(np.eye(2) + k, k @ coeffs[:, 0])
    assert net.settled_error() == pytest.approx(
        np.sqrt(e0 @ e0 + e0 @ e1 + e1 @ e1 / 3), rel=1e-12
    )
    fixed = net.with_anchor_at_formation()
    np.testing.assert_array_equal(fixed.anchor, coeffs[:, 0])
    assert not fixed.anchor_mismatch and fixed.settled_error() == 0.0
    np.testing.assert_array_equal(net.anchor, [0.0, 0.0])  # the original is unchanged
