"""Every bundled scenario runs to its end at reduced resolution (issue 5, items 1 and 5),
and its physics holds: full sliding gives q = mu P (docs/model.md 5.6); the dashpot
displacement integrates eq. 1.7 exactly over the base (int z_n dX = (h/eta_n) int w dt,
any motion); a pass at constant speed leaves the dent h w/(eta_n |V|), and repeated passes
add theirs (reversal, reciprocating); braking skids at Q = mu w and creeps at rest; the
paper's figure sets carry the stated groups. One module-scoped run per scenario (each
shape compiles once)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from steady import solve_normal
from transient.check import check_result
from transient.scenario import load_scenario
from transient.runner import simulate

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
NAMES = sorted(p.stem for p in SCENARIOS.glob("*.toml"))
CELLS = 12  # cells per contact width, one cell of travel per step: reduced resolution


@pytest.fixture(scope="module")
def runs():
    cache = {}

    def get(name):
        if name not in cache:
            scn = load_scenario(SCENARIOS / f"{name}.toml").with_overrides(
                cells_per_contact=CELLS, cells_per_step=1.0)
            cache[name] = (scn, simulate(scn))
        return cache[name]

    return get


def test_bundled_set_is_complete():
    want = {"start-up", "braking", "sliding", "reversal", "reciprocating", "fig2", "fig3", "fig4",
            "rubber-roll"}
    assert want <= set(NAMES), f"missing scenarios: {want - set(NAMES)}"
    for name in NAMES:
        text = (SCENARIOS / f"{name}.toml").read_text()
        assert text.startswith("#"), f"{name}.toml: needs a header comment"
        assert "viscoroll run scenarios/" in text, f"{name}.toml: header must say how to run it"


@pytest.mark.parametrize("name", NAMES)
def test_scenario_runs_to_end(runs, name):
    """Completes, and the dashpots integrate eq. 1.7 over the base exactly:
    d/dt int z_n dX = (h/eta_n) int p dX = (h/eta_n) w(t) (load control), so
    int z_n(t_end) dX = (h/eta_n) int_0^t_end w dt (w piecewise linear: trapezoid exact)."""
    scn, res = runs(name)
    s = res.series
    assert s["time_s"][-1] == pytest.approx(scn.t_end, rel=1e-12)
    dx = res.x_m[1] - res.x_m[0]
    # X_c is integrated per step (trapezoid on V): exact on linear segments; a table kink
    # inside a step (a jump J of dV/dt) costs at most |J| dt^2/8
    dt = s["time_s"][1] - s["time_s"][0]
    acc = np.diff(scn.velocity_m_per_s) / np.diff(scn.time_s)
    bound = float(np.sum(np.abs(np.diff(acc)))) * dt**2 / 8 + 1e-12
    assert abs(s["position_m"][-1] - scn.travel_m) <= bound, \
        f"{name}: X_c(end) {s['position_m'][-1]:.9g} m vs {scn.travel_m:.9g} m (bound {bound:.2g} m)"
    lay = scn.problem.layer
    if not scn.problem.is_maxwell:  # a general law: its own test (test_rubber_roll_...)
        return
    zn = res.fields["dashpot_normal_m"][-1]
    w_int = float(np.sum(0.5 * (scn.normal_load_N_per_m[1:] + scn.normal_load_N_per_m[:-1])
                         * np.diff(scn.time_s)))
    want = lay.thickness_m / lay.normal_viscosity_Pa_s * w_int
    got = float(np.sum(zn) * dx)
    assert got == pytest.approx(want, rel=2e-3), f"{name}: int z_n dX {got:.6g} vs {want:.6g} m^2"


def test_sliding_reaches_total_sliding_solution(runs):
    """Locked cylinder (V - omega R = V): tau = mu p in the whole contact (q = mu P),
    in the slip direction (+X), and Q = mu w; the pressure is steady's (decoupled)."""
    scn, res = runs("sliding")
    mu = scn.problem.friction_coefficient
    p, tau = res.fields["pressure_Pa"][-1], res.fields["shear_Pa"][-1]
    inside = p > 0
    assert inside.sum() >= CELLS // 2
    err = np.max(np.abs(tau[inside] - mu * p[inside])) / (mu * p.max())
    assert err < 1e-8, f"shear vs mu p over the contact: max error {err:.3g} of mu p_max"
    assert np.all(tau[~inside] == 0)
    Q, w = res.series["tangential_force_N_per_m"][-1], res.series["normal_load_N_per_m"][-1]
    assert Q == pytest.approx(mu * w, rel=1e-8)
    assert res.series["stick_fraction"][-1] == 0
    rep = check_result(scn, res).values
    assert abs(rep["T_rel"]) < 1e-6, rep


