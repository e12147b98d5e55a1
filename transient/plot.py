"""`viscoroll plot RUN.h5 --out DIR`: pictures of a transient run (issue 5, item 3).

Reads a run file (docs/formats.md, `transient.output.read_run`) and writes PNGs:

- ``snapshots.png``: pressure p [MPa] and shear tau [MPa] (the traction the cylinder
  exerts on the base, +X) against the moving-frame coordinate x - X_c [mm] at a few
  field snapshots, with the steady moving-frame solution (`steady.normal`,
  `steady.shear`, paper eqs. 2.1-2.4, 3.2-3.5) at the run's last speed and load laid
  over them, and the Coulomb bounds +-mu p of the last snapshot.
- ``contact_map.png``: space-time map: contact edges and the largest stick zone
  (series ``contact_*_m``, ``stick_*_m``, relative to the centre) against time, and
  the ``stick_mask`` field (stick / slip / out of contact) as an image on
  (x - X_c, field_time_s).
- ``histories.png``: load w, speed V and surface speed omega R, Q/(mu w), creepage
  (V - omega R)/V where |V| > 0.1% of its peak (V - omega R itself elsewhere), moment m and the
  rolling-friction coefficient mu_R = m/(w R) = M/W (docs/model.md section 3, eq. 4.2),
  with the steady values as dashed lines.
- ``energy.png``: cumulative external work against stored energy plus the three
  dissipations (docs/model.md section 5.7), and the residual.
- ``profiles.gif`` (``--gif``): the pressure/shear profile over the snapshots
  (matplotlib's PillowWriter; no external encoder).

Frames and units: fields are stored at the base material points X (fixed frame,
m); they are drawn in the moving frame x = X - X_c(t_snapshot), X_c interpolated
from the ``position_m`` series (X_c(0) = 0). The steady solution is the paper's,
rolling in +x (material enters at the leading edge x/R = D(L + 1)); for V < 0 it is
mirrored (x -> -x, tau -> -tau; delta is unchanged by the mirror).

numpy, h5py, matplotlib and `steady` only (no JAX): the CLI starts fast.
"""

from __future__ import annotations

import math
import os
import sys
import typing
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

if typing.TYPE_CHECKING:  # h5py on use: registering `plot` in the parser stays light
    from .output import Run

__all__ = ["SteadyOverlay", "steady_overlay", "plot_run", "register", "handler"]

_N_SNAPSHOTS = 6      # snapshots drawn in snapshots.png
_MAX_GIF_FRAMES = 120
_DPI = 110
_CREEP_V_FRACTION = 1e-3  # creepage drawn where |V| exceeds this fraction of peak |V|


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


# --- the steady solution at the run's last state --------------------------------------

@dataclass(frozen=True)
class SteadyOverlay:
    """The steady moving-frame solution in SI, for laying over a run.

    x_m: (N,) moving-frame points x - X_c [m]; pressure_Pa: (N,) [Pa] there.
    shear_x_m, shear_Pa: (M,) shear tau [Pa] on its own nodes, or None when the
    shear was not computed (``note`` says why). contact_left_m, contact_right_m:
    steady contact edges relative to the centre [m]. moment_N [N m/m] and mu_R =
    m/(w R) [-] in the run file's fixed sense, m = int (X - X_c) p dX - R Q
    (mirrored from the paper's rolling sense for V < 0; eq. 4.1),
    creepage (V - omega R)/V [-] (None without shear). velocity_m_per_s,
    normal_load_N_per_m: the state it is evaluated at. note: a legend remark.
    stretch_s: (t0, t1) [s] of the steady stretch it belongs to when that is not the
    run's end (e.g. the free rolling before a brake), else None. mu_R_rolling: the
    pure rolling resistance (m + R Q)/(w R), the pressure's moment alone (eq. 4.1
    without -T), in the same sense as mu_R.
    """

    x_m: np.ndarray
    pressure_Pa: np.ndarray
    shear_x_m: np.ndarray | None
    shear_Pa: np.ndarray | None
    contact_left_m: float
    contact_right_m: float
    moment_N: float
    mu_R: float
    creepage: float | None
    velocity_m_per_s: float
    normal_load_N_per_m: float
    note: str
    stretch_s: tuple | None = None
    mu_R_rolling: float | None = None


