"""Running a scenario: a Python loop over jitted diffrax chunks (output, progress,
checkpoints happen between chunks).

Units: the run's results stay in the simulator's scaled units in memory
(`RunResult.raw`, `RunResult.snapshots`); the one conversion to SI is `series_si`
(per-step series) and `fields_si` (field snapshots), applied where the results leave
the simulator: the run file's writer and the SI views of a `RunResult` (docs/model.md
section 3: lengths x R; stresses x pi E*/2; loads and forces per length x pi R E*/2;
moments and energies per length x pi E* R^2/2).
"""

from __future__ import annotations

import math
import os
import signal
import sys
import threading
import time as _time
from collections.abc import Mapping, MutableMapping
from dataclasses import dataclass, field
from types import SimpleNamespace

import jax
import numpy as np

from steady.operating import rolling_friction

from .model import Grid, Model, build_model
from .scenario import Scenario
from .compiled import run_chunk_cached
from .core.stepper import ENERGY_NAMES, Diagnostics, Failure, State, initial_state, stick_mask

__all__ = ["RunResult", "SimulationError", "simulate", "series_si", "fields_si", "STATE_KEYS",
           "run_to_file", "RunFileResult", "RunInterrupted", "reference_groups", "estimate_run",
           "RunEstimate", "fit_problems", "cadence"]

STATE_KEYS = State._fields
_SERIES_NAMES = ("time_s", "position_m", "velocity_m_per_s", "slip_velocity_m_per_s",
                 "omega_R_m_per_s", "normal_load_N_per_m", "tangential_force_N_per_m",
                 "moment_N", "contact_left_m", "contact_right_m")


class SimulationError(RuntimeError):
    """A step failed (no convergence, NaN, the contact left the window or the grid).
    The data up to the last good chunk is kept (in memory and in the file)."""


# the state's fields a snapshot holds (scaled, (n_grid,) each)
_SNAPSHOT_KEYS = ("zn", "zt", "P", "q")


class _SIView(MutableMapping):
    """A dict made on first use by ``convert()``: an SI view of a run's scaled results."""

    def __init__(self, convert):
        self._convert, self._dict = convert, None

    def _data(self) -> dict:
        if self._dict is None:
            self._dict, self._convert = self._convert(), None
        return self._dict

    def __getitem__(self, key):
        return self._data()[key]

    def __setitem__(self, key, value):
        self._data()[key] = value

    def __delitem__(self, key):
        del self._data()[key]

    def __iter__(self):
        return iter(self._data())

    def __len__(self):
        return len(self._data())

    def __repr__(self):
        return repr(self._data())


@dataclass
class RunResult:
    """What a run produced, kept in the simulator's scaled units (module docstring).

    raw: the per-step output, scaled: t (n,) [s], xc (n,) centre over R, diag a
    `Diagnostics` of (n,) arrays, energy (n, len(ENERGY_NAMES)) (empty when the run
    kept nothing, ``simulate(keep=False)``); field_time_s (k,) [s] and snapshots: the
    field snapshots, dict zn, zt, P, q -> (k, n_grid) scaled (as `State`);
    final: the last `State`; model and disc: the model and its `transient.model.Grid`;
    wall_s, compile_s: timings [s].

    SI views, the run file's names and units: ``series`` (name -> (n,), by `series_si`)
    and ``fields`` (name -> (k, n_grid), by `fields_si`), mappings converted on first
    use by the writer's own functions; ``x_m`` (n_grid,) [m], the grid's.
    """

    raw: dict
    field_time_s: np.ndarray
    snapshots: dict
    series: Mapping
    fields: Mapping
    final: State
    model: Model
    disc: Grid
    wall_s: float = 0.0
    compile_s: float = 0.0
    messages: list = field(default_factory=list)

    @property
    def x_m(self) -> np.ndarray:
        """Cell centres of the grid [m] (n_grid,), fixed frame."""
        return self.disc.x_m


def _si_views(scenario: Scenario, model: Model, raw: dict, snapshots: dict) -> tuple:
    """(series, fields): the SI views of a run's scaled output (`RunResult`), each
    converted on first use by `series_si` and `fields_si` (one snapshot at a time)."""
    def fields():
        rows = [fields_si(scenario, model, _snapshot_state({n: v[i] for n, v in snapshots.items()}))
                for i in range(len(snapshots["P"]))] if snapshots else []
        return {n: np.stack([r[n] for r in rows]) for n in rows[0]} if rows else {}

    return _SIView(lambda: series_si(scenario, raw) if raw else {}), _SIView(fields)


def _snapshot_state(arrays: dict) -> State:
    """A `State` holding only a snapshot's fields (zn, zt, P, q), for `fields_si`."""
    return State(**{k: arrays.get(k) for k in STATE_KEYS})


def series_si(scenario: Scenario, raw: dict) -> dict:
    """Per-step raw chunk output (scaled: t, xc, diag a `Diagnostics` of (n,) arrays,
    energy) -> the SI series of the HDF5 layout: the one conversion of the series."""
    p = scenario.problem
    R, Fs, Ms = p.radius_m, p.force_scale_N_per_m, p.moment_scale_N
    d = raw["diag"]._asdict()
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
        # mu_R = m/(w R) = M/W (eq. 4.2; the step's M includes -T), 0 while unloaded
        "rolling_friction_coefficient": np.where(
            d["W"] > 0, rolling_friction(d["moment"], 0.0, np.where(d["W"] > 0, d["W"], 1.0)), 0.0),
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


