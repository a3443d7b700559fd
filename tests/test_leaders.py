"""Leader laws beyond (9) (issue #7, item 2): proportional-integral and backstepping.

References: the kernel equations k_θθ − k_ss = a k, k(θ, 0) = 0, k(θ, θ) = −aθ/2
(Smyshlyaev & Krstic 2004) by finite differences; the power series of I₁(√q)/√q on both
sides of q = 0; the target system's decay rate c + dπ²/4 (its eigenvalues are
−c − d((2n − 1)π/2)²) approached at second order in h by the chain; the PI loop's
equilibrium at constant w̄ (algebra: ξ̇ = y(1) = 0 forces y ≡ 0, ξ = K_I⁻¹w̄) next to the
proportional law's θ(I + K)⁻¹w̄ (DESIGN §2).
"""

from __future__ import annotations

from math import factorial

import numpy as np
import pytest
from _refusal import refused

from continuum_ctrl.discretize import ChainOperators, ParabolicChainOperators
from continuum_ctrl.errors import ParameterError
from continuum_ctrl.leaders import (
    BacksteppingLeader,
    PILeader,
    backstepping_kernel,
    kernel_derivative,
)


def _series_f(q: float, terms: int = 30) -> float:
    """I₁(√q)/√q = ½ Σ (q/4)^m / (m!(m+1)!)."""
    return 0.5 * sum((q / 4) ** m / (factorial(m) * factorial(m + 1)) for m in range(terms))


@pytest.mark.parametrize("a", [20.0, 1e-3, -15.0])
def test_kernel_solves_its_pde_and_boundary_conditions(a: float) -> None:
    """a < 0 (λ + c < 0) takes the J-Bessel branch of the same entire function."""
    h = 1e-3
    th, s = np.array([0.5, 0.8, 0.95]), np.array([0.2, 0.3, 0.6])

    def k(t: np.ndarray, y: np.ndarray) -> np.ndarray:
        return backstepping_kernel(t, y, a)

    kxx = (k(th + h, s) - 2 * k(th, s) + k(th - h, s)) / h**2
    kyy = (k(th, s + h) - 2 * k(th, s) + k(th, s - h)) / h**2
    scale = max(float(np.abs(a * k(th, s)).max()), 1e-12)
    assert np.abs(kxx - kyy - a * k(th, s)).max() / scale < 1e-4  # O(h²) differences
    np.testing.assert_array_equal(k(th, 0 * th), 0.0)
    np.testing.assert_allclose(k(th, th), -a * th / 2, rtol=1e-12)
    kt = (k(1 + h + 0 * s, s) - k(1 - h + 0 * s, s)) / (2 * h)
    np.testing.assert_allclose(kernel_derivative(s, a), kt, rtol=1e-5)
    q = a * (th[1] ** 2 - s[1] ** 2)
    assert k(th[1], s[1]) == pytest.approx(-a * s[1] * _series_f(q), rel=1e-12)


D, LAM, C = 0.015, 0.2, 0.1  # λ > dπ² ≈ 0.148: beyond what the proportional law holds


def test_backstepping_stabilises_and_reaches_the_designed_decay_at_second_order() -> None:
    law = BacksteppingLeader([D, D], [LAM, LAM], C)
    assert law.designed_decay_rate == pytest.approx(C + D * np.pi**2 / 4, rel=1e-15)
    errors = []
    for n in (25, 50, 100, 200):
        ops = ParabolicChainOperators(n, np.diag([D, D]), reaction=[LAM, LAM])
        open_loop = ops.A.toarray()  # the reaction is in A
        np.testing.assert_array_equal(
            open_loop, ChainOperators(n, np.diag([D, D])).A.toarray() + LAM * np.eye(2 * n)
        )
        assert np.linalg.eigvals(open_loop).real.max() > 0.1  # unstable without control
        a = law.closed_loop(ops.A, ops.B, ops.theta, ops.weights)
        rate = -np.linalg.eigvals(a).real.max()
        errors.append(abs(rate - law.designed_decay_rate))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    np.testing.assert_allclose(orders, 2.0, atol=0.05)
    assert errors[-1] < 2e-5


def test_backstepping_beats_every_proportional_gain_here() -> None:
    """The proportional law's closed loop has decay dμ₁(k)² − λ < dπ² − λ < 0 for every
    k ≥ 0 when λ > dπ²: even k = 10⁴ leaves the chain unstable."""
    ops = ChainOperators(60, np.diag([D, D]))
    a = ops.closed_loop_A(np.diag([1e4, 1e4])).toarray() + LAM * np.eye(120)
    assert np.linalg.eigvals(a).real.max() > 0.0


def test_pi_leader_rejects_a_constant_disturbance() -> None:
    k, ki, wbar = np.diag([5.0, 8.0]), np.diag([0.5, 1.0]), np.array([1.0, 0.5])
    ops = ChainOperators(20, np.diag([D, D]))
    pi = PILeader(k, ki)
    a = pi.closed_loop(ops.A, ops.B, ops.C_leader).toarray()
    assert np.linalg.eigvals(a).real.max() < -0.05
    steady = np.linalg.solve(-a, pi.augment_input(ops.B) @ wbar)
    np.testing.assert_allclose(steady[:-2], 0.0, atol=1e-12)
    np.testing.assert_allclose(steady[-2:], np.linalg.solve(ki, wbar), rtol=1e-10)
    # the proportional law at the same w̄: y = θ (I + K)⁻¹ w̄ on every agent
    prop = np.linalg.solve(-ops.closed_loop_A(k).toarray(), ops.B @ wbar)
    expected = np.outer(np.linalg.solve(np.eye(2) + k, wbar), ops.chain.theta).ravel()
    np.testing.assert_allclose(prop, expected, rtol=1e-10)
    z = pi.augment_output(ops.C_z)
    assert z.shape == (ops.C_z.shape[0], 2 * 20 + 2)


@pytest.mark.parametrize(
    ("call", "fragments"),
    [
        (lambda: BacksteppingLeader([[1, 0.1], [0.1, 1]], [1, 1], 0.1), ("`diffusion`",)),
        (lambda: BacksteppingLeader([1, 1], [[1, 0.2], [0, 1]], 0.1), ("`reaction`",)),
        (lambda: BacksteppingLeader([1, 1], [1, 1], -0.1), ("`damping`",)),
        (lambda: BacksteppingLeader([1, -1], [1, 1], 0.1), ("`diffusion`",)),
        (lambda: PILeader([1, 1], [1, 2, 3]), ("`integral_gain`",)),
        (
            lambda: BacksteppingLeader([1, 1], [1, 1], 0.0).chain_gains([0.5, 0.7], [1, 1]),
            ("`theta`",),
        ),
    ],
)
def test_bad_leader_parameters_are_refused(call, fragments) -> None:  # type: ignore[no-untyped-def]
    with refused(ParameterError, *fragments):
        call()
