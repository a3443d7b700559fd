r"""O(N) verified certificates of the chain from its natural functional (no solver).

DESIGN.md §3: with the trapezoid weights W the chain's natural Lyapunov matrix is
:math:`P_0 = D^{-1} \otimes W`. For the closed loop
:math:`A = D \otimes L - \tfrac{2}{h} (DK) \otimes e_N e_N^T` one has, for *any* symmetric
positive definite D (because :math:`W_N = h/2` and :math:`WL` is symmetric),

.. math::

    P_0 A = I \otimes WL - K \otimes e_N e_N^T, \qquad
    A^T P_0 + P_0 A = 2\, I \otimes WL - (K + K^T) \otimes e_N e_N^T,

and :math:`-y^T (I \otimes WL)\,y = \sum_i |y_i - y_{i-1}|^2/h \ge |y_N|^2`. So
:math:`P_0` proves stability exactly when :math:`\lambda_{\min}(K + K^T) > -2` (the tight
condition, DESIGN.md §2), and for symmetric K the closed loop is :math:`P_0`-self-adjoint,
so :math:`P_0` then also proves the exact decay rate.

In agent-major order (``[y¹₁, y²₁, y¹₂, y²₂, …]``) every matrix of these LMIs is banded
(bandwidth 2; 3 for the bounded-real block with the two disturbance rows appended after
the leader), so each is checked by one banded Cholesky factorisation, O(N).

**What a successful check proves.** :func:`verify_banded_positive_definite` proves that the
*exact* symmetric matrix H, defined by exact arithmetic on the stored floating-point A, B,
C and P, satisfies :math:`H \succ s I`. Let :math:`\tilde H` be the computed matrix
(:math:`|\tilde H - H| \le \gamma_t F` entrywise, F the sum of the absolute values of the
terms, t the number of terms per entry), :math:`\Delta^2 = \mathrm{diag}(\tilde H) - s`,
and factor :math:`G' = \tilde H - sI - \tau \Delta^2` (banded, bandwidth w). Success of
LAPACK's ``dpbtrf`` gives :math:`R^TR = G' + E` with
:math:`|E| \le \tfrac{\gamma_{w+2}}{1 - \gamma_{w+2}}\,\delta\delta^T` on the band
(Higham, *Accuracy and Stability of Numerical Algorithms*, Thm. 10.3 and its proof,
with δ_i = ‖r_i‖ ≤ Δ_ii), so

.. math::

    \Delta^{-1}(H - sI)\Delta^{-1} \succeq \Bigl(\tau - (2w+1)\tfrac{\gamma_{w+2}}
    {1-\gamma_{w+2}} - \gamma_t \|\Delta^{-1}F\Delta^{-1}\|_\infty
    - 3\epsilon\max_i \tfrac{|\tilde H_{ii}| + s}{\Delta_{ii}^2}\Bigr) I .

The check takes τ equal to *twice* that allowance, so success proves
:math:`H \succeq sI + \tfrac{\tau}{2}\Delta^2 \succ sI`. The allowance is a few hundred
machine epsilons, independent of N (Jacobi scaling makes it relative to the diagonal);
what limits large N is only the condition of H itself (≈ N² for the chain's Laplacian),
which enters through the margin, not through the test. Subnormal underflow is not
modelled (the chain's entries are far from it).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as la
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.optimize import minimize_scalar

from ..discretize import Chain, ChainOperators
from ..errors import ParameterError
from ..model import FormationNetwork
from .gains import CHANNELS, channel_operator
from .lmi import LMICertificate

__all__ = [
    "DENSE_P_MAX_STATES",
    "WEIGHTINGS",
    "BandedCheck",
    "agent_major_order",
    "natural_bounded_real_certificate",
    "natural_decay_estimate",
    "natural_decay_rate_certificate",
    "natural_lyapunov_matrix",
    "natural_stability_certificate",
    "self_adjoint_decay_rate",
    "verify_banded_positive_definite",
]

FloatArray = NDArray[np.float64]
EPS = float(np.finfo(float).eps)
DENSE_P_MAX_STATES = 2000
"""Certificates keep the dense P (for cross-checks) up to this many states, else None."""

_INVERSE_ITERATIONS = 8
_BLOCK = 4


def _gamma(k: int) -> float:
    """Higham's γ_k = kε/(1 − kε) (with ε the machine epsilon, twice the unit roundoff)."""
    return k * EPS / (1.0 - k * EPS)


def agent_major_order(n_agents: int) -> NDArray[np.intp]:
    """Permutation from axis-major to agent-major state order.

    ``x_agent_major = x_axis_major[perm]`` with ``perm = [0, N, 1, N+1, …]``; in this order
    the chain's LMI matrices are banded (bandwidth 2).
    """
    n = int(n_agents)
    return np.arange(2 * n, dtype=np.intp).reshape(2, n).T.ravel()


def _abs(m: Any) -> sp.csr_matrix:
    out = sp.csr_matrix(m, copy=True)
    out.data = np.abs(out.data)
    return out


