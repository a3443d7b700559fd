r"""LMI certificates with cvxpy + Clarabel, verified independently of the solver.

Three certificates for a closed-loop channel (A, B, C):

Lyapunov stability
    :math:`P \succ 0,\ A^T P + P A \prec 0`.
Decay rate
    :math:`A^T P + P A + 2\alpha P \preceq 0`: every solution decays like :math:`e^{-\alpha t}`
    in the P-norm. The reported α is the largest that the verified P proves,
    :math:`\alpha = \tfrac12 \lambda_{\min}(-(A^TP + PA), P)`.
Bounded-real lemma
    :math:`\begin{bmatrix} A^TP + PA + C^TC & PB \\ B^TP & -\gamma^2 I \end{bmatrix} \prec 0`
    proves :math:`\|z\|_{L_2} \le \gamma \|w\|_{L_2}` from rest, i.e.
    :math:`\|H\|_\infty \le \gamma`.

Solve, then verify. The solver's P is symmetrised and re-checked with plain numpy/scipy:
the strict inequalities must hold with a margin that covers the rounding in forming the
matrices (Weyl's inequality: a computed symmetric matrix is within :math:`c\,n\,\epsilon`
of the exact one in norm). The γ reported is the smallest that the *verified* P proves,
:math:`\gamma^2 = \lambda_{\max}(B^TP(-Q)^{-1}PB)(1 + \delta)` with
:math:`Q = A^TP + PA + C^TC`, confirmed on the full block matrix — never the solver's
raw γ, which solver tolerance can put below the true gain.

Status: ``verified`` (the check passed), ``failed`` (the LMI is infeasible, e.g. the loop
is unstable), ``inconclusive`` (no solver, solver error or inaccurate status, or a P that
does not pass the check), each with its reason.

P structures: ``"dense"`` (any symmetric P, small N) and ``"block-diagonal"`` (one 2 × 2
block per agent; contains the chain's natural functionals D⁻¹ ⊗ W and ½ I ⊗ W, and scales).
The solve is done in the coordinates :math:`\tilde y = S y`, :math:`S = D^{-1/2} \otimes W^{1/2}`,
where those functionals become the identity; the verification uses the original (A, B, C).
"""

from __future__ import annotations

import logging
import time
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg as la
import scipy.sparse as sp
from numpy.typing import NDArray

from ..discretize import Operators
from ..errors import ParameterError
from ..model import FormationNetwork
from .gains import channel_operator

__all__ = [
    "STRUCTURES",
    "LMICertificate",
    "bounded_real_certificate",
    "decay_rate_certificate",
    "lyapunov_certificate",
    "lyapunov_equation_certificate",
    "verify_bounded_real",
    "verify_decay_rate",
    "verify_lyapunov",
]

log = logging.getLogger(__name__)

STRUCTURES = ("dense", "block-diagonal")
EPS = np.finfo(float).eps
ROUNDING_FACTOR = 100.0
"""Verification margin: c·n·ε·(matrix scale) with c = ROUNDING_FACTOR."""

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class LMICertificate:
    """A solved and independently verified LMI certificate.

    Attributes
    ----------
    kind : str
        "lyapunov", "decay_rate" or "bounded_real".
    status : str
        "verified", "failed" or "inconclusive".
    reason : str
        Why: the solver status, the verification margin, or what failed.
    value : float or None
        The verified quantity: γ (bounded_real), α (decay_rate); None for lyapunov.
    solver_value : float or None
        The solver's raw γ or α, for comparison only (never a bound).
    margin : float or None
        Relative verification margin: −λmax(LMI)/‖LMI‖ of the checked matrix.
    """

    kind: str
    channel: str | None
    structure: str
    status: str
    reason: str
    value: float | None
    solver_value: float | None
    margin: float | None
    solver: str
    solver_status: str | None
    solve_seconds: float
    n_agents: int
    P: FloatArray | None = field(default=None, repr=False, compare=False)

    @property
    def verified(self) -> bool:
        return self.status == "verified"

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "channel": self.channel,
            "structure": self.structure,
            "status": self.status,
            "reason": self.reason,
            "value": self.value,
            "solver_value": self.solver_value,
            "margin": self.margin,
            "solver": self.solver,
            "solver_status": self.solver_status,
            "solve_seconds": self.solve_seconds,
            "n_agents": self.n_agents,
        }


# -- verification (plain numpy/scipy) ---------------------------------------------------
@dataclass(frozen=True)
class Verification:
    ok: bool
    value: float | None
    margin: float | None
    reason: str


