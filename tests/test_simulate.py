r"""Time simulation of the chain against analytic and independent references.

References used below (each test's docstring says which and derives it):

* the chain's exact steady state y = θ (I + K)⁻¹ w̄ (straight lines are exact for the chain);
* spectral bounds: for D = dI and symmetric K the closed loop A is self-adjoint and negative
  definite in the W-inner product (W the trapezoid weights), so ‖e^{At}v‖_W ≤ e^{−λ₁t}‖v‖_W
  and the slowest mode dominates late times;
* python-control's ``forced_response`` (exact for first-order-hold inputs) and a modal
  solution with ``scipy.integrate.quad`` for the convolution;
* the dispersion relation of the chain (``tests/_chain_reference.py``) for a modal reference
  at N = 100 000;
* the Radau IIA(5) stability function and a hand-written Crank–Nicolson step.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.integrate as si
import scipy.linalg as la
from _chain_reference import chain_phis, radau_stability_function
from numpy.typing import ArrayLike
from scipy.optimize import minimize_scalar

from continuum_ctrl import (
    ConstantDisturbance,
    FormationNetwork,
    FormationWarning,
    NoDisturbance,
    PaperDisturbance,
    ParameterError,
    Scenario,
    SimulationError,
    SineDisturbance,
    StepDisturbance,
    gaussian_positions,
    simulate,
)
from continuum_ctrl.discretize import Chain, ChainOperators
from continuum_ctrl.integrators import RadauIntegrator
from continuum_ctrl.integrators.radau import TRANSIENT_BOUNDS
from continuum_ctrl.scenario import PAPER_FORMATION

D_FULL = np.array([[0.02, 0.005], [0.005, 0.01]])
K_FULL = np.array([[2.0, 0.5], [-0.3, 1.0]])
EPS = np.finfo(float).eps


def _w_norm(ops: ChainOperators, y: np.ndarray) -> np.ndarray:
    """Trapezoid L2 norm (Σ_i W_i |y_i|²)^{1/2} of axis-major state(s) y (..., 2N)."""
    w = np.tile(ops.chain.weights, 2)
    return np.sqrt(np.sum(w * np.asarray(y) ** 2, axis=-1))


def _symmetric_modes(
    ops: ChainOperators, gain: ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(λ, Q, W^{1/2}) with W^{1/2} A W^{−1/2} = Q diag(λ) Qᵀ (requires D = dI, K symmetric)."""
    a = ops.closed_loop_A(gain).toarray()
    wh = np.sqrt(np.tile(ops.chain.weights, 2))
    s = wh[:, None] * a / wh[None, :]
    assert np.abs(s - s.T).max() <= 16 * EPS * np.abs(s).max()  # W-self-adjoint
    lam, q = np.linalg.eigh(0.5 * (s + s.T))
    return lam, q, wh


# ---------------------------------------------------------------------------------------
# (a) steady state under a constant disturbance
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["exact", "radau"])
@pytest.mark.parametrize("n", [10, 40])
def test_steady_state_constant_disturbance(n: int, method: str) -> None:
    r"""For constant w̄ the swarm settles at x_i = x̄(θ_i) + θ_i (I + K)⁻¹ w̄ (non-diagonal K, D).

    Reference: the chain's exact steady state (test_plant.test_dc_gain…): y = θ c solves
    A y + B(−K y_N + w̄) = 0 iff (I + K)c = w̄. The transient y − y_ss = V e^{Λt} V⁻¹(y₀ − y_ss)
    is bounded by κ(V) e^{−λ₁t}‖y₀ − y_ss‖ (λ₁ = −max Re λ, κ the eigenvector condition
    number, both from numpy's eig of the closed loop). We stop at t = 25/λ₁ (≈ 740 s
    here), so the expected residual is κ e^{−25} ≈ 1e-11·κ relative, plus the method's own
    error (rounding for "exact"; rtol = 1e-10 for "radau").
    """
    net = FormationNetwork(D_FULL, K_FULL, PAPER_FORMATION)
    ops = ChainOperators(n, D_FULL)
    ev, vecs = np.linalg.eig(ops.closed_loop_A(K_FULL).toarray())
    lam1 = -float(ev.real.max())
    kappa = float(np.linalg.cond(vecs))
    t_final = 25.0 / lam1
    wbar = np.array([0.7, -0.4])
    x0 = gaussian_positions(n, seed=1)
    res = simulate(
        net,
        n,
        np.linspace(0.0, t_final, 11),
        x0=x0,
        disturbance=ConstantDisturbance(wbar),
        method=method,
        rtol=1e-10,
    )
    c = np.linalg.solve(np.eye(2) + K_FULL, wbar)
    y_ss = np.outer(res.theta, c)
    start = np.linalg.norm(res.errors[0] - y_ss)
    resid = np.linalg.norm(res.errors[-1] - y_ss)
    method_tol = 1e-12 if method == "exact" else 1e-10
    assert resid <= (kappa * np.exp(-lam1 * t_final) + method_tol) * start
    target = net.formation.position(res.theta)
    np.testing.assert_allclose(res.positions[-1], target + y_ss, rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.leader_error[-1], c, rtol=0, atol=1e-9)
    l2 = np.sqrt(np.dot(Chain(n).weights, res.theta**2)) * np.linalg.norm(c)
    assert res.formation_error[-1] == pytest.approx(l2, rel=1e-8)


