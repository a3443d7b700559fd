r"""Frequency responses and H∞ norms of the closed-loop channels (``analysis.gains``).

References: the resolvent C(jωI − A)⁻¹B evaluated densely from matrices built here from
the discretisation formulas of DESIGN.md §3 (not from the package), python-control's
slycot H∞ norm, the continuum transfer function of §2 (second-order convergence), and the
chain's exact DC profile (derived below).
"""

from __future__ import annotations

import control
import numpy as np
import pytest
from _refusal import refused
from scipy.optimize import minimize_scalar

from continuum_ctrl import FormationNetwork, Scenario
from continuum_ctrl.analysis.gains import CHANNELS, frequency_response, hinf_norm
from continuum_ctrl.analysis.robin import robin_transfer
from continuum_ctrl.errors import ParameterError

D_PAPER = np.array([[0.015, 0.0], [0.0, 0.015]])
K_PAPER = np.array([[5.0, 0.0], [0.0, 8.0]])
D_FULL = np.array([[0.02, 0.005], [0.005, 0.01]])
K_FULL = np.array([[2.0, 0.5], [-0.3, 1.0]])
K_ROTATING = np.array([[1.0, 4.0], [-4.0, 1.0]])  # complex slow modes, peak at ω ≈ 0.1


def _dense_chain(n: int, d: np.ndarray, k: np.ndarray, channel: str) -> tuple[np.ndarray, ...]:
    r"""(A, B, C) of the closed loop, written out from DESIGN.md §3 (axis-major states).

    L = tridiag(1, −2, 1)/h² with last row (…, 2, −2)/h² (ghost node), B = D ⊗ (2/h)e_N,
    U = −K y_N, so A = D ⊗ L − (2/h)(DK) ⊗ e_N e_Nᵀ; C picks y_N or is I ⊗ W^{1/2},
    W = h·diag(1, …, 1, ½).
    """
    h = 1.0 / n
    lap = np.diag(-2.0 * np.ones(n)) + np.diag(np.ones(n - 1), 1) + np.diag(np.ones(n - 1), -1)
    lap[-1, -2] = 2.0
    lap /= h**2
    e_n = np.zeros((n, 1))
    e_n[-1] = 1.0
    b = np.kron(d, 2.0 / h * e_n)
    a = np.kron(d, lap) - np.kron(d @ k, 2.0 / h * (e_n @ e_n.T))
    if channel == "w->leader_error":
        c = np.kron(np.eye(2), e_n.T)
    else:
        w = h * np.ones(n)
        w[-1] = h / 2
        c = np.kron(np.eye(2), np.diag(np.sqrt(w)))
    return a, b, c


def _dense_response(a: np.ndarray, b: np.ndarray, c: np.ndarray, omega: float) -> np.ndarray:
    return c @ np.linalg.solve(1j * omega * np.eye(a.shape[0]) - a, b)


def _order(errors: list[float]) -> np.ndarray:
    e = np.asarray(errors)
    return np.log2(e[:-1] / e[1:])


@pytest.mark.parametrize("n", [3, 8])
@pytest.mark.parametrize(("d", "k"), [(D_PAPER, K_PAPER), (D_FULL, K_FULL), (D_FULL, K_ROTATING)])
@pytest.mark.parametrize("channel", CHANNELS)
def test_hinf_matches_python_control(n: int, d: np.ndarray, k: np.ndarray, channel: str) -> None:
    """hinf_norm = control.norm(sys, 'inf') (slycot ab13dd) on the dense closed loop.

    Reference: python-control's H∞ norm through slycot (skipped without slycot: the
    non-slycot path of python-control 0.10.2 fails on non-square systems). ab13dd's
    default tol 1e-6 is loose enough to differ by ~1e-6 at a resonant peak, so tol=1e-12.
    """
    pytest.importorskip("slycot")
    outputs = ("leader_error",) if channel == "w->leader_error" else ("z",)
    sys = Scenario(network=FormationNetwork(d, k), n_agents=n).closed_loop(outputs=outputs)
    assert sys.input_labels == ["w[0]", "w[1]"]
    ref = control.norm(sys, "inf", tol=1e-12)
    g = hinf_norm(FormationNetwork(d, k), n, channel=channel)
    assert g.status == "finite"
    assert g.hinf == pytest.approx(ref, rel=1e-9)


