r"""python-control plants of the chain (DESIGN.md §4) against exact references.

References: the chain's exact steady state on straight lines (derived below), the
continuum transfer function of §2 (convergence order 2), and the hand-built sparse
closed loop compared with python-control's ``interconnect``.
"""

from __future__ import annotations

from pathlib import Path

import control
import numpy as np
import pytest
from numpy.typing import ArrayLike

import continuum_ctrl as cc
from continuum_ctrl import FormationNetwork, Scenario
from continuum_ctrl.discretize import ChainOperators
from continuum_ctrl.errors import DenseSizeError
from continuum_ctrl.plant import (
    closed_loop,
    interconnected_closed_loop,
    open_loop,
)

D_FULL = np.array([[0.02, 0.005], [0.005, 0.01]])
K_FULL = np.array([[2.0, 0.5], [-0.3, 1.0]])
EPS = np.finfo(float).eps


def _labels(prefix: str, count: int) -> list[str]:
    return [f"{prefix}[{i}]" for i in range(count)]


@pytest.mark.parametrize("n", [2, 10])
def test_open_loop_signal_names(n: int) -> None:
    """Open loop: inputs exactly u[0], u[1], w[0], w[1]; outputs leader_error[0..1], z[0..2N−1].

    Reference: DESIGN.md §4 (separate, named leader and disturbance channels).
    """
    sys = Scenario(n_agents=n).plant()
    assert isinstance(sys, control.StateSpace)
    assert sys.input_labels == ["u[0]", "u[1]", "w[0]", "w[1]"]
    assert sys.output_labels == _labels("leader_error", 2) + _labels("z", 2 * n)
    assert sys.nstates == 2 * n
    agents = Scenario(n_agents=n).plant(outputs=("leader_error", "z", "agents"))
    assert agents.output_labels[-2 * n :] == _labels("agent_error", 2 * n)


@pytest.mark.parametrize("n", [2, 10])
def test_closed_loop_signal_names(n: int) -> None:
    """Closed loop (interconnect and sparse): inputs w[0], w[1]; outputs leader_error, z.

    Reference: DESIGN.md §4; the leader law consumes u, so only w is left as an input.
    """
    expected = _labels("leader_error", 2) + _labels("z", 2 * n)
    sc = Scenario(n_agents=n)
    ic = sc.closed_loop()
    assert ic.input_labels == ["w[0]", "w[1]"]
    assert ic.output_labels == expected
    sparse = sc.sparse_closed_loop()
    assert list(sparse.input_labels) == ["w[0]", "w[1]"]
    assert list(sparse.output_labels) == expected


def test_u_and_w_share_the_boundary_column() -> None:
    """The open-loop B is [B_w, B_w]: u and w enter only as the sum u + w.

    Reference: the boundary condition x_θ(1) = u + w (§1) — the ghost node sees only the
    total flux — so the u and w columns are identical, B = D ⊗ (2/h) e_N.
    """
    ops = ChainOperators(7, D_FULL)
    ol = open_loop(FormationNetwork(D_FULL, K_FULL), 7)
    np.testing.assert_array_equal(ol.B[:, :2], ol.B[:, 2:])
    np.testing.assert_array_equal(ol.B[:, :2], ops.B)
    np.testing.assert_array_equal(ol.A.toarray(), ops.A.toarray())


@pytest.mark.parametrize(
    "outputs",
    [("leader_error", "z"), ("z",), ("leader_error",), ("leader_error", "agents"), ("agents",)],
)
@pytest.mark.parametrize("n", [3, 25])
def test_interconnect_equals_sparse_closed_loop(n: int, outputs: tuple[str, ...]) -> None:
    """control.interconnect(plant, leader law) = sparse plant.closed_loop, every output group.

    Reference: interconnecting a linear plant with the static gain u = −K·leader_error is
    exact algebra: A_cl = A − B_u K C_leader, B_cl = B_w, same C and D. The two constructions
    are independent (python-control's interconnection vs. the package's sparse rank-2
    update), so they must agree to rounding (8ε relative), with the same signal names.
    """
    net = FormationNetwork(D_FULL, K_FULL)
    ic = interconnected_closed_loop(net, n, outputs=outputs)
    ref = closed_loop(net, n, outputs=outputs)
    assert ic.input_labels == list(ref.input_labels)
    assert ic.output_labels == list(ref.output_labels)
    assert ic.state_labels == list(ref.state_labels)
    for name, dense in (
        ("A", ref.A.toarray()),
        ("B", ref.B),
        ("C", ref.C.toarray()),
        ("D", ref.D),
    ):
        got = np.asarray(getattr(ic, name))
        assert got.shape == dense.shape, name
        scale = max(1.0, float(np.abs(dense).max()))
        np.testing.assert_allclose(got, dense, rtol=0, atol=8 * EPS * scale)


