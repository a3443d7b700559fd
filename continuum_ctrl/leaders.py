r"""Leader laws beyond the paper's proportional law (9): proportional-integral and backstepping.

Both act on the chain's error coordinates y = x − x̄ through the leader's flux, as the
paper's law does (:math:`y_\theta(1) = u + w`), and are written for the chain's operators
(:class:`~continuum_ctrl.discretize.ChainOperators`: ``A`` the open-loop matrix, ``B``
the leader input, ``C_leader`` the leader's error), so any operator set with those three
matrices can be closed with them.

Proportional-integral (:class:`PILeader`)
    :math:`u = -K y(1) - K_I \xi`, :math:`\dot\xi = y(1)`. The closed loop gains the two
    integrator states ξ. At a constant disturbance w̄ every equilibrium has
    :math:`\dot\xi = y(1) = 0`; with the disturbance entering with the leader's flux the
    leader's flux condition then reads :math:`y_\theta(1) = w̄ - K_I\xi`, and the
    equilibrium of :math:`y_t = D y_{\theta\theta}` with :math:`y(0) = 0 = y(1)` is
    y ≡ 0: the formation error vanishes, where the proportional law leaves
    :math:`y = \theta (I + K)^{-1}\bar w` (the paper's Theorem 2 fails there).

Backstepping (:class:`BacksteppingLeader`), per axis, for
:math:`y_t = d y_{\theta\theta} + \lambda y`, :math:`y(0) = 0`,
:math:`y_\theta(1) = u + w` (a reaction λ that may make the open loop unstable: with
u = 0 it is for :math:`\lambda > d\pi^2/4`). The Volterra transformation
:math:`v = y - \int_0^\theta k(\theta, s)\,y(s)\,ds` with the kernel
(Smyshlyaev & Krstic 2004)

.. math::

    k(\theta, s) = -a\,s\,\frac{I_1\!\left(\sqrt{a(\theta^2 - s^2)}\right)}
                               {\sqrt{a(\theta^2 - s^2)}}, \qquad a = \frac{\lambda + c}{d},

which solves :math:`k_{\theta\theta} - k_{ss} = a k`, :math:`k(\theta, 0) = 0`,
:math:`k(\theta, \theta) = -a\theta/2`, maps the closed loop under

.. math:: u = k(1, 1)\, y(1) + \int_0^1 k_\theta(1, s)\, y(s)\, ds

onto the target :math:`v_t = d v_{\theta\theta} - c v`, :math:`v(0) = 0`,
:math:`v_\theta(1) = w`, whose eigenvalues are :math:`-c - d((2n-1)\pi/2)^2`: the
designed decay rate is :math:`c + d\pi^2/4`, for any λ, and beyond the ceiling
:math:`d\pi^2` of the proportional law when c is large enough. On the chain the integral
is the trapezoid rule on the agents' nodes (the chain's weights), so the gains are the
kernel evaluated on the chain, and the chain's decay rate converges to the designed one
as N grows.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray
from scipy import special

from ._validate import as_float_array, as_matrix2
from .errors import ParameterError

__all__ = [
    "LEADER_LAWS",
    "BacksteppingLeader",
    "LawOperators",
    "PILeader",
    "backstepping_kernel",
    "kernel_derivative",
    "law_summary",
]

LEADER_LAWS = ("proportional", "pi", "backstepping")
"""The scenario's ``[leader] law`` values: (9) (the default), PI, backstepping."""

FloatArray = NDArray[np.float64]


# -- the kernel ---------------------------------------------------------------------------
def _f(q: FloatArray) -> FloatArray:
    """I₁(√q)/√q, entire in q (J₁ for q < 0); ½(1 + q/8) near 0."""
    q = np.asarray(q, dtype=float)
    out = np.empty_like(q)
    small = np.abs(q) < 1e-6
    pos = (q > 0) & ~small
    neg = (q < 0) & ~small
    out[small] = 0.5 * (1.0 + q[small] / 8.0)
    x = np.sqrt(q[pos])
    out[pos] = special.iv(1, x) / x
    x = np.sqrt(-q[neg])
    out[neg] = special.jv(1, x) / x
    return out


