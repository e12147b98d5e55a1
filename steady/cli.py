"""`viscoroll steady` and `viscoroll figures`: the steady solution from the command line.

`register(subparsers)` is called by `transient.cli.build_parser`. Handlers raise
`ValueError` for bad input; `transient.cli.main` turns it into exit status 2 and a
one-line message.

    viscoroll steady --K 1 --C 0.1 --W 0.001 [--json] [--elastic off] [--n 8]
    viscoroll steady --K 1 --C 0.1 --D 0.05          # contact size instead of load
    viscoroll steady --K 1 --C 0.1 --W 0.01 --mu 0.1 --C1 0.1 --theta 0.1 \
        --beta -0.4 --T-ratio 0.8 --json             # shear (docs/shear.md)
    viscoroll figures --out DIR [--only fig2_pressure ...]

`--elastic off` drops the bodies' elasticity (paper eq. 2.5: rigid cylinder and
base on the Maxwell layer; needs C > 0). All numbers are the paper's dimensionless
groups (MODEL.md section 3).

Layout for the tangential problem: the normal part of `steady` is
`_add_normal_arguments` / `normal_results`; a shear part adds its own
`_add_shear_arguments(p)` and `shear_results(args, sol) -> dict` and merges its
dict into `results` in `_run_steady`.
"""

from __future__ import annotations

import argparse
import os
import json

__all__ = ["register", "normal_results", "shear_results"]

# (key, meaning) in output order: the keys of the JSON object and the table rows.
NORMAL_KEYS = (
    ("K", "h pi E*/(2 V eta_n), layer viscosity group"),
    ("C", "h pi E*/(2 R lambda_n), layer compliance group"),
    ("W", "2 w/(pi R E*), normal load"),
    ("D", "(a+b)/(2R), contact half-length"),
    ("D0", "sqrt(2W), Hertz half-length"),
    ("D_over_D0", "D/D0"),
    ("L", "(b-a)/(a+b), shift of the contact towards the leading edge"),
    ("x_trailing", "-a/R, trailing edge"),
    ("x_leading", "b/R, leading edge"),
    ("delta_max", "max v3/R, layer penetration"),
    ("xi_delta_max", "xi where it is reached"),
    ("M", "2 m/(pi E* R^2), rolling moment (free rolling; with --mu: minus T, eq. 4.1)"),
    ("mu_R", "M/W, rolling friction coefficient"),
)


def _on_off(text: str) -> bool:
    t = text.strip().lower()
    if t in ("on", "true", "yes", "1"):
        return True
    if t in ("off", "false", "no", "0"):
        return False
    raise argparse.ArgumentTypeError(f"must be on or off, not {text!r}")


def _add_normal_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--K", type=float, required=True, metavar="K",
                   help="layer viscosity group h pi E*/(2 V eta_n), in [0, inf)")
    p.add_argument("--C", type=float, required=True, metavar="C",
                   help="layer compliance group h pi E*/(2 R lambda_n), in [0, inf)")
    size = p.add_mutually_exclusive_group(required=True)
    size.add_argument("--W", type=float, metavar="W",
                      help="normal load 2w/(pi R E*), in (0, inf)")
    size.add_argument("--D", type=float, metavar="D",
                      help="contact half-length (a+b)/(2R) instead of the load, in (0, inf)")
    p.add_argument("--elastic", type=_on_off, default=True, metavar="on|off",
                   help="off: rigid cylinder and base (paper eq. 2.5), needs C > 0 "
                        "(default on)")
    p.add_argument("--n", type=int, default=None, metavar="N",
                   help=f"Gauss nodes per panel, 4..40 (default {_default_n()})")


def _default_n() -> int:
    from .normal import DEFAULT_N
    return DEFAULT_N


def normal_results(sol) -> dict:
    """The scalar results of a `NormalSolution`, keyed as in NORMAL_KEYS."""
    out = {k: float(getattr(sol, k)) for k, _ in NORMAL_KEYS}
    out["elastic"] = bool(sol.elastic)
    out["n"] = int(sol.n)
    return out