@pytest.mark.parametrize("channel", CHANNELS)
@pytest.mark.parametrize(("d", "k"), [(D_PAPER, K_PAPER), (D_FULL, K_FULL)])
def test_frequency_response_is_the_resolvent(d: np.ndarray, k: np.ndarray, channel: str) -> None:
    """FRD of shape (outputs, 2, len(ω)), inputs w[0], w[1], data = C(jωI − A)⁻¹B.

    Reference: the dense resolvent of the matrices written out in ``_dense_chain`` (DESIGN.md
    §3), one linear solve per frequency; ω = 0 included.
    """
    n = 9
    omega = np.array([0.0, 1e-3, 0.05, 0.7, 12.0, 3e3])
    frd = frequency_response(FormationNetwork(d, k), n, omega, channel=channel)
    assert isinstance(frd, control.FrequencyResponseData)
    p = 2 if channel == "w->leader_error" else 2 * n
    data = np.asarray(frd.frdata)
    assert data.shape == (p, 2, omega.size)
    assert frd.input_labels == ["w[0]", "w[1]"]
    if channel == "w->leader_error":
        assert frd.output_labels == ["leader_error[0]", "leader_error[1]"]
    else:
        assert frd.output_labels == [f"z[{i}]" for i in range(2 * n)]
    np.testing.assert_array_equal(frd.omega, omega)
    a, b, c = _dense_chain(n, d, k, channel)
    for i, om in enumerate(omega):
        ref = _dense_response(a, b, c, float(om))
        np.testing.assert_allclose(data[:, :, i], ref, rtol=1e-10, atol=1e-13 * np.abs(ref).max())


def test_frequency_response_reduced_keeps_singular_values() -> None:
    """reduce=True returns the 2 × 2 R of H = QR: same singular values as the full 2N × 2 H.

    Reference: QᵀQ = I, so σ(R) = σ(H); the full H from the dense resolvent. 2N > 64
    reduces by default.
    """
    net = FormationNetwork(D_FULL, K_FULL)
    omega = np.array([0.0, 0.03, 1.0])
    red = frequency_response(net, 40, omega, channel="w->formation_error")  # 2N = 80 > 64
    assert np.asarray(red.frdata).shape == (2, 2, 3)
    a, b, c = _dense_chain(40, D_FULL, K_FULL, "w->formation_error")
    for i, om in enumerate(omega):
        sv_red = np.linalg.svd(np.asarray(red.frdata)[:, :, i], compute_uv=False)
        sv_full = np.linalg.svd(_dense_response(a, b, c, float(om)), compute_uv=False)
        np.testing.assert_allclose(sv_red, sv_full, rtol=1e-10)
    full = frequency_response(net, 40, omega, channel="w->formation_error", reduce=False)
    assert np.asarray(full.frdata).shape == (80, 2, 3)


def test_chain_response_converges_to_robin_transfer() -> None:
    r"""|H_jj(jω)| of the chain → |G(jω)| = |sinh q/(q cosh q + k sinh q)| at order h².

    Reference: DESIGN.md §2 (one axis, diagonal D, K: H is diagonal) and the second-order
    scheme of §3; observed order log2(e_N/e_2N) over N = 20, 40, 80 must be 2 ± 0.15, and
    H is exactly diagonal. (ω = 0 is exact for every N: the linear DC profile.)
    """
    d, k = (0.015, 0.03), (5.0, 0.5)
    net = FormationNetwork(d, k)
    omega = np.array([0.01, 0.1, 0.5])
    errors = []
    for n in (20, 40, 80):
        data = np.asarray(frequency_response(net, n, omega).frdata)
        np.testing.assert_array_equal(data[0, 1], 0.0)
        np.testing.assert_array_equal(data[1, 0], 0.0)
        err = [
            np.abs(np.abs(data[j, j]) - np.abs(robin_transfer(1j * omega, d[j], k[j])))
            for j in range(2)
        ]
        errors.append(np.concatenate(err))
    np.testing.assert_allclose(_order(errors), 2.0, atol=0.15)
    assert errors[-1].max() < 1e-4


@pytest.mark.parametrize("n", [2, 10, 37])
def test_leader_gain_is_exact_dc_gain(n: int) -> None:
    r"""Leader channel: ‖H‖∞ = 1/(1 + k_min) for diagonal K, exactly for every N, at ω = 0.

    Reference: DESIGN.md §2 (|G| decreasing, ‖G‖∞ = G(0) = 1/(1+k)). On the chain the DC
    profile y_i = θ_i w̄/(1+k) is exact: interior second differences of a line vanish and the
    ghost node row gives D(2y_{N−1} − 2y_N)/h² + (2/h)D(w̄ − k y_N) = 0 for a line of slope
    w̄/(1+k). The largest axis gain is the one with the smallest k.
    """
    g = hinf_norm(FormationNetwork(D_PAPER, K_PAPER), n)
    assert g.hinf == pytest.approx(1.0 / 6.0, rel=1e-12)
    assert g.peak_frequency == 0.0
    assert g.analytic == pytest.approx(1.0 / 6.0, rel=1e-15)
    assert g.n_evaluations > 50


