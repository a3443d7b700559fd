r"""Curved formations on the chain (issue 7, item 1): the residual forcing and the true error.

The simulation is integrated in y = x − x̄_h with the forcing r = A x̄_h + E x̄(0) + B f
(:meth:`ParabolicNetwork.chain_residual`). References:

* an independent hand-written solve of the chain's steady state in the *positions*
  (per axis: d(x_{i+1} − 2x_i + x_{i−1})/h² + λx_i = 0, x_0 = p, and the ghost-node leader
  row d(2x_{N−1} − 2x_N)/h² + λx_N + (2d/h)(x̄'(1) − k(x_N − x̄(1))) = 0), whose distance to
  the curve the simulation must report at late times;
* second-order convergence in N of that distance (the scheme is second order, so the
  chain settles O(h²) from the continuous equilibrium; a wrong feed-forward would leave an
  O(1) error and no order 2);
* the issue's acceptance: an arc the proportional law can hold (α² d < dμ₁(k)², the Robin
  limit of :meth:`CurvedFormation.proportional_limit`) is reached with a final formation
  error below 1e-3 of its size.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import scipy.sparse.linalg as spla
from _refusal import refused

from continuum_ctrl import ParameterError, Scenario, ScenarioError, gaussian_positions, simulate
from continuum_ctrl.curves import arc, hyperbolic, line, modulated
from continuum_ctrl.parabolic import ParabolicNetwork

D = 0.1
K = 8.0
ARC = arc(1.0, 2.0, diffusion=(D, D))


def _steady_positions(n: int, d: float, lam: float, k: float, curve_axis: int) -> np.ndarray:
    """The chain's equilibrium x_1..x_N of one axis, assembled from the stencil by hand."""
    h = 1.0 / n
    xbar = ARC.position(np.array([0.0, 1.0]))[:, curve_axis]
    slope1 = ARC.leader_slope[curve_axis]
    a = np.zeros((n, n))
    rhs = np.zeros(n)
    for i in range(n - 1):  # agent i + 1
        a[i, i] = -2.0 * d / h**2 + lam
        a[i, i + 1] = d / h**2
        if i > 0:
            a[i, i - 1] = d / h**2
        else:
            rhs[i] -= d / h**2 * xbar[0]  # the anchor sits at x̄(0)
    a[n - 1, n - 2] = 2.0 * d / h**2
    a[n - 1, n - 1] = -2.0 * d / h**2 + lam - 2.0 * d / h * k
    rhs[n - 1] = -2.0 * d / h * (slope1 + k * xbar[1])
    return np.linalg.solve(a, rhs)


def _network(curve=ARC, **kw) -> ParabolicNetwork:
    return ParabolicNetwork((D, D), (K, K), curve, anchor=curve.offset, **kw)


def test_simulation_settles_on_the_chains_own_equilibrium() -> None:
    """Late-time positions equal the hand-assembled steady state of the chain (reference:
    independent dense solve of the positions' stencil; the transient decays like
    e^{−d(μ₁² − α²)t} ≈ e^{−35} by t = 80)."""
    n = 16
    net = _network()
    res = simulate(net, n, np.linspace(0.0, 80.0, 41), x0=gaussian_positions(n, seed=3))
    steady = np.column_stack([_steady_positions(n, D, 4.0 * D, K, j) for j in range(2)])
    np.testing.assert_allclose(res.positions[-1], steady, rtol=0, atol=1e-9)
    err = steady - ARC.position(res.theta)
    w = net.operators(n).weights
    expected = np.sqrt(np.dot(w, (err**2).sum(axis=1)))
    assert res.formation_error[-1] == pytest.approx(expected, rel=1e-6)
    assert expected > 1e-4  # the curve is *not* an equilibrium of the chain: honest error