def _fprime(q: FloatArray) -> FloatArray:
    """d/dq [I₁(√q)/√q] = I₂(√q)/(2q) (J₂ with sign for q < 0); 1/16 near 0."""
    q = np.asarray(q, dtype=float)
    out = np.empty_like(q)
    small = np.abs(q) < 1e-4
    pos = (q > 0) & ~small
    neg = (q < 0) & ~small
    out[small] = 1.0 / 16.0 + q[small] / 192.0  # ⅛ Σ (q/4)^m / (m!(m+2)!)
    x = np.sqrt(q[pos])
    out[pos] = special.iv(2, x) / (2.0 * q[pos])
    # q = −x²: I₂(ix) = −J₂(x), so I₂(√q)/(2q) = −J₂(x)/(−2x²) = J₂(x)/(2x²)
    x = np.sqrt(-q[neg])
    out[neg] = special.jv(2, x) / (2.0 * x**2)
    return out


def backstepping_kernel(theta: ArrayLike, s: ArrayLike, a: float) -> FloatArray:
    """k(θ, s) = −a s I₁(√(a(θ² − s²)))/√(a(θ² − s²)) for 0 ≤ s ≤ θ (broadcast)."""
    th, ss = np.broadcast_arrays(np.asarray(theta, float), np.asarray(s, float))
    return -a * ss * _f(a * (th**2 - ss**2))


def kernel_derivative(s: ArrayLike, a: float) -> FloatArray:
    """k_θ(1, s) = −2a² s f'(a(1 − s²)), f(q) = I₁(√q)/√q."""
    ss = np.asarray(s, dtype=float)
    return -2.0 * a**2 * ss * _fprime(a * (1.0 - ss**2))


# -- leader laws --------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class PILeader:
    r"""u = −K y(1) − K_I ξ, ξ̇ = y(1): rejects constant disturbances at the leader.

    Parameters
    ----------
    gain, integral_gain : array_like
        K and K_I (two numbers = diagonal, or 2 × 2).
    """

    gain: FloatArray
    integral_gain: FloatArray

    def __init__(self, gain: ArrayLike, integral_gain: ArrayLike) -> None:
        object.__setattr__(self, "gain", as_matrix2("gain", gain))
        object.__setattr__(self, "integral_gain", as_matrix2("integral_gain", integral_gain))

    def closed_loop(self, A: Any, B: Any, C_leader: Any) -> sp.csr_matrix:
        """[[A − B K C_L, −B K_I], [C_L, 0]]: the chain's states, then ξ (2 more)."""
        a = sp.csr_matrix(A)
        b = sp.csr_matrix(np.asarray(B))
        c = sp.csr_matrix(C_leader)
        top = sp.hstack(
            [a - b @ sp.csr_matrix(self.gain) @ c, -b @ sp.csr_matrix(self.integral_gain)]
        )
        bottom = sp.hstack([c, sp.csr_matrix((2, 2))])
        out = sp.vstack([top, bottom]).tocsr()
        out.sum_duplicates()  # canonical form (sorted indices, no duplicates)
        out.sort_indices()
        return out

    @staticmethod
    def augment_input(B_w: Any) -> FloatArray:
        """The disturbance input of the augmented loop: [B_w; 0]."""
        bw = np.asarray(B_w, dtype=float)
        return np.vstack([bw, np.zeros((2, bw.shape[1]))])

    @staticmethod
    def augment_output(C: Any) -> sp.csr_matrix:
        """An output of the chain's states, read from the augmented state: [C, 0]."""
        c = sp.csr_matrix(C)
        return sp.hstack([c, sp.csr_matrix((c.shape[0], 2))]).tocsr()

    n_extra: ClassVar[int] = 2
    """The integrator states ξ appended to the chain's states."""
    state_labels: ClassVar[tuple[str, ...]] = ("xi[0]", "xi[1]")

    def to_dict(self) -> dict[str, Any]:
        return {
            "law": "pi",
            "K": self.gain.tolist(),
            "K_I": self.integral_gain.tolist(),
        }