def steady_overlay(run: Run) -> SteadyOverlay | None:
    """The steady solution at the speed V and load w (both nonzero) at the end of the
    run's last steady stretch (`transient.check.last_steady_stretch`: e.g. the free
    rolling before a brake), or at its last row when it has none; else None.

    The problem comes from the scenario text (`transient.scenario.parse_scenario`), the
    tangential loading from that row: the force Q when the scenario controls the force,
    the slip velocity V - omega R when it controls the slip (eq. 1.3, 4.1); the steady
    solution is `steady.operating.operating_point` there (the paper's Maxwell layer or a
    general law). Full sliding (|Q| >= mu w, or |delta| >= 1): tau = sgn(Q) mu p
    (eq. 3.4). A shear solve that fails leaves the shear out.
    """
    from steady.operating import operating_point
    from .scenario import parse_scenario

    from .check import last_steady_stretch

    s = run.series
    if "velocity_m_per_s" not in s or "normal_load_N_per_m" not in s or not run.time_s.size:
        return None
    scen = parse_scenario(run.scenario_text, source="run file scenario_toml")
    # the state at the end of the last steady stretch (braking: the free rolling before
    # the brake), or the last row when there is none or the run ends before it
    row, stretch = -1, None
    try:
        t0s, t1s = last_steady_stretch(scen)
        k = int(np.searchsorted(run.time_s, t1s * (1 + 1e-12), side="right")) - 1
        if k >= 0 and run.time_s[k] >= t0s and k < run.time_s.size - 1:
            row, stretch = k, (t0s, t1s)
    except ValueError:
        pass
    s = {n: v[: (row + 1) or None] for n, v in s.items()}
    V = float(s["velocity_m_per_s"][-1])
    w = float(s["normal_load_N_per_m"][-1])
    if V == 0.0 or w <= 0.0:
        return None
    prob = scen.problem
    R, ps = prob.radius_m, prob.stress_scale_Pa
    sign = 1.0 if V > 0 else -1.0        # mirror for rolling in -X
    if scen.slip_velocity_m_per_s is not None:
        ctrl = dict(slip_velocity_m_per_s=float(s["slip_velocity_m_per_s"][-1]))
    else:
        ctrl = dict(tangential_force_N_per_m=float(s["tangential_force_N_per_m"][-1]))
    # the steady reference (steady.operating: mirrored for V < 0, any layer law); a
    # shear solve that fails leaves the shear out (free rolling's normal solution)
    note = ""
    try:
        try:
            op = operating_point(prob, V, w, **ctrl)
        except (ValueError, ArithmeticError, RuntimeError, np.linalg.LinAlgError) as exc:
            if prob.friction_coefficient == 0.0:
                raise
            note = f"shear not computed ({str(exc).splitlines()[0][:60]})"
            op = operating_point(prob, V, w, shear=False)
    except (ValueError, ArithmeticError, RuntimeError, np.linalg.LinAlgError) as exc:
        warnings.warn(f"viscoroll plot: no steady overlay: the steady normal solve failed "
                      f"at V = {V:g} m/s, w = {w:g} N/m: {exc}", RuntimeWarning, stacklevel=2)
        return None
    ns = op.normal
    xi = np.linspace(-1.0, 1.0, 401)
    x = sign * R * ns.D * (ns.L + xi)     # x/R = D (L + xi), moving frame
    p = ps * np.asarray(ns.pressure(xi), dtype=float)
    # moments: the steady M is in the rolling sense (paper frame); the run's m is in the
    # fixed sense, m = int (X - X_c) p dX - R Q (transient.core.stepper, eq. 4.1): m = sign M'
    mu_R_rolling = sign * ns.mu_R
    out = dict(x_m=x, pressure_Pa=p, contact_left_m=op.contact_left_m,
               contact_right_m=op.contact_right_m, moment_N=prob.moment_scale_N * ns.M * sign,
               mu_R=mu_R_rolling, creepage=None, velocity_m_per_s=V, normal_load_N_per_m=w,
               shear_x_m=None, shear_Pa=None, note=note, stretch_s=stretch,
               mu_R_rolling=mu_R_rolling)
    if note:  # the shear failed: free rolling's normal solution only
        return SteadyOverlay(**out)
    if op.mu == 0.0:
        out.update(shear_x_m=x, shear_Pa=np.zeros_like(x), note="mu = 0: no shear")
    elif op.shear is None:  # full sliding: q' = mu P sgn(T') (eq. 3.4); tau = sgn(Q) mu p
        out.update(shear_x_m=x, shear_Pa=sign * math.copysign(op.mu, op.T) * p,
                   note="full sliding: tau = mu p", moment_N=op.moment_N, mu_R=op.sign * op.mu_R,
                   creepage=None if math.isnan(op.creepage) else float(op.creepage))
    else:
        sh = op.shear
        out.update(shear_x_m=sign * R * ns.D * (ns.L + sh.xi), shear_Pa=sign * ps * sh.q,
                   creepage=float(op.creepage), moment_N=op.moment_N, mu_R=op.sign * op.mu_R)
    return SteadyOverlay(**out)


# --- helpers ------------------------------------------------------------------------

def _time_axis(run: Run):
    """(scale, label) for times: ms for runs shorter than 1 s."""
    t_end = float(run.time_s[-1]) if run.time_s.size else 1.0
    return (1e3, "time t [ms]") if t_end < 1.0 else (1.0, "time t [s]")


def _centre_at(run: Run, t: np.ndarray) -> np.ndarray:
    """X_c at times t [m], linear between steps, X_c(0) = 0 (fixed frame)."""
    if "position_m" not in run.series:
        return np.zeros_like(t)
    ts = np.concatenate([[0.0], run.time_s])
    xs = np.concatenate([[0.0], run.series["position_m"]])
    return np.interp(t, ts, xs)


EVENTS = ("full-load", "dwell-end", "rolling-start", "steady-end", "end", "breaks")


