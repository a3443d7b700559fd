r"""python-control plants of the chain: open loop (inputs u, w) and closed loop (input w).

The plant is written in the error coordinates :math:`y = x - \bar x` of (10)–(12), the
deviation from the target formation, because a python-control ``StateSpace`` is linear:

.. math::

    \dot y = (D \otimes L)\,y + B\,(u + w), \qquad
    \text{leader\_error} = y_N, \qquad z = (I \otimes W^{1/2})\,y,

where the input ``u`` is the leader's control relative to its feed-forward
:math:`\bar x'(1)` (the paper's U in (12)). The leader law (9) closes the loop as
:math:`u = -K\,\text{leader\_error}` (13). Positions are :math:`x_i = \bar x(\theta_i) + y_i`.
The anchor's constant offset (when :math:`x(0) \ne \bar x(0)`) is an affine term the
simulation carries; it does not change any transfer function.

Large chains stay sparse (:class:`SparseStateSpace`); :meth:`SparseStateSpace.to_statespace`
refuses a dense python-control model that would exceed ``max_dense_bytes``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from .discretize import Chain, Operators
from .errors import DenseSizeError, ParameterError
from .leaders import LawOperators, PILeader
from .model import FormationNetwork

if TYPE_CHECKING:  # python-control imports matplotlib: load it only when a model is built
    import control

__all__ = [
    "DEFAULT_MAX_DENSE_BYTES",
    "OUTPUT_KINDS",
    "SparseStateSpace",
    "closed_loop",
    "default_outputs",
    "open_loop",
]

FloatArray = NDArray[np.float64]

DEFAULT_MAX_DENSE_BYTES = 512 * 2**20
"""Default ceiling for a dense python-control model (about N ≤ 4000 agents)."""

OUTPUT_KINDS = ("leader_error", "z", "agents")
"""Output groups: leader error (2), weighted formation error z (2N), every agent's error (2N)."""


_LABEL_PREFIX = {"leader_error": "leader_error", "z": "z", "agents": "agent_error"}
"""Signal-name prefix of each output group."""


def _labels(prefix: str, count: int) -> list[str]:
    return [f"{prefix}[{i}]" for i in range(count)]


@dataclass(frozen=True, eq=False)
class SparseStateSpace:
    """A linear system ẋ = A x + B u, y = C x + D u kept sparse, with python-control names.

    ``A`` and ``C`` are scipy sparse CSR matrices; ``B`` and ``D`` dense (few inputs).
    """

    A: sp.csr_matrix
    B: FloatArray
    C: sp.csr_matrix
    D: FloatArray
    state_labels: tuple[str, ...]
    input_labels: tuple[str, ...]
    output_labels: tuple[str, ...]
    name: str

    @property
    def nstates(self) -> int:
        return int(self.A.shape[0])

    @property
    def ninputs(self) -> int:
        return int(self.B.shape[1])

    @property
    def noutputs(self) -> int:
        return int(self.C.shape[0])

    def dense_bytes(self) -> int:
        """Bytes of the four dense float64 matrices python-control would hold."""
        n, m, p = self.nstates, self.ninputs, self.noutputs
        return 8 * (n * n + n * m + p * n + p * m)

    def output_index(self, group: str) -> NDArray[np.intp]:
        """Row indices of the outputs whose label starts with ``group[``."""
        idx = [i for i, lab in enumerate(self.output_labels) if lab.startswith(group + "[")]
        if not idx:
            raise ParameterError(f"no output group {group!r}; outputs are {self._groups()}")
        return np.asarray(idx, dtype=np.intp)

    def _groups(self) -> list[str]:
        return sorted({lab.split("[")[0] for lab in self.output_labels})

    def to_statespace(
        self, *, max_dense_bytes: int = DEFAULT_MAX_DENSE_BYTES
    ) -> control.StateSpace:
        """The same system as a dense python-control ``StateSpace`` with named signals.

        Raises
        ------
        DenseSizeError
            If the dense matrices would need more than ``max_dense_bytes``.
        """
        import control

        need = self.dense_bytes()
        if need > max_dense_bytes:
            raise DenseSizeError(
                f"a dense python-control model of {self.nstates} states needs "
                f"{need / 2**20:.0f} MiB, above `max_dense_bytes` = {max_dense_bytes / 2**20:.0f} "
                "MiB; use the sparse form (scenario.sparse_plant() / sparse_closed_loop()) or "
                "raise `max_dense_bytes`"
            )
        return control.ss(
            self.A.toarray(),
            np.array(self.B),
            self.C.toarray(),
            np.array(self.D),
            states=list(self.state_labels),
            inputs=list(self.input_labels),
            outputs=list(self.output_labels),
            name=self.name,
        )


