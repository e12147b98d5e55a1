"""steady.layer_normal (the general law, elastic bodies) against the Maxwell solver,
the closed forms, the energy identity with the wake, and its own refinement."""

import math

import numpy as np
import pytest

from steady import reference as ref
from steady.layer_normal import solve_layer_normal
from steady.normal import solve_normal
from steady.params import ScaledProny

RUBBER = ScaledProny(5.0, (4.0, 8.0, 20.0, 60.0), (1e-2, 1e-3, 1e-4, 1e-5), 0.0)
SLS = ScaledProny(5.0, (20.0,), (1e-3,), 0.0)


@pytest.mark.parametrize("K, C, W, elastic", [(1.0, 0.1, 1e-3, True), (10.0, 0.3, 1e-2, True),
                                              (0.1, 0.05, 1e-4, True), (1.0, 0.1, 1e-3, False)])
def test_one_branch_reproduces_the_maxwell_solver(K, C, W, elastic):
    law = ScaledProny(0.0, (1.0 / C,), (C / K,), 0.0)   # V/R = 1/s: l = C/K
    a = solve_normal(K, C, W=W, elastic=elastic)
    b = solve_layer_normal(law, 1.0, W=W, elastic=elastic)
    for key in ("D", "L", "mu_R", "delta_max"):
        assert getattr(b, key) == pytest.approx(getattr(a, key), rel=1e-11, abs=1e-14), key
    assert np.max(np.abs(a.P - b.P)) < 1e-11 * np.max(a.P)
    # the fluid's wake carries no stress: all the dissipation is in the contact
    assert b.dissipation["wake"] == pytest.approx(0.0, abs=1e-12 * b.M)
    assert b.dissipation["total"] == pytest.approx(b.M, rel=1e-7)


def test_no_branch_is_the_elastic_layer():
    law = ScaledProny(8.0, (), (), 0.0)
    a = solve_normal(0.0, 1 / 8.0, W=1e-3)
    b = solve_layer_normal(law, 2.0, W=1e-3)
    assert b.D == pytest.approx(a.D, rel=1e-11)
    assert abs(b.L) < 1e-12 and abs(b.mu_R) < 1e-12


@pytest.mark.parametrize("law", [RUBBER, SLS, ScaledProny(5.0, (), (), 0.0)],
                         ids=["rubber", "sls", "elastic"])
@pytest.mark.parametrize("vr", [1.0, 100.0, 1e4])
def test_rigid_mode_reaches_the_closed_forms(law, vr):
    r = ref.rigid_winkler(law, vr, W=1e-4)
    s = solve_layer_normal(law, vr, W=1e-4, elastic=False)
    # measured at n = 8: edges to 1e-11 .. 4e-14, mu_R to 1e-10 (rubber, V/R = 1/s)
    assert s.D == pytest.approx(r.D, rel=1e-9)
    assert s.x_leading == pytest.approx(r.b, rel=1e-9, abs=1e-12)
    assert s.x_trailing == pytest.approx(-r.a, rel=1e-9, abs=1e-12)
    assert s.mu_R == pytest.approx(r.mu_R, rel=1e-8, abs=1e-14)
    assert s.delta_max == pytest.approx(r.delta_max, rel=1e-9)
    # pointwise the branch layers exp(-(1 - xi) D/l_i) inside the graded panels cost more:
    # measured 5e-7 of max P at n = 8 (rubber, V/R = 1/s), the integrals above 1e-10
    xi = np.linspace(-1, 1, 201)
    assert np.max(np.abs(s.pressure(xi) - r.pressure(s.D * (s.L + xi)))) < 2e-6 * np.max(s.P)


def test_rigid_kelvin_voigt_with_the_inlet_jump():
    law = ScaledProny(5.0, (20.0,), (1e-3,), 1e-3)
    r = ref.rigid_winkler(law, 30.0, W=1e-4)
    s = solve_layer_normal(law, 30.0, W=1e-4, elastic=False)
    assert s.D == pytest.approx(r.D, rel=1e-9)
    assert s.L == pytest.approx(r.L, rel=1e-9)
    assert s.mu_R == pytest.approx(r.mu_R, rel=1e-8)
    assert float(s.pressure(1.0)) == pytest.approx(r.kappa * r.b, rel=1e-8)