def motion_events(scenario) -> dict[str, list[float]]:
    """Named times [s] of a run's motion table (for ``--at``): full-load (the first
    table time at the peak load), dwell-end (where the cylinder starts to move after
    resting under load), rolling-start (the start of the first stretch of constant
    non-zero speed), steady-end (the end of the last steady stretch,
    `transient.check.last_steady_stretch`), end (t_end) and breaks (every table time
    after 0, where a control changes slope). Events a run does not have are absent."""
    from .check import last_steady_stretch

    T = np.asarray(scenario.time_s, float)
    V = np.abs(np.asarray(scenario.velocity_m_per_s, float))
    w = np.asarray(scenario.normal_load_N_per_m, float)
    ev: dict[str, list[float]] = {"end": [float(T[-1])], "breaks": [float(t) for t in T[1:]]}
    ev["full-load"] = [float(T[np.argmax(w >= w.max())])]
    rest = (V[:-1] == 0) & (V[1:] == 0) & (w[:-1] > 0) & (w[1:] > 0)
    starts = [float(T[i + 1]) for i in range(len(T) - 2) if rest[i] and V[i + 2] > 0]
    if starts:
        ev["dwell-end"] = starts[:1]
    const = (V[:-1] == V[1:]) & (V[1:] > 0)
    if np.any(const):
        ev["rolling-start"] = [float(T[np.argmax(const)])]
    try:
        ev["steady-end"] = [last_steady_stretch(scenario)[1]]
    except ValueError:
        pass
    return ev


def _default_times(scenario, n: int) -> list[float]:
    """Times that show what happens: the table's break points (each change of load,
    speed or tangential control), then the middles of the segments where a control
    changes (the dwell's creep, the approach, a brake), up to n of them."""
    T = np.asarray(scenario.time_s, float)
    tang = (scenario.tangential_force_N_per_m if scenario.tangential_force_N_per_m is not None
            else scenario.slip_velocity_m_per_s)
    tabs = [np.asarray(a, float) for a in (scenario.velocity_m_per_s,
                                          scenario.normal_load_N_per_m, tang)]
    w = tabs[1]
    breaks = [float(T[i]) for i in range(1, len(T)) if w[i] > 0]
    changing = [0.5 * (T[i] + T[i + 1]) for i in range(len(T) - 1)
                if w[i + 1] > 0 and any(a[i] != a[i + 1] for a in tabs)]
    if len(breaks) > n:
        keep = np.unique(np.round(np.linspace(0, len(breaks) - 1, n)).astype(int))
        return [breaks[i] for i in keep]
    return sorted(breaks + changing[: n - len(breaks)])


def parse_at(text: str, scenario) -> list[float]:
    """``--at`` values: comma-separated times [s] and event names (`EVENTS`). A bad
    list raises a `transient.scenario.ScenarioError` naming every bad item."""
    from .scenario import ScenarioError

    ev = motion_events(scenario)
    out, problems = [], []
    for item in (x.strip() for x in text.split(",")):
        if not item:
            continue
        if item in ev:
            out += ev[item]
            continue
        try:
            t = float(item)
        except ValueError:
            have = [e for e in EVENTS if e in ev]
            problems.append(f"--at {item!r}: not a time [s] or an event of this run; "
                            f"events: {', '.join(have)}")
            continue
        if not (0.0 <= t <= float(scenario.t_end) * (1 + 1e-9)):
            problems.append(f"--at {item}: time {t:g} s outside the run, 0 to "
                            f"{float(scenario.t_end):g} s")
            continue
        out.append(t)
    if problems:
        raise ScenarioError(problems)
    if not out:
        raise ValueError(f"--at {text!r}: give times [s] or events ({', '.join(EVENTS)})")
    return out


def _snapshot_rows(run: Run, n: int, at: list[float] | None = None) -> np.ndarray:
    """Snapshot indices nearest to the times `at` [s], or by default to the motion's
    informative times (`_default_times`), only loaded snapshots, the last one included."""
    from .scenario import parse_scenario

    p = run.fields["pressure_Pa"]
    ft = run.field_time_s
    loaded = np.flatnonzero(p.max(axis=1) > 0.0)
    if loaded.size == 0:
        loaded = np.arange(p.shape[0])
    if at is None:
        try:
            at = _default_times(parse_scenario(run.scenario_text), n)
        except ValueError:
            at = []
        if not at:
            pick = np.unique(np.round(np.linspace(0, loaded.size - 1,
                                                  min(n, loaded.size))).astype(int))
            return loaded[pick]
        at = list(at) + [float(ft[loaded[-1]])]
        pool = loaded
    else:
        pool = np.arange(ft.size)
    rows = [int(pool[np.argmin(np.abs(ft[pool] - t))]) for t in at]
    return np.unique(rows)


def _x_window(run: Run, xc: np.ndarray, overlay: SteadyOverlay | None):
    """Moving-frame x range [mm] around the contact of every snapshot."""
    p = run.fields["pressure_Pa"]
    lo, hi = np.inf, -np.inf
    for k in range(p.shape[0]):
        on = np.flatnonzero(p[k] > 0.0)
        if on.size:
            lo = min(lo, run.x_m[on[0]] - xc[k])
            hi = max(hi, run.x_m[on[-1]] - xc[k])
    if overlay is not None:
        lo, hi = min(lo, overlay.contact_left_m), max(hi, overlay.contact_right_m)
    if not np.isfinite(lo):
        lo, hi = run.x_m[0] - xc.min(), run.x_m[-1] - xc.max()
    pad = 0.25 * (hi - lo) if hi > lo else 1e-3
    return 1e3 * (lo - pad), 1e3 * (hi + pad)


