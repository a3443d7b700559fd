"""Bad input through the Python API is refused with a clear error naming the parameter.

Acceptance criterion: "Bad input gets a clear error naming the parameter, never a traceback
from deep inside numpy". Every case of the catalogue below checks, through
:func:`_refusal.refused`, that

- the exception class is ours (``continuum_ctrl.errors``; they subclass ``ValueError`` /
  ``MemoryError``, so ``except ValueError`` keeps working),
- it was raised by a frame inside the ``continuum_ctrl`` package (our validation, not an
  error escaping from numpy/scipy),
- the message names the parameter (e.g. ``"`x0`"``) and says what is wrong.

Scenario files and mappings have their own catalogue in ``test_scenario.py``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from _refusal import refused

import continuum_ctrl as cc
from continuum_ctrl.errors import (
    ContinuumCtrlError,
    DenseSizeError,
    ParameterError,
    ScenarioError,
    SimulationError,
)
from continuum_ctrl.scenario import PAPER_FORMATION

N = 10
T = np.linspace(0.0, 1.0, 11)
X0 = np.zeros((N, 2))


def _net(**kw: Any) -> cc.FormationNetwork:
    args: dict[str, Any] = {"diffusion": [0.015, 0.015], "gain": [5.0, 8.0]}
    args.update(kw)
    formation = args.pop("formation", PAPER_FORMATION)
    return cc.FormationNetwork(args.pop("diffusion"), args.pop("gain"), formation, **args)


NET = _net()


def _sim(**kw: Any) -> cc.SimulationResult:
    """simulate() on the paper's network, N = 10, t in [0, 1], with keywords replaced."""
    args: dict[str, Any] = {"network": NET, "n_agents": N, "time": T, "x0": X0}
    args.update(kw)
    return cc.simulate(args.pop("network"), args.pop("n_agents"), args.pop("time"), **args)


def _nan_after_half(t: float) -> list[float]:
    return [float("nan") if t > 0.5 else 0.0, 0.0]


def _nan_between_outputs(t: float) -> list[float]:
    # finite at every output time k/10, NaN strictly between 0 and 0.1 (an integrator stage)
    return [float("nan") if 0.0 < t < 0.1 else 1.0, 0.0]


def _raises_type_error(t: Any) -> Any:
    raise TypeError("w cannot take this argument")



