"""Timing of steady.layer_normal.solve_layer_normal (the general law): medians (ms).

    python benchmarks/bench_layer_normal.py [--repeat 5] [--blas-threads 1]

Cases: one Maxwell branch (against steady.normal.solve_normal on the same problem, the
ratio is the cost of the general path), the 4-branch rubber cover, a Kelvin-Voigt law,
the rigid mode. --blas-threads as in bench_steady.py.
"""

import argparse
import os
import sys
import time

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--repeat", type=int, default=5)
ap.add_argument("--blas-threads", type=int, default=None)
args = ap.parse_args()
if args.blas_threads is not None:
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = str(args.blas_threads)

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import numpy as np  # noqa: E402

import steady.layer_normal as ln  # noqa: E402
from steady.normal import solve_normal  # noqa: E402
from steady.params import ScaledProny  # noqa: E402


def median_ms(fn, repeat):
    fn()
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(ts))


def count_systems(fn):
    count = [0]
    orig = ln._system

    def wrapped(*a, **k):
        count[0] += 1
        return orig(*a, **k)

    ln._system = wrapped
    try:
        fn()
    finally:
        ln._system = orig
    return count[0]


RUBBER = ScaledProny(5.0, (4.0, 8.0, 20.0, 60.0), (1e-2, 1e-3, 1e-4, 1e-5), 0.0)
cases = [
    ("Maxwell K=1 C=0.1 W=1e-3", ScaledProny(0.0, (10.0,), (0.1,), 0.0), 1.0, dict(W=1e-3)),
    ("rubber V/R=100 W=1e-4", RUBBER, 100.0, dict(W=1e-4)),
    ("rubber V/R=100 D=0.02", RUBBER, 100.0, dict(D=0.02)),
    ("Kelvin-Voigt+branch W=1e-4", ScaledProny(5.0, (20.0,), (1e-3,), 1e-3), 30.0, dict(W=1e-4)),
    ("rubber rigid W=1e-4", RUBBER, 100.0, dict(W=1e-4, elastic=False)),
]
print(f"BLAS threads: OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', '(unset)')}, "
      f"cpus={os.cpu_count()}, repeat={args.repeat}")
print(f"{'case':<30} {'n':>3} {'systems':>7} {'median ms':>10}")
for n in (8, 12):
    for label, law, vr, kw in cases:
        run = lambda law=law, vr=vr, kw=kw, n=n: ln.solve_layer_normal(law, vr, n=n, **kw)
        print(f"{label:<30} {n:>3} {count_systems(run):>7} {median_ms(run, args.repeat):>10.1f}")
    ref = median_ms(lambda n=n: solve_normal(1.0, 0.1, W=1e-3, n=n), args.repeat)
    print(f"{'steady.normal, same Maxwell':<30} {n:>3} {'':>7} {ref:>10.1f}")
