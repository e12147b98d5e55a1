"""`viscoroll steady` and `viscoroll figures`: the steady solution from the command line.

`register(subparsers)` is called by `transient.cli.build_parser`. Handlers raise
`ValueError` for bad input; `transient.cli.main` turns it into exit status 2 and a
one-line message.

    viscoroll steady --K 1 --C 0.1 --W 0.001 [--json] [--elastic off] [--n 8]
    viscoroll steady --K 1 --C 0.1 --D 0.05          # contact size instead of load
    viscoroll steady --K 1 --C 0.1 --W 0.01 --mu 0.1 --C1 0.1 --theta 0.1 \
        --beta -0.4 --T-ratio 0.8 --json             # shear (docs/shear.md)
    viscoroll steady SCENARIO.toml [--speed-m-per-s V] [--load-N-per-m w] [--json]
                                                     # physical inputs (scenario mode)
    viscoroll figures --out DIR [--only fig2_pressure ...]

Scenario mode solves at the scenario's last constant stretch (constant load > 0 and
speed != 0), or at the operating point given, with any layer law: the paper's Maxwell
layer through `steady.normal` (as the groups mode), a general Prony law through
`steady.layer_normal` (K, C are then null in the JSON, which gives the law's scaled
constants instead: layer_normal, and layer_shear when the shear problem is solved;
the table prints these in place of K and C). The scenario file is parsed by
the loader that `transient.cli` passes to `register` (steady never imports transient).

`--elastic off` drops the bodies' elasticity (paper eq. 2.5: rigid cylinder and
base on the Maxwell layer; needs C > 0). All numbers are the paper's dimensionless
groups (docs/model.md section 3).

Layout for the tangential problem: the normal part of `steady` is
`_add_normal_arguments` / `normal_results`; a shear part adds its own
`_add_shear_arguments(p)` and `shear_results(args, sol) -> dict` and merges its
dict into `results` in `_run_steady`.
"""

from __future__ import annotations

import argparse
import json
import math
import os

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
    p.add_argument("scenario", nargs="?", default=None, metavar="SCENARIO.toml",
                   help="scenario file (physical inputs); instead of --K, --C, --W/--D")
    p.add_argument("--speed-m-per-s", dest="speed", type=float, default=None, metavar="V",
                   help="with a scenario: rolling speed V [m/s] (default: the last constant "
                        "stretch's)")
    p.add_argument("--load-N-per-m", dest="load", type=float, default=None, metavar="w",
                   help="with a scenario: normal load w [N/m] (default: the last constant "
                        "stretch's)")
    p.add_argument("--K", type=float, default=None, metavar="K",
                   help="layer viscosity group h pi E*/(2 V eta_n), in [0, inf)")
    p.add_argument("--C", type=float, default=None, metavar="C",
                   help="layer compliance group h pi E*/(2 R lambda_n), in [0, inf)")
    size = p.add_mutually_exclusive_group()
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

    if args.scenario is not None:
        return _run_scenario(args)
    from .params import check_number

    # every problem of the groups at once, one line each (the README's promise; a new
    # user's --K -1 --C -0.1 was told of K only)
    problems = [f"{opt} = {val:g}: only with a scenario file"
                for opt, val in (("--speed-m-per-s", args.speed), ("--load-N-per-m", args.load))
                if val is not None]
    for opt, val in (("--K", args.K), ("--C", args.C)):
        if val is None:
            problems.append(f"{opt}: required (or give a scenario file)")
        else:
            try:
                check_number(opt.lstrip("-"), val, "", low=0.0)
            except ValueError as exc:
                problems.append(str(exc))
    if args.W is None and args.D is None:
        problems.append("--W or --D: one is required (or give a scenario file)")
    for opt, val in (("--W", args.W), ("--D", args.D)):
        if val is not None:
            try:
                check_number(opt.lstrip("-"), val, "", low=0.0, low_open=True)
            except ValueError as exc:
                problems.append(str(exc))
    if problems:
        exc = ValueError("; ".join(problems))
        exc.problems = problems
        raise exc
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
    _warn_limits(sol.D, L=sol.L)
    return 0


def _warn_limits(D: float, h_over_R: float | None = None, delta_max: float | None = None,
                 L: float = 0.0) -> None:
    """Warn (stderr, after the results: an error above stays the only line) where the
    solution leaves the model's assumptions (`steady.params.limit_warnings`, the same
    limits `viscoroll run` warns of)."""
    import sys

    from .params import limit_warnings

    for line in limit_warnings(D, h_over_R, delta_max, L):
        print(f"viscoroll steady: warning: {line}", file=sys.stderr)


