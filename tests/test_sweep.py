r"""Parameter sweeps (``continuum_ctrl.sweep``): grids, executors, CSV/JSON and the map.

References: DESIGN.md §2 — for diagonal D and K each axis is the scalar chain, stable
exactly when k > −1, with ‖w → leader error‖∞ = 1/(1 + k) (the chain's DC profile is
exact) — and the dense eigenvalues of the closed loop for the decay rate. Serial, process
and Dask runs must give the same records (the evaluation is deterministic).
"""

from __future__ import annotations

import concurrent.futures as cf
import csv
import json
from pathlib import Path

import numpy as np
import pytest
from _refusal import refused

import continuum_ctrl.analysis.gains as gains_module
from continuum_ctrl import FormationNetwork, Scenario
from continuum_ctrl.analysis.spectrum import closed_loop_spectrum
from continuum_ctrl.errors import ParameterError
from continuum_ctrl.sweep import (
    DEFAULT_METRICS,
    METRICS,
    SweepResult,
    run_sweep_from_scenario,
    sweep,
)

K_AXIS = (-1.5, 0.5, 4.0)  # one unstable value (k < −1), two stable ones
SCENARIO = Scenario(n_agents=10)


def _without_time(result: SweepResult) -> list[dict[str, object]]:
    return [{k: v for k, v in r.items() if k != "seconds"} for r in result.records]


def test_serial_grid_matches_the_analytic_stability_region() -> None:
    r"""3 × 3 diagonal-K grid: stable ⇔ k1, k2 > −1; H∞ = 1/(1 + min k); certificates agree.

    Reference: DESIGN.md §2 (per-axis stability k > −1 and ‖G‖∞ = G(0) = 1/(1+k), exact on
    the chain's DC profile); decay rate against the dense eigenvalues (``method="dense"``);
    the natural certificate proves stability exactly when λmin(K + Kᵀ) = 2 min k > −2, and
    its leader bound is 1/(1 + min k) (``test_large``).
    """
    res = sweep(SCENARIO, gains=(K_AXIS, K_AXIS), metrics=METRICS, executor="serial")
    assert res.shape == (1, 1, 3, 3)
    assert res.errors == []
    k1, k2 = np.meshgrid(K_AXIS, K_AXIS, indexing="ij")
    expected_stable = (k1 > -1) & (k2 > -1)
    np.testing.assert_array_equal(res.grid("stable") == 1.0, expected_stable)
    np.testing.assert_array_equal(res.grid("certified_stable") == 1.0, expected_stable)
    kmin = np.minimum(k1, k2)
    hinf = res.grid("hinf_leader")
    np.testing.assert_allclose(hinf[expected_stable], 1.0 / (1.0 + kmin[expected_stable]), 1e-9)
    assert np.all(np.isinf(hinf[~expected_stable]))
    gamma = res.grid("gamma_leader")
    assert np.all(gamma[expected_stable] >= hinf[expected_stable])
    np.testing.assert_allclose(gamma[expected_stable], hinf[expected_stable], rtol=1e-9)
    assert np.all(np.isnan(gamma[~expected_stable]))
    decay = res.grid("decay_rate")
    for i, j in np.ndindex(3, 3):
        net = FormationNetwork(SCENARIO.network.diffusion, (K_AXIS[i], K_AXIS[j]))
        ref = closed_loop_spectrum(net, 10, method="dense").decay_rate
        assert decay[i, j] == pytest.approx(ref, rel=1e-9)
    assert np.all(res.grid("certified_decay_rate")[expected_stable] <= decay[expected_stable])


def test_process_pool_and_default_executor_give_the_serial_records() -> None:
    """A caller's ProcessPoolExecutor and the default (spawned pool) reproduce serial.

    Reference: the serial run of the same grid (deterministic arithmetic in each process).
    """
    serial = sweep(SCENARIO, gains=(K_AXIS, K_AXIS), executor="serial")
    with cf.ProcessPoolExecutor(max_workers=2) as pool:
        given = sweep(SCENARIO, gains=(K_AXIS, K_AXIS), executor=pool, chunksize=2)
    default = sweep(SCENARIO, gains=(K_AXIS, K_AXIS))
    assert _without_time(given) == _without_time(serial)
    assert _without_time(default) == _without_time(serial)
    assert given.executor == "ProcessPoolExecutor"
    assert default.executor.startswith("ProcessPoolExecutor(max_workers=2")
    assert serial.metrics == DEFAULT_METRICS


def test_dask_local_cluster_gives_the_serial_records() -> None:
    """Dask's concurrent.futures executor on an in-process local cluster.

    Reference: the serial run. Skipped without the optional ``dask`` extra.
    """
    distributed = pytest.importorskip("dask.distributed")
    serial = sweep(SCENARIO, gains=(K_AXIS, K_AXIS), executor="serial")
    with distributed.Client(processes=False, n_workers=1, threads_per_worker=2) as client:
        result = sweep(SCENARIO, gains=(K_AXIS, K_AXIS), executor=client.get_executor())
    assert _without_time(result) == _without_time(serial)