@pytest.mark.parametrize(
    ("curve", "leader"),
    [
        (ARC, "neumann"),
        (ARC, "robin"),
        (ARC, "dirichlet"),
        (modulated((0.5, 0.3), 0.4, 2.0, phase=(0.3, 1.0), diffusion=(D, D)), "neumann"),
        (hyperbolic(1.5, (0.2, 0.1), (0.3, -0.2), diffusion=(D, D)), "neumann"),
    ],
    ids=["arc-neumann", "arc-robin", "arc-dirichlet", "modulated", "hyperbolic"],
)
def test_steady_error_converges_at_second_order(curve, leader: str) -> None:
    """The chain's steady distance to the curve, y = −A_cl⁻¹ r, is O(h²): observed orders
    log₂(e_N/e_2N) within 0.1 of 2 (reference: the scheme's order; a wrong feed-forward —
    x̄'(1) for Neumann, x̄'(1) + R₁x̄(1) for Robin, x̄(1) for Dirichlet — gives O(1))."""
    errors = []
    for n in (20, 40, 80):
        kw: dict = {"leader_boundary": leader}
        if leader == "robin":
            from continuum_ctrl.terms import Boundary

            kw["leader_boundary"] = Boundary("robin", (0.5, 0.5), name="leader.boundary")
        gain = (0.0, 0.0) if leader == "dirichlet" else (K, K)
        if leader == "dirichlet":
            kw["disturbance_location"] = "distributed"
        net = ParabolicNetwork((D, D), gain, curve, anchor=curve.offset, **kw)
        ops = net.operators(n)
        r = net.chain_residual(n)
        y = spla.spsolve(ops.closed_loop_A(net.gain).tocsc(), -r)
        e = ops.split(y)
        errors.append(np.sqrt(np.dot(ops.weights, (e**2).sum(axis=1))))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    np.testing.assert_allclose(orders, 2.0, atol=0.1)


def test_arc_is_reached_within_1e_3_of_its_size() -> None:
    """Issue 7 acceptance. α = 2 rad, K = diag(8, 8): the Robin limit dμ₁(8)² ≈ 7.86 d
    exceeds Λ = α² d = 4 d on both axes, so the loop is stable; at N = 20 the settled error
    is O(h²) ≈ 3e-4 of the arc's size (reference: the issue's bound 1e-3)."""
    limit = ARC.proportional_limit((K, K))
    assert limit is not None and np.all(limit > np.diag(ARC.reaction))
    sc = Scenario.from_dict(
        {
            "network": {"n_agents": 20, "D": [D, D]},
            "anchor": {"fix": "move"},
            "leader": {"K": [K, K]},
            "formation": {"family": "arc", "radius": 1.0, "angle": 2.0},
            "disturbance": {"kind": "none"},
            "simulation": {"t_final": 80.0, "samples": 81},
        }
    )
    res = sc.simulate()
    assert res.formation_error[0] > 0.5  # starts far away (x₀ ~ N(0, 1))
    assert res.formation_error[-1] < 1e-3 * ARC.size()


def test_lines_skip_the_residual_and_stay_bit_identical() -> None:
    """A LinearFormation has no forcing (None), so the paper's simulation is unchanged bit
    for bit (reference: FormationNetwork's own simulation)."""
    from continuum_ctrl import FormationNetwork

    coeffs = [[0.0, 1.0], [0.0, 0.5]]
    wide = ParabolicNetwork((0.015, 0.015), (5.0, 8.0), coeffs)
    assert wide.chain_residual(10) is None
    t = np.linspace(0.0, 5.0, 11)
    x0 = gaussian_positions(10)
    a = simulate(wide, 10, t, x0=x0)
    b = simulate(FormationNetwork((0.015, 0.015), (5.0, 8.0), coeffs), 10, t, x0=x0)
    np.testing.assert_array_equal(a.positions, b.positions)


def test_curve_line_residual_is_rounding() -> None:
    """The family 'line' as a CurvedFormation: finite differences are exact on lines, so
    r = A x̄_h + E x̄(0) + B x̄'(1) vanishes to rounding (reference: exactness of the
    stencil on polynomials of degree 1)."""
    f = line([[0.3, 1.0], [-0.2, 0.5]], diffusion=(D, D))
    net = ParabolicNetwork((D, D), (K, K), f, anchor=f.offset)
    assert np.abs(net.chain_residual(10)).max() < 1e-12 * 2 * D * 10**2


def test_mismatched_terms_are_refused_naming_the_keys() -> None:
    with refused(ParameterError, "`network.reaction`", "'arc'"):
        ParabolicNetwork((D, D), (K, K), ARC, reaction=(0.1, 0.1))
    with refused(ParameterError, "`network.D`"):
        ParabolicNetwork((0.2, 0.2), (K, K), ARC)
    lam = 4.0 * D * np.eye(2)
    same = ParabolicNetwork((D, D), (K, K), ARC, reaction=lam, advection=(0.0, 0.0))
    np.testing.assert_array_equal(same.reaction, ARC.reaction)