def _save(fig, path: Path) -> Path:
    fig.savefig(path, dpi=_DPI)
    import matplotlib.pyplot as plt
    plt.close(fig)
    return path


# --- the pictures ---------------------------------------------------------------------

def _plot_snapshots(plt, run: Run, ov: SteadyOverlay | None, out: Path,
                    why_none: str = "", at: list[float] | None = None) -> Path:
    ft = run.field_time_s
    xc = _centre_at(run, ft)
    ts, tl = _time_axis(run)
    tunit = tl.split("[")[1].rstrip("]")
    rows = _snapshot_rows(run, _N_SNAPSHOTS, at)
    has_tau = "shear_Pa" in run.fields
    fig, axes = plt.subplots(2 if has_tau else 1, 1, figsize=(10.5, 7 if has_tau else 4),
                             sharex=True, squeeze=False)
    axes = axes[:, 0]
    cmap = plt.get_cmap("viridis")
    mu = _mu(run)
    for j, k in enumerate(rows):
        c = cmap(j / max(len(rows) - 1, 1))
        xm = 1e3 * (run.x_m - xc[k])
        lab = f"t = {ts * ft[k]:.3g} {tunit}"
        axes[0].plot(xm, 1e-6 * run.fields["pressure_Pa"][k], color=c, label=lab)
        if has_tau:
            axes[1].plot(xm, 1e-6 * run.fields["shear_Pa"][k], color=c, label=lab)
    bmax = 0.0
    if has_tau and mu is not None:
        # +-mu p of every fully sliding snapshot (no stick cell in contact), in its
        # colour; the last snapshot's when none slides fully
        sliding = [k for k in rows if "stick_mask" in run.fields
                   and np.any(run.fields["pressure_Pa"][k] > 0)
                   and not np.any(run.fields["stick_mask"][k][run.fields["pressure_Pa"][k] > 0])]
        for j, k in enumerate(rows):
            if k not in sliding and not (not sliding and k == rows[-1]):
                continue
            c = cmap(j / max(len(rows) - 1, 1)) if sliding else "grey"
            xm = 1e3 * (run.x_m - xc[k])
            bound = 1e-6 * mu * run.fields["pressure_Pa"][k]
            bmax = max(bmax, float(bound.max()))
            lab = (r"$\pm\mu p$ (sliding snapshots)" if sliding else
                   r"$\pm\mu p$ (last snapshot)") if k == (sliding or rows)[-1] else None
            axes[1].plot(xm, bound, ":", color=c, label=lab)
            axes[1].plot(xm, -bound, ":", color=c)
    if ov is not None:
        state = f"V = {ov.velocity_m_per_s:.3g} m/s, w = {ov.normal_load_N_per_m / 1e3:.4g} kN/m"
        if ov.stretch_s is not None:
            state += f"; steady stretch {ts * ov.stretch_s[0]:.3g}-{ts * ov.stretch_s[1]:.3g} {tunit}"
        # thin, open dashes: the last snapshot, which lies on the steady curve, shows
        # between them (a new user found it hidden under lw 1.5 dashes)
        dash = dict(lw=1.2, dashes=(2.0, 3.0))
        axes[0].plot(1e3 * ov.x_m, 1e-6 * ov.pressure_Pa, "k--", **dash,
                     label=f"steady ({state})")
        if has_tau:
            if ov.shear_Pa is not None:
                lab = "steady" + (f": {ov.note}" if ov.note else "")
                axes[1].plot(1e3 * ov.shear_x_m, 1e-6 * ov.shear_Pa, "k--", **dash, label=lab)
            else:
                axes[1].plot([], [], "k--", label=f"steady: {ov.note}")
    else:
        axes[0].plot([], [], " ", label=f"no steady overlay ({why_none})")
    if has_tau:
        # zoom on the shear itself (the bounds +-mu p may run off the panel)
        # the shear, the steady shear and the +-mu p bounds drawn all fit (not clipped)
        tmax = max(np.abs(run.fields["shear_Pa"][rows]).max(),
                   np.abs(ov.shear_Pa).max() if ov is not None and ov.shear_Pa is not None
                   else 0.0, 1e6 * bmax)
        if tmax > 0.0:
            axes[1].set_ylim(-1.15e-6 * tmax, 1.15e-6 * tmax)
        else:
            axes[1].set_title(r"$\tau$ = 0 at every snapshot drawn", fontsize=9)
    axes[0].set_ylabel("pressure p [MPa]")
    axes[0].set_title("Pressure" + (" and shear" if has_tau else "")
                      + " snapshots in the moving frame")
    if has_tau:
        axes[1].set_ylabel(r"shear $\tau$ on the base, +X [MPa]")
    axes[-1].set_xlabel(r"x - X$_c$ (moving frame) [mm]")
    axes[-1].set_xlim(*_x_window(run, xc, ov))
    for ax in axes:
        ax.grid(alpha=0.3)
        _legend_beside(ax)
    fig.tight_layout()
    return _save(fig, out / "snapshots.png")