NETWORK_CASES = [
    pytest.param(
        lambda: _net(diffusion=[[1.0, 0.5], [0.0, 1.0]]),
        ParameterError,
        ("`diffusion`", "symmetric"),
        id="D-not-symmetric",
    ),
    pytest.param(
        lambda: _net(diffusion=[[1.0, 2.0], [2.0, 1.0]]),
        ParameterError,
        ("`diffusion`", "positive definite"),
        id="D-indefinite",
    ),
    pytest.param(
        lambda: _net(diffusion=[0.015, 0.0]),
        ParameterError,
        ("`diffusion`", "positive definite"),
        id="D-singular",
    ),
    pytest.param(
        lambda: _net(diffusion=[-0.015, -0.015]),
        ParameterError,
        ("`diffusion`", "positive definite"),
        id="D-negative",
    ),
    pytest.param(
        lambda: _net(diffusion=[np.nan, 0.015]),
        ParameterError,
        ("`diffusion`", "finite"),
        id="D-nan",
    ),
    pytest.param(
        lambda: _net(diffusion=[[np.inf, 0.0], [0.0, 1.0]]),
        ParameterError,
        ("`diffusion`", "finite"),
        id="D-inf",
    ),
    pytest.param(
        lambda: _net(diffusion=np.eye(3)),
        ParameterError,
        ("`diffusion`", "2x2", "(3, 3)"),
        id="D-3x3",
    ),
    pytest.param(
        lambda: _net(diffusion=0.015),
        ParameterError,
        ("`diffusion`", "shape ()"),
        id="D-scalar",
    ),
    pytest.param(
        lambda: _net(diffusion="0.015"),
        ParameterError,
        ("`diffusion`", "numeric"),
        id="D-string",
    ),
    pytest.param(
        lambda: _net(diffusion=None),
        ParameterError,
        ("`diffusion`", "numeric"),
        id="D-None",
    ),
    pytest.param(
        lambda: _net(diffusion=[[1.0, 0.0], [0.0]]),
        ParameterError,
        ("`diffusion`", "numeric"),
        id="D-ragged",
    ),
    pytest.param(
        lambda: _net(diffusion=[1j, 1.0]),
        ParameterError,
        ("`diffusion`", "real", "complex"),
        id="D-complex",
    ),
    pytest.param(
        lambda: _net(gain=np.ones(3)),
        ParameterError,
        ("`gain`", "2x2", "(3,)"),
        id="K-wrong-shape",
    ),
    pytest.param(
        lambda: _net(gain=[[5.0, np.nan], [0.0, 8.0]]),
        ParameterError,
        ("`gain`", "finite"),
        id="K-nan",
    ),
    pytest.param(
        lambda: _net(anchor=[0.0, 0.0, 0.0]),
        ParameterError,
        ("`anchor`", "2 entries"),
        id="anchor-3-entries",
    ),
    pytest.param(
        lambda: _net(anchor=[np.inf, 0.0]),
        ParameterError,
        ("`anchor`", "finite"),
        id="anchor-inf",
    ),
    pytest.param(
        lambda: _net(formation=[0.0, 1.0, 0.5]),
        ParameterError,
        ("`coefficients`", "2x2", "(3,)"),
        id="formation-wrong-shape",
    ),
    pytest.param(
        lambda: _net(formation="line"),
        ParameterError,
        ("`coefficients`", "numeric"),
        id="formation-string",
    ),
    pytest.param(
        lambda: cc.ProportionalLeader([5.0, 8.0], formation=[[0, 1], [0, 1]]),
        ParameterError,
        ("`formation`", "LinearFormation"),
        id="leader-formation-not-object",
    ),
]

CHAIN_CASES = [
    pytest.param(1, ("`n_agents`", ">= 2", "got 1"), id="N=1"),
    pytest.param(0, ("`n_agents`", ">= 2", "got 0"), id="N=0"),
    pytest.param(-5, ("`n_agents`", ">= 2", "got -5"), id="N=-5"),
    pytest.param(2.5, ("`n_agents`", "integer", "2.5"), id="N=2.5"),
    pytest.param(float("nan"), ("`n_agents`", "integer"), id="N=nan"),
    pytest.param(True, ("`n_agents`", "integer", "True"), id="N=True"),
    pytest.param("10", ("`n_agents`", "integer", "'10'"), id="N='10'"),
    pytest.param(None, ("`n_agents`", "integer"), id="N=None"),
    pytest.param([10], ("`n_agents`", "integer"), id="N=[10]"),
    pytest.param(10**12, ("`n_agents`", "too large", "GiB"), id="N=10**12"),
    pytest.param(1e12, ("`n_agents`", "too large", "GiB"), id="N=1e12-float"),
]