@pytest.mark.parametrize(
    ("diffusion", "gain"),
    [
        ([0.015, 0.015], [5.0, 8.0]),
        (D_FULL, K_FULL),
        ([[0.3, -0.1], [-0.1, 0.05]], [[0.5, -2.0], [1.0, 3.0]]),
    ],
)
@pytest.mark.parametrize("n", [2, 10, 60])
def test_dc_gain_is_inverse_of_i_plus_k(n: int, diffusion: ArrayLike, gain: ArrayLike) -> None:
    r"""DC gain w → leader_error = (I + K)⁻¹ exactly, w → z = (W^{1/2}θ) ⊗ (I + K)⁻¹.

    Reference (the chain's exact steady state): for constant w̄ try y_i = θ_i c. The chain
    is exact on straight lines (interior second differences vanish; the ghost row gives
    D(2θ_{N−1} − 2θ_N)c/h² + (2/h)D·flux = (2/h)D(flux − c)), so A y + B(U + w̄) = 0 iff the
    boundary flux U + w̄ = −K y_N + w̄ = −K c + w̄ equals c, i.e. (I + K)c = w̄. Hence
    y = θ (I + K)⁻¹ w̄ for every N and every SPD D, and −C A_cl⁻¹ B = (I + K)⁻¹ on the leader
    rows. Computed with ``control.dcgain`` on the interconnected python-control model; the
    tolerance 1e-10 allows for cond(A_cl) ~ N²·‖D‖/λmin(D).
    """
    net = FormationNetwork(diffusion, gain)
    sys = interconnected_closed_loop(net, n)
    g = np.asarray(control.dcgain(sys))
    k = net.gain
    inv = np.linalg.inv(np.eye(2) + k)
    np.testing.assert_allclose(g[:2], inv, rtol=0, atol=1e-10 * np.abs(inv).max())
    ops = ChainOperators(n, net.diffusion)
    z_ss = ops.C_z @ np.vstack([np.kron(np.eye(2)[a], ops.chain.theta) for a in range(2)]).T
    np.testing.assert_allclose(g[2:], z_ss @ inv, rtol=0, atol=1e-10 * np.abs(inv).max())


@pytest.mark.parametrize("n", [3, 40])
def test_z_output_gives_trapezoid_l2_norm(n: int) -> None:
    """|z|² = Σ_i W_i |y_i|² for the plant's z rows (W the trapezoid weights h·(1,…,1,½)).

    Reference: the weighted sum computed directly from a random state, agent by agent.
    """
    sys = Scenario(n_agents=n).plant()
    c = np.asarray(sys.C)
    rows = [i for i, lab in enumerate(sys.output_labels) if lab.startswith("z[")]
    y = np.random.default_rng(n).standard_normal(2 * n)
    h = 1.0 / n
    weights = np.full(n, h)
    weights[-1] = h / 2
    direct = np.sum(weights * (y[:n] ** 2 + y[n:] ** 2))
    assert np.sum((c[rows] @ y) ** 2) == pytest.approx(direct, rel=1e-13)
    lead = [i for i, lab in enumerate(sys.output_labels) if lab.startswith("leader_error[")]
    np.testing.assert_array_equal(c[lead] @ y, [y[n - 1], y[2 * n - 1]])


def _g_continuum(s: complex, d: float, k: float) -> complex:
    q = np.sqrt(s / d)
    return complex(np.sinh(q) / (q * np.cosh(q) + k * np.sinh(q)))


