"""The general layer law in the transient simulator (issue 9, items 1-3 and 7; issue 12,
item 4): the branch update (`transient.core.layer`) against exact solutions, the scenario
keys, the rigid-body transient against the closed forms of tests/layer_cases.py for
every special kind of law (branches far faster than the step included), the Maxwell
keys against a one-branch series, creep that saturates at the equilibrium compliance,
recovery after unloading, the dent that heals behind the cylinder, and the energy
balance with the branches' dissipation. Module-scoped runs: each shape compiles once."""

from __future__ import annotations

import math
import re

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from steady import reference as ref
from steady.params import ScaledProny
from transient.core.layer import LayerLaw, creep_compliance
from transient.model import build_model
from transient.runner import simulate
from transient.scenario import ScenarioError, parse_scenario

from layer_cases import Law, rigid_pressure, rigid_rolling, rolling_general_text, general_text
from transient_cases import R, rolling_text

jax.config.update("jax_enable_x64", True)


def scaled(law: Law) -> ScaledProny:
    return ScaledProny(e_inf=law.e_inf, e=tuple(law.e), tau=tuple(law.tau), visc=law.visc)


# --- the branch update alone ----------------------------------------------------------

def _creep(rule, law: Law, t_end, n, P=lambda t: 1.0):
    """Strain and branch stresses under the scaled stress P(t) (default: 1 from the
    first step on), from the layer's own step (n steps to t_end)."""
    L = LayerLaw.from_scaled(scaled(law), rule)
    dt = t_end / n
    S = jnp.zeros((L.n_branches, 1))
    eps = jnp.zeros(1)
    out = []
    for k in range(1, n + 1):
        S, eps = L.advance(dt, S, eps, jnp.full(1, P(k * dt)))
        out.append((float(eps[0]), np.asarray(S[:, 0])))
    return out


def test_exponential_update_is_second_order_and_does_not_ring():
    """Standard linear solid, creep compliance J(t) = 1/e_inf - (1/e_inf - 1/(e_inf + e))
    exp(-t/tau_c), tau_c = tau (e_inf + e)/e_inf. Under the stress ramp P = t the strain
    is int_0^t J = t/e_inf - (1/e_inf - 1/(e_inf + e)) tau_c (1 - exp(-t/tau_c)); the
    error at t_end must fall as dt^2 (exponential rule). For tau << dt under a stress
    step the branch stress must relax monotonically (the trapezoidal rule's changes
    sign: it rings)."""
    e_inf, e, tau = 2.0, 6.0, 1.0
    law = Law(e_inf=e_inf, e=(e,), tau=(tau,))
    tc = tau * (e_inf + e) / e_inf
    J = lambda t: 1 / e_inf - (1 / e_inf - 1 / (e_inf + e)) * math.exp(-t / tc)
    ramp = lambda t: t / e_inf - (1 / e_inf - 1 / (e_inf + e)) * tc * (-math.expm1(-t / tc))
    err = {n: abs(_creep("exponential", law, 2.0, n, P=lambda t: t)[-1][0] - ramp(2.0))
           for n in (10, 20, 40)}
    p1, p2 = math.log2(err[10] / err[20]), math.log2(err[20] / err[40])
    assert 1.8 < p1 < 2.2 and 1.8 < p2 < 2.2, (err, p1, p2)
    # the numpy creep compliance used for sizing: the same law, converged
    assert creep_compliance(scaled(law), 2.0) == pytest.approx(J(2.0), rel=1e-5)
    assert creep_compliance(scaled(law), 1e3) == pytest.approx(1 / e_inf, rel=1e-12)
    # Maxwell: J = C + t/(e tau) exactly
    assert creep_compliance(ScaledProny(0.0, (4.0,), (0.5,), 0.0), 3.0) == pytest.approx(
        0.25 + 3.0 / 2.0, rel=1e-12)
    # a branch 1000 times faster than the step: exponential stays monotone, trapezoidal rings
    fast = Law(e_inf=e_inf, e=(e,), tau=(1e-3,))
    S_exp = np.array([s[0] for _, s in _creep("exponential", fast, 1.0, 10)])
    S_trap = np.array([s[0] for _, s in _creep("trapezoidal", fast, 1.0, 10)])
    assert np.all(S_exp >= 0) and np.all(np.diff(S_exp) <= 1e-15), S_exp
    assert np.any(S_trap < 0), S_trap