@pytest.mark.parametrize("vr", [1.0, 100.0, 1e4])
def test_energy_identity_includes_the_wake(vr):
    """M V/R (scaled: M) = dissipation in the branches over the contact and in the wake
    behind it, where the solid keeps relaxing (docs/layers.md section 5)."""
    s = solve_layer_normal(RUBBER, vr, W=1e-4)
    d = s.dissipation
    assert d["wake"] > 0.04 * s.M                 # a solid: the wake matters (5-23% here)
    assert d["total"] == pytest.approx(s.M, rel=1e-7)   # measured 7e-9 .. 1e-10 at n = 8
    # leaving out the wake fails the balance
    assert abs(d["contact"] / s.M - 1) > 0.04


def test_exponential_convergence_in_n():
    ref_sol = solve_layer_normal(RUBBER, 100.0, W=1e-4, n=14)
    err = [abs(solve_layer_normal(RUBBER, 100.0, W=1e-4, n=n).mu_R / ref_sol.mu_R - 1)
           for n in (4, 6, 8, 10)]
    # measured: 7.1e-6, 3.7e-8, 9.2e-10, 2.1e-11: a factor 40-200 per two nodes
    assert all(err[k + 1] < err[k] / 20 for k in range(3))
    assert err[3] < 1e-10


def test_slow_branch_is_a_spring_fast_branch_a_dashpot_limit():
    W = 1e-3
    slow = solve_layer_normal(ScaledProny(5.0, (20.0,), (1e6,), 0.0), 1.0, W=W)
    el = solve_normal(0.0, 1 / 25.0, W=W)
    assert slow.D == pytest.approx(el.D, rel=1e-5)
    fast = solve_layer_normal(ScaledProny(5.0, (20.0,), (1e-9,), 0.0), 1.0, W=W)
    el5 = solve_normal(0.0, 1 / 5.0, W=W)
    assert fast.D == pytest.approx(el5.D, rel=1e-5)
    assert 0 < fast.mu_R < 1e-5


@pytest.mark.parametrize("K", [3.0, 30.0, 300.0, 3000.0])
def test_pure_parallel_dashpot_is_the_maxwell_layer_without_spring(K):
    """P = visc du/dt alone is the Maxwell layer with C = 0 and K = 1/visc at V/R = 1
    (steady.normal: graded mesh for K = 3, Carleman's closed form for K >= 30). The
    inlet near-jump (1 - xi)^a, a = 1e-3 at K = 3000, is the solver's edge function:
    measured 3e-10 (K = 3: steady.normal's mesh error), 1e-14 (K >= 30); before it,
    K = 300 gave L = 1.19 (0.9933) and P < 0."""
    a = solve_normal(K, 0.0, W=1e-3)
    b = solve_layer_normal(ScaledProny(0.0, (), (), 1.0 / K), 1.0, W=1e-3, n=12)
    for key in ("D", "L", "mu_R"):
        assert getattr(b, key) == pytest.approx(getattr(a, key), rel=1e-8, abs=1e-10), key
    # pointwise against Carleman's closed form (for every K; steady.normal's K <= 20 mesh
    # differs by its own 1e-6): measured 2e-14 .. 3e-14 of max P (n = 12)
    from steady.normal import _no_spring

    c = _no_spring(K, 1e-3, None, 8)
    xi = np.linspace(-1, 1, 2001)
    assert np.max(np.abs(b.pressure(xi) - c.pressure(xi))) < 1e-10 * np.max(c.P)


def test_kelvin_voigt_with_branches_and_elastic_bodies():
    law = ScaledProny(5.0, (20.0,), (1e-3,), 1e-3)
    s8 = solve_layer_normal(law, 30.0, W=1e-4, n=8)
    s12 = solve_layer_normal(law, 30.0, W=1e-4, n=12)
    # measured: energy identity 1.6e-10 (n = 8), 2.8e-13 (n = 12); mu_R n = 8 vs 12: 2e-10
    # (before the inlet edge function: 3.4e-7, 2.9e-9; 3e-8)
    assert s8.dissipation["total"] == pytest.approx(s8.M, rel=2e-9)
    assert s12.dissipation["total"] == pytest.approx(s12.M, rel=2e-12)
    assert s8.mu_R == pytest.approx(s12.mu_R, rel=2e-9)
    assert s12.dissipation["wake"] > 0
    # the dashpot raises the friction over the same law without it
    assert s12.mu_R > solve_layer_normal(ScaledProny(5.0, (20.0,), (1e-3,), 0.0), 30.0,
                                         W=1e-4).mu_R


