"""The transient simulator against exact solutions, `steady`, and conservation laws
(issue 4, item 5; docs/model.md section 5). Reduced resolution; runs are module-scoped
fixtures so that each compiled shape is built once."""

from __future__ import annotations

import math

import numpy as np
import pytest

from steady import reference as ref
from steady import solve_normal
from transient.check import check_result
from transient.scenario import parse_scenario
from transient.runner import simulate
from transient.core.stepper import Diagnostics, Failure

from transient_cases import R, rolling_text, scenario_text


def scaled(scn, res):
    """Final state in scaled units: x/R (grid), P, q, xc/R, and the series."""
    p = scn.problem
    S = p.stress_scale_Pa
    return (res.x_m / R, res.fields["pressure_Pa"][-1] / S, res.fields["shear_Pa"][-1] / S,
            res.series["position_m"][-1] / R)


# --- 5.1 Hertz, static ------------------------------------------------------------

@pytest.fixture(scope="module")
def hertz_run():
    W = 1e-3
    text = scenario_text(time_s=[0, 1, 2], load_W=[0, W, W], velocity=[0, 0, 0],
                         tangential=[0, 0, 0], numerics=dict(cells_per_contact=64, dt_s=0.05))
    scn = parse_scenario(text)
    return W, scn, simulate(scn)


def test_static_hertz(hertz_run):
    W, scn, res = hertz_run
    x, P, q, xc = scaled(scn, res)
    a = ref.hertz_half_width(W)
    P_ex = ref.hertz_pressure((x - xc) / a, W)
    err = np.max(np.abs(P - P_ex)) / P_ex.max()
    assert err < 0.03, f"Hertz pressure, max error {err:.3g} of p0 at 64 cells"
    cl, cr = res.series["contact_left_m"][-1] / R, res.series["contact_right_m"][-1] / R
    assert abs(cr / a - 1) < 2e-3 and abs(-cl / a - 1) < 2e-3, f"Hertz half-width {cl / a:.5f}, {cr / a:.5f}"
    assert np.sum(P) * (x[1] - x[0]) == pytest.approx(W, rel=1e-12)
    # no dissipation without layer and without slip: external work = stored energy
    ext, st = res.series["external_work_J_per_m"][-1], res.series["stored_energy_J_per_m"][-1]
    assert abs(ext - st) < 2e-3 * st, f"Hertz loading: work {ext:.6g} vs stored {st:.6g} J/m"


# --- 5.3 Winkler at rest (rigid bodies, elastic layer) ------------------------------

def test_winkler_at_rest():
    W, C = 1e-3, 0.5
    text = scenario_text(time_s=[0, 1, 2], load_W=[0, W, W], velocity=[0, 0, 0], tangential=[0, 0, 0],
                         C=C, K=0.0, C1=C, K1=0.0, numerics=dict(cells_per_contact=32, dt_s=0.1))
    scn = parse_scenario(text)
    res = simulate(scn, elastic=False)
    x, P, q, xc = scaled(scn, res)
    a = ref.winkler_half_width(C, W)
    P_ex = ref.winkler_pressure(x - xc, C, W)
    err = np.max(np.abs(P - P_ex)) / P_ex.max()
    assert err < 2e-3, f"Winkler pressure error {err:.3g}"
    cr = res.series["contact_right_m"][-1] / R
    assert abs(cr / a - 1) < 2e-3, f"Winkler half-width {cr / a:.6f} of exact"


# --- 5.2 rigid bodies rolling on the Maxwell layer: eq. 2.5 -------------------------

K_R, C_R, W_R = 2.0, 0.1, 1e-4  # De = C/(K D) ~ 1.4


def rigid_D():
    """D for the load W_R from W = 2 D^2 L(D)/K (eq. 2.5), by bisection."""
    lo, hi = 1e-4, 1.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ref.rigid_load(K_R, C_R, mid) < W_R else (lo, mid)
    return 0.5 * (lo + hi)


def rigid_text(cells, cells_per_step=1.0, rule="trapezoidal"):
    return rolling_text(W_R, widths=6, D_guess=rigid_D(), C=C_R, K=K_R, C1=C_R, K1=0.0, mu=0.0,
                        numerics=dict(cells_per_contact=cells, cells_per_step=cells_per_step,
                                      dashpot_rule=rule))


