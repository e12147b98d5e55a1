"""Timing of sweeps (transient.sweep): prints tables; nothing is asserted.

    python benchmarks/bench_sweep.py [--points 32] [--widths 15] [--cells-per-contact 64]
        [--batch-size 16] [--repeats 3] [--pool 2] [--steady-points 1000] [--skip-transient]
        [--skip-steady] [--cache]

1. Transient: the same --points free-rolling points (speeds log-spaced over 0.03-0.3 m/s,
   the start-up scenario's materials, --cells-per-contact cells per contact, the
   convergence protocol with --widths contact widths) run
     batched     the sweep's tasks (batches of --batch-size, `transient.batch.run_batch`:
                 each batch on one grid, `transient.core.batched.run_batch_chunk`, the
                 step vmapped inside one diffrax solve; the batches' shapes rounded to
                 buckets, so that they share one compiled program): what `viscoroll
                 sweep` does in transient mode;
     one by one  `transient.runner.simulate` of each point's protocol scenario (what a
                 hand-written loop does: each point its own grid, one compilation per
                 distinct grid shape; the count is printed);
     pool        the batched tasks in a pool of --pool worker processes, each on its own
                 core (a sweep's --processes N), all submitted at once: cold (the pool's
                 start included) and warm (its workers started and compiled: the rate of a
                 long sweep), wall seconds.
   Both include each point's setup (one by one: the steady reference solve and the
   model with its sizing solve; batched: the reference, which also sizes the grid;
   timed alone, printed as "setup") and run BLAS on one thread (as a sweep's task does). Cold: the first calls in the process (compilation included);
   warm: the same calls again (compiled programs reused), median of --repeats. Wall and
   CPU seconds of the process (the machine is shared: CPU time is the steadier measure).
   Throughput = points per second; ratio = one by one over batched.
2. Steady: a --steady-points map mu_R(V, eta_n) (40 speeds x 25 normal viscosities of the
   layer, a temperature axis through the viscosity; free rolling, mu = 0) with
   `run_sweep` in this process (processes=1) and in a pool of 2 processes; the file is
   written after every task as in production.
The persistent compilation cache is off unless --cache (cold compiles are cold).
"""

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--points", type=int, default=32)
ap.add_argument("--widths", type=float, default=15.0,
                help="contact widths rolled after the ramp (the sweep's default, 15)")
ap.add_argument("--cells-per-contact", type=int, default=64,
                help="cells per contact (the start-up scenario's, 64; 16: a quick run)")
ap.add_argument("--batch-size", type=int, default=16, help="points per vmapped batch (the sweep default)")
ap.add_argument("--repeats", type=int, default=3, help="warm repetitions (medians)")
ap.add_argument("--steady-points", type=int, default=1000)
ap.add_argument("--pool", type=int, default=2,
                help="also the batched tasks in a pool of this many pinned worker processes "
                     "(--processes N of a sweep); 1: not")
ap.add_argument("--skip-transient", action="store_true")
ap.add_argument("--skip-steady", action="store_true")
ap.add_argument("--cache", action="store_true")
args = ap.parse_args() if __name__ == "__main__" else ap.parse_args([])
if not args.cache:
    os.environ["VISCOROLL_JAX_CACHE"] = "off"
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from transient.scenario import load_scenario  # noqa: E402

BASE = load_scenario(ROOT / "scenarios" / "start-up.toml").with_overrides(
    cells_per_contact=args.cells_per_contact)
W = 90623.0


def _timed(f):
    """(wall [s], CPU [s] of this process, all threads) of f()."""
    w, c = time.perf_counter(), time.process_time()
    f()
    return time.perf_counter() - w, time.process_time() - c