@pytest.mark.parametrize("omega", [0.01, 0.3, 2.0])
def test_frequency_response_converges_to_continuum(omega: float) -> None:
    r"""Chain w → leader_error at s = jω converges to G(s) = sinh q/(q cosh q + k sinh q), order 2.

    Reference: §2, q = √(s/d): the solution of s ŷ = d ŷ'' with ŷ(0) = 0,
    ŷ'(1) = −k ŷ(1) + ŵ is ŷ = ŵ sinh(qθ)/(q cosh q + k sinh q). Diagonal D, K decouple the
    axes (off-diagonal responses exactly 0). The chain is second order, so the observed
    order log₂(|H_N − G|/|H_2N − G|) for N = 20, 40, 80 is 2 (±0.03). Evaluated with the
    python-control model's own ``sys(s)``.
    """
    d1, d2, k1, k2 = 0.015, 0.04, 5.0, 0.5
    net = FormationNetwork([d1, d2], [k1, k2])
    errs = []
    for n in (20, 40, 80):
        sys = interconnected_closed_loop(net, n, outputs=("leader_error",))
        h = np.asarray(sys(1j * omega))
        assert abs(h[0, 1]) == 0 and abs(h[1, 0]) == 0
        errs.append(
            [
                abs(h[0, 0] - _g_continuum(1j * omega, d1, k1)),
                abs(h[1, 1] - _g_continuum(1j * omega, d2, k2)),
            ]
        )
    e = np.array(errs)
    orders = np.log2(e[:-1] / e[1:])
    np.testing.assert_allclose(orders, 2.0, atol=0.03)


def test_dense_size_error_is_clear() -> None:
    """DenseSizeError (a MemoryError) when the dense model would exceed max_dense_bytes.

    Reference: the dense model needs 8(n² + nm + pn + pm) bytes; for N = 50 with the
    default outputs (n = 100 states, m = 4 inputs, p = 102 outputs) that is 8·20 608 bytes
    — a ceiling of 100 kB passes and 10 kB must be refused, naming the argument and the
    sparse alternative.
    """
    sc = Scenario(n_agents=50)
    sparse = sc.sparse_plant()
    assert sparse.dense_bytes() == 8 * (100 * 100 + 100 * 4 + 102 * 100 + 102 * 4)
    sc.plant(max_dense_bytes=200_000)
    for build in (sc.plant, sc.closed_loop, sparse.to_statespace):
        with pytest.raises(DenseSizeError, match="max_dense_bytes") as info:
            build(max_dense_bytes=10_000)
        assert isinstance(info.value, MemoryError)
        assert "100 states" in str(info.value)
        assert "sparse" in str(info.value)


@pytest.mark.parametrize("name", ["reaction", "distributed_integral", "dirichlet_leader"])
def test_general_plants_interconnect_and_dc_gain(name: str) -> None:
    r"""Reference: the interconnection of plant and leader law is exact (equals the sparse
    closed loop to rounding); and python-control's DC gain of the integral channel is the
    chain's exact value (4 + k)/(12d(1 + k)) − h²/(12d) (trapezoid rule on the exact nodal
    quadratic of d y'' + 1 = 0, y(0) = 0, y'(1) = −k y(1); see tests/test_general_gains.py)."""
    path = Path(__file__).resolve().parent.parent / "examples" / f"{name}.toml"
    sc = cc.Scenario.from_toml(path)
    loop = sc.closed_loop()
    sparse = sc.sparse_closed_loop()
    np.testing.assert_allclose(loop.A, sparse.A.toarray(), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(loop.B, sparse.B)
    assert list(loop.input_labels) == ["w[0]", "w[1]"]
    plant = sc.plant()
    assert list(plant.input_labels) == ["u[0]", "u[1]", "w[0]", "w[1]"]
    if name == "distributed_integral":
        idx = [loop.output_labels.index(f"mean_error[{j}]") for j in range(2)]
        dc = np.asarray(control.dcgain(loop))[idx]
        h, d = 1.0 / sc.n_agents, 0.015
        ref = [(4 + k) / (12 * d * (1 + k)) - h**2 / (12 * d) for k in (5.0, 8.0)]
        np.testing.assert_allclose(np.diag(dc), ref, rtol=1e-10)
        assert abs(dc[0, 1]) < 1e-10 and abs(dc[1, 0]) < 1e-10
    if name == "dirichlet_leader":
        assert not any(lab.startswith("leader_error") for lab in loop.output_labels)