def _sym(m: FloatArray) -> FloatArray:
    return 0.5 * (m + m.T)


def _tolerance(m: FloatArray) -> float:
    """Rounding allowance for the eigenvalues of a computed symmetric matrix."""
    return ROUNDING_FACTOR * m.shape[0] * EPS * max(float(np.abs(m).sum(axis=1).max()), 1e-300)


def _negdef_margin(m: FloatArray) -> tuple[bool, float]:
    """Is m ≺ 0 beyond rounding? Return (ok, relative margin −λmax/‖m‖₁)."""
    try:
        lam = float(la.eigvalsh(m, subset_by_index=[m.shape[0] - 1, m.shape[0] - 1])[0])
    except la.LinAlgError:  # LAPACK ?syevr can fail ("Internal Error") on exact structure
        lam = float(la.eigvalsh(m, driver="ev")[-1])
    scale = max(float(np.abs(m).sum(axis=1).max()), 1e-300)
    return lam < -_tolerance(m), -lam / scale


def verify_lyapunov(A: Any, P: FloatArray) -> Verification:
    """Check P ≻ 0 and AᵀP + PA ≺ 0 with the rounding margin."""
    a = A.toarray() if sp.issparse(A) else np.asarray(A, dtype=float)
    p = _sym(np.asarray(P, dtype=float))
    if not np.all(np.isfinite(p)):
        return Verification(False, None, None, "P has non-finite entries")
    ok_p, _ = _negdef_margin(-p)
    if not ok_p:
        return Verification(False, None, None, "P is not positive definite beyond rounding")
    q = _sym(a.T @ p + p @ a)
    ok_q, margin = _negdef_margin(q)
    if not ok_q:
        return Verification(
            False, None, margin, f"AᵀP + PA is not negative definite (margin {margin:.3g})"
        )
    return Verification(True, None, margin, f"P ≻ 0 and AᵀP + PA ≺ 0, margin {margin:.3g}")


def verify_decay_rate(A: Any, P: FloatArray) -> Verification:
    """The largest α that P proves: AᵀP + PA + 2αP ≺ 0, checked with the rounding margin."""
    base = verify_lyapunov(A, P)
    if not base.ok:
        return base
    a = A.toarray() if sp.issparse(A) else np.asarray(A, dtype=float)
    p = _sym(np.asarray(P, dtype=float))
    q0 = _sym(a.T @ p + p @ a)
    lam = float(la.eigh(-q0, p, eigvals_only=True, subset_by_index=[0, 0])[0])
    alpha = 0.5 * lam
    for shrink in (1e-9, 1e-7, 1e-5, 1e-3):
        cand = alpha * (1.0 - shrink)
        ok, margin = _negdef_margin(_sym(q0 + 2.0 * cand * p))
        if ok:
            return Verification(True, cand, margin, f"decay rate α = {cand:.10g} proved by P")
    return Verification(False, None, None, "no decay rate could be confirmed beyond rounding")


def verify_bounded_real(A: Any, B: FloatArray, C: Any, P: FloatArray) -> Verification:
    """The smallest γ that P proves in the bounded-real LMI, confirmed on the block matrix."""
    a = A.toarray() if sp.issparse(A) else np.asarray(A, dtype=float)
    c = C.toarray() if sp.issparse(C) else np.asarray(C, dtype=float)
    b = np.asarray(B, dtype=float)
    p = _sym(np.asarray(P, dtype=float))
    if not np.all(np.isfinite(p)):
        return Verification(False, None, None, "P has non-finite entries")
    # Without P ≻ 0 the block inequality proves nothing: an indefinite P satisfies it for
    # unstable loops too.
    ok_p, _ = _negdef_margin(-p)
    if not ok_p:
        return Verification(False, None, None, "P is not positive definite beyond rounding")
    q = _sym(a.T @ p + p @ a + c.T @ c)
    ok_q, _ = _negdef_margin(q)
    if not ok_q:
        return Verification(False, None, None, "AᵀP + PA + CᵀC is not negative definite")
    try:
        chol = la.cholesky(-q, lower=True)
    except la.LinAlgError:
        return Verification(False, None, None, "−(AᵀP + PA + CᵀC) has no Cholesky factor")
    pb = p @ b
    x = la.solve_triangular(chol, pb, lower=True)
    g2 = float(np.linalg.eigvalsh(_sym(x.T @ x)).max())
    m = b.shape[1]
    for delta in (1e-9, 1e-7, 1e-5, 1e-3):
        gam2 = g2 * (1.0 + delta) + 1e-300
        block = np.block([[q, pb], [pb.T, -gam2 * np.eye(m)]])
        ok, margin = _negdef_margin(_sym(block))
        if ok:
            gamma = float(np.sqrt(gam2))
            return Verification(True, gamma, margin, f"γ = {gamma:.10g} proved by P")
    return Verification(False, None, None, "the block LMI could not be confirmed beyond rounding")


