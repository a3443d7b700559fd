"""Assemble the certificate of a scenario: spectrum, gains, LMIs, the paper's claims.

:func:`certify` runs every analysis on the scenario's N-agent chain and returns a
:class:`Certificate` whose :meth:`~Certificate.to_dict` is the JSON of DESIGN.md §6. Two
readings are kept apart everywhere: what is *certified for the chain of N agents* (the real
swarm: verified eigen/LMI evidence) and what is *a statement about the PDE* (the N → ∞
limit: analytic values and convergence in N, never called "verified").
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from .._json import json_ready as _json_ready
from ..discretize import ChainOperators
from ..errors import ParameterError
from .anchor import anchor_offset_study
from .gains import CHANNELS, GainResult, frequency_response, hinf_norm
from .large import (
    natural_bounded_real_certificate,
    natural_decay_rate_certificate,
    natural_stability_certificate,
)
from .lmi import (
    LMICertificate,
    bounded_real_certificate,
    decay_rate_certificate,
    lyapunov_certificate,
    lyapunov_equation_certificate,
)
from .paper import (
    Claim,
    PaperCondition,
    TightCondition,
    dissipation_inequality,
    functional_gain_bound,
    paper_condition,
    paper_gain_bounds,
    square_integral,
    tight_condition,
)
from .spectrum import SpectrumResult, closed_loop_spectrum

if TYPE_CHECKING:
    from ..scenario import Scenario
    from ..simulate import SimulationResult

__all__ = [
    "BLOCK_LMI_MAX_AGENTS",
    "DENSE_LMI_MAX_AGENTS",
    "LMI_MAX_AGENTS",
    "STRUCTURES",
    "Certificate",
    "certify",
]

STRUCTURES = ("auto", "dense", "block-diagonal", "natural")
"""Values of ``certify(structure=...)``."""

DENSE_LMI_MAX_AGENTS = 12
"""``structure="auto"`` uses a dense P up to this many agents, block-diagonal beyond."""

BLOCK_LMI_MAX_AGENTS = 200
"""``structure="auto"`` solves the block-diagonal LMIs up to this N and uses the O(N)
natural certificates (P = c·D⁻¹ ⊗ W, banded Cholesky, no solver) beyond. At N = 500 the
block-diagonal route took 112 s here, and Clarabel reported an inaccurate solution."""

LMI_MAX_AGENTS = 500
"""Solver LMIs (solved and verified densely) are skipped, with the reason stated, beyond
this N (``structure="dense"`` or ``"block-diagonal"`` asked for explicitly)."""

DENSE_CHECK_MAX_AGENTS = 1000
"""(15) is checked by dense eigenvalues up to this N (skipped, with the reason, beyond)."""


@dataclass(frozen=True, eq=False)
class StabilityCertificate:
    """What is proved about stability, for which N, by which method."""

    status: str
    method: str
    margin: float | None
    reason: str
    n_agents: int

    growth_rate: float | None = None

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "status": self.status,
            "method": self.method,
            "margin": self.margin,
            "reason": self.reason,
            "scope": f"chain of N = {self.n_agents} agents",
        }
        if self.growth_rate is not None:  # not stable: max Re λ (≥ 0, or 0 within rounding)
            out["growth_rate"] = self.growth_rate
        return out


@dataclass(frozen=True, eq=False)
class Certificate:
    """Everything :func:`certify` found; ``to_dict()`` is the certificate JSON."""

    scenario: Scenario
    spectrum: SpectrumResult
    paper: PaperCondition
    tight: TightCondition
    stability: StabilityCertificate
    gains: dict[str, GainResult]
    bounds: dict[str, LMICertificate | None]
    lmis: list[LMICertificate]
    paper_bounds: dict[str, Any]
    theorems: list[Claim]
    verdict: str
    simulation: SimulationResult | None = field(default=None, repr=False)
    skipped: tuple[dict[str, str], ...] = ()
    """Parts not computed at this size (or replaced by a cheaper route), each with why."""
    anchor_offset: dict[str, Any] | None = None
    comparison: SimulationResult | None = field(default=None, repr=False)
    """A PI law's scenario simulated under the proportional law (9) with the same K."""

    @property
    def certified_stable(self) -> bool:
        return self.stability.status == "verified"

    @property
    def exit_status(self) -> int:
        """CLI exit status: 0 when stability is certified, 3 otherwise."""
        return 0 if self.certified_stable else 3

    def to_dict(self) -> dict[str, Any]:
        n = self.scenario.n_agents
        gains: dict[str, Any] = {}
        for ch, g in self.gains.items():
            cert = self.bounds.get(ch)
            verified = cert is not None and cert.verified
            if g.status == "unbounded":
                status = "unbounded"
            elif verified:
                status = "verified"
            else:
                status = "inconclusive"
            gains[ch] = {
                "hinf": g.to_dict()["hinf"],
                "peak_frequency": g.peak_frequency,
                "upper_bound": cert.value if verified and cert is not None else None,
                "status": status,
                "analytic": g.analytic,
                "analytic_status": _analytic_status(g.analytic),
                "reason": None if cert is None else cert.reason,
                "scope": f"chain of N = {n} agents (analytic: PDE limit)",
            }
        spec = self.spectrum.to_dict()
        net = self.scenario.network
        paper_cond, tight_cond = self.paper.to_dict(), self.tight.to_dict()
        if not net.is_paper_case:
            why = (
                "not applicable: the paper's conditions concern y_t = D y_θθ with a fixed "
                "anchor and a Neumann leader; this network is wider (issue 6)"
                if getattr(net, "leader_law", None) is None
                else "not applicable: the paper's conditions concern its proportional law (9); "
                f"this network's leader law is {net.leader_summary['law']!r} (issue 7)"  # type: ignore[attr-defined]
            )
            paper_cond = {**paper_cond, "holds": None, "note": why}
            tight_cond = {**tight_cond, "holds": None, "note": why}
        extra: dict[str, Any] = {}
        if self.anchor_offset is not None:  # issue 7, item 3 (absent in the paper's case)
            extra["anchor_offset"] = self.anchor_offset
        curve = getattr(net, "curve", None)
        if curve is not None:
            extra["formation"] = {
                **curve.to_dict(),
                "size": curve.size(),
                "proportional_limit": _optional_list(curve.proportional_limit(net.gain)),
                "simulated_final_error": None
                if self.simulation is None
                else float(self.simulation.formation_error[-1]),
            }
        out = _json_ready(
            {
                "continuum_ctrl_certificate": 1,
                "verdict": self.verdict,
                "scenario": self.scenario.to_dict(),
                "discretisation": {
                    "scheme": self.scenario.scheme,
                    "n_agents": n,
                    "n_states": net.operators(n).n_states,
                },
                "paper_condition": paper_cond,
                "tight_condition": tight_cond,
                "spectrum": {
                    "decay_rate": spec["decay_rate"],
                    "analytic_decay_rate": spec["analytic_decay_rate"],
                    "slowest": spec["slowest"],
                    "analytic_slowest": spec["analytic_slowest"],
                    "stable": spec["stable"],
                    "method": spec["method"],
                },
                "stability_certificate": self.stability.to_dict(),
                "gains": gains,
                "lmi": [c.to_dict() for c in self.lmis],
                "paper_bounds": self.paper_bounds,
                "theorems": [c.to_dict() for c in self.theorems],
                "skipped": [dict(s) for s in self.skipped],
                **extra,
            }
        )
        if getattr(net, "leader_law", None) is not None:  # absent for the paper's law (9)
            out["leader_law"] = _json_ready(self.leader_law_summary())
        return out

    def leader_law_summary(self) -> dict[str, Any]:
        """The leader law, its gains, and the decay rate designed next to the certified one.

        ``certified_decay_rate`` is the value the verified decay-rate certificate's P
        proves (with its rounding margin), never a solver's raw value; None if unverified.
        """
        out: dict[str, Any] = dict(self.scenario.network.leader_summary)  # type: ignore[attr-defined]
        rates = [c for c in self.lmis if c.kind == "decay_rate"]
        proved = [c for c in rates if c.verified and c.value is not None]
        # every verified rate is a sound lower bound: report the largest
        decay = (
            max(proved, key=lambda c: float(c.value or 0.0)) if proved else next(iter(rates), None)
        )
        verified = decay is not None and decay.verified
        out["certified_decay_rate"] = decay.value if verified and decay is not None else None
        out["certified_decay_rate_method"] = (
            None
            if decay is None
            else f"{decay.structure} P ({decay.solver}), verified: {decay.reason}"
            if verified
            else f"not verified: {decay.reason}"
        )
        out["chain_decay_rate"] = self.spectrum.decay_rate
        out["scope"] = f"chain of N = {self.scenario.n_agents} agents"
        limit = self.scenario.disturbance.limit()
        if limit is not None and np.any(limit) and self.spectrum.stable:
            net, n = self.scenario.network, self.scenario.n_agents
            k = net.gain
            prop = net.replace(leader_law=None)  # type: ignore[attr-defined]
            prop_stable = closed_loop_spectrum(prop, n).stable
            out["constant_disturbance"] = {
                "w_limit": np.asarray(limit).tolist(),
                "steady_formation_error": _steady_formation_error(net, n, limit),
                "steady_formation_error_proportional": _steady_formation_error(prop, n, limit)
                if prop_stable
                else None,
                "proportional_offset_pde": float(  # the paper's case only (DESIGN §2)
                    np.linalg.norm(np.linalg.solve(np.eye(2) + k, limit)) / np.sqrt(3.0)
                )
                if prop_stable and prop.is_paper_case
                else None,
                "final_formation_error": None
                if self.simulation is None
                else float(self.simulation.formation_error[-1]),
                "final_formation_error_proportional": None
                if self.comparison is None
                else float(self.comparison.formation_error[-1]),
                "note": "steady: ‖C_z(−A)⁻¹B_w w̄‖ of the chain (linear solve); proportional: "
                "the law (9) with the same K, whose PDE offset is ‖θ(I + K)⁻¹w̄‖ = "
                "|(I + K)⁻¹w̄|/√3; final: simulated ‖y(T)‖",
            }
        return out


