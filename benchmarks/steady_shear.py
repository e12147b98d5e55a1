"""Time steady.shear.solve_shear (general solver) and the closed forms: medians.

    python benchmarks/steady_shear.py [--repeat 5]

Cases: the paper's Fig. 4 curve 3 (C = 0.1, K = 1, W = 0.01, mu = 0.1, C1 = 0.1,
theta = 0.1, beta = -0.4, T = 0.8 mu W) on the elastic normal solution, and Carter
(Hertz pressure, no layer, T = 0.6 mu W), at several resolutions n (cells).
"""

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from steady.normal import solve_normal  # noqa: E402
from steady.shear import hertz_profile, solve_shear, solve_shear_simplified  # noqa: E402


def median_time(fn, repeat):
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts), out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    p = solve_normal(1.0, 0.1, W=0.01)
    h = hertz_profile(0.01)
    print(f"{'case':<28}{'n':>6}{'median s':>12}{'iterations':>12}")
    for n in (200, 400, 800, 1600):
        t, s = median_time(lambda: solve_shear(p, C1=0.1, theta=0.1, beta=-0.4, mu=0.1,
                                               T=0.0008, n=n), args.repeat)
        print(f"{'fig4 curve 3 (general)':<28}{n:>6}{t:>12.4f}{s.iterations:>12}")
    for n in (200, 400, 800, 1600):
        t, s = median_time(lambda: solve_shear(h, C1=0.0, mu=0.1, T=0.0006, n=n), args.repeat)
        print(f"{'Carter (general)':<28}{n:>6}{t:>12.4f}{s.iterations:>12}")
    t, s = median_time(lambda: solve_shear_simplified(p, C1=0.1, theta=0.1, mu=0.1, T=0.0008),
                       args.repeat)
    print(f"{'fig4 simplified (closed)':<28}{'-':>6}{t:>12.4f}{0:>12}")


if __name__ == "__main__":
    main()
