"""Closed forms for a rigid cylinder on a Winkler layer of the general law
(steady.reference.rigid_winkler, creep_compliance; derivation in docs/layers.md).

Checked against: the paper's eq. 2.5 (Maxwell), the Winkler parabola (elastic layer),
a numerical integration of each branch's moving-frame ODE (independent of the
exponential solution), the energy identity M = contact + wake dissipation (computed
from the branch stresses, independently of M), the limits of very fast (dashpot) and
very slow (spring) branches, and the creep compliance's convolution identity.
"""

import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from steady import reference as ref
from steady.params import ScaledProny

# the shared representative rubber in scaled units (moduli over s = h pi E*/(2R),
# here an arbitrary s = 1e6 Pa): e_inf = 5, e_i = 4, 8, 20, 60
RUBBER = ScaledProny(5.0, (4.0, 8.0, 20.0, 60.0), (1e-2, 1e-3, 1e-4, 1e-5), 0.0)
SLS = ScaledProny(5.0, (20.0,), (1e-3,), 0.0)
KV = ScaledProny(5.0, (), (), 2e-3)
SLS_KV = ScaledProny(5.0, (20.0,), (1e-3,), 1e-3)
LAWS = dict(rubber=RUBBER, sls=SLS, kv=KV, sls_kv=SLS_KV)


def maxwell(K, C):
    """The paper's Maxwell layer at V/R = 1/s: e_1 = 1/C, l_1 = tau_1 = C/K."""
    return ScaledProny(0.0, (1.0 / C,), (C / K,), 0.0)


@pytest.mark.parametrize("K, C, D", [(1.0, 0.1, 0.1), (10.0, 0.1, 0.05), (0.3, 1.0, 0.2),
                                     (1.0, 1e-3, 0.3), (100.0, 1.0, 1e-3)])
def test_maxwell_reduces_to_eq_2_5(K, C, D):
    r = ref.rigid_winkler(maxwell(K, C), 1.0, D=D)
    assert r.D == pytest.approx(D, rel=1e-14)
    assert r.L == pytest.approx(ref.rigid_shift(K, C, D), rel=1e-12, abs=1e-14)
    assert r.W == pytest.approx(ref.rigid_load(K, C, D), rel=1e-12)
    xi = np.linspace(-1, 1, 41)
    P = r.pressure(D * (r.L + xi))
    P25 = ref.rigid_pressure(xi, K, C, D)
    assert np.max(np.abs(P - P25)) < 1e-12 * np.max(P25)
    # Maxwell energy identity M = K int P^2 dxi D (MODEL 5.7); the fluid's wake is still
    M_e = K * D * quad(lambda s: ref.rigid_pressure(s, K, C, D) ** 2, -1, 1, limit=200,
                       epsabs=0, epsrel=1e-12)[0]
    assert r.M == pytest.approx(M_e, rel=1e-9)
    dis = r.dissipation()
    assert dis["wake"] == pytest.approx(0.0, abs=1e-14 * r.M)


@pytest.mark.parametrize("W", [1e-5, 1e-3])
def test_elastic_layer_is_winkler(W):
    law = ScaledProny(7.0, (), (), 0.0)
    r = ref.rigid_winkler(law, 3.0, W=W)
    a = ref.winkler_half_width(1.0 / 7.0, W)
    assert r.a == pytest.approx(a, rel=1e-12) and r.b == pytest.approx(a, rel=1e-12)
    assert abs(r.M) < 1e-13 * W * a
    assert r.delta_max == pytest.approx(a**2 / 2, rel=1e-12)


def _ode_pressure(law, vr, b, x):
    """P(x) in contact from integrating the branch ODEs dS_i/dx = S_i/l_i - e_i x
    (moving frame, rigid profile u' = -x) from S_i(b) = 0 with an implicit solver."""
    e = np.array(law.e)
    l = vr * np.array(law.tau)
    sol = solve_ivp(lambda xx, S: S / l - e * xx, (b, x[-1]), np.zeros(e.size),
                    method="Radau", t_eval=x, rtol=1e-11, atol=1e-16)
    S = sol.y.sum(axis=0)
    return law.e_inf * 0.5 * (b**2 - x**2) + S + vr * law.visc * x


