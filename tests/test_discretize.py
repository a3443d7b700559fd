r"""The chain discretisation (DESIGN.md §3) against hand-derived facts.

Every reference below is either an exact algebraic identity of the finite-difference chain
(derived in the docstring), the discrete dispersion relation derived in
``tests/_chain_reference.py``, or a convergence order in N towards the continuum (§2).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from _chain_reference import (
    chain_eigenvalues,
    continuum_mu1,
    continuum_unstable_nu,
)

from continuum_ctrl.discretize import Chain, ChainOperators
from continuum_ctrl.errors import ParameterError

D_FULL = np.array([[0.02, 0.005], [0.005, 0.01]])
K_FULL = np.array([[2.0, 0.5], [-0.3, 1.0]])
EPS = np.finfo(float).eps


def _scalar_block(n: int, d: float, k: float) -> np.ndarray:
    """Axis-0 block of the package's closed-loop operator for D = diag(d, ·), K = diag(k, ·)."""
    ops = ChainOperators(n, [d, 0.03])
    a = ops.closed_loop_A([k, 0.7]).toarray()
    assert np.all(a[:n, n:] == 0) and np.all(a[n:, :n] == 0)  # diagonal D, K decouple
    return a[:n, :n]


# ---------------------------------------------------------------------------------------
# grid, weights and the structure of the operators
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("n", [2, 3, 10, 257])
def test_grid_and_trapezoid_weights(n: int) -> None:
    """θ_i = i/N and W = h·(1, …, 1, ½): the trapezoid rule on [0, 1] with y₀ = 0 at θ = 0.

    Reference: the composite trapezoid rule on the nodes θ₀ = 0, …, θ_N = 1 has weights
    h/2, h, …, h, h/2; the anchor's h/2 multiplies y₀ = 0 and is left out, so Σ W_i = 1 − h/2.
    It integrates lines exactly (Σ W_i θ_i = ½), and by Euler–Maclaurin its error for a
    quadratic is exactly (h²/12)(f'(1) − f'(0)), i.e. Σ W_i θ_i² = 1/3 + h²/6.
    """
    ch = Chain(n)
    h = 1.0 / n
    np.testing.assert_allclose(ch.theta, np.arange(1, n + 1) / n, rtol=0, atol=4 * EPS)
    assert ch.theta[-1] == pytest.approx(1.0, abs=4 * EPS)
    np.testing.assert_allclose(ch.weights[:-1], h, rtol=4 * EPS)
    assert ch.weights[-1] == pytest.approx(h / 2, rel=4 * EPS)
    assert ch.weights.sum() == pytest.approx(1.0 - h / 2, rel=1e-14)
    assert np.dot(ch.weights, ch.theta) == pytest.approx(0.5, rel=1e-13)
    assert np.dot(ch.weights, ch.theta**2) == pytest.approx(1 / 3 + h**2 / 6, rel=1e-13)


@pytest.mark.parametrize("n", [2, 5, 64])
def test_weighted_laplacian_is_symmetric(n: int) -> None:
    """W·L is symmetric (and negative semidefinite with the anchor): the discrete Green identity.

    Reference: (W L)_{N,N−1} = (h/2)·(2/h²) = 1/h = h·(1/h²) = (W L)_{N−1,N}; every other
    off-diagonal pair is h/h² on both sides. yᵀ W L y = −Σ_{i=1}^{N} (y_i − y_{i−1})²/h ≤ 0
    with y₀ = 0 (summation by parts), checked on a random y.
    """
    ch = Chain(n)
    wl = sp.diags(ch.weights) @ ch.laplacian
    wl_dense = wl.toarray()
    scale = np.abs(wl_dense).max()
    np.testing.assert_allclose(wl_dense, wl_dense.T, rtol=0, atol=8 * EPS * scale)
    y = np.random.default_rng(n).standard_normal(n)
    dirichlet = np.sum(np.diff(np.concatenate([[0.0], y])) ** 2) / ch.h
    assert y @ wl_dense @ y == pytest.approx(-dirichlet, rel=1e-12)