def _analytic_status(x: float | None) -> str:
    """'known', 'unbounded' (the PDE loop is unstable) or 'unknown' (no closed form)."""
    if x is None:
        return "unknown"
    return "known" if np.isfinite(x) else "unbounded"


def _fmt(x: float | None) -> str:
    if x is None:
        return "unknown"
    return f"{x:.6g}" if np.isfinite(x) else "unbounded"


def _structure(structure: str, n_agents: int) -> str:
    if structure == "auto":
        if n_agents <= DENSE_LMI_MAX_AGENTS:
            return "dense"
        return "block-diagonal" if n_agents <= BLOCK_LMI_MAX_AGENTS else "natural"
    if structure not in STRUCTURES:
        raise ParameterError(
            "`structure` must be 'auto', 'dense', 'block-diagonal' or 'natural', "
            f"got {structure!r}"
        )
    return structure


def _checked_bound(cert: LMICertificate, gain: GainResult, n: int) -> LMICertificate:
    """Withdraw a verified γ below the computed gain (a contradiction: not a bound)."""
    if cert.verified and cert.value is not None and cert.value < gain.hinf * (1 - 1e-9):
        return LMICertificate(
            cert.kind,
            cert.channel,
            cert.structure,
            "inconclusive",
            f"verified γ = {cert.value:.10g} is below the computed gain "
            f"{gain.hinf:.10g}: not reported as a bound",
            None,
            cert.solver_value,
            cert.margin,
            cert.solver,
            cert.solver_status,
            cert.solve_seconds,
            n,
        )
    return cert