@dataclass(frozen=True, eq=False)
class BacksteppingLeader:
    r"""The backstepping law for y_t = D y_θθ + Λ y with a Neumann leader (per axis).

    Parameters
    ----------
    diffusion, reaction : array_like
        D and Λ, both diagonal (two numbers or diagonal 2 × 2): the kernel is per axis.
    damping : array_like
        c ≥ 0 per axis (two numbers or one): the target's extra damping; the designed
        decay rate is min_j (c_j + d_j π²/4).
    """

    diffusion: FloatArray
    reaction: FloatArray
    damping: FloatArray

    def __init__(self, diffusion: ArrayLike, reaction: ArrayLike, damping: ArrayLike) -> None:
        d = as_matrix2("diffusion", diffusion)
        lam = as_matrix2("reaction", reaction)
        for name, m in (("diffusion", d), ("reaction", lam)):
            if np.any(m != np.diag(np.diag(m))):
                raise ParameterError(
                    f"`{name}` must be diagonal for the backstepping law (its kernel is per "
                    f"axis), got {m.tolist()}"
                )
        if np.any(np.diag(d) <= 0):
            raise ParameterError(f"`diffusion` must be positive, got {np.diag(d).tolist()}")
        c = as_float_array("damping", damping)
        c = np.full(2, float(c)) if c.shape == () else c
        if c.shape != (2,) or np.any(c < 0):
            raise ParameterError(f"`damping` must be one or two numbers >= 0, got {c.tolist()}")
        object.__setattr__(self, "diffusion", np.diag(np.diag(d)))
        object.__setattr__(self, "reaction", np.diag(np.diag(lam)))
        object.__setattr__(self, "damping", c)

    @property
    def kernel_parameter(self) -> FloatArray:
        """a_j = (λ_j + c_j)/d_j."""
        return (np.diag(self.reaction) + self.damping) / np.diag(self.diffusion)

    @property
    def designed_decay_rate(self) -> float:
        """min_j c_j + d_j π²/4: the target system's slowest decay."""
        return float(np.min(self.damping + np.diag(self.diffusion) * np.pi**2 / 4.0))

    def chain_gains(self, theta: ArrayLike, weights: ArrayLike) -> FloatArray:
        """Per axis the feedback row on the agents' errors (2 × N):
        u_j = k(1, 1) y_j(1) + Σ_i W_i k_θ(1, θ_i) y_j(θ_i), the trapezoid rule of the law."""
        th = as_float_array("theta", theta)
        w = as_float_array("weights", weights)
        if th.shape != w.shape or th.ndim != 1 or not np.isclose(th[-1], 1.0):
            raise ParameterError("`theta` and `weights` must be the chain's nodes, leader last")
        rows = np.empty((2, th.size))
        for j, a in enumerate(self.kernel_parameter):
            rows[j] = w * kernel_derivative(th, a)
            rows[j, -1] += -a / 2.0  # k(1, 1)
        if not np.all(np.isfinite(rows)):
            a_max = float(np.max(self.kernel_parameter))
            raise ParameterError(
                "the backstepping gains overflow float64: the kernel grows like "
                f"e^√a with a = (λ + c)/d = {a_max:.3g} (√a = {np.sqrt(a_max):.3g} > ~700); "
                "use a smaller `leader.damping` or `network.reaction`, or a larger `network.D`"
            )
        return rows

    def feedback_matrix(self, theta: ArrayLike, weights: ArrayLike) -> FloatArray:
        """F (2 × 2N, axis-major states) with u = F y."""
        rows = self.chain_gains(theta, weights)
        n = rows.shape[1]
        f = np.zeros((2, 2 * n))
        f[0, :n] = rows[0]
        f[1, n:] = rows[1]
        return f

    def closed_loop(self, A: Any, B: Any, theta: ArrayLike, weights: ArrayLike) -> FloatArray:
        """A + B F (dense: the law feeds back every agent's error).

        ``A`` is the open loop of y_t = D y_θθ + Λ y with u = 0, the reaction included
        (:attr:`ParabolicChainOperators.A <continuum_ctrl.discretize.ParabolicChainOperators.A>`);
        the law does not add Λ itself.
        """
        a = sp.csr_matrix(A)
        n = np.asarray(theta).size
        if a.shape != (2 * n, 2 * n):
            raise ParameterError(
                f"`A` must be the 2N × 2N open loop of the {n} nodes in `theta`, got {a.shape}"
            )
        return np.asarray(a.toarray() + np.asarray(B) @ self.feedback_matrix(theta, weights))

    n_extra: ClassVar[int] = 0
    state_labels: ClassVar[tuple[str, ...]] = ()

    def to_dict(self) -> dict[str, Any]:
        return {
            "law": "backstepping",
            "diffusion": self.diffusion.tolist(),
            "reaction": self.reaction.tolist(),
            "damping": self.damping.tolist(),
            "designed_decay_rate": self.designed_decay_rate,
        }


LeaderLaw = PILeader | BacksteppingLeader