@pytest.mark.parametrize("name", ["rubber", "sls", "sls_kv"])
@pytest.mark.parametrize("vr", [3.0, 300.0])
def test_branch_solution_matches_ode_integration(name, vr):
    law = LAWS[name]
    r = ref.rigid_winkler(law, vr, W=1e-4)
    x = np.linspace(r.b, -r.a, 301)
    P_ode = _ode_pressure(law, vr, r.b, x)
    scale = np.max(r.pressure(x))
    assert np.max(np.abs(P_ode - r.pressure(x))) < 1e-7 * scale
    assert abs(P_ode[-1]) < 1e-7 * scale              # P(-a) = 0: the trailing edge
    assert np.min(r.pressure(x)) > -1e-12 * scale     # no tension in the contact


@pytest.mark.parametrize("name", list(LAWS))
@pytest.mark.parametrize("vr", [0.3, 30.0, 3e3, 3e5])
def test_load_moment_and_energy_identity(name, vr):
    law = LAWS[name]
    r = ref.rigid_winkler(law, vr, W=1e-4)
    # load and moment by independent quadrature of the pressure
    pts = [r.b - k * r.l.min() for k in range(1, 6) if r.b - k * r.l.min() > -r.a] if r.l.size else None
    Wq = quad(lambda x: r.pressure(np.array(x)), -r.a, r.b, points=pts, limit=400,
              epsabs=0, epsrel=1e-11)[0]
    # x p changes sign in the contact: its integral to 1e-11 relative is beyond round-off
    # where M is small (a warning); 1e-9 of M absolute is ample for the 1e-7 check
    Mq = quad(lambda x: x * r.pressure(np.array(x)), -r.a, r.b, points=pts, limit=400,
              epsabs=1e-9 * abs(r.M), epsrel=1e-11)[0]
    assert Wq == pytest.approx(1e-4, rel=1e-8)
    assert Mq == pytest.approx(r.M, rel=1e-7)
    # M V/R = dissipation in the contact + in the wake (docs/layers.md section 5)
    d = r.dissipation()
    assert d["total"] == pytest.approx(r.M, rel=1e-9)
    if law.e_inf > 0 and (law.e or law.visc):
        assert d["wake"] > 0


def test_kelvin_voigt_inlet_jump_and_trailing_zero():
    vr = 30.0
    r = ref.rigid_winkler(KV, vr, W=1e-4)
    kappa = vr * KV.visc
    assert r.pressure(np.array(r.b)) == pytest.approx(kappa * r.b, rel=1e-13)
    assert r.pressure(np.array(r.b + 1e-9)) == 0.0
    assert abs(r.pressure(np.array(-r.a))) < 1e-13 * kappa * r.b
    # exact KV: e(b^2 - a^2)/2 - kappa a = 0 at the trailing edge
    assert KV.e_inf * (r.b**2 - r.a**2) / 2 == pytest.approx(kappa * r.a, rel=1e-12)


def test_fast_and_slow_branch_limits():
    W = 1e-4
    # a branch much faster than the passage (l << D) acts as a dashpot e l
    vr, e1, tau1 = 1.0, 1e3, 1e-7
    fast = ref.rigid_winkler(ScaledProny(5.0, (e1,), (tau1,), 0.0), vr, W=W)
    kv = ref.rigid_winkler(ScaledProny(5.0, (), (), e1 * tau1), vr, W=W)
    assert fast.l[0] / fast.D < 1e-3
    assert fast.mu_R == pytest.approx(kv.mu_R, rel=5 * fast.l[0] / fast.D)
    assert fast.D == pytest.approx(kv.D, rel=5 * fast.l[0] / fast.D)
    # a branch much slower (l >> D) is a spring in parallel: the Winkler contact of e_inf + e_1
    slow = ref.rigid_winkler(ScaledProny(5.0, (20.0,), (1e6,), 0.0), vr, W=W)
    assert slow.D == pytest.approx(ref.winkler_half_width(1 / 25.0, W), rel=1e-5)
    assert slow.mu_R < 1e-5 * slow.D


