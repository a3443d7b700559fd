"""Leader laws beyond (9) (issue #7, item 2): proportional-integral and backstepping.

References: the kernel equations k_θθ − k_ss = a k, k(θ, 0) = 0, k(θ, θ) = −aθ/2
(Smyshlyaev & Krstic 2004) by finite differences; the power series of I₁(√q)/√q on both
sides of q = 0; the target system's decay rate c + dπ²/4 (its eigenvalues are
−c − d((2n − 1)π/2)²) approached at second order in h by the chain; the PI loop's
equilibrium at constant w̄ (algebra: ξ̇ = y(1) = 0 forces y ≡ 0, ξ = K_I⁻¹w̄) next to the
proportional law's θ(I + K)⁻¹w̄ (DESIGN §2).
"""

from __future__ import annotations

import os
from math import factorial
from pathlib import Path

import numpy as np
import pytest
from _refusal import refused
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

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


@pytest.mark.parametrize("lam", [0.0, LAM])
def test_backstepping_assigns_a_decay_rate_beyond_the_proportional_ceiling(lam: float) -> None:
    """The proportional law's decay rate is dμ₁(k)² − λ < dπ² − λ for every k (μ₁ < π,
    tan μ = −μ/k); with damping c = 0.3 the backstepping target decays at c + dπ²/4 =
    0.337 > dπ² = 0.148, on the reaction-free chain and on the unstable λ = 0.2 one alike.
    Reference: the designed rate, approached at second order in h (N = 50 → 100: the error
    falls by 4; at N = 100 it is 1.6e-4 relative for λ = 0, 3.6e-4 for λ = 0.2)."""
    law = BacksteppingLeader([D, D], [lam, lam], 0.3)
    assert law.designed_decay_rate > D * np.pi**2
    errors = []
    for n in (50, 100):
        ops = ParabolicChainOperators(n, np.diag([D, D]), reaction=[lam, lam])
        a = law.closed_loop(ops.A, ops.B, ops.theta, ops.weights)
        rate = -np.linalg.eigvals(a).real.max()
        assert rate > D * np.pi**2
        errors.append(abs(rate - law.designed_decay_rate))
    assert np.log2(errors[0] / errors[1]) == pytest.approx(2.0, abs=0.05)
    assert errors[1] < 5e-4 * law.designed_decay_rate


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


# -- the laws on the network: scenario keys, simulation, spectrum, gains, certificates ----
def _scenario(leader: dict, **tables: dict):  # type: ignore[no-untyped-def]
    from continuum_ctrl.scenario import Scenario

    return Scenario.from_dict({"leader": leader, **tables}, name="law")


PI_KEYS = {"K": [5.0, 8.0], "law": "pi", "K_I": [0.5, 1.0]}
WBAR = [1.0, 0.5]


def test_pi_scenario_rejects_a_constant_disturbance_where_the_proportional_law_cannot() -> None:
    """Acceptance (issue 7): constant w̄. References: the PI equilibrium algebra (ξ̇ = y(1) = 0
    forces y ≡ 0) with exponential decay at the chain's rate α ≈ 0.083, so ‖y(T = 200)‖ ~
    e^{−αT} ≈ 7·10⁻⁸ of the initial error; the proportional law's chain offset
    ‖θ(I + K)⁻¹w̄‖_W = (Σ W_i θ_i²)^{1/2} |(I + K)⁻¹w̄| (DESIGN §2). The certificate is the
    dense LMI on the 2N + 2 augmented states, re-checked here with numpy."""
    sc = _scenario(
        PI_KEYS,
        disturbance={"kind": "constant", "value": WBAR},
        simulation={"t_final": 200.0, "samples": 201},
    )
    cert = sc.certify()
    assert cert.certified_stable and "Lyapunov LMI (dense P" in cert.stability.method
    lyap = cert.lmis[0]
    n = sc.n_agents
    assert lyap.P is not None and lyap.P.shape == (2 * n + 2, 2 * n + 2)
    a = sc.network.operators(n).closed_loop_A(sc.network.gain).toarray()
    assert np.linalg.eigvalsh(lyap.P)[0] > 0
    assert np.linalg.eigvalsh(a.T @ lyap.P + lyap.P @ a)[-1] < 0
    assert cert.simulation is not None and cert.comparison is not None
    assert cert.simulation.formation_error[-1] < 1e-6 * cert.simulation.formation_error[0]
    chain = ParabolicChainOperators(n, np.diag([D, D]))
    k = np.diag([5.0, 8.0])
    offset = np.sqrt(chain.weights @ chain.theta**2) * np.linalg.norm(
        np.linalg.solve(np.eye(2) + k, WBAR)
    )
    assert cert.comparison.formation_error[-1] == pytest.approx(offset, rel=1e-6)
    data = cert.to_dict()
    cd = data["leader_law"]["constant_disturbance"]
    assert cd["steady_formation_error"] <= 1e-9 * np.linalg.norm(WBAR)
    assert cd["steady_formation_error_proportional"] == pytest.approx(offset, rel=1e-10)
    claim = data["theorems"][-1]
    assert claim["claim"].startswith("constant disturbance") and claim["holds"] is True
    assert data["leader_law"]["law"] == "pi" and data["discretisation"]["n_states"] == 2 * n + 2