# ---------------------------------------------------------------------------------------
# (b) decay rate with K = 0, w = 0
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("n", [10, 40])
def test_decay_rate_without_leader_gain(n: int) -> None:
    r"""K = 0, w = 0: ‖y(t)‖_W decays at the chain's slowest rate, → dπ²/4 as N → ∞.

    Reference: with D = dI and K = 0 the chain is W-self-adjoint, its modes are
    W-orthogonal, so ‖y(t)‖² = Σ a_n² e^{2λ_n t} and the log-slope differs from λ₁ by at most
    Δ (‖y₀‖/a₁)² e^{−2Δt} (Δ = λ₁ − λ₂ the gap; evaluated below, < 1e-10 for t ≥ 60 s).
    The fit of log ‖y‖ over t ∈ [60, 120] must match the chain's own λ₁ (numpy eigvals)
    to 1e-9, and the closed form λ₁ = −4dN² sin²(π/(4N)) = −(dπ²/4)(1 − π²h²/48 + O(h⁴)):
    the offset from the continuum rate dπ²/4 is the O(h²) discretisation error π²h²/48
    (within the next term's relative size x²/5, x = π/(4N)).
    """
    d = 0.015
    net = FormationNetwork([d, d], [0.0, 0.0], PAPER_FORMATION)
    t = np.linspace(0.0, 120.0, 121)
    res = simulate(net, n, t, x0=gaussian_positions(n, seed=0), method="exact")
    ops = ChainOperators(n, [d, d])
    lam, q, wh = _symmetric_modes(ops, [0.0, 0.0])
    coeff = q.T @ (wh * ops.join(res.errors[0]))
    lam1 = float(np.linalg.eigvals(ops.A.toarray()).real.max())
    assert lam1 == pytest.approx(lam[-1], rel=1e-12)
    # both axes share λ₁ (two modes); the gap to the next distinct eigenvalue
    a1 = np.sqrt(coeff[-1] ** 2 + coeff[-2] ** 2)
    gap = float(lam[-1] - lam[-3])
    contamination = gap * (np.linalg.norm(coeff) / a1) ** 2 * np.exp(-2 * gap * 60.0)
    assert contamination < 1e-10 * abs(lam1)
    late = t >= 60.0
    slope = np.polyfit(t[late], np.log(res.formation_error[late]), 1)[0]
    assert slope == pytest.approx(lam1, rel=1e-9)
    closed = -4 * d * n**2 * np.sin(np.pi / (4 * n)) ** 2
    assert slope == pytest.approx(closed, rel=1e-9)
    cont = -d * np.pi**2 / 4
    x = np.pi / (4 * n)
    assert (slope - cont) / abs(cont) == pytest.approx(x**2 / 3, rel=x**2 / 5)


