"""Curved formations (issue #7, item 1): each family is an equilibrium of its protocol.

References: the closed-form curves of each family (cos/sin, e^{σθ} sin, cosh/sinh) against
the matrix-exponential evaluation; the ODE D x̄'' + B x̄' + Λ x̄ = 0 checked with a
fourth-order finite-difference x̄'' of the evaluated curve (error O(h⁴) ≈ 1e-9 at
h = 1e-3); geometry (|x̄| = R on a circle, x² − y² = a² on a hyperbola); the Robin limit
dμ₁(k)² → dπ² as k → ∞ (tan μ = −μ/k).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from _refusal import refused

from continuum_ctrl.curves import CurvedFormation, arc, hyperbolic, line, modulated, sinusoid
from continuum_ctrl.errors import ParameterError

THETA = np.linspace(0.0, 1.0, 41)
D_FULL = np.array([[0.02, 0.005], [0.005, 0.01]])  # SPD, not diagonal


def _ode_residual(f: CurvedFormation) -> float:
    """max |D x̄'' + B x̄' + Λ x̄| / max |Λ x̄| with x̄', x̄'' by 4th-order differences."""
    h = 1e-3
    th = np.linspace(0.1, 0.9, 9)
    p = [f.position(th + j * h) for j in (-2, -1, 0, 1, 2)]
    d1 = (p[0] - 8 * p[1] + 8 * p[3] - p[4]) / (12 * h)
    d2 = (-p[0] + 16 * p[1] - 30 * p[2] + 16 * p[3] - p[4]) / (12 * h**2)
    res = d2 @ f.diffusion.T + d1 @ f.advection.T + p[2] @ f.reaction.T
    scale = max(float(np.abs(p[2] @ f.reaction.T).max()), float(np.abs(d2 @ f.diffusion.T).max()))
    return float(np.abs(res).max()) / scale


@pytest.mark.parametrize("diffusion", [(1.0, 1.0), (0.015, 0.03), D_FULL], ids=str)
def test_arc_is_a_circle_of_the_given_angle(diffusion: object) -> None:
    f = arc(2.0, 1.5 * np.pi, start_angle=0.25, diffusion=diffusion)
    p = f.position(THETA)
    np.testing.assert_allclose(np.hypot(p[:, 0], p[:, 1]), 2.0, rtol=1e-12)
    expected = 2.0 * np.column_stack(
        [np.cos(0.25 + 1.5 * np.pi * THETA), np.sin(0.25 + 1.5 * np.pi * THETA)]
    )
    np.testing.assert_allclose(p, expected, atol=1e-12)
    np.testing.assert_allclose(f.reaction, (1.5 * np.pi) ** 2 * np.asarray(f.diffusion))
    assert not np.any(f.advection)
    assert _ode_residual(f) < 1e-7


def test_elliptic_arc_and_feed_forward() -> None:
    """x̄ = (R cos αθ, ρR sin αθ): the leader's feed-forward is x̄'(1) = αR(−sin α, ρ cos α)."""
    f = arc(1.0, 2.0, ratio=0.5)
    np.testing.assert_allclose(f.leader_slope, [-2.0 * np.sin(2.0), np.cos(2.0)], atol=1e-12)
    np.testing.assert_allclose(f.at_leader, [np.cos(2.0), 0.5 * np.sin(2.0)], atol=1e-12)
    np.testing.assert_allclose(f.offset, [1.0, 0.0])


@pytest.mark.parametrize("diffusion", [(0.015, 0.03), D_FULL], ids=["diag", "full"])
def test_modulated_curve_matches_its_closed_form(diffusion: object) -> None:
    amp, s, w, ph = np.array([1.0, 0.5]), -0.8, 5.0, np.array([0.3, 1.2])
    f = modulated(amp, s, w, phase=ph, diffusion=diffusion)
    expected = amp * np.exp(s * THETA)[:, None] * np.sin(w * THETA[:, None] + ph)
    np.testing.assert_allclose(f.position(THETA), expected, atol=1e-12)
    assert _ode_residual(f) < 1e-7


def test_sinusoid_and_hyperbola_geometry() -> None:
    s = sinusoid([1.0, 2.0], 3.0, phase=[0.0, 0.5], diffusion=(0.1, 0.2))
    np.testing.assert_allclose(
        s.position(THETA),
        np.column_stack([np.sin(3 * THETA), 2 * np.sin(3 * THETA + 0.5)]),
        atol=1e-12,
    )
    h = hyperbolic(1.7, [2.0, 0.0], [0.0, 2.0])  # (2 cosh κθ, 2 sinh κθ)
    p = h.position(THETA)
    np.testing.assert_allclose(p[:, 0] ** 2 - p[:, 1] ** 2, 4.0, rtol=1e-11)
    np.testing.assert_allclose(h.reaction, -(1.7**2) * np.eye(2))
    assert _ode_residual(s) < 1e-7 and _ode_residual(h) < 1e-7


def test_line_is_the_papers_formation() -> None:
    a = np.array([[0.0, 1.0], [0.2, 0.5]])
    f = line(a)
    np.testing.assert_allclose(
        f.position(THETA), (a @ np.vstack([np.ones_like(THETA), THETA])).T, atol=1e-14
    )
    assert f.size() == pytest.approx(np.hypot(1.0, 0.5), rel=1e-12)


def test_proportional_limit_is_the_robin_root_and_below_pi() -> None:
    """λ < dμ₁(k)²: μ₁ solves tan μ = −μ/k in (π/2, π); μ₁ → π as k → ∞ (DESIGN §2), so
    the proportional law cannot hold an arc of angle ≥ π (Λ = α² D)."""
    f = arc(1.0, 2.5, diffusion=(0.015, 0.015))
    for k in (1.0, 8.0, 1e4):
        lim = f.proportional_limit(np.diag([k, k]))
        assert lim is not None
        mu = np.sqrt(lim[0] / 0.015)
        assert np.pi / 2 < mu < np.pi
        assert np.tan(mu) == pytest.approx(-mu / k, rel=1e-8)
    assert f.proportional_limit(np.diag([1e4, 1e4]))[0] == pytest.approx(
        0.015 * np.pi**2, rel=1e-3
    )
    assert arc(1.0, 2.5, diffusion=D_FULL).proportional_limit(np.eye(2)) is None


@pytest.mark.parametrize(
    ("call", "fragments"),
    [
        (lambda: arc(-1.0, 1.0), ("`radius`", "> 0")),
        (lambda: arc(1.0, 0.0), ("`angle`", "non-zero")),
        (lambda: arc(1.0, float("nan")), ("`angle`",)),
        (lambda: arc(1.0, 1.0, diffusion=[[1.0, 2.0], [2.0, 1.0]]), ("`diffusion`",)),
        (lambda: sinusoid([1.0], 1.0), ("`amplitude`",)),
        (lambda: modulated([1.0, 1.0], 0.1, -2.0), ("`frequency`", "> 0")),
        (lambda: hyperbolic(0.0, [1, 0], [0, 1]), ("`rate`",)),
        (lambda: line([[1.0, 2.0, 3.0]]), ("`coefficients`",)),
        (lambda: arc(1.0, 1.0).position("a"), ("`theta`",)),
    ],
)
def test_bad_curve_parameters_are_refused(
    call: Callable[[], object], fragments: tuple[str, ...]
) -> None:
    with refused(ParameterError, *fragments):
        call()


def test_l2_distance_is_the_quadrature_of_the_difference() -> None:
    """Van Loan's Gramian against scipy.integrate.quad of |x̄ − x̃|² (independent)."""
    import scipy.integrate as si

    f = modulated((0.5, 0.3), 0.4, 2.0, phase=(0.3, 1.0), diffusion=D_FULL)
    g = f.with_start([0.1, -0.2], [0.3, 0.05])

    def gap(t: float) -> float:
        return float(np.sum((f.position([t]) - g.position([t])) ** 2))

    quad = si.quad(gap, 0.0, 1.0, epsabs=1e-14, epsrel=1e-12)[0]
    assert f.l2_distance(g) == pytest.approx(np.sqrt(quad), rel=1e-9)
    assert f.l2_distance(f) == 0.0
    with refused(ParameterError, "`other`"):
        f.l2_distance(arc(1.0, 1.0))