SIMULATE_CASES = [
    pytest.param(
        lambda: cc.simulate("network", N, T, x0=X0),
        ParameterError,
        ("`network`", "FormationNetwork"),
        id="network-not-object",
    ),
    pytest.param(
        lambda: _sim(n_agents=1),
        ParameterError,
        ("`n_agents`", ">= 2"),
        id="n_agents-1",
    ),
    pytest.param(
        lambda: _sim(time=[0.0, 1.0, 1.0, 2.0]),
        ParameterError,
        ("`time`", "strictly increasing", "time[2]"),
        id="time-repeated",
    ),
    pytest.param(
        lambda: _sim(time=[0.0, 2.0, 1.0]),
        ParameterError,
        ("`time`", "strictly increasing"),
        id="time-decreasing",
    ),
    pytest.param(
        lambda: _sim(time=[0.0, np.nan, 2.0]),
        ParameterError,
        ("`time`", "finite"),
        id="time-nan",
    ),
    pytest.param(
        lambda: _sim(time=np.zeros((2, 3))),
        ParameterError,
        ("`time`", "1-D", "(2, 3)"),
        id="time-2d",
    ),
    pytest.param(
        lambda: _sim(time=[0.0]),
        ParameterError,
        ("`time`", "at least 2"),
        id="time-single",
    ),
    pytest.param(
        lambda: _sim(time=5.0),
        ParameterError,
        ("`time`", "at least 2"),
        id="time-scalar",
    ),
    pytest.param(
        lambda: _sim(time="0:40"),
        ParameterError,
        ("`time`", "numeric"),
        id="time-string",
    ),
    pytest.param(
        lambda: _sim(x0=np.zeros((N - 1, 2))),
        ParameterError,
        ("`x0`", "(10, 2)", "(9, 2)"),
        id="x0-too-few-agents",
    ),
    pytest.param(
        lambda: _sim(x0=np.zeros((2, N))),
        ParameterError,
        ("`x0`", "(10, 2)", "(2, 10)"),
        id="x0-transposed",
    ),
    pytest.param(
        lambda: _sim(x0=np.full((N, 2), np.nan)),
        ParameterError,
        ("`x0`", "finite"),
        id="x0-nan",
    ),
    pytest.param(
        lambda: _sim(x0=None),
        ParameterError,
        ("`x0`", "numeric"),
        id="x0-None",
    ),
    pytest.param(
        lambda: _sim(disturbance=lambda t: np.ones(3)),
        ParameterError,
        ("`disturbance`", "2 values", "(3,)"),
        id="w-returns-shape-3",
    ),
    pytest.param(
        lambda: _sim(disturbance=lambda t: None),
        ParameterError,
        ("`disturbance`", "2 values"),
        id="w-returns-None",
    ),
    pytest.param(
        lambda: _sim(disturbance=_nan_after_half),
        ParameterError,
        ("`disturbance`", "non-finite", "t=0.6"),
        id="w-nan-at-output-time",
    ),
    pytest.param(
        lambda: _sim(disturbance=_nan_between_outputs),
        ParameterError,
        ("`disturbance`", "non-finite"),
        id="w-nan-between-outputs-exact",
    ),
    pytest.param(
        lambda: _sim(disturbance=_nan_between_outputs, method="radau"),
        ParameterError,
        ("`disturbance`", "non-finite"),
        id="w-nan-between-outputs-radau",
    ),
    pytest.param(
        lambda: _sim(disturbance=_raises_type_error),
        ParameterError,
        ("`disturbance`", "could not be evaluated", "t=0.0"),
        id="w-raises-TypeError",
    ),
    pytest.param(
        lambda: _sim(disturbance=np.zeros((5, 2))),
        ParameterError,
        ("`disturbance`", "(11, 2)", "(5, 2)"),
        id="w-samples-wrong-length",
    ),
    pytest.param(
        lambda: _sim(disturbance=np.full((11, 2), np.inf)),
        ParameterError,
        ("`disturbance`", "finite"),
        id="w-samples-inf",
    ),
    pytest.param(
        lambda: _sim(disturbance="paper"),
        ParameterError,
        ("`disturbance`", "numeric"),
        id="w-string",
    ),
    pytest.param(
        lambda: _sim(method="rk45"),
        ParameterError,
        ("`method`", "'rk45'"),
        id="method-unknown",
    ),
    pytest.param(
        lambda: _sim(method=3),
        ParameterError,
        ("`method`", "got 3"),
        id="method-int",
    ),
    pytest.param(
        lambda: _sim(rtol=-1e-6),
        ParameterError,
        ("`rtol`", "> 0"),
        id="rtol-negative",
    ),
    pytest.param(
        lambda: _sim(rtol=0.0),
        ParameterError,
        ("`rtol`", "> 0"),
        id="rtol-zero",
    ),
    pytest.param(
        lambda: _sim(rtol="tight"),
        ParameterError,
        ("`rtol`", "numeric"),
        id="rtol-string",
    ),
    pytest.param(
        lambda: _sim(atol=-1.0),
        ParameterError,
        ("`atol`", "> 0"),
        id="atol-negative",
    ),
    pytest.param(
        lambda: _sim(colour="red"),
        ParameterError,
        ("option", "'exact'", "colour"),
        id="unknown-integrator-option",
    ),
    pytest.param(
        lambda: _sim(method="radau", max_steps=3),
        SimulationError,
        ("`max_steps`",),
        id="radau-step-budget-exhausted",
    ),
    pytest.param(
        lambda: _sim(method="exact", degree=-3),
        ParameterError,
        ("`degree`",),
        id="exact-degree-negative",
    ),
    pytest.param(
        lambda: _sim(method="exact", degree="five"),
        ParameterError,
        ("`degree`",),
        id="exact-degree-string",
    ),
    pytest.param(
        lambda: _sim(method="radau", max_steps="many"),
        ParameterError,
        ("`max_steps`",),
        id="radau-max_steps-string",
    ),
    pytest.param(
        lambda: _sim(method="radau", first_step=-1.0),
        ParameterError,
        ("`first_step`",),
        id="radau-first_step-negative",
    ),
]