# --- the shear part of `viscoroll steady` (steady.shear; docs/shear.md) -------------

SHEAR_KEYS = (
    ("mu", "friction coefficient"),
    ("C1", "h pi E*/(2 R lambda_tau), layer shear compliance group"),
    ("K1", "h pi E*/(2 V eta_tau), layer shear viscosity group"),
    ("beta", "pi E* (k1 - k2)/2, normal-tangential coupling (eq. 3.1)"),
    ("shear", "general (eqs. 3.2-3.5) or simplified (closed forms 3.8-3.13)"),
    ("T", "2Q/(pi R E*), tangential force the cylinder exerts on the base (+x)"),
    ("T_over_muW", "T/(mu W)"),
    ("delta", "(V - omega R)/V, creepage"),
    ("M", "2 m/(pi E* R^2), driving moment: D^2 int (xi+L) P - T (eq. 4.1)"),
    ("mu_R", "M/W, rolling friction coefficient (eq. 4.2)"),
    ("zones", "stick and slip zones in xi, trailing (-1) to leading (+1)"),
    ("B", "delta/K1 (simplified model, eq. 3.7)"),
    ("De_tau", "C1/(K1 D), shear Deborah number (eq. 3.7)"),
)


def _add_shear_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("shear (paper sections 3-4; given --mu, or with a scenario file: "
                             "--T-ratio and --delta replace its tangential control)")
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


# --- scenario mode: physical inputs (docs/steady.md) -------------------------------

_LOADER = None     # set by register(load_scenario=...): path -> scenario object


def operating_point(scn):
    """(V [m/s], w [N/m], Q [N/m] or None, slip velocity [m/s] or None) on the
    scenario's last constant stretch: the last pair of table entries between which the
    load (> 0), the speed (!= 0) and the tangential control are all constant.
    ValueError when there is none."""
    T, w, V = scn.time_s, scn.normal_load_N_per_m, scn.velocity_m_per_s
    Q, s = scn.tangential_force_N_per_m, scn.slip_velocity_m_per_s
    for i in range(len(T) - 2, -1, -1):
        same = w[i] == w[i + 1] and V[i] == V[i + 1]
        for a in (Q, s):
            if a is not None:
                same = same and a[i] == a[i + 1]
        if same and w[i] > 0 and V[i] != 0:
            return (float(V[i]), float(w[i]), None if Q is None else float(Q[i]),
                    None if s is None else float(s[i]))
    raise ValueError(f"{scn.source}: motion has no constant stretch with load > 0 and speed "
                     "!= 0; give --speed-m-per-s and --load-N-per-m")


_LAW_MEANINGS = {
    "layer_normal": "normal law, scaled (docs/model.md 1b): P = e_inf v3/R + sum S_i + "
                    "visc d(v3/R)/dt, dS_i/dt + S_i/tau_i = e_i d(v3/R)/dt",
    "layer_shear": "shear law, scaled likewise (q, u3/R)",
}


def _law_dict(law) -> dict:
    """A `ScaledProny` as JSON: e_inf [-], e (branches' moduli) [-], tau_s (their
    relaxation times, temperature shift applied) [s], visc_s (parallel dashpot) [s]."""
    return dict(e_inf=float(law.e_inf), e=[float(x) for x in law.e],
                tau_s=[float(x) for x in law.tau], visc_s=float(law.visc))


def _law_text(d: dict) -> str:
    """One table cell for `_law_dict`: e_inf, then e_i/tau_i per branch, then visc."""
    parts = [f"e_inf {d['e_inf']:.6g}"]
    parts += [f"e {e:.6g} tau {t:.6g} s" for e, t in zip(d["e"], d["tau_s"])]
    if d["visc_s"]:
        parts.append(f"visc {d['visc_s']:.6g} s")
    return "; ".join(parts)


