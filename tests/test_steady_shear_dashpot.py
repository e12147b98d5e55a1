"""steady.shear with a shear law whose creep compliance starts at J(0) = 0 (a parallel
dashpot in shear, or the Maxwell groups with C1 = 0 < K1): stick collocated at the
nodes, end cells graded (docs/layers.md section 4b). Against the rigid stick closed
form, the operators' exact values for linear q, and refinement in n."""

import math

import numpy as np
import pytest

from steady.layer_normal import solve_layer_normal
from steady.params import ScaledProny
from steady.shear import _cauchy_at_nodes, _exp_volterra_nodes, shear_nodes, solve_shear

RUBBER = ScaledProny(5.0, (4.0, 8.0, 20.0, 60.0), (1e-2, 1e-3, 1e-4, 1e-5), 0.0)


@pytest.fixture(scope="module")
def rigid_pressure():
    return solve_layer_normal(RUBBER, 1.0, W=1e-4, elastic=False)


def _odd_even(q):
    """Sign changes of the increments of q (0 for a monotone q)."""
    return int(np.sum(np.diff(np.sign(np.diff(q))) != 0))


def test_node_operators_are_exact_for_linear_q():
    """CPV int q/(x - t) dt = q(x) ln|(x+1)/(x-1)| - 2 b and int_x^1 exp(-c (s - x)) q ds
    in closed form, for q = a + b t, at the nodes of the graded (nonuniform) mesh."""
    xn = shear_nodes(40)
    a, b, c = 0.3, -1.7, 25.0
    q = a + b * xn
    x = xn[1:-1]
    H = _cauchy_at_nodes(xn)[1:-1] @ q
    exact = (a + b * x) * np.log((x + 1) / (1 - x)) - 2 * b
    assert np.max(np.abs(H - exact)) < 1e-12
    E = _exp_volterra_nodes(xn, c) @ q
    s = 1 - xn                      # int_0^s exp(-c y) (a + b (x + y)) dy
    ex = (a + b * xn) * (-np.expm1(-c * s)) / c + b * (1 - (1 + c * s) * np.exp(-c * s)) / c**2
    assert np.max(np.abs(E - ex)) < 1e-14


def test_rigid_kelvin_voigt_stick_is_the_closed_form(rigid_pressure):
    """Rigid bodies, beta = 0: in stick w = delta d (d = D (1 - xi) behind the inlet), so
    the law gives q = e_inf delta d + kappa delta, with the jump kappa delta at the inlet
    (cut to mu P in a slip zone of width ~1e-6 here). Measured: 1.3e-6 relative over
    |xi| < 0.5 at n = 100 and 400 (midpoint stick before: 4.2e-5, 2.1e-5, odd-even near
    the inlet)."""
    law, dl = ScaledProny(1.0, (), (), 1e-4), 1e-3
    for n in (100, 400):
        s = solve_shear(rigid_pressure, law=law, V_over_R_per_s=1.0, mu=1.0, delta=dl,
                        elastic=False, n=n)
        ex = law.e_inf * dl * rigid_pressure.D * (1 - s.xi) + law.visc * dl
        bulk = np.abs(s.xi) < 0.5
        assert np.max(np.abs(s.q[bulk] / ex[bulk] - 1)) < 5e-6
        assert _odd_even(s.q[s.xi > -0.9]) == 0
        assert s.zones[-1][2] == "slip" and 1 - s.zones[-1][0] < 1e-5   # the inlet slip zone


def test_pure_dashpot_with_elastic_bodies_is_smooth_and_converges(rigid_pressure):
    """Pure shear dashpot, elastic bodies: no odd-even mode (before: 411 sign changes at
    n = 400), T converging at second order (measured differences 1.8e-5, 5.5e-6, 1.6e-6
    for n = 200/400, 400/800, 800/1600), and the Maxwell groups C1 = 0, K1 = 1/kappa
    give the same solution."""
    law = ScaledProny(0.0, (), (), 1e-4)
    sols = [solve_shear(rigid_pressure, law=law, V_over_R_per_s=1.0, mu=1.0, delta=1e-3, n=n)
            for n in (200, 400, 800)]
    for s in sols:
        assert _odd_even(s.q[np.abs(s.xi) < 0.999]) == 0
    d1, d2 = sols[0].T - sols[1].T, sols[1].T - sols[2].T
    assert abs(d2) < 1e-5 * sols[2].T and abs(d1) > 2.5 * abs(d2)
    mx = solve_shear(rigid_pressure, C1=0.0, K1=1.0 / 1e-4, mu=1.0, delta=1e-3, n=400)
    assert np.max(np.abs(mx.q - sols[1].q)) < 1e-12 * np.max(sols[1].q)
    assert mx.T == pytest.approx(sols[1].T, rel=1e-12)