def test_pi_loop_gains_and_bounded_real_bound() -> None:
    """References: an independent dense evaluation of C(jωI − A)⁻¹B on a log grid (the
    sweep's H∞ is at least its maximum, and close); the integrator makes the DC gain
    C(−A)⁻¹B exactly 0 for both outputs; the verified bounded-real γ sits above H∞."""
    from continuum_ctrl.analysis.gains import channel_operator, hinf_norm
    from continuum_ctrl.analysis.lmi import bounded_real_certificate

    net = _scenario(PI_KEYS).network
    n = 8
    for ch in net.channels:
        op = channel_operator(net, n, ch)
        a, b, c = op.A.toarray(), op.B, op.C.toarray()
        dc = c @ np.linalg.solve(-a, b)
        assert np.abs(dc).max() < 1e-12
        grid = np.logspace(-4, 3, 400)
        dense = max(
            np.linalg.norm(c @ np.linalg.solve(1j * w * np.eye(a.shape[0]) - a, b), 2)
            for w in grid
        )
        g = hinf_norm(net, n, channel=ch)
        assert dense * (1 - 1e-12) <= g.hinf <= dense * (1 + 1e-3)
        cert = bounded_real_certificate(net, n, channel=ch)
        assert cert.verified and cert.value is not None and cert.value >= g.hinf


def test_pi_closed_loop_plant_names_the_integrator_states() -> None:
    """Independent computation: python-control's ``interconnect`` of the open-loop chain
    with the PI controller (ξ̇ = e, u = −K e − K_I ξ) gives the same matrices as the sparse
    augmented loop [[A − B K C_L, −B K_I], [C_L, 0]]; backstepping (full-state feedback) has
    no such form and is refused."""
    from continuum_ctrl.plant import closed_loop, interconnected_closed_loop

    net = _scenario(PI_KEYS).network
    sys = closed_loop(net, 5)
    assert sys.state_labels[-2:] == ("xi[0]", "xi[1]") and sys.A.shape == (12, 12)
    ic = interconnected_closed_loop(net, 5)
    assert list(ic.state_labels) == list(sys.state_labels)
    np.testing.assert_allclose(ic.A, sys.A.toarray(), rtol=1e-14, atol=1e-12)
    np.testing.assert_allclose(ic.B, sys.B, rtol=1e-14, atol=1e-12)
    np.testing.assert_allclose(ic.C, sys.C.toarray(), rtol=1e-14, atol=1e-14)
    bs = _scenario(BS_KEYS, network=BS_NET, formation=RENDEZVOUS).network
    with refused(ParameterError, "`interconnected_closed_loop`", "`closed_loop`"):
        interconnected_closed_loop(bs, 5)


BS_KEYS = {"law": "backstepping", "damping": C}
BS_NET = {"reaction": [LAM, LAM]}
RENDEZVOUS = {"coefficients": [[0.0, 0.0], [0.0, 0.0]]}


