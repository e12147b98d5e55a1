"""Timing of sweeps (transient.sweep): prints tables; nothing is asserted.

    python benchmarks/bench_sweep.py [--points 32] [--widths 4] [--cells-per-contact 16]
        [--steady-points 1000] [--skip-transient] [--skip-steady] [--cache]

1. Transient: the same --points free-rolling points (batches of --batch-size) (speeds log-spaced over
   0.03-0.3 m/s, the start-up scenario's materials, --cells-per-contact cells per
   contact, the convergence protocol with --widths contact widths) run
     batched     `transient.batch.run_batch`: all points on one grid, one compiled program,
                 jax.vmap of run_chunk (what `viscoroll sweep` does in transient mode);
     one by one  `transient.runner.simulate` of each point's protocol scenario (what a
                 hand-written loop does today: each point its own grid, so its own
                 compile when the shapes differ).
   Both include each point's setup (one steady solve, the model) and run BLAS on one
   thread (as a sweep's task does). Each is timed cold (compilation included) and warm
   (the same calls again in the same process: compiled programs reused). Throughput =
   points per second.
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
ap.add_argument("--widths", type=float, default=4.0)
ap.add_argument("--cells-per-contact", type=int, default=16)
ap.add_argument("--batch-size", type=int, default=16, help="points per vmapped batch (the sweep default)")
ap.add_argument("--steady-points", type=int, default=1000)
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


def transient():
    from threadpoolctl import threadpool_limits

    from transient.batch import _point_scenario
    from transient.runner import simulate
    from transient.sweep import _run_task

    speeds = np.geomspace(0.03, 0.3, args.points)
    pts = [(i, dict(speed_m_per_s=float(v), normal_load_N_per_m=W)) for i, v in enumerate(speeds)]
    tasks = [dict(mode="transient", scenario=BASE, points=pts[j:j + args.batch_size],
                  widths=args.widths, ramp_widths=0.5) for j in range(0, len(pts), args.batch_size)]
    rows = []
    for label in ("cold", "warm"):
        t = time.perf_counter()
        out = [r for task in tasks for r in _run_task(task)]  # a sweep's tasks: vmapped batches
        tb = time.perf_counter() - t
        nok = sum(1 for r in out if r[1] == 1)
        t = time.perf_counter()
        with threadpool_limits(1):  # as in a sweep's task
            for _, v in pts:
                scn, _, _ = _point_scenario(BASE, v, args.widths, 0.5)
                simulate(scn)
        t1 = time.perf_counter() - t
        rows.append((label, tb, t1, nok, out))
    steps = [r[3]["n_steps"] for r in rows[0][4] if r[1] == 1] or [0]
    print(f"\ntransient sweep ({args.points} points in batches of {args.batch_size}, {args.cells_per_contact} cells per "
          f"contact, {args.widths:g} + 0.5 contact widths rolled, steps per point "
          f"{min(steps):.0f}-{max(steps):.0f})")
    print(f"{'':6s} {'batched [s]':>12s} {'one by one [s]':>15s} {'batched pts/s':>14s} "
          f"{'1-by-1 pts/s':>13s} {'ratio':>7s}  ok")
    for label, tb, t1, nok, _ in rows:
        n = args.points
        print(f"{label:6s} {tb:12.1f} {t1:15.1f} {n / tb:14.3f} {n / t1:13.3f} {t1 / tb:7.2f}  {nok}/{n}",
              flush=True)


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