def _max_nnz(m: Any) -> int:
    """Largest number of stored entries in any row or column."""
    csr = sp.csr_matrix(m)
    rows = int(np.diff(csr.indptr).max(initial=0))
    cols = int(np.diff(csr.tocsc().indptr).max(initial=0))
    return max(rows, cols, 1)


def _lower_band(h: Any, width: int | None = None) -> tuple[FloatArray, int]:
    """LAPACK lower band storage ``ab[k, j] = h[j + k, j]`` and the bandwidth.

    ``width`` pads the storage to at least that many sub-diagonals.
    """
    csr = sp.csr_matrix(h)
    n = csr.shape[0]
    rows = np.repeat(np.arange(n), np.diff(csr.indptr))
    w = int(max(0, (rows - csr.indices).max(initial=0)))
    if width is not None:
        w = max(w, int(width))
    ab = np.zeros((w + 1, n))
    for k in range(min(w + 1, n)):
        ab[k, : n - k] = csr.diagonal(-k)
    return ab, w


def _bands(*mats: Any) -> list[FloatArray]:
    """Lower band storage of several matrices, padded to their common bandwidth."""
    width = max(_lower_band(m)[1] for m in mats)
    return [_lower_band(m, width)[0] for m in mats]


@dataclass(frozen=True)
class BandedCheck:
    """Outcome of :func:`verify_banded_positive_definite`.

    Attributes
    ----------
    ok : bool
        The banded Cholesky factorisation of the shifted matrix succeeded: H ≻ shift·I is
        proved for the exact matrix.
    shift : float
        The s in H ≻ s·I.
    lower_bound : float or None
        A proved lower bound on λmin(H) (≥ shift), None when not proved.
    tolerance : float
        The relative (Jacobi-scaled) rounding allowance τ used.
    bandwidth : int
    norm : float
        ‖H‖∞ (largest absolute row sum), for relative margins.
    reason : str
    """

    ok: bool
    shift: float
    lower_bound: float | None
    tolerance: float
    bandwidth: int
    norm: float
    reason: str


def verify_banded_positive_definite(
    h: Any, bound: Any, terms: int, *, shift: float = 0.0
) -> BandedCheck:
    r"""Prove :math:`H \succ s I` for a banded symmetric H by one shifted banded Cholesky.

    Parameters
    ----------
    h : sparse matrix
        The computed symmetric matrix :math:`\tilde H`, already in a banded order (only its
        lower triangle is read).
    bound : sparse matrix or None
        Symmetric F ≥ 0 with :math:`|\tilde H - H| \le \gamma_t F` entrywise, H the exact
        matrix (e.g. :math:`|A|^T|P| + |P||A|` for :math:`A^TP + PA`); None when
        :math:`\tilde H` is exact (stored data).
    terms : int
        t: the number of rounded operations per entry of :math:`\tilde H`.
    shift : float
        s ≥ 0.

    Returns
    -------
    BandedCheck
        ``ok`` proves λmin(H) ≥ ``lower_bound`` > s; the proof is in the module docstring.
    """
    if bound is None:
        return _verify_band(_lower_band(h)[0], None, terms, shift)
    ab, fb = _bands(h, bound)
    return _verify_band(ab, fb, terms, shift)


def _band_row_sums(ab: FloatArray, scale: FloatArray | None = None) -> FloatArray:
    """Row sums of |S H S| for the symmetric H in lower band storage (S = diag(scale))."""
    n = ab.shape[1]
    a = np.abs(ab)
    if scale is not None:
        a = a * scale[None, :]
    rows = a[0] * (1.0 if scale is None else scale)
    for k in range(1, ab.shape[0]):
        if k >= n:
            break
        v = a[k, : n - k] * (1.0 if scale is None else scale[k:])
        rows[k:] += v
        rows[: n - k] += v
    return rows


def _verify_band(ab: FloatArray, fb: FloatArray | None, terms: int, shift: float) -> BandedCheck:
    """:func:`verify_banded_positive_definite` on lower band storage (ab, and fb for F)."""
    w = ab.shape[0] - 1
    norm = float(_band_row_sums(ab).max()) if ab.size else 0.0
    if not np.all(np.isfinite(ab)):
        return BandedCheck(False, shift, None, np.inf, w, norm, "non-finite entries")
    diag = ab[0] - shift
    if np.any(diag <= 0.0):
        i = int(np.argmin(diag))
        return BandedCheck(
            False,
            shift,
            None,
            np.inf,
            w,
            norm,
            f"diagonal entry {i} is {ab[0, i]:.6g} ≤ shift {shift:.6g}: not positive definite",
        )
    inv_d = 1.0 / np.sqrt(diag)
    chol = (2 * w + 1) * _gamma(w + 2) / (1.0 - _gamma(w + 2))
    form = 0.0 if fb is None else _gamma(int(terms)) * float(_band_row_sums(fb, inv_d).max())
    rounding = 3.0 * EPS * float(np.max((np.abs(ab[0]) + shift) / diag))
    tau = 2.0 * (chol + form + rounding)
    if not tau < 0.5:
        return BandedCheck(
            False,
            shift,
            None,
            tau,
            w,
            norm,
            f"the rounding allowance τ = {tau:.3g} is too large for a conclusive check",
        )
    shifted = ab.copy()
    shifted[0] = diag * (1.0 - tau)
    try:
        la.cholesky_banded(shifted, lower=True, overwrite_ab=True, check_finite=False)
    except la.LinAlgError:
        return BandedCheck(
            False,
            shift,
            None,
            tau,
            w,
            norm,
            f"banded Cholesky of H − {shift:.3g}·I − τ·diag (τ = {tau:.3g}) failed: "
            "not positive definite beyond rounding",
        )
    lower = shift + 0.5 * tau * float(diag.min())
    return BandedCheck(
        True,
        shift,
        lower,
        tau,
        w,
        norm,
        f"banded Cholesky (bandwidth {w}) of H − {shift:.3g}·I − τ·diag succeeded, "
        f"τ = {tau:.3g}: λmin(H) ≥ {lower:.6g}",
    )