def test_free_anchor_needs_the_curves_anchor_condition() -> None:
    """A free anchor (y_θ(0) = 0) holds x̄ only if x̄'(0) = 0: the arc from angle 0 has
    x̄'(0) = (0, αR) ≠ 0 and is refused at simulation; a hyperbola a cosh κθ has x̄'(0) = 0,
    is accepted and reached (reference: the anchor condition; error O(h²) as above)."""
    free = _network(anchor_boundary="neumann")
    with refused(ParameterError, "`formation.family`", "'neumann'"):
        simulate(free, 10, [0.0, 1.0], x0=np.zeros((11, 2)))
    cosh = hyperbolic(1.0, (0.5, 0.2), (0.0, 0.0), diffusion=(D, D))
    ok = ParabolicNetwork((D, D), (K, K), cosh, anchor_boundary="neumann")
    res = simulate(ok, 20, np.linspace(0.0, 200.0, 3), x0=np.zeros((21, 2)))
    assert res.formation_error[-1] < 1e-3 * cosh.size()


@pytest.mark.parametrize(
    ("formation", "fragments"),
    [
        ({"family": "circle"}, ("`formation.family`", "'arc'")),
        ({"family": "arc", "radius": 1.0}, ("`formation.family` = 'arc' needs",)),
        ({"family": "arc", "radius": 1.0, "angle": 2.0, "rate": 1}, ("`formation.rate`",)),
        ({"family": "arc", "radius": -1.0, "angle": 2.0}, ("`formation.radius`",)),
        (
            {"family": "arc", "radius": 1.0, "angle": 2.0, "coefficients": [[0, 1], [0, 1]]},
            ("`formation.coefficients`",),
        ),
        ({"radius": 1.0}, ("`formation.family`",)),
    ],
)
def test_bad_formation_keys_are_refused(formation: dict, fragments: tuple[str, ...]) -> None:
    with refused(ScenarioError, *fragments):
        Scenario.from_dict({"formation": formation})


def test_curve_scenario_round_trips_and_refuses_a_mismatched_reaction() -> None:
    data = {
        "network": {"D": [D, D]},
        "formation": {"family": "sinusoid", "amplitude": [0.5, 0.2], "frequency": 1.5},
    }
    sc = Scenario.from_dict(data)
    assert Scenario.from_dict(sc.to_dict()) == sc
    assert sc.to_dict()["formation"]["family"] == "sinusoid"
    np.testing.assert_allclose(sc.network.reaction, 1.5**2 * D * np.eye(2))
    with refused(ScenarioError, "`network.reaction`"):
        Scenario.from_dict({**data, "network": {"D": [D, D], "reaction": [0.0, 0.0]}})
    line_sc = Scenario.from_dict({"formation": {"family": "line"}})
    assert line_sc.to_dict() == Scenario().to_dict() | {"name": "scenario"}


def test_spectral_scheme_reaches_the_arc_to_rounding() -> None:
    """With Legendre–Gauss–Lobatto collocation the residual r is spectrally small, so the
    settled error falls faster than any power of 1/N (reference: spectral convergence of
    collocation on an analytic solution; at N = 12 below 1e-12, each step N → N + 2 gaining
    at least two digits)."""
    errs = []
    for n in (6, 8, 10, 12):
        sc = Scenario.from_dict(
            {
                "network": {"n_agents": n, "D": [1.0, 1.0], "scheme": "spectral"},
                "anchor": {"fix": "move"},
                "leader": {"K": [K, K]},
                "formation": {"family": "arc", "radius": 1.0, "angle": 2.0},
                "disturbance": {"kind": "none"},
                "simulation": {"t_final": 20.0, "samples": 3},
            }
        )
        errs.append(sc.simulate().formation_error[-1])
    assert errs[-1] < 1e-12
    assert all(b < 1e-2 * a for a, b in itertools.pairwise(errs))


def test_certify_says_why_a_curve_is_not_simulated() -> None:
    """A free anchor the arc does not satisfy: certify still runs (error dynamics) and the
    claim says why the formation was not simulated (holds = None)."""
    sc = Scenario.from_dict(
        {
            "network": {"n_agents": 10, "D": [1.0, 1.0]},
            "anchor": {"boundary": "neumann"},
            "leader": {"K": [K, K]},
            "formation": {"family": "arc", "radius": 1.0, "angle": 1.0},
        }
    )
    cert = sc.certify()
    claim = cert.to_dict()["theorems"][-1]
    assert claim["holds"] is None and "`formation.family`" in claim["evidence"]