def _skipped(
    kind: str, channel: str | None, structure: str, n: int, why: str, status: str = "inconclusive"
) -> LMICertificate:
    return LMICertificate(
        kind, channel, structure, status, why, None, None, None, "CLARABEL", None, 0.0, n
    )


def certify(
    scenario: Scenario,
    *,
    structure: str = "auto",
    solver: str = "CLARABEL",
    simulate: bool = True,
) -> Certificate:
    """Certify the scenario's closed-loop chain and cross-check the paper's claims.

    Parameters
    ----------
    scenario : Scenario
    structure : {"auto", "dense", "block-diagonal", "natural"}
        The Lyapunov matrix P. "dense" and "block-diagonal" (one 2 × 2 block per agent) are
        LMIs solved by cvxpy and re-verified densely (up to N = :data:`LMI_MAX_AGENTS`);
        "natural" is the O(N) route of :mod:`.large`: P = c·(D⁻¹ ⊗ W), no solver,
        verified by banded Cholesky factorisations. "auto": dense up to
        N = :data:`DENSE_LMI_MAX_AGENTS`, block-diagonal up to
        N = :data:`BLOCK_LMI_MAX_AGENTS`, natural beyond.
    solver : str
        cvxpy solver name (default Clarabel).
    simulate : bool
        Simulate the scenario to check Theorems 1–2 along a trajectory.

    Notes
    -----
    Parts that are not computed at this size, or are replaced by a cheaper route, are
    listed with the reason in :attr:`Certificate.skipped` (the JSON's ``"skipped"``).
    """
    net, n = scenario.network, scenario.n_agents
    channels = net.channels
    law = getattr(net, "leader_law", None)
    comparison: SimulationResult | None = None
    struct = _structure(structure, n)
    if struct == "natural" and structure == "auto" and not net.is_paper_case:
        # the natural functional is the paper chain's; a wider network takes the LMIs
        struct = "block-diagonal"
    skipped: list[dict[str, str]] = []
    if law is not None and structure == "block-diagonal":
        raise ParameterError(
            "`structure` = 'block-diagonal' (one 2 × 2 block per agent) has no place for the "
            f"{net.leader_summary['law']} law (integrator states or full-state feedback); "  # type: ignore[attr-defined]
            "use 'auto' or 'dense'"
        )
    if law is not None and struct == "block-diagonal":
        # one 2 × 2 block per agent is the paper chain's structure; a PI loop's ξ or the
        # backstepping law's full-state feedback have no place in it
        struct = "dense" if n <= DENSE_LMI_MAX_AGENTS else "lyapunov-equation"
    spectrum = closed_loop_spectrum(net, n)
    pc = paper_condition(net)
    tc = tight_condition(net, n)
    # a loop that is not exponentially stable beyond rounding has no finite gain to compute
    rate = spectrum.decay_rate if spectrum.stable else min(spectrum.decay_rate, 0.0)
    gains = {ch: hinf_norm(net, n, channel=ch, decay_rate=rate) for ch in channels}

    lmis: list[LMICertificate] = []
    bounds: dict[str, LMICertificate | None] = {}
    if struct == "natural":
        how = (
            f"structure 'auto' at N = {n} > {BLOCK_LMI_MAX_AGENTS}"
            if structure == "auto"
            else "structure 'natural' was asked for"
        )
        skipped.append(
            {
                "part": "lmi: cvxpy + Clarabel (dense or block-diagonal P)",
                "reason": f"{how}: the O(N) natural certificates P = c·(D⁻¹ ⊗ W), verified "
                "by banded Cholesky without a solver, are used instead",
            }
        )
    if not spectrum.stable:
        lam = spectrum.eigenvalues[0]
        ev = f"{lam.real:.6g}{'' if abs(lam.imag) < 1e-12 else f' + {lam.imag:.3g}i'}"
        if spectrum.unstable:
            why = (
                f"the closed loop has the eigenvalue {ev} with Re > 0, so no P ≻ 0 with "
                f"AᵀP + PA ≺ 0 exists ({spectrum.method} eigenvalue computation)"
            )
            status = "failed"
        else:
            why = (
                f"the slowest eigenvalue {ev} has a real part within the rounding band "
                f"±{spectrum.rounding:.3g} of 0: exponential stability is not decided in "
                "floating point (a marginal loop), so nothing is certified"
            )
            status = "inconclusive"
        lyap = _skipped("lyapunov", None, struct, n, why, status)
        lmis.append(lyap)
        for ch in channels:
            cert = _skipped("bounded_real", ch, struct, n, why, status)
            lmis.append(cert)
            bounds[ch] = cert
    elif struct == "natural":
        lyap = natural_stability_certificate(net, n)
        lmis.append(lyap)
        lmis.append(natural_decay_rate_certificate(net, n))
        for ch in channels:
            cert = natural_bounded_real_certificate(net, n, channel=ch)
            cert = _checked_bound(cert, gains[ch], n)
            lmis.append(cert)
            bounds[ch] = cert
    elif n > LMI_MAX_AGENTS:
        why = (
            f"LMIs are solved and verified densely up to N = {LMI_MAX_AGENTS}; N = {n} "
            "(structure 'natural' or 'auto' gives O(N) certificates)"
        )
        skipped.append({"part": f"lmi: cvxpy + Clarabel ({struct} P)", "reason": why})
        lyap = _skipped("lyapunov", None, struct, n, why)
        lmis.append(lyap)
        bounds = dict.fromkeys(channels)
    elif struct == "lyapunov-equation":
        lyap = lyapunov_equation_certificate(net, n)
        lmis.append(lyap)
        target = spectrum.decay_rate * (1.0 - 1e-6)
        lmis.append(lyapunov_equation_certificate(net, n, target=target))
        why = (
            f"skipped: the dense bounded-real LMI is solved up to N = {DENSE_LMI_MAX_AGENTS} "
            "for a leader law with its own states or full-state feedback, and the "
            "block-diagonal P assumes the paper's chain; the H∞ value is the frequency sweep"
        )
        for ch in channels:
            cert = _skipped("bounded_real", ch, struct, n, why)
            lmis.append(cert)
            bounds[ch] = cert
    else:
        lyap = lyapunov_certificate(net, n, structure=struct, solver=solver)
        lmis.append(lyap)
        target = spectrum.decay_rate * (1.0 - 1e-3)
        decay = decay_rate_certificate(net, n, target=target, structure=struct, solver=solver)
        lmis.append(decay)
        if law is not None:  # the designed rate is the law's point: also the solver-free P
            lmis.append(
                lyapunov_equation_certificate(net, n, target=spectrum.decay_rate * (1 - 1e-6))
            )
        for ch in channels:
            cert = bounded_real_certificate(net, n, channel=ch, structure=struct, solver=solver)
            cert = _checked_bound(cert, gains[ch], n)
            lmis.append(cert)
            bounds[ch] = cert

    stability = _stability(spectrum, lyap, tc, n)
    if net.is_paper_case:
        pbounds = _paper_bounds(scenario, gains, bounds)
        sim = scenario.simulate() if simulate else None
        theorems = _claims(scenario, spectrum, pc, tc, sim, n)
        if n > DENSE_CHECK_MAX_AGENTS:
            skipped.append({"part": "theorems: (15) as a matrix inequality", "reason": _NO_15})
    else:  # the paper's bounds and theorems are about the paper's system only
        pbounds = _general_bounds(gains, bounds)
        curve = getattr(net, "curve", None)
        sim = None
        theorems = [_decay_claim(spectrum)]
        if simulate and curve is not None:
            try:
                sim = scenario.simulate()
            except ParameterError as exc:  # e.g. a free anchor the curve does not satisfy
                theorems.append(Claim(f"the {curve.family} formation is reached", None, str(exc)))
            if sim is not None:
                theorems.append(_curve_claim(curve, sim))
        if law is not None:
            # simulated when the target x̄ is an equilibrium of the network (else the error
            # coordinates do not apply and simulate() refuses it)
            held = net.equilibrium_residual() <= 1e-12 * max(  # type: ignore[attr-defined]
                1.0, float(np.abs(net.formation.coefficients).max())
            )
            sim = scenario.simulate() if simulate and spectrum.stable and held else None
            rejection = _rejection_claim(scenario, spectrum, sim)
            if rejection is not None:
                theorems.append(rejection)
                comparison = _proportional_twin(scenario) if sim is not None else None
    try:
        anchor = anchor_offset_study(scenario, simulate=simulate)
    except ParameterError:  # the offset setting cannot be simulated (see the claims)
        anchor = anchor_offset_study(scenario, simulate=False)
    verdict = _verdict(scenario, spectrum, pc, tc, stability, gains, bounds, theorems)
    return Certificate(
        scenario,
        spectrum,
        pc,
        tc,
        stability,
        gains,
        bounds,
        lmis,
        pbounds,
        theorems,
        verdict,
        sim,
        tuple(skipped),
        anchor,
        comparison,
    )