def _inverse_iteration(h: Any, band: FloatArray, mass: Any = None) -> float | None:
    """Estimate λmin of the banded SPD H (or of the pencil (H, M)) by subspace iteration.

    Block inverse iteration on a few vectors with Rayleigh–Ritz at every step (the two
    axes' slowest modes can be close, which slows single-vector iteration). The smallest
    Ritz value is an upper bound of λmin; it only chooses the shift that a verified check
    then proves. None when H has no Cholesky factor.
    """
    try:
        cb = la.cholesky_banded(band, lower=True, check_finite=False)
    except la.LinAlgError:
        return None
    n = band.shape[1]
    k = min(_BLOCK, n)

    def apply_mass(v: FloatArray) -> FloatArray:
        return v if mass is None else np.asarray(mass @ v)

    x = np.random.default_rng(12345).standard_normal((n, k))
    theta = np.full(k, np.inf)
    for _ in range(_INVERSE_ITERATIONS):
        y = la.cho_solve_banded((cb, True), apply_mass(x), check_finite=False)
        y /= np.linalg.norm(y, axis=0)
        hs = y.T @ (h @ y)
        ms = y.T @ apply_mass(y)
        try:
            theta, vecs = la.eigh(0.5 * (hs + hs.T), 0.5 * (ms + ms.T))
        except la.LinAlgError:
            return None
        x = y @ vecs
    lam = float(theta[0])
    return lam if np.isfinite(lam) and lam > 0.0 else None


# -- the natural functional ------------------------------------------------------------
WEIGHTINGS = ("D-inverse", "paper")
"""The chain's natural functionals (DESIGN.md §3): P₀ = D⁻¹ ⊗ W and the paper's I ⊗ W."""


def _weighting(weighting: str) -> str:
    if weighting not in WEIGHTINGS:
        raise ParameterError(f"`weighting` must be one of {list(WEIGHTINGS)}, got {weighting!r}")
    return weighting


def natural_lyapunov_matrix(
    network: FormationNetwork,
    n_agents: int | Chain,
    *,
    scale: float = 1.0,
    weighting: str = "D-inverse",
) -> sp.csr_matrix:
    """P = scale·(D⁻¹ ⊗ W), or scale·(I ⊗ W) for ``weighting="paper"`` (DESIGN.md §3).

    Axis-major and sparse, one 2 × 2 block per agent. I ⊗ W is twice the discrete form of
    the paper's V = ½∫|y|² dθ (the factor is absorbed by ``scale``).
    """
    _require_paper_case(network)
    ops = ChainOperators(n_agents, network.diffusion)
    left: FloatArray
    if _weighting(weighting) == "paper":
        left = np.eye(2)
    else:
        dinv = np.linalg.inv(ops.diffusion)
        left = 0.5 * (dinv + dinv.T)
    base = sp.kron(sp.csr_matrix(left), sp.diags(ops.chain.weights), format="csr")
    return (base * float(scale)).tocsr()


@dataclass(frozen=True, eq=False)
class _Chain:
    """The closed loop's sparse matrices in agent-major order, and the natural P₀."""

    n_agents: int
    a: sp.csr_matrix
    p0: sp.csr_matrix
    perm: NDArray[np.intp]


_PAPER_ONLY = (
    "the natural functional P = D⁻¹ ⊗ W and the banded paths of this module are for the "
    "paper's chain (y_t = D y_θθ, fixed anchor, Neumann leader); this network is wider "
    "(issue 6): use the spectrum and the dense LMIs"
)


def _require_paper_case(network: FormationNetwork) -> None:
    if not network.is_paper_case:
        raise ParameterError(f"`network`: {_PAPER_ONLY}")


def _not_applicable(
    kind: str, channel: str | None, structure: str, n_agents: int | Chain, t0: float
) -> LMICertificate:
    """'inconclusive' for a network wider than the paper's chain (no natural functional)."""
    n = Chain(n_agents).n_agents if isinstance(n_agents, int) else n_agents.n_agents
    return _certificate(kind, channel, structure, "inconclusive", _PAPER_ONLY, t0, n)


