"""Physical and numerical validity of a scenario (issue 6.2), checked before a run.

Errors (ValueError, one line naming the keys): the scaled groups overflow
(`check_scaled`), the discretisation is too large (`check_size`), the travel leaves
the grid (`check_grid`). Warnings (one line each, with numbers): `check_scaled`
(contact not small against R) and `validity_warnings` (contact under-resolved,
time step over a cell, layer not thin, penetration beyond small strain, contact
outgrowing the active window). The thresholds (module constants) are this
project's choices, stated where they are defined.

Conventions: SI, fixed (base) frame X, cylinder centre X_c(t) with X_c(0) = 0
(docs/model.md section 2); contact half-widths a are estimated from the steady solution
(`steady.solve_normal`, paper eqs. 2.1-2.4) or, at rest, from Hertz/Winkler
(docs/model.md 5.1, 5.3), exactly as `transient.model` sizes the grid.

Which thickness condition is physical. The layer enters the model only through its
Winkler compliance (paper eq. 1.7: p = (lambda_n/h) (v3 - z_n)); the model is the
thin-layer limit and holds when h is small against the contact half-width a.
That is the warning `h / a > H_OVER_A_MAX`. A grid cell smaller than h (dx < h) is
not a defect: the simulator converges to the Winkler model's solution as dx -> 0,
and the grid never needs to resolve h itself (h has no length role in the
discrete equations); dx < h only means that the grid resolves scales at which the
thin-layer model is no longer the physics, which the h/a warning already covers.
So no warning compares dx with h.

The `transient.model` helpers (which load JAX) are imported inside the functions;
the model object is read for its grid numbers only.
"""

from __future__ import annotations

import math

import numpy as np

from steady import reference as ref
# the model's own limits, kept where the model is (line contact a/R, thin layer h/a,
# small strain v3/h)
from steady.params import A_OVER_R_MAX as HERTZ_A_OVER_R_MAX
from steady.params import H_OVER_A_MAX, STRAIN_MAX, check_groups

__all__ = [
    "validity_warnings",
    "check_grid",
    "check_size",
    "check_scaled",
    "window_index_range",
    "dwell_time_s",
    "MIN_CONTACT_CELLS",
    "STEADY_WIDTHS_MIN",
    "H_OVER_A_MAX",
    "STRAIN_MAX",
    "MAX_WINDOW_CELLS",
    "MAX_GRID_CELLS",
    "HERTZ_A_OVER_R_MAX",
]

MIN_CONTACT_CELLS = 8.0  # fewest cells across a contact width 2a (numerics' lower bound)
STEADY_WIDTHS_MIN = 1.0  # contact widths rolled in the last constant stretch, below which
                         # its end is no steady state (the bundled start-up settles to
                         # 1e-4 in ~10; docs/transient.md)
MAX_WINDOW_CELLS = 8192  # the window's two dense (n_win, n_win) float64 operators: 1 GiB
MAX_GRID_CELLS = 20_000_000  # each per-cell state array: 160 MB


def _fmt(x: float) -> str:
    return f"{x:.3g}"


def window_index_range(position_range_m: tuple[float, float], x0_m: float, dx_m: float,
                       n_win: int) -> tuple[int, int]:
    """First cell index i0 of the active window at the lowest and highest centre
    positions of the run, as `transient.core.stepper.step` places it:
    i0 = round((X_c - x0)/dx) - n_win // 2 (monotone in X_c, so the extremes suffice).
    position_range_m: (min, max) of X_c [m]; x0_m: first cell centre [m]; dx_m [m]."""
    lo, hi = position_range_m
    f = lambda X: int(round((X - x0_m) / dx_m)) - n_win // 2
    return f(lo), f(hi)


