"""Timing of the transient simulator on the standard start-up: prints tables of medians.

    python benchmarks/bench_transient.py [--scenario scenarios/start-up.toml] [--cells-per-contact 128]
        [--window-contact-widths W] [--cache] [--chunk 25] [--repeat 5]

The run: scenarios/start-up.toml (load at rest, accelerate, roll freely to steady),
numerics overridden so that about 128 cells are in contact (the grid is sized from
an estimate of the contact width; the actual count in contact at the end is
printed, with a warning when it is far from 128). Timed, all on the same steps:

  diffrax   transient.core.integrate.run_chunk (diffeqsolve + the custom ContactStep solver),
            the run cut into chunks of --chunk steps (one compiled shape);
  scan      a bare jax.lax.scan over transient.core.stepper.step (the framework's overhead);
  numpy     benchmarks/numpy_step.py (the same algorithm, tolerance and iteration cap
            in plain numpy), checked to give the same pressure;
  simulate  transient.runner.simulate end to end (build, compile, chunks, output
            in memory), as shipped and with one chunk per 500 steps;
and where the step's time goes (normal solve, tangential solve, the rest) by
stubbing the solvers out of a copy of the step. Per-step times are medians over
chunks (compilation excluded), each measured --repeat times; see benchmarks/README.md.
"""

import argparse
import os
import sys
import time

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--scenario", default=None,
                help="scenario file (default: scenarios/start-up.toml; scenarios/braking.toml "
                     "times the stick/slip solve under traction)")
ap.add_argument("--cells-per-contact", type=int, default=128)
ap.add_argument("--chunk", type=int, default=25)
ap.add_argument("--repeat", type=int, default=5)
ap.add_argument("--window-contact-widths", type=float, default=None,
                help="override numerics.window_contact_widths (default: the scenario's)")
ap.add_argument("--baseline", metavar="REF", default=None,
                help="also time the step of git revision REF (its transient/core, extracted to a "
                     "temporary package), diffrax and scan drivers, interleaved with this tree's")
ap.add_argument("--cache", action="store_true",
                help="keep the package's persistent compilation cache on (default: off, so that "
                     "the compile times are cold ones)")
args = ap.parse_args()
if not args.cache:
    os.environ["VISCOROLL_JAX_CACHE"] = "off"     # read by transient.configure_jax (build_model calls it)

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import equinox as eqx  # noqa: E402
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import numpy_step  # noqa: E402
if args.baseline:  # the baseline's transient/core as the package `baseline_core` (same Model fields)
    import subprocess  # noqa: E402
    import tarfile  # noqa: E402
    import tempfile  # noqa: E402
    _tmp = tempfile.mkdtemp(prefix="bench-baseline-")
    _tar = subprocess.run(["git", "-C", ROOT, "archive", args.baseline, "transient/core"],
                          check=True, capture_output=True).stdout
    with tarfile.open(fileobj=__import__("io").BytesIO(_tar)) as tf:
        tf.extractall(_tmp)
    os.rename(os.path.join(_tmp, "transient", "core"), os.path.join(_tmp, "baseline_core"))
    sys.path.insert(0, _tmp)
    import baseline_core.stepper as base_stp  # noqa: E402
    try:  # the diffrax driver: transient/core/integrate.py since 2026-12-15, stepper before
        from baseline_core.integrate import run_chunk as base_run_chunk  # noqa: E402
    except ImportError:
        base_run_chunk = base_stp.run_chunk
import transient.core.stepper as stp  # noqa: E402
from transient.core.integrate import run_chunk  # noqa: E402
from transient.core.contact import NormalResult, TangentialResult  # noqa: E402
from transient.model import build_model  # noqa: E402
from transient.scenario import load_scenario  # noqa: E402
from transient.runner import simulate  # noqa: E402

jax.config.update("jax_enable_x64", True)  # as transient.configure_jax does
_D = {n: i for i, n in enumerate(stp.Diagnostics._fields)}  # columns of the diag rows


def block(tree):
    return jax.tree_util.tree_map(lambda a: a.block_until_ready() if hasattr(a, "block_until_ready") else a, tree)


def make_scan(step_fn):
    @eqx.filter_jit
    def scan_chunk(model, y0, t0, dt, k):
        ts = t0 + dt * jnp.arange(k + 1)

        def body(y, tt):
            y1 = step_fn(model, tt[0], tt[1], y)
            return y1, (y1.xc, y1.diag, y1.energy)

        return jax.lax.scan(body, y0, (ts[:-1], ts[1:]))
    return scan_chunk