def _chain(
    network: FormationNetwork, n_agents: int | Chain, weighting: str = "D-inverse"
) -> _Chain:
    _require_paper_case(network)
    ops = ChainOperators(n_agents, network.diffusion)
    n = ops.chain.n_agents
    perm = agent_major_order(n)
    a = ops.closed_loop_A(network.gain)[perm][:, perm].tocsr()
    p0 = natural_lyapunov_matrix(network, ops.chain, weighting=weighting)[perm][:, perm].tocsr()
    return _Chain(n, a, p0, perm)


def _lyapunov_terms(a: sp.csr_matrix, p: sp.csr_matrix) -> tuple[Any, Any, int]:
    """(AᵀP + PA, |A|ᵀ|P| + |P||A|, rounded operations per entry)."""
    q = (a.T @ p + p @ a).tocsr()
    f = (_abs(a).T @ _abs(p) + _abs(p) @ _abs(a)).tocsr()
    return q, f, _max_nnz(a) + _max_nnz(p) + 2


def _dense_p(p: sp.csr_matrix, perm: NDArray[np.intp]) -> FloatArray | None:
    """The axis-major dense P for small chains (cross-checks), else None."""
    if p.shape[0] > DENSE_P_MAX_STATES:
        return None
    inv = np.empty_like(perm)
    inv[perm] = np.arange(perm.size)
    return np.asarray(p[inv][:, inv].toarray(), dtype=float)


def _certificate(
    kind: str,
    channel: str | None,
    structure: str,
    status: str,
    reason: str,
    t0: float,
    n_agents: int,
    *,
    value: float | None = None,
    raw: float | None = None,
    margin: float | None = None,
    p: FloatArray | None = None,
) -> LMICertificate:
    return LMICertificate(
        kind,
        channel,
        structure,
        status,
        reason,
        value,
        raw,
        margin,
        "none",
        None,
        time.perf_counter() - t0,
        n_agents,
        p,
    )


def natural_stability_certificate(
    network: FormationNetwork, n_agents: int | Chain
) -> LMICertificate:
    r"""Stability of the closed-loop chain from :math:`P = D^{-1} \otimes W`, O(N), no solver.

    Proves :math:`P \succ 0` and :math:`-(A^TP + PA) \succ \mu I` by banded Cholesky
    factorisations (:func:`verify_banded_positive_definite`; the rounding allowance is
    stated there), with μ > 0 the proved lower bound: half of a subspace-iteration
    estimate of :math:`\lambda_{\min}(-(A^TP + PA))` when that can be proved, else the
    allowance itself.

    The natural P proves stability exactly when :math:`\lambda_{\min}(K + K^T) > -2`
    (module docstring); otherwise the result is "inconclusive" (the loop may still be
    stable, e.g. for a non-symmetric K), never "verified".

    Returns
    -------
    LMICertificate
        ``kind="lyapunov"``, ``structure="natural (D⁻¹⊗W)"``, ``solver="none"``;
        ``margin`` = μ/‖AᵀP + PA‖∞; ``P`` the dense axis-major P for small chains.
    """
    if not network.is_paper_case:
        return _not_applicable("lyapunov", None, "natural (D⁻¹⊗W)", n_agents, time.perf_counter())
    t0 = time.perf_counter()
    ch = _chain(network, n_agents)
    structure = "natural (D⁻¹⊗W)"
    pcheck = verify_banded_positive_definite(ch.p0, None, 1)
    if not pcheck.ok:
        return _certificate(
            "lyapunov", None, structure, "inconclusive", f"P: {pcheck.reason}", t0, ch.n_agents
        )
    q, f, terms = _lyapunov_terms(ch.a, ch.p0)
    h = (-q).tocsr()
    ab, fb = _bands(h, f)
    check = _verify_band(ab, fb, terms, 0.0)
    lam_k = float(np.linalg.eigvalsh(network.gain + network.gain.T)[0])
    if not check.ok or check.lower_bound is None:
        return _certificate(
            "lyapunov",
            None,
            structure,
            "inconclusive",
            f"P = D⁻¹ ⊗ W does not prove stability: −(AᵀP + PA): {check.reason} "
            f"(it can only when λmin(K + Kᵀ) = {lam_k:.6g} > −2)",
            t0,
            ch.n_agents,
        )
    est = _inverse_iteration(h, ab)
    if est is not None:
        better = _verify_band(ab, fb, terms, 0.5 * est)
        if better.ok:
            check = better
    assert check.lower_bound is not None
    margin = check.lower_bound / check.norm
    est_text = "" if est is None else f" (λmin ≈ {est:.6g} by subspace iteration)"
    return _certificate(
        "lyapunov",
        None,
        structure,
        "verified",
        f"P ≻ 0 and −(AᵀP + PA) ≻ {check.lower_bound:.6g}·I proved by banded Cholesky"
        f"{est_text}; relative margin {margin:.3g}",
        t0,
        ch.n_agents,
        margin=margin,
        p=_dense_p(ch.p0, ch.perm),
    )


