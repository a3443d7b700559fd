r"""Eigenvalues and decay rate of the closed-loop chain, beside the PDE's Robin eigenvalues.

The chain's closed-loop matrix is :math:`A_{cl} = D \otimes L - \tfrac{2}{h}(DK) \otimes
e_N e_N^T`. Small chains are solved densely; large ones by sparse shift-invert Arnoldi
around 0, which returns the slowest modes. When D and K are diagonal each axis is the
scalar problem of :mod:`continuum_ctrl.analysis.robin`, whose eigenvalues −dμ² are the
continuum (N → ∞) reference.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from ..discretize import Chain
from ..errors import ParameterError
from ..model import FormationNetwork
from .robin import robin_eigenvalues

EPS = float(np.finfo(float).eps)
ROUNDING_FACTOR = 100.0
"""Safety factor of the rounding band on computed real parts (as in :mod:`.lmi`)."""

__all__ = ["DENSE_MAX_STATES", "SpectrumResult", "analytic_eigenvalues", "closed_loop_spectrum"]

DENSE_MAX_STATES = 2000
"""``method="auto"`` computes every eigenvalue densely up to this many states."""


@dataclass(frozen=True)
class SpectrumResult:
    """The slowest closed-loop eigenvalues of the chain and, where known, of the PDE.

    Attributes
    ----------
    eigenvalues : ndarray of complex
        Slowest first (largest real part first).
    decay_rate : float
        −max Re λ: positive when the chain is exponentially stable, negative when unstable.
    analytic : ndarray or None
        The PDE's slowest eigenvalues (diagonal D and K), slowest first.
    analytic_decay_rate : float or None
    method : str
        "dense" or "shift-invert".
    n_agents : int
    rounding : float
        The rounding band of the computed real parts, ``ROUNDING_FACTOR · 2N · ε · ‖A‖₁``
        (the backward error of the eigenvalue solver, before non-normal amplification).
        A decay rate inside (−rounding, rounding] is not decided in floating point: such
        a loop is neither :attr:`stable` nor :attr:`unstable` (e.g. k = −1, where the
        chain has the eigenvalue 0 exactly).
    """

    eigenvalues: NDArray[np.complex128]
    decay_rate: float
    analytic: NDArray[np.float64] | None
    analytic_decay_rate: float | None
    method: str
    n_agents: int
    rounding: float = 0.0

    @property
    def stable(self) -> bool:
        """Exponentially stable chain: every eigenvalue left of −rounding."""
        return self.decay_rate > self.rounding

    @property
    def unstable(self) -> bool:
        """An eigenvalue right of +rounding: the chain is unstable beyond doubt."""
        return self.decay_rate < -self.rounding

    @property
    def marginal(self) -> bool:
        """The slowest real part is zero within rounding: neither stable nor unstable."""
        return not (self.stable or self.unstable)

    def to_dict(self, count: int = 6) -> dict[str, Any]:
        slow = self.eigenvalues[:count]
        return {
            "n_agents": self.n_agents,
            "method": self.method,
            "decay_rate": self.decay_rate,
            "analytic_decay_rate": self.analytic_decay_rate,
            "stable": self.stable,
            "marginal": self.marginal,
            "rounding": self.rounding,
            "slowest": [_complex_json(z) for z in slow],
            "analytic_slowest": None if self.analytic is None else self.analytic[:count].tolist(),
        }


def _complex_json(z: complex) -> float | dict[str, float]:
    if abs(z.imag) <= 1e-12 * max(1.0, abs(z.real)):
        return float(z.real)
    return {"re": float(z.real), "im": float(z.imag)}


def analytic_eigenvalues(network: FormationNetwork, count: int = 6) -> NDArray[np.float64] | None:
    """The PDE's slowest eigenvalues for diagonal coefficients (both axes merged), else None.

    The paper's case uses the Robin roots of :mod:`.robin`; the general class the
    characteristic equation of :mod:`.closed_form`.
    """
    law = getattr(network, "leader_law", None)
    if law is not None:
        return _law_eigenvalues(law, count)
    if not network.is_paper_case:
        from .closed_form import analytic_eigenvalues_general

        return analytic_eigenvalues_general(network, count)
    d, k = network.diffusion, network.gain
    if np.any(d != np.diag(np.diag(d))) or np.any(k != np.diag(np.diag(k))):
        return None
    vals = np.concatenate([robin_eigenvalues(d[j, j], k[j, j], count) for j in range(2)])
    return np.sort(vals)[::-1][:count]


def _law_eigenvalues(law: Any, count: int) -> NDArray[np.float64] | None:
    r"""The backstepping loop's PDE eigenvalues are the target's,
    :math:`-c_j - d_j((2n - 1)\pi/2)^2` (the Volterra map is invertible); the PI loop has
    no closed form here (None)."""
    from ..leaders import BacksteppingLeader

    if not isinstance(law, BacksteppingLeader):
        return None
    mu = ((2 * np.arange(1, count + 1) - 1) * np.pi / 2) ** 2
    d = np.diag(law.diffusion)
    vals = np.concatenate([-law.damping[j] - d[j] * mu for j in range(2)])
    return np.sort(vals)[::-1][:count]


def closed_loop_spectrum(
    network: FormationNetwork,
    n_agents: int | Chain,
    *,
    count: int = 6,
    method: str = "auto",
) -> SpectrumResult:
    """The ``count`` slowest eigenvalues of the closed-loop chain and its decay rate.

    Parameters
    ----------
    network : FormationNetwork
    n_agents : int or Chain
    count : int
        Number of slowest eigenvalues returned (all, for "dense", are computed).
    method : {"auto", "dense", "shift-invert"}
    """
    ops = network.operators(n_agents)
    a = ops.closed_loop_A(network.gain)
    n = ops.n_states
    if method == "auto":
        method = "dense" if n <= DENSE_MAX_STATES else "shift-invert"
    if method == "dense":
        eig = np.linalg.eigvals(a.toarray())
    elif method == "shift-invert":
        k = min(max(count, 6), n - 2)
        eig = _shift_invert(a, k)
    else:
        raise ParameterError(f"`method` must be 'auto', 'dense' or 'shift-invert', got {method!r}")
    eig = eig[np.argsort(-eig.real, kind="stable")]
    analytic = analytic_eigenvalues(network, count)
    return SpectrumResult(
        eigenvalues=eig.astype(complex),
        decay_rate=float(-eig.real.max()),
        analytic=analytic,
        analytic_decay_rate=None if analytic is None else float(-analytic.max()),
        method=method,
        n_agents=ops.chain.n_agents,
        rounding=ROUNDING_FACTOR * n * EPS * float(abs(a).sum(axis=0).max()),
    )


def _shift_invert(a: Any, k: int) -> NDArray[np.complex128]:
    """The slowest modes (nearest 0) and the rightmost ones, by ARPACK in shift-invert mode.

    Eigenvalues nearest 0 are the slowest decaying modes of a stable chain, but an unstable
    leader gain can put an eigenvalue far to the right of 0 (k < −1 large: about +dk²),
    which the search around 0 misses. A second search around σ₊, an upper bound on every
    real part (Gershgorin: max_i a_ii + Σ_j≠i |a_ij|, plus a margin), returns the
    eigenvalues nearest σ₊ — for a real spectrum (symmetric K) exactly the rightmost ones.
    Both sets are returned.
    """
    csc = a.tocsc()
    diag = a.diagonal()
    radius = np.asarray(abs(a).sum(axis=1)).ravel() - np.abs(diag)
    upper = float(np.max(diag + radius))
    scale = float(np.abs(diag).max())
    found = [_arpack(csc, k, (0.0, 1e-9 * scale, -1e-6 * scale))]
    if upper > -1e-12 * scale:  # some eigenvalue could be unstable: look at the right end
        sigma = upper + 1e-3 * max(abs(upper), 1e-9 * scale) + 1e-12
        right = _arpack(csc, min(k, 6), (sigma, 1.01 * sigma + 1e-9 * scale))
        # keep only the eigenvalues the search around 0 did not already find
        tol = 1e-8 * np.maximum(np.abs(right), 1e-12 * scale)
        new = [z for z, t in zip(right, tol, strict=True) if np.min(np.abs(found[0] - z)) > t]
        found.append(np.asarray(new, dtype=complex))
    return np.concatenate(found)


def _arpack(csc: Any, k: int, shifts: tuple[float, ...]) -> NDArray[np.complex128]:
    last: Exception | None = None
    for sigma in shifts:
        try:
            vals = spla.eigs(csc, k=k, sigma=sigma, which="LM", return_eigenvectors=False)
            return np.asarray(vals, dtype=complex)
        except (RuntimeError, spla.ArpackNoConvergence) as exc:  # singular shift, no convergence
            last = exc
    raise ParameterError(f"shift-invert eigenvalue search failed: {last}") from last