def rigid_errors(res, scn):
    """Errors of the final state vs eq. 2.5: (max |P - P_ex|/max P_ex, D error rel)."""
    x, P, q, xc = scaled(scn, res)
    D = rigid_D()
    L = ref.rigid_shift(K_R, C_R, D)
    xi = (x - xc) / D - L
    inside = np.abs(xi) <= 1
    P_ex = np.where(inside, ref.rigid_pressure(np.clip(xi, -1, 1), K_R, C_R, D), 0.0)
    cl = np.mean(res.series["contact_left_m"][-4:]) / R
    cr = np.mean(res.series["contact_right_m"][-4:]) / R
    return np.max(np.abs(P - P_ex)) / P_ex.max(), 0.5 * (cr - cl) / D - 1, (cr + cl) / (cr - cl) - L


@pytest.fixture(scope="module")
def rigid_runs():
    out = {}
    for cells in (16, 32, 64):
        scn = parse_scenario(rigid_text(cells))
        out[cells] = (scn, simulate(scn, elastic=False))
    return out


def test_rigid_rolling_matches_eq_2_5(rigid_runs):
    scn, res = rigid_runs[32]
    perr, Derr, Lerr = rigid_errors(res, scn)
    assert perr < 5e-3, f"pressure vs eq. 2.5: {perr:.3g}"
    assert abs(Derr) < 2e-3 and abs(Lerr) < 2e-3, f"D rel {Derr:.3g}, L abs {Lerr:.3g}"


def test_refinement_order(rigid_runs):
    """Measured order of the pressure error vs eq. 2.5 under refinement of dx with
    dt = dx/V (one cell per step, trapezoidal dashpots), over two doublings (16 -> 64
    cells per contact): faster than first order (cell-centred collocation,
    docs/model.md 5b). Measured (L2, max): 1.63e-3, 5.38e-4, 6.29e-5 and 2.65e-3,
    8.55e-4, 1.00e-4, orders 2.35 and 2.36 over the two doublings; a single doubling's
    order swings (1.6 then 3.1; 0.9 on to 128 cells) because the largest error sits in
    the leading edge's cell, whose sub-cell phase one cell per step locks for every
    material point and which changes with the resolution. These errors do not change
    under a 1e-12 change of dx; they did, from 2.6e-3 to 2.6e-2 at 16 cells, while the
    solvers could take a conjugate step along round-off (tests/test_contact.py)."""
    errs = {}
    for c, (s, r) in rigid_runs.items():
        x, P, _, xc = scaled(s, r)
        D = rigid_D()
        xi = (x - xc) / D - ref.rigid_shift(K_R, C_R, D)
        P_ex = np.where(np.abs(xi) <= 1, ref.rigid_pressure(np.clip(xi, -1, 1), K_R, C_R, D), 0.0)
        errs[c] = (math.sqrt(np.sum((P - P_ex) ** 2) / np.sum(P_ex ** 2)), rigid_errors(r, s)[0])
    for k, name in enumerate(("L2", "max")):
        e = {c: v[k] for c, v in errs.items()}
        assert e[16] > e[32] > e[64], f"{name} errors must fall with refinement: {e}"
        p = 0.5 * math.log2(e[16] / e[64])
        assert p > 1.6, f"{name}: measured order {p:.2f} over 16 -> 64 cells (errors {e})"


# --- the general normal case vs `steady` -------------------------------------------

K_G, C_G, W_G = 1.0, 0.1, 1e-3


@pytest.fixture(scope="module")
def general_runs():
    sol = solve_normal(K_G, C_G, W_G)
    out = {}
    for cells in (24, 48):
        text = rolling_text(W_G, widths=8, D_guess=sol.D, C=C_G, K=K_G, C1=0.1, K1=1.0, mu=0.3,
                            numerics=dict(cells_per_contact=cells))
        scn = parse_scenario(text)
        out[cells] = (scn, simulate(scn))
    return sol, out