# ---------------------------------------------------------------------------------------
# (c) the paper's scenario
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("n", [10, 50])
def test_paper_scenario_error_at_t40(n: int) -> None:
    r"""Paper scenario: ‖y(40)‖_W ≪ ‖y(0)‖_W, bracketed by the slowest mode and the 1/(2t+1) tail.

    Reference: D = 0.015 I and K = diag(5, 8) make A_cl W-self-adjoint (P A_cl = I⊗WL −
    K⊗e_Ne_Nᵀ with P ∝ I⊗W), eigenvalues ≤ −λ₁ < 0. Let S w = θ(I + K)⁻¹w (the exact steady
    state for frozen w, A S w + B w = 0) and e = y − S w(t). Then ė = A e − S ẇ, so

        e(t) = e^{At}(y₀ − S w(0)) − ∫₀ᵗ e^{A(t−s)} S ẇ(s) ds.

    With ‖e^{At}v‖_W ∈ [e^{−λ₁t}|a₁|, e^{−λ₁t}‖v‖_W] (a₁ the W-projection of v on the slowest
    mode) and I = ∫₀ᵗ e^{−λ₁(t−s)}‖S ẇ(s)‖_W ds (scipy quad; ẇ = (−½e^{−s/2}, −2/(2s+1)²)):

        e^{−λ₁t}|a₁| − ‖S w(t)‖ − I ≤ ‖y(t)‖_W ≤ e^{−λ₁t}‖v‖_W + ‖S w(t)‖ + I.

    At t = 40 the tail term ‖S w(40)‖ = ‖θ‖_W |(I + K)⁻¹ w(40)| ≈ 8e-4 (w₂ = 1/81 through
    1/(1 + 8)); the slowest mode e^{−40λ₁} ≈ e^{−4.2} dominates, so the ratio to the initial
    error is about 1e-2 (upper bound < 0.02).
    """
    sc = Scenario(n_agents=n)
    res = sc.simulate()
    net = sc.network
    ops = ChainOperators(n, net.diffusion)
    lam, q, wh = _symmetric_modes(ops, net.gain)
    lam1 = -float(lam[-1])
    inv = np.linalg.inv(np.eye(2) + net.gain)
    th_norm = float(np.sqrt(np.dot(ops.chain.weights, ops.chain.theta**2)))

    def s_norm(wv: np.ndarray) -> float:
        return th_norm * float(np.linalg.norm(inv @ wv))

    def wdot(s: float) -> np.ndarray:
        return np.array([-0.5 * np.exp(-0.5 * s), -2.0 / (2.0 * s + 1.0) ** 2])

    t = 40.0
    assert res.time[-1] == t
    y0 = ops.join(res.errors[0])
    v = y0 - ops.join(np.outer(ops.chain.theta, inv @ sc.disturbance(0.0)))
    a1 = abs(float(q[:, -1] @ (wh * v)))
    integral = si.quad(
        lambda s: np.exp(-lam1 * (t - s)) * s_norm(wdot(s)), 0.0, t, epsabs=1e-13, limit=200
    )[0]
    tail = s_norm(sc.disturbance(t))
    upper = np.exp(-lam1 * t) * float(_w_norm(ops, v)) + tail + integral
    lower = np.exp(-lam1 * t) * a1 - tail - integral
    err40 = res.formation_error[-1]
    assert res.formation_error[0] == pytest.approx(float(_w_norm(ops, y0)), rel=1e-14)
    assert lower <= err40 <= upper
    assert upper / res.formation_error[0] < 0.02
    assert tail == pytest.approx(np.sqrt(1 / 3 + 1 / (6 * n**2)) / 81 / 9, rel=1e-6)


# ---------------------------------------------------------------------------------------
# (d) the exact method against independent references
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("n", [10, 50])
def test_exact_method_matches_forced_response(n: int) -> None:
    r"""method="exact" = control.forced_response on the dense closed loop, for sampled w.

    Reference: python-control's forced_response integrates ẏ = A y + B u exactly for u
    linearly interpolated between samples (first-order hold, matrix exponential of the
    augmented system). Passing the same samples to simulate() makes w piecewise linear,
    which the exact method integrates exactly as well (degree-5 interpolant of a line is
    the line), so the two agree to rounding: tolerance 1e-10 relative over 2000 steps.
    The outputs agree too: leader_error rows and formation_error = |z|.
    """
    sc = Scenario(n_agents=n)
    time = np.linspace(0.0, 40.0, 2001)
    samples = sc.disturbance(time)
    res = sc.simulate(time=time, disturbance=samples, method="exact")
    sys = sc.closed_loop()  # control.interconnect, outputs leader_error and z
    ops = ChainOperators(n, sc.network.diffusion)
    y0 = ops.join(res.errors[0])
    resp = control.forced_response(sys, time, samples.T, X0=y0, return_states=True)
    states = ops.split(np.asarray(resp.states).T)
    scale = np.abs(states).max()
    np.testing.assert_allclose(res.errors, states, rtol=0, atol=1e-10 * scale)
    out = np.asarray(resp.outputs)
    np.testing.assert_allclose(res.leader_error, out[:2].T, rtol=0, atol=1e-10 * scale)
    z_norm = np.sqrt(np.sum(out[2:] ** 2, axis=0))
    np.testing.assert_allclose(res.formation_error, z_norm, rtol=0, atol=1e-10 * scale)


def _convolution_integrand(s: float, lam: float, t: float, sc: Scenario, axis: int) -> float:
    """e^{λ(t−s)} w_axis(s): one mode's share of the forced response at time t."""
    return float(np.exp(lam * (t - s)) * sc.disturbance(s)[axis])