def natural_decay_rate_certificate(
    network: FormationNetwork, n_agents: int | Chain
) -> LMICertificate:
    r"""The decay rate α that :math:`P = D^{-1} \otimes W` proves, O(N), no solver.

    α is estimated as :math:`\tfrac12 \lambda_{\min}(-(A^TP + PA), P)` by subspace
    iteration on the banded pencil, then lowered by a relative δ ∈ {1e-9, …, 1e-1} until
    :math:`-(A^TP + PA + 2\alpha P) \succ 0` is proved by banded Cholesky
    (:func:`verify_banded_positive_definite`). Every solution then obeys
    :math:`\|y(t)\|_P \le e^{-\alpha t}\|y(0)\|_P`. For symmetric K the closed loop is
    P-self-adjoint (module docstring), so α is the spectral decay rate up to δ; the δ
    needed grows like ε·N² (the conditioning of the chain's Laplacian).

    Returns
    -------
    LMICertificate
        ``kind="decay_rate"``, ``value`` the verified α, ``solver_value`` the estimate.
    """
    if not network.is_paper_case:
        return _not_applicable(
            "decay_rate", None, "natural (D⁻¹⊗W)", n_agents, time.perf_counter()
        )
    t0 = time.perf_counter()
    ch = _chain(network, n_agents)
    structure = "natural (D⁻¹⊗W)"
    q, f, terms = _lyapunov_terms(ch.a, ch.p0)
    h = (-q).tocsr()
    ab, fb, pb = _bands(h, f, ch.p0)
    est = _inverse_iteration(h, ab, ch.p0)
    if est is None:
        return _certificate(
            "decay_rate",
            None,
            structure,
            "inconclusive",
            "−(AᵀP + PA) has no Cholesky factor: P = D⁻¹ ⊗ W proves no decay rate",
            t0,
            ch.n_agents,
        )
    alpha0 = 0.5 * est
    for delta in (1e-9, 1e-7, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1):
        alpha = alpha0 * (1.0 - delta)
        two_alpha = 2.0 * alpha
        check = _verify_band(ab - two_alpha * pb, fb + two_alpha * np.abs(pb), terms + 2, 0.0)
        if check.ok and check.lower_bound is not None:
            return _certificate(
                "decay_rate",
                None,
                structure,
                "verified",
                f"AᵀP + PA + 2αP ≺ 0 proved by banded Cholesky for α = {alpha:.10g} "
                f"(subspace-iteration estimate {alpha0:.10g}, lowered by δ = {delta:g})",
                t0,
                ch.n_agents,
                value=alpha,
                raw=alpha0,
                margin=check.lower_bound / check.norm,
                p=_dense_p(ch.p0, ch.perm),
            )
    return _certificate(
        "decay_rate",
        None,
        structure,
        "inconclusive",
        f"no decay rate near the estimate {alpha0:.6g} could be proved beyond rounding",
        t0,
        ch.n_agents,
        raw=alpha0,
    )


def natural_decay_estimate(network: FormationNetwork, n_agents: int | Chain) -> float | None:
    r"""Estimate (unverified) of the decay rate that :math:`P_0 = D^{-1} \otimes W` proves.

    :math:`\alpha = \tfrac12\lambda_{\min}(-(A^TP_0 + P_0A), P_0)` by subspace iteration,
    O(N). It is a lower bound of the spectral decay rate (the :math:`P_0`-norm decays at
    rate α), equal to it for symmetric K. None when :math:`-(A^TP_0 + P_0A)` has no
    Cholesky factor (then :math:`P_0` proves nothing), and for networks beyond the paper's
    case. Use :func:`natural_decay_rate_certificate` for a verified value.
    """
    if not network.is_paper_case:
        return None
    ch = _chain(network, n_agents)
    q, _, _ = _lyapunov_terms(ch.a, ch.p0)
    h = (-q).tocsr()
    est = _inverse_iteration(h, _lower_band(h)[0], ch.p0)
    return None if est is None else 0.5 * est


def self_adjoint_decay_rate(network: FormationNetwork, n_agents: int | Chain) -> float:
    r"""The spectral decay rate −max λ(A) for a symmetric leader gain K, O(N log(1/tol)).

    For symmetric K the closed loop is :math:`P_0`-self-adjoint (module docstring): its
    eigenvalues are real, those of the pencil :math:`(P_0A, P_0)`, and by Sylvester's law
    of inertia every eigenvalue is below σ exactly when :math:`\sigma P_0 - P_0A \succ 0`.
    A stable loop's largest eigenvalue is found by subspace iteration on
    :math:`(-P_0A, P_0)`; otherwise bisection on banded Cholesky factorisations over
    :math:`[0, \beta]`, β the bound of :func:`_real_part_bound`, brackets it within
    relative 1e-3 and subspace iteration on the shifted pencil finishes it. The result is
    negative for an unstable loop. A numerical value (not a certificate).

    Raises
    ------
    ParameterError
        If K is not symmetric.
    """
    k = network.gain
    if not np.array_equal(k, k.T):
        raise ParameterError(f"`network.gain` must be symmetric here, got {k.tolist()}")
    ch = _chain(network, n_agents)
    pa = (ch.p0 @ ch.a).tocsr()
    pa = (0.5 * (pa + pa.T)).tocsr()
    pa_band, p_band = _bands(pa, ch.p0)

    def shifted(sigma: float) -> FloatArray:
        return np.asarray(sigma * p_band - pa_band)

    def factors(sigma: float) -> bool:
        try:
            la.cholesky_banded(shifted(sigma), lower=True, check_finite=False)
        except la.LinAlgError:
            return False
        return True

    if factors(0.0):
        est = _inverse_iteration(-pa, -pa_band, ch.p0)
        if est is not None:
            return float(est)
    hi = max(_real_part_bound(network, ch.n_agents), 1e-300)
    hi *= 1.0 + 1e-9
    lo = 0.0
    for _ in range(200):
        if hi - lo <= 1e-3 * hi:
            break
        mid = 0.5 * (lo + hi)
        if factors(mid):
            hi = mid
        else:
            lo = mid
    gap = _inverse_iteration((hi * ch.p0 - pa).tocsr(), shifted(hi), ch.p0)
    top = hi if gap is None else hi - gap
    return -float(top)


