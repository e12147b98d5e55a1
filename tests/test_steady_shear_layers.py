"""steady.shear with a general shear law (its creep compliance in the stick condition,
docs/layers.md section 4b) against the Maxwell path and a closed form."""

import math

import numpy as np
import pytest

from steady.layer_normal import solve_layer_normal
from steady.params import ScaledProny
from steady.shear import solve_shear

RUBBER_N = ScaledProny(5.0, (4.0, 8.0, 20.0, 60.0), (1e-2, 1e-3, 1e-4, 1e-5), 0.0)
RUBBER_S = ScaledProny(1.7, (1.3, 2.7, 6.7, 20.0), (1e-2, 1e-3, 1e-4, 1e-5), 0.0)


@pytest.fixture(scope="module")
def rubber_pressure():
    return solve_layer_normal(RUBBER_N, 10.0, W=1e-4)


def test_maxwell_law_equals_the_groups(rubber_pressure):
    p = rubber_pressure
    C1, tau = 0.2, 1e-2
    a = solve_shear(p, C1=C1, K1=C1 / (10.0 * tau), mu=0.5, T=0.3 * 0.5 * p.W)
    b = solve_shear(p, law=ScaledProny(0.0, (1 / C1,), (tau,), 0.0), V_over_R_per_s=10.0,
                    mu=0.5, T=0.3 * 0.5 * p.W)
    assert b.delta == pytest.approx(a.delta, rel=1e-13)
    assert np.max(np.abs(a.q - b.q)) < 1e-13 * np.max(np.abs(a.q))
    assert b.kinds == a.kinds


@pytest.mark.parametrize("vr", [1.0, 100.0])
def test_rigid_leading_stick_zone_matches_the_closed_form(vr):
    """Rigid bodies, beta = 0, creepage delta: in the stick zone that starts at the
    leading edge du3/dx = -delta, so u3/R = delta d (d = b - x) and, forward through the
    relaxation form of the law (independent of the creep form the solver uses),
    q = g_inf delta d + sum_i g_i delta l_i (1 - exp(-d/l_i))."""
    p = solve_layer_normal(RUBBER_N, vr, W=1e-4, elastic=False)
    dl = 1e-3
    errs = []
    for n in (400, 800):
        s = solve_shear(p, law=RUBBER_S, V_over_R_per_s=vr, mu=1.0, delta=dl, elastic=False, n=n)
        assert s.kinds == ["slip", "stick"]
        sel = s.xi > s.zones[-1][0] + 0.02
        d = p.D * (1 - s.xi[sel])
        l = vr * np.array(RUBBER_S.tau)
        qc = RUBBER_S.e_inf * dl * d + sum(g * dl * li * -np.expm1(-d / li)
                                           for g, li in zip(RUBBER_S.e, l))
        errs.append(np.max(np.abs(s.q[sel] - qc)) / np.max(np.abs(qc)))
    # measured: 4.6e-5, 2.3e-5 (V/R = 1/s); 4.6e-6, 1.4e-6 (100/s)
    assert errs[1] < 5e-5 and errs[1] < 0.7 * errs[0]


def test_force_control_and_zones(rubber_pressure):
    p = rubber_pressure
    s = solve_shear(p, law=RUBBER_S, V_over_R_per_s=10.0, mu=0.5, T=0.3 * 0.5 * p.W)
    assert s.T_over_muW == pytest.approx(0.3, rel=1e-9)
    assert s.delta > 0 and s.kinds[-1] == "stick"         # stick at the leading edge
    # a stiffer shear law (all moduli x 10) needs less creepage for the same force
    stiff = ScaledProny(17.0, tuple(10 * g for g in RUBBER_S.e), RUBBER_S.tau, 0.0)
    s2 = solve_shear(p, law=stiff, V_over_R_per_s=10.0, mu=0.5, T=0.3 * 0.5 * p.W)
    assert 0 < s2.delta < s.delta