def _legend_beside(ax, **kw):
    """The legend to the right of the axes, off the curves."""
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, **kw)


def _mu(run: Run) -> float | None:
    mu = run.groups.get("mu")
    if mu is None:
        try:
            from .scenario import parse_scenario
            mu = parse_scenario(run.scenario_text).problem.friction_coefficient
        except ValueError:
            return None
    return float(mu)


def _plot_contact_map(plt, run: Run, ov: SteadyOverlay | None, out: Path) -> Path:
    s = run.series
    ts, tl = _time_axis(run)
    t = ts * run.time_s
    has_mask = ("stick_mask" in run.fields and "pressure_Pa" in run.fields
                and run.field_time_s.size > 0)
    fig, axes = plt.subplots(1, 2 if has_mask else 1, figsize=(11 if has_mask else 6, 5),
                             squeeze=False, sharey=True)
    axes = axes[0]
    ax = axes[0]
    if "contact_left_m" in s and "contact_right_m" in s:
        ax.fill_betweenx(t, 1e3 * s["contact_left_m"], 1e3 * s["contact_right_m"],
                         color="tab:orange", lw=0, label="slip (in contact)")
        ax.plot(1e3 * s["contact_left_m"], t, color="tab:red", lw=1, label="contact edges")
        ax.plot(1e3 * s["contact_right_m"], t, color="tab:red", lw=1)
    if "stick_left_m" in s and "stick_right_m" in s:
        ax.fill_betweenx(t, 1e3 * s["stick_left_m"], 1e3 * s["stick_right_m"],
                         color="tab:blue", lw=0, label="largest stick zone")
    if ov is not None:
        for e in (ov.contact_left_m, ov.contact_right_m):
            ax.axvline(1e3 * e, color="k", ls="--", lw=1)
        ax.plot([], [], "k--", lw=1, label="steady contact edges")
    ax.set_xlabel(r"x - X$_c$ (moving frame) [mm]")
    ax.set_ylabel(tl)
    ax.set_title("Contact and stick zone (series)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2)
    if has_mask:
        from matplotlib.colors import ListedColormap
        ft = run.field_time_s
        xc = _centre_at(run, ft)
        lo, hi = _x_window(run, xc, ov)
        xg = np.linspace(lo, hi, 400) * 1e-3                  # moving frame [m]
        img = np.zeros((ft.size, xg.size))
        for k in range(ft.size):
            X = xg + xc[k]                                    # fixed-frame points
            idx = np.clip(np.searchsorted(run.x_m, X), 1, run.x_m.size - 1)
            idx -= (X - run.x_m[idx - 1]) < (run.x_m[idx] - X)   # nearest grid point
            inside = (X >= run.x_m[0]) & (X <= run.x_m[-1])
            contact = run.fields["pressure_Pa"][k, idx] > 0.0
            stick = run.fields["stick_mask"][k, idx] > 0
            img[k] = np.where(inside, np.where(stick, 2, np.where(contact, 1, 0)), 0)
        dt = np.diff(ft).mean() if ft.size > 1 else 1.0
        extent = [lo, hi, ts * (ft[0] - dt / 2), ts * (ft[-1] + dt / 2)]
        cm = ListedColormap(["white", "tab:orange", "tab:blue"])
        axes[1].imshow(img, origin="lower", aspect="auto", extent=extent, cmap=cm,
                       vmin=-0.5, vmax=2.5, interpolation="nearest")
        from matplotlib.patches import Patch
        axes[1].legend(handles=[Patch(color="tab:orange", label="slip"),
                                Patch(color="tab:blue", label="stick"),
                                Patch(facecolor="white", edgecolor="k",
                                      label="out of contact")],
                       fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=3)
        axes[1].set_xlabel(r"x - X$_c$ (moving frame) [mm]")
        axes[1].set_title("stick_mask field at the snapshots")
        axes[1].set_ylim(axes[0].get_ylim())
        axes[0].set_xlim(lo, hi)
    fig.suptitle("Space-time map of the contact")
    fig.tight_layout()
    return _save(fig, out / "contact_map.png")


def _radius(run: Run) -> float:
    from .scenario import parse_scenario
    return parse_scenario(run.scenario_text).problem.radius_m


def _with_derived(run: Run) -> dict:
    """The run's series plus those derivable from others when the file lacks them:
    omega R = V - (V - omega R) (docs/model.md section 2) and mu_R = m/(w R) where w > 0
    (docs/model.md section 3, eq. 4.2; R from the scenario). Names as in `SERIES`;
    derived ones are listed under the key "_derived"."""
    s = dict(run.series)
    derived = []
    if ("omega_R_m_per_s" not in s and "velocity_m_per_s" in s
            and "slip_velocity_m_per_s" in s):
        s["omega_R_m_per_s"] = s["velocity_m_per_s"] - s["slip_velocity_m_per_s"]
        derived.append("omega_R_m_per_s")
    if ("rolling_friction_coefficient" not in s and "moment_N" in s
            and "normal_load_N_per_m" in s):
        from .scenario import parse_scenario
        R = parse_scenario(run.scenario_text).problem.radius_m
        w = s["normal_load_N_per_m"]
        ok = w > 0.0
        s["rolling_friction_coefficient"] = np.where(
            ok, s["moment_N"] / (np.where(ok, w, 1.0) * R), np.nan)
        derived.append("rolling_friction_coefficient")
    s["_derived"] = derived
    return s


def _plot_histories(plt, run: Run, ov: SteadyOverlay | None, out: Path) -> Path:
    s = _with_derived(run)
    ts, tl = _time_axis(run)
    t = ts * run.time_s
    mu = _mu(run)
    panels = []
    w = s.get("normal_load_N_per_m")
    if w is not None:
        panels.append(("load", r"load w [kN/m]"))
    if "velocity_m_per_s" in s:
        panels.append(("speed", "speed [m/s]"))
    if "tangential_force_N_per_m" in s:
        panels.append(("force", None))
    if "slip_velocity_m_per_s" in s and "velocity_m_per_s" in s:
        panels.append(("creep", r"creepage (V - $\omega$R)/V [-]"))
    if "moment_N" in s:
        panels.append(("moment", "moment m [N m/m]"))
    if "rolling_friction_coefficient" in s:
        panels.append(("muR", r"$\mu_R$ = m/(w R) [-]"))
    if not panels:
        raise ValueError("run file: no series to plot (expected e.g. normal_load_N_per_m)")
    fig, axes = plt.subplots(len(panels), 1, figsize=(10.5, 1.9 * len(panels) + 0.8),
                             sharex=True, squeeze=False)
    axes = axes[:, 0]
    for ax, (kind, ylabel) in zip(axes, panels):
        if kind == "load":
            ax.plot(t, 1e-3 * w, color="tab:blue", label="w")
            if ov is not None:
                ax.axhline(1e-3 * ov.normal_load_N_per_m, color="k", ls="--", lw=1,
                           label="w of the steady overlay")
        elif kind == "speed":
            ax.plot(t, s["velocity_m_per_s"], label="V")
            if "omega_R_m_per_s" in s:
                d = " = V - (V - $\\omega$R)" if "omega_R_m_per_s" in s["_derived"] else ""
                ax.plot(t, s["omega_R_m_per_s"], "--", label=r"$\omega$R" + d)
        elif kind == "force":
            Q = s["tangential_force_N_per_m"]
            if mu and w is not None and np.any(w > 0):
                ok = w > 1e-9 * np.max(w)
                r = np.where(ok, Q / np.where(ok, mu * w, 1.0), np.nan)
                ax.plot(t, r, color="tab:green", label=r"Q/($\mu$ w)")
                ax.axhline(1.0, color="grey", ls=":", lw=1)
                ax.axhline(-1.0, color="grey", ls=":", lw=1, label=r"full sliding $\pm$1")
                ylabel = r"Q/($\mu$ w) [-]"
            else:
                ax.plot(t, Q, color="tab:green", label="Q")
                ylabel = "Q [N/m]"
        elif kind == "creep":
            V = s["velocity_m_per_s"]
            sv = s["slip_velocity_m_per_s"]
            # creepage where |V| > 0.1% of the peak speed (it is singular as V -> 0)
            moving = np.abs(V) > _CREEP_V_FRACTION * max(np.max(np.abs(V)), 1e-300)
            cr = np.where(moving, sv / np.where(moving, V, 1.0), np.nan)
            if not np.any(moving):           # at rest throughout: the slip velocity
                ax.plot(t, 1e3 * sv, color="tab:brown", label=r"V - $\omega$R (V = 0)")
                ax.set_ylabel(r"slip velocity V - $\omega$R [mm/s]", fontsize=8)
                ax.grid(alpha=0.3)
                _legend_beside(ax)
                continue
            # a wide line under the others: free rolling's zero sits under the steady
            # dashes (a new user could not see it)
            ax.plot(t, cr, color="tab:purple", lw=3, alpha=0.6,
                    label=r"(V - $\omega$R)/V where |V| > 0.1% of peak")
            if ov is not None and ov.creepage is not None:
                ax.axhline(ov.creepage, color="k", ls="--", lw=1, label="steady")
            if np.any(~moving) and np.max(np.abs(sv[~moving])) > 0.0:
                ax2 = ax.twinx()
                ax2.plot(t, np.where(moving, np.nan, 1e3 * sv), ".", ms=2, color="tab:brown",
                         label=r"V - $\omega$R where V $\approx$ 0")
                ax2.set_ylabel(r"V - $\omega$R where V $\approx$ 0 [mm/s]", fontsize=8)
                ax2.legend(fontsize=7, loc="lower left", bbox_to_anchor=(1.08, 0.0),
                           borderaxespad=0.0)
        elif kind == "moment":
            ax.plot(t, s["moment_N"], color="tab:red", label="m")
            if ov is not None:
                ax.axhline(ov.moment_N, color="k", ls="--", lw=1, label="steady")
        elif kind == "muR":
            d = " = m/(w R)" if "rolling_friction_coefficient" in s["_derived"] else ""
            # wide, under the rolling resistance drawn thin on top: without a traction
            # (Q = 0) the two are one curve, and the first was hidden (a new user's finding)
            ax.plot(t, s["rolling_friction_coefficient"], color="tab:olive", lw=3, alpha=0.6,
                    label=r"$\mu_R$" + d + " (includes -R Q)")
            if ov is not None:
                ax.axhline(ov.mu_R, color="k", ls="--", lw=1, label="steady")
            if "tangential_force_N_per_m" in s and w is not None:
                # the pure rolling resistance: the pressure's moment alone, (m + R Q)/(w R)
                ok = w > 0
                Rr = _radius(run)
                pure = np.where(ok, (s["moment_N"] + Rr * s["tangential_force_N_per_m"])
                                / (np.where(ok, w, 1.0) * Rr), np.nan)
                ax.plot(t, pure, color="tab:cyan", lw=1,
                        label=r"rolling resistance (m + R Q)/(w R)")
                if ov is not None and ov.mu_R_rolling is not None:
                    ax.axhline(ov.mu_R_rolling, color="tab:cyan", ls="--", lw=1,
                               label="steady rolling resistance")
        ax.set_ylabel(ylabel, fontsize=8)
        ax.grid(alpha=0.3)
        _legend_beside(ax)
    axes[-1].set_xlabel(tl)
    # the run starts at t = 0; its first row is the end of the first step (t = dt)
    axes[-1].set_xlim(0.0, float(t[-1]))
    axes[0].set_title("Histories" + (" (steady moving-frame values dashed)" if ov else ""))
    fig.tight_layout()
    return _save(fig, out / "histories.png")


_ENERGY = (
    ("external_work_J_per_m", "external work"),
    ("stored_energy_J_per_m", "stored (bodies + layer springs)"),
    ("dashpot_dissipation_normal_J_per_m", "normal dashpots"),
    ("dashpot_dissipation_shear_J_per_m", "shear dashpots"),
    ("friction_dissipation_J_per_m", "friction (slip)"),
)


def _plot_energy(plt, run: Run, out: Path) -> Path | None:
    s = run.series
    have = [(k, lab) for k, lab in _ENERGY if k in s]
    if not have:
        return None
    ts, tl = _time_axis(run)
    # cumulative energies are zero at t = 0, the start of the run (the first row is t = dt)
    t = ts * np.concatenate([[0.0], run.time_s])
    s = {k: np.concatenate([[0.0], v]) for k, v in s.items() if k in dict(_ENERGY)
         or k == "energy_residual_J_per_m"}
    fig, (a, b) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True,
                               gridspec_kw=dict(height_ratios=[2, 1]))
    for k, lab in have:
        a.plot(t, s[k], label=lab, lw=2 if k == "external_work_J_per_m" else 1)
    parts = [k for k, _ in have if k != "external_work_J_per_m"]
    if parts:
        a.plot(t, sum(s[k] for k in parts), "k--", lw=1, label="stored + dissipated")
    a.set_ylabel("cumulative energy [J/m]")
    a.set_title("Energy balance (docs/model.md section 5.7)")
    a.grid(alpha=0.3)
    a.legend(fontsize=7, loc="upper left")
    if "energy_residual_J_per_m" in s:
        b.plot(t, s["energy_residual_J_per_m"], color="tab:red",
               label="residual = external - stored - dissipated (run file)")
    elif "external_work_J_per_m" in s and parts:
        b.plot(t, s["external_work_J_per_m"] - sum(s[k] for k in parts), color="tab:red",
               label="external - stored - dissipated")
    b.axhline(0.0, color="grey", lw=0.8)
    b.set_ylabel("residual [J/m]")
    b.set_xlabel(tl)
    b.grid(alpha=0.3)
    b.legend(fontsize=7, loc="best")
    if "external_work_J_per_m" in s and "energy_residual_J_per_m" in s:
        wmax = np.max(np.abs(s["external_work_J_per_m"]))
        if wmax > 0:
            rel = np.max(np.abs(s["energy_residual_J_per_m"])) / wmax
            b.set_title(f"max |residual| / max |external work| = {rel:.2e}", fontsize=9)
    fig.tight_layout()
    return _save(fig, out / "energy.png")


