r"""Robin references (``analysis.robin``) and the closed-loop spectrum (``analysis.spectrum``).

References: the characteristic equation μ cos μ + k sin μ = 0 of DESIGN.md §2 (and its
hyperbolic twin ν cosh ν + k sinh ν = 0 for k < −1), its bracketing intervals (derived in
the docstrings), the chain's exact discrete dispersion relation of
``tests/_chain_reference.py``, and second-order convergence of the chain to the PDE.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from _chain_reference import chain_eigenvalues, continuum_mu1, continuum_unstable_nu
from _refusal import refused

from continuum_ctrl import FormationNetwork
from continuum_ctrl.analysis.robin import (
    robin_eigenvalues,
    robin_hinf_l2,
    robin_hinf_leader,
    robin_roots,
    robin_transfer,
)
from continuum_ctrl.analysis.spectrum import analytic_eigenvalues, closed_loop_spectrum
from continuum_ctrl.errors import ParameterError

D_PAPER = 0.015
D_FULL = np.array([[0.02, 0.005], [0.005, 0.01]])
K_FULL = np.array([[2.0, 0.5], [-0.3, 1.0]])


def _order(errors: list[float]) -> np.ndarray:
    """Observed orders log2(e_N / e_2N) for N doubling."""
    e = np.asarray(errors)
    return np.log2(e[:-1] / e[1:])


# ---------------------------------------------------------------------------------------
# robin_roots: the continuum characteristic equation
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("k", [-0.9, -0.5, 0.0, 0.3, 1.0, 5.0, 8.0, 50.0])
def test_robin_roots_stable_gains(k: float) -> None:
    r"""Roots of f(μ) = μ cos μ + k sin μ for k > −1: residual zero, one per ((n−1)π, nπ).

    Reference: DESIGN.md §2. Bracketing (derived): f(nπ) = (−1)ⁿ nπ alternates in sign, and
    on ((n−1)π, nπ) there is exactly one root (tan μ = −μ/k has one solution per branch of
    tan); for k > 0 it lies in ((n − ½)π, nπ) (tan < 0), for −1 < k < 0 in
    ((n − 1)π, (n − ½)π), for k = 0 it is (n − ½)π. A missed or duplicated root breaks the
    bracket of every later root. The first root is checked against an independent solver
    (``continuum_mu1`` of tests/_chain_reference.py).
    """
    mu = robin_roots(k, 12)
    assert mu.shape == (12,)
    n = np.arange(1, 13)
    residual = mu * np.cos(mu) + k * np.sin(mu)
    np.testing.assert_allclose(residual, 0.0, atol=1e-12 * max(1.0, abs(k)))
    assert np.all((n - 1) * np.pi < mu) and np.all(mu < n * np.pi)
    if k > 0:
        assert np.all(mu > (n - 0.5) * np.pi)
    elif k < 0:
        assert np.all(mu < (n - 0.5) * np.pi)
    assert mu[0] == pytest.approx(continuum_mu1(k), rel=1e-13)
    np.testing.assert_allclose(robin_eigenvalues(0.015, k, 12), -0.015 * mu**2, rtol=1e-15)


def test_robin_roots_k_zero_are_half_integers() -> None:
    """k = 0: cos μ = 0, μ_n = (n − ½)π. Reference: DESIGN.md §2."""
    mu = robin_roots(0.0, 20)
    np.testing.assert_allclose(mu, (np.arange(1, 21) - 0.5) * np.pi, rtol=1e-14)


@pytest.mark.parametrize("k", [-1.5, -2.0, -5.0, -20.0])
def test_robin_roots_unstable_gains(k: float) -> None:
    r"""k < −1: first entry −ν with ν cosh ν + k sinh ν = 0; then real roots in (nπ, (n+½)π).

    Reference: DESIGN.md §2 (an unstable mode sinh νθ, eigenvalue +dν²). Bracketing
    (derived): tan μ = −μ/k = μ/|k| > 0 needs μ in (nπ, (n + ½)π), n ≥ 1, one root each
    (μ/|k| < μ grows slower than tan on each branch for |k| > 1). ν is compared with the
    independent solver ``continuum_unstable_nu`` (tanh ν = ν/|k|).
    """
    mu = robin_roots(k, 8)
    nu = -mu[0]
    assert nu > 0
    assert nu * np.cosh(nu) + k * np.sinh(nu) == pytest.approx(0.0, abs=1e-11 * np.cosh(nu))
    assert nu == pytest.approx(continuum_unstable_nu(k), rel=1e-12)
    real = mu[1:]
    n = np.arange(1, real.size + 1)
    np.testing.assert_allclose(real * np.cos(real) + k * np.sin(real), 0.0, atol=1e-11 * abs(k))
    assert np.all(n * np.pi < real) and np.all(real < (n + 0.5) * np.pi)
    lam = robin_eigenvalues(0.015, k, 3)
    assert lam[0] == pytest.approx(0.015 * nu**2, rel=1e-14)  # the unstable eigenvalue
    assert np.all(lam[1:] < 0)


def test_robin_k_minus_one_is_marginal() -> None:
    """k = −1: μ = 0 is a root (eigenvalue 0, the marginal case), then tan μ = μ, μ ≈ 4.4934.

    Reference: DESIGN.md §2; the first positive root of tan μ = μ is 4.493409457909064.
    """
    mu = robin_roots(-1.0, 3)
    assert mu[0] == 0.0
    assert mu[1] == pytest.approx(4.493409457909064, rel=1e-13)
    np.testing.assert_allclose(mu * np.cos(mu) - np.sin(mu), 0.0, atol=1e-12)


@pytest.mark.parametrize("k", [0.0, 0.5, 5.0, -0.5])
def test_robin_transfer_and_gains(k: float) -> None:
    r"""G(s) = sinh q/(q cosh q + k sinh q), q = √(s/d); G(0) = 1/(1 + k), |G(jω)| decreasing.

    Reference: DESIGN.md §2, evaluated here directly from sinh/cosh (moderate |q|), and the
    DC profile θ/(1+k) whose L2(0, 1) norm is 1/(√3 (1 + k)).
    """
    d = 0.02
    s = 1j * np.array([1e-4, 0.01, 0.1, 0.5, 1.0])
    q = np.sqrt(s / d)
    direct = np.sinh(q) / (q * np.cosh(q) + k * np.sinh(q))
    np.testing.assert_allclose(robin_transfer(s, d, k), direct, rtol=1e-12)
    assert complex(robin_transfer(0.0, d, k)) == pytest.approx(1.0 / (1.0 + k), rel=1e-15)
    mags = np.abs(robin_transfer(1j * np.geomspace(1e-4, 1e3, 200), d, k))
    assert np.all(np.diff(mags) < 0)
    assert robin_hinf_leader(k) == pytest.approx(1.0 / (1.0 + k), rel=1e-15)
    assert robin_hinf_l2(k) == pytest.approx(1.0 / (np.sqrt(3.0) * (1.0 + k)), rel=1e-15)
    assert robin_hinf_leader(-1.5) == np.inf


# ---------------------------------------------------------------------------------------
# the closed-loop chain's spectrum
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("gains", [(5.0, 8.0), (0.0, 0.0), (-0.5, 3.0), (-2.0, 5.0)])
def test_chain_spectrum_is_the_discrete_dispersion_relation(gains: tuple[float, float]) -> None:
    r"""For diagonal D and K the chain's eigenvalues are exactly those of the two scalar chains.

    Reference: the discrete dispersion relation tan(Nφ) = −sin φ/(hk), λ = −(4d/h²)
    sin²(φ/2) (and its hyperbolic branches), derived in tests/_chain_reference.py. The
    decay rate is −max Re λ: negative for k < −1.
    """
    n, d = 12, (0.015, 0.03)
    net = FormationNetwork(d, gains)
    spec = closed_loop_spectrum(net, n, count=2 * n, method="dense")
    ref = np.sort(np.concatenate([chain_eigenvalues(n, gains[j], d[j]) for j in range(2)]))[::-1]
    assert spec.eigenvalues.shape == (2 * n,)
    np.testing.assert_allclose(spec.eigenvalues.imag, 0.0, atol=1e-9)
    np.testing.assert_allclose(spec.eigenvalues.real, ref, rtol=1e-9, atol=1e-12)
    assert spec.decay_rate == pytest.approx(-ref[0], rel=1e-10)
    assert spec.stable == (min(gains) > -1)
    assert spec.method == "dense" and spec.n_agents == n


def test_chain_spectrum_converges_to_robin_second_order() -> None:
    r"""Slowest chain eigenvalues → −dμ_n² (and the unstable +dν²) at order h².

    Reference: DESIGN.md §2 and the second-order ghost-node scheme of §3; μ_n and ν from
    the characteristic equations (checked above). The observed order log2(e_N/e_2N) over
    N = 20, 40, 80 must be 2 ± 0.1 for the four slowest modes, including the unstable one.
    """
    d = (D_PAPER, D_PAPER)
    for gains in [(5.0, 8.0), (-2.0, 5.0)]:
        net = FormationNetwork(d, gains)
        analytic = analytic_eigenvalues(net, 4)
        assert analytic is not None
        errors = []
        for n in (20, 40, 80):
            spec = closed_loop_spectrum(net, n, count=4, method="dense")
            errors.append(np.abs(spec.eigenvalues[:4].real - analytic))
        orders = _order(errors)
        np.testing.assert_allclose(orders, 2.0, atol=0.1)
        assert spec.analytic_decay_rate == pytest.approx(-analytic[0], rel=1e-15)
    unstable = closed_loop_spectrum(FormationNetwork(d, (-2.0, 5.0)), 80)
    nu = continuum_unstable_nu(-2.0)
    assert unstable.decay_rate < 0
    assert unstable.analytic_decay_rate == pytest.approx(-D_PAPER * nu**2, rel=1e-12)


def test_shift_invert_agrees_with_dense() -> None:
    """Shift-invert (slowest modes by ARPACK) = dense eigenvalues, N = 300.

    Reference: the dense LAPACK spectrum of the same matrix (non-diagonal D, non-symmetric
    K: complex pairs possible) and, for the paper's diagonal case, the exact discrete
    dispersion relation of tests/_chain_reference.py.
    """
    n = 300
    net = FormationNetwork(D_FULL, K_FULL)
    dense = closed_loop_spectrum(net, n, count=6, method="dense")
    si = closed_loop_spectrum(net, n, count=6, method="shift-invert")
    assert si.method == "shift-invert"
    np.testing.assert_allclose(si.eigenvalues[:6], dense.eigenvalues[:6], rtol=1e-9)
    assert si.decay_rate == pytest.approx(dense.decay_rate, rel=1e-10)
    assert si.analytic is None and si.analytic_decay_rate is None

    paper = FormationNetwork((D_PAPER, D_PAPER), (5.0, 8.0))
    si = closed_loop_spectrum(paper, n, count=6, method="shift-invert")
    ref = np.sort(np.concatenate([chain_eigenvalues(n, k, D_PAPER) for k in (5.0, 8.0)]))[::-1]
    np.testing.assert_allclose(si.eigenvalues[:6].real, ref[:6], rtol=1e-9)


@pytest.mark.parametrize("k_unstable", [-2.0, -20.0])
def test_shift_invert_sees_an_unstable_mode(k_unstable: float) -> None:
    r"""An unstable leader gain gives a negative decay rate with shift-invert too.

    Reference: the discrete dispersion relation (tests/_chain_reference.py): for k < −1 the
    chain has the eigenvalue +(4d/h²) sinh²(ψ/2) > 0, ≈ dν² (ν = 1.915 for k = −2, ≈ 20
    for k = −20). For k = −20 that eigenvalue (≈ 6) is farther from 0 than a dozen stable
    ones, so eigenvalues "nearest 0" alone do not decide stability. ``method="auto"`` uses
    shift-invert beyond 2000 states, i.e. every N > 1000 certificate depends on this.
    """
    n = 300
    net = FormationNetwork((D_PAPER, D_PAPER), (k_unstable, 5.0))
    expected = chain_eigenvalues(n, k_unstable, D_PAPER).max()
    assert expected > 0
    si = closed_loop_spectrum(net, n, method="shift-invert")
    assert si.decay_rate == pytest.approx(-expected, rel=1e-9)
    assert not si.stable


def test_spectrum_to_dict_is_json() -> None:
    """to_dict: JSON (allow_nan=False) with real eigenvalues as numbers, complex as {re, im}.

    Reference: DESIGN.md §6 (``spectrum: {decay_rate, analytic_decay_rate, slowest}``);
    K = [[1, 4], [−4, 1]] gives complex slow modes (checked on the dense eigenvalues).
    """
    spec = closed_loop_spectrum(FormationNetwork(D_FULL, [[1.0, 4.0], [-4.0, 1.0]]), 10)
    out = json.loads(json.dumps(spec.to_dict(count=6), allow_nan=False))
    assert out["analytic_decay_rate"] is None and out["analytic_slowest"] is None
    assert out["decay_rate"] == pytest.approx(-spec.eigenvalues.real.max())
    assert any(isinstance(z, dict) for z in out["slowest"])
    for z, ref in zip(out["slowest"], spec.eigenvalues[:6], strict=True):
        if isinstance(z, dict):
            assert complex(z["re"], z["im"]) == pytest.approx(ref)
        else:
            assert abs(ref.imag) < 1e-9 and z == pytest.approx(ref.real)
    paper = closed_loop_spectrum(FormationNetwork((D_PAPER, D_PAPER), (5.0, 8.0)), 10)
    out = json.loads(json.dumps(paper.to_dict(), allow_nan=False))
    assert all(isinstance(z, float) for z in out["slowest"])
    assert out["analytic_decay_rate"] == pytest.approx(D_PAPER * continuum_mu1(5.0) ** 2)


def test_spectrum_method_refused() -> None:
    """An unknown ``method`` is refused naming the argument. Reference: STYLE.md §6."""
    with refused(ParameterError, "`method`", "'eig'"):
        closed_loop_spectrum(FormationNetwork((D_PAPER, D_PAPER), (5.0, 8.0)), 10, method="eig")


@pytest.mark.parametrize(
    ("k1", "state"), [(5.0, "stable"), (-1.0, "marginal"), (-2.0, "unstable")]
)
def test_stability_is_decided_outside_the_rounding_band(k1: float, state: str) -> None:
    """k = −1 is the stability limit: the chain has the straight-line equilibrium y = θc,
    (I + K)c = 0 (DESIGN §2), so the eigenvalue 0 exactly, computed as ±1e-16 — neither
    stable nor unstable in floating point. k = −2 is unstable (Robin root tanh μ = μ/2
    gives λ = dμ² > 0), k = 5 stable."""
    net = FormationNetwork(np.diag([0.1, 0.01]), np.diag([k1, 5.0]))
    spec = closed_loop_spectrum(net, 5)
    assert (spec.stable, spec.marginal, spec.unstable) == (
        state == "stable",
        state == "marginal",
        state == "unstable",
    )
    assert 0.0 < spec.rounding < 1e-10
    assert spec.to_dict()["marginal"] is (state == "marginal")
