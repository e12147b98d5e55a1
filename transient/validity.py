"""Physical and numerical validity of a scenario (issue 6.2), checked before a run.

Errors (ValueError, one line naming the keys): the scaled groups overflow
(`check_scaled`), the discretisation is too large (`check_size`), the travel leaves
the grid (`check_grid`). Warnings (one line each, with numbers): `check_scaled`
(contact not small against R) and `validity_warnings` (contact under-resolved,
time step over a cell, layer not thin, penetration beyond small strain, contact
outgrowing the active window). The thresholds (module constants) are this
project's choices, stated where they are defined.

Conventions: SI, fixed (base) frame X, cylinder centre X_c(t) with X_c(0) = 0
(MODEL.md section 2); contact half-widths a are estimated from the steady solution
(`steady.solve_normal`, paper eqs. 2.1-2.4) or, at rest, from Hertz/Winkler
(MODEL.md 5.1, 5.3), exactly as `transient.model` sizes the grid.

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

__all__ = [
    "validity_warnings",
    "check_grid",
    "check_size",
    "check_scaled",
    "window_index_range",
    "dwell_time_s",
    "MIN_CONTACT_CELLS",
    "H_OVER_A_MAX",
    "STRAIN_MAX",
    "MAX_WINDOW_CELLS",
    "MAX_GRID_CELLS",
    "HERTZ_A_OVER_R_MAX",
]

MIN_CONTACT_CELLS = 8.0  # fewest cells across a contact width 2a (numerics' lower bound)
H_OVER_A_MAX = 0.5       # thin-layer (Winkler) model: h small against a
STRAIN_MAX = 0.1         # small-strain layer: penetration v3 over thickness h
MAX_WINDOW_CELLS = 8192  # the window's two dense (n_win, n_win) float64 operators: 1 GiB
MAX_GRID_CELLS = 20_000_000  # each per-cell state array: 160 MB
HERTZ_A_OVER_R_MAX = 0.1  # line contact: half-width small against the radius


def _fmt(x: float) -> str:
    return f"{x:.3g}"


def window_index_range(position_range_m: tuple[float, float], x0_m: float, dx_m: float,
                       n_win: int) -> tuple[int, int]:
    """First cell index i0 of the active window at the lowest and highest centre
    positions of the run, as `transient.stepper.step` places it:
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
    """Check the scaled (MODEL.md section 3) quantities the simulator computes with;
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
    from .layer import layer_rates  # a general law: its Maxwell-like stand-ins

    for k, v in layer_rates(pr).items():
        if not (math.isfinite(v) and v >= 0):
            unit = "" if k in ("C", "C1") else " 1/s"
            raise ValueError(
                f"layer: the scaled layer constant {k} = {v:.3g}{unit} (MODEL.md section 3: "
                "C = h pi E*/(2 R lambda), k = h pi E*/(2 R eta)) must be a finite float >= 0; "
                "the layer's moduli or viscosities are out of a physical range")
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


def dwell_time_s(scenario, half_width_m: float, n_samples: int = 1500) -> float:
    """The longest pressure-weighted time a base point spends under the contact [s]:
    max over X of int (1 - (X_c(t) - X)^2/a^2)_+ dt, a = half_width_m, i.e. the
    time under the contact weighted by a parabolic (Winkler, MODEL.md 5.3) pressure
    profile relative to its peak. At rest it is the time at rest; for one pass at
    constant V it is (4/3) a/V. X_c(t) is sampled at n_samples times (plus the table
    times), X at up to 400 of the sampled positions.

    Why weighted: the normal dashpot creeps as dz_n/dt = k_n P (eq. 1.7, scaled), so a
    point creeps by k_n P_peak times this time: the contact there is the static one
    with the compliance C + k_n * dwell (`transient.model._creep_half_width`)."""
    t = np.union1d(np.linspace(0.0, scenario.t_end, n_samples), scenario.time_s)
    X = scenario.position_at(t)
    wt = np.zeros_like(t)  # trapezoid weights
    dt = np.diff(t)
    wt[:-1] += 0.5 * dt
    wt[1:] += 0.5 * dt
    best = 0.0
    for Xp in X[:: max(1, len(X) // 400)]:
        u = 1.0 - ((X - Xp) / half_width_m) ** 2
        best = max(best, float(np.sum(wt * np.maximum(u, 0.0))))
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
    `transient.model.build_model`. Raises ValueError (naming the travel) when the
    travel leaves the grid (`check_grid`) or the grid is too large (`check_size`).
    Warnings, in order:

    - contact narrower than MIN_CONTACT_CELLS cells at a table entry with load > 0
      (2a / dx, the steady estimate at that entry's load and speed);
    - the time step moves the cylinder more than a cell: peak |V| dt / dx > 1;
    - the layer is not thin against the contact: h / a > H_OVER_A_MAX, with a the
      smallest contact half-width at a loaded table entry;
    - layer penetration beyond small strain: v3 / h > STRAIN_MAX, v3 the steady
      Delta_max R at the peak load and speed (MODEL.md 3), and at rest the Winkler
      penetration a^2/(2R) with the compliance grown over the time at rest (an
      upper bound: the bodies' elasticity widens the contact and lowers p);
    - the contact may grow beyond the active window: the static contact (elastic
      bodies, compliance C + k_n * dwell, `steady.solve_normal` with K = 0) with the
      creep over the longest pressure-weighted dwell (`dwell_time_s`) is wider than
      half the window.
    """
    from steady import solve_normal

    from .layer import creep_compliance, layer_rates

    pr = scenario.problem
    R, Fs = pr.radius_m, pr.force_scale_N_per_m
    rates = layer_rates(pr)
    law_n = pr.scaled_layer()[0] if pr.layer is not None else None
    J = lambda t: (rates["C"] + rates["k_n"] * t if pr.is_maxwell else creep_compliance(law_n, t))
    x0_m = float(model.x0) * R
    check_size(scenario, disc)
    check_grid(scenario.position_range_m, x0_m, disc.dx_m, disc.n_grid, disc.n_win)
    out: list[str] = []
    dx = disc.dx_m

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
    if h / a_min > H_OVER_A_MAX:
        out.append(f"layer not thin against the contact (the Winkler layer model, eq. 1.7, "
                   f"needs h << a): h = {_fmt(h)} m, smallest contact half-width a = "
                   f"{_fmt(a_min)} m at t = {_fmt(t_min)} s, h/a = {h / a_min:.3g} > "
                   f"{H_OVER_A_MAX:g}")

    W_pk, V_pk = scenario.peak_load / Fs, scenario.peak_speed
    v3 = 0.0
    where = ""
    if V_pk > 0 and pr.is_maxwell and (rates["C"] > 0 or rates["k_n"] > 0):
        try:
            sol = solve_normal(rates["k_n"] * R / V_pk, rates["C"], W_pk)
            v3, where = sol.delta_max * R, f"steady rolling at {_fmt(V_pk)} m/s"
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