def fields_si(scenario: Scenario, model: Model, y: State) -> dict:
    """Field snapshot of a state (its zn, zt, P, q) on the whole grid -> SI (n_grid,)
    each, the one conversion of the fields; the stick mask is the step's
    (`transient.core.stepper.stick_mask`)."""
    p = scenario.problem
    S = p.stress_scale_Pa
    P, q = np.asarray(y.P), np.asarray(y.q)
    stick = np.asarray(stick_mask(model, P, q))
    return {
        "pressure_Pa": P * S,
        "shear_Pa": q * S,
        "dashpot_normal_m": np.asarray(y.zn) * p.radius_m,
        "dashpot_shear_m": np.asarray(y.zt) * p.radius_m,
        "stick_mask": stick.astype(np.int8),
    }


def _state_to_numpy(y: State) -> dict:
    """The state as the checkpoint's arrays (the diagnostics as one float64 vector,
    `Diagnostics.to_vector`: the checkpoint format of docs/formats.md)."""
    return {k: (v.to_vector() if k == "diag" else np.asarray(v)) for k, v in zip(STATE_KEYS, y)}


def _state_from_numpy(d: dict) -> State:
    return State(*(Diagnostics.from_vector(d[k]) if k == "diag" else np.asarray(d[k])
                   for k in STATE_KEYS))


class _Progress:
    """A one-line progress bar on stderr (no dependency)."""

    def __init__(self, total: int, enabled: bool):
        self.total, self.enabled, self.t0 = total, enabled, _time.perf_counter()
        self.last = -1.0
        self.first = None  # (time, steps) at the first update: after the first chunk

    def update(self, done: int, t: float):
        now = _time.perf_counter()
        if self.first is None:
            self.first = (now, done)
        if not self.enabled or (now - self.last < 0.25 and done < self.total):
            return
        self.last = now
        frac = done / max(self.total, 1)
        bar = "#" * int(30 * frac)
        el = now - self.t0
        # the rate since the first chunk, which holds the compilation (a first run of a
        # size class: counted as step time, the estimate was 20x long on a long run)
        # (none before a second update: the first chunk's rate, compilation included,
        # said 14 s for a 0.4 s rest of the quick start)
        t1, d1 = self.first
        eta = ("-" if done < self.total and done <= d1 else
               f"{(self.total - done) * (now - t1) / (done - d1) if done > d1 else 0.0:.1f} s")
        sys.stderr.write(f"\r[{bar:<30}] {100 * frac:5.1f}%  step {done}/{self.total}  "
                         f"t = {t:.4g} s  elapsed {el:.1f} s  eta {eta} ")
        sys.stderr.flush()

    def close(self):
        if self.enabled:
            sys.stderr.write("\n")


# Bytes of field snapshots one chunk may hold (4 float64 state fields of n_grid cells
# per snapshot, on the device and once more on the host): the chunk is shortened to
# stay below, so that the memory does not grow with the grid, i.e. with the travel.
CHUNK_FIELD_BYTES = 16 * 2**20