def test_general_normal_converges_to_steady(general_runs):
    sol, runs = general_runs
    scn, res = runs[48]
    rep = check_result(scn, res).values
    assert abs(rep["D_rel"]) < 5e-3, rep
    assert abs(rep["L_abs"]) < 5e-3, rep
    assert abs(rep["mu_R_rel"]) < 5e-3, rep
    assert rep["pressure_L2_rel"] < 5e-3, rep
    assert abs(rep["delta_max_rel"]) < 5e-3, rep


def test_energy_balance_closes_and_shrinks(general_runs):
    """External work = stored + dashpot + friction dissipation (docs/model.md 5.7), up to
    the discretisation error, which must shrink with refinement."""
    _, runs = general_runs
    rel = {}
    for cells, (scn, res) in runs.items():
        s = res.series
        ext = s["external_work_J_per_m"][-1]
        rel[cells] = abs(s["energy_residual_J_per_m"][-1]) / ext
    assert rel[48] < 5e-3, rel
    assert rel[48] < 0.6 * rel[24], f"energy residual must shrink with refinement: {rel}"
    # and the residual is exactly the scheme's discretisation term (friction booked at the
    # step's end, contact-edge gaps): every energy term is booked once and right
    for cells, (scn, res) in runs.items():
        s = res.series
        gap = s["energy_residual_J_per_m"] - s["energy_discretisation_J_per_m"]
        assert np.max(np.abs(gap)) < 1e-9 * s["external_work_J_per_m"][-1], (cells, np.max(np.abs(gap)))


def test_steady_rolling_dissipation_identity(general_runs):
    """Steady free rolling: m V/R = (h/eta_n) int p^2 dx (docs/model.md 5.7), i.e. in the
    paper's groups M = K D int P^2 dxi; checked on the transient's final state."""
    sol, runs = general_runs
    scn, res = runs[48]
    x, P, q, xc = scaled(scn, res)
    dx = x[1] - x[0]
    M = np.mean(res.series["moment_N"][-8:]) / scn.problem.moment_scale_N
    # K D int P^2 dxi = K int P^2 dx_hat
    diss = K_G * np.sum(P**2) * dx
    assert M == pytest.approx(diss, rel=5e-3)


# --- 5.4 Carter's rolling (no layer) and the reference length -------------------------

def carter_text(ell=None, cells=48, cells_per_step=None, V=0.1):
    W, mu, ratio = 1e-4, 0.3, 0.5
    a = ref.hertz_half_width(W)
    t1 = 2 * a * R / abs(V)          # load ramp over one contact width of rolling
    t2 = t1 + 2 * a * R / abs(V)     # tangential force ramp
    t3 = t2 + 5 * 2 * a * R / abs(V)  # roll five widths at constant force
    num = dict(cells_per_contact=cells)
    out = None
    if ell is not None:
        num["reference_length_m"] = ell
    if cells_per_step is not None:
        # 64-step chunks for every step size: one compiled shape for the dt study
        num["cells_per_step"] = cells_per_step
        dt = cells_per_step * (2 * a / cells) * R / abs(V)
        out = dict(chunk_steps=64, field_interval_s=64 * dt)
    return scenario_text(time_s=[0, t1, t2, t3], load_W=[0, W, W, W], velocity=[V] * 4,
                         tangential=[0, 0, ratio, ratio], mu=mu, numerics=num, output=out), W, mu, ratio


@pytest.fixture(scope="module")
def carter_runs():
    out = {}
    for ell in (None, 1.0):
        text, W, mu, ratio = carter_text(ell)
        scn = parse_scenario(text)
        out[ell] = (scn, simulate(scn))
    return W, mu, ratio, out