def test_exact_method_matches_modal_quadrature() -> None:
    r"""method="exact" with the paper's smooth w vs. a modal solution with scipy quad (per axis).

    Reference: with diagonal D, K each axis is ẏ = A y + b w_j, A = d(L − (2k/h)e_Ne_Nᵀ),
    W^{1/2}AW^{−1/2} = Q Λ Qᵀ symmetric (eigh), so
    y(t) = W^{−1/2} Q [e^{Λt} Qᵀ W^{1/2} y₀ + ∫₀ᵗ e^{Λ(t−s)} Qᵀ W^{1/2} b w_j(s) ds], each
    scalar convolution by quad (abs. tol. 1e-15). The operators are built here from the
    formulas of DESIGN.md §3, not from the package.

    Expected difference: the exact method replaces w on each output interval (Δ = 0.1) by
    its degree-5 interpolant at Chebyshev nodes, error ≤ 2(Δ/4)⁶/6!·max|w⁽⁶⁾|, with
    |w₁⁽⁶⁾| ≤ 1/64 and |w₂⁽⁶⁾| ≤ 6!·2⁶ = 46080 (both largest at t = 0). A is Metzler and
    b ≥ 0, so e^{As}b ≥ 0 and the response to an input error δ is at most
    sup|δ|·(−A⁻¹b)_i = sup|δ|·θ_i/(1 + k) (the exact steady state). So the state error is
    ≤ 2(Δ/4)⁶/720·max|w⁽⁶⁾|/(1 + k) (≈ 3.5e-9 on axis 2, 2e-15 on axis 1), plus 1e-11 for
    quadrature and rounding.
    """
    n = 10
    sc = Scenario(n_agents=n)
    res = sc.simulate(method="exact")
    d = 0.015
    h = 1.0 / n
    lap = np.diag(-2.0 * np.ones(n)) + np.diag(np.ones(n - 1), 1) + np.diag(np.ones(n - 1), -1)
    lap[-1, -2] = 2.0
    lap /= h**2
    e_n = np.zeros(n)
    e_n[-1] = 1.0
    weights = np.full(n, h)
    weights[-1] = h / 2
    wh = np.sqrt(weights)
    delta = 0.1
    max_w6 = {0: 0.5**6, 1: 720.0 * 2.0**6}
    for axis, k in ((0, 5.0), (1, 8.0)):
        a = d * (lap - (2 * k / h) * np.outer(e_n, e_n))
        b = d * (2 / h) * e_n
        sym = wh[:, None] * a / wh[None, :]
        assert np.abs(sym - sym.T).max() <= 16 * EPS * np.abs(sym).max()
        lam, q = np.linalg.eigh(0.5 * (sym + sym.T))
        alpha = q.T @ (wh * res.errors[0, :, axis])
        beta = q.T @ (wh * b)
        bound = 2 * (delta / 4) ** 6 / 720 * max_w6[axis] / (1 + k) + 1e-11
        for t_out in (0.5, 2.0, 10.0, 40.0):
            conv = np.array(
                [
                    si.quad(
                        _convolution_integrand,
                        0.0,
                        t_out,
                        args=(lv, t_out, sc, axis),
                        epsabs=1e-15,
                        epsrel=1e-13,
                        limit=500,
                    )[0]
                    for lv in lam
                ]
            )
            ref = q @ (np.exp(lam * t_out) * alpha + beta * conv) / wh
            j = int(np.argmin(np.abs(res.time - t_out)))
            assert res.time[j] == pytest.approx(t_out, abs=1e-12)
            assert np.abs(res.errors[j, :, axis] - ref).max() <= bound


# ---------------------------------------------------------------------------------------
# (e), (f) radau against exact
# ---------------------------------------------------------------------------------------


def test_radau_matches_exact_at_n200() -> None:
    r"""Paper scenario at N = 200: radau vs exact ≤ 1e-6 relative (max |Δx| / max |x|).

    Reference: the exact method (validated above against forced_response and a modal
    quadrature) on the same scenario; radau runs at its default rtol = 1e-7, and 1e-6 is
    the accuracy target of DESIGN.md for large-N runs.
    """
    sc = Scenario(n_agents=200)
    exact = sc.simulate(method="exact")
    radau = sc.simulate(method="radau")
    rel = np.abs(radau.positions - exact.positions).max() / np.abs(exact.positions).max()
    assert rel <= 1e-6
    assert radau.stats.method == "radau" and exact.stats.method == "exact"


@pytest.mark.parametrize("step_time", [3.05, 3.0])
@pytest.mark.parametrize("method", ["exact", "radau"])
def test_step_disturbance_breakpoint(method: str, step_time: float) -> None:
    r"""A step w = w̄·1(t ≥ t_s), between or on output times: both methods match expm.

    Reference (independent, scipy.linalg.expm on the hand-built closed loop): before the
    step y(t) = e^{At}y₀; after it y(t) = y_ss + e^{A(t−t_s)}(y(t_s) − y_ss) with the exact
    steady state y_ss = θ(I + K)⁻¹w̄. Non-diagonal D and K. Tolerance: 1e-11 relative for
    "exact" (rounding), 1e-6 for "radau" (rtol = 1e-7 target; an integrator that stepped
    across the jump would be off by O(step) ≈ 1e-2).
    """
    n = 20
    net = FormationNetwork(D_FULL, K_FULL, PAPER_FORMATION)
    wbar = np.array([1.0, -0.5])
    time = np.linspace(0.0, 10.0, 101)
    x0 = gaussian_positions(n, seed=4)
    res = simulate(
        net, n, time, x0=x0, disturbance=StepDisturbance(wbar, step_time), method=method
    )
    ops = ChainOperators(n, D_FULL)
    a = ops.A.toarray() - ops.B @ K_FULL @ ops.C_leader.toarray()
    y0 = ops.join(res.errors[0])
    y_ss = ops.join(np.outer(ops.chain.theta, np.linalg.solve(np.eye(2) + K_FULL, wbar)))
    y_step = la.expm(a * step_time) @ y0
    ref = np.empty((time.size, 2 * n))
    for j, t in enumerate(time):
        if t < step_time:
            ref[j] = la.expm(a * t) @ y0
        else:
            ref[j] = y_ss + la.expm(a * (t - step_time)) @ (y_step - y_ss)
    scale = np.abs(ref).max()
    tol = 1e-11 if method == "exact" else 1e-6
    np.testing.assert_allclose(ops.join(res.errors), ref, rtol=0, atol=tol * scale)


