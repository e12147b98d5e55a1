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


def test_bad_input():
    with pytest.raises(ValueError, match="viscosity_Pa_s"):
        solve_layer_normal(ScaledProny(5.0, (), (), 1e-3), 1.0, W=1e-4)
    with pytest.raises(ValueError, match="V_over_R_per_s"):
        solve_layer_normal(SLS, -1.0, W=1e-4)
    with pytest.raises(ValueError, match="ScaledProny"):
        solve_layer_normal("rubber", 1.0, W=1e-4)