def test_settled_curve_meets_the_anchor_and_the_leader_law() -> None:
    """The settled curve solves the same ODE with x(0) = p and the leader's Robin condition
    x'(1) = −K x(1) + K x̄(1) + x̄'(1) (checked by evaluation); for a line it is the closed
    form of FormationNetwork.settled_formation
    (reference: (I + K) c = (I + K) x̄' + K(x̄(0) − p))."""
    from continuum_ctrl import FormationNetwork

    k = np.array([[3.0, 0.5], [0.2, 6.0]])
    f = arc(1.0, 2.0, diffusion=(0.1, 0.1))
    p = np.array([0.0, 0.0])
    s = f.settled(p, k)
    np.testing.assert_allclose(s.offset, p)
    np.testing.assert_allclose(
        s.leader_slope, -k @ s.at_leader + k @ f.at_leader + f.leader_slope, atol=1e-12
    )
    coeffs = [[0.5, 1.0], [-0.3, 0.5]]
    lin = line(coeffs, diffusion=(0.1, 0.1)).settled(p, k)
    ref = FormationNetwork((0.1, 0.1), k, coeffs, anchor=p)
    np.testing.assert_allclose(lin.start_slope, ref.settled_formation().slope, atol=1e-12)
    assert line(coeffs, diffusion=(0.1, 0.1)).l2_distance(lin) == pytest.approx(
        ref.settled_error(), rel=1e-10
    )