# ---------------------------------------------------------------------------------------
# (g) rough data, N = 100 000: damping, no ringing, energy; Crank–Nicolson contrast
# ---------------------------------------------------------------------------------------


def test_rough_initial_data_large_chain() -> None:
    r"""x₀ ~ N(0, 1) at N = 100 000 with radau: no ringing, and the energy never increases.

    Reference: a modal solution built from the dispersion relation (independent of the
    package). Paper network, w = 0, D = dI, K = diag(k₁, k₂) ≥ 0: per axis the modes are
    v_n = sin(iφ_n)/‖·‖_W, λ_n = −(4d/h²)sin²(φ_n/2) (φ_n by brentq), W-orthonormal, and
    y(t) = Σ_n a_n e^{λ_n t} v_n with a_n = ⟨v_n, y₀⟩_W. We keep M = 40 modes per axis; the
    rest is ≤ e^{λ_{M+1}t}‖y₀‖_W with λ_{M+1} ≤ −(4d/h²)sin²(Mπ/(2N)) (root n+1 lies above
    nπ/N), i.e. below e^{−230} at t ≥ 1 — the reference is exact to rounding.

    Second differences (interior agents, y₀ = 0 at the anchor): Δ²y_i = h²(Ly)_i =
    (h²/d)(Ay)_i, so by modal damping

        max_i |Δ²y_i(t)| ≤ (h²/d) Σ_n |λ_n| e^{λ_n t} |a_n| ‖v_n‖_∞  (+ the negligible tail);

    each term is the continuum's h²μ²|a| e^{−dμ²t} and is ≤ h²|a_n|‖v_n‖_∞/(d e t)
    (max of x e^{−xt} is 1/(et)), |a_n| ≤ ‖y₀‖_W. Radau's solution must obey the bound at
    t = 1, …, 10, and its rough content must be negligible: the second differences of
    y_radau − y_ref stay below 1e-4 of the bound (ringing would leave O(1) values; the
    measured level is ~2e-6, set by rtol = 1e-7).

    Energy: V = yᵀ(D⁻¹⊗W)y has V̇ = −2Σ|Δy|²/h − 2y_NᵀKy_N ≤ 0 (test_discretize); with
    D = dI the W-spectral bound gives V(t+τ) ≤ e^{−2λ₁τ}V(t). Radau IIA is algebraically
    stable, so the discrete energy also decreases, up to the integration tolerance
    (1e-9 relative slack).
    """
    n = 100_000
    sc = Scenario(n_agents=n, disturbance=NoDisturbance(), t_final=10.0, samples=11)
    res = sc.simulate(method="radau")
    d = 0.015
    h = 1.0 / n
    gains = (5.0, 8.0)
    m_modes = 40
    idx = np.arange(1, n + 1)
    weights = np.full(n, h)
    weights[-1] = h / 2
    y = res.errors
    times = res.time
    y_ref = np.zeros_like(y)
    bound = np.zeros((times.size, 2))
    lam1 = []
    for axis, k in enumerate(gains):
        phis = chain_phis(n, k, count=m_modes)
        assert phis.size == m_modes
        y0 = y[0, :, axis]
        for phi in phis:
            v = np.sin(idx * phi)
            v /= np.sqrt(np.dot(weights, v * v))
            lam = -4 * d / h**2 * np.sin(phi / 2) ** 2
            a = np.dot(weights, v * y0)
            y_ref[:, :, axis] += np.exp(lam * times)[:, None] * a * v[None, :]
            bound[:, axis] += h**2 / d * abs(lam) * np.exp(lam * times) * abs(a) * np.abs(v).max()
        lam1.append(-4 * d / h**2 * np.sin(phis[0] / 2) ** 2)
        lam_tail = -4 * d / h**2 * np.sin(m_modes * np.pi / (2 * n)) ** 2
        y0_norm = np.sqrt(np.dot(weights, y0**2))
        tail = h**1.5 / d * abs(lam_tail) * np.exp(lam_tail * times[1:]) * y0_norm
        assert np.all(tail < 1e-90)
        bound[1:, axis] += tail

    later = slice(1, None)  # t = 1, …, 10
    # radau follows the modal solution (global error ≤ rtol·max|y₀|, rtol = 1e-7)
    assert np.abs(y[later] - y_ref[later]).max() <= 1e-7 * np.abs(y[0]).max()

    def second_difference(z: np.ndarray) -> np.ndarray:
        pad = np.concatenate([np.zeros((z.shape[0], 1, 2)), z], axis=1)  # anchor error 0
        return np.abs(pad[:, 2:] - 2 * pad[:, 1:-1] + pad[:, :-2]).max(axis=1)

    d2 = second_difference(y)
    assert np.all(d2[later] <= bound[later])
    assert np.all(second_difference(y - y_ref)[later] <= 1e-4 * bound[later])

    energy = np.einsum("i,tia,tia->t", weights, y, y) / d
    rate = max(lam1)  # the slowest decay: the least negative λ₁ of the two axes
    ratio = energy[1:] / energy[:-1]
    assert np.all(ratio <= 1.0)
    assert np.all(ratio <= np.exp(2 * rate * np.diff(times)) * (1 + 1e-9))