@pytest.mark.parametrize("x", [1e-6, 0.3, 0.7, 40.0])
def test_branch_dissipation_is_exact_on_a_linear_strain(x):
    """Over one step with the strain linear, the booked dissipation of a branch
    equals (1/(e tau)) int S(t)^2 dt of the exact S(t) (fine quadrature here), and the
    work int S d(eps) = stored change + dissipation (the branch's own balance)."""
    e, tau, dt = 3.0, 1.0 / x, 1.0
    L = LayerLaw.from_scaled(ScaledProny(0.0, (e,), (tau,), 0.0), "exponential")
    S0, eps0, eps1 = 0.4, 0.1, 0.35
    r = (eps1 - eps0) / dt
    a, g = L.weights(dt)
    S1 = a * S0 + e * g * (eps1 - eps0)
    from scipy.integrate import quad

    St = lambda t: S0 * math.exp(-t / tau) + e * r * tau * (-math.expm1(-t / tau))
    assert float(S1[0]) == pytest.approx(St(dt), rel=1e-12)
    D_ex = quad(lambda t: St(t) ** 2, 0, dt, epsabs=0, epsrel=1e-13, limit=200)[0] / (e * tau)
    work = quad(lambda t: St(t) * r, 0, dt, epsabs=0, epsrel=1e-13, limit=200)[0]
    D = float(L.dissipation(dt, jnp.array([[S0]]), jnp.array([eps0]), S1[:, None],
                            jnp.array([eps1]))[0])
    assert D == pytest.approx(D_ex, rel=1e-10, abs=1e-15)
    dU = (float(S1[0]) ** 2 - S0**2) / (2 * e)
    assert work == pytest.approx(dU + D, rel=1e-10)


# --- scenario keys --------------------------------------------------------------------

_BASE = """[cylinder]
radius_m = 0.05
youngs_modulus_Pa = 210e9
poisson_ratio = 0.3
[base]
youngs_modulus_Pa = 210e9
poisson_ratio = 0.3
[friction]
coefficient = 0.3
[motion]
time_s = [0.0, 1.0]
normal_load_N_per_m = [0.0, 1e4]
velocity_m_per_s = [0.1, 0.1]
tangential_force_N_per_m = [0.0, 0.0]
[layer]
thickness_m = 1e-3
"""
_NORMAL = """[layer.normal]
equilibrium_modulus_Pa = 5e6
moduli_Pa = [4e6, 8e6]
relaxation_times_s = [1e-2, 1e-3]
"""
_SHEAR = """[layer.shear]
equilibrium_modulus_Pa = 1.7e6
moduli_Pa = [1.3e6, 2.7e6]
relaxation_times_s = [1e-2, 1e-3]
"""
_WLF = """[layer.shift]
model = "WLF"
reference_temperature_C = 20.0
C1 = 8.86
C2 = 101.6
"""


def _problems(text):
    with pytest.raises(ScenarioError) as exc:
        parse_scenario(text)
    return exc.value.problems


def test_general_layer_keys_load_and_round_trip():
    s = parse_scenario(_BASE.replace("[layer]\n", "[layer]\ntemperature_C = 40.0\n") + _NORMAL + _SHEAR + _WLF)
    lay = s.problem.layer
    assert lay.normal.moduli_Pa == (4e6, 8e6) and lay.shear.equilibrium_modulus_Pa == 1.7e6
    assert lay.shift.model == "WLF" and lay.temperature_C == 40.0
    assert parse_scenario(s.to_toml()).problem.layer == lay
    # one direction as the paper's shorthand, the other as a table; empty lists allowed
    mixed = parse_scenario(_BASE + "normal_modulus_Pa = 1e9\nnormal_viscosity_Pa_s = 1e7\n"
                           "[layer.shear]\nequilibrium_modulus_Pa = 1e8\nmoduli_Pa = []\n"
                           "relaxation_times_s = []\n")
    assert mixed.problem.layer.normal.as_maxwell() == (1e9, 1e7)
    assert mixed.problem.layer.shear.n_branches == 0
    assert parse_scenario(mixed.to_toml()).problem.layer == mixed.problem.layer


