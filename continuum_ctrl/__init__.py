"""continuum_ctrl: formation control of large sensor swarms as a boundary-controlled PDE.

The swarm of Qian & Cui (Axioms 2023) is the heat equation x_t = D x_θθ on θ ∈ [0, 1]
with an anchor at θ = 0 and a leader at θ = 1 that steers it through the boundary
condition x_θ(1, t) = u + w. The toolbox discretises it as the N-agent chain of the
paper's Remark 2, exports python-control plants with separate leader (u) and disturbance
(w) channels, and simulates swarms of 10 to 10⁶ agents.

Quick start::

    import continuum_ctrl as cc
    sc = cc.Scenario()                 # the paper's first example
    plant = sc.plant()                 # control.StateSpace, inputs u[0..1], w[0..1]
    loop = sc.closed_loop()            # inputs w[0..1]
    res = sc.simulate()                # .time, .positions (T × N × 2), .leader_error
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from .discretize import Chain, ChainOperators
from .disturbances import (
    ConstantDisturbance,
    Disturbance,
    NoDisturbance,
    PaperDisturbance,
    SampledDisturbance,
    SineDisturbance,
    StepDisturbance,
)
from .errors import (
    ContinuumCtrlError,
    DenseSizeError,
    FormationWarning,
    ParameterError,
    ScenarioError,
    SimulationError,
)
from .formation import FormationDesign, LinearFormation, design_formation
from .leaders import BacksteppingLeader, PILeader
from .model import FormationNetwork, ProportionalLeader
from .plant import SparseStateSpace, closed_loop, open_loop
from .scenario import InitialCondition, Scenario
from .simulate import SimulationResult, gaussian_positions, simulate

try:
    __version__ = version("continuum_ctrl")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0"

__all__ = [
    "BacksteppingLeader",
    "Chain",
    "ChainOperators",
    "ConstantDisturbance",
    "ContinuumCtrlError",
    "DenseSizeError",
    "Disturbance",
    "FormationDesign",
    "FormationNetwork",
    "FormationWarning",
    "InitialCondition",
    "LinearFormation",
    "NoDisturbance",
    "PILeader",
    "PaperDisturbance",
    "ParameterError",
    "ProportionalLeader",
    "SampledDisturbance",
    "Scenario",
    "ScenarioError",
    "SimulationError",
    "SimulationResult",
    "SineDisturbance",
    "SparseStateSpace",
    "StepDisturbance",
    "__version__",
    "closed_loop",
    "design_formation",
    "gaussian_positions",
    "open_loop",
    "simulate",
]
