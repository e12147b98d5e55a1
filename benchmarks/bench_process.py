"""Whole-process times and peak memory of the `viscoroll` commands: prints tables of medians.

    python benchmarks/bench_process.py [--repeat 5] [--skip-memory] [--ab]
    python benchmarks/bench_process.py --runs [--baseline OTHER_CHECKOUT] [--repeat 5]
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

--runs: only `viscoroll run`, the cases below, each with wall and CPU time (user +
system of the child: less sensitive to a loaded machine than the wall clock); with
--baseline, the same cases of another checkout (e.g. ``git archive`` of the commit
before a change), interleaved run by run, and the ratios:

  cold          carter.toml, an empty compilation cache
  warm          carter.toml, the cache filled by an earlier run of it
  new R40mm     carter-R40mm.toml against a cache of carter.toml only
  new load      carter.toml at 1.2 times the load (and the force): another cell width,
                grid and step count (1052 -> 1026 cells, 301 -> 275 steps), same buckets
  new travel    carter.toml with 0.95 of the travel (286 steps, 1037 cells)
(each "new" run gets a fresh copy of the cache that carter.toml filled).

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
ap.add_argument("--runs", action="store_true",
                help="only the run cases (cold, warm, new scenarios), wall and CPU time")
ap.add_argument("--baseline", default=None,
                help="with --runs: another checkout to time the same cases against, interleaved")
ap.add_argument("--cases", default="cold,warm,new R40mm,new load,new travel",
                help="with --runs: the cases to time, comma-separated")
ap.add_argument("--with-exit", action="store_true",
                help="with --runs: also this checkout through a console that ends with "
                     "os._exit after flushing (no interpreter teardown)")
ap.add_argument("--lengths", type=float, nargs="+", default=[0.5, 2.0],
                help="rolling times [s] of the memory runs")
args = ap.parse_args()

ENV = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
CLI = [sys.executable, "-m", "transient.cli"]


def timed(cmd, env=None, cwd=ROOT):
    """Wall time [s] of one process (run in cwd: `python -m` puts it first on the path);
    raises on a non-zero exit."""
    t0 = time.perf_counter()
    out = subprocess.run(cmd, cwd=cwd, env=env or ENV, capture_output=True, text=True)
    el = time.perf_counter() - t0
    if out.returncode != 0:
        raise RuntimeError(f"{cmd}: exit {out.returncode}: {out.stderr[-2000:]}")
    return el


def timed_cpu(cmd, env=None, cwd=ROOT):
    """(wall [s], CPU time user + system [s]) of one process; raises on a non-zero exit."""
    import resource

    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    el = timed(cmd, env, cwd)
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return el, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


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


def _variant(load: float = 1.0, travel: float = 1.0) -> str:
    """carter.toml at `load` times its load and force and `travel` times its duration
    (and field interval), written to the temporary folder."""
    text = open(carter).read()
    t_end = "0.001346113923840103"
    text = (text.replace("90623.0", repr(90623.0 * load))
            .replace("13593.449999999999", repr(13593.449999999999 * load))
            .replace(t_end, repr(float(t_end) * travel)))
    path = os.path.join(tmp, f"carter-w{load:g}-t{travel:g}.toml")
    with open(path, "w") as f:
        f.write(text)
    return path


if args.runs:
    import shutil

    checkouts = {"this": ROOT} if args.baseline is None else {
        "baseline": os.path.abspath(args.baseline), "this": ROOT}
    if args.with_exit:
        checkouts["exit"] = ROOT
    envs = {k: dict(os.environ, PYTHONPATH=r + os.pathsep + os.environ.get("PYTHONPATH", ""))
            for k, r in checkouts.items()}
    # "exit": `main`, flush, os._exit (the interpreter's teardown skipped: JAX's and
    # XLA's objects, the garbage collector's last pass)
    EXIT = ("import os, sys; from transient.cli import main; s = main(sys.argv[1:]); "
            "sys.stdout.flush(); sys.stderr.flush(); os._exit(s)")
    cases = {"new R40mm": carter2, "new load": _variant(load=1.2),
             "new travel": _variant(travel=0.95)}
    names = [c for c in args.cases.split(",") if c]
    res = {(c, k): [] for c in names for k in checkouts}
    runk = lambda scn, k="this": [sys.executable, *(["-c", EXIT] if k == "exit" else
                                                    ["-m", "transient.cli"]),
                                  "run", scn, "--out", out_h5, "--overwrite", "--quiet"]
    for k in checkouts:  # a cache of carter.toml only, per checkout
        filled = os.path.join(tmp, f"filled-{k}")
        timed(runk(carter, k), dict(envs[k], VISCOROLL_JAX_CACHE=filled), checkouts[k])
    for i in range(args.repeat):
        for c in names:
            for k, root in checkouts.items():
                cache = os.path.join(tmp, f"c-{k}-{c.replace(' ', '_')}-{i}")
                if c != "cold":
                    shutil.copytree(os.path.join(tmp, f"filled-{k}"), cache)
                env = dict(envs[k], VISCOROLL_JAX_CACHE=cache)
                res[(c, k)].append(timed_cpu(runk(cases.get(c, carter), k), env, root))
                print(f"# {i} {c} {k}: wall {res[(c, k)][-1][0]:.2f} s, CPU "
                      f"{res[(c, k)][-1][1]:.2f} s", file=sys.stderr, flush=True)
                if c != "cold":
                    shutil.rmtree(cache, ignore_errors=True)
    print(f"viscoroll run, whole process, medians of {args.repeat} [s]: wall (CPU = user + "
          f"system); {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} at the end"
          + ("" if args.baseline is None else f"; baseline {args.baseline}, interleaved"))
    cols = list(checkouts)
    head = " | ".join(f"{k} wall | {k} CPU" for k in cols)
    ratio = " | this/baseline wall | this/baseline CPU" if args.baseline else ""
    print(f"| case | {head}{ratio} |")
    print("|---" * (1 + 2 * len(cols) + (2 if args.baseline else 0)) + "|")
    for c in names:
        w = {k: median([x[0] for x in res[(c, k)]]) for k in cols}
        u = {k: median([x[1] for x in res[(c, k)]]) for k in cols}
        line = " | ".join(f"{w[k]:.2f} | {u[k]:.2f}" for k in cols)
        if args.baseline:
            line += f" | {w['this'] / w['baseline']:.2f} | {u['this'] / u['baseline']:.2f}"
        print(f"| {c} | {line} |")
    sys.exit(0)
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