def check_grid(position_range_m: tuple[float, float], x0_m: float, dx_m: float,
               n_grid: int, n_win: int) -> None:
    """Raise ValueError if the active window would leave the grid anywhere on the
    run's travel (the window spans cells i0 .. i0 + n_win - 1 of 0 .. n_grid - 1).

    `transient.model.build_model` sizes the grid from the travel, so this holds by
    construction; it is checked because a violation would clip the window silently
    (the step reports failure code 5 only when it gets there, after hours)."""
    i_lo, i_hi = window_index_range(position_range_m, x0_m, dx_m, n_win)
    lo, hi = position_range_m
    x_end = x0_m + (n_grid - 1) * dx_m
    if i_lo < 0:
        raise ValueError(
            f"motion: the travel leaves the grid at its low end: the centre reaches X_c = "
            f"{_fmt(lo)} m, where the active window ({n_win} cells of {_fmt(dx_m)} m) needs "
            f"{-i_lo} cells below the grid's first cell at {_fmt(x0_m)} m")
    if i_hi + n_win > n_grid:
        raise ValueError(
            f"motion: the travel leaves the grid at its high end: the centre reaches X_c = "
            f"{_fmt(hi)} m, where the active window ({n_win} cells of {_fmt(dx_m)} m) needs "
            f"{i_hi + n_win - n_grid} cells beyond the grid's last cell at {_fmt(x_end)} m")


def check_scaled(scenario) -> list[str]:
    """Check the scaled (docs/model.md section 3) quantities the simulator computes with;
    raise ValueError when one is not a finite positive float (extreme but individually
    valid inputs, e.g. E = 5e-324 Pa, overflow the groups), else return warnings:
    the Hertz half-width at the peak load, a/R = sqrt(2W), above HERTZ_A_OVER_R_MAX
    (the parabolic profile x^2/(2R) and the half-plane kernels assume a << R)."""
    pr = scenario.problem
    E, Fs = pr.E_star, pr.force_scale_N_per_m
    W = scenario.peak_load / Fs if math.isfinite(Fs) and Fs > 0 else math.inf
    if not (math.isfinite(E) and E > 0 and math.isfinite(W) and W > 0):
        raise ValueError(
            f"cylinder, base: the effective modulus E* = {E:.3g} Pa and the radius "
            f"{pr.radius_m:.3g} m give the scaled peak load W = 2w/(pi R E*) = {W:.3g} for "
            f"w = {scenario.peak_load:.3g} N/m; it must be a finite float > 0 (use moduli and "
            "loads in a physical range)")
    from .core.layer import layer_rates  # a general law: its Maxwell-like stand-ins

    check_groups(pr, layer_rates(pr))   # each named by its scenario key (was "k_n = inf")
    a_R = ref.hertz_half_width(W)
    out = []
    if a_R > HERTZ_A_OVER_R_MAX:
        out.append(f"contact not small against the radius: at the peak load "
                   f"{scenario.peak_load:.3g} N/m the Hertz half-width is a = {a_R:.3g} R "
                   f"(> {HERTZ_A_OVER_R_MAX:g} R); the line-contact model assumes a << R")
    return out


def check_size(scenario, disc=None) -> None:
    """Raise ValueError when the discretisation is too large to build or hold.

    Without ``disc`` (before `build_model`, which allocates the window's dense
    operators): the window has at least window_contact_widths x cells_per_contact
    cells, which must not exceed MAX_WINDOW_CELLS. With ``disc`` (after): the
    actual n_win and n_grid against MAX_WINDOW_CELLS and MAX_GRID_CELLS."""
    num = scenario.numerics
    n_win = (math.ceil(num.window_contact_widths * num.cells_per_contact) if disc is None
             else disc.n_win)
    if n_win > MAX_WINDOW_CELLS:
        raise ValueError(
            f"numerics: the active window would have {'at least ' if disc is None else ''}"
            f"{n_win} cells (window_contact_widths = {num.window_contact_widths:g} x "
            f"cells_per_contact = {num.cells_per_contact} contact cells); its two dense "
            f"operators would need {2 * 8 * n_win**2 / 2**30:.3g} GiB; the allowed maximum is "
            f"{MAX_WINDOW_CELLS} cells: lower numerics.cells_per_contact or window_contact_widths")
    if disc is not None and disc.n_grid > MAX_GRID_CELLS:
        raise ValueError(
            f"motion: the travel ({_fmt(scenario.position_range_m[0])} m to "
            f"{_fmt(scenario.position_range_m[1])} m) needs a grid of {disc.n_grid} cells of "
            f"{_fmt(disc.dx_m)} m; the allowed maximum is {MAX_GRID_CELLS} cells: shorten the "
            "travel or lower numerics.cells_per_contact")