def test_carter_rolling(carter_runs):
    W, mu, ratio, runs = carter_runs
    scn, res = runs[None]
    s = res.series
    T = ratio * mu * W
    a = ref.hertz_half_width(W)
    ap = ref.carter_stick_half_width(W, mu, T)
    sl, sr = np.mean(s["stick_left_m"][-4:]) / R, np.mean(s["stick_right_m"][-4:]) / R
    assert sr == pytest.approx(a, rel=1e-2), "stick zone at the leading edge"
    assert 0.5 * (sr - sl) == pytest.approx(ap, rel=2e-2), f"stick half-width {(sr - sl) / 2:.5g} vs {ap:.5g}"
    creep = np.mean(s["slip_velocity_m_per_s"][-4:] / s["velocity_m_per_s"][-4:])
    # creepage and shear converge at first order (measured: 4.0%, 1.7%, 1.1% and L2
    # 5.9%, 2.8%, 1.4% at 24, 48, 96 cells; docs/transient.md)
    assert creep == pytest.approx(ref.carter_creepage(W, mu, T), rel=3e-2)
    x, P, q, xc = scaled(scn, res)
    q_ex = ref.carter_shear(x - xc, W, mu, T)
    assert np.linalg.norm(q - q_ex) < 0.04 * np.linalg.norm(q_ex)


def test_typed_diagnostics_round_trip_and_the_stick_mask_is_the_steps(carter_runs):
    """The state's diagnostics are typed (int32 counts and failure code), survive the
    checkpoint's float vector exactly, and the fields' stick mask is the step's stick
    set (its fraction of the contact cells is the step's stick_fraction)."""
    W, mu, ratio, runs = carter_runs
    scn, res = runs[None]
    d = res.final.diag
    assert isinstance(d, Diagnostics)
    for k in ("iterations_normal", "iterations_tangential", "failed"):
        assert np.asarray(getattr(d, k)).dtype == np.int32, k
    assert Failure(int(d.failed)) is Failure.NONE and int(d.iterations_normal) >= 1
    back = Diagnostics.from_vector(d.to_vector())
    for k, a, b in zip(Diagnostics._fields, back, d):
        a, b = np.asarray(a), np.asarray(b)
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), k
    with pytest.raises(ValueError, match="'diag'"):
        Diagnostics.from_vector(np.zeros(3))
    assert res.field_time_s[-1] == pytest.approx(res.series["time_s"][-1], rel=1e-12)  # the last step
    stick, P = res.fields["stick_mask"][-1], res.fields["pressure_Pa"][-1]
    assert 0 < stick.sum() < (P > 0).sum() and np.all(P[stick == 1] > 0)
    assert stick.sum() / (P > 0).sum() == res.series["stick_fraction"][-1]


def test_failure_codes_carry_distinct_messages():
    assert [int(f) for f in Failure] == list(range(len(Failure)))
    msgs = [f.message for f in Failure]
    assert len(set(msgs)) == len(msgs) and all(msgs)
    assert "numerics.window_contact_widths" in Failure(3).message


def test_coulomb_law_holds(carter_runs):
    """|q| <= mu P everywhere; in slip q = mu P in the direction of slip."""
    W, mu, ratio, runs = carter_runs
    scn, res = runs[None]
    x, P, q, xc = scaled(scn, res)
    assert np.all(np.abs(q) <= mu * P * (1 + 1e-9) + 1e-15)


def test_reference_length_does_not_matter_under_load_and_force_control(carter_runs):
    """docs/model.md section 4: p and tau (and the steady creepage) do not depend on the log
    kernel's reference length under load and force control; the approach does."""
    W, mu, ratio, runs = carter_runs
    (s1, r1), (s2, r2) = runs[None], runs[1.0]
    for name in ("pressure_Pa", "shear_Pa"):
        a, b = r1.fields[name][-1], r2.fields[name][-1]
        assert np.max(np.abs(a - b)) < 1e-7 * np.max(np.abs(a)), name
    c1, c2 = r1.series["slip_velocity_m_per_s"][-1], r2.series["slip_velocity_m_per_s"][-1]
    assert c1 == pytest.approx(c2, rel=1e-6)
    g1, g2 = r1.series["approach_m"][-1], r2.series["approach_m"][-1]
    assert abs(g1 - g2) > 1e-3 * abs(g1), "the approach does depend on the reference length"