def law_summary(law: LeaderLaw | None, gain: ArrayLike) -> dict[str, Any]:
    """The leader law of a network for reports and JSON: ``law`` and its gains.

    ``None`` is the paper's proportional law (9), u = −K y(1).
    """
    if law is None:
        return {"law": "proportional", "K": np.asarray(gain, dtype=float).tolist()}
    return law.to_dict()


class LawOperators:
    r"""A chain's operators closed by a leader law other than (9), in the augmented state.

    The state is the chain's 2m node errors followed by the law's ``n_extra`` states (the
    PI law's integrators ξ, none for backstepping). Every closed-loop analysis reads the
    same names as on the chain's operators: :meth:`closed_loop_A`, ``B_w``, ``E``,
    :meth:`output_matrix`, :meth:`split` / :meth:`join` (which drop / zero the law's
    states: :math:`\xi(0) = 0`), ``n_states``; the grid (``chain``, ``theta``,
    ``weights``, ``nodes``, ``n_nodes``, ``diffusion``) and the open loop (``base``) are the
    chain's.

    Parameters
    ----------
    base : Operators
        The open-loop operators (``A`` including the reaction Λ).
    law : PILeader or BacksteppingLeader
    """

    def __init__(self, base: Any, law: LeaderLaw) -> None:
        self.base = base
        self.law = law
        self.chain = base.chain
        self.theta = base.theta
        self.weights = base.weights
        self.nodes = base.nodes
        self.n_nodes = base.n_nodes
        self.diffusion = base.diffusion
        self.n_extra = law.n_extra
        self.n_states = base.n_states + law.n_extra

    def closed_loop_A(self, gain: ArrayLike) -> sp.csr_matrix:
        """The augmented closed loop; ``gain`` is the PI law's K (zero for backstepping)."""
        b = self.base
        if isinstance(self.law, PILeader):
            pi = PILeader(gain, self.law.integral_gain)
            return pi.closed_loop(b.A, b.B, b.C_leader)
        k = as_matrix2("gain", gain)
        if np.any(k):
            raise ParameterError(
                f"`leader.K` = {k.tolist()} is not used by the backstepping law (its gains "
                "are the kernel's); leave K out"
            )
        # A + B F, kept sparse: B F has only the leader's two (full) rows, so large chains
        # cost O(N) memory (BacksteppingLeader.closed_loop is the dense form of the same sum)
        bf = np.asarray(b.B) @ self.law.feedback_matrix(b.theta, b.weights)
        rows, cols = np.nonzero(bf)
        a = sp.coo_matrix(b.A)
        # assembled from triplets: tocsr() sums the overlap of A's and B F's entries into a
        # canonical matrix (sorted, no duplicates), as the banded solvers expect
        return sp.coo_matrix(
            (
                np.concatenate([a.data, bf[rows, cols]]),
                (np.concatenate([a.row, rows]), np.concatenate([a.col, cols])),
            ),
            shape=a.shape,
        ).tocsr()

    def _rows(self, m: Any) -> FloatArray:
        a = np.asarray(m, dtype=float)
        return np.vstack([a, np.zeros((self.n_extra, a.shape[1]))])

    def _cols(self, c: Any) -> sp.csr_matrix:
        c = sp.csr_matrix(c)
        return sp.hstack([c, sp.csr_matrix((c.shape[0], self.n_extra))]).tocsr()

    @property
    def B_w(self) -> FloatArray:
        return self._rows(self.base.B_w)

    @property
    def E(self) -> FloatArray:
        return self._rows(self.base.E)

    @property
    def C_leader(self) -> sp.csr_matrix:
        return self._cols(self.base.C_leader)

    @property
    def C_z(self) -> sp.csr_matrix:
        return self._cols(self.base.C_z)

    def output_matrix(self, output: Any) -> sp.csr_matrix:
        return self._cols(self.base.output_matrix(output))

    def split(self, state: ArrayLike) -> FloatArray:
        """Augmented state(s) → node values (..., m, 2); the law's states are dropped."""
        s = np.asarray(state)
        return np.asarray(self.base.split(s[..., : self.base.n_states]))

    def law_states(self, state: ArrayLike) -> FloatArray:
        """The law's own states (..., n_extra) of augmented state(s)."""
        return np.asarray(state)[..., self.base.n_states :]

    def join(self, agents: ArrayLike) -> FloatArray:
        """Node values (..., m, 2) → augmented state(s), the law's states zero."""
        y = np.asarray(self.base.join(agents))
        return np.concatenate([y, np.zeros((*y.shape[:-1], self.n_extra))], axis=-1)