@pytest.mark.parametrize("edit, want", [
    (lambda t: t.replace("equilibrium_modulus_Pa = 5e6", "equilibrium_modulus_Pa = -5e6"),
     r"^layer\.normal\.equilibrium_modulus_Pa = -5e\+06 Pa: outside the allowed range \[0, inf\)$"),
    (lambda t: t.replace("moduli_Pa = [4e6, 8e6]", "moduli_Pa = [4e6, -8e6]"),
     r"^layer\.normal\.moduli_Pa\[1\] = -8e\+06 Pa: outside the allowed range \(0, inf\)$"),
    (lambda t: t.replace("relaxation_times_s = [1e-2, 1e-3]\n[layer.shear]",
                         "relaxation_times_s = [1e-2, 0.0]\n[layer.shear]"),
     r"^layer\.normal\.relaxation_times_s\[1\] = 0 s: outside the allowed range \(0, inf\)$"),
    (lambda t: t.replace("relaxation_times_s = [1e-2, 1e-3]\n[layer.shear]",
                         "relaxation_times_s = [1e-2]\n[layer.shear]"),
     r"^layer\.normal\.moduli_Pa has 2 entries and layer\.normal\.relaxation_times_s 1: .*\(equal lengths\)$"),
    (lambda t: t + _WLF,
     r"^layer\.temperature_C: missing; required with \[layer\.shift\] .*degC, > -273\.15\)$"),
    (lambda t: t.replace("[layer]\n", "[layer]\ntemperature_C = 30.0\n"),
     r"^layer\.temperature_C = 30\.0 degC: has no effect without a \[layer\.shift\] table"),
    (lambda t: t + _WLF.replace("C2 = 101.6\n", ""), r"^layer\.shift\.C2: required with model = 'WLF'"),
    (lambda t: t.replace("[layer]\n", "[layer]\ntemperature_C = -150.0\n") + _WLF,
     r"^layer\.temperature_C = -150 degC: outside the WLF range \(T > T_ref - C2 = -81\.6 degC\)$"),
    (lambda t: t.replace("[layer.shear]\n", "[layer.shear]\nmoduli = 1\n"),
     r"^layer\.shear\.moduli: unknown key; allowed in \[layer\.shear\]: equilibrium_modulus_Pa, "),
    (lambda t: t.replace("[layer.shear]\n", "[layer.extra]\nx = 1\n[layer.shear]\n"),
     r"^layer\.extra: unknown key; allowed in \[layer\]"),
])
def test_general_layer_bad_input_names_key_value_unit_range(edit, want):
    probs = _problems(edit(_BASE + _NORMAL + _SHEAR))
    assert any(re.search(want, p) for p in probs), probs


