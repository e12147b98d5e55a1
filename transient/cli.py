"""The `viscoroll` command line: one parser, one subcommand per job.

Subcommands register themselves from the modules that own them (`steady.cli` for
`steady` and `figures`). Bad input (a `ValueError` raised at a validation
boundary) exits with status 2 and a one-line message, never a traceback.
"""

from __future__ import annotations

import argparse
import sys

__all__ = ["main", "build_parser"]


def build_parser() -> argparse.ArgumentParser:
    """The full `viscoroll` parser with every subcommand."""
    from steady import cli as steady_cli

    from transient import __version__

    parser = argparse.ArgumentParser(
        prog="viscoroll",
        description="Rolling/sliding contact of an elastic cylinder on a base with a "
        "thin Maxwell coating: steady (moving-frame) and transient solutions.",
    )
    parser.add_argument("--version", action="version", version=f"viscoroll {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    from transient.scenario import load_scenario
    steady_cli.register(sub, load_scenario=load_scenario)   # steady never imports transient
    from transient import plot as plot_cli
    from transient import study as study_cli

    plot_cli.register(sub)
    study_cli.register(sub)
    from transient import layer_cli  # `layer fit` (docs/fit.md)
    layer_cli.register(sub)
    from transient import sweep_cli
    sweep_cli.register(sub)

    r = sub.add_parser("run", help="run a transient scenario (TOML) and write its HDF5 history",
                       description="Run a transient scenario and write the time history to HDF5; "
                       "at the end, compare the last steady stretch with `steady`.")
    r.add_argument("scenario", help="scenario file (TOML; see docs/formats.md)")
    r.add_argument("--out", help="output HDF5 file (required unless --dry-run)")
    r.add_argument("--dry-run", action="store_true",
                   help="validate, print the discretisation and the warnings; run nothing")
    g = r.add_mutually_exclusive_group()
    g.add_argument("--overwrite", action="store_true", help="replace an existing output file")
    g.add_argument("--resume", action="store_true", help="continue an interrupted run from its last checkpoint")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=_cmd_run)

    c = sub.add_parser(
        "check", help="compare a run's steady end state with the steady solution",
        description="Compare the end of a run's last stretch of constant speed, load and "
        "tangential control with `steady` (the moving-frame solution): contact size D, "
        "shift L, layer penetration Delta_max, rolling friction mu_R, the pressure profile "
        "and the creepage or tangential force. Each figure has a tolerance and passes or "
        "fails (docs/formats.md); exit status 0 when all pass, 1 when one fails, 2 on bad "
        "input.")
    c.add_argument("run", help="HDF5 run file")
    c.add_argument("--json", action="store_true",
                   help="print one JSON object (the figures, <key>_tol, <key>_pass, passed)")
    c.set_defaults(func=_cmd_check)
    return parser


def _reference_groups(scn):
    """Groups at the run's reference state: the final speed (or the peak speed when
    it ends at rest) and the final load (or the peak load)."""
    m = scn.motion_at(scn.t_end)
    V = abs(float(m["velocity_m_per_s"])) or scn.peak_speed
    w = float(m["normal_load_N_per_m"]) or scn.peak_load
    if V == 0:
        V = 1.0  # a static run: K, K1 are then per (m/s); documented in docs/formats.md
    if not scn.problem.is_maxwell:  # a general layer law has no K, C, K1, C1 (issue 9)
        p, nan = scn.problem, float("nan")
        return dict(K=nan, C=nan, W=w / p.force_scale_N_per_m, K1=nan, C1=nan, beta=p.beta,
                    mu=p.friction_coefficient, V_ref_m_per_s=V, w_ref_N_per_m=w)
    g = scn.problem.groups(velocity_m_per_s=V, normal_load_N_per_m=w)
    return dict(K=g.K, C=g.C, W=g.W, K1=g.K1, C1=g.C1, beta=g.beta, mu=g.mu,
                V_ref_m_per_s=V, w_ref_N_per_m=w)


def _describe(scn, disc) -> str:
    """The discretisation of a run, one line (SI)."""
    return (f"{scn.source}: {disc.n_steps} steps of {disc.dt_s:.4g} s to t = {scn.t_end:.4g} s, "
            f"{disc.n_grid} cells of {disc.dx_m * 1e6:.4g} um (window {disc.n_win} cells), "
            f"estimated contact half-width {disc.a_est_m * 1e6:.4g} um "
            f"(up to {disc.a_max_m * 1e6:.4g} um with creep at rest), "
            f"chunks of {scn.output.chunk_steps} steps")