# -- solving (cvxpy + Clarabel) ---------------------------------------------------------
def _scaling(ops: Operators) -> FloatArray:
    """S = D^{-1/2} ⊗ W^{1/2} (dense 2m×2m, block structure; m state nodes), and the
    identity on a leader law's own states (the PI law's ξ) beyond the chain's 2m."""
    dm = la.sqrtm(np.linalg.inv(ops.diffusion)).real
    s = np.kron(dm, np.diag(np.sqrt(ops.weights)))
    extra = ops.n_states - s.shape[0]
    return s if extra == 0 else la.block_diag(s, np.eye(extra))


def _p_variable(cp: Any, ops: Operators, structure: str) -> tuple[Any, Any]:
    n_agents, n = ops.n_nodes, ops.n_states
    if structure == "dense":
        p = cp.Variable((n, n), symmetric=True)
        return p, p
    if structure == "block-diagonal" and n != 2 * n_agents:
        raise ParameterError(
            f"`structure` = {structure!r} (one 2 × 2 block per agent) has no place for the "
            f"leader law's {n - 2 * n_agents} own states; use 'dense'"
        )
    if structure == "block-diagonal":
        d0 = cp.Variable(n_agents)
        d1 = cp.Variable(n_agents)
        off = cp.Variable(n_agents)
        p = cp.bmat([[cp.diag(d0), cp.diag(off)], [cp.diag(off), cp.diag(d1)]])
        return p, p
    raise ParameterError(f"`structure` must be one of {list(STRUCTURES)}, got {structure!r}")


def _solve(problem: Any, solver: str) -> tuple[str | None, str, float]:
    """Run the solver; return (status, message, seconds). Errors become a status."""
    import cvxpy as cp

    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            # "Solution may be inaccurate": the status says so and verification decides
            warnings.filterwarnings("ignore", message="Solution may be inaccurate")
            problem.solve(solver=getattr(cp, solver), verbose=False)
    except cp.error.SolverError as exc:
        return None, f"solver error: {exc}", time.perf_counter() - t0
    except Exception as exc:  # a solver crash must not become "verified"
        return None, f"solver raised {type(exc).__name__}: {exc}", time.perf_counter() - t0
    return str(problem.status), str(problem.status), time.perf_counter() - t0


def _import_cvxpy(solver: str) -> tuple[Any, str | None]:
    try:
        import cvxpy as cp
    except ImportError as exc:  # pragma: no cover - a runtime dependency
        return None, f"cvxpy is not installed ({exc})"
    if solver not in cp.installed_solvers():
        return None, f"solver {solver} is not installed"
    return cp, None


def _status_from_solver(status: str | None) -> tuple[str, str] | None:
    """Map a solver status to a final (status, reason), or None when P may be verified."""
    if status is None:
        return None
    if status == "optimal":
        return None
    if status in ("infeasible", "infeasible_inaccurate"):
        return "failed", f"the LMI is infeasible (solver status {status})"
    if status == "optimal_inaccurate":
        return "inconclusive", "the solver returned an inaccurate solution (optimal_inaccurate)"
    return "inconclusive", f"solver status {status}"


def _certificate(
    kind: str,
    channel: str | None,
    structure: str,
    n_agents: int,
    solver: str,
    run: Any,
) -> LMICertificate:
    def unproved(
        status: str, reason: str, solver_status: str | None, seconds: float
    ) -> LMICertificate:
        return LMICertificate(
            kind,
            channel,
            structure,
            status,
            reason,
            None,
            None,
            None,
            solver,
            solver_status,
            seconds,
            n_agents,
        )

    cp, missing = _import_cvxpy(solver)
    if cp is None:
        return unproved("inconclusive", str(missing), None, 0.0)
    problem, p_full, raw_value, verify = run(cp)
    status, message, seconds = _solve(problem, solver)
    if status is None:
        return unproved("inconclusive", message, None, seconds)
    final = _status_from_solver(status)
    if final is not None:
        return unproved(final[0], final[1], status, seconds)
    p_val = p_full()
    if p_val is None or not np.all(np.isfinite(p_val)):
        return unproved("inconclusive", "the solver returned no usable P", status, seconds)
    check = verify(p_val)
    raw = raw_value()
    state = "verified" if check.ok else "inconclusive"
    reason = check.reason if check.ok else f"the solver's P does not pass: {check.reason}"
    return LMICertificate(
        kind,
        channel,
        structure,
        state,
        reason,
        check.value,
        raw,
        check.margin,
        solver,
        status,
        seconds,
        n_agents,
        p_val,
    )