def test_backstepping_certified_decay_rate_converges_to_the_designed_one() -> None:
    """Acceptance (issue 7): λ = 0.2 > dπ²/4 (open loop unstable, Neumann leader). The
    certified rate is the α that P proves, P solving (A + α₀I)ᵀP + P(A + α₀I) = −I for
    α₀ = (1 − 10⁻⁶)·(spectral rate), checked by lmi.verify_decay_rate with its rounding
    margin. Reference: the designed rate c + dπ²/4 of the target system, approached at
    second order in h (observed orders log₂(e_N/e_2N) within 0.05 of 2); soundness: the
    certified rate never exceeds the chain's spectral rate."""
    from continuum_ctrl.analysis.lmi import lyapunov_equation_certificate
    from continuum_ctrl.analysis.spectrum import closed_loop_spectrum

    net = _scenario(BS_KEYS, network=BS_NET, formation=RENDEZVOUS).network
    designed = C + D * np.pi**2 / 4
    assert net.leader_law.designed_decay_rate == pytest.approx(designed, rel=1e-15)
    errors = []
    for n in (10, 20, 40, 80):
        base = net.operators(n).base
        assert np.linalg.eigvals(base.A.toarray()).real.max() > LAM - D * np.pi**2 / 4 - 1e-3
        spec = closed_loop_spectrum(net, n)
        cert = lyapunov_equation_certificate(net, n, target=spec.decay_rate * (1 - 1e-6))
        assert cert.verified and cert.value is not None and cert.kind == "decay_rate"
        assert spec.decay_rate * (1 - 1e-6) <= cert.value <= spec.decay_rate
        errors.append(abs(cert.value - designed))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    np.testing.assert_allclose(orders, 2.0, atol=0.05)


def test_backstepping_scenario_certificate_and_report_rows() -> None:
    """The certificate at N = 20 (> the dense-LMI size): stability and decay rate from the
    Lyapunov equation, bounded-real LMIs skipped with the reason; the JSON carries the law,
    its designed rate (c + dπ²/4) and the verified rate; the report's model section shows
    them. The PDE eigenvalues are the target's, −c − d((2n − 1)π/2)²."""
    from continuum_ctrl.report import Report

    sc = _scenario(
        BS_KEYS,
        network={**BS_NET, "n_agents": 20},
        formation=RENDEZVOUS,
        disturbance={"kind": "none"},
    )
    cert = sc.certify()
    data = cert.to_dict()
    assert cert.certified_stable and "Lyapunov equation" in cert.stability.method
    law = data["leader_law"]
    assert law["law"] == "backstepping"
    assert law["designed_decay_rate"] == pytest.approx(C + D * np.pi**2 / 4, rel=1e-15)
    assert abs(law["certified_decay_rate"] - law["designed_decay_rate"]) < 2e-3  # O(h²)
    assert law["certified_decay_rate"] <= cert.spectrum.decay_rate
    skipped = [c for c in data["lmi"] if c["kind"] == "bounded_real"]
    assert skipped and all(
        c["status"] == "inconclusive" and "skipped" in c["reason"] for c in skipped
    )
    mu = ((2 * np.arange(1, 4) - 1) * np.pi / 2) ** 2
    np.testing.assert_allclose(data["spectrum"]["analytic_slowest"][::2][:3], -C - D * mu)
    rows = dict((r[0], r[1]) for r in Report(data).sections()[0][2])
    assert rows["leader law"] == "backstepping" and "designed decay rate" in " ".join(rows)


def test_explicit_proportional_law_keeps_the_papers_numbers() -> None:
    """`law = "proportional"` is the paper's law (9): same closed loop, bit for bit."""
    from continuum_ctrl.scenario import Scenario

    paper = Scenario.from_dict({}).network
    explicit = _scenario({"law": "proportional"}).network
    assert explicit.is_paper_case and explicit.leader_law is None
    np.testing.assert_array_equal(
        explicit.operators(10).closed_loop_A(explicit.gain).toarray(),
        paper.operators(10).closed_loop_A(paper.gain).toarray(),
    )


@pytest.mark.parametrize("keys", [PI_KEYS, BS_KEYS])
def test_law_scenarios_round_trip(keys: dict) -> None:  # type: ignore[type-arg]
    from continuum_ctrl.scenario import Scenario

    tables = {"network": BS_NET, "formation": RENDEZVOUS} if keys is BS_KEYS else {}
    sc = _scenario(keys, **tables)
    again = Scenario.from_dict(sc.to_dict())
    assert again == sc and again.to_dict()["leader"]["law"] == keys["law"]