def test_sweep_files_csv_json_png(tmp_path: Path) -> None:
    """run_sweep_from_scenario writes sweep.csv, sweep.json (strict JSON) and sweep.png.

    Reference: the records of the returned result (one CSV row and one JSON point each;
    unstable points have H∞ = inf, written "inf" in CSV and null in JSON with stable=false).
    """
    scenario = tmp_path / "s.toml"
    scenario.write_text("[network]\nn_agents = 8\n[leader]\nK = [5.0, 8.0]\n")
    out = tmp_path / "out"
    res = run_sweep_from_scenario(
        scenario, k1=list(K_AXIS), k2=list(K_AXIS), out_dir=out, executor="serial"
    )
    assert {p.name for p in out.iterdir()} == {"sweep.csv", "sweep.json", "sweep.png"}
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    assert len(rows) == 9
    assert rows[0]["K11"] == "-1.5" and rows[0]["stable"] == "false"
    assert rows[0]["hinf_leader"] == "inf"
    assert rows[8]["stable"] == "true"
    assert float(rows[8]["hinf_leader"]) == pytest.approx(0.2, rel=1e-9)
    data = json.loads((out / "sweep.json").read_text())
    assert data["axes"]["k1"] == list(K_AXIS) and data["shape"] == [1, 1, 3, 3]
    assert data["scenario"] == "s" and len(data["points"]) == 9
    assert data["points"][0]["hinf_leader"] is None and data["points"][0]["stable"] is False
    assert res.to_dict()["points"][8]["hinf_leader"] == pytest.approx(0.2, rel=1e-9)
    assert (out / "sweep.png").stat().st_size > 1000


def test_gain_list_diffusions_and_sizes() -> None:
    """A list of gains × two D × two N: flat order (D, N, gain), per-point N and D recorded.

    Reference: DESIGN.md §2 — the leader channel's H∞ is 1/(1 + k_min) for diagonal K,
    independent of D and N; the rotating gain [[1, 4], [−4, 1]] (complex slow modes) is
    stable (its symmetric part is I, λmin(K + Kᵀ) = 2 > −2).
    """
    gains = [[5.0, 8.0], [[1.0, 4.0], [-4.0, 1.0]]]
    ds = [[0.015, 0.015], [[0.02, 0.005], [0.005, 0.01]]]
    res = sweep(SCENARIO, gains=gains, diffusions=ds, n_agents=[6, 12], executor="serial")
    assert res.shape == (2, 2, 2)
    assert [r["n_agents"] for r in res.records] == [6, 6, 12, 12] * 2
    assert res.records[4]["D"] == [[0.02, 0.005], [0.005, 0.01]]
    assert all(r["stable"] for r in res.records)
    for r in res.records[::2]:
        assert r["hinf_leader"] == pytest.approx(1.0 / 6.0, rel=1e-9)
    assert {r["decay_method"] for r in res.records} == {"self-adjoint (banded Cholesky)", "dense"}


def test_a_failing_point_is_recorded_not_raised(monkeypatch: pytest.MonkeyPatch) -> None:
    """An exception at one point becomes that record's ``error``; the others are evaluated.

    Reference: STYLE.md §5 (failure comes back as data).
    """
    real = gains_module.hinf_norm

    def flaky(network: FormationNetwork, n_agents: int, **kw: object) -> object:
        if network.gain[0, 0] == 0.5:
            raise RuntimeError("solver did not converge")
        return real(network, n_agents, **kw)  # type: ignore[arg-type]

    monkeypatch.setattr(gains_module, "hinf_norm", flaky)
    res = sweep(SCENARIO, gains=(K_AXIS, (4.0,)), executor="serial")
    assert [bool(r["error"]) for r in res.records] == [False, True, False]
    assert "RuntimeError: solver did not converge" in res.records[1]["error"]
    assert res.records[2]["hinf_leader"] == pytest.approx(1.0 / 5.0, rel=1e-9)


def test_plot_returns_axes_for_both_grid_kinds() -> None:
    """plot() draws on the given Axes (axis grid: mesh + k = −1 lines; list: scatter)."""
    import matplotlib.pyplot as plt

    res = sweep(SCENARIO, gains=(K_AXIS, K_AXIS), executor="serial")
    _, ax = plt.subplots()
    assert res.plot(ax) is ax
    assert "hinf_leader" in ax.get_title()
    assert len(ax.lines) >= 2
    listed = sweep(SCENARIO, gains=[[5.0, 8.0], [-2.0, 1.0]], executor="serial")
    ax2 = listed.plot(metric="decay_rate")
    assert ax2.get_xlabel() == "K11"