def _real_part_bound(network: FormationNetwork, n_agents: int) -> float:
    r"""β ≥ max Re λ(A): :math:`\tfrac{2}{h}\lambda_{\max}(-D^{1/2}\mathrm{sym}(K)D^{1/2})`.

    For Av = λv: :math:`\mathrm{Re}\,\lambda\; v^*P_0v = v^*\mathrm{sym}(P_0A)v \le
    -v_N^*\mathrm{sym}(K)v_N` (as :math:`WL \preceq 0`) and
    :math:`v^*P_0v \ge \tfrac{h}{2}v_N^*D^{-1}v_N`.
    """
    vals, vecs = np.linalg.eigh(network.diffusion)
    d_half = (vecs * np.sqrt(vals)) @ vecs.T
    m = -d_half @ (0.5 * (network.gain + network.gain.T)) @ d_half
    return float(2.0 * n_agents * np.linalg.eigvalsh(0.5 * (m + m.T))[-1])


# -- bounded-real lemma with P = c·P₀ -------------------------------------------------------
_DELTAS = (1e-12, 1e-11, 1e-10, 1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2)
_SEARCH_WIDTH = 12.0
"""Width of the log c bracket above the feasibility threshold (e¹² ≈ 1.6·10⁵)."""


def _trailing_quadratic(cb: FloatArray, v: FloatArray) -> FloatArray | None:
    """vᵀ H⁻¹ v from H's banded Cholesky factor when v lives in H's last rows (no solve).

    With H = LLᵀ and v supported on the trailing m indices (m ≤ bandwidth + 1, so the
    trailing m × m block of L is inside the band), L⁻¹v is supported there too and equals
    L_mm⁻¹ v_m; hence vᵀH⁻¹v = ‖L_mm⁻¹ v_m‖². None when v is not of that form.
    """
    n = cb.shape[1]
    rows = np.flatnonzero(np.any(v != 0.0, axis=1))
    if rows.size == 0:
        return np.zeros((v.shape[1], v.shape[1]))
    m = n - int(rows[0])
    if m > cb.shape[0]:
        return None
    block = np.zeros((m, m))
    for i in range(m):
        for j in range(i + 1):
            block[i, j] = cb[i - j, n - m + j]
    z = np.array(v[n - m :], dtype=float)
    for i in range(m):  # forward substitution: m ≤ bandwidth + 1 is tiny
        z[i] = (z[i] - block[i, :i] @ z[:i]) / block[i, i]
    return np.asarray(z.T @ z)


def _quadratic(cb: FloatArray, v: FloatArray) -> float:
    """λmax(vᵀH⁻¹v) from the banded Cholesky factor of H."""
    m = _trailing_quadratic(cb, v)
    if m is None:
        x = la.cho_solve_banded((cb, True), v, check_finite=False)
        m = v.T @ x
    return float(np.linalg.eigvalsh(0.5 * (m + m.T))[-1])


class _GammaOfScale:
    """γ²(c) = λmax(BᵀP(−Q)⁻¹PB) for P = c·P₀, Q = AᵀP + PA + CᵀC (unverified, O(N))."""

    def __init__(self, s0: Any, ctc: Any, p0b: FloatArray) -> None:
        width = max(_lower_band(s0)[1], _lower_band(ctc)[1])
        self.s_band = _lower_band(s0, width)[0]
        self.c_band = _lower_band(ctc, width)[0]
        self.p0b = p0b
        self.count = 0

    def __call__(self, log_c: float) -> float:
        c = float(np.exp(log_c))
        self.count += 1
        try:
            cb = la.cholesky_banded(
                -(c * self.s_band + self.c_band),
                lower=True,
                overwrite_ab=True,
                check_finite=False,
            )
        except la.LinAlgError:
            return np.inf
        return _quadratic(cb, c * self.p0b)


def _feasibility_threshold(s0: Any, c: Any) -> float | None:
    """c_min = λmax(C(−S₀)⁻¹Cᵀ): cS₀ + CᵀC ≺ 0 exactly when c > c_min (S₀ ≺ 0)."""
    band, _ = _lower_band(-s0)
    try:
        cb = la.cholesky_banded(band, lower=True, check_finite=False)
    except la.LinAlgError:
        return None
    csr = sp.csr_matrix(c)
    if csr.shape[0] <= 8:
        ct = np.asarray(csr.T.toarray())
        return _quadratic(cb, ct)
    v = np.random.default_rng(12345).standard_normal(csr.shape[0])
    lam = 0.0
    for _ in range(60):  # power iteration on C(−S₀)⁻¹Cᵀ (converges from below)
        y = csr @ la.cho_solve_banded((cb, True), csr.T @ v, check_finite=False)
        lam = float(np.linalg.norm(y))
        if not lam > 0.0:
            return None
        v = y / lam
    return lam


