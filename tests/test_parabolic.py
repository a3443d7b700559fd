r"""General parabolic chains (issue 6): the discretisation against closed forms.

The PDE (one axis, constant coefficients) is :math:`y_t = d y'' + b y' + \lambda y`.
References, derived here and independent of the package:

Eigenvalues (separation of variables). With :math:`y = e^{-b\theta/(2d)} v` the operator
becomes :math:`d v'' + (\lambda - b^2/(4d)) v`, and the end conditions keep their type
(a Robin coefficient shifts by ±b/(2d)). Hence

- Dirichlet–Dirichlet: :math:`s_n = \lambda - b^2/(4d) - d n^2\pi^2`, n ≥ 1;
- free anchor (y'(0) = 0), Dirichlet leader, b = 0: :math:`s_n = \lambda - d (n-\tfrac12)^2\pi^2`;
- Neumann–Neumann, b = 0: :math:`s_n = \lambda - d n^2\pi^2`, n ≥ 0;
- Robin anchor y'(0) = r y(0), Robin leader y'(1) = −k y(1), b = 0: with
  :math:`v = \mu\cos\mu\theta + r\sin\mu\theta` (so v'(0) = r v(0)) the leader condition is
  :math:`(r + k)\mu\cos\mu + (kr - \mu^2)\sin\mu = 0`, and :math:`s = \lambda - d\mu^2`.

A second-order scheme has eigenvalue errors :math:`O(h^2)`: the observed order
:math:`\log_2(e_N/e_{2N})` must be 2 within 0.1 (ghost nodes at Neumann/Robin ends,
central differences inside). The steady states are two-point BVPs solved by hand in each
test's docstring.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from continuum_ctrl.discretize import ChainOperators, ParabolicChainOperators
from continuum_ctrl.errors import ParameterError
from continuum_ctrl.parabolic import ParabolicNetwork
from continuum_ctrl.terms import Boundary, OutputSpec, Profile

NS = (20, 40, 80)


def _order(errors: list[float]) -> list[float]:
    return [float(np.log2(errors[i] / errors[i + 1])) for i in range(len(errors) - 1)]


def _slowest(ops: ParabolicChainOperators, k: float = 0.0, axis: int = 0) -> float:
    """Largest real eigenvalue of one axis block (diagonal coefficients decouple)."""
    a = ops.closed_loop_A(np.diag([k, k])).toarray()
    m = ops.n_nodes
    block = a[axis * m : (axis + 1) * m, axis * m : (axis + 1) * m]
    assert np.all(a[:m, m:] == 0.0) and np.all(a[m:, :m] == 0.0)
    return float(np.max(np.linalg.eigvals(block).real))


def test_defaults_are_the_paper_chain_bit_for_bit() -> None:
    """Reference: identity. With B = Λ = 0, Dirichlet anchor, Neumann leader and w at the
    leader every operator equals :class:`ChainOperators` exactly (so the paper's numbers
    cannot move)."""
    d, k = np.array([[0.02, 0.005], [0.005, 0.01]]), np.array([[2.0, 0.5], [-0.3, 1.0]])
    gen, ref = ParabolicChainOperators(12, d), ChainOperators(12, d)
    for name in ("A", "B", "B_w", "E", "C_leader", "C_z"):
        x, y = getattr(gen, name), getattr(ref, name)
        x = x.toarray() if hasattr(x, "toarray") else x
        y = y.toarray() if hasattr(y, "toarray") else y
        assert np.array_equal(x, y), name
    assert np.array_equal(gen.closed_loop_A(k).toarray(), ref.closed_loop_A(k).toarray())
    assert np.array_equal(gen.weights, ref.weights) and np.array_equal(gen.theta, ref.theta)
    assert ParabolicNetwork(d, k).is_paper_case


def _robin_robin_mu1(r: float, k: float) -> float:
    """Smallest μ > 0 of (r + k) μ cos μ + (k r − μ²) sin μ = 0 (module docstring)."""

    def f(mu: float) -> float:
        return (r + k) * mu * np.cos(mu) + (k * r - mu**2) * np.sin(mu)

    grid = np.linspace(1e-6, 2 * np.pi, 4001)
    vals = [f(x) for x in grid]
    i = next(j for j in range(grid.size - 1) if vals[j] * vals[j + 1] < 0)
    return float(brentq(f, grid[i], grid[i + 1], xtol=1e-15))


CASES = {
    # name: (anchor, leader, d, b, lam, reference slowest eigenvalue)
    "dirichlet-dirichlet-advection-reaction": (
        Boundary("dirichlet"),
        Boundary("dirichlet"),
        0.02,
        0.01,
        0.05,
        0.05 - 0.01**2 / (4 * 0.02) - 0.02 * np.pi**2,
    ),
    "free-anchor-dirichlet-leader": (
        Boundary("neumann"),
        Boundary("dirichlet"),
        0.02,
        0.0,
        0.03,
        0.03 - 0.02 * (np.pi / 2) ** 2,
    ),
    "neumann-neumann-second-mode": (
        Boundary("neumann"),
        Boundary("neumann"),
        0.02,
        0.0,
        -0.01,
        None,  # the slowest is λ itself (constant mode, exact on any grid): see below
    ),
    "robin-robin": (
        Boundary("robin", [0.7, 0.7]),
        Boundary("robin", [1.5, 1.5]),
        0.02,
        0.0,
        0.0,
        -0.02 * _robin_robin_mu1(0.7, 1.5) ** 2,
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_eigenvalues_converge_at_second_order(case: str) -> None:
    """Reference: the closed-form eigenvalues of the module docstring; order 2 in N.

    Neumann–Neumann: the constant mode gives s₀ = λ exactly for every N (the stencil is
    exact on constants), and the second s₁ = λ − dπ² converges at order 2.
    """
    anchor, leader, d, b, lam, ref = CASES[case]
    errors = []
    for n in NS:
        ops = ParabolicChainOperators(
            n,
            [d, 2 * d],
            advection=[b, b],
            reaction=[lam, lam],
            anchor=anchor,
            leader=leader,
            disturbance_location="distributed",
        )
        if ref is None:
            a = ops.A.toarray()[: ops.n_nodes, : ops.n_nodes]
            eig = np.sort(np.linalg.eigvals(a).real)[::-1]
            assert eig[0] == pytest.approx(lam, abs=1e-12)
            errors.append(abs(eig[1] - (lam - d * np.pi**2)))
        else:
            errors.append(abs(_slowest(ops) - ref))
    orders = _order(errors)
    assert all(abs(p - 2.0) < 0.1 for p in orders), (errors, orders)


def test_robin_leader_adds_the_leader_gain() -> None:
    """Reference: the leader law u = −K y(1) on y_θ(1) = −R y(1) + u is the Robin condition
    with coefficient R + K, so (R, K) and (0, R + K) give identical closed loops."""
    robin = ParabolicChainOperators(16, [0.02, 0.01], leader=Boundary("robin", [0.5, 1.0]))
    plain = ParabolicChainOperators(16, [0.02, 0.01])
    a1 = robin.closed_loop_A(np.diag([2.0, 3.0])).toarray()
    a2 = plain.closed_loop_A(np.diag([2.5, 4.0])).toarray()
    np.testing.assert_allclose(a1, a2, rtol=1e-14, atol=0)


def test_weighted_operator_is_symmetric_without_advection() -> None:
    """Reference: with trapezoid weights (h/2 at Neumann/Robin end nodes) W L is symmetric,
    the discrete form of the self-adjointness used for the H∞ = DC argument."""
    ops = ParabolicChainOperators(
        9, [0.02, 0.02], anchor=Boundary("robin", [0.3, 0.3]), leader=Boundary("neumann")
    )
    w = np.kron(np.eye(2), np.diag(ops.weights))
    wa = w @ ops.closed_loop_A(np.diag([1.0, 2.0])).toarray()
    np.testing.assert_allclose(wa, wa.T, rtol=0, atol=1e-12 * np.abs(wa).max())


def test_advection_steady_state_and_integral_converge_at_second_order() -> None:
    r"""Reference: the BVP :math:`d y'' + b y' + 1 = 0`, y(0) = y(1) = 0, solved by hand:

    .. math:: y = \frac{1}{b}\Big(-\theta + \frac{1 - e^{-b\theta/d}}{1 - e^{-b/d}}\Big),
        \qquad \int_0^1 y\,d\theta = \frac1b\Big(-\frac12 + \frac{1 - \frac{d}{b}
        (1 - e^{-b/d})}{1 - e^{-b/d}}\Big).

    The chain's DC response −C A⁻¹ B_w (trapezoid ∫, distributed b ≡ 1) converges at order 2.
    """
    d, b = 0.05, 0.2
    q = 1.0 - np.exp(-b / d)
    exact = (-0.5 + (1.0 - d / b * q) / q) / b
    errors = []
    for n in NS:
        ops = ParabolicChainOperators(
            n,
            [d, d],
            advection=[b, b],
            leader=Boundary("dirichlet"),
            disturbance_location="distributed",
        )
        c = ops.output_matrix(OutputSpec("integral")).toarray()
        dc = -c @ np.linalg.solve(ops.A.toarray(), ops.B_w)
        assert dc[0, 1] == 0.0 and dc[1, 0] == 0.0
        errors.append(abs(dc[0, 0] - exact))
    orders = _order(errors)
    assert all(abs(p - 2.0) < 0.1 for p in orders), (errors, orders)


def test_profiles_on_the_grid() -> None:
    """Reference: the definitions — constant, θ, and samples p_j at θ_j = j/N (N + 1 of them),
    wrong counts refused naming the key."""
    nodes = np.arange(1, 5)
    np.testing.assert_array_equal(Profile("theta").at_nodes(nodes, 4), nodes / 4)
    np.testing.assert_array_equal(Profile(2.5).at_nodes(nodes, 4), np.full(4, 2.5))
    samples = Profile([0.0, 1.0, 4.0, 9.0, 16.0])
    np.testing.assert_array_equal(samples.at_nodes(nodes, 4), [1.0, 4.0, 9.0, 16.0])
    with pytest.raises(ParameterError, match=r"`disturbance.profile` has 5 samples.*= 11"):
        ParabolicChainOperators(
            10, [0.1, 0.1], disturbance_location="distributed", disturbance_profile=samples
        )


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"leader_boundary": "dirichlet"},
            r"`disturbance.location` = 'leader' is a flux disturbance.*'dirichlet'",
        ),
        (
            {"anchor_boundary": "dirichlet", "leader_boundary": "dirichlet", "gain": [1, 1]},
            r"`leader.K`.*no effect with `leader.boundary` = 'dirichlet'",
        ),
        ({"leader_boundary": "robin"}, r"`leader.boundary` = 'robin' needs.*`leader.robin`"),
        ({"disturbance_profile": "theta"}, r"`disturbance.profile` is only used with"),
        (
            {
                "leader_boundary": "dirichlet",
                "disturbance_location": "distributed",
                "outputs": ["leader_error"],
            },
            r"'leader_error' is not available with `leader.boundary` = 'dirichlet'",
        ),
        ({"outputs": ["integral", "integral"]}, r"names must be unique.*\['integral'\]"),
        ({"disturbance_location": "middle"}, r"`disturbance.location` must be one of"),
        ({"anchor_boundary": "periodic"}, r"`anchor.boundary` must be one of"),
    ],
)
def test_bad_combinations_are_refused(kwargs: dict, message: str) -> None:
    """Reference: the refusal rules of :class:`ParabolicNetwork` (each names its key)."""
    gain = kwargs.pop("gain", (0.0, 0.0))
    with pytest.raises(ParameterError, match=message):
        ParabolicNetwork([0.1, 0.1], gain, **kwargs)


def test_robin_coefficient_without_robin_is_refused() -> None:
    """Reference: a Robin matrix on a Dirichlet/Neumann end would be silently ignored."""
    with pytest.raises(ParameterError, match=r"`anchor.robin` is only used with"):
        Boundary("neumann", [1.0, 1.0], name="anchor.boundary")
