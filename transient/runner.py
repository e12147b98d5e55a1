"""Running a scenario: a Python loop over jitted diffrax chunks (output, progress,
checkpoints happen between chunks), with the results converted to SI.

SI conversions (MODEL.md section 3): lengths x R; stresses x pi E*/2; loads and
forces per length x pi R E*/2; moments and energies per length x pi E* R^2/2.
"""

from __future__ import annotations

import math
import sys
import time as _time
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
import numpy as np

from .model import Discretisation, Model, build_model
from .scenario import Scenario
from .stepper import DIAG_NAMES, ENERGY_NAMES, FAIL_MESSAGES, State, initial_state, run_chunk

__all__ = ["RunResult", "SimulationError", "simulate", "series_si", "fields_si", "STATE_KEYS"]

STATE_KEYS = State._fields


class SimulationError(RuntimeError):
    """A step failed (no convergence, NaN, the contact left the window or the grid).
    The data up to the last good chunk is kept (in memory and in the file)."""


@dataclass
class RunResult:
    """What a run produced, in SI.

    series: dict name -> (n_steps,) arrays (names as in the HDF5 file);
    field_time_s (k,), fields: dict name -> (k, n_grid); x_m (n_grid,);
    final: the last `State` (scaled); model, disc: the discretisation;
    wall_s, compile_s: timings.
    """

    series: dict
    field_time_s: np.ndarray
    fields: dict
    x_m: np.ndarray
    final: State
    model: Model
    disc: Discretisation
    wall_s: float = 0.0
    compile_s: float = 0.0
    messages: list = field(default_factory=list)


def series_si(scenario: Scenario, raw: dict) -> dict:
    """Per-step raw chunk output (scaled) -> the SI series of the HDF5 layout."""
    p = scenario.problem
    R, Fs, Ms = p.radius_m, p.force_scale_N_per_m, p.moment_scale_N
    d = {k: raw["diag"][:, i] for i, k in enumerate(DIAG_NAMES)}
    e = {k: raw["energy"][:, i] for i, k in enumerate(ENERGY_NAMES)}
    stored = d["stored"] * Ms
    ext = e["external"] * Ms
    dn, dt_, fr = e["dashpot_normal"] * Ms, e["dashpot_shear"] * Ms, e["friction"] * Ms
    return {
        "time_s": raw["t"],
        "position_m": raw["xc"] * R,
        "velocity_m_per_s": d["V"] * R,
        "slip_velocity_m_per_s": d["c"] * R,
        "omega_R_m_per_s": (d["V"] - d["c"]) * R,
        "normal_load_N_per_m": d["W"] * Fs,
        "tangential_force_N_per_m": d["T"] * Fs,
        "moment_N": d["moment"] * Ms,
        # mu_R = m/(w R) = M/W (eq. 4.2), 0 while unloaded
        "rolling_friction_coefficient": np.where(d["W"] > 0, d["moment"] / np.where(d["W"] > 0, d["W"], 1.0), 0.0),
        "layer_penetration_max_m": d["v3_max"] * R,
        "contact_left_m": d["contact_left"] * R,
        "contact_right_m": d["contact_right"] * R,
        "stick_left_m": d["stick_left"] * R,
        "stick_right_m": d["stick_right"] * R,
        "stick_fraction": d["stick_fraction"],
        "approach_m": d["gamma"] * R,
        "external_work_J_per_m": ext,
        "stored_energy_J_per_m": stored,
        "dashpot_dissipation_normal_J_per_m": dn,
        "dashpot_dissipation_shear_J_per_m": dt_,
        "friction_dissipation_J_per_m": fr,
        "energy_residual_J_per_m": ext - stored - dn - dt_ - fr,
        "energy_discretisation_J_per_m": e["discretisation"] * Ms,
        "iterations_normal": d["iterations_normal"],
        "iterations_tangential": d["iterations_tangential"],
    }


def fields_si(scenario: Scenario, y: State) -> dict:
    """Field snapshot of a state on the whole grid, SI (n_grid,) each."""
    p = scenario.problem
    S = p.stress_scale_Pa
    P, q = np.asarray(y.P), np.asarray(y.q)
    mu = p.friction_coefficient
    bound = mu * P
    # the same stick test as the step's diagnostics (transient.stepper.step)
    stick = (P > 0) & (bound - np.abs(q) > 1e-9 * (bound.max() if bound.size else 0.0))
    return {
        "pressure_Pa": P * S,
        "shear_Pa": q * S,
        "dashpot_normal_m": np.asarray(y.zn) * p.radius_m,
        "dashpot_shear_m": np.asarray(y.zt) * p.radius_m,
        "stick_mask": stick.astype(np.int8),
    }