def _segments(scenario):
    """Per table segment i: (t_i, dt_i, X_i, V_i, alpha_i) with X_c(t_i + tau) =
    X_i + V_i tau + alpha_i tau^2 / 2 on 0 <= tau <= dt_i (piecewise-linear V)."""
    T = np.asarray(scenario.time_s, float)
    V = np.asarray(scenario.velocity_m_per_s, float)
    dt = np.diff(T)
    X = scenario.position_at(T)
    return T[:-1], dt, X[:-1], V[:-1], (V[1:] - V[:-1]) / dt


def _quadratic_roots(c0: float, c1: float, c2: float) -> list[float]:
    """Real roots of c0 + c1 x + c2 x^2 (the cancellation-free formula)."""
    if c2 == 0:
        return [-c0 / c1] if c1 != 0 else []
    d = c1 * c1 - 4 * c2 * c0
    if d < 0:
        return []
    q = -0.5 * (c1 + math.copysign(math.sqrt(d), c1))
    return [q / c2] + ([c0 / q] if q != 0 else [])


def _weighted_time(segs, X: float, a: float) -> float:
    """int (1 - (X_c(t) - X)^2/a^2)_+ dt [s] over the run, exactly: on each segment
    X_c is quadratic in time, the integrand is a quartic between the times where
    X_c - X = +-a (the roots of quadratics); each piece is integrated analytically,
    expanded about its own middle (no cancellation for long runs)."""
    total = 0.0
    for _t0, dt, X0, V0, al in zip(*segs):
        d0 = X0 - X
        ext = [0.0, dt] + ([-V0 / al] if al != 0 and 0 < -V0 / al < dt else [])
        yv = [(d0 + V0 * s + 0.5 * al * s * s) / a for s in ext]
        if min(yv) > 1 or max(yv) < -1:  # the centre stays a away over the segment
            continue
        cuts = {0.0, dt}
        for sg in (-1.0, 1.0):
            cuts.update(r for r in _quadratic_roots(d0 + sg * a, V0, 0.5 * al) if 0 < r < dt)
        cuts = sorted(cuts)
        for lo, hi in zip(cuts[:-1], cuts[1:]):
            m, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
            # y(m + s) = y0 + y1 s + y2 s^2 about the middle m, s in [-h, h]
            y0 = (d0 + V0 * m + 0.5 * al * m * m) / a
            y1 = (V0 + al * m) / a
            y2 = 0.5 * al / a
            if 1 - y0 * y0 <= 0:
                continue
            # int_{-h}^{h} (1 - y^2) ds: odd powers vanish
            total += (2 * h * (1 - y0 * y0) - (2 * y0 * y2 + y1 * y1) * 2 * h**3 / 3
                      - y2 * y2 * 2 * h**5 / 5)
    return total


