"""Independent review of the general layer law's steady side (issue 9).

Each check here is computed by a route the project's code does not take:
- the rigid roll on the Winkler layer by brute-force integration of the branch ODEs
  along the contact (the trailing edge found as the event P = 0, the load and moment
  integrated with the ODE, the wake dissipation by integrating the free (p = 0) law
  behind the contact) against `steady.reference.rigid_winkler` (closed forms) and
  `wake_dissipation` (eigen-decomposition);
- the creep compliance by integrating the law's ODEs under a unit step of P, against
  `creep_compliance` (Laplace roots);
- the rest-creep half-width by time-stepping the pointwise contact under a held load
  (exact exponential branch updates, the load found per step), against
  `rest_creep_half_width` (Lee-Radok argument);
- the parallel dashpot with elastic bodies against the Maxwell solver `steady.normal`
  (C = 0) and the rigid limit of a compliant layer (expected failures: see below).
Scaled units of docs/model.md section 3: lengths over R, P = 2p/(pi E*), u = v3/R.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from steady import reference as ref
from steady.layer_normal import solve_layer_normal
from steady.normal import solve_normal
from steady.params import ScaledProny

W = 1e-3
LAWS = {
    "maxwell": ScaledProny(0.0, (1.0,), (1e-2,), 0.0),
    "sls": ScaledProny(0.5, (2.0,), (1e-2,), 0.0),
    "kelvin_voigt": ScaledProny(1.0, (), (), 1e-3),
    "three_branches": ScaledProny(0.3, (0.5, 1.0, 3.0), (1e-1, 1e-3, 1e-5), 0.0),
    "three_branches_dashpot": ScaledProny(0.3, (0.5, 1.0, 3.0), (1e-1, 1e-3, 1e-5), 2e-4),
    "two_maxwell": ScaledProny(0.0, (1.0, 2.0), (1e-1, 1e-3), 0.0),
}


def _contact_by_ode(law, vr, b):
    """Integrate from the inlet x = b (u = 0, S_i = 0) along s = b - x:
    dS_i/ds = -S_i/l_i + e_i x (from -V dS/dx + S/tau = e du/dt, du/dt = (V/R) x),
    with W, M and the contact dissipation as extra states; stop where P = 0."""
    e, l = np.array(law.e, float), vr * np.array(law.tau, float)
    kap, n = vr * law.visc, len(law.e)

    def P(x, S):
        return law.e_inf * 0.5 * (b * b - x * x) + S.sum() + kap * x

    def rhs(s, y):
        x, S = b - s, y[:n]
        p = P(x, S)
        return np.concatenate([-S / l + e * x, [p, p * x, np.sum(S**2 / (e * l)) + kap * x * x]])

    def edge(s, y):
        return P(b - s, y[:n])
    edge.terminal, edge.direction = True, -1
    sol = solve_ivp(rhs, (0.0, 2 * b + 10.0), np.zeros(n + 3), method="LSODA", events=edge,
                    rtol=1e-12, atol=1e-15, first_step=1e-9 * b)
    s_a, y = sol.t_events[0][0], sol.y_events[0][0]
    return dict(a=s_a - b, W=y[n], M=y[n + 1], contact=y[n + 2], S=y[:n],
                u=0.5 * (b * b - (b - s_a) ** 2))


def _wake_by_ode(law, vr, u0, S0):
    """Dissipation behind the contact: P = 0, in d = distance behind the exit,
    kappa = 0: (e_inf + sum e) du/dd = sum S_i/l_i; kappa > 0: du/dd = -(e_inf u + sum S)/kappa."""
    e, l = np.array(law.e, float), vr * np.array(law.tau, float)
    kap, n, eg = vr * law.visc, len(law.e), law.e_inf + sum(law.e)

    def rhs(d, y):
        u, S = y[0], y[1:n + 1]
        du = -(law.e_inf * u + S.sum()) / kap if kap > 0 else np.sum(S / l) / eg
        return np.concatenate([[du], -S / l + e * du, [np.sum(S**2 / (e * l)) + kap * du * du]])

    scales = list(l) + ([kap / law.e_inf] if kap > 0 and law.e_inf > 0 else [])
    sol = solve_ivp(rhs, (0.0, 60 * max(scales)), np.concatenate([[u0], S0, [0.0]]),
                    method="Radau", rtol=1e-11, atol=1e-16)
    return sol.y[-1, -1]


@pytest.mark.parametrize("name", list(LAWS))
@pytest.mark.parametrize("vr", [1e-2, 1e2, 1e6])   # tau far above, near, far below the passage
def test_rigid_winkler_against_brute_force_ode(name, vr):
    law = LAWS[name]
    r = ref.rigid_winkler(law, vr, W=W)
    o = _contact_by_ode(law, vr, r.b)
    assert o["a"] == pytest.approx(r.a, rel=1e-8)           # trailing edge where P = 0
    assert o["W"] == pytest.approx(W, rel=1e-9)
    assert o["M"] == pytest.approx(r.M, rel=1e-6)            # tiny M at 1e6/s: ODE-limited
    if law.e:
        wake = _wake_by_ode(law, vr, o["u"], o["S"])
        scale = W / r.b
        assert ref.wake_dissipation(law, vr, o["u"], o["S"], stress_scale=scale) == \
            pytest.approx(wake, rel=1e-6, abs=1e-12 * r.M)
        assert o["contact"] + wake == pytest.approx(o["M"], rel=1e-6)   # energy, by ODE alone
    if law.e_inf == 0 and len(law.e) == 1 and law.visc == 0:   # paper eq. 2.5: L = coth(1/De) - De
        y = r.D / (vr * law.tau[0])   # 1/De; coth y - 1/y by its series when small
        L = y / 3 - y**3 / 45 + 2 * y**5 / 945 - y**7 / 4725 if y < 1e-2 else 1 / math.tanh(y) - 1 / y
        assert r.L == pytest.approx(L, rel=1e-10, abs=1e-14)


def _J_by_ode(law, t):
    e, tau, n = np.array(law.e, float), np.array(law.tau, float), len(law.e)
    eg = law.e_inf + e.sum()
    if law.visc > 0:      # the dashpot blocks a jump: u(0) = 0, S(0) = 0
        def rhs(_, y):
            du = (1 - law.e_inf * y[0] - y[1:].sum()) / law.visc
            return np.concatenate([[du], -y[1:] / tau + e * du])
        y0 = np.zeros(n + 1)
    else:                 # glassy jump, then d/dt of (e_inf u + sum S = 1)
        def rhs(_, y):
            du = np.sum(y[1:] / tau) / eg
            return np.concatenate([[du], -y[1:] / tau + e * du])
        y0 = np.concatenate([[1 / eg], e / eg])
    return solve_ivp(rhs, (0, t[-1]), y0, method="Radau", t_eval=t, rtol=1e-11,
                     atol=1e-14).y[0]


@pytest.mark.parametrize("law", [
    ScaledProny(5.0, (4.0, 8.0, 20.0, 60.0), (1e-2, 1e-3, 1e-4, 1e-5), 0.0),
    ScaledProny(1.0, (), (), 1e-3),                                  # Kelvin-Voigt
    ScaledProny(0.3, (0.5, 1.0, 3.0), (1e-1, 1e-3, 1e-5), 2e-4),     # solid + dashpot
    ScaledProny(0.0, (1.0, 2.0), (1e-1, 1e-3), 1e-4),                # fluid + dashpot
    ScaledProny(0.0, (2.0,), (1e-2,), 0.0),                          # Maxwell: linear creep
])
def test_creep_compliance_against_ode(law):
    t = np.logspace(-8, 1, 40)
    Jo = _J_by_ode(law, t)
    assert np.max(np.abs(ref.creep_compliance(law, t) / Jo - 1)) < 1e-9
    if law.e_inf > 0:
        assert ref.creep_compliance(law, 1e3) == pytest.approx(1 / law.e_inf, rel=1e-12)


def test_pure_parallel_dashpot_creeps_linearly():
    """A layer that is only the parallel dashpot (valid input: Prony accepts it) creeps
    as u = t/visc under a unit step of P."""
    law = ScaledProny(0.0, (), (), 2e-3)
    t = np.array([0.0, 1e-3, 1.0])
    assert ref.creep_compliance(law, t) == pytest.approx(t / 2e-3, rel=1e-14, abs=0)


def test_rest_creep_half_width_with_a_dashpot_starts_at_zero():
    """With a parallel dashpot J(0) = 0: the half-width at t = 0 is 0, not nan."""
    law = ScaledProny(0.3, (0.5, 1.0, 3.0), (1e-1, 1e-3, 1e-5), 2e-4)
    a = ref.rest_creep_half_width(law, W, np.array([0.0, 1e-3]))
    assert np.all(np.isfinite(a)) and a[0] == 0.0 and a[1] > 0


def _rest_creep_by_time_stepping(law, Wl, t_out, nx=4000):
    """Rigid roll pressed into the pointwise layer by a load Wl held from t = 0: per step
    the approach g is found from the load, each point in contact has u = g - x^2/2 (the
    contact only grows), branches updated exactly for u linear over the step."""
    e, tau = np.array(law.e, float), np.array(law.tau, float)
    a_max = 1.3 * float(ref.rest_creep_half_width(law, Wl, t_out[-1]))
    dx = a_max / nx
    x = (np.arange(nx) + 0.5) * dx
    u, S, out = np.zeros(nx), np.zeros((e.size, nx)), []
    ts = np.unique(np.concatenate([[0.0], np.logspace(np.log10(t_out[0]) - 3,
                                                      np.log10(t_out[-1]), 600), t_out]))
    for t0, t1 in zip(ts[:-1], ts[1:]):
        dt = t1 - t0
        E = np.exp(-dt / tau)[:, None]
        G = (e * tau * -np.expm1(-dt / tau) / dt)[:, None]

        def state(g):
            un = np.maximum(g - x**2 / 2, u)
            return un, S * E + G * (un - u)

        def load(g):
            un, Sn = state(g)
            return 2 * dx * np.sum(law.e_inf * un + Sn.sum(axis=0)) - Wl

        g = brentq(load, 0.0, a_max**2, xtol=1e-16, rtol=1e-14)
        u, S = state(g)
        if np.any(t1 == t_out):
            out.append(math.sqrt(2 * g))
    return np.array(out)


@pytest.mark.parametrize("law", [
    ScaledProny(5.0, (4.0, 8.0, 20.0, 60.0), (1e-2, 1e-3, 1e-4, 1e-5), 0.0),
    ScaledProny(0.0, (4.0,), (1e-2,), 0.0),
])
def test_rest_creep_half_width_against_time_stepping(law):
    t = np.array([1e-5, 1e-4, 1e-3, 1e-2, 1e-1])
    a = _rest_creep_by_time_stepping(law, 1e-4, t)
    # measured 5e-5 (rubber), 1e-7 (Maxwell): the grid's edge error
    assert np.max(np.abs(a / ref.rest_creep_half_width(law, 1e-4, t) - 1)) < 3e-4


# --- the parallel dashpot with elastic bodies: a weak dashpot -------------------------
# With elastic bodies the dashpot makes the equation of Carleman type; its bounded
# solution's inlet exponent tends to 0 as kappa = V visc/R -> 0 (towards the rigid
# roll's jump P(b) = kappa b), which the polynomial panels cannot represent. Found in
# review (n = 12, before the fix): a pure dashpot at K = 300, 3000 gave L = 1.19, 8.3
# (steady.normal: 0.9933, 0.9993) and min P = -13 %, -6 % of max P; Kelvin-Voigt
# e_inf = 1e-3, kappa = 1e-3, W = 1e-6 gave min P = -14 % of max P and mu_R 25 % above
# the rigid closed form, which a layer this compliant must approach (e_inf = 1e-3:
# bodies' effect ~ 1e-3). Fixed by the inlet edge function of steady.layer_normal.

def test_pure_dashpot_with_elastic_bodies_matches_the_maxwell_solver_at_large_K():
    K = 300.0
    a = solve_normal(K, 0.0, W=1e-3)
    b = solve_layer_normal(ScaledProny(0.0, (), (), 1.0 / K), 1.0, W=1e-3, n=12)
    xi = np.linspace(-1, 1, 2001)
    P = b.pressure(xi)
    assert P.min() > -1e-8 * P.max()
    assert b.L == pytest.approx(a.L, rel=1e-5)
    assert b.D == pytest.approx(a.D, rel=1e-5)


@pytest.mark.xfail(strict=True, reason="x_trailing only: the rigid trailing edge a = 9.7e-4 "
                   "is 2 % of the contact width 2D = 0.045; the bodies move it by 4.6 % of a "
                   "(2e-3 of D), the same in the independent stiff-fast-branch solution (to "
                   "1.5e-7): the rel=1e-2 expectation on a, not the solver; P >= 0, "
                   "x_leading (4.9e-4) and mu_R (1.5e-3) pass")
def test_compliant_kelvin_voigt_layer_approaches_the_rigid_closed_form():
    law, vr, Wl = ScaledProny(1e-3, (), (), 1e-5), 1e2, 1e-6
    s = solve_layer_normal(law, vr, Wl)
    r = ref.rigid_winkler(law, vr, W=Wl)
    P = s.pressure(np.linspace(-1, 1, 2001))
    assert P.min() > -1e-8 * P.max()
    assert s.x_leading == pytest.approx(r.b, rel=1e-2)
    assert s.x_trailing == pytest.approx(-r.a, rel=1e-2)
    assert s.mu_R == pytest.approx(r.mu_R, rel=1e-2)


# --- shear with a parallel dashpot (J(0) = 0): odd-even oscillation of q in stick --------
# With J(0) = 0 the stick condition collocated at the cell midpoints has no dq/dx term,
# so piecewise-linear q has an odd-even null mode; q(1) = 0 at the inlet (P = 0 there)
# cannot meet the stick value kappa delta (the law's inlet jump), and the mismatch rings
# through the stick zone. Measured (rigid, V/R = 1/s, delta = 1e-3, n = 400): a pure
# dashpot (kappa = 1e-4) gives q = 0, 2e-7, 0, 2e-7, ... (exact: kappa delta = 1e-7
# everywhere in stick; T, the integral, is right); Kelvin-Voigt (e_inf = 1, visc 1e-4)
# alternates by +-1.6e-7 over the last nodes before the inlet. The Maxwell path with
# C1 = 0, K1 > 0 gives the same checkerboard (same discretisation).

@pytest.fixture(scope="module")
def rigid_rubber_pressure():
    rubber = ScaledProny(5.0, (4.0, 8.0, 20.0, 60.0), (1e-2, 1e-3, 1e-4, 1e-5), 0.0)
    return solve_layer_normal(rubber, 1.0, W=1e-4, elastic=False)


@pytest.mark.xfail(strict=True, reason="shear: odd-even oscillation of q in stick for a "
                   "shear law with J(0) = 0 (parallel dashpot)")
def test_pure_dashpot_shear_stick_is_uniform(rigid_rubber_pressure):
    from steady.shear import solve_shear
    law, dl = ScaledProny(0.0, (), (), 1e-4), 1e-3
    s = solve_shear(rigid_rubber_pressure, law=law, V_over_R_per_s=1.0, mu=1.0, delta=dl,
                    elastic=False, n=400)
    mid = np.abs(s.xi) < 0.9                     # well inside the stick zone
    assert np.max(np.abs(s.q[mid] / (1.0 * law.visc * dl) - 1)) < 1e-2


@pytest.mark.xfail(strict=True, reason="shear: odd-even oscillation of q in stick for a "
                   "shear law with J(0) = 0 (parallel dashpot)")
def test_kelvin_voigt_shear_has_no_odd_even_oscillation(rigid_rubber_pressure):
    from steady.shear import solve_shear
    s = solve_shear(rigid_rubber_pressure, law=ScaledProny(1.0, (), (), 1e-4),
                    V_over_R_per_s=1.0, mu=1.0, delta=1e-3, elastic=False, n=400)
    dq = np.diff(s.q[s.xi > 0.5])
    assert np.sum(np.diff(np.sign(dq)) != 0) <= 2     # q smooth up to the inlet slip zone