def _poly(kind: str, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A vector polynomial y(θ) (N, 2) with y(0), y'(1) and y'' (constant) for both axes."""
    a = np.array([0.3, -1.2])
    c = np.array([-0.7, 2.5])
    q = np.array([1.5, -0.4])
    th = theta[:, None]
    if kind == "constant":
        return np.broadcast_to(a, (*theta.shape, 2)), a, 0 * a, 0 * a
    if kind == "line":
        return c * th, 0 * a, c, 0 * a
    if kind == "affine":
        return a + c * th, a, c, 0 * a
    return a + c * th + q * th**2, a, c + 2 * q, 2 * q  # quadratic


@pytest.mark.parametrize("kind", ["constant", "line", "affine", "quadratic"])
@pytest.mark.parametrize("n", [2, 7, 50])
def test_operator_exact_on_quadratics(kind: str, n: int) -> None:
    r"""A y + B y'(1) + E y(0) = D y'' exactly for every y of degree ≤ 2 (so 0 on lines).

    Reference: for a quadratic the central second difference is exact,
    (y_{i+1} − 2y_i + y_{i−1})/h² = y''. At the leader the ghost value
    y_{N+1} = y_{N−1} + 2h y'(1) is exact too: y(1+h) − y(1−h) = 2h y'(1) for degree ≤ 2
    (the odd Taylor terms of order ≥ 3 vanish). Row 1 takes y₀ = y(0) through E. In
    particular straight lines y = cθ give interior second differences 0 and the ghost flux
    c: A y + B c = 0, i.e. the chain's equilibria are exactly the straight segments (8).
    Checked with a non-diagonal D, axis-major state order.
    """
    ops = ChainOperators(n, D_FULL)
    y, y0, slope1, ypp = _poly(kind, ops.chain.theta)
    lhs = ops.A @ ops.join(y) + ops.B @ slope1 + ops.E @ y0
    rhs = ops.join(np.broadcast_to(D_FULL @ ypp, (n, 2)))
    scale = np.abs(ops.A).max() * np.abs(y).max()
    np.testing.assert_allclose(lhs, rhs, rtol=0, atol=64 * EPS * scale)


@pytest.mark.parametrize("diffusion", [[0.015, 0.04], D_FULL.tolist()])
def test_two_axis_operator_is_kron_axis_major(diffusion: list) -> None:
    """A = D ⊗ L with states ordered [y¹₁…y¹_N, y²₁…y²_N]; B = D ⊗ (2/h)e_N; E = D ⊗ e₁/h².

    Reference: for axis-major order the (a, b) N×N block of A couples axis b into axis a
    with D_ab·L — the Kronecker product, built here with numpy from the scalar L. ``join``
    and ``split`` must agree with that order: state index a·N + (i − 1) is agent i, axis a.
    """
    n = 6
    ops = ChainOperators(n, diffusion)
    d = np.asarray(diffusion, dtype=float)
    d = np.diag(d) if d.ndim == 1 else d
    lap = ops.chain.laplacian.toarray()
    np.testing.assert_array_equal(ops.A.toarray(), np.kron(d, lap))
    for a in range(2):
        for b in range(2):
            np.testing.assert_array_equal(
                ops.A.toarray()[a * n : (a + 1) * n, b * n : (b + 1) * n], d[a, b] * lap
            )
    e_n = np.zeros(n)
    e_n[-1] = 2.0 / ops.chain.h
    e_1 = np.zeros(n)
    e_1[0] = 1.0 / ops.chain.h**2
    np.testing.assert_array_equal(ops.B, np.kron(d, e_n[:, None]))
    np.testing.assert_array_equal(ops.E, np.kron(d, e_1[:, None]))
    agents = np.arange(2 * n, dtype=float).reshape(n, 2)  # agent i axis a → 2i + a
    state = ops.join(agents)
    np.testing.assert_array_equal(state[:n], agents[:, 0])
    np.testing.assert_array_equal(state[n:], agents[:, 1])
    np.testing.assert_array_equal(ops.split(state), agents)
    batch = np.stack([agents, -agents])
    np.testing.assert_array_equal(ops.split(ops.join(batch)), batch)
    leader = ops.C_leader @ state
    np.testing.assert_array_equal(leader, agents[-1])


@pytest.mark.parametrize("gain", [[5.0, 8.0], K_FULL.tolist(), [[0.0, 0.0], [0.0, 0.0]]])
@pytest.mark.parametrize("n", [2, 9])
def test_closed_loop_matches_hand_built(gain: list, n: int) -> None:
    """closed_loop_A(K) = A − B K C_leader, built densely by hand with numpy.

    Reference: the leader law (13) U = −K y_N enters through B, so the closed loop is the
    dense product A − B·K·C_leader with C_leader picking rows N and 2N of the state.
    """
    ops = ChainOperators(n, D_FULL)
    k = np.asarray(gain, dtype=float)
    k = np.diag(k) if k.ndim == 1 else k
    c = np.zeros((2, 2 * n))
    c[0, n - 1] = c[1, 2 * n - 1] = 1.0
    np.testing.assert_array_equal(ops.C_leader.toarray(), c)
    hand = ops.A.toarray() - ops.B @ k @ c
    got = ops.closed_loop_A(gain)
    assert sp.issparse(got)
    np.testing.assert_allclose(got.toarray(), hand, rtol=0, atol=8 * EPS * np.abs(hand).max())


def test_weighted_formation_output() -> None:
    """C_z = I ⊗ W^{1/2}: |C_z y|² = Σ_i W_i |y_i|² (trapezoid ∫₀¹|y|²), exactly.

    Reference: direct sum over agents of W_i (y¹_i² + y²_i²) for a random y.
    """
    ops = ChainOperators(11, D_FULL)
    y = np.random.default_rng(3).standard_normal(2 * 11)
    direct = np.sum(ops.chain.weights * np.sum(ops.split(y) ** 2, axis=1))
    assert np.sum((ops.C_z @ y) ** 2) == pytest.approx(direct, rel=1e-14)


# ---------------------------------------------------------------------------------------
# spectrum: the exact discrete dispersion relation and the continuum limit
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("k", [0.0, 0.5, -0.5, -0.9, 3.0, 5.0, -1.5])
@pytest.mark.parametrize("n", [5, 10, 40, 100])
def test_dispersion_relation(n: int, k: float) -> None:
    r"""Dense eigenvalues of the scalar chain = roots of −cos(Nφ) sin φ = hk sin(Nφ).

    Reference (derived in tests/_chain_reference.py): eigenvectors sin(iφ), eigenvalues
    −(4d/h²) sin²(φ/2), with φ from the ghost-node row; for k > 1 (k < −1) one root is
    φ = π + iψ (φ = iψ) with tanh(Nψ) = sinh ψ/(h|k|). The roots are bracketed analytically
    and solved with brentq to full precision. numpy's nonsymmetric eigensolver is
    backward stable, so each computed eigenvalue is within a few ε‖A‖ of the exact one
    (the matrix is W^{1/2}-similar to a symmetric one, eigenvector condition ≤ √2):
    tolerance 1e-10·|λ| + 1e-12·‖A‖.
    """
    d = 0.015
    a = _scalar_block(n, d, k)
    ev = np.linalg.eigvals(a)
    assert np.abs(ev.imag).max() <= 1e-12 * np.abs(ev).max()  # real spectrum
    ev = np.sort(ev.real)
    ref = chain_eigenvalues(n, k, d)
    assert ref.size == n
    tol = 1e-10 * np.abs(ref) + 1e-12 * np.abs(a).max()
    assert np.all(np.abs(ev - ref) <= tol), np.abs(ev - ref).max()


@pytest.mark.parametrize("n", [3, 10, 200])
def test_zero_eigenvalue_at_k_minus_one(n: int) -> None:
    r"""At k = −1 the chain has the eigenvalue 0 with eigenvector y_i = θ_i, for every N.

    Reference: y = θ is a straight line, so interior second differences vanish; the ghost
    row gives (2θ_{N−1} − 2θ_N)/h² − (2k/h)θ_N = −2/h − 2k/h = 0 at k = −1. (g(0) = 1 + k
    in the dispersion relation: the root φ₁ reaches 0, the stability boundary is k = −1
    exactly, as in the continuum.)
    """
    a = _scalar_block(n, 0.02, -1.0)
    theta = Chain(n).theta
    np.testing.assert_allclose(a @ theta, 0.0, atol=32 * EPS * np.abs(a).max())


def _slowest(n: int, k: float, d: float) -> float:
    return float(np.max(np.linalg.eigvals(_scalar_block(n, d, k)).real))


@pytest.mark.parametrize("n", [4, 10, 33, 100])
def test_k0_slowest_eigenvalue_closed_form(n: int) -> None:
    r"""k = 0: λ₁ = −4dN² sin²(π/(4N)) = −(dπ²/4)(1 − π²h²/48 + O(h⁴)).

    Reference: with k = 0 the dispersion relation is cos(Nφ) = 0, so φ₁ = π/(2N) and
    λ₁ = −(4d/h²) sin²(π/(4N)); the expansion sin²x = x²(1 − x²/3 + …) with x = π/(4N)
    gives the O(h²) relative offset π²h²/48 from the continuum's −dπ²/4; the next term of
    sin²x/x² = 1 − x²/3 + 2x⁴/45 changes that offset by the relative amount 2x²/15 < x²/5.
    """
    d = 0.015
    lam = _slowest(n, 0.0, d)
    exact = -4 * d * n**2 * np.sin(np.pi / (4 * n)) ** 2
    assert lam == pytest.approx(exact, rel=1e-11)
    rel = (lam + d * np.pi**2 / 4) / (d * np.pi**2 / 4)
    x = np.pi / (4 * n)
    assert rel == pytest.approx(x**2 / 3, rel=x**2 / 5)


@pytest.mark.parametrize("k", [0.0, 0.5, 5.0, -0.5, -0.9, 3.0])
def test_slowest_eigenvalue_converges_second_order(k: float) -> None:
    r"""λ₁(N) → −dμ₁² with μ₁ cos μ₁ + k sin μ₁ = 0, at order 2 in N.

    Reference: the continuum eigenvalue (brentq on cos μ + k sin μ/μ in (0, π)); the
    chain is a second-order discretisation (central differences, second-order ghost node),
    so the observed order log₂(|λ(N) − λ∞|/|λ(2N) − λ∞|) from N = 20, 40, 80 must be 2,
    and so must the reference-free estimate log₂((λ_N − λ_2N)/(λ_2N − λ_4N)). A first-order
    boundary treatment would give 1. Tolerance ±0.03 (the O(h⁴) term moves the estimate
    by about 1e-3 at N = 20).
    """
    d = 0.015
    lam_inf = -d * continuum_mu1(k) ** 2
    lam = [_slowest(n, k, d) for n in (20, 40, 80)]
    orders = [np.log2(abs(lam[i] - lam_inf) / abs(lam[i + 1] - lam_inf)) for i in range(2)]
    richardson = np.log2((lam[0] - lam[1]) / (lam[1] - lam[2]))
    assert orders == pytest.approx([2.0, 2.0], abs=0.03)
    assert richardson == pytest.approx(2.0, abs=0.03)
    assert abs(lam[-1] - lam_inf) <= 2e-3 * abs(lam_inf)


def test_continuum_mu1_paper_values() -> None:
    """μ₁(k=0) = π/2 (rate dπ²/4); μ₁ solves μ cos μ + k sin μ = 0 for the paper's gains.

    Reference: cos μ = 0 at k = 0; for k = 5, 8 the residual of the defining equation.
    """
    assert continuum_mu1(0.0) == pytest.approx(np.pi / 2, rel=1e-14)
    for k in (5.0, 8.0):
        mu = continuum_mu1(k)
        assert np.pi / 2 < mu < np.pi
        assert mu * np.cos(mu) + k * np.sin(mu) == pytest.approx(0.0, abs=1e-13)


@pytest.mark.parametrize("k", [-3.0, -1.5, -1.05, -0.95, -0.5, 0.0, 5.0])
def test_stability_threshold_k_minus_one(k: float) -> None:
    r"""The chain is exponentially stable iff k > −1; for k < −1 one eigenvalue is positive.

    Reference: g(0) = 1 + k (dispersion relation) — for k > −1 all roots are real φ ∈ (0, π)
    or φ = π + iψ, all with λ < 0; for k < −1 exactly one root is φ = iψ with
    λ = (4d/h²) sinh²(ψ/2) > 0. As N → ∞ it tends to the continuum's unstable eigenvalue
    dν², tanh ν = ν/|k| (order 2: checked at N = 40, 80).
    """
    d = 0.02
    for n in (40, 80):
        ev = np.linalg.eigvals(_scalar_block(n, d, k)).real
        positive = int(np.sum(ev > 0))
        if k > -1:
            assert positive == 0
            assert ev.max() < 0
        else:
            assert positive == 1
    if k < -1:
        lam_inf = d * continuum_unstable_nu(k) ** 2
        e40 = _slowest(40, k, d) - lam_inf
        e80 = _slowest(80, k, d) - lam_inf
        assert np.log2(abs(e40) / abs(e80)) == pytest.approx(2.0, abs=0.05)


@pytest.mark.parametrize("lam_min_ksym", [-0.9, 0.0, 2.0])
def test_discrete_energy_dissipation(lam_min_ksym: float) -> None:
    r"""P = D⁻¹ ⊗ W makes the closed loop dissipative when λmin((K + Kᵀ)/2) > −1.

    Reference (discrete V_D of §2): (D⁻¹ ⊗ W)(D ⊗ L) = I ⊗ WL and (D⁻¹ ⊗ W) B = I ⊗ e_N
    (W_N·2/h = 1), so P A_cl = I ⊗ WL − K ⊗ e_N e_Nᵀ exactly, and
    ½ d/dt yᵀPy = −Σ_i |y_i − y_{i−1}|²/h − y_Nᵀ K y_N. By Cauchy–Schwarz
    |y_N|² ≤ Σ|y_i − y_{i−1}|²/h (equality on straight lines), so the symmetric part of
    P A_cl is negative definite iff λmin(K_sym) > −1 — for any D > 0. Witness for the
    boundary: at λmin(K_sym) = −1.1 the line y = θ v (v the eigenvector) gives
    ½ V̇ = −|v|² + 1.1|v|² > 0.
    """
    n = 12
    rot = np.array([[0.6, -0.8], [0.8, 0.6]])
    ksym = rot @ np.diag([lam_min_ksym, lam_min_ksym + 1.3]) @ rot.T
    k = ksym + np.array([[0.0, 0.7], [-0.7, 0.0]])  # add a skew part (does not dissipate)
    ops = ChainOperators(n, D_FULL)
    p = np.kron(np.linalg.inv(D_FULL), np.diag(ops.chain.weights))
    pa = p @ ops.closed_loop_A(k).toarray()
    e_nn = np.zeros((n, n))
    e_nn[-1, -1] = 1.0
    expected = np.kron(np.eye(2), np.diag(ops.chain.weights) @ ops.chain.laplacian.toarray())
    expected -= np.kron(k, e_nn)
    np.testing.assert_allclose(pa, expected, rtol=0, atol=64 * EPS * np.abs(expected).max())
    sym = 0.5 * (pa + pa.T)
    assert np.linalg.eigvalsh(sym).max() < 0

    bad = rot @ np.diag([-1.1, 0.5]) @ rot.T
    pa_bad = p @ ops.closed_loop_A(bad).toarray()
    v = rot[:, 0]
    y = ops.join(np.outer(ops.chain.theta, v))
    assert y @ pa_bad @ y == pytest.approx(0.1, rel=1e-10)


def test_chain_rejects_bad_sizes() -> None:
    """N ≥ 2 is required and the message names the argument."""
    with pytest.raises(ParameterError, match="n_agents"):
        Chain(1)
    with pytest.raises(ParameterError, match="too large"):
        Chain(10**9)