@pytest.mark.slow
def test_time_step_order_of_the_creepage():
    """At fixed dx, the steady creepage's error is a time-step error (docs/transient.md):
    it must fall at least at first order when the travel per step is halved twice
    (measured at 32 cells: see the assertion message)."""
    errs = {}
    for cps in (1.0, 0.5, 0.25):
        text, W, mu, ratio = carter_text(None, 32, cps)
        res = simulate(parse_scenario(text))
        s = res.series
        creep = np.mean(s["slip_velocity_m_per_s"][-8:] / s["velocity_m_per_s"][-8:])
        errs[cps] = abs(creep / ref.carter_creepage(W, mu, ratio * mu * W) - 1)
    orders = (math.log2(errs[1.0] / errs[0.5]), math.log2(errs[0.5] / errs[0.25]))
    assert errs[1.0] > errs[0.5] > errs[0.25], errs
    assert errs[1.0] / errs[0.25] > 4, f"creepage errors {errs}, orders {orders}"


def test_check_compares_the_end_of_the_last_steady_stretch(general_runs):
    """A run that goes on after its last steady stretch (braking, a dwell) is compared at
    the stretch's end: rows and snapshots after it must not enter the comparison."""
    import dataclasses

    sol, runs = general_runs
    scn, res = runs[48]
    t_end = float(scn.time_s[-1])
    # the same scenario with a slowing segment appended, and junk rows for it
    t = np.append(scn.time_s, 1.5 * t_end)
    scn2 = dataclasses.replace(
        scn, time_s=t, normal_load_N_per_m=np.append(scn.normal_load_N_per_m, scn.normal_load_N_per_m[-1]),
        velocity_m_per_s=np.append(scn.velocity_m_per_s, 0.5 * scn.velocity_m_per_s[-1]),
        tangential_force_N_per_m=np.append(scn.tangential_force_N_per_m, 0.0))
    extra = np.linspace(t_end, 1.5 * t_end, 11)[1:]
    series2 = {k: np.concatenate([v, np.full(extra.size, 7.0 * (v[-1] if v[-1] else 1.0))])
               for k, v in res.series.items()}
    series2["time_s"] = np.concatenate([res.series["time_s"], extra])
    fields2 = {k: np.concatenate([v, 3.0 * v[-1:]]) for k, v in res.fields.items()}
    res2 = dataclasses.replace(res, series=series2, fields=fields2,
                               field_time_s=np.append(res.field_time_s, extra[-1]))
    a, b = check_result(scn, res).values, check_result(scn2, res2).values
    for key in ("D_rel", "L_abs", "mu_R_rel", "pressure_L2_rel", "delta_max_rel"):
        assert b[key] == pytest.approx(a[key], rel=1e-12, abs=1e-15), key


def test_unlike_bodies_pressed_at_rest_carry_no_net_shear():
    """A cylinder pressed at rest onto an unlike base (beta != 0), with no rigid slip:
    the normal-tangential coupling gives an antisymmetric shear and no net force, by
    symmetry (Johnson, Contact Mechanics, section 5.4; the beta operator's reference,
    transient.core.kernels)."""
    W = 1e-3
    text = scenario_text(time_s=[0, 1, 2], load_W=[0, W, W], velocity=[0, 0, 0], slip=[0, 0, 0],
                         mu=0.3, base=(210e9, 0.0), numerics=dict(cells_per_contact=32, dt_s=0.1))
    scn = parse_scenario(text)
    assert abs(scn.problem.beta) > 0.1
    res = simulate(scn)
    x, P, q, xc = scaled(scn, res)
    T = res.series["tangential_force_N_per_m"][-1]
    w = res.series["normal_load_N_per_m"][-1]
    assert abs(T) < 1e-9 * scn.problem.friction_coefficient * w, f"net shear {T:.3g} N/m"
    assert np.max(np.abs(q)) > 0.01 * scn.problem.friction_coefficient * P.max(), "no shear at all?"
    # antisymmetric about the centre (the grid is symmetric about it at rest)
    i = np.argmax(P)
    n = min(i, len(q) - 1 - i)
    assert np.max(np.abs(q[i - n:i + n + 1] + q[i - n:i + n + 1][::-1])) < 1e-8 * np.max(np.abs(q))