def natural_bounded_real_certificate(
    network: FormationNetwork,
    n_agents: int | Chain,
    *,
    channel: str = "w->leader_error",
    scale: float | None = None,
    weighting: str = "D-inverse",
) -> LMICertificate:
    r"""A verified L2-gain bound γ ≥ ‖H‖∞ from :math:`P = c\,(D^{-1} \otimes W)`, O(N).

    The bounded-real lemma with :math:`Q = A^TP + PA + C^TC`:

    .. math::

        P \succ 0, \qquad
        \begin{bmatrix} Q & PB \\ B^TP & -\gamma^2 I \end{bmatrix} \prec 0
        \iff Q \prec 0,\ \gamma^2 > \lambda_{\max}(B^TP(-Q)^{-1}PB),

    proves :math:`\|z\|_{L_2} \le \gamma\|w\|_{L_2}` from rest. For each c, γ²(c) costs one
    banded Cholesky of −Q (PB lives at the leader, the last rows in agent-major order, so
    no solve is needed). γ(c) is quasi-convex in c (for fixed γ the LMI is affine in c, so
    its feasible c form an interval), finite exactly for
    :math:`c > c_{\min} = \lambda_{\max}(C(-S_0)^{-1}C^T)`, :math:`S_0 = A^TP_0 + P_0A`;
    c is found by bounded scalar minimisation of γ² over
    :math:`\log c \in (\log c_{\min}, \log c_{\min} + 12]`. At that c the stored
    :math:`P = \mathrm{fl}(c P_0)` is checked: P ≻ 0, and the whole block matrix above, with
    :math:`\gamma^2 = \gamma^2(c)(1 + \delta)` for the smallest δ ∈ {1e-12, …, 1e-2} that
    passes, is proved negative definite by one banded Cholesky (agent-major order with the
    disturbance rows after the leader's, bandwidth ≤ 3; rounding allowance of
    :func:`verify_banded_positive_definite`). The δ needed grows like ε·N² (the condition
    of −Q). The reported γ is √γ² rounded up.

    For the leader channel the search has a closed form: with :math:`P_0A` as in the module
    docstring, :math:`\gamma(c)^2 = c^2 / (c(2 + \lambda_{\min}(K+K^T)) - 1)`, minimal at
    :math:`c = 2/(2 + \lambda_{\min}(K+K^T))` with
    :math:`\gamma = 1/(1 + \tfrac12\lambda_{\min}(K+K^T))` — for diagonal K exactly the
    H∞ norm 1/(1 + k_min) (DESIGN.md §2), for every N and D. For the formation channel the
    scalar family is conservative (the optimal P is not a multiple of P₀).

    Parameters
    ----------
    network : FormationNetwork
    n_agents : int or Chain
    channel : str
        One of :data:`continuum_ctrl.analysis.gains.CHANNELS`.
    scale : float, optional
        Use this c instead of searching.
    weighting : {"D-inverse", "paper"}
        The family c·P₀: P₀ = D⁻¹ ⊗ W (default) or the paper's functional P₀ = I ⊗ W
        (DESIGN.md §3). The search and the check are the same; with I ⊗ W the LMI matrices
        have bandwidth 3 (4 with the disturbance rows), and −(AᵀP₀ + P₀A) ≻ 0 — needed
        for any finite γ — holds only under conditions like the paper's.

    Returns
    -------
    LMICertificate
        ``kind="bounded_real"``, ``structure="natural (c·D⁻¹⊗W)"`` (or ``"natural
        (c·I⊗W)"``), ``solver="none"``,
        ``value`` the verified γ, ``solver_value`` the unverified γ(c), ``margin`` the
        proved λmin of the negated block over its ∞-norm; status "verified" or
        "inconclusive" with the reason.
    """
    if channel not in CHANNELS:
        raise ParameterError(f"`channel` must be one of {list(CHANNELS)}, got {channel!r}")
    if scale is not None and not (np.isfinite(scale) and scale > 0):
        raise ParameterError(f"`scale` must be a finite number > 0, got {scale!r}")
    t0 = time.perf_counter()
    label = "D⁻¹ ⊗ W" if _weighting(weighting) == "D-inverse" else "I ⊗ W"
    structure = f"natural (c·{label.replace(' ', '')})"
    if not network.is_paper_case:
        return _not_applicable("bounded_real", channel, structure, n_agents, t0)
    ch = _chain(network, n_agents, weighting)
    op = channel_operator(network, ch.n_agents, channel)
    b = np.asarray(op.B[ch.perm], dtype=float)
    c_mat = sp.csr_matrix(op.C.tocsc()[:, ch.perm])
    ctc = (c_mat.T @ c_mat).tocsr()
    if scale is None:
        s0, _, _ = _lyapunov_terms(ch.a, ch.p0)
        c_min = _feasibility_threshold(s0, c_mat)
        if c_min is None or not c_min > 0:
            return _certificate(
                "bounded_real",
                channel,
                structure,
                "inconclusive",
                f"−(AᵀP₀ + P₀A) has no Cholesky factor: no c·({label}) satisfies the LMI",
                t0,
                ch.n_agents,
            )
        gamma2 = _GammaOfScale(s0, ctc, np.asarray(ch.p0 @ b))
        log_c = _search_log_scale(gamma2, float(np.log(c_min)))
        if log_c is None:
            return _certificate(
                "bounded_real",
                channel,
                structure,
                "inconclusive",
                f"no c·({label}) with a finite γ was found",
                t0,
                ch.n_agents,
            )
        c = float(np.exp(log_c))
    else:
        c = float(scale)
    return _verify_bounded_real(ch, b, c_mat, ctc, c, channel, structure, t0, label)


