"""Batched transient runs: many operating points on one grid of cells, one compiled program.

`run_batch` runs the convergence study's protocol (the tables of
`transient.study.convergence_scenario`: virgin layer, load ramp, rolling at constant
speed) for a batch of points with `transient.core.batched.run_batch_chunk`: the step of a
single run (`transient.core.stepper.step`) vmapped over the points inside one diffrax
solve. The points share the grid's cell counts (scaled units, docs/model.md section 4):
the window from the widest of the points' windows in cells, the grid from the longest of
their travels in cells (`batch_models`); each point keeps its own cell, dx_i =
2 a_est_i/cells_per_contact, and its own step dt_i = cells_per_step dx_i R_i/|V_i|, those
of its run alone, so that a batch is the same discretisation as its points run one by one
(tests/test_batch.py: equal to the solvers' tolerance, step counts included); and its own
parameters (layer rates, friction, beta, control tables: leaves of
`transient.model.Model`). One log kernel serves all, scaled to each point's cell and
reference length (`Model.G_scale`, `G_shift`). All run the same number of lockstep steps (the largest point's); a
point's steps after its end time are skipped. A point that fails (a failure code, a non-finite
value) stops at the failing step and is reported; the others go on.

Shapes, so that the batches of a sweep share one compiled program: the window is
rounded up to a bucket (`_window_bucket`), the grid to GRID_BUCKET, the chunk to STEP_BUCKET steps,
and a short batch is padded with inert lanes (``pad_to``). Where the travel is long
against the window, each lane works on its own sliding part of the grid (`_LocalGrid`:
the window and one chunk's travel, moved along between chunks), so that the per-step
work on the layer's cells does not grow with the rolled distance.

End state (as `transient.check`): the mean over the last max(8, 1/cells_per_step) steps
of the edges, moment, T and slip velocity, mirrored into the paper's frame for V < 0;
Delta_max the mean of the step's max v3/R over those steps (`check` reads it from the
last field snapshot); pmax from the last pressure. Approach (as
`transient.study.convergence`): the rolled distance since full load, in steady contact
widths, after which D, L, mu_R stay within 1% (L: 0.01 absolute) of
`steady.operating.operating_point`.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from steady.operating import rolling_friction

__all__ = ["run_batch", "batch_models"]


def _point_scenario(scenario, values: dict, widths: float, ramp_widths: float):
    """The point's protocol scenario on the scenario's materials: the convergence
    study's (`transient.study.convergence_scenario`, the same tables: tested), built here
    from one steady solve; returns (scenario, info, steady `OperatingPoint`)."""
    from steady.operating import operating_point

    from .sweep import _split, with_dotted

    V, w, key, cv, dotted = _split(values)
    base = with_dotted(scenario, dotted)
    p = base.problem
    force = key in (None, "tangential_force_ratio", "tangential_force_N_per_m")
    # the steady reference: D, L, Delta_max, mu_R need the shear only under slip control
    op = operating_point(p, V, w, shear=not force, **({key: cv} if key else {}))
    width = 2.0 * op.D * p.radius_m
    t_ramp = ramp_widths * width / abs(V)
    t_end = t_ramp + widths * width / abs(V)
    if force:  # the force ramps with the load (Q/w constant); a slip is held from t = 0
        Q = {None: 0.0, "tangential_force_N_per_m": cv,
             "tangential_force_ratio": cv * p.friction_coefficient * w}[key]
        tang = dict(tangential_force_N_per_m=np.array([0.0, Q, Q]), slip_velocity_m_per_s=None)
    else:
        tang = dict(tangential_force_N_per_m=None, slip_velocity_m_per_s=np.full(3, cv * V))
    for a in tang.values():
        if a is not None:
            a.setflags(write=False)
    scn = dataclasses.replace(
        base, time_s=np.array([0.0, t_ramp, t_end]), velocity_m_per_s=np.full(3, V),
        normal_load_N_per_m=np.array([0.0, w, w]), **tang,
        numerics=dataclasses.replace(base.numerics, dt_s=None),
        output=dataclasses.replace(base.output, field_interval_s=t_end, checkpoint=False))
    info = dict(V=V, w=w, width_m=width, t_ramp_s=t_ramp)
    return scn, info, op


def _sizing_half_width(scn, op):
    """The point's steady half-width for the grid's sizing (`build_model`'s half_width)
    from its reference `op`, where it is the solve that build_model would repeat: the
    paper's Maxwell layer (its steady solve at the protocol's peak, load w and speed V);
    else None (a bare contact takes Hertz's, a general law its creep estimate)."""
    return op.D if (scn.problem.is_maxwell and scn.problem.layer is not None) else None


# shape buckets: batches whose sizes round to the same buckets share one compiled program
GRID_BUCKET = 64    # grid cells
STEP_BUCKET = 64    # lockstep steps per chunk


def _round_up(n: int, k: int) -> int:
    return -(-int(n) // k) * k


def _window_bucket(n: int) -> int:
    """The window's bucket: the smallest of 8, 12, 16, 24, 32, 48, ... (2^k and 1.5 2^k)
    >= n (coarse, so that the batches of a sweep, whose largest contacts differ by some
    ten percent, share one; at most 1.5 times the cells)."""
    b = 8
    while b < n:
        b = b * 3 // 2 if b & (b - 1) == 0 else b * 4 // 3
    return b


def batch_models(scenarios: list, half_widths: list | None = None):
    """Per-point `Model`s on one grid of cells (module docstring), and per-point (dt [s],
    n_steps). Returns (models, dts, n_steps, G) with G the kernel (n_win, n_win) that
    every point applies scaled (`Model.G_scale`, `G_shift`). half_widths: per point, its
    steady contact half-width over R where the caller has solved it (`build_model`'s
    half_width: no second solve of the same problem), or None.

    Each point keeps its own cell (dx_i = 2 a_est_i/cells_per_contact), grid (its
    travel, in its cells), step and reference length ell_i (from its own window): those
    of its run alone. The batch shares the cell counts: the window from the widest of
    the points' windows (in cells), widened to its bucket (`_window_bucket`; the extra
    cells split over both ends, the grid extended by as many cells before x0, the cell
    centres kept), and the grid from the longest, padded at its end to a multiple of
    GRID_BUCKET, so that the batches of a sweep share a compiled program. Extra window
    cells lie outside the contact (P = 0 there): the solution is the same to the
    solvers' tolerance; extra grid cells at the end are never reached. The log kernel
    of cells dx with reference length ell is G(dx, ell) = dx (G1 + ln(ell/dx) J) (G1
    that of unit cells and ell, J the matrix of ones; `transient.core.kernels`), so
    every point's is G(dx_i, ell_i) = s_i G(dx_0, ell_0) + c_i J with s_i = dx_i/dx_0
    and c_i = dx_i ln(r_i/r_0), r = ell/dx: one shared G. Both are None (G as it is)
    where every point has s_i = 1, c_i = 0 (the same cells and ell)."""
    from .core.kernels import default_reference_length, log_kernel_matrix
    from .model import build_model, grid_layout, reference_length, time_step, widen_window

    hw = half_widths or [None] * len(scenarios)
    built = [build_model(s, half_width=h) for s, h in zip(scenarios, hw)]
    num = scenarios[0].numerics
    R = np.array([s.problem.radius_m for s in scenarios])
    a_est = np.array([g.a_est for _, g in built])  # the points' grids, over R
    a_max = np.array([g.a_max for _, g in built])
    rng = np.array([s.position_range_m for s in scenarios]) / R[:, None]
    # each point's own window (its run's), then the batch's: the widest, in cells
    raws = [grid_layout(num, a, b, r)[1] for a, b, r in zip(a_est, a_max, rng)]
    n_raw = max(raws)
    lay = [grid_layout(num, a, b, r, min_window=n_raw) for a, b, r in zip(a_est, a_max, rng)]
    # the buckets (docstring): the window widened, half the extra cells before the start
    n_win = _window_bucket(n_raw)
    dxs = [dx for dx, _, _, _ in lay]
    wide = [widen_window(n_raw, x0, ng, dx, n_win) for dx, _, x0, ng in lay]
    n_grid = _round_up(max(ng for _, _, ng in wide), GRID_BUCKET)
    # the reference length of each point's run alone: from its own unwidened window
    ells = [reference_length(num, r, raw, dx) for r, raw, dx in zip(R, raws, dxs)]
    G = log_kernel_matrix(n_win, dxs[0], ells[0])
    scale = [dx / dxs[0] for dx in dxs]
    # r = ell/dx: with the default reference length, a function of the window's cell count
    # alone (`default_reference_length` of it in cells: equal counts give equal r exactly)
    r = ([default_reference_length(float(raw)) for raw in raws] if num.reference_length_m is None
         else [e / dx for e, dx in zip(ells, dxs)])
    shift = [dx * (math.log(ri) - math.log(r[0])) for ri, dx in zip(r, dxs)]
    same = (all(k == 1.0 for k in scale), all(c == 0.0 for c in shift))
    models, dts, steps = [], [], []
    for (m, _), s, r, dx, (_, x0, _), k, c in zip(built, scenarios, R, dxs, wide, scale, shift):
        V_peak = float(np.abs(np.asarray(s.velocity_m_per_s)).max())
        dt, n = time_step(num, dx, r, V_peak, float(s.time_s[-1]))
        dts.append(dt)
        steps.append(n)
        # the point's own model (its layer laws, tables, friction) on the batch's cells
        models.append(dataclasses.replace(
            m, G=np.zeros(()), G_scale=None if same[0] else np.asarray(k, np.float64),
            G_shift=None if same[1] else np.asarray(c, np.float64),
            dx=np.asarray(dx, np.float64), x0=np.asarray(x0, np.float64), n_grid=n_grid,
            n_win=n_win))
    return models, np.array(dts), np.array(steps), G


# lockstep steps per call on sliding local grids (the local grid holds a chunk's travel; 128:
# half the calls of 64 and their host work, 2-3 % of a batch, for 64 cells more a lane)
LOCAL_CHUNK = 128


class _LocalGrid:
    """Each lane's sliding part of the batch's grid: n cells (a multiple of GRID_BUCKET)
    starting at the grid's cell start[i], so that the per-step work on the layer of every
    cell (`transient.core.stepper.advance_layer` and the energy terms) covers the window
    and the travel of one chunk instead of the whole travel. After each chunk `follow`
    moves a lane's part forward (in its direction of motion) so that its window starts
    `back` cells from the trailing end: the cells left behind are dropped, the cells
    entering ahead are virgin (zero state; nothing has touched them). The protocol rolls
    at a speed of constant sign, so a dropped cell never re-enters the window: the
    window's results (pressure, shear, edges, forces, moment) are those of the whole grid
    to the solvers' tolerance (tests/test_batch.py); the energies and stored energy of the
    dropped cells are not tracked (the batch reports neither). A window that reaches a
    local end fails the point (Failure.GRID_END), it does not go wrong silently."""

    def __init__(self, n, back, x0, dx, n_win, start, sign):
        self.n, self.back, self.x0, self.dx, self.n_win = n, back, x0, dx, n_win
        self.start, self.sign = start, sign

    @classmethod
    def fit(cls, models, chunk: int, sign, dts, rates):
        """The local grids for the lanes' `models` (one per lane, on the batch's cells:
        `batch_models`; None when no smaller than the grid): sign (lanes,) of the speed,
        dts [s] and rates |V|/R [1/s] (lanes,). Each lane's cells are its own (dx, x0)."""
        n_win, n_grid = models[0].n_win, models[0].n_grid
        dx = np.array([float(m.dx) for m in models])
        x0 = np.array([float(m.x0) for m in models])
        chunk = min(chunk, LOCAL_CHUNK)
        travel = int(math.ceil(float(np.max(rates * dts / dx)) * chunk))  # cells per chunk
        back = n_win // 2
        n = _round_up(back + n_win + n_win // 2 + travel + 4, GRID_BUCKET)
        if n >= n_grid:
            return None
        i_x = np.round(-x0 / dx).astype(np.int64)  # the cylinder's start x = 0
        start = np.where(sign > 0, i_x - n_win // 2 - back, i_x + n_win // 2 + back - n)
        return cls(n, back, x0, dx, n_win, start.astype(np.int64), sign)

    def origins(self):
        """x0 of each lane's local grid (lanes,), scaled: the grid's cells kept."""
        return self.x0 + self.dx * self.start

    def follow(self, y, xc, mid):
        """The state with each lane's local grid moved after its window (class
        docstring); xc, mid (lanes,): the cylinder's position and its contact's centre
        offset at the chunk's end, scaled (the end state's, on the host). A lane whose
        position is not finite (a failed point's) stays where it is."""
        at = (xc + mid - self.origins()) / self.dx
        ok = np.isfinite(at)
        i0 = np.round(np.where(ok, at, 0.0)).astype(np.int64) - self.n_win // 2
        target = np.where(self.sign > 0, self.back, self.n - self.n_win - self.back)
        s = np.where(ok & (self.sign * (i0 - target) > 0), i0 - target, 0)   # only forward
        if not s.any():
            return y
        self.start = self.start + s
        return _moved(y, np.asarray(s, np.int32), self.n)


def _moved(y, s, n: int):
    """y with each lane's grid fields (leaves (lanes, ..., n)) moved by s (lanes,) cells:
    lane i's cell j takes the old cell j + s_i, zero beyond the end (virgin cells); one
    compiled gather on the device for the whole state (`_moved_program`), not a host
    round trip per field."""
    return _moved_program()(y, s, n)


@functools.cache
def _moved_program():
    import jax
    import jax.numpy as jnp

    def moved(y, s, n):
        src = jnp.arange(n, dtype=jnp.int32)[None, :] + s[:, None]
        inside = (src >= 0) & (src < n)
        src = jnp.clip(src, 0, n - 1)

        def move(a):
            if a.ndim < 2 or a.shape[-1] != n:
                return a            # not a grid field
            shape = (a.shape[0],) + (1,) * (a.ndim - 2) + (n,)
            got = jnp.take_along_axis(a, jnp.broadcast_to(src.reshape(shape), a.shape), axis=-1)
            return jnp.where(inside.reshape(shape), got, jnp.zeros((), a.dtype))

        return jax.tree_util.tree_map(move, y)

    return jax.jit(moved, static_argnums=2)


def run_batch(scenario, points: list, *, widths: float, ramp_widths: float,
              chunk_steps: int | None = None, pad_to: int | None = None) -> list:
    """Run a batch of points [(index, values)] (values: the sweep's operating keys and
    dotted scenario keys) of the base ``scenario``; returns [(index, status, message,
    values)] with values the transient mode's `transient.sweep.SWEEP_VARIABLES`.
    chunk_steps: lockstep steps per compiled call (default: the scenario's
    output.chunk_steps); pad_to: run at least this many lanes (the sweep's batch_size:
    its last batch then shares the others' program)."""
    from . import configure_jax

    # an explicit entry point (a sweep's worker process starts here): float64, XLA's CPU
    # options before JAX starts its backend (Dask workers then compile what this
    # process does: the same bits); the compilation cache is the caller's
    configure_jax(compilation_cache=False)
    import jax

    from .core.batched import run_batch_chunk
    from .core.stepper import Failure, initial_state
    from .study import _despike, _measure, _within
    from .sweep import STATUS, _nan_values, point_warnings

    out, live = [], []
    for index, values in points:
        try:
            live.append((index, *_point_scenario(scenario, values, widths, ramp_widths)))
        except (ValueError, ArithmeticError, RuntimeError, np.linalg.LinAlgError) as exc:
            out.append((index, STATUS["failed"], f"{type(exc).__name__}: {exc}", _nan_values("transient")))
    if not live:
        return out
    scns = [s for _, s, _, _ in live]
    # the sizing solve of each model is the steady reference just solved (the same
    # `steady.solve_normal` problem for the paper's Maxwell layer: peak load and speed)
    models, dts, steps, G = batch_models(scns, [_sizing_half_width(s, op) for _, s, _, op in live])
    B = len(models)
    # inert lanes up to pad_to (never live: t_stop = -inf), so that a sweep's last, short
    # batch runs the program of the others
    n_lanes = max(B, int(pad_to or 0))
    models = models + [models[0]] * (n_lanes - B)
    n_max = int(steps.max())
    chunk = int(chunk_steps or scns[0].output.chunk_steps)
    sign = np.array([1.0 if info["V"] > 0 else -1.0 for _, _, info, _ in live]
                    + [1.0] * (n_lanes - B))
    dts_l = np.concatenate([dts, np.full(n_lanes - B, dts[0])])
    loc = _LocalGrid.fit(models, chunk, sign, dts_l,
                         np.array([abs(info["V"]) / s.problem.radius_m for _, s, info, _ in live]
                                  + [0.0] * (n_lanes - B)))
    if loc is not None:  # each lane on its own sliding part of the grid (`_LocalGrid`)
        chunk = min(chunk, LOCAL_CHUNK)
        models = [dataclasses.replace(m, n_grid=loc.n) for m in models]
    else:  # the run in one call if chunk_steps allows, rounded up to a bucket (lockstep
        chunk = min(chunk, _round_up(n_max, STEP_BUCKET))  # steps with no live point: skipped)
    # stacked on the host and put on the device once (an eager jnp.stack per leaf cost
    # a dispatch each, 30 ms a batch); every chunk input a committed device array, so
    # that no chunk compiles the program again for another input placement
    mb = jax.tree_util.tree_map(lambda *xs: np.stack(xs), *models)
    if loc is not None:
        mb = dataclasses.replace(mb, x0=np.asarray(loc.origins(), np.float64))
    mb = jax.device_put(mb)
    y = jax.device_put(jax.tree_util.tree_map(  # every lane's virgin layer
        lambda a: np.broadcast_to(a, (n_lanes,) + a.shape).copy(), initial_state(models[0])))
    G = jax.device_put(G)
    f8 = np.float64
    t_stop = np.concatenate([steps * dts, np.full(n_lanes - B, -np.inf)])
    dt_j = jax.device_put(np.asarray(dts_l, f8))
    cols = ("W", "V", "c", "T", "moment", "contact_left", "contact_right", "v3_max")
    # the chunks' rows (lanes, chunk) of each column, the lanes' own rows cut at the end
    # (a lane's rows are a prefix of every chunk: those before its t_stop)
    rows = {k: [] for k in cols + ("xc",)}
    fail = [None] * B
    done = 0
    lanes = np.arange(B)
    while done < n_max:
        t0 = jax.device_put(np.asarray(done * dts_l, f8))
        y, raw = run_batch_chunk(mb, G, y, t0, dt_j,
                                 jax.device_put(np.asarray(t_stop, f8)), chunk)
        d = {c: np.asarray(getattr(raw["diag"], c))[:B] for c in cols + ("failed",)}
        d["xc"] = np.asarray(raw["xc"])[:B]
        # each lane's stop within the chunk: a failure code or a non-finite value in its
        # rows before its end (all lanes at once)
        k = np.clip(steps - done, 0, chunk)
        mine = (np.arange(chunk)[None, :] < k[:, None]) & np.array([f is None for f in fail])[:, None]
        bad = (d["failed"] != Failure.NONE) | ~np.all([np.isfinite(d[c]) for c in cols], axis=0)
        stop = bad & mine
        for i in lanes[stop.any(axis=1)]:
            good = int(np.argmax(stop[i]))
            code = Failure(int(d["failed"][i, good]))
            msg = (code.message if code != Failure.NONE else
                   "a non-finite value (NaN or inf) in the step's results")
            fail[i] = f"step {done + good + 1} at t = {(done + good + 1) * dts[i]:.6g} s: {msg}"
            t_stop[i] = -np.inf  # a failed point stops (its later steps are discarded)
        for c in rows:
            rows[c].append(d[c])
        done += chunk
        if loc is not None and done < n_max:
            mid = 0.5 * (np.asarray(y.diag.contact_left) + np.asarray(y.diag.contact_right))
            y = loc.follow(y, np.asarray(y.xc), mid)
            mb = dataclasses.replace(mb, x0=jax.device_put(np.asarray(loc.origins(), np.float64)))
    rows = {c: np.concatenate(v, axis=1) for c, v in rows.items()}
    P_end = np.asarray(y.P)
    for i, (index, scn, info, op) in enumerate(live):
        if fail[i] is not None:
            out.append((index, STATUS["failed"], fail[i], _nan_values("transient")))
            continue
        r = {c: v[i, :steps[i]] for c, v in rows.items()}
        try:
            vals = _end_state(scn, info, op, r, P_end[i], _despike, _measure, _within)
            vals["n_steps"] = float(steps[i])
            out.append((index, STATUS["ok"], point_warnings(scn.problem, vals), vals))
        except (ValueError, ArithmeticError) as exc:
            out.append((index, STATUS["failed"], f"{type(exc).__name__}: {exc}", _nan_values("transient")))
    return sorted(out)


def _end_state(scn, info, op, r: dict, P_end, despike, measure, within) -> dict:
    """The transient mode's values of one point from its per-step rows (scaled)."""
    p = scn.problem
    R = p.radius_m
    V = info["V"]
    sgn = 1.0 if V > 0 else -1.0
    n = r["W"].size
    n_end = min(n, max(8, int(round(1.0 / scn.numerics.cells_per_step))))
    avg = lambda a: float(np.mean(a[-n_end:]))
    cl, cr = avg(r["contact_left"]), avg(r["contact_right"])     # fixed frame, over R
    pl, pr = (cl, cr) if sgn > 0 else (-cr, -cl)                 # paper's frame
    D, L = 0.5 * (pr - pl), (pr + pl) / (pr - pl)
    W = avg(r["W"])
    T_fixed = avg(r["T"])
    M = sgn * avg(r["moment"])                # step's moment includes -T (eq. 4.1): rolling sense
    mu = p.friction_coefficient
    muW = mu * W
    vals = dict(D=D, L=L, delta_max=avg(r["v3_max"]), mu_R=rolling_friction(M, 0.0, W),
                contact_left_m=cl * R, contact_right_m=cr * R,
                pmax_Pa=float(np.max(P_end)) * p.stress_scale_Pa,
                tangential_force_N_per_m=T_fixed * p.force_scale_N_per_m,
                T_over_muW=sgn * T_fixed / muW if muW > 0 else math.nan,
                creepage=avg(r["c"]) / (V / R),
                D_steady=op.D, L_steady=op.L, delta_max_steady=op.delta_max, mu_R_steady=op.mu_R,
                pmax_Pa_steady=op.pmax_Pa)
    # approach (transient.study.convergence): one cell of travel averaged, then despiked
    n_avg = max(1, int(round(1.0 / scn.numerics.cells_per_step)))
    run = (lambda a: np.convolve(a, np.ones(n_avg) / n_avg, mode="full")[: a.size]) if n_avg > 1 else (lambda a: a)
    cls, crs = run(r["contact_left"]), run(r["contact_right"])
    if sgn < 0:
        cls, crs = -crs, -cls
    with np.errstate(invalid="ignore", divide="ignore"):
        series = dict(D=0.5 * (crs - cls), L=(crs + cls) / (crs - cls),
                      mu_R=rolling_friction(sgn * run(r["moment"]), 0.0, r["W"]))
    width = info["width_m"]
    dist = np.abs(r["xc"] * R) / width - info["t_ramp_s"] * abs(V) / width
    steady = dict(D=op.D, L=op.L, mu_R=op.mu_R)
    for q, x in series.items():
        keep = (dist >= 0) & np.isfinite(x)
        d, x = dist[keep], x[keep]
        if d.size > 2:
            x = despike(d, x)
        dev, _ = measure(q, x, steady[q], steady, mu, op.W)   # (op.groups: Maxwell only)
        s = within(d, dev, 1e-2)
        vals[f"widths_to_1pct_{q}"] = math.nan if s is None else round(max(s, 0.0), 6)
    return vals