def _write_gif(plt, run: Run, ov: SteadyOverlay | None, out: Path) -> Path:
    from matplotlib.animation import FuncAnimation, PillowWriter

    ft = run.field_time_s
    xc = _centre_at(run, ft)
    ts, tl = _time_axis(run)
    tunit = tl.split("[")[1].rstrip("]")
    rows = np.unique(np.linspace(0, ft.size - 1, min(ft.size, _MAX_GIF_FRAMES)).round().astype(int))
    has_tau = "shear_Pa" in run.fields
    P = 1e-6 * run.fields["pressure_Pa"]
    S = 1e-6 * run.fields["shear_Pa"] if has_tau else None
    fig, ax = plt.subplots(figsize=(7, 4))
    lo, hi = _x_window(run, xc, ov)
    top = max(P.max(), 1e-6 * ov.pressure_Pa.max() if ov is not None else 0.0)
    bot = min(0.0, S.min() if has_tau else 0.0)
    ax.set_xlim(lo, hi)
    ax.set_ylim(bot - 0.05 * (top - bot), top + 0.1 * (top - bot) + 1e-12)
    (lp,) = ax.plot([], [], color="tab:blue", label="pressure p")
    (ls,) = ax.plot([], [], color="tab:green", label=r"shear $\tau$ (+X)") if has_tau else (None,)
    if ov is not None:
        ax.plot(1e3 * ov.x_m, 1e-6 * ov.pressure_Pa, "k--", lw=1, label="steady p")
        if ov.shear_Pa is not None and has_tau:
            ax.plot(1e3 * ov.shear_x_m, 1e-6 * ov.shear_Pa, ":", color="k", lw=1,
                    label=r"steady $\tau$")
    ax.set_xlabel(r"x - X$_c$ (moving frame) [mm]")
    ax.set_ylabel("traction [MPa]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper right")
    title = ax.set_title("")

    def frame(j):
        k = rows[j]
        xm = 1e3 * (run.x_m - xc[k])
        lp.set_data(xm, P[k])
        if has_tau:
            ls.set_data(xm, S[k])
        title.set_text(f"Traction profile, t = {ts * ft[k]:.4g} {tunit}")
        return (lp,) if not has_tau else (lp, ls)

    anim = FuncAnimation(fig, frame, frames=len(rows), blit=False)
    path = out / "profiles.gif"
    anim.save(path, writer=PillowWriter(fps=10), dpi=80)
    plt.close(fig)
    return path