def test_mu_R_is_a_bell_in_speed_for_a_solid():
    vr = np.logspace(-2, 7, 37)
    mu = np.array([ref.rigid_winkler(SLS, v, W=1e-4).mu_R for v in vr])
    k = int(np.argmax(mu))
    assert 0 < k < vr.size - 1
    assert np.all(np.diff(mu[: k + 1]) > 0) and np.all(np.diff(mu[k:]) < 0)
    # Maxwell (a fluid) instead falls monotonically with speed (paper Fig. 4)
    mx = np.array([ref.rigid_winkler(ScaledProny(0.0, (20.0,), (1e-3,), 0.0), v, W=1e-4).mu_R
                   for v in vr])
    assert np.all(np.diff(mx) < 0)


@pytest.mark.parametrize("law", [RUBBER, SLS, SLS_KV, ScaledProny(0.0, (4.0, 2.0), (1e-2, 1e-3), 0.0)])
def test_creep_compliance_inverts_the_relaxation_modulus(law):
    """int_0^t E(t-s) dJ(s) = 1 for t > 0 (the definition of J), E(t) = e_inf +
    sum e_i exp(-t/tau_i) (+ visc delta: the parallel dashpot term visc J'(t))."""
    e, tau = np.array(law.e), np.array(law.tau)
    E = lambda t: law.e_inf + np.sum(e * np.exp(-t / tau))
    J = lambda t: float(ref.creep_compliance(law, np.array(t)))
    h = 1e-7
    for t in (3e-5, 1e-3, 3e-2):
        dJ = lambda s: (J(s + h) - J(max(s - h, 0))) / (s + h - max(s - h, 0))
        conv = E(t) * J(0.0) + quad(lambda s: E(t - s) * dJ(s), 0, t, limit=400,
                                    points=list(tau[tau < t]), epsrel=1e-9)[0]
        conv += law.visc * dJ(t)
        assert conv == pytest.approx(1.0, rel=2e-5)
    J0 = 0.0 if law.visc else 1.0 / (law.e_inf + e.sum())
    assert J(0.0) == pytest.approx(J0, abs=1e-12)


def test_rest_creep_saturates_at_the_equilibrium_compliance():
    W = 1e-4
    a = ref.rest_creep_half_width(RUBBER, W, np.array([0.0, 1e-4, 1e-2, 0.1, 1e3]))
    assert a[0] == pytest.approx(ref.winkler_half_width(1 / 97.0, W), rel=1e-12)
    assert a[-1] == pytest.approx(ref.winkler_half_width(1 / 5.0, W), rel=1e-12)
    assert np.all(np.diff(a) > 0)   # creeps, monotonically, until saturated
    # the Maxwell fluid instead creeps without bound: a^3 grows linearly in t
    mx = ScaledProny(0.0, (4.0,), (1e-2,), 0.0)
    a1, a2 = ref.rest_creep_half_width(mx, W, np.array([1e2, 1e3]))
    assert (a2 / a1) ** 3 == pytest.approx(10.0, rel=1e-3)


def test_bad_input_names_the_parameter():
    with pytest.raises(ValueError, match="V_over_R_per_s"):
        ref.rigid_winkler(SLS, 0.0, W=1e-4)
    with pytest.raises(ValueError, match="exactly one"):
        ref.rigid_winkler(SLS, 1.0, W=1e-4, D=0.1)
    with pytest.raises(ValueError, match="W = -1"):
        ref.rigid_winkler(SLS, 1.0, W=-1.0)