def default_outputs(network: FormationNetwork) -> tuple[str, ...]:
    """Output groups of the network's measured outputs: ``leader_error``, ``z`` (the L2
    formation error) and each integral output by its name; ("leader_error", "z") for the
    paper's network."""
    groups = {"leader_error": "leader_error", "formation_error": "z"}
    return tuple(groups.get(o.kind, o.name) for o in network.outputs)


def _output_matrices(
    ops: Operators, outputs: Sequence[str], network: FormationNetwork | None = None
) -> tuple[sp.csr_matrix, list[str]]:
    if isinstance(outputs, str):
        outputs = (outputs,)
    integrals = (
        {} if network is None else {o.name: o for o in network.outputs if o.kind == "integral"}
    )
    valid = (*OUTPUT_KINDS, *integrals)
    unknown = [o for o in outputs if o not in valid]
    if unknown or not outputs:
        raise ParameterError(
            f"`outputs` must be a non-empty subset of {valid}, got {list(outputs)}"
        )
    if len(set(outputs)) != len(outputs):
        raise ParameterError(f"`outputs` lists a group twice: {list(outputs)}")
    blocks, labels = [], []
    for kind in outputs:
        if kind == "leader_error":
            blocks.append(ops.C_leader)
            labels += _labels("leader_error", 2)
        elif kind == "z":
            blocks.append(ops.C_z)
            labels += _labels("z", ops.C_z.shape[0])
        elif kind in integrals:
            blocks.append(ops.output_matrix(integrals[kind]))
            labels += _labels(kind, 2)
        else:
            m2 = 2 * ops.n_nodes  # the chain's states (a leader law's own states excluded)
            blocks.append(sp.eye(m2, ops.n_states, format="csr"))
            labels += _labels("agent_error", m2)
    return sp.vstack(blocks, format="csr"), labels


def _state_labels(nodes: Sequence[int] | NDArray[np.intp]) -> tuple[str, ...]:
    """``y1[j]``, ``y2[j]`` for the state nodes j (agents 1..N in the paper's chain)."""
    return tuple(f"y{a + 1}[{int(i)}]" for a in range(2) for i in nodes)


def _law_state_labels(network: FormationNetwork) -> tuple[str, ...]:
    law = getattr(network, "leader_law", None)
    return () if law is None else tuple(law.state_labels)


def open_loop(
    network: FormationNetwork,
    n_agents: int | Chain,
    *,
    outputs: Sequence[str] | None = None,
) -> SparseStateSpace:
    """The open-loop chain with inputs ``u[0], u[1]`` (leader) and ``w[0], w[1]`` (disturbance).

    Parameters
    ----------
    network : FormationNetwork
        Supplies the operators (the gain K is not used in the open loop).
    n_agents : int or Chain
        Number of agents N (or the chain itself).
    outputs : sequence of str, optional
        Output groups from :data:`OUTPUT_KINDS` (and the network's integral outputs by
        name), in order; default :func:`default_outputs`.
    """
    law_ops = network.operators(n_agents)
    # a leader law's operators: the open-loop plant is the chain's
    ops = law_ops.base if isinstance(law_ops, LawOperators) else law_ops
    outputs = default_outputs(network) if outputs is None else outputs
    c, out_labels = _output_matrices(ops, outputs, network)
    b = np.hstack([ops.B, ops.B_w])
    return SparseStateSpace(
        A=ops.A,
        B=b,
        C=c,
        D=np.zeros((c.shape[0], 4)),
        state_labels=_state_labels(ops.nodes),
        input_labels=("u[0]", "u[1]", "w[0]", "w[1]"),
        output_labels=tuple(out_labels),
        name="chain",
    )