def test_formation_gain_converges_second_order() -> None:
    r"""Formation channel: ‖H‖∞ = √(1/3 + h²/6)/(1 + k_min) → 1/(√3(1 + k_min)), order 2.

    Reference: the exact DC profile θ_i w̄/(1+k) (previous test) has discrete L2 norm
    Σ W_i θ_i² = 1/3 + h²/6 (trapezoid rule, Euler–Maclaurin) times (w̄/(1+k))²; the peak
    is at ω = 0 (§2). The observed order over N = 10, 20, 40 is 2 ± 0.05.
    """
    net = FormationNetwork(D_PAPER, K_PAPER)
    limit = 1.0 / (np.sqrt(3.0) * 6.0)
    errors = []
    for n in (10, 20, 40):
        g = hinf_norm(net, n, channel="w->formation_error")
        h = 1.0 / n
        assert g.hinf == pytest.approx(np.sqrt(1 / 3 + h**2 / 6) / 6.0, rel=1e-12)
        assert g.analytic == pytest.approx(limit, rel=1e-15)
        errors.append(abs(g.hinf - limit))
    np.testing.assert_allclose(_order(errors), 2.0, atol=0.05)


@pytest.mark.parametrize("channel", CHANNELS)
@pytest.mark.parametrize("k", [K_FULL, K_ROTATING], ids=["K_full", "K_rotating"])
def test_sweep_finds_the_peak(k: np.ndarray, channel: str) -> None:
    """Non-diagonal D, non-symmetric K: the sweep's H∞ = brute-force dense maximum.

    Reference: σ_max(C(jωI − A)⁻¹B) from the dense matrices of ``_dense_chain`` on 4001
    points of [0, 2] (covering the slow modes) plus 200 log-spaced points to 10⁴, refined by
    bounded scalar search around the best sample. Every sample is a lower bound of H∞, so
    the package value must not be below it; both must agree to 1e-8. For K_rotating the
    peak is at ω > 0 (a resonance), which a DC-only evaluation would miss.
    """
    n = 10
    a, b, c = _dense_chain(n, D_FULL, k, channel)

    def sigma(om: float) -> float:
        return float(np.linalg.svd(_dense_response(a, b, c, om), compute_uv=False)[0])

    grid = np.concatenate([np.linspace(0.0, 2.0, 4001), np.geomspace(2.0, 1e4, 200)])
    vals = np.array([sigma(float(w)) for w in grid])
    i = int(np.argmax(vals))
    brute, brute_w = float(vals[i]), float(grid[i])
    if 0 < i < grid.size - 1:
        res = minimize_scalar(
            lambda w: -sigma(float(w)),
            bounds=(grid[i - 1], grid[i + 1]),
            method="bounded",
            options={"xatol": 1e-12},
        )
        if -res.fun > brute:
            brute, brute_w = float(-res.fun), float(res.x)
    g = hinf_norm(FormationNetwork(D_FULL, k), n, channel=channel)
    assert g.analytic is None
    assert g.hinf >= brute * (1 - 1e-10)
    assert g.hinf == pytest.approx(brute, rel=1e-8)
    assert g.peak_frequency == pytest.approx(brute_w, abs=1e-3 * max(brute_w, 1.0))
    assert sigma(float(g.peak_frequency)) == pytest.approx(g.hinf, rel=1e-10)
    if k is K_ROTATING:
        assert brute_w > 0.05


@pytest.mark.parametrize("channel", CHANNELS)
def test_unstable_loop_is_unbounded(channel: str) -> None:
    """K = diag(−2, 5): the loop is unstable (k < −1, DESIGN.md §2), so H∞ is unbounded.

    Reference: §2 (unstable root for k < −1); the L2 gain of an unstable loop is infinite,
    which JSON writes as null with status "unbounded".
    """
    g = hinf_norm(FormationNetwork(D_PAPER, [-2.0, 5.0]), 10, channel=channel)
    assert g.status == "unbounded"
    assert g.hinf == np.inf
    assert g.peak_frequency is None
    assert g.to_dict()["hinf"] is None


def test_gain_arguments_refused() -> None:
    """Unknown channel and negative/non-finite ω are refused naming the argument (STYLE §6)."""
    net = FormationNetwork(D_PAPER, K_PAPER)
    with refused(ParameterError, "`channel`", "'w->y'"):
        hinf_norm(net, 5, channel="w->y")
    with refused(ParameterError, "`omega`"):
        frequency_response(net, 5, [-1.0, 1.0])
    with refused(ParameterError, "`omega`"):
        frequency_response(net, 5, [np.inf])
