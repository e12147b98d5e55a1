"""`viscoroll layer fit`: bring measured data into a scenario's layer (docs/fit.md).

    viscoroll layer fit DATA.csv --out LAYER.toml [--plot FIT.png]
        DMA data (frequency_Hz, storage_modulus_Pa, loss_modulus_Pa; or time_s,
        relaxation_modulus_Pa; optional temperature_C) -> a Prony series per
        direction, with a master curve and a WLF shift when there are several
        temperatures: the [layer], [layer.normal], [layer.shear], [layer.shift] tables.
    viscoroll layer fit --rolling-friction MEASURED.csv --scenario BASE.toml --out LAYER.toml
        a measured mu_R(V) curve (speed_m_per_s, mu_R; optional contact_width_m) ->
        the paper's Maxwell constants lambda_n, eta_n through the steady solver, with
        their uncertainty and how well the data determine them.

The numerics are `steady.fit`; this module reads arguments, writes the TOML and the
figure. Bad input raises ValueError (exit status 2 through `transient.cli.main`).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

__all__ = ["register"]

_DPI = 110


def register(sub) -> None:
    """Add `layer` (with its `fit` subcommand) to the `viscoroll` subparsers."""
    lay = sub.add_parser("layer", help="the layer's law from measured data (`layer fit`)",
                         description="Tools for the coating's visco-elastic law.")
    lsub = lay.add_subparsers(dest="layer_command", required=True, metavar="COMMAND")
    f = lsub.add_parser(
        "fit", help="fit a Prony series (DMA data) or the Maxwell constants (rolling friction)",
        description="Fit the layer's law: a Prony series (and WLF shift) from DMA data, or, "
        "with --rolling-friction, the paper's Maxwell constants from a measured rolling "
        "friction curve through the steady solver. See docs/fit.md.")
    f.add_argument("data", nargs="?", help="DMA data (CSV; see docs/fit.md)")
    f.add_argument("--out", required=True, help="output TOML with the [layer.*] tables")
    f.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    f.add_argument("--plot", metavar="FIT.png", help="also draw the data and the fit")
    f.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    f.add_argument("--thickness-m", type=float, help="the coating's thickness h [m], written "
                   "into [layer] (DMA mode; default: a comment to fill in)")
    d = f.add_argument_group("DMA data")
    d.add_argument("--data-modulus", choices=("tensile", "shear"), default="tensile",
                   help="what the data measure: the tensile E (default) or the shear G")
    d.add_argument("--direction", choices=("normal", "shear", "both"), default="both",
                   help="tables to write (default both): [layer.normal] gets E(t), "
                   "[layer.shear] G(t); the one not measured is G = E/(2(1+nu))")
    d.add_argument("--poisson-ratio", type=float, default=0.5,
                   help="nu for the conversion between E and G, constant in time "
                   "(default 0.5: rubber above its glass transition)")
    d.add_argument("--reference-temperature-C", type=float,
                   help="T_ref of the master curve, one of the data's temperatures "
                   "(default: the median one)")
    d.add_argument("--temperature-C", type=float,
                   help="the layer's temperature written into [layer] (default T_ref)")
    d.add_argument("--per-decade", type=float, default=2.0,
                   help="relaxation times per decade of the starting grid (default 2)")
    d.add_argument("--prune", type=float, default=1e-4,
                   help="drop branches contributing less than this fraction to every "
                   "point (default 1e-4)")
    r = f.add_argument_group("rolling friction (inverse problem)")
    r.add_argument("--rolling-friction", metavar="MEASURED.csv",
                   help="measured speed_m_per_s, mu_R (and contact_width_m) to fit")
    r.add_argument("--scenario", metavar="BASE.toml",
                   help="the rig: bodies, radius, layer thickness and the start values of "
                   "normal_modulus_Pa, normal_viscosity_Pa_s (needed with --rolling-friction)")
    r.add_argument("--load-N-per-m", type=float,
                   help="load per length w [N/m] (default: the scenario's final load, or its "
                   "peak load when it ends unloaded)")
    r.add_argument("--rigid-bodies", action="store_true",
                   help="rigid cylinder and base (paper eq. 2.5) instead of the elastic bodies")
    r.add_argument("--no-width", action="store_true",
                   help="ignore a contact_width_m column")
    f.set_defaults(func=_cmd_fit)


def _check_out(args) -> Path:
    out = Path(args.out)
    if out.exists() and not args.overwrite:
        raise ValueError(f"--out {out}: exists; give --overwrite to replace it")
    if out.is_dir():
        raise ValueError(f"--out {out}: is a directory")
    return out


def _cmd_fit(args) -> int:
    if (args.data is None) == (args.rolling_friction is None):
        raise ValueError("give either DATA.csv (DMA) or --rolling-friction MEASURED.csv")
    out = _check_out(args)
    if args.rolling_friction is not None:
        return _fit_rolling(args, out)
    if args.scenario is not None:
        raise ValueError("--scenario: only with --rolling-friction")
    return _fit_dma(args, out)


# --- DMA ------------------------------------------------------------------------------

def _fit_dma(args, out: Path) -> int:
    from steady.fit import fit_dma, layer_toml, read_dma_csv
    from steady.params import check_number

    nu = check_number("--poisson-ratio", args.poisson_ratio, "", low=-1.0, high=0.5,
                      low_open=True)
    if args.thickness_m is not None:
        check_number("--thickness-m", args.thickness_m, "m", low=0.0, low_open=True)
    curves = read_dma_csv(args.data)
    measured = "normal" if args.data_modulus == "tensile" else "shear"
    fit = fit_dma(curves, reference_temperature_C=args.reference_temperature_C,
                  per_decade=args.per_decade, prune=args.prune, name=f"layer.{measured}")
    if args.temperature_C is not None and fit.shift is None:
        raise ValueError(f"--temperature-C = {args.temperature_C:g} degC: needs data at several "
                         "temperatures (a WLF shift)")
    if fit.shift is not None:
        fit.shift.a_T(fit.reference_temperature_C if args.temperature_C is None
                      else args.temperature_C)   # validates the WLF range
    G_over_E = 1.0 / (2.0 * (1.0 + nu))
    laws = {measured: fit.prony}
    other = "shear" if measured == "normal" else "normal"
    if args.direction in ("both", other):
        from steady.params import Prony
        k = G_over_E if other == "shear" else 1.0 / G_over_E
        p = fit.prony
        laws[other] = Prony(p.equilibrium_modulus_Pa * k, tuple(E * k for E in p.moduli_Pa),
                            p.relaxation_times_s, p.viscosity_Pa_s * k, name=f"layer.{other}")
    if args.direction != "both":
        laws = {args.direction: laws[args.direction]}
    comments = [f"viscoroll layer fit {args.data}: {fit.prony.n_branches} branches, relative "
                f"misfit rms {fit.rms_rel_error:.3g}, max {fit.max_rel_error:.3g}"
                f" ({sum(c.x.size for c in curves)} points, {len(curves)} temperature(s))",
                f"measured: the {args.data_modulus} modulus -> [layer.{measured}]"]
    if len(laws) == 2:
        comments.append(f"[layer.{other}] derived: G = E/(2(1 + nu)), nu = {nu:g} constant in time")
    if fit.shift is not None:
        comments.append("measured shifts log10 a_T: " + ", ".join(
            f"{T:g} degC: {v:.4f}" for T, v in fit.log10_a_T.items()))
    text = layer_toml(laws.get("normal"), laws.get("shear"), fit.shift, args.temperature_C,
                      args.thickness_m, tuple(comments))
    out.write_text(text)
    if args.plot:
        _plot_dma(fit, args.plot)
    summary = dict(out=str(out), n_branches=fit.prony.n_branches,
                   equilibrium_modulus_Pa=fit.prony.equilibrium_modulus_Pa,
                   moduli_Pa=list(fit.prony.moduli_Pa),
                   relaxation_times_s=list(fit.prony.relaxation_times_s),
                   rms_rel_error=fit.rms_rel_error, max_rel_error=fit.max_rel_error,
                   directions=sorted(laws), reference_temperature_C=fit.reference_temperature_C,
                   log10_a_T={f"{T:g}": v for T, v in fit.log10_a_T.items()})
    if fit.shift is not None:
        summary.update(C1=fit.shift.C1, C2=fit.shift.C2)
    if args.json:
        print(json.dumps(summary))
    else:
        print("\n".join(f"# {c}" for c in comments))
        print(f"wrote {out}")
    return 0


def _plot_dma(fit, path) -> None:
    import numpy as np

    from transient.plot import _pyplot

    plt = _pyplot()
    multi = fit.shift is not None
    fig, axes = plt.subplots(1, 2 if multi else 1, figsize=(11 if multi else 6, 4.2),
                             squeeze=False)
    ax = axes[0, 0]
    x, st, lo = fit.master()
    xf = np.logspace(np.log10(x.min()), np.log10(x.max()), 400)
    freq = fit.curves[0].kind == "frequency"
    if freq:
        Es, El = fit.prony.complex_modulus(xf)
        ax.loglog(x, st, "o", ms=3, mfc="none", label="E' data")
        ax.loglog(x, lo, "s", ms=3, mfc="none", label="E'' data")
        ax.loglog(xf, Es, "-", label="E' Prony")
        ax.loglog(xf, El, "-", label="E'' Prony")
        ax.set_xlabel("reduced angular frequency w a_T [rad/s]" if multi
                      else "angular frequency w [rad/s]")
    else:
        ax.loglog(x, st, "o", ms=3, mfc="none", label="E(t) data")
        ax.loglog(xf, fit.prony.relaxation_modulus(xf), "-", label="E(t) Prony")
        ax.set_xlabel("reduced time t/a_T [s]" if multi else "time t [s]")
    ax.set_ylabel("modulus [Pa]")
    T_ref = fit.reference_temperature_C
    ax.set_title(f"{fit.prony.n_branches} branches" + (f", T_ref = {T_ref:g} degC" if multi else "")
                 + f"; misfit rms {fit.rms_rel_error:.2g}")
    ax.legend(fontsize=8)
    if multi:
        ax2 = axes[0, 1]
        T = np.array(list(fit.log10_a_T))
        ax2.plot(T, list(fit.log10_a_T.values()), "o", label="measured shifts")
        Tf = np.linspace(T.min(), T.max(), 200)
        ax2.plot(Tf, [math.log10(fit.shift.a_T(t)) for t in Tf], "-",
                 label=f"WLF C1 = {fit.shift.C1:.3g}, C2 = {fit.shift.C2:.3g} K")
        ax2.set_xlabel("temperature [degC]")
        ax2.set_ylabel("log10 a_T")
        ax2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)


# --- rolling friction -----------------------------------------------------------------

def _fit_rolling(args, out: Path) -> int:
    """The paper's Maxwell law (lambda_n, eta_n) when the base layer is one; a general
    law (a [layer.normal] Prony table) is scaled instead (shift_factor, modulus_scale:
    `steady.fit.prony_rolling_model`, through the general-law steady solver)."""
    from steady.fit import (fit_rolling_friction, layer_toml, maxwell_rolling_model,
                            prony_rolling_model, read_rolling_csv)
    from transient.scenario import load_scenario

    if args.scenario is None:
        raise ValueError("--scenario BASE.toml: required with --rolling-friction (the rig's "
                         "bodies, radius, layer thickness and start values)")
    data = read_rolling_csv(args.rolling_friction)
    scn = load_scenario(args.scenario)
    pr = scn.problem
    if pr.layer is None:
        raise ValueError(f"{args.scenario}: no [layer] to fit")
    w = args.load_N_per_m
    if w is None:
        w = float(scn.normal_load_N_per_m[-1]) or float(scn.peak_load)
    maxwell = pr.visco_layer().as_maxwell()
    if maxwell is not None:
        if math.isinf(maxwell.normal_viscosity_Pa_s):
            raise ValueError(f"{args.scenario}: layer.normal_viscosity_Pa_s = inf: a purely "
                             "elastic start has no rolling friction; give a finite start value")
        model = maxwell_rolling_model(pr, w, elastic=not args.rigid_bodies)
        start = dict(normal_modulus_Pa=maxwell.normal_modulus_Pa,
                     normal_viscosity_Pa_s=maxwell.normal_viscosity_Pa_s)
        law_name = "the paper's Maxwell law"
    else:
        model = prony_rolling_model(pr, w, elastic=not args.rigid_bodies)
        start = dict(shift_factor=1.0, modulus_scale=1.0)
        law_name = "the base's Prony law, scaled"
    fit = fit_rolling_friction(data, model, start, use_width=not args.no_width)
    used_w = data.contact_width_m is not None and not args.no_width
    lines = [f"viscoroll layer fit --rolling-friction {args.rolling_friction} --scenario "
             f"{args.scenario}: {law_name}, {'rigid' if args.rigid_bodies else 'elastic'}"
             f" bodies, w = {w:g} N/m, {data.speed_m_per_s.size} speeds"
             + (" with contact width" if used_w else "")]
    for k in fit.names:
        lo, hi = fit.ci95[k]
        lines.append(f"{k} = {fit.values[k]:.6g} (relative standard error "
                     f"{fit.rel_std_error[k]:.3g}; 95 % interval {lo:.4g} .. {hi:.4g})")
    lines.append(f"correlation (ln values) = {fit.correlation[0, 1]:.4f}, cond(J) = "
                 f"{fit.condition_number:.3g}, rms residual ln(model/measured) = "
                 f"{fit.rms_residual:.3g} ({fit.dof} dof)")
    lines.append("best determined: " + " * ".join(f"{k}^{e:.3g}" for k, e in fit.determined.items()))
    head = lines + [f"WARNING: {m}" for m in fit.warnings]
    lay = pr.visco_layer()
    if maxwell is not None:
        text = "\n".join(f"# {ln}" for ln in head) + "\n[layer]\n" + "\n".join([
            f"thickness_m = {lay.thickness_m!r}",
            f"normal_modulus_Pa = {fit.values['normal_modulus_Pa']!r}",
            f"normal_viscosity_Pa_s = {fit.values['normal_viscosity_Pa_s']!r}",
            f"shear_modulus_Pa = {maxwell.shear_modulus_Pa!r}      # from {args.scenario}, not fitted",
            f"shear_viscosity_Pa_s = {maxwell.shear_viscosity_Pa_s!r}  # from {args.scenario}, "
            "not fitted"]) + "\n"
    else:
        head.append("[layer.normal]: the base law at its temperature, times shift_factor in "
                    f"every relaxation time and modulus_scale in every modulus; [layer.shear] "
                    f"from {args.scenario} at its temperature, not fitted")
        text = layer_toml(model.law_at(fit.values), lay.shear, None, None, lay.thickness_m,
                          tuple(head))
    out.write_text(text)
    if args.plot:
        _plot_rolling(data, fit, args.plot, used_w)
    for m in fit.warnings:
        print(f"viscoroll layer fit: warning: {m}", file=sys.stderr)
    if args.json:
        print(json.dumps(dict(out=str(out), values=fit.values, rel_std_error=fit.rel_std_error,
                              ci95=fit.ci95, correlation=fit.correlation.tolist(),
                              condition_number=fit.condition_number, determined=fit.determined,
                              rms_residual=fit.rms_residual, dof=fit.dof,
                              warnings=list(fit.warnings), load_N_per_m=w)))
    else:
        print("\n".join(lines))
        print(f"wrote {out}")
    return 0


def _plot_rolling(data, fit, path, used_w) -> None:
    from transient.plot import _pyplot

    plt = _pyplot()
    fig, axes = plt.subplots(1, 2 if used_w else 1, figsize=(11 if used_w else 6, 4.2),
                             squeeze=False)
    V = data.speed_m_per_s
    ax = axes[0, 0]
    ax.loglog(V, data.mu_R, "o", mfc="none", label="measured")
    ax.loglog(V, fit.mu_R_model, "-", label="fit")
    ax.set_xlabel("speed V [m/s]")
    ax.set_ylabel("rolling friction mu_R = m/(w R)")
    ax.set_title("layer fit to the rolling-friction curve", fontsize=10)
    ax.legend(fontsize=8)
    if used_w:
        ax2 = axes[0, 1]
        ax2.semilogx(V, data.contact_width_m * 1e3, "o", mfc="none", label="measured")
        ax2.semilogx(V, fit.width_model_m * 1e3, "-", label="fit")
        ax2.set_xlabel("speed V [m/s]")
        ax2.set_ylabel("contact width a + b [mm]")
        ax2.set_title("and to the contact width", fontsize=10)
        ax2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)