def closed_loop(
    network: FormationNetwork,
    n_agents: int | Chain,
    *,
    outputs: Sequence[str] | None = None,
) -> SparseStateSpace:
    """The chain under the leader law (13), u = −K y_N (u = 0 at a Dirichlet leader), or
    the network's PI/backstepping law (states: the chain's, then the law's), with inputs
    ``w[0], w[1]`` (sparse)."""
    ops = network.operators(n_agents)
    outputs = default_outputs(network) if outputs is None else outputs
    c, out_labels = _output_matrices(ops, outputs, network)
    return SparseStateSpace(
        A=ops.closed_loop_A(network.gain),
        B=np.array(ops.B_w),
        C=c,
        D=np.zeros((c.shape[0], 2)),
        state_labels=_state_labels(ops.nodes) + _law_state_labels(network),
        input_labels=("w[0]", "w[1]"),
        output_labels=tuple(out_labels),
        name="closed_loop",
    )


def leader_law_system(network: FormationNetwork) -> control.StateSpace:
    """The leader law as a python-control system from ``leader_error`` to ``u``: the static
    law (13) u = −K · leader_error, or the PI law ξ̇ = leader_error, u = −K e − K_I ξ
    (states ``xi[0], xi[1]``)."""
    import control

    law = getattr(network, "leader_law", None)
    if isinstance(law, PILeader):
        return control.ss(
            np.zeros((2, 2)),
            np.eye(2),
            -np.array(law.integral_gain),
            -np.array(law.gain),
            inputs=_labels("leader_error", 2),
            outputs=_labels("u", 2),
            states=list(law.state_labels),
            name="leader",
        )
    if law is not None:
        raise ParameterError(
            f"the {law.to_dict()['law']} law feeds back every agent's error, not the "
            "leader's: it has no `interconnect` form here; use `closed_loop` (sparse)"
        )
    return control.ss(
        np.zeros((0, 0)),
        np.zeros((0, 2)),
        np.zeros((2, 0)),
        -np.array(network.gain),
        inputs=_labels("leader_error", 2),
        outputs=_labels("u", 2),
        name="leader",
    )


def interconnected_closed_loop(
    network: FormationNetwork,
    n_agents: int | Chain,
    *,
    outputs: Sequence[str] | None = None,
    max_dense_bytes: int = DEFAULT_MAX_DENSE_BYTES,
) -> control.StateSpace:
    """The closed loop built by ``control.interconnect`` from the plant and the leader law.

    The interconnection of a linear plant with a static gain is exact; the result agrees
    with :func:`closed_loop` to rounding (checked in the tests). A Dirichlet leader's law
    is u = 0 and measures nothing: its closed loop is :func:`closed_loop` itself.
    """
    import control

    outputs = default_outputs(network) if outputs is None else outputs
    law = getattr(network, "leader_law", None)
    if law is not None and not isinstance(law, PILeader):
        raise ParameterError(
            "`interconnected_closed_loop` interconnects the plant with the leader's output "
            f"feedback; the {law.to_dict()['law']} law feeds back every agent's error: use "
            "`closed_loop` (sparse, the same loop)"
        )
    leader = getattr(network, "leader_boundary", None)
    if leader is not None and leader.dirichlet:
        return closed_loop(network, n_agents, outputs=outputs).to_statespace(
            max_dense_bytes=max_dense_bytes
        )
    outs = list(outputs)
    if "leader_error" not in outs:
        outs = ["leader_error", *outs]
    plant_sparse = open_loop(network, n_agents, outputs=outs)
    plant = plant_sparse.to_statespace(max_dense_bytes=max_dense_bytes)
    prefixes = {_LABEL_PREFIX.get(kind, kind) for kind in outputs}
    wanted = [lab for lab in plant_sparse.output_labels if lab.split("[")[0] in prefixes]
    sys = control.interconnect(
        [plant, leader_law_system(network)],
        inplist=["w[0]", "w[1]"],
        outlist=wanted,
        inputs=["w[0]", "w[1]"],
        outputs=wanted,
        states=list(plant_sparse.state_labels) + list(_law_state_labels(network)),
        name="closed_loop",
    )
    return sys