def dwell_time_s(scenario, half_width_m: float) -> float:
    """The longest pressure-weighted time a base point spends under the contact [s]:
    max over X of F(X) = int (1 - (X_c(t) - X)^2/a^2)_+ dt, a = half_width_m, i.e. the
    time under the contact weighted by a parabolic (Winkler, docs/model.md 5.3)
    pressure profile relative to its peak. At rest it is the time at rest; for one
    pass at constant V it is (4/3) a/V.

    Exact for the piecewise-linear V(t) of the motion table: F(X) is integrated
    analytically (`_weighted_time`: X_c(t) is quadratic on each segment), and the
    maximum over X is searched from the candidates where the centre lingers (the
    positions at the table times, where V = 0 inside a segment, and each segment's
    middle), each refined by a golden-section maximisation over X within a of it
    (`_golden_max`, to 1e-9 a; numpy only: `viscoroll run` need not load
    scipy.optimize, 0.5 s of imports). No sampling of the motion: the result does not
    depend on the run's length.

    Why weighted: the normal dashpot creeps as dz_n/dt = k_n P (eq. 1.7, scaled), so a
    point creeps by k_n P_peak times this time: the contact there is the static one
    with the compliance C + k_n * dwell (`transient.model._creep_half_width`)."""
    a = float(half_width_m)
    segs = _segments(scenario)
    t0, dt, X0, V0, al = segs
    tau = [np.zeros_like(dt), dt, 0.5 * dt]
    with np.errstate(divide="ignore", invalid="ignore"):
        ts = np.where(al != 0, -V0 / al, -1.0)
    tau.append(np.where((ts > 0) & (ts < dt), ts, 0.5 * dt))
    cand = np.unique(np.concatenate([X0 + V0 * s + 0.5 * al * s * s for s in tau]))
    F = lambda X: _weighted_time(segs, float(X), a)
    vals = np.array([F(X) for X in cand])
    best = float(vals.max(initial=0.0))
    for i in np.argsort(vals)[::-1][:8]:  # refine the best few candidates
        best = max(best, _golden_max(F, cand[i] - a, cand[i] + a, 1e-9 * a))
    return best


def _golden_max(f, lo: float, hi: float, xtol: float) -> float:
    """The largest value of f found by a golden-section search for a maximum on
    [lo, hi] (a local maximum where f is not unimodal there), to an interval xtol."""
    g = 0.5 * (math.sqrt(5.0) - 1.0)
    x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
    f1, f2 = f(x1), f(x2)
    best = max(f1, f2, f(lo), f(hi))
    while hi - lo > xtol:
        if f1 >= f2:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - g * (hi - lo)
            f1 = f(x1)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + g * (hi - lo)
            f2 = f(x2)
        best = max(best, f1, f2)
    return best


def _half_width(problem, W: float, V: float) -> float:
    """Contact half-width over R at scaled load W and speed V [m/s] (as build_model)."""
    from .model import _steady_half_width, estimate_half_width

    try:
        return _steady_half_width(problem, W, V, True)
    except RuntimeError:  # steady.solve_normal: no convergence (extreme K)
        return estimate_half_width(problem, W)