DISTURBANCE_CASES = [
    pytest.param(
        lambda: cc.ConstantDisturbance([1.0, 0.0, 0.0]),
        ParameterError,
        ("`value`", "2 entries", "(3,)"),
        id="constant-3-entries",
    ),
    pytest.param(
        lambda: cc.ConstantDisturbance("1, 0"),
        ParameterError,
        ("`value`", "numeric"),
        id="constant-string",
    ),
    pytest.param(
        lambda: cc.SineDisturbance([1.0, 1.0], -2.0),
        ParameterError,
        ("`frequency`", ">= 0", "-2.0"),
        id="sine-negative-frequency",
    ),
    pytest.param(
        lambda: cc.SineDisturbance([1.0, 1.0], np.nan),
        ParameterError,
        ("`frequency`", "finite"),
        id="sine-nan-frequency",
    ),
    pytest.param(
        lambda: cc.SineDisturbance([1.0, 1.0], 1.0, phase=[0.0]),
        ParameterError,
        ("`phase`", "2 entries"),
        id="sine-phase-1-entry",
    ),
    pytest.param(
        lambda: cc.StepDisturbance([1.0, 0.0], time=-1.0),
        ParameterError,
        ("`time`", ">= 0"),
        id="step-negative-time",
    ),
    pytest.param(
        lambda: cc.SampledDisturbance([0.0, 2.0, 1.0], np.zeros((3, 2))),
        ParameterError,
        ("`times`", "strictly increasing"),
        id="sampled-non-increasing",
    ),
    pytest.param(
        lambda: cc.SampledDisturbance([0.0, 1.0, 2.0], np.zeros((3, 3))),
        ParameterError,
        ("`values`", "(3, 2)", "(3, 3)"),
        id="sampled-values-wrong-shape",
    ),
    pytest.param(
        lambda: cc.SampledDisturbance(np.zeros((2, 2)), np.zeros((2, 2))),
        ParameterError,
        ("`times`", "1-D"),
        id="sampled-times-2d",
    ),
]