def test_sweep_arguments_refused() -> None:
    """Bad gains, metrics, sizes and executors are refused naming the argument."""
    with refused(ParameterError, "`gains`"):
        sweep(SCENARIO, gains=((1.0, 2.0),), executor="serial")
    with refused(ParameterError, "`gains[1]`"):
        sweep(SCENARIO, gains=((1.0,), (np.nan,)), executor="serial")
    with refused(ParameterError, "`metrics`", "hinf"):
        sweep(SCENARIO, metrics=("hinf",), executor="serial")
    with refused(ParameterError, "`n_agents`"):
        sweep(SCENARIO, n_agents=[10, 1.5], executor="serial")  # type: ignore[list-item]
    with refused(ParameterError, "`executor`"):
        sweep(SCENARIO, executor="threads")
    with refused(ParameterError, "`diffusions[0]`"):
        sweep(SCENARIO, diffusions=[[-1.0, 1.0]], executor="serial")
    with refused(ParameterError, "`chunksize`"):
        sweep(SCENARIO, executor="serial", chunksize=0)


def test_reaction_sweep_follows_the_robin_limit() -> None:
    """Λ = λI, D = dI, Neumann leader under the proportional law: each axis is the Robin
    problem with eigenvalues λ − dμ², tan μ = −μ/k (DESIGN §2 with the reaction shift), so
    the PDE loop is stable iff λ < dμ₁(k)² for both axes. λ = 0.1, d = 0.015: dμ₁² is
    0.037 (k = 0), 0.079 (k = 2), 0.123 (k = 8), 0.137 (k = 20), so exactly k1, k2 ∈ {8, 20}
    are stable. Decay rate: min_j dμ₁(k_j)² − λ, matched by the chain at N = 40 to its O(h²)
    error (≈ (μh)²/12·dμ² ≈ 5e-5 here, i.e. 1e-2 relative at the smallest margin)."""
    from continuum_ctrl.analysis.robin import robin_eigenvalues

    d, lam, axis = 0.015, 0.1, (0.0, 2.0, 8.0, 20.0)
    sc = Scenario(network=FormationNetwork([d, d], [5.0, 8.0]), n_agents=40)
    res = sweep(sc, gains=(axis, axis), reactions=[[lam, lam]], executor="serial")
    assert res.reactions == (((lam, 0.0), (0.0, lam)),)
    limit = {k: -robin_eigenvalues(d, k, 1)[0] for k in axis}
    k1, k2 = np.meshgrid(axis, axis, indexing="ij")
    expected = np.vectorize(lambda a, b: limit[a] > lam and limit[b] > lam)(k1, k2)
    np.testing.assert_array_equal(res.grid("stable") == 1.0, expected)
    pde_rate = np.vectorize(lambda a, b: min(limit[a], limit[b]) - lam)(k1, k2)
    np.testing.assert_allclose(res.grid("decay_rate"), pde_rate, rtol=1e-2, atol=1e-4)
    assert res.to_dict()["axes"]["reaction"] == [[[lam, 0.0], [0.0, lam]]]


def test_general_scenario_sweep_keeps_its_ends_and_outputs() -> None:
    """examples/dirichlet_leader.toml (Dirichlet at both ends, distributed w, only the
    formation-error output) swept over Λ: Dirichlet–Dirichlet reaction–diffusion is stable
    iff λ < dπ² = 0.148 (closed form, issue 6), there is no leader-error channel, and at the
    scenario's own Λ the point's H∞ is the scenario's certified H∞ (same network rebuilt)."""
    path = Path(__file__).resolve().parent.parent / "examples" / "dirichlet_leader.toml"
    sc = Scenario.from_toml(path)
    metrics = ("stable", "hinf_leader", "hinf_formation")
    res = sweep(
        sc,
        gains=([0.0], [0.0]),
        reactions=[[0.0, 0.0], [0.1, 0.1], [0.2, 0.2]],
        metrics=metrics,
        executor="serial",
    )
    assert [r["stable"] for r in res.records] == [True, True, False]
    assert all(r["hinf_leader"] is None for r in res.records)
    cert = sc.certify(simulate=False)
    assert res.records[0]["hinf_formation"] == pytest.approx(
        cert.gains["w->formation_error"].hinf, rel=1e-12
    )


def test_bad_reactions_are_refused() -> None:
    with refused(ParameterError, "`reactions"):
        sweep(Scenario(), gains=([1.0], [1.0]), reactions=[[1.0, 2.0, 3.0]], executor="serial")
    with refused(ParameterError, "`reactions`"):
        sweep(Scenario(), gains=([1.0], [1.0]), reactions=[], executor="serial")


def test_axes_a_scenario_cannot_take_are_refused_before_any_work() -> None:
    """An arc is an equilibrium only with its own Λ = α²D (curves.py), so a Λ axis with
    another value cannot be swept: refused once, naming the key, instead of a map of
    failed points."""
    path = Path(__file__).resolve().parent.parent / "examples" / "arc.toml"
    sc = Scenario.from_toml(path)
    with refused(ParameterError, "`network.reaction`", "arc"):
        sweep(sc, gains=([8.0], [8.0]), reactions=[[1.0, 1.0]], executor="serial")