def _optional_list(x: Any) -> Any:
    return None if x is None else np.asarray(x).tolist()


def _curve_claim(curve: Any, sim: SimulationResult) -> Claim:
    """The curved formation is reached: final L2 error against 1e-3 of the curve's size."""
    final, size = float(sim.formation_error[-1]), curve.size()
    return Claim(
        f"the {curve.family} formation is reached: ‖y(T)‖ < 1e-3 × its size",
        bool(final < 1e-3 * size),
        f"simulated ‖y({sim.time[-1]:g})‖ = {final:.4g} on the chain of N = {sim.n_agents} "
        f"agents, {final / size:.3g} of the curve's size {size:.4g} (the chain settles O(h²) "
        "from the curve: finite differences are exact only on lines)",
    )


_NO_15 = (
    f"evaluated by dense eigenvalues of the (2N + 2)-square matrix up to N = "
    f"{DENSE_CHECK_MAX_AGENTS} only; its largest eigenvalue is 0 up to rounding (for D = dI "
    "the σ3 term cancels D ⊗ WL exactly), so a banded Cholesky cannot decide it"
)


def _stability(
    spec: SpectrumResult, lyap: LMICertificate, tc: TightCondition, n: int
) -> StabilityCertificate:
    if not spec.stable:
        status = "failed" if spec.unstable else "inconclusive"  # zero within rounding
        return StabilityCertificate(
            status, "spectrum", None, lyap.reason, n, growth_rate=-spec.decay_rate
        )
    if lyap.verified and lyap.solver == "none":
        return StabilityCertificate(
            "verified",
            "natural functional P = D⁻¹ ⊗ W (no solver), verified by banded Cholesky "
            "with a rounding allowance",
            lyap.margin,
            lyap.reason,
            n,
        )
    if lyap.verified and lyap.structure == "lyapunov-equation":
        return StabilityCertificate(
            "verified",
            f"Lyapunov equation AᵀP + PA = −I ({lyap.solver}, no LMI solver), P re-verified "
            "by eigenvalues with a rounding margin",
            lyap.margin,
            lyap.reason,
            n,
        )
    if lyap.verified:
        return StabilityCertificate(
            "verified",
            f"Lyapunov LMI ({lyap.structure} P, cvxpy + {lyap.solver}), re-verified "
            "by eigenvalues with a rounding margin",
            lyap.margin,
            lyap.reason,
            n,
        )
    if tc.chain_verified and tc.n_agents == n:
        return StabilityCertificate(
            "verified",
            "natural functional P = D⁻¹ ⊗ W (no solver), verified by eigenvalues "
            "with a rounding margin",
            tc.chain_margin,
            f"the LMI gave: {lyap.reason}; the natural functional proves stability",
            n,
        )
    return StabilityCertificate("inconclusive", "none", None, lyap.reason, n)