SCENARIO_API_CASES = [
    pytest.param(
        lambda: cc.Scenario(n_agents=1),
        ParameterError,
        ("`n_agents`", ">= 2"),
        id="N=1",
    ),
    pytest.param(
        lambda: cc.Scenario(network=[0.015, 0.015]),
        ParameterError,
        ("`network`", "FormationNetwork"),
        id="network-not-object",
    ),
    pytest.param(
        lambda: cc.Scenario(disturbance=lambda t: np.zeros(2)),
        ParameterError,
        ("`disturbance`", "Disturbance"),
        id="disturbance-plain-callable",
    ),
    pytest.param(
        lambda: cc.Scenario(t_final=0.0),
        ParameterError,
        ("`t_final`", "> 0"),
        id="t_final-0",
    ),
    pytest.param(
        lambda: cc.Scenario(samples=1),
        ParameterError,
        ("`samples`", ">= 2"),
        id="samples-1",
    ),
    pytest.param(
        lambda: cc.Scenario(method="rk4"),
        ParameterError,
        ("`method`", "'rk4'"),
        id="method",
    ),
    pytest.param(
        lambda: cc.Scenario(scheme="galerkin"),
        ParameterError,
        ("`scheme`", "'galerkin'"),
        id="scheme",
    ),
    pytest.param(
        lambda: cc.InitialCondition(kind="uniform"),
        ScenarioError,
        ("`simulation.initial.kind`", "'uniform'"),
        id="initial-kind-unknown",
    ),
    pytest.param(
        lambda: cc.InitialCondition(kind=["gaussian"]),
        ScenarioError,
        ("`simulation.initial.kind`",),
        id="initial-kind-list",
    ),
    pytest.param(
        lambda: cc.gaussian_positions(N, std=-1.0),
        ParameterError,
        ("`std`", ">= 0"),
        id="gaussian-std-negative",
    ),
    pytest.param(
        lambda: cc.gaussian_positions(N, seed=-1),
        ParameterError,
        ("`seed`",),
        id="gaussian-seed-negative",
    ),
    pytest.param(
        lambda: cc.gaussian_positions(N, seed="zero"),
        ParameterError,
        ("`seed`",),
        id="gaussian-seed-string",
    ),
    pytest.param(
        lambda: cc.open_loop(NET, N, outputs=("leader", "z")),
        ParameterError,
        ("`outputs`", "leader_error"),
        id="plant-unknown-output",
    ),
    pytest.param(
        lambda: cc.Scenario(n_agents=100_000).plant(),
        DenseSizeError,
        ("`max_dense_bytes`", "MiB", "sparse"),
        id="dense-plant-too-large",
    ),
]


@pytest.mark.parametrize(("make", "cls", "fragments"), NETWORK_CASES)
def test_network_refuses(
    make: Callable[[], object], cls: type[BaseException], fragments: tuple[str, ...]
) -> None:
    """FormationNetwork / ProportionalLeader: D, K, anchor and formation are validated."""
    with refused(cls, *fragments):
        make()


@pytest.mark.parametrize(("value", "fragments"), CHAIN_CASES)
def test_chain_refuses_n_agents(value: object, fragments: tuple[str, ...]) -> None:
    """Chain(n): an integer >= 2 (bools, strings, 2.5 refused), not absurdly large."""
    with refused(ParameterError, *fragments):
        cc.Chain(value)  # type: ignore[arg-type]


@pytest.mark.parametrize("value", [1, 2.5, True, "10", 10**12])
def test_simulate_refuses_n_agents(value: object) -> None:
    """The same checks apply when n_agents is handed to simulate() directly."""
    with refused(ParameterError, "`n_agents`"):
        _sim(n_agents=value)


@pytest.mark.parametrize(("make", "cls", "fragments"), SIMULATE_CASES)
def test_simulate_refuses(
    make: Callable[[], object], cls: type[BaseException], fragments: tuple[str, ...]
) -> None:
    """simulate(): time grid, x0, disturbance (callable or samples), method, tolerances."""
    with refused(cls, *fragments):
        make()


@pytest.mark.parametrize(("make", "cls", "fragments"), DISTURBANCE_CASES)
def test_disturbance_refuses(
    make: Callable[[], object], cls: type[BaseException], fragments: tuple[str, ...]
) -> None:
    """The disturbance library validates its parameters when built."""
    with refused(cls, *fragments):
        make()


@pytest.mark.parametrize(("make", "cls", "fragments"), SCENARIO_API_CASES)
def test_scenario_api_refuses(
    make: Callable[[], object], cls: type[BaseException], fragments: tuple[str, ...]
) -> None:
    """Scenario(...) and friends built from Python (not from a file)."""
    with refused(cls, *fragments):
        make()


