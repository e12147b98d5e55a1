"""steady.normal against exact solutions, identities and its own refinement.

Exact references: Hertz (K = C = 0), paper eq. 2.5 (elastic=False), Winkler
(elastic=False, K = 0), and the closed form for C = 0, K > 0 derived below
(Carleman's solution of the dominant equation). Identities: energy
M = K D int P^2, eq. 4.1's form of M, W = D int P, all evaluated with quadrature
rules independent of the solver's nodes.
"""

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.special import gamma

from steady import reference as ref
from steady.normal import DEFAULT_N, K_CLOSED_FORM, solve_normal


def _graded_rule(levels=30, ratio=0.3, q=24):
    """Composite Gauss rule on [-1, 1], geometric towards both ends (independent of
    the solver's mesh: other ratio, depth and degree)."""
    d = 0.5 * ratio ** np.arange(levels + 1)
    right = np.append(1.0 - d, 1.0)
    br = np.concatenate([-right[::-1], [0.0], right])
    t, w = np.polynomial.legendre.leggauss(q)
    mid, half = 0.5 * (br[1:] + br[:-1]), 0.5 * (br[1:] - br[:-1])
    return ((mid[:, None] + half[:, None] * t).ravel(), (half[:, None] * w).ravel())


XQ, WQ = _graded_rule()


def carleman(K, W):
    """Exact solution for C = 0 (no layer spring), elastic bodies, K >= 0.

    K P + CPV int P(s)/(xi-s) ds = D (L + xi) has the solution bounded at both
    ends P = (D sin(pi a)/pi) (1-xi)^a (1+xi)^(1-a), cot(pi a) = K/pi, with
    L = 1 - 2a (from (z-1)^a (z+1)^(1-a) = z + 1 - 2a + O(1/z) and Plemelj) and
    W = D int P = 2 a (1-a) D^2. K = 0 is Hertz (a = 1/2).
    Returns D, L, P(xi) callable, mu_R (from M = K D int P^2, Beta integrals).
    """
    a = math.atan2(math.pi, K) / math.pi
    D = math.sqrt(W / (2.0 * a * (1.0 - a)))
    c = D * math.sin(math.pi * a) / math.pi
    L = 1.0 - 2.0 * a
    int_p2 = c**2 * 8.0 * gamma(2 * a + 1) * gamma(3 - 2 * a) / gamma(4)
    mu_R = K * D * int_p2 / W

    def P(xi):
        xi = np.asarray(xi, float)
        return c * np.clip(1 - xi, 0, None) ** a * np.clip(1 + xi, 0, None) ** (1 - a)

    return D, L, P, mu_R


# --- exact limits ------------------------------------------------------------------

@pytest.mark.parametrize("W", [1e-5, 1e-3, 1e-1])
def test_hertz_limit(W):
    s = solve_normal(0.0, 0.0, W=W)
    D0 = ref.hertz_half_width(W)
    assert s.D == pytest.approx(D0, rel=1e-8), "Hertz half-width"
    assert abs(s.L) < 1e-12, "Hertz contact is centred"
    # pointwise: 1.3e-6 of the peak at n = 8 (the sqrt edges are the worst case),
    # 1e-5 within 1e-8 of the edges (below the smallest panel)
    inner = 1 - np.abs(XQ) > 1e-8
    P = ref.hertz_pressure(XQ, W)
    np.testing.assert_allclose(s.pressure(XQ[inner]), P[inner], atol=2e-6 * P.max(), rtol=0,
                               err_msg="Hertz pressure D0/pi sqrt(1-xi^2)")
    np.testing.assert_allclose(s.pressure(XQ), P, atol=2e-5 * P.max(), rtol=0)
    assert abs(s.mu_R) < 1e-12 and s.delta_max == 0.0


@pytest.mark.parametrize("K", [0.3, 1.0, 3.0, 10.0, K_CLOSED_FORM])
def test_no_spring_closed_form(K):
    """C = 0, K > 0: the Nystrom path against the Carleman closed form (edge
    exponents a and 1 - a, a = atan(pi/K)/pi < 1/2)."""
    W = 1e-3
    D, L, P, mu_R = carleman(K, W)
    s = solve_normal(K, 0.0, W=W)
    assert s.D == pytest.approx(D, rel=1e-6), "D vs closed form"
    assert s.L == pytest.approx(L, rel=1e-6), "L = 1 - 2a"
    assert s.mu_R == pytest.approx(mu_R, rel=1e-6), "mu_R vs closed form"
    assert s.delta_max == pytest.approx(K * W, rel=1e-9), "C = 0: the dent K W behind"
    if K <= 10:     # pointwise: 2e-6 of the peak up to K = 10; ~1e-3 at K = 30
        x = np.linspace(-0.99, 0.99, 41)
        np.testing.assert_allclose(s.pressure(x), P(x), atol=2e-6 * P(x).max(), rtol=0)