def _general_bounds(
    gains: dict[str, GainResult], bounds: dict[str, LMICertificate | None]
) -> dict[str, Any]:
    """Per channel: the verified LMI bound, the chain's H∞ and the PDE's closed form."""
    out: dict[str, Any] = {}
    for ch, g in gains.items():
        cert = bounds.get(ch)
        out[ch] = {
            "lmi_optimal_bound": cert.value if cert is not None and cert.verified else None,
            "hinf": g.to_dict()["hinf"],
            "analytic": g.analytic,
        }
    out["note"] = (
        "the paper's hand bounds (15)/Lemma 1 concern the paper's system only; lmi_optimal_bound: "
        "the verified bounded-real LMI; hinf: frequency sweep on the chain; analytic: the "
        "PDE's H∞ (DC gain of the two-point BVP where the peak is provably at ω = 0)"
    )
    return out


def _decay_claim(spec: SpectrumResult) -> Claim:
    return Claim(
        "with w = 0, y(θ, t) → 0 (exponential stability of the closed loop)",
        spec.stable,
        f"the chain's slowest eigenvalue has real part {-spec.decay_rate:.6g}"
        + (
            ""
            if spec.analytic_decay_rate is None
            else f"; PDE (closed form): {-spec.analytic_decay_rate:.6g}"
        ),
    )


