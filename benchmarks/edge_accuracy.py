"""Accuracy of the transient's contact edges against steady across the layer's spring:
D_rel (half-width), L_abs (contact centre) and mu_R (rolling resistance) errors of a
run rolled at constant speed, from `transient.check` (an accuracy table, not timing).

    python benchmarks/edge_accuracy.py [--K 1] [--W 1e-3] [--widths 6] [--C 1e-4,1e-3,1e-2,0.1,1]

Default resolution (64 cells per contact width). Issue 13 item 9: the sub-cell edge
law (`transient.core.stepper._interval`).
"""

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--K", type=float, default=1.0)
ap.add_argument("--W", type=float, default=1e-3)
ap.add_argument("--widths", type=float, default=6.0)
ap.add_argument("--C", default="1e-4,1e-3,1e-2,0.1,1")
args = ap.parse_args()

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)

from steady import solve_normal  # noqa: E402
from transient.check import check_result  # noqa: E402
from transient.runner import simulate  # noqa: E402
from transient.scenario import parse_scenario  # noqa: E402
from transient_cases import rolling_text  # noqa: E402

print(f"K = {args.K:g}, W = {args.W:g}, {args.widths:g} contact widths rolled")
print(f"{'C':>8} {'D_rel':>10} {'L_abs':>10} {'mu_R_err':>10} {'cells':>6} {'s':>5}")
for C in (float(c) for c in args.C.split(",")):
    sol = solve_normal(args.K, C, args.W)
    scn = parse_scenario(rolling_text(args.W, widths=args.widths, D_guess=sol.D, C=C, K=args.K))
    t0 = time.perf_counter()
    res = simulate(scn)
    v = check_result(scn, res).values
    print(f"{C:8.0e} {v['D_rel']:+10.2e} {v['L_abs']:+10.2e} {v['mu_R_err']:10.2e} "
          f"{res.disc.n_win:6d} {time.perf_counter() - t0:5.0f}", flush=True)