@pytest.mark.parametrize("K", [K_CLOSED_FORM * 1.0001, 100.0])
def test_no_spring_branch_is_the_limit_of_small_C(K):
    """For C = 0 and K > K_CLOSED_FORM the solver returns the closed form. Check
    it against the Nystrom path at small C > 0, which tends to it linearly in C
    (measured: D differs by ~3C at K = 100), and the identities."""
    W = 1e-3
    s = solve_normal(K, 0.0, W=W)
    for C in (1e-5, 1e-6):
        t = solve_normal(K, C, W=W)
        assert abs(t.D / s.D - 1) < 10 * C and abs(t.L / s.L - 1) < 10 * C, (C, t.D, s.D)
        assert abs(t.mu_R / s.mu_R - 1) < 10 * C
        assert abs(t.delta_max / s.delta_max - 1) < 10 * C
    P = s.pressure(XQ)
    assert s.D * (WQ @ P) == pytest.approx(W, rel=1e-6)
    assert s.M == pytest.approx(K * s.D * (WQ @ P**2), rel=1e-6)
    np.testing.assert_allclose(s.pressure(s.xi), s.P, rtol=1e-14)
    x = np.linspace(-0.9, 0.9, 7)
    fd = (s.pressure(x + 1e-6) - s.pressure(x - 1e-6)) / 2e-6
    np.testing.assert_allclose(s.dpressure(x), fd, rtol=1e-6)
    # the penetration (uses int_xi^1 P) against adaptive quadrature of P
    for v in (-0.5, 0.0, 0.7):
        tail = quad(s.pressure, v, 1.0, epsabs=1e-14, epsrel=1e-12, limit=200)[0]
        assert float(s.penetration(v)) == pytest.approx(K * s.D * tail, rel=1e-9)
    # the same D given instead of W
    assert solve_normal(K, 0.0, D=s.D).W == pytest.approx(W, rel=1e-13)


@pytest.mark.parametrize("K,C,D", [(1.0, 0.1, 0.1), (10.0, 0.1, 0.1), (0.1, 0.1, 0.1),
                                   (100.0, 0.01, 0.05), (1.0, 10.0, 0.01)])
def test_rigid_bodies_eq_2_5(K, C, D):
    s = solve_normal(K, C, D=D, elastic=False)
    P = ref.rigid_pressure(XQ, K, C, D)
    # pointwise 4e-6 of the peak at n = 8 in the thinnest edge layer here (De = 0.002)
    np.testing.assert_allclose(s.pressure(XQ), P, atol=5e-6 * P.max(), rtol=0,
                               err_msg="paper eq. 2.5")
    assert s.L == pytest.approx(ref.rigid_shift(K, C, D), rel=1e-6, abs=1e-12)
    assert s.W == pytest.approx(ref.rigid_load(K, C, D), rel=1e-6)
    # rigid bodies: v3 = gamma - x^2/(2R) in contact, zero at the leading edge, so
    # Delta_max = D^2 (1+L)^2/2 at xi = -L (the cylinder's lowest point)
    assert s.delta_max == pytest.approx(D**2 * (1 + s.L) ** 2 / 2, rel=1e-7)
    assert s.xi_delta_max == pytest.approx(-s.L, abs=1e-6)


def test_rigid_given_load_and_winkler():
    s = solve_normal(1.0, 0.1, W=2e-3, elastic=False)
    assert ref.rigid_load(1.0, 0.1, s.D) == pytest.approx(2e-3, rel=1e-9)
    w = solve_normal(0.0, 0.5, W=1e-3, elastic=False)     # no dashpot: Winkler
    assert w.D == pytest.approx(ref.winkler_half_width(0.5, 1e-3), rel=1e-9)
    assert abs(w.L) < 1e-12