def _crank_nicolson(a: np.ndarray, y0: np.ndarray, dt: float, steps: int) -> np.ndarray:
    """Reference Crank–Nicolson (trapezoidal rule) for ẏ = A y: y⁺ = (I − ½ΔtA)⁻¹(I + ½ΔtA) y."""
    eye = np.eye(a.shape[0])
    step = np.linalg.solve(eye - 0.5 * dt * a, eye + 0.5 * dt * a)
    out = [y0]
    for _ in range(steps):
        out.append(step @ out[-1])
    return np.array(out)


def test_crank_nicolson_rings_where_radau_damps() -> None:
    r"""Rough data, N = 200: Crank–Nicolson keeps the high-frequency content; radau kills it.

    Reference: both methods are rational functions of A applied to y₀ (w = 0), so they act
    mode by mode (W-orthonormal modes of the W-self-adjoint A, eigh). After ten CN steps of
    Δt = 0.1 a mode λ is multiplied by R_CN(λΔt)¹⁰, R_CN(z) = (1 + z/2)/(1 − z/2) → −1 as
    z → −∞ (A-stable, not L-stable): for the upper half of the spectrum (|λ| ≥ 1200,
    |λΔt| up to 240) |R_CN|¹⁰ ≥ 0.7 — and the sign flips every step (ringing). Radau takes
    16 transient steps of 1/16 over [0, 1]: factor R(λ/16)¹⁶ with the L-stable Radau IIA
    function, below 1e-20 there. The exact factor e^{λ} is below e^{−1200}. So the
    W-norm fraction of high-frequency content left at t = 1 lies in
    [min |R_CN|¹⁰, max |R_CN|¹⁰] for CN and below max |R(λ/16)|¹⁶ + rounding for radau.
    """
    n = 200
    sc = Scenario(n_agents=n, disturbance=NoDisturbance(), t_final=1.0, samples=2)
    res = sc.simulate(method="radau", transient_steps=16)
    ops = ChainOperators(n, sc.network.diffusion)
    a = ops.closed_loop_A(sc.network.gain).toarray()
    y0 = ops.join(res.errors[0])
    cn = _crank_nicolson(a, y0, 0.1, 10)
    lam, q, wh = _symmetric_modes(ops, sc.network.gain)
    high = lam <= np.median(lam)

    def high_part(y: np.ndarray) -> float:
        return float(np.linalg.norm((q.T @ (wh * y))[high]))

    start = high_part(y0)
    cn_left = high_part(cn[-1]) / start
    radau_left = high_part(ops.join(res.errors[-1])) / start
    r_cn = np.abs((1 + 0.05 * lam[high]) / (1 - 0.05 * lam[high])) ** 10
    r_radau = np.abs(radau_stability_function(lam[high] / 16)) ** 16
    assert r_cn.min() * (1 - 1e-12) <= cn_left <= r_cn.max() * (1 + 1e-12)
    assert cn_left >= 0.7
    assert radau_left <= r_radau.max() + 1e-13 * float(_w_norm(ops, y0)) / start
    assert radau_left <= 1e-12
    # ringing: CN's top mode changes sign every step
    top = q[:, 0]
    signs = np.sign([(top @ (wh * y)) for y in cn[:4]])
    assert signs[0] != 0 and np.all(signs[1:] == -signs[:-1])


# ---------------------------------------------------------------------------------------
# (h) the Radau transient bounds and stability function
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize(("steps", "bound"), sorted(TRANSIENT_BOUNDS.items()))
def test_radau_transient_bounds(steps: int, bound: float) -> None:
    r"""TRANSIENT_BOUNDS[M] is an upper bound of max_{z≤0}|R(z)^M − e^{Mz}|, within 10 %.

    Reference: R(z) = (1 + 2z/5 + z²/20)/(1 − 3z/5 + 3z²/20 − z³/60), evaluated on a
    log grid of 400 001 points −z ∈ [1e-6, 1e10] (the difference is O(z⁶) below and
    → 0 above: R(z) ~ −3/z, L-stable), then the maximum is refined by bounded scalar
    minimisation between the neighbouring grid points.
    """
    z = -np.logspace(-6, 10, 400_001)

    def gap(zz: np.ndarray) -> np.ndarray:
        return np.abs(radau_stability_function(zz) ** steps - np.exp(steps * zz))

    g = gap(z)
    j = int(np.argmax(g))
    lo, hi = z[min(j + 1, z.size - 1)], z[max(j - 1, 0)]
    opt = minimize_scalar(
        lambda s: -gap(np.array(s)), bounds=(lo, hi), method="bounded", options={"xatol": 1e-12}
    )
    peak = max(float(g[j]), -float(opt.fun))
    assert peak <= bound <= 1.1 * peak