def test_bad_input(rubber_pressure):
    with pytest.raises(ValueError, match="not both"):
        solve_shear(rubber_pressure, law=RUBBER_S, V_over_R_per_s=1.0, C1=0.1, K1=1.0, mu=0.5,
                    T=0.0)
    with pytest.raises(ValueError, match="V_over_R_per_s"):
        solve_shear(rubber_pressure, law=RUBBER_S, mu=0.5, T=0.0)


def _shear_energy(law, vr, n):
    """(T delta, friction power, layer power from the creep form, the same from the
    relaxation form: contact + wake), all in units of M V/R (docs/layers.md 4b).

    rho q integrated (beta = 0; the Cauchy operator is antisymmetric):
    T delta = D int q rho + (-D int q du3/dx dxi). The layer's power is recomputed
    independently: u3 integrated from the leading edge, the branch stresses forward
    through the law's relaxation form (exact exponential update, u3 linear per cell),
    dissipation sum int S_i^2/(g_i l_i) over the contact plus the wake's."""
    from steady.reference import wake_dissipation
    from steady.shear import _exp_volterra_linear, shear_layer_operator

    p = solve_layer_normal(RUBBER_N, vr, W=1e-4)
    s = solve_shear(p, law=law, V_over_R_per_s=vr, mu=0.5, T=0.5 * 0.5 * p.W, n=n)
    xn, xm, h, D = s.xi, s.xi_mid, np.diff(s.xi), p.D
    C1, K1, terms = shear_layer_operator(law, vr, D)
    Gl = np.zeros((h.size, xn.size))
    i = np.arange(h.size)
    Gl[i, i] += -0.5 * K1 - C1 / (D * h)
    Gl[i, i + 1] += -0.5 * K1 + C1 / (D * h)
    for wk, ck in terms:
        Gl += wk * _exp_volterra_linear(xn, xm, ck)
    qm = 0.5 * (s.q[1:] + s.q[:-1])
    dw = Gl @ s.q                                  # du3/dx_hat / R at the midpoints
    layer = -D * np.sum(h * qm * dw)
    fric = D * np.sum(h * qm * s.rho)
    w = np.zeros(xn.size)
    w[:-1] = -D * np.cumsum((h * dw)[::-1])[::-1]
    g, l = np.array(law.e), vr * np.array(law.tau)
    S = np.zeros((g.size, xn.size))
    for j in range(xn.size - 2, -1, -1):
        dl = D * h[j]
        S[:, j] = np.exp(-dl / l) * S[:, j + 1] + g * (w[j] - w[j + 1]) * (l / dl) * -np.expm1(-dl / l)
    contact = sum(D * np.sum(h * 0.5 * (S[k, 1:] ** 2 + S[k, :-1] ** 2)) / (g[k] * l[k])
                  for k in range(g.size))
    wake = wake_dissipation(law, vr, w[0], S[:, 0])
    return s.T * s.delta, fric, layer, contact, wake


@pytest.mark.parametrize("vr", [10.0, 1000.0])
def test_shear_energy_identity_with_the_wake(vr):
    Td, fric, layer, contact, wake = _shear_energy(RUBBER_S, vr, 800)
    assert fric > 0 and layer > 0
    assert fric + layer == pytest.approx(Td, rel=1e-5)          # measured 2.6e-6, 2.2e-6
    # creep form (the solver) against relaxation form (forward): measured 1.8e-5, 8.6e-6
    assert contact + wake == pytest.approx(layer, rel=5e-5)
    assert wake > 0.2 * layer                                   # the wake: 24-27 % here
    # second order: halving the cells divides the mismatch by about 4
    _, _, layer4, contact4, wake4 = _shear_energy(RUBBER_S, vr, 400)
    assert abs((contact4 + wake4) / layer4 - 1) > 3 * abs((contact + wake) / layer - 1)