# --- the entry points -------------------------------------------------------------------

def plot_run(path, out_dir, *, gif: bool = False, steady: bool = True,
             at: str | list[float] | None = None) -> list[Path]:
    """Write the pictures of the run file ``path`` into ``out_dir`` (created).

    Returns the written paths: snapshots.png and contact_map.png (when the file has
    a pressure field), histories.png, energy.png (when it has energy series) and
    profiles.gif (gif=True and a pressure field). steady=False skips the steady
    overlay. at: the snapshot times of snapshots.png, a list [s] or the ``--at``
    text (times and event names, `parse_at`); None picks them from the motion table
    (`_default_times`). Raises ValueError for a missing or invalid file, an output
    path that is not a folder, a bad ``at``, or a run without committed steps.
    """
    from .output import read_run

    run = read_run(path)
    if run.time_s.size == 0:
        raise ValueError(f"{os.fspath(path)}: the run file has no committed steps to plot")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {os.fspath(out_dir)}: exists and is not a folder")
    has_p = "pressure_Pa" in run.fields and run.field_time_s.size > 0
    if gif and not has_p:
        raise ValueError(f"{os.fspath(path)}: --gif needs field snapshots of pressure_Pa; "
                         "the run file has none")
    if isinstance(at, str):
        from .scenario import parse_scenario
        at = parse_at(at, parse_scenario(run.scenario_text))
    out.mkdir(parents=True, exist_ok=True)
    ov = steady_overlay(run) if steady else None
    plt = _pyplot()
    written = []
    if has_p:
        why = ("--no-steady" if not steady else
               "V = 0 or w = 0 at the end, or the steady solve failed")
        written.append(_plot_snapshots(plt, run, ov, out, why, at))
    written.append(_plot_contact_map(plt, run, ov, out) if has_p or "contact_left_m" in run.series
                   else None)
    written.append(_plot_histories(plt, run, ov, out))
    written.append(_plot_energy(plt, run, out))
    if gif:
        written.append(_write_gif(plt, run, ov, out))
    return [p for p in written if p is not None]