REJECTION_RTOL = 1e-9
"""A steady formation error below this fraction of ‖w̄‖ counts as zero (rounding of the
linear solve; the PI loop's exact steady error is 0)."""


def _steady_formation_error(net: Any, n: int, wbar: Any) -> float:
    """‖z_∞‖ = ‖C_z (−A)⁻¹ B_w w̄‖ of the closed-loop chain (a linear solve; A stable)."""
    ops = net.operators(n)
    a = ops.closed_loop_A(net.gain).toarray()
    x = np.linalg.solve(-a, np.asarray(ops.B_w) @ np.asarray(wbar, dtype=float))
    return float(np.linalg.norm(ops.C_z @ x))


def _proportional_twin(scenario: Scenario) -> SimulationResult | None:
    """The PI scenario simulated under the proportional law (9) with the same K (None for
    other laws, or when that loop is not stable)."""
    from ..leaders import PILeader

    net = scenario.network
    if not isinstance(getattr(net, "leader_law", None), PILeader):
        return None
    prop = net.replace(leader_law=None)  # type: ignore[attr-defined]
    if not closed_loop_spectrum(prop, scenario.n_agents).stable:
        return None
    return scenario.with_changes(network=prop).simulate()


def _rejection_claim(
    scenario: Scenario, spec: SpectrumResult, sim: SimulationResult | None
) -> Claim | None:
    """Constant-limit w: does the leader law drive the formation error to zero? Next to the
    proportional law (9) with the same K, whose chain settles on y = θ(I + K)⁻¹w̄."""
    from ..leaders import PILeader

    net, n = scenario.network, scenario.n_agents
    limit = scenario.disturbance.limit()
    if limit is None or not np.any(limit) or not spec.stable:
        return None
    wbar = np.asarray(limit, dtype=float)
    steady = _steady_formation_error(net, n, wbar)
    holds = steady <= REJECTION_RTOL * float(np.linalg.norm(wbar))
    evidence = (
        f"w → w̄ = {wbar.tolist()}: the closed-loop chain's equilibrium (linear solve, "
        f"N = {n}) has ‖y_∞‖ = {steady:.3g}"
    )
    if sim is not None:
        evidence += f"; simulated ‖y(T = {sim.time[-1]:g})‖ = {sim.formation_error[-1]:.3g}"
    law = net.leader_law  # type: ignore[attr-defined]
    if isinstance(law, PILeader):
        prop = net.replace(leader_law=None)  # type: ignore[attr-defined]
        if closed_loop_spectrum(prop, n).stable:
            offset = _steady_formation_error(prop, n, wbar)
            evidence += (
                f"; the proportional law (9) with the same K leaves ‖y_∞‖ = {offset:.6g}"
                + (" (y = θ(I + K)⁻¹w̄)" if prop.is_paper_case else "")
            )
    return Claim(
        f"constant disturbance: the {net.leader_summary['law']} leader drives the formation "  # type: ignore[attr-defined]
        "error to zero",
        bool(holds),
        evidence,
    )


def _paper_bounds(
    scenario: Scenario, gains: dict[str, GainResult], bounds: dict[str, LMICertificate | None]
) -> dict[str, Any]:
    net, n = scenario.network, scenario.n_agents
    out = paper_gain_bounds(net)
    finite = gains[CHANNELS[0]].status == "finite"  # functional_gain_bound: dense or banded
    for ch in CHANNELS:
        cert = bounds.get(ch)
        out[ch] = {
            "paper_formula_bound": out["l2_gain_bound"]
            if ch == "w->leader_error"
            else out["formation_l2_gain_bound"],
            "paper_V_bound": functional_gain_bound(net, n, channel=ch, weighting="paper")
            if finite
            else None,
            "D_inverse_V_bound": functional_gain_bound(net, n, channel=ch, weighting="D-inverse")
            if finite
            else None,
            "lmi_optimal_bound": cert.value
            if cert is not None and cert.verified and cert.solver != "none"
            else None,
            "hinf": gains[ch].to_dict()["hinf"],
            "analytic": gains[ch].analytic,
        }
    out["note"] = (
        "paper_formula_bound: the hand bound from (15) and Lemma 1 (PDE); "
        "paper_V_bound / D_inverse_V_bound: the best γ that c·(I ⊗ W) / "
        "c·(D⁻¹ ⊗ W) proves on the chain (verified, no solver); lmi_optimal_bound: "
        "the verified bounded-real LMI solved by cvxpy (null when the natural route is used: "
        "its bound is D_inverse_V_bound); hinf: frequency sweep on the chain"
    )
    return out