def _cmd_run(args) -> int:
    """`viscoroll run`: validate (exit 2 on bad input, warnings on stderr), then run,
    resume (--resume) or only describe (--dry-run); exit 3 when a step fails (every
    step before it stays in the file, marked incomplete), 130 on Ctrl-C."""
    from . import __version__
    from .check import check_result
    from .model import build_model
    from .output import RunWriter
    from .scenario import ScenarioError, load_scenario
    from .validity import check_scaled, check_size, validity_warnings

    if args.out is None and not args.dry_run:
        raise ValueError("--out: required (the output HDF5 file) unless --dry-run")
    if not args.dry_run:
        prepare_output_file(args.out)
    scn = load_scenario(args.scenario)
    scaled_warnings = check_scaled(scn)
    check_size(scn)
    try:
        model, disc = build_model(scn)
    except ScenarioError:
        raise
    except (MemoryError, ArithmeticError, ValueError, RuntimeError) as exc:
        # RuntimeError: steady.solve_normal (the grid's contact estimate) did not converge
        raise ValueError(f"numerics: the discretisation cannot be built ({type(exc).__name__}: "
                         f"{exc}); check the scenario's magnitudes (travel, time step, "
                         "numerics.cells_per_contact, window_contact_widths)") from None
    for w in (*scn.warnings, *scaled_warnings, *validity_warnings(scn, model, disc)):
        print(f"viscoroll run: warning: {w}", file=sys.stderr)
    if args.dry_run:
        print(_describe(scn, disc))
        return 0
    from .runner import SimulationError, simulate

    resume = None
    if args.resume:
        writer, state, step, t = RunWriter.resume(
            args.out, scenario_text=_stored_text_if_same(args.out, scn))
        resume = (state, step)
        print(f"resuming {args.out} at step {step} of {disc.n_steps} (t = {t:.6g} s)",
              file=sys.stderr)
    else:
        writer = RunWriter(args.out, scenario_text=scn.text, version=__version__,
                           groups=_reference_groups(scn), x_m=model.x_grid * scn.problem.radius_m,
                           attrs=dict(dx_m=disc.dx_m, dt_s=disc.dt_s, n_steps=disc.n_steps,
                                      n_window=disc.n_win, reference_length_m=disc.reference_length_m),
                           overwrite=args.overwrite)
    try:
        result = simulate(scn, writer=writer, progress=not args.quiet, resume=resume)
    except (SimulationError, ValueError) as exc:
        # ValueError here: the writer refused a row (NaN/inf); nothing of it was written
        writer.close(complete=False)
        print(f"viscoroll run: error: {exc}; the history before the failed step is kept in "
              f"{args.out} (marked incomplete)", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        hint = ("resume with --resume" if writer.has_checkpoint
                else "no checkpoint was written yet: start again with --overwrite")
        writer.close(complete=False)
        # on a line of its own: the progress bar's line has no newline yet
        print(f"{'' if args.quiet else chr(10)}viscoroll run: interrupted; {hint} "
              f"(data in {args.out})", file=sys.stderr)
        return 130
    writer.close(complete=True)
    print(f"wrote {args.out}: {result.disc.n_steps} steps of {result.disc.dt_s:.4g} s, "
          f"{result.disc.n_grid} cells of {result.disc.dx_m * 1e6:.4g} um "
          f"(window {result.disc.n_win}), {result.wall_s:.1f} s wall "
          f"({result.compile_s:.1f} s first chunk incl. compilation)")
    if resume is None:
        try:
            rep = check_result(scn, result)
        except ValueError as exc:
            print(f"no steady comparison: {exc}")
        else:
            print("steady state vs `steady` (end of the last constant stretch):")
            print(rep.table())
    return 0


def _cmd_check(args) -> int:
    import json

    from .check import check_run

    rep = check_run(args.run)
    if args.json:
        print(json.dumps(rep.to_json()))
    else:
        print(rep.table())
    return 0 if rep.passed else 1


def prepare_output_file(path) -> None:
    """Make the folder of an output file (created when missing, as `plot`, `figures` and
    `study` create their --out folders) and check that a file can be created there;
    raise ValueError naming the path and why (exit 2) before any work is done."""
    import os
    from pathlib import Path

    p = Path(path)
    if p.is_dir():
        raise ValueError(f"--out {path}: is a folder; --out names the run file to write "
                         f"(e.g. {p / 'run.h5'})")
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"--out {path}: cannot create the folder {p.parent}: "
                         f"{exc.strerror or exc}") from None
    if not os.access(p.parent, os.W_OK | os.X_OK):
        raise ValueError(f"--out {path}: cannot write into the folder {p.parent}: "
                         "permission denied")


def _stored_text_if_same(path, scn) -> str:
    """The scenario text stored in the run file `path` when it parses to the same TOML
    document as the given scenario's (comments and layout do not matter), so that
    `RunWriter.resume` accepts it; a different document is a ValueError; a file that
    cannot be read returns the scenario's own text (resume then reports the file)."""
    import tomllib

    import h5py

    try:
        with h5py.File(path, "r") as f:
            stored = str(f.attrs["scenario_toml"])
    except (OSError, KeyError):
        return scn.text
    try:
        same = tomllib.loads(stored) == tomllib.loads(scn.text)
    except tomllib.TOMLDecodeError:
        same = False
    if not same:
        raise ValueError(f"{path}: the file was written for a different scenario text (the "
                         "parsed TOML differs; comments and layout do not count); resume needs "
                         "the same scenario (or --overwrite)")
    return stored


def _os_error_line(exc: OSError) -> str:
    """One line for an OSError: the path and the reason (HDF5's flags text dropped)."""
    import re

    msg = str(exc)
    path, why = exc.filename, exc.strerror
    m = re.search(r"name = '([^']*)'", msg)
    if path is None and m:
        path = m.group(1)
    m = re.search(r"error message = '([^']*)'", msg)
    if m:
        why = m.group(1)
    if why is None:
        why = msg.split("(")[0].strip() or type(exc).__name__
    return f"{path}: {why}" if path else why


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except BrokenPipeError:  # output piped into head & co.
        sys.stderr.close()
        return 0
    except (ValueError, FileNotFoundError, IsADirectoryError) as exc:
        lines = getattr(exc, "problems", None) or str(exc).splitlines() or [type(exc).__name__]
        for line in lines:
            print(f"viscoroll {args.command}: error: {line}", file=sys.stderr)
        return 2
    except OSError as exc:  # an output path that cannot be written: one line, exit 2
        print(f"viscoroll {args.command}: error: {_os_error_line(exc)}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
