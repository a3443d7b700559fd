r"""The anchor-offset fix (issue 7, item 3): the error the paper's setting leaves, and the fix.

The paper pins the anchor at the origin, :math:`x(0, t) = p`. A formation with
:math:`\bar x(0) \ne p` is then not an equilibrium: the swarm settles on the equilibrium
with :math:`x(0) = p` (a line for the paper's protocol,
:meth:`~continuum_ctrl.model.FormationNetwork.settled_formation`; a curve of the same
family otherwise, :meth:`~continuum_ctrl.curves.CurvedFormation.settled`), whose L2
distance to x̄ is :meth:`~continuum_ctrl.model.FormationNetwork.settled_error` (closed
form). The fix implemented here moves the anchor to :math:`\bar x(0)` (scenario key
``[anchor] fix = "move"``); :func:`anchor_offset_study` reports both settings side by side,
each with the closed-form settled error and the simulated final formation error.

The second fix, ``[anchor] fix = "lead"``, makes θ = 0 a second leader: the anchor agent
applies the flux :math:`x_\theta(0) = K_0 (x(0) - \bar x(0)) + \bar x'(0)` (``anchor.boundary
= "robin"`` with ``robin = K0``, or ``"neumann"`` for K0 = 0). In error coordinates that is the
Robin anchor :math:`y_\theta(0) = K_0 y(0)` of issue 6 (certified unchanged); the
feed-forward enters the chain through the anchor's flux column
(:attr:`~continuum_ctrl.discretize.ParabolicChainOperators.B_anchor`), so x̄ is an
equilibrium wherever x̄(0) is. The paper setting it is compared with is the fixed anchor at
the requested position.
"""

from __future__ import annotations

import copy
import warnings
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import FormationWarning, ParameterError
from ..model import FormationNetwork

if TYPE_CHECKING:
    from ..scenario import Scenario

__all__ = ["anchor_offset_study", "with_anchor"]


def with_anchor(network: FormationNetwork, position: Any) -> FormationNetwork:
    """The same network (every term, end and formation kept) with the anchor at ``position``."""
    moved = copy.copy(network)
    object.__setattr__(moved, "anchor", np.array(position, dtype=float))
    return moved


def _settled(network: FormationNetwork) -> float | None:
    try:
        return float(network.settled_error())
    except ParameterError:  # singular I + K, or ends the settled curve is not derived for
        return None


def anchor_offset_study(scenario: Scenario, *, simulate: bool = True) -> dict[str, Any] | None:
    """Both settings of an ``anchor.fix = "move"`` scenario, or of one whose anchor is off x̄(0).

    Returns None when neither applies (the paper's own scenarios), else a JSON-ready dict:
    ``fix``, ``requested_anchor``, ``formation_start`` (x̄(0)), and per setting
    (``paper_setting``: anchor where requested; ``fixed_setting``: anchor at x̄(0)) the
    ``anchor``, the closed-form ``settled_error`` and, with ``simulate``, the simulated
    ``simulated_final_error`` ‖y(T)‖ at ``t_final``.
    """
    net = scenario.network
    fix = scenario.anchor_fix
    if fix == "none" and not net.anchor_mismatch:
        return None
    requested = net.anchor if scenario.requested_anchor is None else scenario.requested_anchor
    start = np.asarray(net.formation.offset, dtype=float)
    if fix == "lead":  # the paper's setting: a fixed (Dirichlet) anchor where requested
        paper = net.replace(  # type: ignore[attr-defined]
            anchor_boundary="dirichlet", anchor_leader=False, anchor=requested
        )
        settings = {"paper_setting": paper, "fixed_setting": net}
    else:
        settings = {
            "paper_setting": with_anchor(net, requested),
            "fixed_setting": with_anchor(net, start),
        }
    out: dict[str, Any] = {
        "fix": fix,
        "requested_anchor": np.asarray(requested).tolist(),
        "formation_start": start.tolist(),
    }
    for name, network in settings.items():
        lead = bool(getattr(network, "anchor_leader", False))
        entry: dict[str, Any] = {
            "anchor": "second leader" if lead else np.asarray(network.anchor).tolist(),
            # with the second leader's feed-forward x̄ itself is the equilibrium
            "settled_error": 0.0 if lead else _settled(network),
            "simulated_final_error": None,
        }
        if simulate:
            sc = scenario.with_changes(network=network, anchor_fix="none", requested_anchor=None)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", FormationWarning)  # the offset is the point
                entry["simulated_final_error"] = float(sc.simulate().formation_error[-1])
        out[name] = entry
    out["note"] = (
        "settled_error: closed-form L2 distance of the equilibrium reached with w = 0 to x̄ "
        "(PDE); simulated_final_error: ‖y(t_final)‖ of the N-agent chain with the scenario's "
        "disturbance (for curves it includes the chain's O(h²) distance to the curve; the "
        "chain's trapezoid norm leaves out the anchor node, so with an offset anchor it sits "
        "O(h) below the closed form)"
    )
    return out