def _net(network: dict) -> dict:  # type: ignore[type-arg]
    return {"network": network}


@pytest.mark.parametrize(
    ("leader", "tables", "fragments"),
    [
        ({"law": "integral"}, {}, ("`leader.law`", "'pi'")),
        ({"K_I": [1, 1]}, {}, ("`leader.K_I`", "'pi'")),
        ({"law": "pi"}, {}, ("`leader.K_I`",)),
        ({"law": "pi", "K_I": [1, 1], "damping": 0.1}, {}, ("`leader.damping`",)),
        ({"law": "pi", "K_I": [1, 2, 3]}, {}, ("`leader.K_I`",)),
        (
            {"law": "pi", "K_I": [1, 1], "boundary": "dirichlet"},
            {"disturbance": {"location": "distributed"}},
            ("`leader.law`", "Dirichlet"),
        ),
        ({**BS_KEYS, "boundary": "robin", "robin": [1, 1]}, _net(BS_NET), ("`leader.boundary`",)),
        ({**BS_KEYS, "K": [1, 1]}, _net(BS_NET), ("`leader.K`",)),
        ({**BS_KEYS, "damping": -1}, _net(BS_NET), ("`leader.damping`",)),
        (BS_KEYS, _net({"D": [[0.015, 0.001], [0.001, 0.015]]}), ("`network.D`", "diagonal")),
        (BS_KEYS, _net({"reaction": [[0.2, 0.1], [0, 0.2]]}), ("`network.reaction`", "diagonal")),
        (BS_KEYS, _net({"advection": [0.1, 0.1]}), ("`network.advection`",)),
        (BS_KEYS, _net({"scheme": "spectral"}), ("`network.scheme`",)),
        (BS_KEYS, {"anchor": {"boundary": "neumann"}}, ("`anchor.boundary`",)),
    ],
)
def test_inconsistent_leader_law_keys_are_refused(leader, tables, fragments) -> None:  # type: ignore[no-untyped-def]
    """Each message names the scenario key that is inconsistent with the law."""
    from continuum_ctrl.errors import ScenarioError

    with refused(ScenarioError, *fragments):
        _scenario(leader, **{"formation": RENDEZVOUS, **tables})


def test_law_operators_backstepping_loop_is_the_dense_law_and_stays_sparse() -> None:
    """Independent computation: LawOperators' sparse A + B F equals
    BacksteppingLeader.closed_loop (dense) on the same operators; only the leader's two rows
    of B F are non-zero, so the stored entries grow like N."""
    from continuum_ctrl.scenario import Scenario

    net = Scenario.from_dict(
        {"leader": BS_KEYS, "network": BS_NET, "formation": RENDEZVOUS}
    ).network
    for n in (10, 40):
        ops = net.operators(n)
        a = ops.closed_loop_A(net.gain)
        dense = net.leader_law.closed_loop(ops.base.A, ops.base.B, ops.theta, ops.weights)
        np.testing.assert_allclose(a.toarray(), dense, rtol=0, atol=1e-15 * abs(dense).max())
        assert a.nnz <= ops.base.A.nnz + 2 * 2 * n


def test_block_diagonal_structure_is_refused_for_the_pi_loop() -> None:
    """One 2 × 2 block per agent has no place for ξ: refused naming `structure`, both in
    certify and in the LMI itself."""
    from continuum_ctrl.analysis.lmi import lyapunov_certificate

    sc = _scenario(PI_KEYS)
    with refused(ParameterError, "`structure`", "'dense'"):
        sc.certify(structure="block-diagonal", simulate=False)
    with refused(ParameterError, "`structure`", "'dense'"):
        lyapunov_certificate(sc.network, 5, structure="block-diagonal")