def test_inlet_log_row_is_exact_for_polynomials():
    """r . F = int F(s) ln(1 - s) ds for the panel interpolant (used for theta(1) = 0):
    F = s^3 and 1 - s^2 against the exact integrals (ln(1 - s) moments)."""
    from steady.layer_normal import _log_row_at_inlet
    from steady.normal import _operators

    ops = _operators(8)
    r = _log_row_at_inlet(ops)
    # s^3 = (2 P3 + 3 P1)/5 and int P_m ln(1 - s) = -2/(m (m + 1)): -(2/5)(1/6) - 3/5 = -2/3
    assert r @ ops.xi**3 == pytest.approx(-2 / 3, rel=1e-13)
    # 1 - s^2 = (2/3)(P0 - P2): (2/3)(2 ln 2 - 2 + 1/3)
    assert r @ (1 - ops.xi**2) == pytest.approx((2 / 3) * (2 * math.log(2) - 2 + 1 / 3), rel=1e-13)


@pytest.mark.parametrize("kappa", [1e-5, 1e-3, 3e-2])
def test_weak_dashpot_agrees_with_a_stiff_fast_branch(kappa):
    """Independent route to a weak parallel dashpot with elastic bodies: the dashpot as
    a Maxwell branch e = visc/tau_eps with V tau_eps/R = 1e-9 D (a dashpot for
    distances beyond l = 1e-9 D from the inlet, solved by the branch path, no edge
    function). Kelvin-Voigt e_inf = 1e-3, V/R = 100/s, W = 1e-6. Measured: mu_R,
    x_leading to 1e-9, x_trailing to 1.5e-7 (error ~ tau_eps, 10x at 1e-8 D); before
    the edge function the dashpot path was 7 % off in mu_R at kappa = 1e-5 and gave
    P < 0 at 1e-3."""
    vr, Wl = 1e2, 1e-6
    visc = kappa / vr
    s = solve_layer_normal(ScaledProny(1e-3, (), (), visc), vr, Wl)
    teps = 1e-9 * s.D / vr
    b = solve_layer_normal(ScaledProny(1e-3, (visc / teps,), (teps,), 0.0), vr, Wl)
    assert s.mu_R == pytest.approx(b.mu_R, rel=1e-8)
    assert s.x_leading == pytest.approx(b.x_leading, rel=1e-8)
    assert s.x_trailing == pytest.approx(b.x_trailing, rel=1e-6)
    P = s.pressure(np.linspace(-1, 1, 2001))
    assert P.min() > -1e-12 * P.max()


@pytest.mark.parametrize("kappa", [1e-8, 1e-6, 1e-5, 1e-4])
def test_compliant_kelvin_voigt_with_a_weak_dashpot_is_near_the_rigid_roll(kappa):
    """e_inf = 1e-3 (D/D0 ~ 70): the bodies change mu_R by O(1e-4) from the rigid closed
    form (measured -1.72e-4 at 1e-8 and 1e-6, -1.8e-4, -2.4e-4; before the edge function
    +0.6 % at 1e-6, +7 % at 1e-5, P < 0 at 1e-4), the same at n = 8 and 16 to 1e-12."""
    law = ScaledProny(1e-3, (), (), kappa / 1e2)
    r = ref.rigid_winkler(law, 1e2, W=1e-6)
    s8 = solve_layer_normal(law, 1e2, 1e-6)
    s16 = solve_layer_normal(law, 1e2, 1e-6, n=16)
    assert abs(s8.mu_R / r.mu_R - 1) < 5e-4
    assert s8.mu_R == pytest.approx(s16.mu_R, rel=1e-10)
    assert s8.x_leading == pytest.approx(r.b, rel=2e-4)      # measured 6e-5 .. 2e-5
    assert s8.dissipation["total"] == pytest.approx(s8.M, rel=1e-10)


def test_bad_input():
    with pytest.raises(ValueError, match="V_over_R_per_s"):
        solve_layer_normal(SLS, -1.0, W=1e-4)
    with pytest.raises(ValueError, match="ScaledProny"):
        solve_layer_normal("rubber", 1.0, W=1e-4)