def test_paper_fig3_asymptotes():
    """Paper section 5: D/D0 -> 1.49 (C = 0.1) and 2.71 (C = 1) as C/K grows, W = 0.001."""
    for C, paper in ((0.1, 1.49), (1.0, 2.71)):
        for K in (C / 100.0, 0.0):          # right end of Fig. 3, and the limit
            s = solve_normal(K, C, W=1e-3)
            assert round(s.D_over_D0, 2) == paper, (C, K, s.D_over_D0)
    # and the layer without a dashpot is symmetric: no shift, no rolling resistance
    s = solve_normal(0.0, 0.1, W=1e-3)
    assert abs(s.L) < 1e-12 and abs(s.mu_R) < 1e-12


# --- identities --------------------------------------------------------------------

@pytest.mark.parametrize("K,C,W", [(1.0, 0.1, 1e-3), (10.0, 1.0, 1e-2), (0.1, 0.01, 1e-4),
                                   (100.0, 0.1, 1e-5)])
def test_energy_and_moment_identities(K, C, W):
    """Multiply eq. 2.1 by P and integrate: the Cauchy term vanishes (odd kernel),
    -(C/D) int P P' = 0 (P(+-1) = 0), so K int P^2 = D int (L + xi) P = M/D, i.e.
    M = K D int P^2. Also M = -(D^2/2) int (xi+L)^2 P' (eq. 4.1, T = 0) and
    W = D int P (eq. 2.3)."""
    s = solve_normal(K, C, W=W)
    P, F = s.pressure(XQ), s.dpressure(XQ)
    assert s.D * (WQ @ P) == pytest.approx(W, rel=1e-10)
    assert s.M == pytest.approx(K * s.D * (WQ @ P**2), rel=1e-7), "energy identity"
    assert s.M == pytest.approx(-(s.D**2 / 2) * (WQ @ ((XQ + s.L) ** 2 * F)), rel=1e-7)
    assert s.mu_R == pytest.approx(s.M / W, rel=1e-14)
    # the penetration at the trailing edge is the permanent dent K W
    assert float(s.penetration(-1.0)) == pytest.approx(K * W, rel=1e-7)
    assert s.delta_max >= K * W * (1 - 1e-12)


@pytest.mark.parametrize("K,C,W", [(1.0, 0.1, 1e-3), (10.0, 1.0, 1e-2), (100.0, 0.01, 1e-5),
                                   (0.1, 10.0, 1e-1)])
def test_equation_2_1_residual_off_nodes(K, C, W):
    """The returned P satisfies eq. 2.1 itself (not the solver's F form): the
    Cauchy integral by adaptive CPV quadrature (QAWC) at points between nodes.
    Residuals measured at n = 8: 1e-11 to 4e-7 D, 2.4e-6 D inside the thin
    leading-edge layer of K = 100, C = 0.01."""
    s = solve_normal(K, C, W=W)
    for x in (-0.7, 0.3, 0.8, 0.95):
        cpv = quad(s.pressure, -1, 1, weight="cauchy", wvar=x, limit=400,
                   epsabs=1e-15, epsrel=1e-12)[0]          # int P(s)/(s - x) ds
        res = -cpv + K * s.pressure(x) - (C / s.D) * s.dpressure(x) - s.D * (s.L + x)
        assert abs(res) < 5e-6 * s.D, (x, res / s.D)


# --- convergence -------------------------------------------------------------------

def _errors(K, C, W, ns, n_ref=16):
    r = solve_normal(K, C, W=W, n=n_ref)
    out = []
    for n in ns:
        s = solve_normal(K, C, W=W, n=n)
        out.append(max(abs(s.D / r.D - 1), abs(s.L / r.L - 1),
                       abs(s.delta_max / r.delta_max - 1), abs(s.mu_R / r.mu_R - 1)))
    return np.array(out)


def test_refinement_study():
    """Errors in D, L, Delta_max, mu_R against n = 16 fall exponentially with n (the
    nodes per panel; the grading depth grows with it): fitted rate and default."""
    ns = np.array([4, 5, 6, 7, 8])
    for K, C, W in ((1.0, 0.1, 1e-3), (10.0, 1.0, 1e-2)):
        err = _errors(K, C, W, ns)
        rate = -np.polyfit(ns, np.log(err), 1)[0]      # err ~ exp(-rate n)
        assert rate > 1.5, (K, C, W, err)
        assert np.all(np.diff(np.log(err)) < 0), err
        assert err[list(ns).index(DEFAULT_N)] <= 1e-6, err