def _claims(
    scenario: Scenario,
    spec: SpectrumResult,
    pc: PaperCondition,
    tc: TightCondition,
    sim: SimulationResult | None,
    n: int,
) -> list[Claim]:
    net = scenario.network
    w = scenario.disturbance
    claims: list[Claim] = []
    cond = f"σ2 = {pc.sigma2:.4g} {'<' if pc.holds else '≥'} σ1 = {pc.sigma1:.4g}"

    claim15 = "(15): V̇ ≤ (σ2 − σ1)|y(1)|² − σ3∫|y_θ|² + ¼|w|² with V = ½∫|y|²"
    if n <= DENSE_CHECK_MAX_AGENTS:
        ok, lam = dissipation_inequality(net, n)
        claims.append(
            Claim(
                claim15,
                bool(ok),
                f"as a matrix inequality on the chain (N = {n}): largest eigenvalue {lam:.3g} "
                f"({'≤ 0 up to rounding' if ok else '> 0'})",
            )
        )
    else:
        claims.append(Claim(claim15, None, f"not evaluated for N = {n}: {_NO_15}"))

    # stability and the condition
    if spec.stable and not pc.holds:
        claims.append(
            Claim(
                "σ2 < σ1 is needed for the stability results (Theorems 1–3)",
                False,
                f"{cond}, yet the chain is exponentially stable "
                f"(decay rate {spec.decay_rate:.6g}); "
                f"the tight condition λmin(K + Kᵀ) = {tc.lambda_min_K_sym:.4g} > −2 "
                f"{'holds' if tc.holds else 'does not hold'}",
            )
        )

    if sim is not None:
        claims.append(_theorem1(sim, w, pc, cond))
    claims.append(_theorem2(scenario, spec, pc, cond, sim))
    claims.append(
        Claim(
            "Theorem 3: with w = 0, y(θ, t) → 0 (assumes σ2 < σ1)",
            spec.stable,
            f"{cond}; the chain's slowest eigenvalue has real part {-spec.decay_rate:.6g}, so "
            f"{'every solution decays' if spec.stable else 'solutions do not all decay'}",
        )
    )
    claims.append(_corollary1(scenario))
    return claims


def _theorem1(sim: SimulationResult, w: Any, pc: PaperCondition, cond: str) -> Claim:
    e2 = sim.formation_error**2
    w2 = square_integral(w, sim.time)
    rhs = e2[0] + 0.5 * w2
    ratio = float(np.max(e2 / np.maximum(rhs, 1e-300)))
    ok = bool(np.all(e2 <= rhs * (1 + 1e-9) + 1e-15))
    return Claim(
        "Theorem 1: ∫|y(t)|²dθ ≤ ∫|y₀|²dθ + ½∫₀ᵗ|w|² (assumes σ2 < σ1)",
        ok,
        f"{cond}; along the simulated trajectory (N = {sim.n_agents}, t ≤ {sim.time[-1]:g}) "
        f"the largest ratio of the left to the right side is {ratio:.4g}",
    )