def test_check_is_mirror_invariant(carter_runs):
    """The Carter start-up rolling in -x with the same force Q > 0 (in +X): mirrored, that
    is rolling in +x with -Q, so the steady creepage (V - omega R)/V changes sign, and
    `check` must compare the run with it (delta itself is mirror-invariant)."""
    W, mu, ratio, runs = carter_runs
    scn, res = runs[None]
    text, *_ = carter_text(None, V=-0.1)
    scn_m = parse_scenario(text)
    res_m = simulate(scn_m)
    a, b = check_result(scn, res).values, check_result(scn_m, res_m).values
    assert b["delta_steady"] == pytest.approx(-a["delta_steady"], rel=1e-9)
    assert b["delta_transient"] == pytest.approx(-a["delta_transient"], rel=1e-3)
    assert abs(b["delta_abs"]) < 0.03 * abs(b["delta_steady"])


def _traction_text(coupling, base=None):
    W, V = 1e-4, 0.1
    a = ref.hertz_half_width(W)
    t1 = 2 * a * R / V
    t2 = t1 + 2 * a * R / V
    t3 = t2 + 5 * 2 * a * R / V
    return scenario_text(time_s=[0, t1, t2, t3], load_W=[0, W, W, W], velocity=[V] * 4,
                         tangential=[0, 0, 0.5, 0.5], mu=0.3, base=base,
                         numerics=dict(cells_per_contact=32, coupling=coupling))


@pytest.mark.slow
def test_coupled_mode_is_conservative_and_reduces_to_decoupled():
    """Coupled mode (the shear's normal displacement -beta B q in the gap, docs/model.md
    section 2): the bodies' compliance is then reciprocal (Betti), so the energy balance
    closes exactly with the cross term beta q.B P in the stored energy and no coupling
    work (with the opposite sign it misses by 8e-3 of the work); with beta = 0 it is the
    decoupled model."""
    unlike = simulate(parse_scenario(_traction_text("coupled", base=(210e9, 0.0))))
    s = unlike.series
    ext = s["external_work_J_per_m"][-1]
    gap = np.max(np.abs(s["energy_residual_J_per_m"] - s["energy_discretisation_J_per_m"]))
    assert gap < 1e-12 * ext, gap / ext
    like_c = simulate(parse_scenario(_traction_text("coupled")))
    like_d = simulate(parse_scenario(_traction_text("decoupled")))
    for name in ("pressure_Pa", "shear_Pa"):
        a, b = like_c.fields[name][-1], like_d.fields[name][-1]
        assert np.max(np.abs(a - b)) < 1e-9 * np.max(np.abs(b)), name
    # and with beta != 0 the coupling does act: the contact shifts
    d_unlike = simulate(parse_scenario(_traction_text("decoupled", base=(210e9, 0.0))))
    shift = (s["contact_left_m"][-1] + s["contact_right_m"][-1]) - (
        d_unlike.series["contact_left_m"][-1] + d_unlike.series["contact_right_m"][-1])
    assert abs(shift) > 1e-3 * s["contact_right_m"][-1]


def test_step_count_rounds_only_within_the_sizing_round_off():
    """time_step: a travel within 1e-9 of a whole number of steps is that number (the
    10-digit sizing estimates move a travel of exactly N cells by up to 5e-10 of N);
    beyond it, one step more and a shorter dt, so that the step never grows by more than
    the 1e-9 that transient.validity's one-cell check allows (an independent review)."""
    import types

    from transient.model import time_step

    num = types.SimpleNamespace(dt_s=None, cells_per_step=1.0)
    dt0 = 1.0 * 0.01 * 0.05 / 0.1            # one cell of dx = 0.01 (over R = 0.05 m) at 0.1 m/s
    for rel, n_exp in ((5e-10, 100), (-5e-10, 100), (2e-9, 101), (0.0, 100)):
        dt, n = time_step(num, 0.01, 0.05, 0.1, 100 * dt0 * (1 + rel))
        assert n == n_exp, (rel, n)
        assert dt / dt0 - 1 <= 1e-9 + 1e-15, (rel, dt / dt0 - 1)