def run_chunked(call, y0, n_steps, chunk):
    """Run n_steps in chunks; returns (per-chunk seconds, states at chunk ends, diag rows, first-call s)."""
    y, ts, ends, diags, done, first = y0, [], [], [], 0, None
    while done < n_steps:
        tc = time.perf_counter()
        y, diag = call(y, done)
        block(y)
        el = time.perf_counter() - tc
        if first is None:
            first = el
        else:
            ts.append(el)
        ends.append(y)
        diags.append(np.stack([np.asarray(a, np.float64) for a in diag], axis=-1))  # (k, fields)
        done += chunk
    return np.array(ts), ends, np.concatenate(diags)[:n_steps], first


scenario = load_scenario(args.scenario or os.path.join(ROOT, "scenarios", "start-up.toml"))
big = float(scenario.time_s[-1] - scenario.time_s[0])
over = dict(cells_per_contact=args.cells_per_contact, checkpoint=False)
if args.window_contact_widths is not None:
    over["window_contact_widths"] = args.window_contact_widths
scen = scenario.with_overrides(**over)
model, disc = build_model(scen)
K = args.chunk
n_steps = (disc.n_steps // K) * K          # whole chunks only (one compiled shape)
dt = disc.dt_s
y0 = stp.initial_state(model)
print(f"{os.path.basename(scenario.source)}, cells_per_contact = {args.cells_per_contact}: n_grid = {disc.n_grid}, n_win = {disc.n_win}, "
      f"dx = {disc.dx_m * 1e6:.2f} um, dt = {dt * 1e6:.1f} us, {disc.n_steps} steps "
      f"(timed: {n_steps} in chunks of {K}); jax {jax.__version__} on {jax.devices()[0].platform}, "
      f"{os.cpu_count()} cores")

# --- compile split: trace+lower and XLA compile of run_chunk and of the scan -------------
args_dfx = (model, y0, jnp.asarray(0.0), jnp.asarray(dt), jnp.asarray(n_steps * dt), K, K)
tc = time.perf_counter()
low = run_chunk.lower(*args_dfx)
t_lower = time.perf_counter() - tc
tc = time.perf_counter()
low.compile()
t_comp = time.perf_counter() - tc
scan_chunk = make_scan(stp.step)
tc = time.perf_counter()
low_s = scan_chunk.lower(model, y0, jnp.asarray(0.0), jnp.asarray(dt), K)
t_lower_s = time.perf_counter() - tc
tc = time.perf_counter()
low_s.compile()
t_comp_s = time.perf_counter() - tc
print(f"\ncompile split [s]: run_chunk (diffrax) trace+lower {t_lower:.2f}, XLA compile {t_comp:.2f}; "
      f"scan over step trace+lower {t_lower_s:.2f}, XLA compile {t_comp_s:.2f}")


dfx_steps = []   # steps diffrax took per chunk (StepTo: always K)


def dfx_call(y, done):
    ye, series, _fields = run_chunk(model, y, jnp.asarray(done * dt), jnp.asarray(dt),
                                        jnp.asarray(n_steps * dt), K, K)
    dfx_steps.append(int(np.sum(np.isfinite(np.asarray(series["t"])))))
    return ye, series["diag"][:K]


def scan_call(fn):
    return lambda y, done: (lambda r: (r[0], r[1][1]))(fn(model, y, jnp.asarray(done * dt), jnp.asarray(dt), K))


# --- per-step timings ----------------------------------------------------------------
# the drivers alternate within each repeat, so that the shared machine's load hits both alike
calls = {"diffrax": (dfx_call, y0), "scan": (scan_call(scan_chunk), y0)}
if args.baseline:
    base_scan = make_scan(base_stp.step)
    y0_base = base_stp.initial_state(model)

    def base_dfx_call(y, done):
        ye, series, _fields = base_run_chunk(model, y, jnp.asarray(done * dt), jnp.asarray(dt),
                                                 jnp.asarray(n_steps * dt), K, K)
        return ye, series["diag"][:K]

    def base_scan_call(y, done):
        r = base_scan(model, y, jnp.asarray(done * dt), jnp.asarray(dt), K)
        return r[0], r[1][1]

    tc = time.perf_counter()
    block(base_dfx_call(y0_base, 0))
    block(base_scan_call(y0_base, 0))
    print(f"baseline {args.baseline}: both drivers compiled in {time.perf_counter() - tc:.2f} s")
    calls.update({f"diffrax@{args.baseline}": (base_dfx_call, y0_base),
                  f"scan@{args.baseline}": (base_scan_call, y0_base)})
runs = {name: [] for name in calls}
for _ in range(args.repeat):
    for name, (call, y_start) in calls.items():
        runs[name].append(run_chunked(call, y_start, n_steps, K))
res = {}
for name, reps in runs.items():
    per = np.concatenate([r[0] for r in reps]) / K
    res[name] = dict(per=float(np.median(per)), fastest=float(np.min(per)),
                     total=float(np.median([r[0].sum() + np.median(r[0]) for r in reps])),
                     ends=reps[0][1], diag=reps[0][2])
dfx_steps = dfx_steps[:len(dfx_steps) // args.repeat]

n_extra = sum(1 for v in dfx_steps if v != K)
diag = res["scan"]["diag"]
if np.any(diag[:, _D["failed"]] > 0):
    print("WARNING: a step failed:", int(diag[:, _D["failed"]].max()))
P_end = np.asarray(res["scan"]["ends"][-1].P)
n_contact = int(np.sum(P_end > 0))
width = (diag[-1, _D["contact_right"]] - diag[-1, _D["contact_left"]]) / float(model.dx)
it_n, it_t = diag[:, _D["iterations_normal"]], diag[:, _D["iterations_tangential"]]
print(f"in contact at the end: {n_contact} cells (sub-cell width {width:.1f} cells); iterations per step "
      f"normal median {np.median(it_n):.0f} (max {it_n.max():.0f}, total {it_n.sum():.0f}), "
      f"tangential median {np.median(it_t):.0f} (max {it_t.max():.0f})")
if not 110 <= n_contact <= 150:
    print(f"WARNING: {n_contact} cells in contact, not about 128: try --cells-per-contact "
          f"{round(args.cells_per_contact * 128 / max(n_contact, 1))}")

# numpy: the same steps, checked against the scan's states at the chunk ends (the scan
# takes exactly the steps t_i = i dt, as the numpy loop does)
nm = numpy_step.numpy_model(model)
y = numpy_step.to_numpy_state(y0)
parts = {"normal": [], "tangential": [], "total": []}
chunk_np, dev, it_mis = [], 0.0, 0
tc = time.perf_counter()
for i in range(n_steps):
    y, tm = numpy_step.step(nm, i * dt, (i + 1) * dt, y)
    for k_, v in tm.items():
        parts[k_].append(v)
    it_mis += int(y.diag.iterations_normal != diag[i, _D["iterations_normal"]])
    if (i + 1) % K == 0:
        chunk_np.append(time.perf_counter() - tc)
        Pj = np.asarray(res["scan"]["ends"][(i + 1) // K - 1].P)
        dev = max(dev, float(np.max(np.abs(y.P - Pj)) / max(np.max(Pj), 1e-300)))
        tc = time.perf_counter()
np_total = float(np.sum(chunk_np))
np_per = float(np.median(chunk_np)) / K

# --- where the time goes: stub the solvers out of a copy of the step --------------------
def no_tangential(matvec, diag_, r, bound, dx, q0, *, c=None, T=None, c0=0.0, tol=0, max_iter=0, lanes=None):
    q = jnp.clip(q0, -bound, bound)
    return TangentialResult(q, jnp.asarray(c if c is not None else c0, float),
                            jnp.array(0), jnp.array(0.0), jnp.array(True), matvec(q))


def no_normal(matvec, diag_, h, W, dx, P0, *, tol=0, max_iter=0, lanes=None):
    return NormalResult(P0, jnp.asarray(0.0), jnp.array(0), jnp.array(0.0), jnp.array(True), matvec(P0))


# the stubbed variants run from the state at the middle of the run (rolling, in contact)
y_mid = res["scan"]["ends"][len(res["scan"]["ends"]) // 2]
orig = (stp.solve_normal_lcp, stp.solve_tangential_box)
variant_calls = {}
for label, (fn_n, fn_t) in (("full step", orig), ("no tangential solve", (orig[0], no_tangential)),
                            ("no solves", (no_normal, no_tangential))):
    stp.solve_normal_lcp, stp.solve_tangential_box = fn_n, fn_t
    call = scan_call(make_scan(lambda m, a, b, yy: stp.step(m, a, b, yy)))
    block(call(y_mid, n_steps // 2))                       # compile (traces with the stubs in place)
    variant_calls[label] = call
variant = {label: [] for label in variant_calls}
for _ in range(10 * args.repeat):                          # round robin over the variants
    for label, call in variant_calls.items():
        tc = time.perf_counter()
        block(call(y_mid, n_steps // 2))
        variant[label].append((time.perf_counter() - tc) / K)
variant_fast = {label: float(np.min(v)) for label, v in variant.items()}
variant = {label: float(np.median(v)) for label, v in variant.items()}
stp.solve_normal_lcp, stp.solve_tangential_box = orig

# --- end to end: simulate() as shipped, and with long chunks ----------------------------
e2e = {}
for label, over in (("as shipped (fields every 1 ms, 500-step chunks)", {}),
                    ("second run, same shapes (compiled chunk reused)", {})):
    s2 = scen.with_overrides(**over)
    tc = time.perf_counter()
    r = simulate(s2)
    fe = max(1, round(s2.output.field_interval_s / r.disc.dt_s))
    chunk = min(fe * max(1, round(s2.output.chunk_steps / fe)), fe * int(np.ceil(r.disc.n_steps / fe)))
    e2e[label] = (time.perf_counter() - tc, r.compile_s, r.disc.n_steps,
                  int(np.ceil(r.disc.n_steps / chunk)), len(r.series["time_s"]))

# --- tables --------------------------------------------------------------------------
d, s_, n_ = res["diffrax"], res["scan"], np_per
print(f"\nper-step time, median over {args.repeat} x {n_steps // K} chunks of {K} steps "
      f"({n_contact} cells in contact, n_win = {disc.n_win})")
print(f"{'driver':<18} {'compile [s]':>12} {'steps':>6} {'ms/step':>9} {'fastest':>8} {'run (no compile) [s]':>21} {'/ diffrax':>10}")
rows = [("diffrax", t_lower + t_comp, d["per"], d["fastest"], d["total"]),
        ("scan", t_lower_s + t_comp_s, s_["per"], s_["fastest"], s_["total"]),
        ("numpy", 0.0, n_, float(np.min(chunk_np)) / K, np_total)]
if args.baseline:
    rows += [(name, float("nan"), res[name]["per"], res[name]["fastest"], res[name]["total"])
             for name in res if "@" in name]
for name, comp, per, fastest, tot in rows:
    print(f"{name:<18} {comp:>12.2f} {n_steps:>6d} {1e3 * per:>9.3f} {1e3 * fastest:>8.3f} {tot:>21.2f} "
          f"{per / d['per']:>10.2f}")
print("(fastest: the fastest chunk's ms/step, the best estimate of an unloaded machine's when it is shared)")
if args.baseline:
    for name in ("diffrax", "scan"):
        b = res[f"{name}@{args.baseline}"]
        dP = max(float(np.max(np.abs(np.asarray(e1.P) - np.asarray(e0.P))) / max(float(np.max(np.asarray(e0.P))), 1e-300))
                 for e0, e1 in zip(b["ends"], res[name]["ends"]))
        it_diff = int(np.sum(b["diag"][:, _D["iterations_normal"]] != res[name]["diag"][:, _D["iterations_normal"]]))
        print(f"{name} vs {args.baseline}: ms/step ratio {res[name]['per'] / b['per']:.2f} (median), "
              f"{res[name]['fastest'] / b['fastest']:.2f} (fastest); max |dP|/max P over the "
              f"chunk ends {dP:.1e}; steps with another normal iteration count {it_diff}")
print(f"diffrax chunks that took other than {K} steps (must be 0 with StepTo): "
      f"{n_extra} of {len(dfx_steps)}")
print(f"numpy vs JAX scan: max |P_numpy - P_jax| / max P over the chunk ends = {dev:.2e}; "
      f"steps with a different normal iteration count: {it_mis}")
print("numpy per-step parts (median ms): normal solve {:.3f}, tangential solve {:.3f}, total {:.3f}".format(
    *(1e3 * np.median(parts[k_]) for k_ in ("normal", "tangential", "total"))))

print(f"\nwhere the JAX step's time goes (scan, {K} steps from the mid-run state, median ms/step)")
full, not_, nos = variant["full step"], variant["no tangential solve"], variant["no solves"]
fv = variant_fast
fast_full, fast_not, fast_nos = fv["full step"], fv["no tangential solve"], fv["no solves"]
print(f"  {'':18s} {'median':>8s} {'fastest':>8s}")
print(f"  normal solve       {1e3 * (not_ - nos):8.3f} {1e3 * (fast_not - fast_nos):8.3f}")
print(f"  tangential solve   {1e3 * (full - not_):8.3f} {1e3 * (fast_full - fast_not):8.3f}")
print(f"  rest of the step   {1e3 * nos:8.3f} {1e3 * fast_nos:8.3f}")
print(f"  full step          {1e3 * full:8.3f} {1e3 * fast_full:8.3f}")

print("\nend to end, simulate() in this process (includes build and compile) [s]")
print(f"{'setting':<46} {'total':>7} {'1st chunk':>9} {'steps':>6} {'chunks':>7} {'rows':>6}")
for label, (tot, comp, ns, nc, rows) in e2e.items():
    print(f"{label:<46} {tot:>7.2f} {comp:>9.2f} {ns:>6d} {nc:>7d} {rows:>6d}")
print("(1st chunk: simulate's compile_s, the first chunk's wall time, compilation included unless reused;\n"
      " rows: series rows written, = steps taken)")