# --- robustness --------------------------------------------------------------------

@pytest.mark.parametrize("W", [1e-5, 1e-3, 1e-1])
def test_parameter_sweep(W):
    """Every solve of the grid succeeds, P >= 0, W = D int P and the energy
    identity hold (both from quadrature independent of the solver)."""
    for K in (0.0, 0.1, 1.0, 10.0, 100.0):
        for C in (0.0, 0.01, 0.1, 1.0, 10.0):
            tol = 1e-6
            s = solve_normal(K, C, W=W)
            P = s.pressure(XQ)
            assert P.min() >= -tol * P.max(), (K, C, W, P.min())
            assert s.P.min() >= -tol * s.P.max(), (K, C, W)
            assert -1 < s.L < 1 + tol and s.D >= s.D0 * (1 - 1e-8), (K, C, W)
            assert s.D * (WQ @ P) == pytest.approx(W, rel=tol), (K, C, W)
            assert s.M == pytest.approx(K * s.D * (WQ @ P**2), rel=tol, abs=1e-14), (K, C, W)


# --- API ---------------------------------------------------------------------------

def test_callables_and_edges():
    s = solve_normal(1.0, 0.1, W=1e-3)
    x = np.array([[-2.0, -1.0], [0.3, 1.5]])
    assert s.pressure(x).shape == (2, 2)
    assert s.pressure(-2.0) == 0.0 and s.pressure(1.5) == 0.0
    assert abs(s.pressure(1.0)) < 1e-12 and abs(s.pressure(-1.0)) < 1e-14
    np.testing.assert_allclose(s.pressure(s.xi), s.P, atol=1e-14)
    # P' by finite differences of the callable
    h = 1e-6
    xs = np.linspace(-0.9, 0.9, 7)
    fd = (s.pressure(xs + h) - s.pressure(xs - h)) / (2 * h)
    np.testing.assert_allclose(s.dpressure(xs), fd, atol=1e-7 * np.abs(fd).max())
    assert s.x_leading - s.x_trailing == pytest.approx(2 * s.D)
    assert (s.x_leading + s.x_trailing) / 2 == pytest.approx(s.D * s.L)
    # given D gives back the same solution
    t = solve_normal(1.0, 0.1, D=s.D)
    assert t.W == pytest.approx(1e-3, rel=1e-10) and t.L == pytest.approx(s.L, rel=1e-10)


@pytest.mark.parametrize("kwargs,name", [
    (dict(K=-1.0, C=0.1, W=1e-3), "K = -1"),
    (dict(K=1.0, C=float("nan"), W=1e-3), "C = nan"),
    (dict(K=float("inf"), C=0.1, W=1e-3), "K = inf"),
    (dict(K=1.0, C=0.1, W=0.0), "W = 0"),
    (dict(K=50.0, C=0.0, W=0.0), "W = 0"),          # the closed-form branch too
    (dict(K=1.0, C=0.1, D=-0.1), "D = -0.1"),
    (dict(K=1.0, C=0.1), "exactly one of W"),
    (dict(K=1.0, C=0.1, W=1e-3, D=0.1), "exactly one of W"),
    (dict(K=1.0, C=0.0, W=1e-3, elastic=False), "C = 0"),
    (dict(K=1.0, C=0.1, W=1e-3, n=2), "n = 2"),
])
def test_bad_input(kwargs, name):
    with pytest.raises(ValueError, match=name.replace("(", r"\(")) as e:
        solve_normal(**kwargs)
    if "=" in name:
        assert "[" in str(e.value) or "(" in str(e.value), "message gives the range"


@pytest.mark.parametrize("K, C, W", [(1.0, 0.01, 0.01), (10.0, 0.1, 1.4988e-3), (0.3, 3.0, 1e-4),
                                     (100.0, 0.03, 1e-5), (3.0, 0.01, 0.1)])
def test_rigid_mode_load_solve_converges(K, C, W):
    """Rigid bodies (elastic=False) for a given W: D from the solver gives back W through
    the closed form of eq. 2.5 (W = 2 D^2 L/K). Cases that once stalled at W(D)'s
    round-off (De ~ 0.1) included."""
    sol = solve_normal(K, C, W, elastic=False)
    assert ref.rigid_load(K, C, sol.D) == pytest.approx(W, rel=1e-7)
    assert sol.L == pytest.approx(ref.rigid_shift(K, C, sol.D), abs=1e-8)
