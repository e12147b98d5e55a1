"""Timing of steady.normal.solve_normal: prints a table of medians (ms).

    python benchmarks/bench_steady.py [--repeat 30] [--blas-threads 1]

--blas-threads sets OPENBLAS_NUM_THREADS/OMP_NUM_THREADS before numpy loads (the
systems are small, N = 273 at the default n = 8; on a busy machine threaded BLAS
only adds contention: see docs/steady.md). Without it the environment is used as is.
"""

import argparse
import os
import sys
import time

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--repeat", type=int, default=30)
ap.add_argument("--blas-threads", type=int, default=None)
args = ap.parse_args()
if args.blas_threads is not None:
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = str(args.blas_threads)

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import numpy as np  # noqa: E402

import steady.normal as nm  # noqa: E402


def median_ms(fn, repeat):
    fn()  # warm (operators cached)
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(ts)), 1e3 * float(np.min(ts))


def count_solves(fn):
    count = [0]
    orig = nm._solve_fixed_D

    def wrapped(*a, **k):
        count[0] += 1
        return orig(*a, **k)

    nm._solve_fixed_D = wrapped
    try:
        fn()
    finally:
        nm._solve_fixed_D = orig
    return count[0]


cases = [
    ("K=1 C=0.1 W=1e-3 (default)", dict(K=1.0, C=0.1, W=1e-3)),
    ("Hertz K=0 C=0 W=1e-3", dict(K=0.0, C=0.0, W=1e-3)),
    ("K=100 C=0.1 W=1e-5", dict(K=100.0, C=0.1, W=1e-5)),
    ("K=0.1 C=10 W=1e-1", dict(K=0.1, C=10.0, W=1e-1)),
    ("rigid (2.5) K=1 C=0.1 W=1e-3", dict(K=1.0, C=0.1, W=1e-3, elastic=False)),
    ("given D: K=1 C=0.1 D=0.05", dict(K=1.0, C=0.1, D=0.05)),
]
print(f"BLAS threads: OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', '(unset)')}, "
      f"cpus={os.cpu_count()}, repeat={args.repeat}")
print(f"{'case':<32} {'n':>3} {'N':>5} {'solves':>6} {'median ms':>10} {'min ms':>8}")
for n in (nm.DEFAULT_N, 12):
    t0 = time.perf_counter()
    nm._operators.cache_clear()
    ops = nm._operators(n)
    build = 1e3 * (time.perf_counter() - t0)
    print(f"{'operator build (once per n)':<32} {n:>3} {ops.xi.size:>5} {'':>6} {build:>10.1f} {'':>8}")
    for label, kw in cases:
        def run(kw=kw, n=n):
            return nm.solve_normal(n=n, **kw)
        med, mn = median_ms(run, args.repeat if n == nm.DEFAULT_N else max(args.repeat // 3, 3))
        print(f"{label:<32} {n:>3} {ops.xi.size:>5} {count_solves(run):>6} {med:>10.2f} {mn:>8.2f}")