def _theorem2(
    scenario: Scenario,
    spec: SpectrumResult,
    pc: PaperCondition,
    cond: str,
    sim: SimulationResult | None,
) -> Claim:
    claim = "Theorem 2: for bounded w, ∫|y|²dθ → 0 (assumes σ2 < σ1)"
    net = scenario.network
    w = scenario.disturbance
    final = "" if sim is None else f"; simulated ‖y(T)‖ = {sim.formation_error[-1]:.4g}"
    if not spec.stable:
        state = "unstable" if spec.unstable else "not exponentially stable (marginal)"
        return Claim(claim, False, f"{cond}; the closed loop is {state}{final}")
    limit = w.limit()
    if limit is not None:
        steady = np.linalg.solve(np.eye(2) + net.gain, limit)
        if not np.any(limit):
            return Claim(
                claim, True, f"{cond}; w(t) → 0 and the loop is stable, so the error decays{final}"
            )
        ops = ChainOperators(scenario.n_agents, net.diffusion)
        chain_offset = float(
            np.sqrt(np.dot(ops.chain.weights, ops.chain.theta**2)) * np.linalg.norm(steady)
        )
        pde_offset = float(np.linalg.norm(steady) / np.sqrt(3.0))
        return Claim(
            claim,
            False,
            f"Theorem 2 does not hold for this disturbance: w → {limit.tolist()} (bounded, not "
            f"decaying) and the error does not converge to zero: it settles on "
            f"y = θ(I + K)⁻¹w̄ = θ·{np.round(steady, 6).tolist()}, ‖y‖ → {chain_offset:.6g} "
            f"(chain, N = {scenario.n_agents}; PDE: {pde_offset:.6g}){final}",
        )
    kind = w.to_dict().get("kind")
    if kind == "sine":
        freq = float(w.frequency)  # type: ignore[attr-defined]
        phasor = w.amplitude * np.exp(1j * w.phase)  # type: ignore[attr-defined]
        frd = frequency_response(
            net, scenario.n_agents, [freq], channel="w->formation_error", reduce=True
        )
        h = np.asarray(frd.frdata)[:, :, 0]
        rms = float(np.linalg.norm(h @ phasor) / np.sqrt(2.0))
        holds = rms == 0.0
        return Claim(
            claim,
            holds,
            f"Theorem 2 does not hold for this disturbance: a sine at "
            f"{freq:g} rad/s keeps the error oscillating with RMS ‖y‖ ≈ {rms:.4g} "
            f"(frequency response of the chain){final}"
            if not holds
            else final,
        )
    return Claim(claim, None, f"{cond}; w has no known limit: not decided{final}")


def _corollary1(scenario: Scenario) -> Claim:
    from ..model import FormationNetwork

    net0 = FormationNetwork(scenario.network.diffusion, np.zeros((2, 2)))
    n = scenario.n_agents
    spec0 = closed_loop_spectrum(net0, n)
    pc0 = paper_condition(net0)
    dmin = float(np.linalg.eigvalsh(net0.diffusion)[0])
    return Claim(
        "Corollary 1: with no leader control (K = 0) the swarm reaches consensus, under σ2 < σ1",
        False,
        f"for K = 0, σ1 = {pc0.sigma1:.3g} ≤ σ2 = {pc0.sigma2:.4g}, so the hypothesis can never "
        f"hold; yet the chain with K = 0 is exponentially stable with decay rate "
        f"{spec0.decay_rate:.6g} (N = {n}; PDE limit d_min π²/4 = {dmin * np.pi**2 / 4:.6g} for "
        f"the Neumann leader, d_min π² = {dmin * np.pi**2:.6g} if the leader is held at 0 as "
        f"in the corollary's Dirichlet reading)",
    )


def _verdict(
    scenario: Scenario,
    spec: SpectrumResult,
    pc: PaperCondition,
    tc: TightCondition,
    stab: StabilityCertificate,
    gains: dict[str, GainResult],
    bounds: dict[str, LMICertificate | None],
    theorems: list[Claim],
) -> str:
    n = scenario.n_agents
    parts: list[str] = []
    if stab.status == "verified":
        parts.append(
            f"Certified for the chain of N = {n} agents: the closed loop is "
            f"exponentially stable ({stab.method})."
        )
    elif stab.status == "failed":
        parts.append(
            f"Not stable: the closed-loop chain of N = {n} agents is unstable "
            f"(decay rate {spec.decay_rate:.6g} "
            f"{'< 0' if spec.decay_rate < 0 else '= 0 up to rounding: marginal'}); "
            "nothing is certified."
        )
    else:
        parts.append(f"Stability of the chain of N = {n} agents is not certified: {stab.reason}")
    for ch in gains:
        cert = bounds.get(ch)
        if cert is not None and cert.verified and cert.value is not None:
            parts.append(
                f"L2 gain {ch} ≤ {cert.value:.6g} (verified; H∞ on the chain "
                f"{gains[ch].hinf:.6g})."
            )
    if not pc.holds and stab.status == "verified" and scenario.network.is_paper_case:
        parts.append(
            f"The paper's condition does not hold (σ2 = {pc.sigma2:.4g} ≥ σ1 = {pc.sigma1:.4g}), "
            f"but the system is certified stable by a {stab.method.split(', re-verified')[0]}."
        )
    if spec.analytic_decay_rate is not None:
        known = [ch for ch in gains if gains[ch].analytic is not None]
        parts.append(
            f"Continuum limit (a PDE statement, not certified): decay rate "
            f"{spec.analytic_decay_rate:.6g}"
            + (
                "; analytic gains "
                + ", ".join(f"{ch} = {_fmt(gains[ch].analytic)}" for ch in known)
                if known
                else ""
            )
            + "."
        )
    for c in theorems:
        if c.claim.startswith("Theorem 2") and c.holds is False and "does not hold" in c.evidence:
            parts.append(c.evidence.split("; simulated")[0] + ".")
    return " ".join(parts)