def test_huge_chain_is_refused_quickly_with_a_memory_estimate() -> None:
    """N = 10¹² is refused before anything is allocated: fast, and the message says GiB."""
    start = time.perf_counter()
    with refused(ParameterError, "`n_agents`", "GiB") as excinfo:
        cc.Chain(10**12)
    assert time.perf_counter() - start < 0.5
    gib = float(str(excinfo.value).split("about ")[1].split(" GiB")[0])
    assert gib > 1e4  # 2N states, O(10) doubles each: far beyond any machine


def test_too_many_samples_times_agents_is_refused_quickly_with_size_estimate() -> None:
    """10⁴ samples × 10⁶ agents × 2 doubles = 149 GiB: refused up front, in well under 1 s.

    Reference: 10⁴ · 10⁶ · 2 · 8 bytes / 2³⁰ = 149.0 GiB.
    """
    n = 10**6
    x0 = np.zeros((n, 2))
    start = time.perf_counter()
    with refused((ParameterError, DenseSizeError), "GiB", "`max_result_bytes`", "`time`") as ei:
        cc.simulate(NET, n, np.linspace(0.0, 40.0, 10**4), x0=x0)
    assert time.perf_counter() - start < 1.0
    assert "149.0 GiB" in str(ei.value)


def test_errors_subclass_builtins() -> None:
    """``except ValueError`` / ``except MemoryError`` keep working (python-control style)."""
    assert issubclass(ParameterError, ValueError)
    assert issubclass(ScenarioError, ParameterError)
    assert issubclass(DenseSizeError, MemoryError)
    assert issubclass(SimulationError, RuntimeError)
    for cls in (ParameterError, ScenarioError, DenseSizeError, SimulationError):
        assert issubclass(cls, ContinuumCtrlError)


def test_bad_input_is_chained_to_its_cause() -> None:
    """A wrapped low-level failure keeps its cause (``raise ... from``) for debugging."""
    with refused(ParameterError, "`disturbance`") as excinfo:
        _sim(disturbance=_raises_type_error)
    assert isinstance(excinfo.value.__cause__, TypeError)


@pytest.mark.parametrize(
    "value",
    [
        pytest.param([0.015, 0.015], id="two-numbers"),
        pytest.param([[0.015, 0.0], [0.0, 0.015]], id="matrix"),
        pytest.param([[0.02, 0.005], [0.005, 0.01]], id="non-diagonal-spd"),
        pytest.param(np.array([1, 2]), id="integer-array"),
    ],
)
def test_valid_diffusion_is_accepted(value: object) -> None:
    """The validators are not over-eager: any symmetric positive definite D is accepted."""
    net = _net(diffusion=value)
    assert net.diffusion.shape == (2, 2)
    assert np.all(np.linalg.eigvalsh(net.diffusion) > 0)
    assert not net.diffusion.flags.writeable


@pytest.mark.parametrize("value", [2, 2.0, np.int64(7), 10**6])
def test_valid_n_agents_is_accepted(value: object) -> None:
    """Integral values (including 2.0 and numpy integers) are accepted as N."""
    chain = cc.Chain(value)  # type: ignore[arg-type]
    assert isinstance(chain.n_agents, int)
    assert chain.n_agents == int(value)  # type: ignore[call-overload]


def test_refusal_helper_rejects_numpy_errors() -> None:
    """The catalogue's checker can fail: a ValueError escaping from numpy is not 'ours'."""
    with pytest.raises(AssertionError, match="not one of our errors"):
        with refused(ValueError):
            np.zeros(4).reshape(3)


def test_refusal_helper_rejects_errors_raised_outside_the_package() -> None:
    """... nor is one of our classes raised from outside continuum_ctrl, or a vague message."""
    with pytest.raises(AssertionError, match="not in continuum_ctrl"):
        with refused(ParameterError):
            raise ParameterError("`x0` is bad")
    with pytest.raises(AssertionError, match="not in message"):
        with refused(ParameterError, "`x0`"):
            cc.Chain(1)
