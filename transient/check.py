"""Checking a transient run against the steady (moving-frame) solution of `steady`.

The comparison state is the end of the run's last stretch of constant speed, load and
tangential control (the last table segment where all are constant). Quantities
(docs/model.md section 3): D = (b + a)/(2R) and L = (b - a)/(a + b) from the contact
edges; Delta_max = max v3/R with v3 = C R P + z_n (the layer's penetration,
`steady.operating.layer_penetration`; for a general layer law C is its instantaneous
compliance and z_n the compression beyond it); mu_R = M/W from the moment (paper eqs.
4.1-4.2); the pressure profile in the moving frame (relative L2 difference on the
grid); and, with a shear layer or friction, T (creepage control) or delta (force
control). The steady side is `steady.operating.operating_point` at the stretch's speed,
load and control: the paper's Maxwell layer or a general (Prony) law alike.
Numpy only: no JAX needed to check a file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from steady.operating import (layer_compliance, max_layer_penetration, operating_point,
                              rolling_friction)

__all__ = ["check_run", "check_result", "CheckReport", "last_steady_stretch", "TOLERANCES"]


#: Tolerances of the judged errors (this project's choices, for the default resolution
#: numerics.cells_per_contact = 64 at the end of a stretch of >= 5 contact widths):
#: quantity -> (tolerance, natural scale). The error of a quantity is
#: |transient - steady| / max(|steady|, scale): relative where the steady value is
#: not small against the scale, absolute in units of the scale where it is (about
#: zero: e.g. mu_R of an elastic layer or of bare bodies, T of free rolling). Scales
#: (scaled units, docs/model.md section 3): L is a fraction of the half-width (scale
#: 1); Delta_max has the rigid approach of the contact D^2/2; mu_R = M/W is a moment
#: arm over R, scale D; T has the friction bound mu W (W without friction); the
#: creepage has Carter's full-sliding creepage mu D. D and the pressure profile's
#: L2 difference are relative (scale 0).
TOLERANCES = {
    "D": 0.005,
    "L": 0.005,
    "delta_max": 0.01,
    "mu_R": 0.01,
    "pressure_L2": 0.02,
    "T": 0.02,
    "creepage": 0.02,
}

#: Table labels: Delta_max (layer penetration) and the creepage are both "delta" in
#: the paper; the labels keep them apart.
LABELS = {
    "D": "D, contact half-length (a+b)/2R",
    "L": "L, contact shift (b-a)/(a+b)",
    "delta_max": "Delta_max, layer penetration v3/R",
    "mu_R": "mu_R, rolling friction M/W",
    "pressure_L2": "pressure profile, L2 rel. diff.",
    "T": "T, tangential force Q/(pi R E*/2)",
    "creepage": "creepage (V - omega R)/V",
}


@dataclass(frozen=True)
class CheckReport:
    """Transient vs steady at the end of the last steady stretch, with a tolerance and
    a pass/fail per figure (`TOLERANCES`).

    values: dict of the compared quantities q, both sides (``<q>_transient``,
    ``<q>_steady``), the judged error ``<q>_err`` (module `TOLERANCES`: relative, or
    absolute in units of the natural scale where the steady value is about zero), its
    tolerance ``<q>_tol`` and ``<q>_pass`` (bool); ``passed`` (all figures pass).
    Kept for the tools that read them: ``D_rel``, ``L_abs``, ``delta_max_rel``,
    ``mu_R_rel``, ``pressure_L2_rel`` and ``T_rel`` (the plain relative differences;
    None where the steady value is about zero, < 1e-9 of its scale), ``mu_R_abs``,
    ``T_abs``, and, deprecated (use ``creepage_*``), ``delta_transient``,
    ``delta_steady``, ``delta_abs``: the creepage, not Delta_max. q is one of D, L,
    delta_max, mu_R, pressure_L2 and T (creepage control) or creepage (force
    control). ``notes``: what was skipped and why.
    """

    values: dict
    notes: tuple

    @property
    def figures(self) -> list[str]:
        """The judged quantities, in table order."""
        return [q for q in TOLERANCES if f"{q}_pass" in self.values]

    @property
    def passed(self) -> bool:
        """Whether every judged figure is within its tolerance."""
        return bool(self.values.get("passed", True))

    def to_json(self) -> dict:
        """The values (NaN as None) and the notes, for `json.dumps`."""
        clean = lambda v: None if isinstance(v, float) and not math.isfinite(v) else v
        return {**{k: clean(v) for k, v in self.values.items()}, "notes": list(self.notes)}

    def table(self) -> str:
        """Readable text table: one row per figure, then the verdict and the notes."""
        v = self.values
        rows = [f"{'':34s} {'transient':>12s} {'steady':>12s} {'error':>9s} {'tol':>7s}  result"]
        for q in self.figures:
            t = v.get(f"{q}_transient", math.nan)
            st = f"{v[f'{q}_steady']: 12.6g}" if f"{q}_steady" in v else f"{'-':>12s}"
            ok = "pass" if v[f"{q}_pass"] else "FAIL"
            rows.append(f"{LABELS[q]:34s} {t: 12.6g} {st} {v[f'{q}_err']:9.2e} "
                        f"{v[f'{q}_tol']:7.2g}  {ok}")
        failed = [q for q in self.figures if not v[f"{q}_pass"]]
        rows.append("all figures within tolerance" if not failed
                    else f"FAILED: {', '.join(failed)} beyond tolerance")
        rows.append("  error = |transient - steady| / max(|steady|, scale) (docs/formats.md)")
        return "\n".join(rows + [f"  note: {n}" for n in self.notes])


def _judge(vals: dict, q: str, t: float, s: float, scale: float) -> None:
    """Add the figure q: both sides, the error relative to max(|s|, scale), tolerance
    and pass (a NaN error fails)."""
    err = abs(t - s) / max(abs(s), scale) if max(abs(s), scale) > 0 else abs(t - s)
    vals[f"{q}_transient"], vals[f"{q}_steady"] = t, s
    vals[f"{q}_err"], vals[f"{q}_tol"] = float(err), TOLERANCES[q]
    vals[f"{q}_pass"] = bool(err <= TOLERANCES[q])


def _rel(t: float, s: float, scale: float):
    """t/s - 1, or None where s is about zero (|s| <= 1e-9 scale, or s = 0)."""
    return t / s - 1.0 if abs(s) > 1e-9 * scale and s != 0 else None


def last_steady_stretch(scenario) -> tuple[float, float]:
    """(t_start, t_end) [s] of the last table segment over which speed, load and the
    tangential control are all constant; raises ValueError when there is none."""
    t = scenario.time_s
    tang = (scenario.tangential_force_N_per_m if scenario.tangential_force_N_per_m is not None
            else scenario.slip_velocity_m_per_s)
    const = lambda a: a[1:] == a[:-1]
    ok = const(scenario.velocity_m_per_s) & const(scenario.normal_load_N_per_m) & const(tang)
    ok &= scenario.velocity_m_per_s[1:] != 0
    idx = np.nonzero(ok)[0]
    if idx.size == 0:
        raise ValueError("check: the scenario has no stretch of constant, non-zero speed, "
                         "constant load and constant tangential control to compare with steady")
    i = idx[-1]
    j = i
    while j - 1 >= 0 and ok[j - 1]:
        j -= 1
    return float(t[j]), float(t[i + 1])


def _compare(scenario, series: dict, x_m, field_time_s, fields, *, n_avg: int = 8) -> CheckReport:
    p = scenario.problem
    R, Fs, Ms, Ss = p.radius_m, p.force_scale_N_per_m, p.moment_scale_N, p.stress_scale_Pa
    t0, t1 = last_steady_stretch(scenario)
    tt = series["time_s"]
    if tt.size == 0 or tt[-1] < t1 * (1 - 1e-9):
        raise ValueError(f"check: the run ends at t = {tt[-1] if tt.size else 0:.6g} s, before the end "
                         f"of its last steady stretch ({t1:.6g} s): incomplete run?")
    # the state at the end of the stretch (the run may go on: braking, dwell, ...)
    end = int(np.searchsorted(tt, t1 * (1 + 1e-12) + 1e-15, side="right"))
    series = {k: v[:end] for k, v in series.items()}
    fi = int(np.searchsorted(field_time_s, t1 * (1 + 1e-12) + 1e-15, side="right")) - 1
    if fi < 0 or field_time_s[fi] < t0:
        raise ValueError(f"check: no field snapshot inside the last steady stretch ({t0:.6g} s to "
                         f"{t1:.6g} s): lower output.field_interval_s")
    t_field = float(field_time_s[fi])
    m = scenario.motion_at(t1)
    V, w = float(m["velocity_m_per_s"]), float(m["normal_load_N_per_m"])
    sgn = 1.0 if V > 0 else -1.0
    force = scenario.tangential_force_N_per_m is not None
    notes = []
    # the steady reference (steady.operating: the paper's frame, mirrored for V < 0; a
    # general layer law through the general-law solvers); a failed shear solve leaves
    # the shear out of the comparison (T = 0 in mu_R, as free rolling)
    ctrl = ({"tangential_force_N_per_m": float(m["tangential_force_N_per_m"])} if force
            else {"slip_velocity_m_per_s": float(m["slip_velocity_m_per_s"])})
    shear_ok = p.friction_coefficient > 0
    try:
        op = operating_point(p, V, w, **ctrl)
    except (ValueError, RuntimeError) as exc:
        if not shear_ok:
            raise
        notes.append(f"shear not compared: {exc}")
        op, shear_ok = operating_point(p, V, w, shear=False), False
    sel = slice(-n_avg, None)
    avg = lambda name: float(np.mean(series[name][sel]))
    # edges relative to the centre, mirrored for motion in -x (moving frame of the paper)
    cl, cr = avg("contact_left_m") / R, avg("contact_right_m") / R
    if sgn < 0:
        cl, cr = -cr, -cl
    D = 0.5 * (cr - cl)
    L = (cr + cl) / (cr - cl)
    mu_R = rolling_friction(sgn * avg("moment_N") / Ms, 0.0, op.W)  # the run's M includes -T
    if np.any(scenario.velocity_m_per_s[1:] * scenario.velocity_m_per_s[:-1] < 0):
        notes.append("the run reverses: earlier passes' dents are in the layer, which the "
                     "steady solution (virgin layer) does not have")
    vals = {}
    _judge(vals, "D", D, op.D, 0.0)
    _judge(vals, "L", L, op.L, 1.0)
    vals.update(D_rel=D / op.D - 1.0, L_abs=L - op.L)
    # profile and layer penetration from the last field snapshot of the stretch
    P = fields["pressure_Pa"][fi] / Ss
    xc = float(np.interp(t_field, tt[:end], series["position_m"])) / R
    x = x_m / R
    xi = sgn * (x - xc) / op.D - op.L
    Ps = op.normal.pressure(xi)
    l2 = float(np.linalg.norm(P - Ps) / np.linalg.norm(Ps))
    vals["pressure_L2_rel"] = l2
    _judge(vals, "pressure_L2", l2, 0.0, 1.0)
    vals.pop("pressure_L2_steady")
    # Delta_max: the layer's compression C P + z_n/R over the contact (steady.operating)
    dmax = float(max_layer_penetration(layer_compliance(p), P, fields["dashpot_normal_m"][fi] / R))
    _judge(vals, "delta_max", dmax, op.delta_max, 0.5 * op.D ** 2)
    vals["delta_max_rel"] = _rel(dmax, op.delta_max, 0.5 * op.D ** 2)
    if t_field < t1 * (1 - 1e-9):
        notes.append(f"profile and Delta_max from the snapshot at t = {t_field:.6g} s "
                     f"(the stretch ends at {t1:.6g} s)")
    # shear: the creepage under force control, T under slip control
    T_s = op.T if shear_ok else 0.0
    if shear_ok and force:
        if op.full_sliding:
            notes.append("full sliding (|T| >= mu W): creepage not compared")
        else:
            delta_t = avg("slip_velocity_m_per_s") / V  # (V - omega R)/V: mirror-invariant
            d_s = op.creepage
            _judge(vals, "creepage", delta_t, d_s, op.mu * op.D)
            vals.update(creepage_abs=delta_t - d_s,  # deprecated names:
                        delta_transient=delta_t, delta_steady=d_s, delta_abs=delta_t - d_s)
    elif shear_ok:
        if op.full_sliding and op.shear is None:
            notes.append("full sliding (|delta| >= 1): T = mu W compared")
        T_t = sgn * avg("tangential_force_N_per_m") / Fs
        T_scale = op.mu * op.W if op.mu > 0 else op.W
        _judge(vals, "T", T_t, T_s, T_scale)
        vals.update(T_rel=_rel(T_t, T_s, T_scale), T_abs=T_t - T_s)
    # steady moment with the tangential force: M = D^2 int (xi + L) P dxi - T (eq. 4.1)
    mu_R_s = rolling_friction(op.M_pressure, T_s, op.W)
    _judge(vals, "mu_R", mu_R, mu_R_s, op.D)
    vals.update(mu_R_rel=_rel(mu_R, mu_R_s, op.D), mu_R_abs=mu_R - mu_R_s)
    vals["passed"] = all(vals[f"{q}_pass"] for q in TOLERANCES if f"{q}_pass" in vals)
    return CheckReport(values=vals, notes=tuple(notes))


def check_result(scenario, result) -> CheckReport:
    """Compare an in-memory `transient.runner.RunResult` with `steady`."""
    return _compare(scenario, result.series, result.x_m, result.field_time_s, result.fields)


def check_run(path) -> CheckReport:
    """Compare a run file (`viscoroll run` output) with `steady`."""
    from .output import read_run
    from .scenario import parse_scenario

    run = read_run(path)
    scenario = parse_scenario(run.scenario_text, source=str(path))
    series = dict(run.series)
    series["time_s"] = run.time_s
    return _compare(scenario, series, run.x_m, run.field_time_s, run.fields)