def _state_to_numpy(y: State) -> dict:
    return {k: np.asarray(v) for k, v in zip(STATE_KEYS, y)}


def _state_from_numpy(d: dict) -> State:
    return State(*(jnp.asarray(d[k]) for k in STATE_KEYS))


class _Progress:
    """A one-line progress bar on stderr (no dependency)."""

    def __init__(self, total: int, enabled: bool):
        self.total, self.enabled, self.t0 = total, enabled, _time.perf_counter()
        self.last = -1.0

    def update(self, done: int, t: float):
        now = _time.perf_counter()
        if not self.enabled or (now - self.last < 0.25 and done < self.total):
            return
        self.last = now
        frac = done / max(self.total, 1)
        bar = "#" * int(30 * frac)
        el = _time.perf_counter() - self.t0
        eta = el / frac - el if frac > 0 else 0.0
        sys.stderr.write(f"\r[{bar:<30}] {100 * frac:5.1f}%  step {done}/{self.total}  "
                         f"t = {t:.4g} s  elapsed {el:.1f} s  eta {eta:.1f} s ")
        sys.stderr.flush()

    def close(self):
        if self.enabled:
            sys.stderr.write("\n")


def simulate(scenario: Scenario, *, writer=None, progress: bool = False, elastic: bool = True,
             resume: tuple | None = None, stop_after_steps: int | None = None) -> RunResult:
    """Run a scenario from a virgin, unloaded layer to its end time.

    writer: an `transient.output.RunWriter` (or None): series appended and flushed
    after every chunk, fields at the output cadence, a checkpoint per chunk.
    resume: (state dict, step) from a checkpoint, to continue a run.
    elastic: False switches off the bodies' elasticity (reference mode, eq. 2.5).
    stop_after_steps: stop (cleanly) after this many steps (tests, benchmarks).
    Raises `SimulationError` when a step fails (after writing what came before).
    """
    model, disc = build_model(scenario, elastic=elastic)
    dt, n_total = disc.dt_s, disc.n_steps
    out = scenario.output
    # fields every `field_every` steps. Chunks of chunk_steps >= field_every hold a
    # multiple of field_every steps, snapshots inside (snap_every = field_every); shorter
    # chunks keep chunk_steps (a flush and checkpoint each: a run with rare snapshots
    # must not go unsaved for long), snapshots at chunk ends (snap_every = chunk) with
    # field_every rounded to a multiple of the chunk.
    field_every = max(1, int(round(out.field_interval_s / dt)))
    if out.chunk_steps >= field_every:
        chunk = field_every * max(1, round(out.chunk_steps / field_every))
        snap_every = field_every
    else:
        chunk = snap_every = out.chunk_steps
        field_every = chunk * max(1, round(field_every / chunk))
    chunk = min(chunk, snap_every * math.ceil(n_total / snap_every))
    if resume is not None:
        y = _state_from_numpy(resume[0])
        done = int(resume[1])
    else:
        y, done = initial_state(model), 0
    if stop_after_steps is not None:
        n_total = min(n_total, stop_after_steps)
    x_m = model.x_grid * scenario.problem.radius_m
    series: dict[str, list] = {}
    ftimes, fields = [], {}
    bar = _Progress(n_total, progress)
    wall0 = _time.perf_counter()
    compile_s = 0.0
    f8 = jnp.float64
    t_stop = jnp.asarray(n_total * dt, f8)
    if done == 0:
        _append_fields(writer, ftimes, fields, 0.0, fields_si(scenario, y))
    while done < n_total:
        k = min(chunk, n_total - done)
        t0, t1 = done * dt, (done + k) * dt
        tc = _time.perf_counter()
        y_new, raw, rawf = run_chunk(model, y, jnp.asarray(t0, f8), jnp.asarray(dt, f8), t_stop,
                                     chunk, snap_every)
        raw = {kk: np.asarray(v)[:k] for kk, v in raw.items()}
        if compile_s == 0.0:
            compile_s = _time.perf_counter() - tc
        failed = raw["diag"][:, DIAG_NAMES.index("failed")] > 0
        nd = int(np.argmax(failed)) + 1 if failed.any() else k
        fail = int(raw["diag"][nd - 1, DIAG_NAMES.index("failed")])
        good = nd if fail == 0 else nd - 1
        si = series_si(scenario, {kk: v[:good] for kk, v in raw.items()})
        bad = _first_nonfinite(si)  # a non-finite result the failure codes missed
        if bad is not None:
            good, bad_name = bad
            si = {kk: v[:good] for kk, v in si.items()}
        for name, v in si.items():
            series.setdefault(name, []).append(v)
        if writer is not None and good > 0:
            writer.append_series(si)
        # field snapshots inside the chunk (at its every snap_every-th step)
        for j in range(min(good, k) // snap_every):
            if (done + (j + 1) * snap_every) % field_every:
                continue
            snap = State(zn=rawf["zn"][j], zt=rawf["zt"][j], P=rawf["P"][j], q=rawf["q"][j],
                         xc=None, gamma=None, diag=None, energy=None)
            _append_fields(writer, ftimes, fields, t0 + (j + 1) * snap_every * dt,
                           fields_si(scenario, snap))
        if bad is not None:  # before any failed step (those rows are not in si)
            if writer is not None:
                writer.flush()
            bar.close()
            raise SimulationError(
                f"step {done + good + 1} at t = {float(raw['t'][good]):.6g} s: a non-finite value "
                f"(NaN or inf) in {bad_name}; it was not written; likely cause: the scaled "
                "problem overflows (extreme moduli, loads or rates: see `viscoroll run "
                "--dry-run` warnings)")
        if fail:
            t_fail = float(raw["t"][nd - 1])
            d = raw["diag"][nd - 1]
            res = (d[DIAG_NAMES.index("error_normal")], d[DIAG_NAMES.index("error_tangential")])
            if writer is not None:
                writer.flush()
            bar.close()
            raise SimulationError(
                f"step {done + nd} at t = {t_fail:.6g} s: {FAIL_MESSAGES.get(fail, 'unknown failure')} "
                f"(normal residual {res[0]:.3g}, tangential residual {res[1]:.3g}; "
                f"normal iterations {int(d[DIAG_NAMES.index('iterations_normal')])}, stick/slip "
                f"iterations {int(d[DIAG_NAMES.index('iterations_tangential')])})"
                + (_SOLVER_HINT.format(n=scenario.numerics) if fail in (1, 2) else ""))
        y = y_new
        done += k
        if done == n_total and done % field_every:
            _append_fields(writer, ftimes, fields, t1, fields_si(scenario, y))
        if writer is not None:
            if out.checkpoint:
                writer.write_checkpoint(done, t1, _state_to_numpy(y))
            writer.flush()
        bar.update(done, t1)
    bar.close()
    wall = _time.perf_counter() - wall0
    cat = {k: np.concatenate(v) for k, v in series.items()}
    return RunResult(series=cat, field_time_s=np.asarray(ftimes),
                     fields={k: np.stack(v) for k, v in fields.items()}, x_m=x_m, final=y,
                     model=model, disc=disc, wall_s=wall, compile_s=compile_s)


# Likely cause and remedy of a non-converged per-step solve (failure codes 1, 2).
_SOLVER_HINT = ("; likely cause: the iteration budget numerics.max_iterations = {n.max_iterations} "
                "is too small for numerics.tolerance = {n.tolerance:g} (raise max_iterations, or "
                "loosen tolerance if the residual is already small), or the step is too large "
                "for the contact to settle (lower numerics.cells_per_step or dt_s)")


def _first_nonfinite(si: dict):
    """(row, series name) of the first row of the SI series with a NaN or inf, or None."""
    rows = [(int(np.argmax(~np.isfinite(v))), k) for k, v in si.items()
            if v.dtype.kind == "f" and not np.all(np.isfinite(v))]
    return min(rows) if rows else None


def _append_fields(writer, ftimes, fields, t, snap):
    ftimes.append(t)
    for k, v in snap.items():
        fields.setdefault(k, []).append(v)
    if writer is not None:
        writer.append_fields(np.array([t]), {k: v[None, :] for k, v in snap.items()})
