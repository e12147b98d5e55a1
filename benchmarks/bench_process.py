"""Whole-process times and peak memory of the `viscoroll` commands: prints tables of medians.

    python benchmarks/bench_process.py [--repeat 5] [--skip-memory] [--ab]
    VISCOROLL_EXPORT_CACHE=off python benchmarks/bench_process.py ...   (no exported programs)

Each measurement starts a fresh Python process (`python -m transient.cli ...`, this
checkout first on the path) and times it from the outside (wall clock, process start,
imports, tracing, compilation, the run, the file and the closing check included), as a
user waits for it. Cases (issue 11):

  steady        `viscoroll steady` with shear (Carter: K = C = 0, W = 1e-3, mu = 0.3,
                T = 0.5 mu W) at --shear-n 800
  import        `python -c "import transient"` (the package, no JAX)
  run cold      benchmarks/carter.toml (301 steps, 100 cells per contact width, one
                cell per step, no layer, Q = 0.5 mu w), an empty compilation cache
  run warm      the same, the cache filled by an earlier run
  run new       benchmarks/carter-R40mm.toml: another radius, the same size class, with
                the warm cache (a new scenario: does it find the compiled program?)

Memory (unless --skip-memory): the peak resident set (getrusage of the child) and the
file size of `viscoroll run` of a long roll (16 cells per contact width, a field
snapshot per millisecond) at two lengths: peak memory must not grow with the length.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
HERE = os.path.dirname(os.path.abspath(__file__))

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--repeat", type=int, default=5)
ap.add_argument("--skip-memory", action="store_true")
ap.add_argument("--only-memory", action="store_true")
ap.add_argument("--ab", action="store_true",
                help="only the exported-program cache on/off, interleaved (load-robust ratios)")
ap.add_argument("--lengths", type=float, nargs="+", default=[0.5, 2.0],
                help="rolling times [s] of the memory runs")
args = ap.parse_args()

ENV = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
CLI = [sys.executable, "-m", "transient.cli"]


def timed(cmd, env=None):
    """Wall time [s] of one process; raises on a non-zero exit."""
    t0 = time.perf_counter()
    out = subprocess.run(cmd, cwd=ROOT, env=env or ENV, capture_output=True, text=True)
    el = time.perf_counter() - t0
    if out.returncode != 0:
        raise RuntimeError(f"{cmd}: exit {out.returncode}: {out.stderr[-2000:]}")
    return el


def peak_rss(cmd, env=None):
    """(peak resident set [bytes], wall [s]) of one child process, measured in a fresh
    wrapper (RUSAGE_CHILDREN is the maximum over the wrapper's children: just this one)."""
    code = ("import resource, subprocess, sys, time; t = time.perf_counter(); "
            "r = subprocess.run(sys.argv[1:], capture_output=True); "
            "el = time.perf_counter() - t; assert r.returncode == 0, r.stderr[-2000:]; "
            "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024, el)")
    out = subprocess.run([sys.executable, "-c", code, *cmd], cwd=ROOT, env=env or ENV,
                         capture_output=True, text=True, check=True)
    rss, el = out.stdout.split()
    return int(rss), float(el)


def median(xs):
    xs = sorted(xs)
    n = len(xs)
    return xs[n // 2] if n % 2 else 0.5 * (xs[n // 2 - 1] + xs[n // 2])


tmp = tempfile.mkdtemp(prefix="viscoroll-bench-")
out_h5 = os.path.join(tmp, "run.h5")
carter = os.path.join(HERE, "carter.toml")
carter2 = os.path.join(HERE, "carter-R40mm.toml")
steady = [*CLI, "steady", "--K", "0", "--C", "0", "--W", "1e-3", "--mu", "0.3",
          "--T-ratio", "0.5", "--shear-n", "800"]
run = lambda scn: [*CLI, "run", scn, "--out", out_h5, "--overwrite", "--quiet"]

rows = {}
if args.ab:  # warm and new-scenario runs with the export cache off and on, alternating
    ab = {}
    for mode in ("off", "on"):
        envm = dict(ENV, VISCOROLL_JAX_CACHE=os.path.join(tmp, f"cache-ab-{mode}"),
                    VISCOROLL_EXPORT_CACHE="off" if mode == "off" else "")
        timed(run(carter), envm)  # fills the caches with carter.toml's program
        ab[mode] = envm
    res = {k: [] for k in ("warm off", "warm on", "new off", "new on")}
    for _ in range(args.repeat):
        for mode in ("off", "on"):
            res[f"warm {mode}"].append(timed(run(carter), ab[mode]))
            res[f"new {mode}"].append(timed(run(carter2), ab[mode]))
    print(f"exported-program cache off/on, interleaved, medians of {args.repeat} [s]; load "
          f"average {os.getloadavg()[0]:.2f} at the end")
    print("| viscoroll run (compilation cache filled by carter.toml) | off | on | on/off |")
    print("|---|---|---|---|")
    for case, name in (("warm", "carter.toml (warm)"), ("new", "carter-R40mm.toml (new scenario)")):
        a, b = median(res[f"{case} off"]), median(res[f"{case} on"])
        print(f"| {name} | {a:.2f} | {b:.2f} | {b / a:.2f} |")
    sys.exit(0)
warm_env = dict(ENV, VISCOROLL_JAX_CACHE=os.path.join(tmp, "cache-warm"))
if args.only_memory:
    args.repeat = 0
rows["import transient"] = [timed([sys.executable, "-c", "import transient"]) for _ in range(args.repeat)]
rows["viscoroll steady, shear, 800 cells"] = [timed(steady) for _ in range(args.repeat)]
cold = []
for i in range(max(2, args.repeat // 2) if args.repeat else 0):
    env = dict(ENV, VISCOROLL_JAX_CACHE=os.path.join(tmp, f"cache-cold-{i}"))
    cold.append(timed(run(carter), env))
rows["viscoroll run carter.toml, cold cache"] = cold
if args.repeat:
    timed(run(carter), warm_env)  # fills the cache
rows["viscoroll run carter.toml, warm cache"] = [timed(run(carter), warm_env) for _ in range(args.repeat)]
new = []
for i in range(args.repeat):  # a new scenario of the same size class against a cache of carter.toml only
    env = dict(ENV, VISCOROLL_JAX_CACHE=os.path.join(tmp, f"cache-new-{i}"))
    timed(run(carter), env)
    new.append(timed(run(carter2), env))
rows["viscoroll run carter-R40mm.toml (new scenario), warm cache"] = new

if args.repeat:
    print(f"whole-process wall times [s], medians of {args.repeat} (min, max); python "
          f"{sys.version.split()[0]}, {os.cpu_count()} cores, load average "
          f"{os.getloadavg()[0]:.2f} at the end; exported-program cache "
          f"{os.environ.get('VISCOROLL_EXPORT_CACHE', 'on')}")
    print("| command | median [s] | min | max |")
    print("|---|---|---|---|")
    for k, v in rows.items():
        print(f"| {k} | {median(v):.2f} | {min(v):.2f} | {max(v):.2f} |")

if not args.skip_memory:
    text = open(os.path.join(ROOT, "scenarios", "start-up.toml")).read()
    print("\nlong rolls (start-up.toml materials, 0.1 m/s, 16 cells per contact width, a "
          "field snapshot per ms): peak resident memory and file size")
    print("| rolling [s] | steps | snapshots | peak RSS [MiB] | file [MiB] | wall [s] |")
    print("|---|---|---|---|---|---|")
    for t_end in args.lengths:
        scn = os.path.join(tmp, f"roll-{t_end}.toml")
        body = text.split("[motion]")[0]
        with open(scn, "w") as f:
            f.write(body + f"""[motion]
time_s = [0.0, 0.005, {t_end}]
normal_load_N_per_m = [0.0, 90623.0, 90623.0]
velocity_m_per_s = [0.1, 0.1, 0.1]
tangential_force_N_per_m = [0.0, 0.0, 0.0]
[numerics]
cells_per_contact = 16
cells_per_step = 1.0
[output]
field_interval_s = 0.001
""")
        rss, el = peak_rss(run(scn), warm_env)
        import h5py

        with h5py.File(out_h5, "r") as f:
            n_steps, n_snap = f["time_s"].shape[0], f["field_time_s"].shape[0]
        size = os.path.getsize(out_h5)
        print(f"| {t_end:g} | {n_steps} | {n_snap} | {rss / 2**20:.0f} | {size / 2**20:.1f} | {el:.1f} |")