@pytest.mark.parametrize("z", [-1e-2, -0.5, -3.0, -40.0, -1e6])
def test_radau_step_is_the_stability_function(z: float) -> None:
    r"""One radau step on ẏ = λy multiplies by R(λh), and R is the Radau IIA(5) function.

    Reference: for the Radau IIA order-5 tableau (Hairer & Wanner, Table IV.5.6;
    c = ((4 − √6)/10, (4 + √6)/10, 1), b = last row of A) the stability function is
    R(z) = det(I − zA + z𝟙bᵀ)/det(I − zA), computed with numpy, and must equal the closed
    form. The integrator with one transient step over [0, h] on ẏ = diag(−1, −2, −½) y with
    h = −z must return (R(z), R(2z), R(z/2)) y₀ to rounding (relative 1e-12, or 8ε|y₀|
    absolute since the step adds a stage increment of size ≈ |y₀| to y₀). (Three states: the LAPACK
    tridiagonal wrapper the integrator uses refuses n ≤ 2, unreachable from a chain.)
    """
    s6 = np.sqrt(6.0)
    tab = np.array(
        [
            [(88 - 7 * s6) / 360, (296 - 169 * s6) / 1800, (-2 + 3 * s6) / 225],
            [(296 + 169 * s6) / 1800, (88 + 7 * s6) / 360, (-2 - 3 * s6) / 225],
            [(16 - s6) / 36, (16 + s6) / 36, 1 / 9],
        ]
    )
    np.testing.assert_allclose(tab.sum(axis=1), [(4 - s6) / 10, (4 + s6) / 10, 1.0], rtol=1e-14)
    for zz in (z, 2 * z, z / 2):
        num = np.linalg.det(np.eye(3) - zz * tab + zz * np.outer(np.ones(3), tab[-1]))
        r_tab = num / np.linalg.det(np.eye(3) - zz * tab)
        assert r_tab == pytest.approx(float(radau_stability_function(np.array(zz))), rel=1e-12)

    integ = RadauIntegrator(
        np.diag([-1.0, -2.0, -0.5]), np.zeros((3, 1)), rtol=1e-8, atol=1e-8, transient_steps=1
    )
    out: dict[int, np.ndarray] = {}
    integ.integrate(
        np.ones(3),
        np.array([0.0, -z]),
        lambda ts: np.zeros((ts.size, 1)),
        record=lambda k, y: out.__setitem__(k, y.copy()),
    )
    expected = radau_stability_function(np.array([z, 2 * z, z / 2]))
    # the step forms y₀ + Z with |Z| ≈ |y₀| for stiff z: absolute rounding ~ ε|y₀|
    np.testing.assert_allclose(out[1], expected, rtol=1e-12, atol=8 * EPS)


# ---------------------------------------------------------------------------------------
# (i) anchor mismatch
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["exact", "radau"])
def test_anchor_mismatch_settles_on_the_line(method: str) -> None:
    r"""a1, a3 ≠ 0 with the anchor at the origin: FormationWarning, and x → p + θc.

    Reference: the equilibrium of x_t = Dx_θθ, x(0) = p, x_θ(1) = −Kx(1) + Kx̄(1) + x̄'(1)
    is the line x = p + θc with (I + K)c = (I + K)x̄' + K(x̄(0) − p) (derived in
    test_model.test_settled_formation_formula; c computed here with numpy), and the chain
    is exact on lines, so its equilibrium is the same line at the agents. The transient
    decays like κ e^{−λ₁t} (eigen-decomposition of the closed loop); we stop at
    t = 25/λ₁, expected residual ≤ κ e^{−25}·(initial distance) + method tolerance.
    """
    coeffs = np.array([[0.3, 1.0], [-0.2, 0.5]])
    net = FormationNetwork(D_FULL, K_FULL, coeffs)
    n = 12
    ops = ChainOperators(n, D_FULL)
    ev, vecs = np.linalg.eig(ops.closed_loop_A(K_FULL).toarray())
    lam1 = -float(ev.real.max())
    kappa = float(np.linalg.cond(vecs))
    t_final = 25.0 / lam1
    sc = Scenario(
        network=net,
        n_agents=n,
        disturbance=NoDisturbance(),
        t_final=t_final,
        samples=11,
        method=method,
    )
    with pytest.warns(FormationWarning, match="settles on the line"):
        res = sc.simulate(rtol=1e-10)
    ik = np.eye(2) + K_FULL
    p = np.zeros(2)
    c = np.linalg.solve(ik, ik @ coeffs[:, 1] + K_FULL @ (coeffs[:, 0] - p))
    line = p + np.outer(res.theta, c)
    np.testing.assert_allclose(net.settled_formation().position(res.theta), line, atol=1e-14)
    start = np.linalg.norm(res.positions[0] - line)
    resid = np.linalg.norm(res.positions[-1] - line)
    assert resid <= (kappa * np.exp(-25.0) + 1e-10) * start
    assert np.abs(res.positions[-1] - line).max() <= 1e-8
    # and not on the requested formation x̄ (the anchor pins θ = 0 at the origin)
    assert np.abs(res.positions[-1] - res.target).max() > 0.1