def transient():
    from threadpoolctl import threadpool_limits

    from transient.batch import _point_scenario
    from transient.model import build_model
    from transient.runner import cadence, simulate
    from transient.sweep import _run_task

    speeds = np.geomspace(0.03, 0.3, args.points)
    pts = [(i, dict(speed_m_per_s=float(v), normal_load_N_per_m=W)) for i, v in enumerate(speeds)]
    size = min(args.batch_size, len(pts))
    tasks = [dict(mode="transient", scenario=BASE, points=pts[j:j + size], widths=args.widths,
                  ramp_widths=0.5, batch_size=size) for j in range(0, len(pts), size)]
    out = []

    def batched():  # a sweep's tasks (transient.sweep._tasks): vmapped batches
        out[:] = [r for task in tasks for r in _run_task(task)]

    def one_by_one():
        with threadpool_limits(1):  # as in a sweep's task
            for _, v in pts:
                scn, _, _ = _point_scenario(BASE, v, args.widths, 0.5)
                simulate(scn)

    programs = set()

    def setup_reference():  # what a batch pays per point: the steady reference alone
        with threadpool_limits(1):
            for _, v in pts:
                _point_scenario(BASE, v, args.widths, 0.5)

    def setup():  # what both pay per point: the steady reference and the model (its sizing solve)
        with threadpool_limits(1):
            for _, v in pts:
                scn, _, _ = _point_scenario(BASE, v, args.widths, 0.5)
                m, d = build_model(scn)
                programs.add((m.n_win, m.n_grid, cadence(scn.output, d.dt_s, d.n_steps, m.n_grid)))

    cold = (_timed(batched), _timed(one_by_one))
    nok = sum(1 for r in out if r[1] == 1)
    steps = [r[3]["n_steps"] for r in out if r[1] == 1] or [0]
    warm = [(_timed(batched), _timed(one_by_one)) for _ in range(args.repeats)]
    pool = _pooled(tasks) if args.pool > 1 and len(tasks) > 1 else None
    ts = [_timed(setup) for _ in range(args.repeats)]
    tr = [_timed(setup_reference) for _ in range(args.repeats)]
    med = lambda xs: float(np.median(xs))
    n = args.points
    print(f"\ntransient sweep ({n} points in {len(tasks)} batch(es) of {size}, {args.cells_per_contact} cells "
          f"per contact, {args.widths:g} + 0.5 contact widths rolled, steps per point "
          f"{min(steps):.0f}-{max(steps):.0f}; one by one compiles {len(programs)} programs; "
          f"ok {nok}/{n}; warm: median of {args.repeats})")
    print(f"{'':6s} {'batched [s]':>16s} {'one by one [s]':>16s} {'pts/s batched':>14s} "
          f"{'pts/s 1-by-1':>13s} {'ratio wall':>11s} {'ratio CPU':>10s}")
    print(f"{'':6s} {'wall':>8s}{'CPU':>8s} {'wall':>8s}{'CPU':>8s}")
    rows = [("cold", *cold), ("warm", (med([w[0][0] for w in warm]), med([w[0][1] for w in warm])),
                              (med([w[1][0] for w in warm]), med([w[1][1] for w in warm])))]
    for label, (bw, bc), (ow, oc) in rows:
        print(f"{label:6s} {bw:8.2f}{bc:8.2f} {ow:8.2f}{oc:8.2f} {n / bw:14.2f} {n / ow:13.2f} "
              f"{ow / bw:11.2f} {oc / bc:10.2f}", flush=True)
    if pool is not None:
        (pc, pw, same) = pool
        print(f"batched in a pool of {args.pool} worker processes, each on its own core (`--processes "
              f"{args.pool}`: `transient.sweep._process_pool`), wall [s]: cold (the pool's start, "
              f"imports and compilations included) {pc:.2f}, warm (started, compiled: the rate of a "
              f"long sweep) {pw:.3f} = {n / pw:.1f} points/s; ratio to one by one (this process), "
              f"warm: {rows[1][2][0] / pw:.2f}; pool == in-process bitwise: {same}")
    sc = med([t[1] for t in ts])
    sr = med([t[1] for t in tr])
    print(f"where the time goes (CPU s): per-point setup: one by one (steady reference + model with "
          f"its sizing solve) {sc:.2f} ({sc / n * 1e3:.1f} ms/point), batched (the reference, which "
          f"sizes the grid too) {sr:.2f} ({sr / n * 1e3:.1f} ms/point); the rest, warm: batched "
          f"{rows[1][1][1] - sr:.2f}, one by one {rows[1][2][1] - sc:.2f}; cold - warm "
          f"(compilation): batched {cold[0][1] - rows[1][1][1]:.1f}, one by one "
          f"{cold[1][1] - rows[1][2][1]:.1f}")


def _pooled(tasks):
    """(cold wall [s], warm wall [s] (median of --repeats), bitwise equal to in-process) of
    the tasks in a pool of --pool pinned worker processes, all submitted at once."""
    from transient.sweep import _pool_executor, _run_task

    here = [r for task in tasks for r in _run_task(task)]

    def run(ex):
        futs = [ex.submit(_run_task, task) for task in tasks]
        return [r for f in futs for r in f.result()]

    t = time.perf_counter()
    with _pool_executor(args.pool) as ex:   # the sweep's pool, kept open across the repeats
        got = run(ex)
        cold = time.perf_counter() - t
        for _ in range(2):  # every worker compiles its program (which worker takes which task varies)
            run(ex)
        warm = []
        for _ in range(args.repeats):
            t = time.perf_counter()
            got = run(ex)
            warm.append(time.perf_counter() - t)
    same = all(a[:3] == b[:3] and all(np.array_equal(np.float64(a[3][k]).view(np.int64),
                                                     np.float64(b[3][k]).view(np.int64)) for k in a[3])
               for a, b in zip(got, here))
    return cold, float(np.median(warm)), same


def steady():
    from transient.sweep import parse_sweep, run_sweep

    nv = 25
    nV = max(1, args.steady_points // nv)
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        (d / "base.toml").write_text(BASE.to_toml().replace("coefficient = 0.3", "coefficient = 0.0"))
        speeds = ", ".join(repr(float(v)) for v in np.geomspace(1e-3, 10.0, nV))
        etas = ", ".join(repr(float(v)) for v in np.geomspace(1e6, 1e9, nv))
        text = (f'scenario = "base.toml"\nmode = "steady"\n[operating_point]\nnormal_load_N_per_m = {W}\n'
                f'[axes]\nspeed_m_per_s = [{speeds}]\n"layer.normal_viscosity_Pa_s" = [{etas}]\n')
        spec = parse_sweep(text, base_dir=d)
        print(f"\n{spec.n_points}-point steady map mu_R(V, eta_n) ({nV} x {nv})")
        print(f"{'':22s} {'wall [s]':>9s} {'points/s':>9s}")
        res = {}
        for label, kw in (("in-process", dict(processes=1)), ("pool of 2 processes", dict(processes=2))):
            t = time.perf_counter()
            res[label] = run_sweep(spec, d / f"{label[:4]}.nc", overwrite=True, **kw)
            dt = time.perf_counter() - t
            print(f"{label:22s} {dt:9.1f} {spec.n_points / dt:9.1f}")
        a, b = (res[k].variables["mu_R"] for k in res)
        print(f"pool == in-process bitwise: {np.array_equal(a.view(np.int64), b.view(np.int64))}; "
              f"failed points: {int((res['in-process'].status == 2).sum())}")


if __name__ == "__main__":  # the steady pool spawns processes that import this file
    if not args.skip_transient:
        transient()
    if not args.skip_steady:
        steady()