def _run_scenario(args) -> int:
    from .layer_normal import solve_layer_normal
    from .normal import DEFAULT_N, solve_normal
    from .params import check_number

    if _LOADER is None:
        raise ValueError("steady SCENARIO.toml: no scenario loader registered "
                         "(run it through the viscoroll command)")
    given = [o for o, v in (("--K", args.K), ("--C", args.C), ("--W", args.W), ("--D", args.D),
                            ("--mu", args.mu), ("--K1", args.K1), ("--theta", args.theta),
                            ("--C1", args.C1 or None), ("--beta", args.beta or None),
                            ("--shear", None if args.shear == "general" else args.shear))
             if v is not None]
    if given:
        raise ValueError(f"{given[0]}: not with a scenario file (its physical inputs set "
                         "the groups)")
    scn = _LOADER(args.scenario)
    pr = scn.problem
    # the scenario's last constant stretch gives what the options do not: speed, load
    # and the tangential control (a new user's --speed/--load dropped its force)
    try:
        V, w, Q, slip = operating_point(scn)
    except ValueError:
        if args.speed is None or args.load is None:
            raise
        V, w, Q, slip = None, None, None, None
    if args.speed is not None:
        V = check_number("--speed-m-per-s", args.speed, "m/s")
        if V == 0.0:
            raise ValueError("--speed-m-per-s = 0 m/s: must be non-zero (steady rolling; "
                             "a negative speed rolls in -x, solved as the mirror image)")
    if args.load is not None:
        w = check_number("--load-N-per-m", args.load, "N/m", low=0.0, low_open=True)
    if args.T_ratio is not None:     # Q/(mu w) in place of the scenario's control
        ratio = check_number("--T-ratio", args.T_ratio, "", low=-1.0, high=1.0)
        Q, slip = ratio * pr.friction_coefficient * w, None
    elif args.delta is not None:     # creepage (V - omega R)/V: slip velocity delta V
        Q, slip = None, check_number("--delta", args.delta, "") * V
    elif Q is not None and abs(Q) > pr.friction_coefficient * w:
        # the scenario's force at another load: named in its own units (it was refused
        # in the scaled groups only)
        raise ValueError(f"motion.tangential_force_N_per_m = {Q:g} N/m at the load {w:g} N/m: "
                         f"beyond mu w = {pr.friction_coefficient * w:g} N/m (full sliding: no "
                         "steady rolling solution); raise --load-N-per-m or give --T-ratio")
    # rolling in -x is the mirror image: solve at |V| (the tangential force mirrors too)
    sign = math.copysign(1.0, V)
    V = abs(V)
    n = DEFAULT_N if args.n is None else args.n
    W = 2.0 * w / (math.pi * pr.radius_m * pr.E_star)
    if pr.is_maxwell:
        from .params import check_groups

        # the layer's scaled constants first, each named by the scenario key it comes
        # from (the groups' own check said "K = inf" of a K the user never entered)
        check_groups(pr, pr.rates())
        g = pr.groups(velocity_m_per_s=V, normal_load_N_per_m=w)
        sol = solve_normal(g.K, g.C, W=W, elastic=args.elastic, n=n)
        results = normal_results(sol)
        law = "maxwell" if pr.layer is not None else "none"
    else:
        g = None
        normal, _ = pr.scaled_layer()
        sol = solve_layer_normal(normal, V / pr.radius_m, W=W, elastic=args.elastic, n=n)
        # K and C are the paper's Maxwell groups: null in the JSON, and the law's own
        # scaled constants (its branches) in their place
        results = {k: (None if k in ("K", "C") else float(getattr(sol, k))) for k, _ in NORMAL_KEYS}
        results.update(elastic=bool(sol.elastic), n=int(sol.n), layer_normal=_law_dict(normal))
        law = "prony"
    results.update(law=law, speed_m_per_s=sign * V, load_N_per_m=w,
                   contact_trailing_m=sol.x_trailing * pr.radius_m,
                   contact_leading_m=sol.x_leading * pr.radius_m)
    shear_needed = (Q is not None and Q != 0.0) or slip is not None
    if shear_needed:
        from .shear import solve_shear

        kw = dict(mu=pr.friction_coefficient, beta=pr.beta, elastic=args.elastic)
        if g is not None:                  # the paper's Maxwell layer: its groups
            kw.update(C1=g.C1, K1=g.K1)
        else:                              # a general shear law: its creep compliance
            kw.update(law=pr.scaled_layer()[1], V_over_R_per_s=V / pr.radius_m)
            results["layer_shear"] = _law_dict(pr.scaled_layer()[1])
        if slip is not None:
            kw["delta"] = slip * sign / V
        else:
            kw["T"] = 2.0 * Q / (math.pi * pr.radius_m * pr.E_star) * sign
        from .shear import N_DEFAULT

        s = solve_shear(sol, n=N_DEFAULT if args.shear_n is None else args.shear_n, **kw)
        results.update(mu=float(s.mu), C1=float(s.C1), K1=float(s.K1), beta=float(s.beta),
                       shear="general", T=float(s.T), T_over_muW=float(s.T_over_muW),
                       delta=float(s.delta), M=float(s.M), mu_R=float(s.mu_R),
                       zones=[{"start": a, "end": b, "kind": k} for a, b, k in s.zones])
    # m/R = mu_R w: the driving moment over R, which holds -Q under traction (eq. 4.1);
    # the pressure's own moment, the rolling resistance proper, is (mu_R + T/W) w, both
    # in the rolling sense (the mirror image's, the same for +-V)
    T_roll = results.get("T", 0.0)
    results["rolling_resistance_N_per_m"] = results["mu_R"] * w
    results["pressure_moment_N_per_m"] = (results["mu_R"] + T_roll / W) * w
    if sign < 0 and "T" in results:
        # the force in the fixed frame (+x), as the scenario's Q and --T-ratio give it
        # (an independent review: --T-ratio 0.3 at -0.5 m/s printed T_over_muW -0.3)
        results["T"], results["T_over_muW"] = -results["T"], -results["T_over_muW"]
    # Q [N/m] (the scenario's own unit; T is its scaled group), fixed frame
    results["tangential_force_N_per_m"] = results.get("T", 0.0) * w / W
    meanings = dict(NORMAL_KEYS)
    meanings.update(SHEAR_KEYS)
    meanings.update(elastic="bodies' elasticity (eq. 2.1) or rigid (eq. 2.5)",
                    n="Gauss nodes per panel",
                    law="layer law: none, maxwell (paper) or prony (general)",
                    speed_m_per_s="rolling speed V [m/s]", load_N_per_m="normal load w [N/m]",
                    contact_trailing_m="-a [m]", contact_leading_m="b [m]",
                    rolling_resistance_N_per_m="mu_R w = m/R [N/m], the driving moment over R: "
                                               "includes -Q under traction (eq. 4.1)",
                    pressure_moment_N_per_m="(mu_R + T/W) w [N/m]: the pressure's moment over R, "
                                            "the rolling resistance without the traction's -Q",
                    tangential_force_N_per_m="Q = T w/W [N/m], the tangential force the cylinder "
                                             "exerts on the base (+x; on the cylinder: -Q)",
                    **_LAW_MEANINGS)
    if not args.json and "zones" in results:
        results["zones"] = ", ".join(f"{z['kind']} [{z['start']:.4f}, {z['end']:.4f}]"
                                     for z in results["zones"])
    if not args.json and law == "prony":   # the table: the laws in place of K = C = None
        laws = {k: _law_text(results.pop(k)) for k in ("layer_normal", "layer_shear")
                if k in results}
        results = {**laws, **{k: v for k, v in results.items() if k not in ("K", "C")}}
    _emit(results, meanings, args.json)
    lay = pr.layer
    _warn_limits(sol.D, None if lay is None else lay.thickness_m / pr.radius_m, sol.delta_max,
                 L=sol.L)
    return 0