def test_bad_layer_tables_exit_2_from_the_cli(tmp_path, capsys):
    from transient.cli import main

    f = tmp_path / "bad.toml"
    f.write_text(_BASE + _NORMAL.replace("[4e6, 8e6]", "[4e6, -8e6]") + _SHEAR
                 + _WLF.replace('"WLF"', '"wlf"'))
    assert main(["run", str(f), "--out", str(tmp_path / "x.h5")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert any("layer.normal.moduli_Pa[1] = -8e+06 Pa: outside the allowed range (0, inf)" in e for e in err), err
    assert any("layer.shift.model = 'wlf': must be one of 'WLF', 'arrhenius'" in e for e in err), err


def test_wlf_shift_equals_scaling_the_times():
    """build_model with a WLF shift at T gives the layer constants of the unshifted law
    with every relaxation time times a_T (and no other change)."""
    T = 35.0
    shifted = parse_scenario(_BASE.replace("[layer]\n", f"[layer]\ntemperature_C = {T}\n")
                             + _NORMAL + _SHEAR + _WLF)
    aT = 10 ** (-8.86 * (T - 20.0) / (101.6 + T - 20.0))
    by_hand = parse_scenario(_BASE + _NORMAL.replace("[1e-2, 1e-3]", f"[{1e-2 * aT!r}, {1e-3 * aT!r}]")
                             + _SHEAR.replace("[1e-2, 1e-3]", f"[{1e-2 * aT!r}, {1e-3 * aT!r}]"))
    m1, d1 = build_model(shifted)
    m2, d2 = build_model(by_hand)
    assert d1 == d2
    for law1, law2 in ((m1.normal, m2.normal), (m1.shear, m2.shear)):
        np.testing.assert_allclose(np.asarray(law1.tau), np.asarray(law2.tau), rtol=1e-14)
        np.testing.assert_array_equal(np.asarray(law1.e), np.asarray(law2.e))
        assert float(law1.e_inf) == float(law2.e_inf)


# --- rigid bodies rolling on a Winkler layer of each kind: the closed forms -------------

V_OVER_R, W_K = 2.0, 1e-4  # V = 0.1 m/s, R = 0.05 m
KINDS = {
    # the paper's Maxwell element (eq. 2.5) as a one-branch series: K = 2, C = 0.1
    "maxwell": Law(e=(10.0,), tau=(0.1 / (2.0 * V_OVER_R),)),
    "elastic": Law(e_inf=5.0),
    "standard_linear_solid": Law(e_inf=5.0, e=(10.0,), tau=(0.015,)),
    "kelvin_voigt": Law(e_inf=5.0, visc=0.0375),
    # four branches: one ~3000 times faster than the step, one ~3 times, one at the
    # passage time, one far slower than the run
    "four_branches": Law(e_inf=5.0, e=(1e5, 50.0, 10.0, 2.0), tau=(1e-7, 1e-4, 0.015, 1.0)),
}
# (cells per contact, cells per step): the parallel dashpot, and a branch far faster
# than the step (S = e tau d(eps)/dt), carry the mean strain rate of the step to its
# end, an O(dt) lag: Kelvin-Voigt needs the finer step for mu_R within 1%
RESOLUTION = dict(kelvin_voigt=(96, 0.25))
# laws with a pressure jump at the inlet (the parallel dashpot, a branch far faster
# than the step): the leading-edge diagnostic, which locates a zero of the pressure,
# places a jump within a cell
JUMP_INLET = ("kelvin_voigt", "four_branches")


def test_closed_form_reduces_to_the_papers_eq_2_5():
    law = KINDS["maxwell"]
    r = rigid_rolling(law, V_OVER_R, W_K)
    K, C = 2.0, 0.1
    assert ref.rigid_load(K, C, r.D) == pytest.approx(W_K, rel=1e-10)
    L = (r.b - r.a) / (r.b + r.a)
    assert L == pytest.approx(ref.rigid_shift(K, C, r.D), rel=1e-9)
    x = np.linspace(-r.a, r.b, 41)
    np.testing.assert_allclose(rigid_pressure(x, law, V_OVER_R, r.b),
                               ref.rigid_pressure(x / r.D - L, K, C, r.D), rtol=1e-9, atol=1e-15)


@pytest.fixture(scope="module")
def kind_runs():
    out = {}

    def get(name):
        if name not in out:
            law = KINDS[name]
            cf = rigid_rolling(law, V_OVER_R, W_K)
            cells, cps = RESOLUTION.get(name, (48, 0.5))
            scn = parse_scenario(rolling_general_text(
                law, W_K, widths=6, D_guess=cf.D,
                numerics=dict(cells_per_contact=cells, cells_per_step=cps)))
            out[name] = (cf, scn, simulate(scn, elastic=False))
        return out[name]

    return get


# the elastic layer and the standard linear solid run with -m slow (CI time); the
# paper's Maxwell element, Kelvin-Voigt (inlet jump) and four branches (one far faster
# than the step) stay in the default suite
_SLOW_KINDS = ("elastic", "standard_linear_solid")


@pytest.mark.parametrize("name", [pytest.param(k, marks=pytest.mark.slow) if k in _SLOW_KINDS else k
                                  for k in KINDS])
def test_rigid_rolling_matches_the_closed_form(kind_runs, name):
    """Edges within 0.5% of D and mu_R within 1% (issue 9, item 7); a jump at the
    inlet within 0.5% of D plus a cell."""
    cf, scn, res = kind_runs(name)
    s = res.series
    b = np.mean(s["contact_right_m"][-4:]) / R
    a = -np.mean(s["contact_left_m"][-4:]) / R
    mu = np.mean(s["rolling_friction_coefficient"][-4:])
    cell = res.disc.dx_m / R if name in JUMP_INLET else 0.0
    assert abs(b - cf.b) < 5e-3 * cf.D + cell and abs(a - cf.a) < 5e-3 * cf.D, \
        f"{name}: b {b:.6g} vs {cf.b:.6g}, a {a:.6g} vs {cf.a:.6g} (D {cf.D:.4g})"
    if cf.mu_R == 0:  # the elastic layer: symmetric, no rolling friction
        assert abs(mu) < 1e-4 * cf.D, mu
    else:
        assert mu == pytest.approx(cf.mu_R, rel=0.01), f"{name}: mu_R {mu:.6g} vs {cf.mu_R:.6g}"


def test_energy_balance_closes_with_the_branch_dissipation(kind_runs):
    """External work = stored (bodies + branch springs, every cell) + branch dissipation
    (wake included) + the scheme's residual: exactly with its discretisation term for
    four branches (one far faster than the step), and to 5e-4 of the work without it for
    the standard linear solid (measured 4e-5; for the four branches the fast
    branch's O(dt) lag leaves 6e-3 at this resolution, docs/transient.md); and in steady
    rolling the booked dissipation rate is the rolling resistance's power M V/R."""
    for name in ("four_branches", "standard_linear_solid"):
        cf, scn, res = kind_runs(name)
        s = res.series
        ext = s["external_work_J_per_m"][-1]
        gap = s["energy_residual_J_per_m"] - s["energy_discretisation_J_per_m"]
        assert np.max(np.abs(gap)) < 1e-9 * ext, (name, np.max(np.abs(gap)) / ext)
    assert abs(s["energy_residual_J_per_m"][-1]) < 5e-4 * ext, s["energy_residual_J_per_m"][-1] / ext
    t = s["time_s"]
    last = t > t[-1] - 0.3 * (t[-1] - t[0])
    rate = np.polyfit(t[last], s["dashpot_dissipation_normal_J_per_m"][last], 1)[0]
    power = np.mean(s["moment_N"][last]) * 0.1 / R
    assert rate == pytest.approx(power, rel=0.01), (rate, power)


def test_dent_heals_behind_the_cylinder(kind_runs):
    """Standard linear solid: behind the trailing edge (p = 0) the strain relaxes as
    exp(-t/tau_c), tau_c = tau (e_inf + e)/e_inf, i.e. along the track behind a
    cylinder at speed V as exp(-(x_t - x)/(V tau_c)); the paper's Maxwell layer keeps
    its dent (a fluid)."""
    cf, scn, res = kind_runs("standard_linear_solid")
    law = KINDS["standard_linear_solid"]
    tc = law.tau[0] * (law.e_inf + law.e[0]) / law.e_inf
    x = res.x_m / R
    xc = res.series["position_m"][-1] / R
    v3 = res.fields["dashpot_normal_m"][-1] / R  # p = 0 here: the strain itself
    # from half a relaxation length behind the trailing edge to two lengths
    ell = V_OVER_R * tc
    sel = (x < xc - cf.a - 0.5 * ell) & (x > xc - cf.a - 2.0 * ell)
    assert sel.sum() > 20
    slope = np.polyfit(x[sel], np.log(v3[sel]), 1)[0]
    assert slope == pytest.approx(1 / ell, rel=0.01), (slope, 1 / ell)
    # the Maxwell layer's dent stays: flat behind the contact
    cfm, scnm, resm = kind_runs("maxwell")
    xm = resm.x_m / R
    xcm = resm.series["position_m"][-1] / R
    v3m = resm.fields["dashpot_normal_m"][-1] / R
    behind = (xm < xcm - 1.5 * cfm.a) & (xm > xcm - 4 * cfm.a)
    assert np.ptp(v3m[behind]) < 1e-4 * np.max(v3m), np.ptp(v3m[behind])  # sub-cell sampling


# --- the Maxwell keys are one branch through the same code ------------------------------

def test_maxwell_keys_and_a_one_branch_series_give_identical_runs():
    K, C, W = 2.0, 0.1, 1e-4
    D = rigid_rolling(KINDS["maxwell"], V_OVER_R, W).D
    text = rolling_text(W, widths=2, D_guess=D, C=C, K=K, C1=C, K1=K, mu=0.3,
                        numerics=dict(cells_per_contact=24))
    maxwell = parse_scenario(text)
    lay = maxwell.problem.layer
    series = text.replace(
        text[text.index("[layer]"):text.index("[friction]")],
        f"[layer]\nthickness_m = {lay.thickness_m!r}\n"
        f"[layer.normal]\nmoduli_Pa = [{lay.normal_modulus_Pa!r}]\n"
        f"relaxation_times_s = [{lay.normal_viscosity_Pa_s / lay.normal_modulus_Pa!r}]\n"
        f"[layer.shear]\nmoduli_Pa = [{lay.shear_modulus_Pa!r}]\n"
        f"relaxation_times_s = [{lay.shear_viscosity_Pa_s / lay.shear_modulus_Pa!r}]\n")
    one = parse_scenario(series)
    assert one.problem.is_maxwell and type(one.problem.layer).__name__ == "ViscoLayer"
    ra, rb = simulate(maxwell), simulate(one)
    assert ra.disc.n_grid == rb.disc.n_grid and ra.disc.n_win == rb.disc.n_win
    assert rb.disc.dx_m == pytest.approx(ra.disc.dx_m, rel=1e-14)
    for k in ("contact_left_m", "contact_right_m", "moment_N", "tangential_force_N_per_m",
              "stored_energy_J_per_m", "dashpot_dissipation_normal_J_per_m"):
        np.testing.assert_allclose(rb.series[k], ra.series[k], rtol=1e-9,
                                   atol=1e-12 * np.max(np.abs(ra.series[k])), err_msg=k)
    np.testing.assert_allclose(rb.fields["pressure_Pa"], ra.fields["pressure_Pa"], rtol=0,
                               atol=1e-9 * np.max(ra.fields["pressure_Pa"]))


# --- at rest: creep saturates, and the layer recovers after unloading ------------------

def test_creep_saturates_and_recovers_after_unloading():
    """Rigid cylinder pressed into a standard linear solid at rest: the contact creeps
    from the instantaneous to the equilibrium Winkler contact (compliance 1/e_inf) and
    stays there; after unloading the dent heals as exp(-t/tau_c) (a Maxwell layer keeps it)."""
    law = Law(e_inf=5.0, e=(15.0,), tau=(0.01,))
    tc = 0.01 * 20.0 / 5.0
    W = 1e-4
    t_load, t_hold, t_un, t_end = 0.002, 0.002 + 12 * tc, 0.004 + 12 * tc, 0.004 + 15 * tc
    text = general_text(law, time_s=[0, t_load, t_hold, t_un, t_end], load_W=[0, W, W, 0, 0],
                        velocity=[0] * 5, slip=[0] * 5,
                        numerics=dict(cells_per_contact=48, dt_s=tc / 100),
                        output=dict(chunk_steps=128, field_interval_s=tc / 10))
    scn = parse_scenario(text)
    res = simulate(scn, elastic=False)
    s = res.series
    x = res.x_m / R
    ft = res.field_time_s
    # saturated: the Winkler contact with the equilibrium compliance
    i = int(np.argmin(np.abs(ft - t_hold)))
    P = res.fields["pressure_Pa"][i] / scn.problem.stress_scale_Pa
    P_ex = ref.winkler_pressure(x, 1 / law.e_inf, W)
    assert np.max(np.abs(P - P_ex)) < 3e-3 * P_ex.max()
    k = np.searchsorted(s["time_s"], t_hold) - 1
    assert s["contact_right_m"][k] / R == pytest.approx(ref.winkler_half_width(1 / law.e_inf, W), rel=2e-3)
    # the approach: delta = a^2/2 (rigid, Winkler) reached and held
    a_eq = ref.winkler_half_width(1 / law.e_inf, W)
    hold = (s["time_s"] > t_load + 8 * tc) & (s["time_s"] <= t_hold)
    np.testing.assert_allclose(s["approach_m"][hold] / R, 0.5 * a_eq**2, rtol=2e-3)
    # recovery: max v3 after unloading falls as exp(-t/tau_c)
    v3 = res.fields["dashpot_normal_m"] / R
    j1, j2 = int(np.argmin(np.abs(ft - (t_un + tc)))), int(np.argmin(np.abs(ft - (t_un + 2.5 * tc))))
    ratio = v3[j2].max() / v3[j1].max()
    assert ratio == pytest.approx(math.exp(-(ft[j2] - ft[j1]) / tc), rel=2e-3)


@pytest.mark.parametrize("name", list(KINDS))
def test_closed_forms_of_two_derivations_agree(name):
    """tests/layer_cases.py (derived here) against steady.reference.rigid_winkler
    (derived independently on the steady side): the same contact to 1e-9."""
    law = KINDS[name]
    mine = rigid_rolling(law, V_OVER_R, W_K)
    theirs = ref.rigid_winkler(scaled(law), V_OVER_R, W=W_K)
    assert theirs.b == pytest.approx(mine.b, rel=1e-9) and theirs.a == pytest.approx(mine.a, rel=1e-9)
    assert theirs.mu_R == pytest.approx(mine.mu_R, rel=1e-8, abs=1e-15)


# --- elastic bodies on a three-branch layer: transient against steady -----------------

@pytest.mark.slow
def test_elastic_bodies_on_a_three_branch_layer_land_on_steady():
    """Steel-like cylinder and base on a solid with three branches (one faster than the
    step, one at the passage time, one far slower than the run), free rolling: the
    transient's end state against `steady.layer_normal.solve_layer_normal` (the
    moving-frame solution of the general law), 80 cells per contact. Measured: D +5.3e-3,
    L +4.5e-3, mu_R -2.4e-3 at 48 cells; +2.4e-3, +2.1e-3, -7e-4 at 96 (first order in dx:
    the steep rise at the inlet of the branch faster than the step)."""
    from steady.layer_normal import solve_layer_normal

    law = Law(e_inf=5.0, e=(50.0, 10.0, 2.0), tau=(1e-4, 0.015, 1.0))
    W = 1e-4
    sol = solve_layer_normal(scaled(law), V_OVER_R, W)
    scn = parse_scenario(rolling_general_text(law, W, widths=6, D_guess=sol.D,
                                              numerics=dict(cells_per_contact=80)))
    res = simulate(scn)
    s = res.series
    b = np.mean(s["contact_right_m"][-8:]) / R
    a = -np.mean(s["contact_left_m"][-8:]) / R
    mu = np.mean(s["rolling_friction_coefficient"][-8:])
    D, L = 0.5 * (a + b), (b - a) / (a + b)
    assert D == pytest.approx(sol.D, rel=5e-3), (D, sol.D)
    assert abs(L - sol.L) < 5e-3, (L, sol.L)
    assert mu == pytest.approx(sol.mu_R, rel=0.01), (mu, sol.mu_R)
    pen = np.mean(s["layer_penetration_max_m"][-8:]) / R
    assert pen == pytest.approx(sol.delta_max, rel=5e-3), (pen, sol.delta_max)