def test_backstepping_small_chain_gains_and_bounds() -> None:
    """N = 10 (the dense-LMI path). References: an independent dense evaluation of
    C(jωI − A)⁻¹B on a log grid bounds the sweep's H∞ from below (and it is close); the
    verified bounded-real γ sits above it; the JSON's certified decay rate is a verified one
    (the Lyapunov-equation P here, the LMI's being inaccurate or not) and ≤ the spectral
    rate. Regression: the closed loop is canonical CSR (the banded LU reads its triplets)."""
    from continuum_ctrl.analysis.gains import channel_operator

    sc = _scenario(BS_KEYS, network=BS_NET, formation=RENDEZVOUS)
    net, n = sc.network, 10
    assert net.operators(n).closed_loop_A(net.gain).has_canonical_format
    cert = sc.certify(simulate=False)
    for ch in net.channels:
        op = channel_operator(net, n, ch)
        a, b, c = op.A.toarray(), op.B, op.C.toarray()
        dense = max(
            np.linalg.norm(c @ np.linalg.solve(1j * w * np.eye(2 * n) - a, b), 2)
            for w in np.concatenate([[0.0], np.logspace(-4, 3, 300)])
        )
        g = cert.gains[ch]
        assert dense * (1 - 1e-12) <= g.hinf <= dense * (1 + 1e-3)
        bound = cert.bounds[ch]
        assert bound is not None and bound.verified and bound.value is not None
        assert bound.value >= g.hinf
    law = cert.to_dict()["leader_law"]
    assert law["certified_decay_rate"] is not None
    assert law["certified_decay_rate"] <= cert.spectrum.decay_rate
    assert "verified" in law["certified_decay_rate_method"]


def test_leader_law_with_a_curve_or_second_leader_is_refused() -> None:
    """Not combined yet: the curve's chain residual and the second leader's anchor column
    are written for the proportional loop's operators, not the augmented ones."""
    from continuum_ctrl.curves import arc
    from continuum_ctrl.parabolic import ParabolicNetwork

    curve = arc(1.0, 2.0)
    with refused(ParameterError, "`leader.law`", "curved formation"):
        ParabolicNetwork(curve.diffusion, [8.0, 8.0], curve, leader_law=PILeader([8, 8], [1, 1]))