def handler(args) -> int:
    """`viscoroll plot`: print the written paths; ValueError -> exit 2 (transient.cli)."""
    from .output import open_for_reading
    from .plot_sweep import maybe_plot_sweep  # a `viscoroll sweep` file has its own plots

    open_for_reading(args.run, "run or sweep file").close()  # one line if it cannot be read
    if maybe_plot_sweep(args.run, args.out):
        # the run-file options do not apply to a sweep's curves and maps: say so
        given = [o for o, v in (("--gif", args.gif), ("--no-steady", args.no_steady),
                                ("--at", getattr(args, "at", None))) if v]
        for o in given:
            print(f"viscoroll plot: warning: {o} applies to run files; ignored for the sweep "
                  f"file {args.run}", file=sys.stderr)
        return 0
    for p in plot_run(args.run, args.out, gif=args.gif, steady=not args.no_steady,
                      at=getattr(args, "at", None)):
        print(p)
    return 0


def register(subparsers) -> None:
    """Add the `plot` subcommand to a `viscoroll` parser."""
    p = subparsers.add_parser(
        "plot", help="PNG pictures (and a GIF) of a run file",
        description="Pictures of a transient run file: pressure/shear snapshots with the "
        "steady solution, a space-time map of the contact, histories of load, force, "
        "creepage, moment and rolling friction, and the energy balance.")
    p.add_argument("run", metavar="RUN.h5", help="run file written by `viscoroll run`")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")
    p.add_argument("--gif", action="store_true",
                   help="also write profiles.gif, the traction profile over the snapshots")
    p.add_argument("--no-steady", action="store_true",
                   help="do not compute or draw the steady moving-frame solution")
    p.add_argument("--at", metavar="T1,T2,...",
                   help="snapshot times: seconds and/or events of the motion table ("
                   + ", ".join(EVENTS) + "); default: the table's break points and the "
                   "middles of its changing segments")
    p.set_defaults(func=handler)