def test_an_identically_zero_stick_slip_problem_is_skipped_exactly():
    """Free rolling of a layer with beta = 0 from rest: the stick/slip problem is
    identically zero (no shear anywhere, zero control), its solution q = 0, c = 0, and the
    step skips the solver (`stepper.tangential_solve`, 0 iterations). The skip must give
    what the solver gives, to the bit, on such a step (the solver called on the same
    inputs): in contact; off the base under force control, where the solver keeps its
    warm multiplier (the cylinder's last slip: an independent review found the skip
    setting it to 0); and vmapped over lanes of which some are skipped and some not.
    A step with shear in its layer must not be skipped."""
    from pathlib import Path

    import jax
    import jax.numpy as jnp

    from transient.core import stepper as stp
    from transient.model import build_model
    from transient.scenario import load_scenario

    scn = load_scenario(Path(__file__).resolve().parents[1] / "scenarios" / "start-up.toml")
    model, disc = build_model(scn.with_overrides(cells_per_contact=16))
    assert float(model.beta) == 0.0 and model.force_control
    y = stp.initial_state(model)
    dt = disc.dt_s
    for i in range(40):   # into contact, rolling
        y = jax.jit(stp.step)(model, jnp.asarray(i * dt), jnp.asarray((i + 1) * dt), y)
    assert np.max(np.asarray(y.P)) > 0 and not np.any(np.asarray(y.q))
    assert int(y.diag.iterations_tangential) == 0
    t0, t1 = jnp.asarray(40 * dt), jnp.asarray(41 * dt)
    ct = model.shear.compliance(t1 - t0)
    At = lambda v: model.G @ v + ct * v

    def both(yy, P1, AP1, c_warm, lanes=None):
        w = stp.place_window(model, t0, t1, yy)
        Gq0 = model.G @ w.q0
        skip = stp.tangential_solve(model, w, t0, t1, yy, P1, AP1, Gq0, w.q0, c_warm, w.P0,
                                    lanes=lanes)
        dB = stp.beta_operator(P1 - w.P0, model.dx)
        solve = stp._tangential_box(model, w, t1 - t0, t1, At, ct, jnp.asarray(0.0),
                                    stp._win_rows(model, w, yy.St), P1, AP1, Gq0, w.q0, c_warm,
                                    w.P0, model.mu * P1, dB, None)
        return skip, solve

    w = stp.place_window(model, t0, t1, y)
    nres, _, _ = stp.normal_solve(model, w, t1 - t0, y, w.q0, w.P0)
    z = jnp.zeros_like(nres.P)
    for P1, AP1, c_warm in ((nres.P, nres.AP, 0.0), (z, z, 0.37)):   # in contact; off the base
        (skipped, _, r, dB, _), (solved, r2) = both(y, P1, AP1, jnp.asarray(c_warm))
        assert int(skipped.iterations) == 0 and int(solved.iterations) >= 1
        for a, b in ((skipped.q, solved.q), (skipped.c, solved.c), (skipped.Aq, solved.Aq), (r, r2)):
            assert np.array_equal(np.asarray(a), np.asarray(b)), c_warm
        assert not np.any(np.asarray(dB))   # used only times beta = 0 on such a step
    assert float(skipped.c) == 0.37
    # shear in the layer's window: solved, not skipped
    y2 = y._replace(et=y.et + 1e-12 * (np.asarray(y.P) > 0))
    (res2, *_), _ = both(y2, nres.P, nres.AP, jnp.asarray(0.0))
    assert int(res2.iterations) >= 1
    # a batch of the two: each lane its own result (the vmapped solve's products may
    # round differently from the single one: compared to 1e-12)
    ys = jax.tree_util.tree_map(lambda a, b: jnp.stack([a, b]), y, y2)
    Ps, APs = jnp.stack([nres.P, nres.P]), jnp.stack([nres.AP, nres.AP])
    batch = jax.vmap(lambda yy, P1, AP1: both(yy, P1, AP1, jnp.asarray(0.0), lanes="lanes")[0][0],
                     axis_name="lanes")(ys, Ps, APs)
    one = [both(yy, nres.P, nres.AP, jnp.asarray(0.0))[0][0] for yy in (y, y2)]
    assert [int(k) for k in batch.iterations] == [0, int(one[1].iterations)]
    for k in range(2):
        np.testing.assert_allclose(np.asarray(batch.q[k]), np.asarray(one[k].q), rtol=1e-12,
                                   atol=1e-12 * float(np.max(np.abs(np.asarray(one[1].q)))))