# -- regressions found in review -----------------------------------------------------------
def _dense_hinf(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    """Independent reference: max σ(C (jωI − A)⁻¹ B) over a dense log grid plus ω = 0."""
    ws = np.concatenate([[0.0], np.geomspace(1e-4, 1e2, 600)])
    eye = np.eye(a.shape[0])
    return max(
        float(np.linalg.svd(c @ np.linalg.solve(1j * w * eye - a, b), compute_uv=False)[0])
        for w in ws
    )


def test_pi_gains_with_coupled_integral_gain_match_a_dense_sweep() -> None:
    """K_I and D non-diagonal: the closed loop's CSR was not canonical and the banded solver
    paired rows with re-sorted columns (H∞ 7–28× too large; a correct verified γ was then
    withdrawn as 'below the computed gain'). Reference: a dense frequency sweep; the verified
    bound must sit above it, and the bounded-real solve must not fail on the zero DC gain
    of the integrating loop."""
    from continuum_ctrl import Scenario
    from continuum_ctrl.analysis.gains import channel_operator, hinf_norm
    from continuum_ctrl.analysis.lmi import bounded_real_certificate
    from continuum_ctrl.parabolic import ParabolicNetwork

    d = np.array([[0.02, 0.005], [0.005, 0.01]])
    net = ParabolicNetwork(
        d, [5.0, 8.0], leader_law=PILeader([5.0, 8.0], [[0.5, 0.2], [0.1, 1.0]])
    )
    for ch in ("w->leader_error", "w->formation_error"):
        op = channel_operator(net, 10, ch)
        ref = _dense_hinf(op.A.toarray(), np.asarray(op.B), op.C.toarray())
        assert hinf_norm(net, 10, channel=ch).hinf == pytest.approx(ref, rel=1e-3)
        cert = bounded_real_certificate(net, 10, channel=ch)
        assert cert.verified and cert.value is not None and cert.value >= ref * (1 - 1e-6)
    assert Scenario(network=net, n_agents=10).certify(simulate=False).certified_stable


def test_backstepping_gains_that_overflow_are_refused() -> None:
    """a = (λ + c)/d = 3e6: the kernel grows like e^√a, beyond float64 (√a > ~710)."""
    law = BacksteppingLeader([1e-7, 1e-7], [0.2, 0.2], 0.1)
    with refused(ParameterError, "`leader.damping`", "overflow"):
        law.chain_gains(np.linspace(0.1, 1.0, 10), np.full(10, 0.1))


def test_backstepping_refuses_the_block_diagonal_structure() -> None:
    from continuum_ctrl import Scenario

    sc = Scenario.from_toml(
        Path(__file__).resolve().parent.parent / "examples" / "backstepping.toml"
    )
    with refused(ParameterError, "`structure`", "block-diagonal"):
        sc.certify(structure="block-diagonal", simulate=False)


def test_sweeps_keep_the_leader_law() -> None:
    """A sweep point rebuilt from a PI or backstepping scenario keeps its law (it had been
    dropped, so the paper's loop was swept). Reference: certify's spectrum of the same
    scenario; the backstepping chain's rate at N = 20 is 0.135678 (test above, → 0.137)."""
    from continuum_ctrl import Scenario
    from continuum_ctrl.sweep import sweep

    root = Path(__file__).resolve().parent.parent / "examples"
    for name in ("pi_leader", "backstepping"):
        sc = Scenario.from_toml(root / f"{name}.toml")
        res = sweep(sc, metrics=("decay_rate",), executor="serial")
        spec = sc.certify(simulate=False).spectrum
        assert res.records[0]["decay_rate"] == pytest.approx(spec.decay_rate, rel=1e-9), name
    with refused(ParameterError, "`gains`", "backstepping"):
        sweep(sc, gains=([1.0], [1.0]), executor="serial")
    with refused(ParameterError, "`metrics`", "natural functional"):
        sweep(sc, metrics=("certified_stable",), executor="serial")


# -- soundness of the leader-law certificates (property test) ---------------------------------
_SLOW = os.environ.get("CONTINUUM_CTRL_SLOW", "") not in ("", "0")
_LAW_EXAMPLES = int(os.environ.get("CONTINUUM_CTRL_LAW_EXAMPLES", "300" if _SLOW else "8"))


@st.composite
def _pi_cases(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    num = st.floats(-3.0, 10.0, allow_nan=False)
    k = np.array([[draw(num), draw(st.floats(-2, 2))], [draw(st.floats(-2, 2)), draw(num)]])
    ki = np.array([[draw(st.floats(-1, 2)) for _ in range(2)] for _ in range(2)])
    d1, d2 = draw(st.floats(0.005, 0.1)), draw(st.floats(0.005, 0.1))
    c = draw(st.floats(-0.9, 0.9)) * np.sqrt(d1 * d2)
    return k, ki, np.array([[d1, c], [c, d2]]), draw(st.integers(3, 6))


@settings(max_examples=_LAW_EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=_pi_cases())
def test_pi_certificates_are_sound(case: tuple[np.ndarray, np.ndarray, np.ndarray, int]) -> None:
    """Random K (unstable and non-symmetric included), K_I, SPD D and N: a verified Lyapunov
    certificate only for a Hurwitz loop, and a verified γ never below the true gain.
    Reference, built independently with dense numpy from the chain's A, B, C:
    [[A − B K C, −B K_I], [C, 0]], its eigenvalues and a dense frequency sweep."""
    from continuum_ctrl.analysis.lmi import bounded_real_certificate, lyapunov_certificate
    from continuum_ctrl.parabolic import ParabolicNetwork

    k, ki, d, n = case
    net = ParabolicNetwork(d, k, leader_law=PILeader(k, ki))
    ops = ChainOperators(n, d)
    a0, b, c = ops.A.toarray(), np.asarray(ops.B), ops.C_leader.toarray()
    a = np.block([[a0 - b @ k @ c, -b @ ki], [c, np.zeros((2, 2))]])
    max_re = float(np.linalg.eigvals(a).real.max())
    lyap = lyapunov_certificate(net, n)
    if lyap.verified:
        assert max_re < 0, (lyap.reason, max_re)
    else:
        assert lyap.reason
    bw = np.vstack([b, np.zeros((2, 2))])
    outputs = {"w->leader_error": c, "w->formation_error": ops.C_z.toarray()}
    for ch, cm in outputs.items():
        cert = bounded_real_certificate(net, n, channel=ch)
        if not cert.verified:
            assert cert.reason
            continue
        assert max_re < 0
        ref = _dense_hinf(a, bw, np.hstack([cm, np.zeros((cm.shape[0], 2))]))
        assert cert.value is not None and cert.value >= ref * (1 - 1e-6), (ch, cert.value, ref)
