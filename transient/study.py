"""Convergence to steady: how far the cylinder must roll before the steady state holds.

`convergence(scenario)` takes a scenario's materials and the speed, load and
tangential control of its last steady stretch (`transient.check.last_steady_stretch`),
and runs them from a virgin layer (no dashpot displacement, no shear history) at that
constant speed from t = 0: the load ramps from 0 to w over ``ramp_widths`` contact
widths of rolling (a force control Q ramps with it, Q/w constant; a slip-velocity
control is held from t = 0), then the cylinder rolls ``widths`` contact widths more.
Each quantity of the steady moving-frame solution (docs/model.md section 3, `steady`) is
compared along the way:

    D = (a + b)/(2R), L = (b - a)/(a + b)          from contact_left_m/right_m (per step)
    mu_R = M/W, M = 2m/(pi E* R^2)                 from moment_N (per step, eq. 4.1-4.2)
    T = 2Q/(pi R E*)  (slip-velocity control)       from tangential_force_N_per_m (per step)
    delta = (V - omega R)/V  (force control)       from slip_velocity_m_per_s (per step)
    Delta_max = max v3/R, v3 = C R P + z_n         from field snapshots (``fields_per_width``
                                                    per contact width of travel)

Frame: the paper's moving frame (rolling in +x); a run with V < 0 is mirrored
(edges swapped, moment, T and delta signs flipped), as in `transient.check`.

Per-step series (all but Delta_max) pass a centred running median over a quarter contact
width of travel (`SPIKE_SPAN_WIDTHS`) first: it removes the grid-scale flicker of the
edge estimates and the moment (isolated samples), not the approach to steady.

Distances: s = rolled distance since the full load was reached (end of the ramp), in
contact widths 2a = 2 D R of the steady solution. ``within_1pct`` is the smallest
sample distance s* after which the deviation stays <= 0.01 at every later sample
(likewise ``within_0p1pct`` with 0.001); None when the last sample is outside (never
reached: the discretisation offset, reported as ``final_deviation``, may exceed the
threshold at low resolution). Deviations:

    D, Delta_max: relative, |x/x_s - 1|
    L: absolute, |L - L_s| (L is already a fraction of the half-width)
    mu_R: relative; absolute over D_s when mu_R_s = 0 (mu_R ~ D L)
    T: relative; absolute over mu W when |T_s| < 0.01 mu W (near-zero steady force)
    delta: relative; absolute over mu D_s when |delta_s| < 0.01 mu D_s (mu D is the
        creepage scale of Carter's rolling, docs/model.md 5.4)

The Deborah number De = C/(K D) = 2 eta_n V/(lambda_n (a + b)) (docs/model.md 3) is twice
the layer's relaxation length V eta_n/lambda_n over the contact width.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import typing
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

if typing.TYPE_CHECKING:  # the numerics on use: registering `study` in the parser stays light
    from .scenario import Scenario

__all__ = [
    "QUANTITIES",
    "THRESHOLDS",
    "ConvergenceResult",
    "steady_target",
    "convergence_scenario",
    "convergence",
    "sweep",
    "scaling_law",
    "plot_convergence",
    "plot_sweep",
    "register",
]

QUANTITIES = ("D", "L", "delta_max", "T", "delta", "mu_R")
THRESHOLDS = {"within_1pct": 1e-2, "within_0p1pct": 1e-3}
SPIKE_SPAN_WIDTHS = 0.25  # running-median span of the per-step series [contact widths]


@dataclass
class ConvergenceResult:
    """One convergence run.

    velocity_m_per_s: V [m/s] (signed); load_N_per_m: w; control: "force" or "slip";
    De: C/(K D) of the steady solution; width_m: steady contact width 2 D R [m];
    steady: dict quantity -> steady value (scaled, paper's frame);
    distance: dict quantity -> (n,) rolled distance since full load [contact widths];
    value: dict quantity -> (n,) transient values there; deviation: dict quantity ->
    (n,) the measure of the module docstring; measure: quantity -> a one-line
    description; within: quantity -> {"within_1pct": s | None, "within_0p1pct": s | None};
    final_deviation: quantity -> deviation at the end; scenario: the run's Scenario;
    wall_s: the run's wall time [s].
    """

    velocity_m_per_s: float
    load_N_per_m: float
    control: str
    De: float
    width_m: float
    steady: dict
    distance: dict
    value: dict
    deviation: dict
    measure: dict
    within: dict
    final_deviation: dict
    scenario: Scenario
    wall_s: float = 0.0
    notes: list = field(default_factory=list)

    def to_json(self) -> dict:
        """JSON-ready dict: one entry per quantity with ``within_1pct``, ``within_0p1pct``
        (contact widths or None), ``final_deviation``, ``steady``, ``measure``; plus
        ``run`` (V, w, De, contact width, control, notes)."""
        out = {q: {**self.within[q], "final_deviation": self.final_deviation[q],
                   "steady": self.steady[q], "measure": self.measure[q]} for q in self.within}
        out["run"] = dict(velocity_m_per_s=self.velocity_m_per_s, normal_load_N_per_m=self.load_N_per_m,
                          De=self.De, contact_width_m=self.width_m, control=self.control,
                          rolled_contact_widths=float(max(v[-1] for v in self.distance.values())),
                          wall_s=self.wall_s, notes=list(self.notes))
        return out

    def table(self) -> str:
        """Readable text table of the distances."""
        f = lambda x: "never" if x is None else f"{x:.3g}"
        rows = [f"V = {self.velocity_m_per_s:g} m/s, w = {self.load_N_per_m:g} N/m, "
                f"De = {self.De:.4g}, contact width 2a = {self.width_m * 1e3:.4g} mm "
                f"(distances in contact widths rolled since full load)",
                f"{'quantity':>10s} {'steady':>12s} {'within 1%':>10s} {'within 0.1%':>12s} "
                f"{'final dev':>10s}  measure"]
        for q in self.within:
            rows.append(f"{q:>10s} {self.steady[q]: .5e} {f(self.within[q]['within_1pct']):>10s} "
                        f"{f(self.within[q]['within_0p1pct']):>12s} {self.final_deviation[q]:10.2e}  "
                        f"{self.measure[q]}")
        notes = list(self.notes)
        floor = [q for q in self.within if self.within[q]["within_0p1pct"] is None
                 and self.final_deviation[q] > THRESHOLDS["within_0p1pct"]]
        if floor:
            notes.append(f"{', '.join(floor)}: the end state itself is off by more than 0.1% "
                         "(the resolution's floor, not a slow transient): raise --cells-per-contact")
        return "\n".join(rows + [f"  note: {n}" for n in notes])


def _control(scenario: Scenario, t: float) -> tuple[str, float]:
    m = scenario.motion_at(t)
    if scenario.tangential_force_N_per_m is not None:
        return "force", float(m["tangential_force_N_per_m"])
    return "slip", float(m["slip_velocity_m_per_s"])


def steady_target(scenario: Scenario, velocity_m_per_s: float, load_N_per_m: float,
                  control: str, value: float) -> tuple[dict, object, list]:
    """The steady moving-frame values (paper's frame, V > 0) for speed V [m/s] (sign
    mirrored), load w [N/m] and the tangential control (``"force"``: Q [N/m], or
    ``"slip"``: V - omega R [m/s]), from `steady.operating.operating_point` (the paper's
    Maxwell layer or a general law). Returns (values, normal solution, notes); values
    has D, L, delta_max, mu_R = (M_p - T)/W (eq. 4.1-4.2) and T (slip control) or delta
    (force control, below full sliding) when mu > 0."""
    from steady.operating import operating_point

    p = scenario.problem
    mu = p.friction_coefficient
    if control == "force":
        op = operating_point(p, velocity_m_per_s, load_N_per_m, tangential_force_N_per_m=value,
                             shear=mu > 0)
    else:  # |delta| >= 1 slides fully (T = mu W sgn delta), as the shear solve at delta = +-1
        op = operating_point(p, velocity_m_per_s, load_N_per_m, slip_velocity_m_per_s=value)
    out = dict(D=op.D, L=op.L, delta_max=op.delta_max)
    notes = []
    if mu > 0:
        if control == "force":
            if op.full_sliding:
                notes.append("full sliding under force control (|Q| >= mu w): creepage not compared")
            else:
                out["delta"] = op.creepage
        else:
            out["T"] = op.T
    out["mu_R"] = op.mu_R
    return out, op.normal, notes


def convergence_scenario(scenario: Scenario, *, velocity_m_per_s: float | None = None,
                         widths: float = 15.0, ramp_widths: float = 0.5,
                         fields_per_width: float = 4.0, **overrides) -> tuple[Scenario, dict]:
    """The constant-speed run from a virgin layer used by `convergence` (see module doc).

    velocity_m_per_s: V [m/s], default the last steady stretch's (its sign is kept when
    a magnitude is given); widths, ramp_widths: rolling after / during the load ramp
    [steady contact widths], widths in (0, 1e4], ramp_widths in (0, 100];
    fields_per_width: field snapshots per contact width of travel (Delta_max), (0, 64];
    overrides: `Scenario.with_overrides` settings (e.g. cells_per_contact=16).
    Returns (scenario, info) with info: V, w, control, value, steady (dict), D, width_m, De, t_ramp_s.
    """
    from steady.params import check_number

    from .check import last_steady_stretch
    from .scenario import parse_scenario

    widths = check_number("widths", widths, "contact widths", low=0.0, low_open=True, high=1e4)
    ramp_widths = check_number("ramp_widths", ramp_widths, "contact widths", low=0.0, low_open=True,
                               high=100.0)
    fields_per_width = check_number("fields_per_width", fields_per_width, "per contact width",
                                    low=0.0, low_open=True, high=64.0)
    t0, t1 = last_steady_stretch(scenario)
    m = scenario.motion_at(t1)
    V0 = float(m["velocity_m_per_s"])
    w = float(m["normal_load_N_per_m"])
    if velocity_m_per_s is None:
        V = V0
    else:
        V = check_number("velocity_m_per_s", velocity_m_per_s, "m/s", low=0.0, low_open=True)
        V = math.copysign(V, V0)
    control, value = _control(scenario, t1)
    if control == "slip" and velocity_m_per_s is not None:
        value = value / V0 * V  # keep the creepage (V - omega R)/V
    target, sol, notes = steady_target(scenario, V, w, control, value)
    p = scenario.problem
    width = 2.0 * sol.D * p.radius_m
    t_ramp = ramp_widths * width / abs(V)
    t_end = t_ramp + widths * width / abs(V)
    time = np.array([0.0, t_ramp, t_end])
    tang = np.array([0.0, value, value]) if control == "force" else np.full(3, value)
    new = dataclasses.replace(
        scenario, time_s=time, normal_load_N_per_m=np.array([0.0, w, w]),
        velocity_m_per_s=np.full(3, V),
        tangential_force_N_per_m=tang if control == "force" else None,
        slip_velocity_m_per_s=tang if control == "slip" else None,
        numerics=dataclasses.replace(scenario.numerics, dt_s=None),
        output=dataclasses.replace(scenario.output, field_interval_s=width / abs(V) / fields_per_width,
                                   checkpoint=False))
    text = (f"# convergence study of {scenario.source}: V = {V:g} m/s from a virgin layer, "
            f"load ramp over {ramp_widths:g} then {widths:g} contact widths\n" + new.to_toml())
    new = parse_scenario(text, source=f"{scenario.source} (convergence)")
    if overrides:
        new = new.with_overrides(**overrides)
    De = _deborah(p, abs(V), sol.D)
    return new, dict(V=V, w=w, control=control, value=value, steady=target, D=sol.D,
                     width_m=width, De=De, t_ramp_s=t_ramp, notes=notes)


def _deborah(problem, V: float, D: float) -> float:
    """The Deborah number of the normal layer at speed V [m/s] > 0 and contact size D:
    C/(K D) = V tau_n/(R D) for the paper's Maxwell layer (tau_n = eta_n/lambda_n), for a
    general law the same with its longest relaxation time; inf without relaxation (no
    layer dashpot, or a law without branches)."""
    if problem.is_maxwell:
        g = problem.groups(velocity_m_per_s=V, normal_load_N_per_m=1.0)  # De does not need w
        return g.C / (g.K * D) if g.K > 0 else math.inf
    tau = problem.scaled_layer()[0].tau
    return V * max(tau) / (problem.radius_m * D) if tau else math.inf


def _measure(q: str, x: np.ndarray, s: float, steady: dict, mu: float, W: float):
    """(deviation array, description) for quantity q (module docstring)."""
    D = steady["D"]
    if q == "L":
        return np.abs(x - s), "absolute |L - L_s|"
    if q in ("D", "delta_max"):
        return np.abs(x / s - 1.0), "relative"
    floor, name = {"mu_R": (0.0, "D_s"), "T": (0.01 * mu * W, "mu W"),
                   "delta": (0.01 * mu * D, "mu D_s")}[q]
    if abs(s) > floor and s != 0.0:
        return np.abs(x / s - 1.0), "relative"
    scale = {"mu_R": D, "T": mu * W, "delta": mu * D}[q]
    return np.abs(x - s) / scale, f"absolute over {name} (steady value ~ 0)"


def _despike(dist: np.ndarray, x: np.ndarray, span: float = SPIKE_SPAN_WIDTHS) -> np.ndarray:
    """Centred running median of a per-step series over ``span`` contact widths of travel.

    The per-step edges and moment flicker at grid scale (a sample in a few hundred jumps
    by up to ~1% at 16 cells per contact, as a cell enters or leaves the contact or the
    active window moves on); the median removes isolated samples, not the trend, and
    moves a distance by at most span/2.
    """
    from scipy.ndimage import median_filter

    step = float(np.median(np.diff(dist)))
    n = int(round(span / step)) if step > 0 else 1
    n += 1 - n % 2
    return median_filter(x, size=n, mode="nearest") if n > 1 else x


def _within(dist: np.ndarray, dev: np.ndarray, tol: float) -> float | None:
    """Smallest sample distance after which dev <= tol at every later sample; None if
    the last sample is outside."""
    if dev.size == 0 or not dev[-1] <= tol:
        return None
    bad = np.nonzero(~(dev <= tol))[0]
    i = 0 if bad.size == 0 else bad[-1] + 1
    return float(dist[i])


def convergence(scenario: Scenario, *, velocity_m_per_s: float | None = None, widths: float = 15.0,
                ramp_widths: float = 0.5, fields_per_width: float = 4.0,
                **overrides) -> ConvergenceResult:
    """Run the convergence study of a scenario (module docstring): constant speed from a
    virgin layer, distances to steady within 1% and 0.1% for D, L, Delta_max, T or delta, mu_R.

    Arguments as `convergence_scenario`. Raises ValueError for bad input or a scenario
    without a steady stretch; `transient.runner.SimulationError` if a step fails.
    """
    from steady.operating import layer_compliance, max_layer_penetration, rolling_friction

    from .runner import simulate

    scn, info = convergence_scenario(scenario, velocity_m_per_s=velocity_m_per_s, widths=widths,
                                     ramp_widths=ramp_widths, fields_per_width=fields_per_width,
                                     **overrides)
    res = simulate(scn)
    p = scn.problem
    R, Fs = p.radius_m, p.force_scale_N_per_m
    V = info["V"]
    sgn = 1.0 if V > 0 else -1.0
    width = info["width_m"]
    mu, W = p.friction_coefficient, info["w"] / Fs
    # the run's own scaled results (transient.runner.RunResult.raw: lengths over R,
    # forces over pi R E*/2, moments over pi E* R^2/2; speeds over R [1/s])
    d, xc = res.raw["diag"], res.raw["xc"]
    n_avg = max(1, int(round(1.0 / scn.numerics.cells_per_step)))  # one cell of travel (MODEL 5b)
    avg = lambda a: np.convolve(a, np.ones(n_avg) / n_avg, mode="full")[: a.size] if n_avg > 1 else a
    cl, cr = avg(d.contact_left), avg(d.contact_right)
    if sgn < 0:
        cl, cr = -cr, -cl
    with np.errstate(invalid="ignore", divide="ignore"):
        D = 0.5 * (cr - cl)
        L = (cr + cl) / (cr - cl)
    with np.errstate(invalid="ignore", divide="ignore"):
        mu_R = rolling_friction(sgn * avg(d.moment), 0.0, d.W)  # M includes -T
    values = dict(D=D, L=L, mu_R=mu_R)
    if "T" in info["steady"]:
        values["T"] = sgn * avg(d.T)
    if "delta" in info["steady"]:
        values["delta"] = avg(d.c) / (V / R)  # (V - omega R)/V
    dist_steps = np.abs(xc) / (width / R) - info["t_ramp_s"] * abs(V) / width
    # Delta_max from the field snapshots: v3/R = C P + z_n/R over the contact (docs/model.md 3)
    snap = res.snapshots
    dmax = max_layer_penetration(layer_compliance(p), snap["P"], snap["zn"], axis=1)
    ft = res.field_time_s
    dist_fields = np.abs(np.asarray(scn.position_at(ft))) / width - info["t_ramp_s"] * abs(V) / width
    out = dict(distance={}, value={}, deviation={}, measure={}, within={}, final_deviation={})
    for q in QUANTITIES:
        if q not in info["steady"]:
            continue
        if q == "delta_max":
            dist, x = dist_fields, dmax
        else:
            dist, x = dist_steps, values[q]
        keep = (dist >= 0) & np.isfinite(x)
        dist, x = dist[keep], x[keep]
        if q != "delta_max" and dist.size > 2:
            x = _despike(dist, x)
        dev, desc = _measure(q, x, info["steady"][q], info["steady"], mu, W)
        out["distance"][q], out["value"][q], out["deviation"][q] = dist, x, dev
        out["measure"][q] = desc
        # distances to 1e-6 contact widths (the sampling is coarser): no float noise in JSON
        out["within"][q] = {k: (None if (d := _within(dist, dev, tol)) is None else round(max(d, 0.0), 6))
                            for k, tol in THRESHOLDS.items()}
        out["final_deviation"][q] = float(dev[-1]) if dev.size else math.nan
    return ConvergenceResult(velocity_m_per_s=V, load_N_per_m=info["w"], control=info["control"],
                             De=info["De"], width_m=width, steady=info["steady"], scenario=scn,
                             wall_s=res.wall_s, notes=list(info["notes"]), **out)


def sweep(scenario: Scenario, velocities_m_per_s, **kwargs) -> list[ConvergenceResult]:
    """`convergence` at each speed [m/s] (magnitudes; the scenario's direction is kept)."""
    vs = [float(v) for v in velocities_m_per_s]
    if not vs:
        raise ValueError("sweep: no speeds given; give at least one V > 0 m/s")
    return [convergence(scenario, velocity_m_per_s=v, **kwargs) for v in vs]


def scaling_law(results: list[ConvergenceResult], quantity: str = "D",
                key: str = "within_1pct") -> dict:
    """Least-squares fit s = s0 + s1 De of the distances (contact widths) against the
    Deborah number, and the log-log slope d ln s / d ln De between the extreme points.
    Points with no distance (never within) are left out. Returns dict(De, s, s0, s1, slope)."""
    pts = [(r.De, r.within[quantity][key]) for r in results
           if quantity in r.within and r.within[quantity][key] is not None]
    De = np.array([a for a, _ in pts])
    s = np.array([b for _, b in pts])
    out = dict(quantity=quantity, key=key, De=De.tolist(), s=s.tolist(), s0=None, s1=None, slope=None)
    if len(pts) >= 2:
        A = np.vstack([np.ones_like(De), De]).T
        s0, s1 = np.linalg.lstsq(A, s, rcond=None)[0]
        i, j = int(np.argmin(De)), int(np.argmax(De))
        slope = (math.log(s[j] / s[i]) / math.log(De[j] / De[i])
                 if s[i] > 0 and s[j] > 0 and De[j] != De[i] else None)
        out.update(s0=float(s0), s1=float(s1), slope=slope)
    return out


def law_text(law: dict) -> str:
    """One line for a `scaling_law` result; says why a figure is missing (fewer than two
    speeds reached the 1% band, or a zero distance) instead of printing None."""
    n = len(law["De"])
    if law["s0"] is None:
        return f"no fit: {n} of the speeds reached the band (two are needed)"
    fit = f"s0 = {law['s0']:.4g}, s1 = {law['s1']:.4g} (widths; {n} points)"
    slope = ("log-log slope not defined (a zero distance or one Deborah number)"
             if law["slope"] is None else f"log-log slope {law['slope']:.3g}")
    return f"{fit}, {slope}"


def plot_convergence(result: ConvergenceResult, path) -> Path:
    """PNG: deviation from steady (log y) against rolled distance [contact widths]."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for q in result.deviation:
        dev = np.asarray(result.deviation[q])
        if not np.any(dev[np.isfinite(dev)] > 0):  # zero throughout (delta of free rolling):
            continue                                # below a log axis, left out of the legend
        d = np.maximum(dev, 1e-12)
        ax.semilogy(result.distance[q], d, label=f"{q} ({result.measure[q]})")
    for tol in THRESHOLDS.values():
        ax.axhline(tol, color="grey", lw=0.8, ls="--")
    ax.set_ylim(1e-6, None)  # a deviation of exactly 0 (e.g. delta = 0 both sides) sits below
    ax.set_xlabel("rolled distance since full load [contact widths 2a]")
    ax.set_ylabel("deviation from steady [1]")
    ax.set_title(f"convergence to steady: V = {result.velocity_m_per_s:g} m/s, De = {result.De:.3g}")
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_sweep(results: list[ConvergenceResult], path) -> Path:
    """PNG: the distances within 1% (top) and 0.1% (bottom) against De (log x), one
    colour and marker per quantity, the legend beside the panels, major ticks only."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import LogLocator, NullFormatter

    fig, axes = plt.subplots(2, 1, figsize=(8.5, 6.5), sharex=True)
    De = np.array([r.De for r in results])
    markers = "osd^vP*X"
    for ax, key, band in zip(axes, ("within_1pct", "within_0p1pct"), ("1%", "0.1%")):
        for i, q in enumerate(results[0].within):
            s = np.array([np.nan if r.within[q][key] is None else r.within[q][key] for r in results])
            ax.plot(De, s, "-", marker=markers[i % len(markers)], color=plt.get_cmap("tab10")(i),
                    label=q)
        ax.set_xscale("log")
        ax.xaxis.set_major_locator(LogLocator(base=10))
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_ylabel(f"distance to within {band}\n[contact widths 2a]", fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), title="quantity")
    axes[-1].set_xlabel("Deborah number De = C/(K D) [1]")
    axes[0].set_title("distance rolled until within 1% / 0.1% of steady")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# --- command line --------------------------------------------------------------------