def _emit(results: dict, meanings: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(results))
        return
    width = max(len(k) for k in results)
    for k, v in results.items():
        val = f"{v:.10g}" if isinstance(v, float) else str(v)
        print(f"{k:<{width}}  {val:>18}  {meanings.get(k, '')}")


def _run_steady(args) -> int:
    from .normal import DEFAULT_N, solve_normal

    n = DEFAULT_N if args.n is None else args.n
    if args.W is not None:
        sol = solve_normal(args.K, args.C, W=args.W, elastic=args.elastic, n=n)
    else:
        sol = solve_normal(args.K, args.C, D=args.D, elastic=args.elastic, n=n)
    results = normal_results(sol)
    meanings = dict(NORMAL_KEYS)
    meanings.update(elastic="bodies' elasticity (eq. 2.1) or rigid (eq. 2.5)",
                    n="Gauss nodes per panel")
    shear = shear_results(args, sol)  # {} without --mu; M, mu_R then include T
    results.update(shear)
    meanings.update(SHEAR_KEYS)
    if shear and not args.json:
        results["zones"] = ", ".join(f"{z['kind']} [{z['start']:.4f}, {z['end']:.4f}]"
                                     for z in shear["zones"])
    _emit(results, meanings, args.json)
    if sol.D > 0.1:  # after the results: an error above stays the only line
        import sys

        print(f"viscoroll steady: warning: contact half-width (a+b)/(2R) = D = {sol.D:.3g} > 0.1: "
              "beyond the small-contact (half-plane, f = x^2/2R) assumption of the model",
              file=sys.stderr)
    return 0


# --- the shear part of `viscoroll steady` (steady.shear; docs/shear.md) -------------

SHEAR_KEYS = (
    ("mu", "friction coefficient"),
    ("C1", "h pi E*/(2 R lambda_tau), layer shear compliance group"),
    ("K1", "h pi E*/(2 V eta_tau), layer shear viscosity group"),
    ("beta", "pi E* (k1 - k2)/2, normal-tangential coupling (eq. 3.1)"),
    ("shear", "general (eqs. 3.2-3.5) or simplified (closed forms 3.8-3.13)"),
    ("T", "2Q/(pi R E*), tangential force (cylinder on base, +x)"),
    ("T_over_muW", "T/(mu W)"),
    ("delta", "(V - omega R)/V, creepage"),
    ("M", "2 m/(pi E* R^2), driving moment: D^2 int (xi+L) P - T (eq. 4.1)"),
    ("mu_R", "M/W, rolling friction coefficient (eq. 4.2)"),
    ("zones", "stick and slip zones in xi, trailing (-1) to leading (+1)"),
    ("B", "delta/K1 (simplified model, eq. 3.7)"),
    ("De_tau", "C1/(K1 D), shear Deborah number (eq. 3.7)"),
)


def _add_shear_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("shear (paper sections 3-4; given --mu)")
    g.add_argument("--mu", type=float, default=None, metavar="MU",
                   help="friction coefficient, in [0, inf); turns the shear problem on")
    g.add_argument("--C1", type=float, default=0.0, metavar="C1",
                   help="layer shear compliance group h pi E*/(2 R lambda_tau), in [0, inf) "
                        "(default 0: no layer in shear)")
    lay = g.add_mutually_exclusive_group()
    lay.add_argument("--K1", type=float, default=None, metavar="K1",
                     help="layer shear viscosity group h pi E*/(2 V eta_tau), in [0, inf)")
    lay.add_argument("--theta", type=float, default=None, metavar="THETA",
                     help="C1 K/(C K1), ratio of relaxation times, in (0, inf); needs K, C > 0")
    g.add_argument("--beta", type=float, default=0.0, metavar="BETA",
                   help="pi E* (k1 - k2)/2 (eq. 3.1), default 0")
    load = g.add_mutually_exclusive_group()
    load.add_argument("--T-ratio", dest="T_ratio", type=float, default=None, metavar="R",
                      help="tangential force T/(mu W), in [-1, 1] (default 0: free rolling)")
    load.add_argument("--delta", type=float, default=None, metavar="DELTA",
                      help="creepage (V - omega R)/V instead of the force")
    g.add_argument("--shear", choices=("general", "simplified"), default="general",
                   help="general solver, or the simplified model's closed forms "
                        "(beta = 0, bodies' shear compliance neglected)")
    g.add_argument("--shear-n", dest="shear_n", type=int, default=None, metavar="N",
                   help="cells across the contact for the shear solver (default "
                        "steady.shear.N_DEFAULT)")