def validity_warnings(scenario, model, disc) -> list[str]:
    """Warnings (one line each, with numbers) for a discretised scenario.

    scenario: `transient.scenario.Scenario`; model, disc: from
    `transient.model.build_model` (disc its `transient.model.Grid`, whose numbers are
    checked). Raises ValueError (naming the travel) when the
    travel leaves the grid (`check_grid`) or the grid is too large (`check_size`).
    Warnings, in order:

    - the contact with the layer (the larger of the grid's estimates, steady and
      with creep at rest) is not small against R: a/R > HERTZ_A_OVER_R_MAX while the
      bare Hertz width is (else `check_scaled` has warned already);
    - contact narrower than MIN_CONTACT_CELLS cells at a table entry with load > 0
      (2a / dx, the steady estimate at that entry's load and speed);
    - the time step moves the cylinder more than a cell: peak |V| dt / dx > 1;
    - the layer is not thin against the contact: h / a > H_OVER_A_MAX, with a the
      smallest contact half-width at a loaded table entry;
    - layer penetration beyond small strain: v3 / h > STRAIN_MAX, v3 the steady
      Delta_max R at the peak load and speed (docs/model.md 3; `steady.operating`, either
      layer law), and at rest the Winkler
      penetration a^2/(2R) with the compliance grown over the time at rest (an
      upper bound: the bodies' elasticity widens the contact and lowers p);
    - the contact may grow beyond the active window: the static contact (elastic
      bodies, compliance C + k_n * dwell, `steady.solve_normal` with K = 0) with the
      creep over the longest pressure-weighted dwell (`dwell_time_s`) is wider than
      half the window.
    """
    from steady.operating import operating_point

    from .core.layer import creep_compliance, layer_rates

    pr = scenario.problem
    R, Fs = pr.radius_m, pr.force_scale_N_per_m
    rates = layer_rates(pr)
    law_n = pr.scaled_layer()[0] if pr.layer is not None else None
    J = lambda t: (rates["C"] + rates["k_n"] * t if pr.is_maxwell else creep_compliance(law_n, t))
    check_size(scenario, disc)
    check_grid(scenario.position_range_m, disc.x0_m, disc.dx_m, disc.n_grid, disc.n_win)
    out: list[str] = []
    dx = disc.dx_m

    # the contact with the layer against the radius (check_scaled has the bare Hertz
    # width; a soft layer, e.g. a modulus in the wrong unit, widens it far beyond)
    W_peak = scenario.peak_load / Fs
    a_lay = max(disc.a_est_m, disc.a_max_m)
    if (a_lay / R > HERTZ_A_OVER_R_MAX
            and ref.hertz_half_width(W_peak) <= HERTZ_A_OVER_R_MAX):
        out.append(f"contact not small against the radius: at the peak load "
                   f"{scenario.peak_load:.3g} N/m the estimated contact half-width with the "
                   f"layer is a = {_fmt(a_lay)} m = {a_lay / R:.3g} R (> {HERTZ_A_OVER_R_MAX:g} R; "
                   f"bare Hertz: {ref.hertz_half_width(W_peak):.3g} R); the line-contact model "
                   "assumes a << R: check the layer's moduli and thickness (SI: Pa, m)")

    # contact widths at the loaded table entries (unique load, speed pairs)
    w_tab = np.asarray(scenario.normal_load_N_per_m, float)
    V_tab = np.abs(np.asarray(scenario.velocity_m_per_s, float))
    a_at = {}
    for i in np.flatnonzero(w_tab > 0):
        key = (float(w_tab[i]), float(V_tab[i]))
        if key not in a_at:
            a_at[key] = (_half_width(pr, key[0] / Fs, key[1]) * R, float(scenario.time_s[i]))
    a_min, t_min = min(a_at.values())
    cells = 2 * a_min / dx
    if cells < MIN_CONTACT_CELLS:
        out.append(f"contact narrower than the grid resolves: at t = {_fmt(t_min)} s the "
                   f"estimated contact width 2a = {_fmt(2 * a_min)} m spans {cells:.2g} cells "
                   f"of {_fmt(dx)} m (< {MIN_CONTACT_CELLS:g}); the grid is sized for the "
                   "peak load: raise numerics.cells_per_contact")

    # a table segment shorter than a step: its change falls inside one step (a slow roll
    # sets a long step from the peak speed: a 5 ms load ramp inside a 48 ms step, silently,
    # for a new user)
    seg = np.diff(np.asarray(scenario.time_s, float))
    if seg.size and disc.dt_s > seg.min() * (1 + 1e-9):
        i = int(np.argmin(seg))
        out.append(f"time step longer than a segment of the motion table: dt = "
                   f"{_fmt(disc.dt_s)} s against {_fmt(seg[i])} s from t = "
                   f"{_fmt(scenario.time_s[i])} s to {_fmt(scenario.time_s[i + 1])} s (the "
                   "change falls inside one step); set numerics.dt_s to at most the segment")
    # the last constant stretch (where the closing check compares with steady) against
    # the distance a start-up needs to settle (a few contact widths)
    from .check import last_steady_stretch

    try:
        t0, t1 = last_steady_stretch(scenario)
    except ValueError:
        t0 = t1 = None
    if t0 is not None:
        m = scenario.motion_at(t1)
        a_end = _half_width(pr, float(m["normal_load_N_per_m"]) / Fs,
                            abs(float(m["velocity_m_per_s"]))) * R
        widths = abs(float(m["velocity_m_per_s"])) * (t1 - t0) / (2 * a_end) if a_end > 0 else math.inf
        if widths < STEADY_WIDTHS_MIN:
            out.append(f"the last constant stretch rolls {widths:.2g} contact widths (t = "
                       f"{_fmt(t0)} to {_fmt(t1)} s at {_fmt(abs(float(m['velocity_m_per_s'])))} m/s, "
                       f"2a = {_fmt(2 * a_end)} m): too short to reach steady state (a start-up "
                       f"needs a few, < {STEADY_WIDTHS_MIN:g} warned); the closing comparison "
                       "with steady will show the difference: lengthen the last stretch")

    cells_per_step = scenario.peak_speed * disc.dt_s / dx
    if cells_per_step > 1.0 * (1 + 1e-9):
        out.append(f"time step moves the cylinder more than a cell: peak |V| dt = "
                   f"{_fmt(scenario.peak_speed)} m/s x {_fmt(disc.dt_s)} s = "
                   f"{_fmt(scenario.peak_speed * disc.dt_s)} m = {cells_per_step:.3g} cells of "
                   f"{_fmt(dx)} m; lower numerics.dt_s or numerics.cells_per_step to <= 1")

    lay = pr.layer
    if lay is None:
        return out
    h = lay.thickness_m
    if a_min > 0 and h / a_min > H_OVER_A_MAX:  # (a_min = 0: no contact to compare with)
        out.append(f"layer not thin against the contact (the Winkler layer model, eq. 1.7, "
                   f"needs h << a): h = {_fmt(h)} m, smallest contact half-width a = "
                   f"{_fmt(a_min)} m at t = {_fmt(t_min)} s, h/a = {h / a_min:.3g} > "
                   f"{H_OVER_A_MAX:g}")

    W_pk, V_pk = scenario.peak_load / Fs, scenario.peak_speed
    v3 = 0.0
    where = ""
    if V_pk > 0 and pr.layer is not None and (rates["C"] > 0 or rates["k_n"] > 0):
        try:  # the steady Delta_max (steady.operating: either layer law)
            op = operating_point(pr, V_pk, scenario.peak_load, shear=False)
            v3, where = op.delta_max * R, f"steady rolling at {_fmt(V_pk)} m/s"
        except (ValueError, ArithmeticError, RuntimeError, np.linalg.LinAlgError):
            pass
    from .model import _rest_time_s

    rest = _rest_time_s(scenario.time_s, scenario.velocity_m_per_s)
    C_rest = J(rest)
    if C_rest > 0 and (rest > 0 or V_pk == 0):
        a_w = ref.winkler_half_width(C_rest, W_pk)
        v3_rest = 0.5 * a_w * a_w * R
        if v3_rest > v3:
            v3, where = v3_rest, f"at rest for {_fmt(rest)} s (rigid-body Winkler bound)"
    if v3 / h > STRAIN_MAX:
        out.append(f"layer penetration beyond small strain: v3 = {_fmt(v3)} m at the peak "
                   f"load {_fmt(scenario.peak_load)} N/m, {where}, is v3/h = {v3 / h:.3g} of "
                   f"the thickness h = {_fmt(h)} m (> {STRAIN_MAX:g}); the linear layer "
                   "(eq. 1.7) assumes small strain")

    if J(scenario.t_end) > J(0.0):  # the layer creeps
        from .model import _creep_half_width

        a_est = disc.a_est_m
        dwell = dwell_time_s(scenario, a_est)
        try:
            a_dw = _creep_half_width(pr, W_pk, dwell, True) * R
        except RuntimeError:  # steady.solve_normal: no convergence
            a_dw = ref.winkler_half_width(J(dwell), W_pk) * R
        half_win = 0.5 * disc.n_win * dx
        if a_dw > half_win:
            out.append(f"the contact may outgrow the active window: a base point stays under "
                       f"the contact for up to {_fmt(dwell)} s (pressure-weighted); the static "
                       f"contact with the creep over that time has the half-width "
                       f"{_fmt(a_dw)} m > half the window {_fmt(half_win)} m ({disc.n_win} "
                       "cells); raise numerics.window_contact_widths")
    return out
