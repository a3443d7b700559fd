r"""Spectrum, H∞ and certificates of general parabolic chains (issue 6) vs closed forms.

The three example scenarios outside the paper's case, per axis (d, k diagonal entries):

Reaction (``examples/reaction.toml``): :math:`d y'' + \lambda y = 0`, y(0) = 0,
:math:`y'(1) = -k y(1) + 1` gives :math:`y = \sin m\theta / (m\cos m + k\sin m)`,
:math:`m = \sqrt{\lambda/d}`, so the DC gains are
:math:`G_{\mathrm{leader}} = \sin m/(m\cos m + k\sin m)` and
:math:`G_{L2} = \sqrt{\tfrac12 - \sin(2m)/(4m)}/(m\cos m + k\sin m)`.

Distributed disturbance, integral output (``examples/distributed_integral.toml``):
:math:`d y'' + 1 = 0`, y(0) = 0, :math:`y'(1) = -k y(1)` gives
:math:`y = a\theta - \theta^2/(2d)`, :math:`a = (2 + k)/(2d(1 + k))`, so
:math:`\int_0^1 y = (4 + k)/(12 d(1 + k))` and
:math:`\int_0^1 y^2 = a^2/3 - a/(4d) + 1/(20 d^2)`.

Dirichlet leader (``examples/dirichlet_leader.toml``): :math:`d y'' + 1 = 0`,
y(0) = y(1) = 0: :math:`y = \theta(1 - \theta)/(2d)`, :math:`\|y\| = 1/(2d\sqrt{30})`.

In all three the operator is self-adjoint in L2 and the channel collocated or an L2
output, so the H∞ norm is the DC gain (``continuum_ctrl.analysis.closed_form``); the
tests check this numerically on a frequency grid as well. The 2-D H∞ is the larger axis
value (D, K diagonal: H(s) is block-diagonal over the axes).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import continuum_ctrl as cc
from continuum_ctrl.analysis.closed_form import axes, axis_eigenvalues, steady_state
from continuum_ctrl.analysis.gains import _Evaluator, channel_operator, hinf_norm
from continuum_ctrl.analysis.spectrum import closed_loop_spectrum
from continuum_ctrl.parabolic import ParabolicNetwork

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
D, KS = 0.015, (5.0, 8.0)


def _reaction_gains(lam: float, k: float) -> tuple[float, float]:
    m = np.sqrt(lam / D)
    den = m * np.cos(m) + k * np.sin(m)
    return np.sin(m) / den, np.sqrt(0.5 - np.sin(2 * m) / (4 * m)) / den


def _integral_gains(k: float) -> tuple[float, float]:
    a = (2 + k) / (2 * D * (1 + k))
    return (4 + k) / (12 * D * (1 + k)), np.sqrt(a**2 / 3 - a / (4 * D) + 1 / (20 * D**2))


CLOSED_FORM = {
    ("reaction", "w->leader_error"): max(_reaction_gains(0.05, k)[0] for k in KS),
    ("reaction", "w->formation_error"): max(_reaction_gains(0.05, k)[1] for k in KS),
    ("distributed_integral", "w->mean_error"): max(_integral_gains(k)[0] for k in KS),
    ("distributed_integral", "w->formation_error"): max(_integral_gains(k)[1] for k in KS),
    ("dirichlet_leader", "w->formation_error"): 1 / (2 * D * np.sqrt(30)),
}


def _scenario(name: str) -> cc.Scenario:
    return cc.Scenario.from_toml(EXAMPLES / f"{name}.toml")


@pytest.mark.parametrize(("name", "channel"), list(CLOSED_FORM))
def test_closed_form_module_reproduces_the_hand_formulas(name: str, channel: str) -> None:
    """Reference: the hand-derived DC gains above; the package's analytic value (exact BVP by
    matrix exponential + Gauss–Legendre) must agree to rounding."""
    net = _scenario(name).network
    assert not net.is_paper_case
    g = cc.analysis.gains.analytic_gain(net, channel)
    assert g == pytest.approx(CLOSED_FORM[(name, channel)], rel=1e-12)


@pytest.mark.parametrize(("name", "channel"), list(CLOSED_FORM))
def test_hinf_converges_to_the_closed_form(name: str, channel: str) -> None:
    """Reference: the closed forms above; the chain's H∞ converges in N.

    Orders: reaction and the L2 outputs with a Neumann leader — 2 (ghost node + trapezoid).
    Two cases are exact on the chain and checked to rounding: the distributed integral
    (the nodal quadratic is exact; the trapezoid rule errs by (h²/12)[y']₀¹ = −h²/(12d)),
    and the Dirichlet leader (nodal values exact, y²'s trapezoid error is −(h⁴/720)[f''']₀¹
    = −h⁴/(120d²), so ‖z‖² = (1 − h⁴)/(120 d²): order 4).
    """
    net = _scenario(name).network
    ref = CLOSED_FORM[(name, channel)]
    ns = (10, 20, 40, 80)
    vals = [hinf_norm(net, n, channel=channel).hinf for n in ns]
    errors = [abs(v - ref) for v in vals]
    if (name, channel) == ("distributed_integral", "w->mean_error"):
        for n, v in zip(ns, vals, strict=True):
            assert v == pytest.approx(ref - 1.0 / (12 * D * n**2), rel=1e-12)
    elif name == "dirichlet_leader":
        for n, v in zip(ns, vals, strict=True):
            assert v == pytest.approx(np.sqrt((1 - n**-4.0) / 120) / D, rel=1e-12)
    else:
        orders = [np.log2(errors[i] / errors[i + 1]) for i in range(3)]
        assert all(abs(p - 2.0) < 0.1 for p in orders), (errors, orders)
        assert errors[-1] < 1e-4 * ref


@pytest.mark.parametrize(("name", "channel"), list(CLOSED_FORM))
def test_peak_is_at_zero_frequency(name: str, channel: str) -> None:
    """Reference: the self-adjointness argument of ``closed_form`` predicts the peak at
    ω = 0; checked here independently of the sweep on a log grid of 200 frequencies."""
    net = _scenario(name).network
    ev = _Evaluator(channel_operator(net, 40, channel))
    dc = ev.sigma_max(0.0)
    grid = np.geomspace(1e-5, 1e4, 200)
    assert max(ev.sigma_max(float(w)) for w in grid) <= dc * (1 + 1e-12)
    assert hinf_norm(net, 40, channel=channel).peak_frequency == 0.0


@pytest.mark.parametrize("name", ["reaction", "distributed_integral", "dirichlet_leader"])
def test_certificate_bounds_sit_above_the_chain_gain(name: str, tmp_path: Path) -> None:
    """Reference: the bounded-real lemma — a verified γ is ≥ every σ_max(H(jω)) of the chain
    (here the sweep's H∞). Gains are keyed "w->OUTPUT_NAME"; the paper's claims are marked
    not applicable; the numbers equal the Python API's."""
    from continuum_ctrl import cli

    target = tmp_path / "c.json"
    assert (
        cli.main(["certify", str(EXAMPLES / f"{name}.toml"), "--json", str(target), "--quiet"])
        == 0
    )
    data = json.loads(target.read_text())
    net = _scenario(name).network
    assert set(data["gains"]) == set(net.channels)
    for ch, g in data["gains"].items():
        assert g["status"] == "verified", g
        assert g["upper_bound"] >= g["hinf"] * (1 - 1e-9)
        assert g["upper_bound"] <= g["hinf"] * (1 + 1e-3)  # dense P: near-optimal
        assert g["analytic"] == pytest.approx(CLOSED_FORM[(name, ch)], rel=1e-12)
    assert data["paper_condition"]["holds"] is None
    assert data["stability_certificate"]["status"] == "verified"
    assert data["scenario"]["disturbance"]["location"] in ("leader", "distributed")


def test_paper_scenario_json_has_no_new_keys() -> None:
    """Reference: the paper's scenario as before issue 6 — its dict has exactly the old keys."""
    d = cc.Scenario().to_dict()
    assert "outputs" not in d and set(d["network"]) == {"n_agents", "D", "scheme"}
    assert set(d["leader"]) == {"K"} and set(d["anchor"]) == {"position"}


@pytest.mark.parametrize("name", ["reaction", "distributed_integral", "dirichlet_leader"])
def test_general_scenarios_round_trip(name: str) -> None:
    """Reference: identity — to_dict() read back gives the same scenario."""
    sc = _scenario(name)
    assert cc.Scenario.from_dict(sc.to_dict()) == sc


# -- stability limits ----------------------------------------------------------------------
def _dd(lam: float) -> ParabolicNetwork:
    return ParabolicNetwork(
        [D, 2 * D],
        reaction=[lam, lam],
        leader_boundary="dirichlet",
        disturbance_location="distributed",
    )


@pytest.mark.parametrize("factor", [0.9, 1.1])
def test_dirichlet_dirichlet_reaction_limit(factor: float) -> None:
    r"""Reference: Dirichlet–Dirichlet :math:`s_1 = \lambda - d\pi^2` (slowest axis d = D):
    stable exactly when λ < dπ². The chain's top eigenvalue converges at order 2, and its
    sign is the PDE's."""
    lam = factor * D * np.pi**2
    ref = lam - D * np.pi**2
    errors = []
    for n in (20, 40, 80):
        spec = closed_loop_spectrum(_dd(lam), n)
        assert spec.stable == (factor < 1)
        errors.append(abs(-spec.decay_rate - ref))
        assert spec.analytic_decay_rate == pytest.approx(-ref, rel=1e-12)
    orders = [np.log2(errors[i] / errors[i + 1]) for i in range(2)]
    assert all(abs(p - 2.0) < 0.1 for p in orders), (errors, orders)


def test_unstable_reaction_is_reported_with_its_growth_rate(tmp_path: Path) -> None:
    """Reference: s₁ = λ − dπ² > 0 for λ = 1.1 dπ². The certificate says failed, reports the
    chain's growth rate (→ 0.1 dπ² as N grows), gains unbounded, and exits with 3."""
    from continuum_ctrl import cli

    lam = 1.1 * D * np.pi**2
    path = tmp_path / "unstable.toml"
    path.write_text(
        f"[network]\nreaction = [{lam!r}, {lam!r}]\n[leader]\nboundary = 'dirichlet'\n"
        "[disturbance]\nlocation = 'distributed'\n"
    )
    target = tmp_path / "c.json"
    assert cli.main(["certify", str(path), "--json", str(target), "--quiet"]) == 3
    data = json.loads(target.read_text())
    stab = data["stability_certificate"]
    assert stab["status"] == "failed"
    spec = closed_loop_spectrum(_dd(lam), 10)
    assert stab["growth_rate"] == pytest.approx(-spec.decay_rate, rel=1e-12)
    assert stab["growth_rate"] > 0
    # the Dirichlet–Dirichlet chain's eigenvalues are exact: λ − 4dN² sin²(kπ/2N), so the
    # growth is λ − 4dN² sin²(π/2N) (→ λ − dπ² = 0.1 dπ² as N → ∞); default N = 10
    n = 10
    exact = lam - 4 * D * n**2 * np.sin(np.pi / (2 * n)) ** 2
    assert stab["growth_rate"] == pytest.approx(exact, rel=1e-9)
    for g in data["gains"].values():
        assert g["status"] == "unbounded" and g["hinf"] is None
        assert g["analytic_status"] == "unbounded"
    assert "Not stable" in data["verdict"]


def test_free_anchor_dirichlet_leader_eigenvalues_and_steady_state() -> None:
    r"""Reference: y'(0) = 0, y(1) = 0, b = 0: :math:`s_n = \lambda - d(n - \tfrac12)^2\pi^2`;
    and the BVP d y'' + 1 = 0 gives :math:`y = (1 - \theta^2)/(2d)`, ∫y² = 8/(15·4d²)."""
    net = ParabolicNetwork(
        [D, D],
        anchor_boundary="neumann",
        leader_boundary="dirichlet",
        disturbance_location="distributed",
    )
    ax = axes(net)
    assert ax is not None
    eig = axis_eigenvalues(ax[0], 3)
    np.testing.assert_allclose(eig, [-D * ((n - 0.5) * np.pi) ** 2 for n in (1, 2, 3)], rtol=1e-12)
    ss = steady_state(ax[0], profile=(1.0, 0.0))
    assert ss is not None
    assert ss.l2 == pytest.approx(np.sqrt(8 / 15) / (2 * D), rel=1e-12)
    assert ss.integral(1.0, 0.0) == pytest.approx(1 / (3 * D), rel=1e-12)


def test_unstable_robin_leader_eigenvalue() -> None:
    r"""Reference: Dirichlet anchor, leader coefficient k < −1: the growing mode has
    :math:`\nu\cosh\nu + k\sinh\nu = 0` and :math:`s = d\nu^2` (the paper's Robin analysis)."""
    from scipy.optimize import brentq

    k = -2.0
    nu = brentq(lambda x: x * np.cosh(x) + k * np.sinh(x), 0.1, 5.0, xtol=1e-15)
    net = ParabolicNetwork([D, D], [k, 1.0], reaction=[1e-3, 1e-3])
    ax = axes(net)
    assert ax is not None
    assert axis_eigenvalues(ax[0], 1)[0] == pytest.approx(1e-3 + D * nu**2, rel=1e-12)


def test_advection_leader_gain_converges_to_the_bvp() -> None:
    r"""Reference: d y'' + b y' = 0, y(0) = 0, y'(1) = −k y(1) + 1 gives
    :math:`y = A(1 - e^{-b\theta/d})` with
    :math:`A = 1/((b/d)e^{-b/d} + k(1 - e^{-b/d}))`, so G(0) = A(1 − e^{−b/d}). The
    leader channel is collocated in the weight e^{bθ/d}, so H∞ = G(0) (checked on a
    frequency grid too); order 2 in N."""
    d, b = 0.02, 0.03
    net = ParabolicNetwork([d, d], [1.0, 2.0], advection=[b, b])
    q = np.exp(-b / d)
    ref = max((1 - q) / ((b / d) * q + k * (1 - q)) for k in (1.0, 2.0))
    assert cc.analysis.gains.analytic_gain(net, "w->leader_error") == pytest.approx(ref, rel=1e-12)
    assert cc.analysis.gains.analytic_gain(net, "w->formation_error") is None  # not proved
    errors = [abs(hinf_norm(net, n).hinf - ref) for n in (20, 40, 80)]
    orders = [np.log2(errors[i] / errors[i + 1]) for i in range(2)]
    assert all(abs(p - 2.0) < 0.1 for p in orders), (errors, orders)
    ev = _Evaluator(channel_operator(net, 40, "w->leader_error"))
    dc = ev.sigma_max(0.0)
    assert max(ev.sigma_max(float(w)) for w in np.geomspace(1e-5, 1e4, 200)) <= dc * (1 + 1e-12)


def test_marginal_neumann_neumann_is_not_certified() -> None:
    """Reference: Neumann at both ends, Λ = 0, K = 0 has the constant mode with eigenvalue 0
    exactly (the stencil is exact on constants): not exponentially stable, so nothing may be
    certified ("failed" or, where the rounding band leaves the sign undecided,
    "inconclusive"), the growth rate is 0 to rounding and the gains are unbounded — without
    crashing."""
    net = ParabolicNetwork([D, D], anchor_boundary="neumann", disturbance_location="distributed")
    sc = cc.Scenario(network=net, name="marginal")
    cert = sc.certify()
    data = cert.to_dict()
    assert data["stability_certificate"]["status"] in ("failed", "inconclusive")
    assert not data["spectrum"]["stable"]
    assert abs(data["stability_certificate"]["growth_rate"]) < 1e-12
    assert all(g["status"] == "unbounded" for g in data["gains"].values())
    assert cert.exit_status == 3


def test_bode_command_keeps_the_general_network(tmp_path: Path) -> None:
    """Reference: the closed form (4 + k)/(12d(1 + k)) of the integral channel for each K of
    --K: the figure's networks must be the scenario's (distributed w, integral output), not
    the paper's network with that K."""
    from continuum_ctrl import cli

    net = _scenario("distributed_integral").network
    for k in ((5.0, 8.0), (1.0, 1.0)):
        wide = net.with_gain(k)
        assert wide.channels == net.channels and wide.disturbance_location == "distributed"
        g = cc.analysis.gains.analytic_gain(wide, "w->mean_error")
        assert g == pytest.approx(max(_integral_gains(kk)[0] for kk in k), rel=1e-12)
    out = tmp_path / "b.png"
    path = str(EXAMPLES / "distributed_integral.toml")
    assert cli.main(["bode", path, "--out", str(out), "--K", "5 8", "--K", "1 1", "--quiet"]) == 0
    assert out.stat().st_size > 0