def _speeds(text: str) -> list[float]:
    from steady.params import check_number

    parts = [s for s in text.split(",") if s.strip()]
    if not parts:
        raise ValueError(f"--sweep = {text!r} m/s: give speeds V1,V2,... each > 0 m/s")
    return [check_number("--sweep", _float(s), "m/s", low=0.0, low_open=True) for s in parts]


def _float(s: str):
    try:
        return float(s)
    except ValueError:
        return s


def register(subparsers) -> None:
    """Add `study` (sub-verb `convergence`) to a `viscoroll` parser."""
    p = subparsers.add_parser("study", help="studies built on transient runs",
                              description="Studies built on transient runs.")
    sub = p.add_subparsers(dest="study", required=True, metavar="STUDY")
    c = sub.add_parser(
        "convergence", help="rolled distance until the transient stays within 1%%/0.1%% of steady",
        description="Roll at the constant speed of the scenario's last steady stretch from a "
        "virgin layer and report, for D, L, Delta_max, T or delta and mu_R, the rolled distance "
        "(contact widths since full load) after which each stays within 1% and 0.1% of `steady`.")
    c.add_argument("scenario", help="scenario file (TOML; see docs/formats.md)")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.add_argument("--sweep", metavar="V1,V2,...", help="speeds [m/s]: one run each (Deborah sweep)")
    c.add_argument("--out", metavar="DIR", help="write the PNG plot(s) into DIR (created)")
    c.add_argument("--widths", type=float, default=15.0,
                   help="contact widths rolled after the load ramp (default 15)")
    c.add_argument("--cells-per-contact", type=int, default=None,
                   help="override numerics.cells_per_contact (cells per contact width)")
    c.add_argument("--cells-per-step", type=float, default=None,
                   help="override numerics.cells_per_step (cells of travel per step)")
    c.set_defaults(func=_cmd_convergence)