def lyapunov_certificate(
    network: FormationNetwork,
    n_agents: int,
    *,
    structure: str = "dense",
    solver: str = "CLARABEL",
) -> LMICertificate:
    """Lyapunov stability of the closed-loop chain: P ≻ 0, AᵀP + PA ≺ 0, verified."""
    return _lyapunov_like(network, n_agents, structure, solver, decay=None)


def decay_rate_certificate(
    network: FormationNetwork,
    n_agents: int,
    *,
    target: float,
    structure: str = "dense",
    solver: str = "CLARABEL",
) -> LMICertificate:
    """Certify decay rate ≥ α: solve AᵀP + PA + 2·target·P ⪯ 0 and verify the α P proves.

    ``target`` is the rate aimed for (e.g. slightly below the spectral decay rate).
    """
    return _lyapunov_like(network, n_agents, structure, solver, decay=float(target))


def _lyapunov_like(
    network: FormationNetwork, n_agents: int, structure: str, solver: str, decay: float | None
) -> LMICertificate:
    ops = network.operators(n_agents)
    n_agents = ops.chain.n_agents
    a = ops.closed_loop_A(network.gain).toarray()
    s = _scaling(ops)
    s_inv = np.linalg.inv(s)
    at = s @ a @ s_inv  # Ã = S A S⁻¹: P = Sᵀ P̃ S
    kind = "lyapunov" if decay is None else "decay_rate"

    def run(cp: Any) -> tuple[Any, Any, Any, Any]:
        p, _ = _p_variable(cp, ops, structure)
        eye = np.eye(ops.n_states)
        lhs = at.T @ p + p @ at
        if decay is None:
            cons = [p >> eye, _symexpr(cp, lhs) << -eye]
        else:
            cons = [p >> eye, _symexpr(cp, lhs + 2.0 * decay * p) << 0]
        t = cp.Variable()
        cons.append(p << t * eye)
        prob = cp.Problem(cp.Minimize(t), cons)

        def p_full() -> FloatArray | None:
            if p.value is None:
                return None
            return s.T @ _sym(np.asarray(p.value, dtype=float)) @ s

        def verify(pv: FloatArray) -> Verification:
            return verify_lyapunov(a, pv) if decay is None else verify_decay_rate(a, pv)

        return prob, p_full, (lambda: decay), verify

    return _certificate(kind, None, structure, n_agents, solver, run)


def lyapunov_equation_certificate(
    network: FormationNetwork, n_agents: int, *, target: float | None = None
) -> LMICertificate:
    r"""Stability (``target`` None) or a decay rate, with P from a Lyapunov *equation*.

    Solver-free: P solves :math:`(A + \alpha I)^T P + P (A + \alpha I) = -I` (scipy's
    ``solve_continuous_lyapunov``, in the scaled coordinates of the LMIs, α = ``target``
    or 0), and is then verified like an LMI's P: :func:`verify_lyapunov`, and for a decay
    rate :func:`verify_decay_rate`, whose value is the largest α the P proves beyond its
    rounding margin (≥ ``target`` in exact arithmetic: :math:`-(A^TP + PA) = I + 2\alpha P`).
    The kind is ``"lyapunov"`` or ``"decay_rate"``, the structure ``"lyapunov-equation"``.
    """
    ops = network.operators(n_agents)
    n_ag = ops.chain.n_agents
    a = ops.closed_loop_A(network.gain).toarray()
    s = _scaling(ops)
    alpha = 0.0 if target is None else float(target)
    at = s @ a @ np.linalg.inv(s) + alpha * np.eye(a.shape[0])
    kind = "lyapunov" if target is None else "decay_rate"
    solver = "scipy.linalg.solve_continuous_lyapunov"
    t0 = time.perf_counter()
    try:
        pt = la.solve_continuous_lyapunov(at.T, -np.eye(a.shape[0]))
    except (la.LinAlgError, ValueError) as exc:
        return LMICertificate(
            kind,
            None,
            "lyapunov-equation",
            "inconclusive",
            f"{solver} failed: {exc}",
            None,
            None,
            None,
            solver,
            None,
            time.perf_counter() - t0,
            n_ag,
        )
    seconds = time.perf_counter() - t0
    p = s.T @ _sym(pt) @ s
    check = verify_lyapunov(a, p) if target is None else verify_decay_rate(a, p)
    state = "verified" if check.ok else "inconclusive"
    reason = (
        check.reason if check.ok else f"the Lyapunov equation's P does not pass: {check.reason}"
    )
    return LMICertificate(
        kind,
        None,
        "lyapunov-equation",
        state,
        reason,
        check.value,
        None if target is None else alpha,
        check.margin,
        solver,
        None,
        seconds,
        n_ag,
        p,
    )