def _dent(scn):
    lay = scn.problem.layer
    w = float(scn.normal_load_N_per_m[-1])
    V = float(abs(scn.velocity_m_per_s[-1]))
    return lay.thickness_m * w / (lay.normal_viscosity_Pa_s * V)


def _region_mean(res, lo, hi):
    x = res.x_m
    sel = (x >= lo) & (x <= hi)
    assert sel.sum() >= 10, f"region [{lo}, {hi}] m has {sel.sum()} cells"
    return float(np.mean(res.fields["dashpot_normal_m"][-1][sel]))


def test_reversal_meets_its_own_dent(runs):
    """After the return pass the track holds two passes' dent, beyond the start one
    pass's (h w/(eta_n |V|) each): the return pass met a dented, not a virgin, layer."""
    scn, res = runs("reversal")
    z1 = _dent(scn)
    width = 2 * solve_normal(*_KC(scn), _W(scn)).D * scn.problem.radius_m
    m = 2 * width
    X_turn = float(scn.position_at(0.09))
    X_end = float(scn.position_at(scn.t_end))
    X_ramp = float(scn.position_at(scn.time_s[1]))
    twice = _region_mean(res, X_ramp + m, X_turn - m)
    once = _region_mean(res, X_end + m, -m)
    assert once == pytest.approx(z1, rel=0.02), f"one pass: {once:.4g} m vs h w/(eta V) = {z1:.4g} m"
    assert twice == pytest.approx(2 * z1, rel=0.02), f"two passes: {twice:.4g} m vs {2 * z1:.4g} m"


def test_reciprocating_three_passes(runs):
    scn, res = runs("reciprocating")
    z1 = _dent(scn)
    width = 2 * solve_normal(*_KC(scn), _W(scn)).D * scn.problem.radius_m
    m = 2 * width
    X_back = float(scn.position_at(0.22))
    X_end = float(scn.position_at(scn.t_end))
    thrice = _region_mean(res, X_back + m, X_end - m)
    assert thrice == pytest.approx(3 * z1, rel=0.02), f"three passes: {thrice:.4g} m vs {3 * z1:.4g} m"


def _KC(scn, V=0.1):
    g = scn.problem.groups(velocity_m_per_s=V, normal_load_N_per_m=float(scn.normal_load_N_per_m[-1]))
    return g.K, g.C


def _W(scn):
    return scn.problem.groups(velocity_m_per_s=0.1,
                              normal_load_N_per_m=float(scn.normal_load_N_per_m[-1])).W


def test_braking_skids_decelerates_and_creeps(runs):
    scn, res = runs("braking")
    s = res.series
    t = s["time_s"]
    mu = scn.problem.friction_coefficient
    Q, w = s["tangential_force_N_per_m"], s["normal_load_N_per_m"]
    rolling = (t > 0.02) & (t < 0.1)
    assert np.max(np.abs(Q[rolling])) < 0.02 * mu * w[-1], "free rolling before the brake"
    skid = (t > 0.126) & (t < 0.184)            # creepage > 0.01 > mu a/R: full sliding
    assert np.allclose(Q[skid], mu * w[skid], rtol=1e-8), "skid: Q = mu w"
    locked = (t > 0.136) & (t < 0.184)          # omega = 0: V - omega R = V
    dt = t[1] - t[0]
    # the slip series is the step's mean, V the step's end value: they differ by |dV/dt| dt/2
    assert np.allclose(s["slip_velocity_m_per_s"][locked], s["velocity_m_per_s"][locked],
                       rtol=0, atol=0.5 * 2.0 * dt * 1.001)
    partial = (t > 0.1) & (t < 0.1 + 0.025 * 0.2)  # creepage < 0.002 < mu a/R: partial slip
    assert np.all(Q[partial] < 0.95 * mu * w[partial]) and np.all(s["stick_fraction"][partial] > 0)
    assert s["velocity_m_per_s"][-1] == 0.0
    # dwell at rest: the layer creeps under the cylinder, int dz_n dX = (h/eta_n) w dt
    ft = res.field_time_s
    i0, i1 = int(np.argmin(np.abs(ft - 0.185))), len(ft) - 1
    zn = res.fields["dashpot_normal_m"]
    dx = res.x_m[1] - res.x_m[0]
    lay = scn.problem.layer
    want = lay.thickness_m / lay.normal_viscosity_Pa_s * w[-1] * (ft[i1] - ft[i0])
    got = float(np.sum(zn[i1] - zn[i0]) * dx)
    assert got == pytest.approx(want, rel=2e-3)
    assert np.max(zn[i1] - zn[i0]) > 0