# -- long time spans and what float64 cannot resolve ------------------------------------------
@pytest.mark.parametrize(("method", "rtol"), [("exact", 1e-4), ("radau", 1e-4)])
def test_long_span_follows_the_quasi_static_response(method: str, rtol: float) -> None:
    """Output interval 5e11 ≫ every time constant: the error is the quasi-static line
    y(θ, t) = θ (I + K)⁻¹ w(t) (the DC gain of DESIGN §2, exact on the chain), so
    ‖y(t)‖ = sqrt(Σ wᵢθᵢ²) |(I + K)⁻¹ w(t)| up to O(|ẇ/w| / decay) ≈ 1e-12 relative.
    The paper's w₂ = 1/(2t + 1) varies on the scale 1 near t = 0: an exact step that
    interpolated w only at interior nodes of [0, 5e11] missed that (error 7e-23 instead of
    6.4e-14). Tolerance: both methods control errors relative to the largest values
    (exact: the input interpolant to rtol·max|w| = 1e-7, where |w| ≈ 1e-12 here; a degree-5
    interpolant of 1/t on the dyadic interval [a, 2a] is good to ρ⁻⁶ ≈ 3e-5 relative,
    ρ = 3 + √8), so 1e-4 relative at amplitude 1e-13 is what they promise."""
    scen = Scenario()
    t = np.array([0.0, 5e11, 1e12])
    res = scen.simulate(time=t, method=method)
    chain = scen.chain
    w = PaperDisturbance()(t)
    steady = np.linalg.solve(np.eye(2) + scen.network.gain, w[1:].T).T
    expected = np.sqrt(np.dot(chain.weights, chain.theta**2)) * np.linalg.norm(steady, axis=1)
    np.testing.assert_allclose(res.formation_error[1:], expected, rtol=rtol)


def test_exact_step_that_overflows_is_refused() -> None:
    """e^{AΔ} for Δ = 5e99 underflows to 0, but the scaling-and-squaring of the Van Loan
    block overflows: refused by name instead of a NaN trajectory."""
    w = ConstantDisturbance([1.0, 1.0])  # resolved at once: the step itself is too long
    with pytest.raises(SimulationError, match="overflows"):
        Scenario().simulate(time=[0.0, 5e99, 1e100], disturbance=w, method="exact")


def test_exact_refuses_a_transient_it_cannot_resolve_on_a_huge_span() -> None:
    """w₂ = 1/(2t + 1) varies on the scale 1 at t = 0: 64 halvings of 5e99 reach 3e80,
    so the interpolant cannot resolve it and the step is refused by name."""
    with pytest.raises(SimulationError, match="not resolved"):
        Scenario().simulate(time=[0.0, 5e99, 1e100], method="exact")


def test_unresolvable_disturbance_is_refused_by_the_exact_method(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """sin(10³ t) over [0, 10³] has 1.6·10⁵ periods, so at rtol 1e-7 it needs more than
    10⁵ intervals: with the interval budget lowered to 10⁴ (the default 10⁶ behaves the
    same, only slower) it is refused, not integrated with a wrong interpolant."""
    import continuum_ctrl.integrators.exact as exact

    monkeypatch.setattr(exact, "MAX_SUBINTERVALS", 10_000)
    w = SineDisturbance(amplitude=[1.0, 1.0], frequency=1e3)
    with pytest.raises(SimulationError, match="not resolved"):
        Scenario().simulate(time=[0.0, 1e3], disturbance=w, method="exact")


def test_exact_steps_of_different_small_lengths_get_their_own_propagators() -> None:
    """A grid with steps 1e-3 and 2e-3 next to one of 40: each step length must use its
    own e^{AΔ} (a cache keyed on Δ in units of 1e-10·max Δ lumped all steps below 4e-9
    together). Reference: the same grid split into two runs."""
    scen = Scenario()
    t = np.array([0.0, 1e-3, 3e-3, 40.0])
    whole = scen.simulate(time=t, method="exact")
    first = scen.simulate(time=t[:3], method="exact")
    np.testing.assert_allclose(whole.positions[:3], first.positions, rtol=1e-12, atol=1e-14)


def test_t_final_beyond_float64_resolution_is_refused() -> None:
    with pytest.raises(ParameterError, match="`t_final` must be at most"):
        Scenario(t_final=1e308)