def register(subparsers, load_scenario=None, commands=("steady", "figures")) -> None:
    """Add the `steady` and `figures` subcommands (or those of `commands`) to a
    `viscoroll` parser.

    load_scenario: path -> scenario (with .problem, .time_s, .normal_load_N_per_m,
    .velocity_m_per_s, .tangential_force_N_per_m, .slip_velocity_m_per_s, .source),
    for `viscoroll steady SCENARIO.toml`; injected by transient.cli so that steady
    never imports transient. (`figures` imports steady.figures for its help.)"""
    global _LOADER
    if load_scenario is not None:
        _LOADER = load_scenario
    if "steady" in commands:
        _register_steady(subparsers)
    if "figures" in commands:
        _register_figures(subparsers)


def _register_steady(subparsers) -> None:
    p = subparsers.add_parser(
        "steady", help="steady moving-frame solution (paper eqs. 2.1-2.4, 4.1-4.2)",
        description="Steady rolling in the moving frame: contact size, shift, layer "
        "penetration and rolling friction (free rolling, T = 0), in the paper's "
        "dimensionless groups; or from a scenario file (physical inputs, any layer law: "
        "docs/steady.md, docs/layers.md).")
    _add_normal_arguments(p)
    _add_shear_arguments(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_run_steady)


def _register_figures(subparsers) -> None:
    f = subparsers.add_parser(
        "figures", help="the paper's Figs. 2-4 as PNG with CSV data",
        description="Write the paper's figures (PNG) and their data (CSV) into DIR.")
    f.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")
    f.add_argument("--only", nargs="+", metavar="NAME", default=None,
                   help="draw only these figures, one or more of: " + ", ".join(_figure_names()))
    f.set_defaults(func=_run_figures)