def _cmd_convergence(args) -> int:
    from .runner import SimulationError

    try:
        return _convergence_cli(args)
    except SimulationError as exc:
        print(f"viscoroll study: error: a run failed: {exc}", file=sys.stderr)
        return 3


def _convergence_cli(args) -> int:
    from .scenario import load_scenario

    scn = load_scenario(args.scenario)
    kw = dict(widths=args.widths)
    if args.cells_per_contact is not None:
        kw["cells_per_contact"] = args.cells_per_contact
    if args.cells_per_step is not None:
        kw["cells_per_step"] = args.cells_per_step
    out = None
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
    stem = Path(args.scenario).stem
    if args.sweep:
        results = sweep(scn, _speeds(args.sweep), **kw)
        laws = {q: scaling_law(results, q) for q in results[0].within}
        if out is not None:
            plot_sweep(results, out / f"{stem}_convergence_sweep.png")
            for r in results:
                plot_convergence(r, out / f"{stem}_convergence_V{abs(r.velocity_m_per_s):g}.png")
        if args.json:
            print(json.dumps({"sweep": [r.to_json() for r in results], "law": laws}))
        else:
            for r in results:
                print(r.table())
                print()
            print("fit s = s0 + s1 De of the 1% distances:")
            for q, law in laws.items():
                print(f"  {q:>10s}: {law_text(law)}")
        return 0
    r = convergence(scn, **kw)
    if out is not None:
        plot_convergence(r, out / f"{stem}_convergence.png")
    print(json.dumps(r.to_json()) if args.json else r.table())
    return 0