def shear_results(args, sol) -> dict:
    """The shear results for the normal solution `sol`, keyed as in SHEAR_KEYS; {} when
    --mu is not given (then no shear option may be given either)."""
    from .params import check_number
    from .shear import N_DEFAULT, solve_shear, solve_shear_simplified

    if args.mu is None:
        extra = [o for o, v in (("--C1", args.C1 != 0.0), ("--K1", args.K1 is not None),
                                ("--theta", args.theta is not None), ("--beta", args.beta != 0.0),
                                ("--T-ratio", args.T_ratio is not None),
                                ("--delta", args.delta is not None),
                                ("--shear", args.shear != "general"),
                                ("--shear-n", args.shear_n is not None)) if v]
        if extra:
            raise ValueError(f"{extra[0]} needs --mu (the friction coefficient) for the "
                             "shear problem")
        return {}
    n = N_DEFAULT if args.shear_n is None else args.shear_n
    kw = dict(mu=args.mu, C1=args.C1, K1=args.K1, theta=args.theta, n=n)
    if args.delta is not None:
        kw["delta"] = args.delta
    else:
        ratio = 0.0 if args.T_ratio is None else args.T_ratio
        ratio = check_number("--T-ratio", ratio, "", low=-1.0, high=1.0)
        kw["T"] = ratio * check_number("mu", args.mu, "", low=0.0) * sol.W
    if args.shear == "simplified":
        if args.beta != 0.0:
            raise ValueError(f"beta = {args.beta:g}: the simplified model has beta = 0 "
                             "(drop --beta, or use --shear general)")
        s = solve_shear_simplified(sol, **kw)
    else:
        s = solve_shear(sol, beta=args.beta, **kw)
    out = dict(mu=float(s.mu), C1=float(s.C1), K1=float(s.K1), beta=float(s.beta),
               shear=args.shear, T=float(s.T), T_over_muW=float(s.T_over_muW),
               delta=float(s.delta), M=float(s.M), mu_R=float(s.mu_R),
               zones=[{"start": a, "end": b, "kind": k} for a, b, k in s.zones])
    if args.shear == "simplified":
        out.update(B=float(s.B), De_tau=float(s.De_tau))
    return out


def _figure_names() -> list[str]:
    from .figures import FIGURES
    return list(FIGURES)


def _run_figures(args) -> int:
    from .figures import FIGURES, write_all

    if os.path.exists(args.out) and not os.path.isdir(args.out):
        raise ValueError(f"--out {args.out}: exists and is not a folder")
    names = args.only or list(FIGURES)
    for path in write_all(args.out, names):
        print(path)
    return 0


def register(subparsers) -> None:
    """Add the `steady` and `figures` subcommands to a `viscoroll` parser."""
    p = subparsers.add_parser(
        "steady", help="steady moving-frame solution (paper eqs. 2.1-2.4, 4.1-4.2)",
        description="Steady rolling in the moving frame: contact size, shift, layer "
        "penetration and rolling friction (free rolling, T = 0), in the paper's "
        "dimensionless groups.")
    _add_normal_arguments(p)
    _add_shear_arguments(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_run_steady)

    f = subparsers.add_parser(
        "figures", help="the paper's Figs. 2-4 as PNG with CSV data",
        description="Write the paper's figures (PNG) and their data (CSV) into DIR.")
    f.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")
    f.add_argument("--only", nargs="+", metavar="NAME", default=None,
                   help="draw only these figures, one or more of: " + ", ".join(_figure_names()))
    f.set_defaults(func=_run_figures)