@pytest.mark.parametrize("name, want", [
    ("fig2", dict(C=0.1, K=1.0, D=0.1, C1=0.1, K1=1.0, beta=0.0)),
    ("fig3", dict(C=0.1, K=1.0, W=1e-3, C1=0.1, K1=1.0, beta=0.0)),
    ("fig4", dict(C=0.1, K=1.0, W=0.01, C1=0.1, theta=0.1, beta=-0.4, mu=0.1, T_over_muW=0.8)),
])
def test_figure_sets_carry_the_papers_groups(name, want):
    """The groups of the paper's Figs. 2-4 at the scenario's speed and load (steady.params)."""
    scn = load_scenario(SCENARIOS / f"{name}.toml")
    m = scn.motion_at(scn.t_end)
    w = float(m["normal_load_N_per_m"])
    g = scn.problem.groups(velocity_m_per_s=float(m["velocity_m_per_s"]), normal_load_N_per_m=w)
    got = dict(C=g.C, K=g.K, W=g.W, C1=g.C1, K1=g.K1, beta=g.beta, mu=g.mu, theta=g.theta)
    if "D" in want:
        got["D"] = solve_normal(g.K, g.C, g.W).D
    if "T_over_muW" in want:
        got["T_over_muW"] = float(m["tangential_force_N_per_m"]) / (g.mu * w)
    for k, v in want.items():
        assert got[k] == pytest.approx(v, rel=1e-6, abs=1e-12), f"{name}: {k} = {got[k]} (want {v})"


@pytest.mark.parametrize("name", ["fig2", "fig3", "fig4"])
def test_figure_runs_land_on_steady(runs, name):
    """The end state lies on the steady solution to lay over the figure (12 cells)."""
    scn, res = runs(name)
    rep = check_result(scn, res)
    v = rep.values
    assert abs(v["D_rel"]) < 0.01 and abs(v["L_abs"]) < 0.01, rep.table()
    assert v["pressure_L2_rel"] < 0.02, rep.table()
    if "delta_abs" in v:  # force control: creepage vs steady.solve_shear (0 for free rolling)
        assert abs(v["delta_abs"]) <= 0.05 * abs(v["delta_steady"]), rep.table()


def test_rubber_roll_creeps_to_equilibrium_rolls_skids_and_recovers(runs):
    """The rubber cover (a solid, four branches): at rest the contact creeps to the
    static one with the equilibrium compliance and stays (steady.solve_normal, K = 0,
    C = 1/e_inf: the elastic bodies included); rolling reaches a steady rolling friction
    > 0; the skid has Q = mu w; after unloading the dent heals (a Maxwell layer would keep
    it)."""
    scn, res = runs("rubber-roll")
    s = res.series
    t = s["time_s"]
    p = scn.problem
    e_inf = p.scaled_layer()[0].e_inf
    W = scn.peak_load / p.force_scale_N_per_m
    D_eq = solve_normal(0.0, 1.0 / e_inf, W).D
    dwell = (t > 0.09) & (t < 0.11)
    half = 0.5 * (s["contact_right_m"][dwell] - s["contact_left_m"][dwell]) / p.radius_m
    np.testing.assert_allclose(half, D_eq, rtol=0.01)
    rolling = (t > 0.5) & (t < 0.72)
    mu_R = s["rolling_friction_coefficient"][rolling]
    assert np.all(mu_R > 0.005) and np.ptp(mu_R) < 0.01 * np.mean(mu_R), (mu_R.min(), mu_R.max())
    skid = (t > 0.752) & (t < 0.79)
    Q, w = s["tangential_force_N_per_m"][skid], s["normal_load_N_per_m"][skid]
    np.testing.assert_allclose(Q, p.friction_coefficient * w, rtol=1e-8)
    ft = res.field_time_s
    v3 = res.fields["dashpot_normal_m"]  # p = 0 after unloading: the layer's displacement
    i_un = int(np.searchsorted(ft, 0.86))
    assert v3[-1].max() < 0.01 * v3[i_un].max(), (v3[-1].max(), v3[i_un].max())