def _dc_scale(a: FloatArray, b: FloatArray, c: FloatArray) -> float:
    r"""β = σ_max(C A⁻¹ B) (the DC gain), 1 if A is singular: the solve uses B/β.

    The bounded-real LMI is homogeneous: P proves γ̂ for (A, B/β, C) iff it proves βγ̂ for
    (A, B, C), so dividing B by a gain estimate only conditions the solve (γ̂ ≈ 1, e.g.
    for distributed inputs with gains ≫ 1); the verification uses the original B. The
    paper's case keeps β = 1, so its numbers are unchanged.
    """
    try:
        h0 = c @ np.linalg.solve(a, b)
    except np.linalg.LinAlgError:
        return 1.0
    beta = float(np.linalg.norm(h0, 2)) if np.all(np.isfinite(h0)) else 0.0
    # a channel whose DC gain is zero (an integrator in the loop: PI) computes β as rounding
    # noise ~1e-17; scaling B by it would wreck the solve, so such a β counts as 0
    noise = np.sqrt(EPS) * float(np.linalg.norm(c, 2) * np.linalg.norm(b, 2)) / max(
        float(np.min(np.abs(np.linalg.eigvals(a)))), 1e-300
    )
    return beta if beta > noise else 1.0


def _symexpr(cp: Any, expr: Any) -> Any:
    return 0.5 * (expr + expr.T)


def bounded_real_certificate(
    network: FormationNetwork,
    n_agents: int,
    *,
    channel: str = "w->leader_error",
    structure: str = "dense",
    solver: str = "CLARABEL",
    backoff: float = 1e-6,
) -> LMICertificate:
    """An L2-gain upper bound γ ≥ ‖H‖∞ for a closed-loop channel, by the bounded-real lemma.

    The solver minimises γ² subject to the LMI with a small strictness ``backoff``
    (relative), which keeps the verified P away from the singular boundary; the γ
    reported is the one the verified P proves.
    """
    network.output(channel)  # ParameterError naming the network's channels
    op = channel_operator(network, n_agents, channel)
    ops = network.operators(n_agents)
    a = op.A.toarray()
    b = op.B
    c = op.C.toarray()
    s = _scaling(ops)
    s_inv = np.linalg.inv(s)
    beta = 1.0 if network.is_paper_case else _dc_scale(a, b, c)
    at, bt, ct = s @ a @ s_inv, s @ b / beta, c @ s_inv
    n, m = at.shape[0], bt.shape[1]
    n_ag = ops.chain.n_agents

    def run(cp: Any) -> tuple[Any, Any, Any, Any]:
        p, _ = _p_variable(cp, ops, structure)
        g = cp.Variable(nonneg=True)
        top = at.T @ p + p @ at + ct.T @ ct
        block = cp.bmat([[_symexpr(cp, top), p @ bt], [(p @ bt).T, -g * np.eye(m)]])
        scale = float(np.abs(ct.T @ ct).max()) + 1.0
        cons = [p >> 0, _symexpr(cp, block) << -backoff * scale * np.eye(n + m)]
        prob = cp.Problem(cp.Minimize(g), cons)

        def p_full() -> FloatArray | None:
            if p.value is None:
                return None
            return s.T @ _sym(np.asarray(p.value, dtype=float)) @ s

        def raw() -> float | None:
            return None if g.value is None else beta * float(np.sqrt(max(float(g.value), 0.0)))

        return prob, p_full, raw, (lambda pv: verify_bounded_real(a, b, c, pv))

    return _certificate("bounded_real", channel, structure, n_ag, solver, run)