def _search_log_scale(gamma2: _GammaOfScale, log_c_min: float) -> float | None:
    """Minimise γ²(e^x) over x > log c_min (quasi-convex: bounded Brent search)."""
    lo = log_c_min + 1e-9
    for _ in range(200):  # c_min is computed in floating point: step into the feasible set
        if np.isfinite(gamma2(lo)):
            break
        lo += 1e-3 * max(1.0, abs(lo))
    else:
        return None
    best_x, best = lo, gamma2(lo)
    hi = lo + _SEARCH_WIDTH
    for _ in range(4):
        res = minimize_scalar(
            lambda x: min(gamma2(x), 1e300),
            bounds=(lo, hi),
            method="bounded",
            options={"xatol": 1e-7},
        )
        if float(res.fun) < best:
            best_x, best = float(res.x), float(res.fun)
        if best_x < hi - 1e-3:
            break
        lo, hi = hi - 1.0, hi + _SEARCH_WIDTH  # the minimum is further out
    return best_x if np.isfinite(best) else None


def _verify_bounded_real(
    ch: _Chain,
    b: FloatArray,
    c_mat: sp.csr_matrix,
    ctc: sp.csr_matrix,
    c: float,
    channel: str,
    structure: str,
    t0: float,
    label: str = "D⁻¹ ⊗ W",
) -> LMICertificate:
    """Check P = fl(c·P₀) ≻ 0 and the bounded-real block ≺ 0 for the smallest γ that passes."""
    kind = "bounded_real"
    p = (ch.p0 * c).tocsr()
    pcheck = verify_banded_positive_definite(p, None, 1)
    if not pcheck.ok:
        why = f"P = {c:.6g}·({label}): {pcheck.reason}"
        return _certificate(kind, channel, structure, "inconclusive", why, t0, ch.n_agents)
    q, f, terms = _lyapunov_terms(ch.a, p)
    h = (-(q + ctc)).tocsr()
    f = (f + _abs(c_mat).T @ _abs(c_mat)).tocsr()
    terms += _max_nnz(c_mat) + 1
    pb = np.asarray(p @ b)
    f_pb = np.asarray(_abs(p) @ np.abs(b))
    band, _ = _lower_band(h)
    try:
        cb = la.cholesky_banded(band, lower=True, check_finite=False)
    except la.LinAlgError:
        why = f"AᵀP + PA + CᵀC is not negative definite for c = {c:.6g}"
        return _certificate(kind, channel, structure, "inconclusive", why, t0, ch.n_agents)
    g2 = _quadratic(cb, pb)
    raw = float(np.sqrt(g2))
    k = b.shape[1]
    block = sp.bmat([[h, sp.csr_matrix(-pb)], [sp.csr_matrix(-pb.T), sp.identity(k)]])
    bound = sp.bmat([[f, sp.csr_matrix(f_pb)], [sp.csr_matrix(f_pb.T), None]])
    ab, fb = _bands(block, bound)
    n = h.shape[0]
    for delta in _DELTAS:
        gam2 = g2 * (1.0 + delta)
        ab[0, n:] = gam2
        check = _verify_band(ab, fb, terms, 0.0)
        if check.ok and check.lower_bound is not None:
            gamma = float(np.nextafter(np.sqrt(gam2), np.inf))
            return _certificate(
                kind,
                channel,
                structure,
                "verified",
                f"γ = {gamma:.10g} proved by P = c·({label}), c = {c:.10g}: P ≻ 0 and the "
                f"bounded-real block ≺ 0 by banded Cholesky (bandwidth {check.bandwidth}), "
                f"γ² = γ²(c)·(1 + {delta:g})",
                t0,
                ch.n_agents,
                value=gamma,
                raw=raw,
                margin=check.lower_bound / check.norm,
                p=_dense_p(p, ch.perm),
            )
    why = (
        "the bounded-real block could not be confirmed beyond rounding for γ up to "
        f"{raw * np.sqrt(1 + _DELTAS[-1]):.6g} (c = {c:.6g})"
    )
    return _certificate(kind, channel, structure, "inconclusive", why, t0, ch.n_agents, raw=raw)