def cadence(out, dt: float, n_total: int, n_grid: int | None = None) -> tuple[int, int, int]:
    """(chunk, snap_every, field_every) in steps for output settings `out` and step dt [s].

    Fields every `field_every` steps. Chunks of chunk_steps >= field_every hold a
    multiple of field_every steps, snapshots inside (snap_every = field_every); shorter
    chunks keep chunk_steps (a flush and checkpoint each: a run with rare snapshots
    must not go unsaved for long), snapshots at chunk ends (snap_every = chunk) with
    field_every rounded to a multiple of the chunk. With n_grid given, a chunk holds
    at most CHUNK_FIELD_BYTES of snapshots (fewer snapshots per chunk, never fewer
    than one)."""
    field_every = max(1, int(round(out.field_interval_s / dt)))
    if out.chunk_steps >= field_every:
        snaps = max(1, round(out.chunk_steps / field_every))
        if n_grid is not None:
            snaps = max(1, min(snaps, CHUNK_FIELD_BYTES // (4 * 8 * n_grid)))
        chunk = field_every * snaps
        snap_every = field_every
    else:
        chunk = snap_every = out.chunk_steps
        field_every = chunk * max(1, round(field_every / chunk))
    chunk = min(chunk, snap_every * math.ceil(n_total / snap_every))
    return chunk, snap_every, field_every


class _DeferredInterrupt:
    """Ctrl-C (SIGINT) during a run's chunks, honoured at the next chunk boundary.

    The first Ctrl-C only sets a flag (and says so on stderr); the chunk loop raises
    `KeyboardInterrupt` after the chunk's series, fields and checkpoint are written, so
    that the file ends on a consistent step. A second Ctrl-C interrupts at once (the
    previous handler is back). Python's own handler raises wherever the interpreter
    happens to be when XLA returns: inside a writer call, or inside a finaliser, where
    the exception is printed as "ignored" and the run went on (found by a new-user
    run). Installed only in the main thread and over Python's default handler (a
    caller's own handler, a Dask worker thread: left as they are)."""

    def __init__(self):
        self.hit = False
        self._old = None

    def __enter__(self):
        if (threading.current_thread() is threading.main_thread()
                and signal.getsignal(signal.SIGINT) is signal.default_int_handler):
            self._old = signal.signal(signal.SIGINT, self._handler)
        return self

    def _handler(self, signum, frame):
        self.hit = True
        signal.signal(signal.SIGINT, self._old)
        # os.write: a print here could re-enter a print the signal interrupted
        os.write(2, b"\nviscoroll: Ctrl-C: stopping after this chunk "
                    b"(press it again to stop at once)\n")

    def check(self):
        """Raise `KeyboardInterrupt` if Ctrl-C came since the last check."""
        if self.hit:
            raise KeyboardInterrupt

    def __exit__(self, *exc):
        if self._old is not None and signal.getsignal(signal.SIGINT) == self._handler:
            signal.signal(signal.SIGINT, self._old)
        return False


def simulate(scenario: Scenario, *, writer=None, progress: bool = False, elastic: bool = True,
             resume: tuple | None = None, stop_after_steps: int | None = None,
             keep: bool = True, built: tuple | None = None) -> RunResult:
    """Run a scenario from a virgin, unloaded layer to its end time.

    Ctrl-C (in the main thread) takes effect at the end of the chunk in progress,
    after its results and checkpoint are written (`_DeferredInterrupt`); a second
    Ctrl-C at once. Either way `KeyboardInterrupt` reaches the caller.

    writer: an `transient.output.RunWriter` (or None): series appended and flushed
    after every chunk, fields at the output cadence, a checkpoint per chunk.
    resume: (state dict, step) from a checkpoint, to continue a run.
    elastic: False switches off the bodies' elasticity (reference mode, eq. 2.5).
    stop_after_steps: stop (cleanly) after this many steps (tests, benchmarks).
    keep: hold the series and field snapshots in memory (``RunResult.series``,
    ``.fields``); False (with a writer) streams them to the file only, so that the
    memory does not grow with the run's length (the result's dicts are then empty).
    built: the (model, grid) of `build_model(scenario, elastic=elastic)`, if built.
    The result stays scaled in memory (`RunResult`; its SI views convert on use).
    Sets JAX up for the run (`transient.configure_jax`).
    Raises `SimulationError` when a step fails (after writing what came before).
    """
    with _DeferredInterrupt() as interrupt:
        return _simulate(scenario, writer, progress, elastic, resume, stop_after_steps, keep,
                         built, interrupt)


def _simulate(scenario, writer, progress, elastic, resume, stop_after_steps, keep, built,
              interrupt: _DeferredInterrupt) -> RunResult:
    """The body of `simulate` (its arguments, positionally, and the interrupt flag)."""
    from . import configure_jax

    configure_jax()
    model, disc = built if built is not None else build_model(scenario, elastic=elastic)
    dt, n_total = disc.dt_s, disc.n_steps
    out = scenario.output
    chunk, snap_every, field_every = cadence(out, dt, n_total, model.n_grid)
    if resume is not None:
        y = _state_from_numpy(resume[0])
        done = int(resume[1])
    else:
        y, done = initial_state(model), 0
    if stop_after_steps is not None:
        n_total = min(n_total, stop_after_steps)
    raws, ftimes, snaps = [], [], []  # scaled, kept when keep
    bar = _Progress(n_total, progress)
    wall0 = _time.perf_counter()
    compile_s = 0.0
    compiled_before, done0 = _compiled_count(), done
    f8 = np.float64  # host scalars and arrays in: no eager JAX operation (each compiles)
    t_stop = np.asarray(n_total * dt, f8)
    if not keep and writer is None:
        raise ValueError("keep=False needs a writer (the results would be lost)")
    if done == 0:
        _append_fields(writer, ftimes, snaps, 0.0, scenario, model, y, keep)
    while done < n_total:
        k = min(chunk, n_total - done)
        t0, t1 = done * dt, (done + k) * dt
        tc = _time.perf_counter()
        y_new, raw, rawf = run_chunk_cached(model, y, np.asarray(t0, f8), np.asarray(dt, f8), t_stop,
                                            chunk, snap_every)
        raw = jax.tree_util.tree_map(lambda v: np.asarray(v)[:k], raw)
        if compile_s == 0.0:
            compile_s = _time.perf_counter() - tc
        failed = raw["diag"].failed != Failure.NONE
        nd = int(np.argmax(failed)) + 1 if failed.any() else k
        fail = Failure(int(raw["diag"].failed[nd - 1]))
        good = nd if fail == Failure.NONE else nd - 1
        si = series_si(scenario, jax.tree_util.tree_map(lambda v: v[:good], raw))
        bad = _first_nonfinite(si)  # a non-finite result the failure codes missed
        if bad is not None:
            good, bad_name = bad
            si = {kk: v[:good] for kk, v in si.items()}
        if keep:
            raws.append(jax.tree_util.tree_map(lambda v, g=good: v[:g], raw))
        if writer is not None and good > 0:
            writer.append_series(si)
        # field snapshots inside the chunk (at its every snap_every-th step)
        for j in range(min(good, k) // snap_every):
            if (done + (j + 1) * snap_every) % field_every:
                continue
            snap = _snapshot_state({n: rawf[n][j] for n in _SNAPSHOT_KEYS})
            _append_fields(writer, ftimes, snaps, t0 + (j + 1) * snap_every * dt,
                           scenario, model, snap, keep)
        if bad is not None:  # before any failed step (those rows are not in si)
            if writer is not None:
                writer.flush()
            bar.close()
            raise SimulationError(
                f"step {done + good + 1} at t = {float(raw['t'][good]):.6g} s: a non-finite value "
                f"(NaN or inf) in {bad_name}; it was not written; likely cause: the scaled "
                "problem overflows (extreme moduli, loads or rates: see `viscoroll run "
                "--dry-run` warnings)")
        if fail != Failure.NONE:
            t_fail = float(raw["t"][nd - 1])
            d = jax.tree_util.tree_map(lambda v: v[nd - 1], raw["diag"])
            res = (d.error_normal, d.error_tangential)
            if writer is not None:
                writer.flush()
            bar.close()
            raise SimulationError(
                f"step {done + nd} at t = {t_fail:.6g} s: {fail.message} "
                f"(normal residual {res[0]:.3g}, tangential residual {res[1]:.3g}; "
                f"normal iterations {int(d.iterations_normal)}, stick/slip "
                f"iterations {int(d.iterations_tangential)})"
                + (_SOLVER_HINT.format(n=scenario.numerics) if fail in (Failure.NORMAL_NOT_CONVERGED,
                                                                  Failure.TANGENTIAL_NOT_CONVERGED) else ""))
        y = y_new
        done += k
        if done == n_total and done % field_every:
            _append_fields(writer, ftimes, snaps, t1, scenario, model, y, keep)
        if writer is not None:
            if out.checkpoint:
                writer.write_checkpoint(done, t1, _state_to_numpy(y))
            writer.flush()
        bar.update(done, t1)
        interrupt.check()
    bar.close()
    wall = _time.perf_counter() - wall0
    if writer is not None:  # (the model's time includes the file's writes)
        _record_timing(scenario, disc, wall, compile_s, min(chunk, n_total - done0),
                       n_total - done0, compiled_now=_compiled_count() > compiled_before)
    raw = jax.tree_util.tree_map(lambda *v: np.concatenate(v), *raws) if raws else {}
    snapshots = {n: np.stack([s[n] for s in snaps]) for n in _SNAPSHOT_KEYS} if snaps else {}
    series, fields = _si_views(scenario, model, raw, snapshots)
    return RunResult(raw=raw, field_time_s=np.asarray(ftimes), snapshots=snapshots,
                     series=series, fields=fields, final=y, model=model, disc=disc,
                     wall_s=wall, compile_s=compile_s)


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C during `run_to_file`: the file was flushed, closed and left incomplete.
    ``path``; ``has_checkpoint``: whether ``resume=True`` can continue it."""

    def __init__(self, path: str, has_checkpoint: bool):
        super().__init__(path)
        self.path, self.has_checkpoint = path, has_checkpoint


@dataclass
class RunFileResult:
    """What `run_to_file` did: the file, the discretisation, timings [s], the step a
    resumed run started from (None for a new run) and the comparison of the steady
    end state with `steady` (a `transient.check.CheckReport`, or None with the reason
    in ``check_note``)."""

    path: str
    disc: Grid
    wall_s: float
    compile_s: float
    resumed_at_step: int | None = None
    check: object | None = None
    check_note: str | None = None


def reference_groups(scenario: Scenario) -> dict:
    """Groups at the run's reference state (stored as the file's ``groups_*``): the
    final speed (or the peak speed when it ends at rest) and the final load (or the
    peak load); a static run uses V = 1 m/s (K, K1 per m/s, docs/formats.md)."""
    m = scenario.motion_at(scenario.t_end)
    V = abs(float(m["velocity_m_per_s"])) or scenario.peak_speed
    w = float(m["normal_load_N_per_m"]) or scenario.peak_load
    if V == 0:
        V = 1.0
    if not scenario.problem.is_maxwell:  # a general layer law has no K, C, K1, C1 (issue 9)
        p, nan = scenario.problem, float("nan")
        return dict(K=nan, C=nan, W=w / p.force_scale_N_per_m, K1=nan, C1=nan, beta=p.beta,
                    mu=p.friction_coefficient, V_ref_m_per_s=V, w_ref_N_per_m=w)
    g = scenario.problem.groups(velocity_m_per_s=V, normal_load_N_per_m=w)
    return dict(K=g.K, C=g.C, W=g.W, K1=g.K1, C1=g.C1, beta=g.beta, mu=g.mu,
                V_ref_m_per_s=V, w_ref_N_per_m=w)


def run_to_file(scenario: Scenario, path, *, resume: bool = False, overwrite: bool = False,
                progress: bool = False, check: bool = True, built: tuple | None = None,
                on_resume=None) -> RunFileResult:
    """Run a scenario into a run file (what `viscoroll run` does), in bounded memory.

    path: the HDF5 file (docs/formats.md). resume: continue the incomplete file at
    its last checkpoint; overwrite: replace an existing file (atomically: the old
    file stays until the new one holds a checkpoint, `transient.output`); neither:
    an existing file is refused (`RunExistsError`). Another process writing the
    same file: `RunBusyError` (a ValueError). progress: a progress bar on stderr.
    check: compare the steady end state with `steady` (new runs only), read back
    from the file (one snapshot, the series' last rows). built: (model, grid) if the
    caller built them already. on_resume(step, t_s): called when a resume starts. The
    series and fields go to the file chunk by chunk and are not kept
    (`simulate(keep=False)`). Resume compares the parsed scenario with the stored one
    (comments and layout do not count).

    Raises `SimulationError` after closing the file marked incomplete (every step
    before the failed one is in it), `RunInterrupted` on Ctrl-C (likewise).
    """
    from . import __version__, configure_jax
    from .output import NonFiniteError, RunWriter

    configure_jax()
    path = str(path)
    model, disc = built if built is not None else build_model(scenario)
    start = None
    if resume:
        text = _stored_text_if_same(path, scenario)
        differs = _grid_differs(path, disc)   # before the writer opens (and locks) the file
        writer, state, step, t = RunWriter.resume(path, scenario_text=text)
        n_file = int(np.shape(state["P"])[-1])
        if n_file != model.n_grid or differs:  # e.g. a file of a version with other grid rules
            writer.close(complete=False)
            what = (f"a grid of {n_file} cells, and this version lays the scenario on "
                    f"{model.n_grid} cells" if n_file != model.n_grid else
                    f"a grid whose {differs} differs from this version's layout of the scenario")
            raise ValueError(
                f"{path}: its checkpoint is on {what} (the file was written by viscoroll "
                f"{_writer_version(path)}); it cannot be resumed here: start again with "
                "--overwrite")
        start = (state, step)
        if on_resume is not None:
            on_resume(int(step), float(t))
    else:
        writer = RunWriter(path, scenario_text=scenario.text, version=__version__,
                           groups=reference_groups(scenario),
                           x_m=disc.x_m,
                           attrs=dict(dx_m=disc.dx_m, dt_s=disc.dt_s, n_steps=disc.n_steps,
                                      n_window=disc.n_win,
                                      reference_length_m=disc.reference_length_m),
                           overwrite=overwrite)
    try:
        result = simulate(scenario, writer=writer, progress=progress, resume=start, keep=False,
                          built=(model, disc))
    except KeyboardInterrupt:
        has = writer.has_checkpoint
        writer.close(complete=False)
        raise RunInterrupted(path, has) from None
    except NonFiniteError as exc:  # the writer refused a row: nothing of it was written
        writer.close(complete=False)
        raise SimulationError(str(exc)) from exc
    except BaseException:
        writer.close(complete=False)
        raise
    writer.close(complete=True)
    done = RunFileResult(path=path, disc=disc, wall_s=result.wall_s, compile_s=result.compile_s,
                         resumed_at_step=None if start is None else int(start[1]))
    if check and start is None:
        try:
            done.check = _check_file(scenario, path)
        except ValueError as exc:
            done.check_note = str(exc)
    return done


def _grid_differs(path, disc) -> str:
    """'' when the run file's grid (cell centres x_m, window, reference length, step) is
    the one `build_model` lays out now, else the name of what differs. A checkpoint on
    another layout (a version whose rules differ: fig2.toml's window 104 -> 96 cells,
    the grid 4 cells apart on the same count) would resume on shifted cells, silently
    wrong (an independent review: mu_R off by 8.6 %)."""
    import h5py

    try:
        with h5py.File(path, "r") as f:
            x = f["x_m"][()] if "x_m" in f else None
            a = dict(f.attrs)
    except OSError:
        return ""   # RunWriter.resume says what is wrong with the file
    if x is None or x.shape != disc.x_m.shape or not np.allclose(x, disc.x_m, rtol=0,
                                                                 atol=1e-9 * disc.dx_m):
        return "cell centres x_m"
    for key, now in (("n_window", disc.n_win), ("reference_length_m", disc.reference_length_m),
                     ("dt_s", disc.dt_s), ("n_steps", disc.n_steps)):
        if key in a and not np.isclose(float(a[key]), float(now), rtol=1e-12, atol=0):
            return f"{key} ({float(a[key]):.12g}, now {float(now):.12g})"
    return ""


def _writer_version(path) -> str:
    """The viscoroll version that wrote the run file (its root attribute), or "?"."""
    import h5py

    try:
        with h5py.File(path, "r") as f:
            v = f.attrs.get("viscoroll_version", "?")
    except OSError:
        return "?"
    return v.decode() if isinstance(v, bytes) else str(v)


def _stored_text_if_same(path, scn) -> str:
    """The scenario text stored in the run file `path` when it parses to the same TOML
    document as the given scenario's (comments and layout do not matter), so that
    `RunWriter.resume` accepts it; a different document is a ValueError; a file that
    cannot be read returns the scenario's own text (resume then reports the file)."""
    import tomllib

    import h5py

    try:
        with h5py.File(path, "r") as f:
            stored = str(f.attrs["scenario_toml"])
    except (OSError, KeyError):
        return scn.text
    try:
        same = tomllib.loads(stored) == tomllib.loads(scn.text)
    except tomllib.TOMLDecodeError:
        same = False
    if not same:
        raise ValueError(f"{path}: the file was written for a different scenario text (the "
                         "parsed TOML differs; comments and layout do not count); resume needs "
                         "the same scenario (or --overwrite)")
    return stored


def _check_file(scenario: Scenario, path: str):
    """`transient.check.check_result` on the run file, reading only what it compares:
    the series from shortly before the last snapshot of the last steady stretch to its
    end, and that snapshot (h5py reads the one row it indexes)."""
    import h5py

    from .check import check_result, last_steady_stretch

    t0, t1 = last_steady_stretch(scenario)
    with h5py.File(path, "r") as f:
        ft = f["field_time_s"][()]
        tt = f["time_s"]
        fi = int(np.searchsorted(ft, t1 * (1 + 1e-12) + 1e-15, side="right")) - 1
        n = tt.shape[0]
        hi = min(n, int(np.searchsorted(tt[()], t1 * (1 + 1e-12) + 1e-15, side="right")))
        lo = 0 if fi < 0 else max(0, min(hi - 8, int(np.searchsorted(tt[()], ft[fi])) - 2))
        series = {k: f[k][lo:n] for k in f if k in _SERIES_NAMES}
        view = SimpleNamespace(series=series, field_time_s=ft, x_m=f["x_m"][()],
                               fields={k: f[k] for k in ("pressure_Pa", "dashpot_normal_m") if k in f})
        return check_result(scenario, view)


@dataclass(frozen=True)
class RunEstimate:
    """What a run will take, before it runs (`estimate_run`; `viscoroll run --dry-run`).

    n_steps, n_snapshots (field snapshots, the initial one included), n_chunks;
    wall_s: estimated wall time of the whole process [s] (start-up, compilation or the
    program's load from the cache, the steps, the output and the closing check; this
    machine's costs); file_bytes: estimated file size (fields compressed: the cells away
    from the contact and the travel hold zeros); file_bytes_max: without compression;
    peak_memory_bytes: estimated peak resident memory of the process; cached: whether
    the chunk program is in the compilation cache (None: not known, or the cache off);
    compile_s: the compilation a first run of the size class pays [s] (this machine's
    recorded median, `_calibration`)."""

    n_steps: int
    n_snapshots: int
    n_chunks: int
    wall_s: float
    file_bytes: float
    file_bytes_max: float
    peak_memory_bytes: float
    cached: bool | None = None
    compile_s: float | None = None

    def describe(self) -> str:
        """One line, SI with binary prefixes."""
        c = _COMPILE_S if self.compile_s is None else self.compile_s
        comp = {True: "its compiled program is in the cache",
                False: f"a first run of this size class: about {c:.2g} s of it compiling",
                None: f"compilation included, about {c:.2g} s"}[self.cached]
        return (f"{self.n_steps} steps in {self.n_chunks} chunk{'s' * (self.n_chunks != 1)}, "
                f"{self.n_snapshots} field snapshot{'s' * (self.n_snapshots != 1)}; estimated wall time {self.wall_s:.3g} s{_long(self.wall_s)} ({comp}), file "
                f"{_bytes(self.file_bytes)} (at most {_bytes(self.file_bytes_max)} "
                f"uncompressed), peak memory {_bytes(self.peak_memory_bytes)}")


def _long(seconds: float) -> str:
    """' (about 1.2 hours)' and the like for durations of an hour or more, else ''."""
    for unit, size in (("days", 86400.0), ("hours", 3600.0)):
        if seconds >= size:
            n = seconds / size
            return f" (about {n:.2g} {unit})" if n < 10 else f" (about {n:.0f} {unit})"
    return ""


def _bytes(b: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB"):
        if b < 1024 or unit == "TiB":
            return f"{b:.3g} {unit}"
        b /= 1024
    return f"{b:.3g} TiB"  # pragma: no cover


# Cost model of a run on a 2-core x86 machine (benchmarks/bench_run.py measures it):
# a process with JAX loaded and one chunk compiled; the time per step grows with the
# window (dense (n_win, n_win) products in the contact iterations) and the grid (every
# cell's layer advanced each step); a chunk's and a snapshot's fixed costs (transfer, SI
# conversion, HDF5 writes); compilation. Fitted on the machine of 2026-12-24 (AMD EPYC,
# 2 cores; benchmarks/README.md): warm runs of the start-up at 32-512 cells per contact
# (windows 72-1152 cells) took 0.75, 1.19, 3.50 and 16.6 s whole, first runs 4.9 s (32
# cells) and 18.9 s (512). The earlier sessions' machine was about twice as slow: there,
# expect up to twice the estimate.
_BASE_RSS = 600e6          # [B] (a first run's peak: compilation; a cached run's is ~300 MB)
_STEP_S = (3.8e-5, 6.6e-10, 3.5e-8)  # [s] per step: a + b n_win^2 + c n_grid
_CHUNK_S = 2.0e-3          # [s] per chunk
_SNAP_S = 5.0e-5           # [s] per snapshot, plus its bytes at _WRITE_BPS
_WRITE_BPS = 200e6         # [B/s] compressing and writing field data
_START_S = 0.4             # [s] the process: Python, numpy, scipy, JAX and the package imported
_COMPILE_S = 4.0           # [s] a chunk program not in the cache: diffrax imported, traced, compiled
_LOAD_S = 0.2              # [s] a chunk program from the cache (this machine's executable loaded)
_CHECK_S = 0.1             # [s] the closing steady comparison
_SERIES_BYTES = 8 * (len(Diagnostics._fields) + len(ENERGY_NAMES) + 2)  # one step, in the chunk output

# The cost model learns this machine (another machine, another load): each finished run
# records, in the compiled-program cache (`transient.compiled.cache_folder`), the ratio
# of its measured step time to `_step_cost`'s, and its compile time when it compiled its
# program; `estimate_run` scales the steps by the median ratio of this machine's last
# `_CALIBRATION_KEEP` runs and takes the median compile time (the constants above until
# a run has been recorded).
_CALIBRATION_FILE = "timings.json"
_CALIBRATION_KEEP = 20


def _compiled_count() -> int:
    """Programs XLA has compiled in this process (`transient.compiled.STATS`)."""
    from .compiled import STATS

    return STATS["compiled"]


def _step_cost(n_win: int, n_grid: int) -> float:
    """The cost model's seconds a step, before calibration."""
    return _STEP_S[0] + _STEP_S[1] * n_win ** 2 + _STEP_S[2] * n_grid


def _run_cost(scenario: Scenario, disc: Grid, steps: float, chunks: float | None = None,
              snapshots: float | None = None) -> float:
    """The cost model's seconds for `steps` steps, `chunks` chunks and `snapshots` field
    snapshots (by default the steps' share of the run's chunks and snapshots), before
    calibration: `estimate_run`'s and `_record_timing`'s one formula."""
    from .output import FIELDS

    chunk, _, field_every = cadence(scenario.output, disc.dt_s, disc.n_steps, disc.n_grid)
    row_bytes = sum(np.dtype(v[1]).itemsize for v in FIELDS.values()) * disc.n_grid
    chunks = steps / chunk if chunks is None else chunks
    snapshots = steps / field_every if snapshots is None else snapshots
    return (steps * _step_cost(disc.n_win, disc.n_grid) + chunks * _CHUNK_S
            + snapshots * (_SNAP_S + row_bytes / _WRITE_BPS))


def _calibration_file():
    """(path, this machine's key) of the timings file, or (None, None) without a cache
    or with ``VISCOROLL_TIMINGS=off`` (the test suite's: its runs are not the user's)."""
    from .compiled import _machine, cache_folder

    if os.environ.get("VISCOROLL_TIMINGS", "").lower() in ("off", "0", "none", "false"):
        return None, None
    folder = cache_folder()
    if folder is None:
        return None, None
    try:
        return os.path.join(folder, _CALIBRATION_FILE), _machine()
    except Exception:  # no backend: nothing to key on
        return None, None


def _read_calibration(path) -> dict:
    import json

    try:
        with open(path) as f:
            data = json.load(f)
        return data if isinstance(data, dict) else {}
    except (OSError, ValueError):  # none yet, or not ours: the constants
        return {}


# the recorded values believed (others, e.g. a hand-edited or another version's file,
# are left out): step-time ratios and compile times [s]
_CALIBRATION_RANGE = {"step": (1e-3, 1e3), "compile_s": (1e-2, 3600.0)}


def _calibration() -> tuple[float, float]:
    """(step-time factor, compile seconds) of this machine: medians of its recorded runs
    (entries out of `_CALIBRATION_RANGE` or not numbers left out), else (1, `_COMPILE_S`)."""
    path, key = _calibration_file()
    mine = _read_calibration(path).get(key, {}) if path else {}
    mine = mine if isinstance(mine, dict) else {}

    def med(name, default):
        lo, hi = _CALIBRATION_RANGE[name]
        xs = mine.get(name)
        xs = [float(x) for x in xs if isinstance(x, (int, float)) and not isinstance(x, bool)
              and lo <= x <= hi] if isinstance(xs, list) else []
        return float(np.median(xs)) if xs else default
    return med("step", 1.0), med("compile_s", _COMPILE_S)


def _record_timing(scenario, disc, wall: float, first_s: float, first_steps: int, steps: int,
                   *, compiled_now: bool) -> None:
    """Record a finished run's ratio of measured to modelled time after its first chunk
    (steps, chunks, snapshots: `_run_cost`), and its compile time when it compiled, for
    `_calibration`; a run too short to measure (< 100 steps or 0.2 s after its first
    chunk) records no ratio. Written atomically (a temporary file renamed); a failure to
    write is ignored (a run does not depend on it)."""
    import json
    import tempfile

    rest = steps - first_steps
    path, key = _calibration_file()
    if path is None or steps <= 0:
        return
    sample = {}
    if rest >= 100 and wall - first_s > 0.2:
        sample["step"] = (wall - first_s) / _run_cost(scenario, disc, rest)
    if compiled_now:
        ratio = sample.get("step", _calibration()[0])
        sample["compile_s"] = max(first_s - ratio * _run_cost(scenario, disc, first_steps), 0.1)
    if not sample:
        return
    tmp = None
    try:
        data = _read_calibration(path)
        mine = data.get(key)
        if not isinstance(mine, dict):   # another format's entry: replaced
            mine = data[key] = {}
        for k, v in sample.items():
            old = mine.get(k) if isinstance(mine.get(k), list) else []
            mine[k] = (old + [float(v)])[-_CALIBRATION_KEEP:]
        fd, tmp = tempfile.mkstemp(prefix=".timings-", dir=os.path.dirname(path))
        with os.fdopen(fd, "w") as f:
            json.dump(data, f)
        os.chmod(tmp, 0o644)   # (mkstemp's 0600: other users of a shared cache read it)
        os.replace(tmp, path)
        tmp = None
    except Exception:  # anything: a finished run never fails on its timings
        pass
    finally:
        if tmp is not None:
            try:
                os.remove(tmp)
            except OSError:
                pass


def estimate_run(scenario: Scenario, disc: Grid, model: Model | None = None) -> RunEstimate:
    """Steps, wall time, file size and peak memory of `run_to_file` for a scenario
    discretised as `disc` (`build_model`'s summary); a model of this machine's costs,
    good to a factor of about 2 (benchmarks/README.md). The wall time is the whole
    process's (start-up and the closing check included); with the `model`, whether its
    chunk program is in the compilation cache already (`transient.compiled`) sets the
    compilation's share (a first run of a size class pays about 4 s), else a first run
    is assumed."""
    from .compiled import program_cached
    from .output import FIELDS, SERIES

    n = disc.n_steps
    chunk, snap_every, field_every = cadence(scenario.output, disc.dt_s, n, disc.n_grid)
    cached = (None if model is None else
              program_cached(model, initial_state(model), chunk, snap_every))
    n_chunks = math.ceil(n / chunk)
    n_snap = 1 + n // field_every + (1 if n % field_every else 0)
    lo, hi = scenario.position_range_m
    travel = min(disc.n_grid, int((hi - lo) / disc.dx_m) + disc.n_win)  # cells the layer creeps on
    n_f8 = sum(1 for v in FIELDS.values() if v[1] == "f8")
    row_bytes = sum(np.dtype(v[1]).itemsize for v in FIELDS.values()) * disc.n_grid
    series_bytes = n * sum(np.dtype(v[1]).itemsize for v in SERIES.values())
    # compressed: the contact fields (pressure, shear, stick) over the window, the
    # dashpot fields over the travel so far (half of it on average), gzip with shuffle
    # taking smooth float64 data to about half (an upper-side figure: measured 0.1-0.3
    # on long rolls); ~300 B of chunk index and header per dataset row
    packed = 0.5 * 8 * (2 * disc.n_win + (n_f8 - 2) * 0.5 * travel) + disc.n_win \
        + 300 * len(FIELDS)
    file_bytes = 1e5 + series_bytes + n_snap * min(packed, row_bytes)
    file_max = 1e5 + series_bytes + n_snap * row_bytes
    factor, compile_s = _calibration()
    wall = (_START_S + (_LOAD_S if cached else compile_s) + _CHECK_S
            + factor * _run_cost(scenario, disc, n, n_chunks, n_snap))
    per_chunk = chunk * (_SERIES_BYTES + 8 * len(SERIES)) * 3 \
        + (chunk // snap_every) * 4 * 8 * disc.n_grid * 2
    memory = (_BASE_RSS + 4 * 8 * disc.n_win ** 2 + 12 * 8 * disc.n_grid + per_chunk
              + 2 * row_bytes)
    return RunEstimate(n_steps=n, n_snapshots=n_snap, n_chunks=n_chunks, wall_s=wall,
                       file_bytes=file_bytes, file_bytes_max=file_max, peak_memory_bytes=memory,
                       cached=cached, compile_s=compile_s)


def fit_problems(estimate: RunEstimate, folder: str) -> list[str]:
    """The reasons a run would not fit this machine: its file against the free space
    of `folder`, its memory against the available memory; each names the setting to
    change. Empty when it fits."""
    import shutil

    problems = []
    try:
        free = shutil.disk_usage(folder or ".").free
    except OSError:
        free = None
    if free is not None and estimate.file_bytes > 0.9 * free:
        problems.append(
            f"the run file would take about {_bytes(estimate.file_bytes)}, more than the "
            f"{_bytes(free)} free in {folder or '.'}: raise output.field_interval_s (fewer field "
            "snapshots) or shorten the run, or pass --force to go ahead")
    avail = _available_memory()
    if avail is not None and estimate.peak_memory_bytes > 0.9 * avail:
        problems.append(
            f"the run would need about {_bytes(estimate.peak_memory_bytes)} of memory, more than "
            f"the {_bytes(avail)} available: lower output.chunk_steps or numerics.cells_per_contact "
            "(or window_contact_widths), or pass --force to go ahead")
    return problems


def _available_memory() -> float | None:
    """MemAvailable of /proc/meminfo [B], or None where there is none."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024
    except OSError:
        pass
    return None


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


def _append_fields(writer, ftimes, snaps, t, scenario, model, y, keep=True):
    """A field snapshot of state y at t [s]: kept scaled (if keep), written in SI."""
    if keep:
        ftimes.append(t)
        snaps.append({n: np.asarray(getattr(y, n)) for n in _SNAPSHOT_KEYS})
    if writer is not None:
        snap = fields_si(scenario, model, y)
        writer.append_fields(np.array([t]), {k: v[None, :] for k, v in snap.items()})
