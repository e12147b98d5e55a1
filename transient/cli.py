"""The `viscoroll` command line: one parser, one subcommand per job.

Subcommands register themselves from the modules that own them (`steady.cli` for
`steady` and `figures`, `transient.plot`, `transient.study`, ...; `run` and `check`
here). A command imports only what it needs: `main` builds the parser with just the
subcommand named on the command line (`viscoroll --help` and a mistyped command get
all of them), registering imports light modules only, and each handler imports its
numerics when it runs (`viscoroll steady` with the paper's Maxwell layer: numpy only,
no scipy, h5py or JAX; `viscoroll run`: no matplotlib). Bad input (a `ValueError`
raised at a validation boundary) exits with status 2 and a one-line message, never a
traceback.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

# the command's start (this module loads first, a few ms after the interpreter): the
# run's closing line reports the whole command's time, start-up and check included
_T_START = time.perf_counter()

__all__ = ["main", "build_parser", "COMMANDS"]

#: subcommand -> the module whose ``register(subparsers)`` adds it (None: this module),
#: in the order of ``viscoroll --help``.
COMMANDS = {
    "steady": "steady.cli", "figures": "steady.cli", "plot": "transient.plot",
    "study": "transient.study", "layer": "transient.layer_cli", "sweep": "transient.sweep_cli",
    "run": None, "check": None,
}


class _Version(argparse.Action):
    """``--version``: the package's version, looked up only when asked for
    (importlib.metadata costs ~50 ms at every start otherwise)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS,
                 help="show the version and exit"):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        from transient import __version__

        print(f"viscoroll {__version__}")
        parser.exit()


def _load_scenario(path):
    """`transient.scenario.load_scenario`, imported when a scenario is read."""
    from transient.scenario import load_scenario

    return load_scenario(path)


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The `viscoroll` parser: every subcommand, or only `command` (a key of COMMANDS;
    what `main` parses a command line naming it with, so that a command imports the
    modules of no other)."""
    from importlib import import_module

    parser = argparse.ArgumentParser(
        prog="viscoroll",
        description="Rolling/sliding contact of an elastic cylinder on a base with a "
        "thin visco-elastic coating (Maxwell or Prony): steady (moving-frame) and transient solutions.",
    )
    parser.add_argument("--version", action=_Version)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    names = list(COMMANDS) if command is None else [command]
    done = set()
    for name in names:
        module = COMMANDS[name]
        if module is None or module in done:
            continue
        done.add(module)
        if module == "steady.cli":   # steady never imports transient: its loader is given
            import_module(module).register(sub, load_scenario=_load_scenario,
                                           commands=[n for n in names if COMMANDS[n] == module])
        else:
            import_module(module).register(sub)
    if "run" in names:
        _register_run(sub)
    if "check" in names:
        _register_check(sub)
    return parser


def _register_run(sub) -> None:
    r = sub.add_parser("run", help="run a transient scenario (TOML) and write its HDF5 history",
                       description="Run a transient scenario and write the time history to HDF5; "
                       "at the end, compare the last steady stretch with `steady`.")
    r.add_argument("scenario", help="scenario file (TOML; see docs/formats.md)")
    r.add_argument("--out", help="output HDF5 file (required unless --dry-run)")
    r.add_argument("--dry-run", action="store_true",
                   help="validate, print the discretisation, the estimated steps, wall time, "
                   "file size and peak memory, and the warnings; run nothing")
    g = r.add_mutually_exclusive_group()
    g.add_argument("--overwrite", action="store_true", help="replace an existing output file")
    g.add_argument("--resume", action="store_true", help="continue an interrupted run from its last checkpoint")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument("--force", action="store_true",
                   help="run even when the estimated file size or memory exceeds what this "
                   "machine has free (see --dry-run)")
    r.set_defaults(func=_cmd_run)


def _register_check(sub) -> None:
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


def _describe(scn, disc) -> str:
    """The discretisation of a run, one line (SI)."""
    return (f"{scn.source}: {disc.n_steps} steps of {disc.dt_s:.4g} s to t = {scn.t_end:.4g} s, "
            f"{disc.n_grid} cells of {disc.dx_m * 1e6:.4g} um (window {disc.n_win} cells), "
            f"estimated contact half-width {disc.a_est_m * 1e6:.4g} um "
            f"(up to {disc.a_max_m * 1e6:.4g} um with creep at rest), "
            f"chunks of {scn.output.chunk_steps} steps")


def _cmd_run(args) -> int:
    """`viscoroll run`: validate (exit 2 on bad input, warnings on stderr), estimate
    (steps, wall time, file size, peak memory; exit 2 when it would not fit the
    machine, unless --force), then run, resume (--resume) or only describe
    (--dry-run) via `transient.runner.run_to_file`; exit 3 when a step fails (every
    step before it stays in the file, marked incomplete), 130 on Ctrl-C."""
    import os

    if (not args.dry_run and args.out is not None and not args.overwrite and not args.resume
            and os.path.exists(args.out)):
        # at once, before JAX's import (3 s of waiting for this refusal before); the
        # writer checks again under its lock
        raise ValueError(f"{args.out}: run file exists; pass --overwrite to replace it or "
                         "--resume to continue it")
    from . import configure_jax

    configure_jax()  # before JAX and equinox are imported: x64, EQX_ON_ERROR, cache
    from .model import build_model
    from .scenario import ScenarioError, load_scenario
    from .validity import check_scaled, check_size, validity_warnings

    if args.out is None and not args.dry_run:
        raise ValueError("--out: required (the output HDF5 file) unless --dry-run")
    if not args.dry_run:
        if os.path.exists(args.out) and os.path.samefile(args.out, args.scenario):
            raise ValueError(f"--out {args.out}: is the scenario file itself; name another "
                             "file for the run (e.g. run.h5)")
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
    from .runner import RunInterrupted, SimulationError, estimate_run, fit_problems, run_to_file

    est = estimate_run(scn, disc, model)
    folder = os.path.dirname(os.path.abspath(args.out or "."))
    problems = fit_problems(est, folder) if os.path.isdir(folder) else []
    if args.dry_run:
        print(_describe(scn, disc))
        print(est.describe())
        if problems and not args.force:  # the run would be refused: say so, as it would
            for p in problems:
                print(f"viscoroll run: error: {p}", file=sys.stderr)
            print("viscoroll run: error: the run would be refused (exit 2, as here); "
                  "--force runs it anyway", file=sys.stderr)
            return 2
        for p in problems:
            print(f"viscoroll run: warning: {p}", file=sys.stderr)
        return 0
    if problems and not args.force:
        exc = ValueError("; ".join(problems))
        exc.problems = problems
        raise exc
    from . import compiled

    before = dict(compiled.STATS)
    try:
        res = run_to_file(scn, args.out, resume=args.resume, overwrite=args.overwrite,
                          progress=not args.quiet, built=(model, disc),
                          on_resume=lambda step, t: print(
                              f"resuming {args.out} at step {step} of {disc.n_steps} "
                              f"(t = {t:.6g} s)", file=sys.stderr))
    except SimulationError as exc:
        print(f"viscoroll run: error: {exc}; the history before the failed step is kept in "
              f"{args.out} (marked incomplete)", file=sys.stderr)
        return 3
    except RunInterrupted as exc:
        hint = ("resume with --resume" if exc.has_checkpoint
                else "no checkpoint was written yet: start again with --overwrite")
        # on a line of its own: the progress bar's line has no newline yet
        print(f"{'' if args.quiet else chr(10)}viscoroll run: interrupted; {hint} "
              f"(data in {args.out})", file=sys.stderr)
        return 130
    print(f"wrote {args.out}: {res.disc.n_steps} steps of {res.disc.dt_s:.4g} s, "
          f"{res.disc.n_grid} cells of {res.disc.dx_m * 1e6:.4g} um "
          f"(window {res.disc.n_win}), {res.wall_s:.1f} s wall "
          f"({res.compile_s:.1f} s first chunk, {_program_origin(before, compiled.STATS)}); "
          f"{time.perf_counter() - _T_START:.1f} s in all (start-up and the check included)")
    check, note = res.check, res.check_note
    if check is None and res.resumed_at_step is not None:
        # a resumed run holds only its own part of the history in memory: the check
        # reads the whole file, as `viscoroll check` does (a new user missed the table)
        from .check import check_run

        try:
            check = check_run(args.out)
        except ValueError as exc:
            note = str(exc)
    if check is not None:
        print("steady state vs `steady` (end of the last constant stretch):")
        print(check.table())
    elif note:
        print(f"no steady comparison: {note}")
    return 0


def _program_origin(before: dict, after: dict) -> str:
    """Where the run's chunk program came from (`transient.compiled.STATS` before and
    after the run): compiled here, or loaded from the cache."""
    d = {k: after[k] - before.get(k, 0) for k in after}
    if d.get("compiled") or d.get("fallback") or not (d.get("hit") or d.get("memory")):
        return "its program compiled now"
    return "its program from the cache"


def _cmd_check(args) -> int:
    import json

    from .check import check_run

    rep = check_run(args.run)
    if args.json:
        print(json.dumps(rep.to_json()))
    else:
        print(rep.table())
    return 0 if rep.passed else 1


def prepare_output_file(path, what: str = "run file", example: str = "run.h5") -> None:
    """Make the folder of an output file (created when missing, as `plot`, `figures` and
    `study` create their --out folders) and check that a file can be created there;
    raise ValueError naming the path and why (exit 2) before any work is done. what,
    example: the kind of file, for the messages."""
    import os
    from pathlib import Path

    p = Path(path)
    if p.is_dir():
        raise ValueError(f"--out {path}: is a folder; --out names the {what} to write "
                         f"(e.g. {p / example})")
    for up in p.parents:  # a file where a folder of the path should be
        if up.exists() and not up.is_dir():
            raise ValueError(f"--out {path}: cannot create the folder {p.parent}: Not a "
                             f"directory ({up} is a file)")
        if up.exists():
            break
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"--out {path}: cannot create the folder {p.parent}: "
                         f"{exc.strerror or exc}") from None
    if not os.access(p.parent, os.W_OK | os.X_OK):
        raise ValueError(f"--out {path}: cannot write into the folder {p.parent}: "
                         "permission denied")
    # and a file made there for real: as root os.access says yes everywhere, also where no
    # file can be made (/proc, a read-only mount), and the run then failed later with a
    # misleading "0 B free" or HDF5's raw message (a new user's finding)
    try:
        _probe_file(p.parent)
    except OSError as exc:
        raise ValueError(f"--out {path}: cannot create a file in the folder {p.parent}: "
                         f"{exc.strerror or exc}") from None


def _probe_file(folder) -> None:
    """Create and remove a file in `folder`; OSError where none can be made."""
    import tempfile

    fd, probe = tempfile.mkstemp(prefix=".viscoroll-probe-", dir=folder)
    os.close(fd)
    os.remove(probe)


def check_output_folder(path) -> None:
    """Check, before any work and without creating anything, that the output folder
    ``path`` (`plot`, `figures`, `study` --out) can be made and written: no file where a
    folder of the path should be, and a file can be created in its nearest existing
    folder (a real probe: as root os.access says yes everywhere, also in /proc). Raises
    ValueError naming --out and why (exit 2): these commands said "[Errno 2] No such file
    or directory" or "Not a directory" without the option (a new user's finding)."""
    from pathlib import Path

    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ValueError(f"--out {path}: exists and is not a folder")
    up = p
    while not up.exists():
        up = up.parent
    if not up.is_dir():
        raise ValueError(f"--out {path}: cannot create the folder: Not a directory ({up} is a file)")
    try:
        _probe_file(up)
    except OSError as exc:
        raise ValueError(f"--out {path}: cannot create files in {up}: {exc.strerror or exc}") from None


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


def _sweep_interrupted_hint(args) -> str:
    """What a Ctrl-C'd sweep keeps: the count of finished points in its file (the file is
    valid after every finished task), and how to go on."""
    out = getattr(args, "out", None)
    if not out or not os.path.exists(out):
        return ""
    try:
        from .sweep import read_sweep

        res = read_sweep(out)
        done, total = int(res.finished.sum()), int(res.status.size)
    except Exception:  # not a sweep file of ours (another process's, a broken one)
        return ""
    if done == 0:
        return f"; no point had finished ({out} holds 0 of {total}): run it again with --resume"
    return f"; {done} of {total} points are finished in {out}: continue with --resume"


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    command = argv[0] if argv and argv[0] in COMMANDS else None
    if command not in (None, "plot") and "numpy" not in sys.modules:
        # (run, check, study, sweep: their steady references; XLA does not use OpenBLAS)
        # dense solves of <= ~900 unknowns, a fraction of a ms each on one BLAS thread,
        # while OpenBLAS's spinning threads on a busy machine made each 0.2-0.6 s
        # instead of 44 ms (2 shared cores, load average 12), and beside JAX's threads
        # in one process 8 ms instead of 0.4 (301 unknowns, measured); set before numpy
        # loads (numpy's and scipy's OpenBLAS both read it, MKL and BLIS builds theirs;
        # a sweep's worker processes inherit them), and only when the user has not chosen
        for var in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS"):
            os.environ.setdefault(var, "1")   # (steady.blas then has nothing to limit)
    parser = build_parser(command)
    args = parser.parse_args(argv)
    try:
        out = getattr(args, "out", None)
        if out and args.command in ("plot", "figures", "study"):   # --out DIR
            check_output_folder(out)
        elif out and args.command == "layer":                      # --out FILE.toml
            prepare_output_file(out, "layer file", "layer.toml")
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
    except RuntimeError as exc:
        from steady.params import SolveError

        from .sweep import WorkersDied

        if isinstance(exc, WorkersDied):  # a sweep's pool lost a worker: one line, exit 1
            print(f"\nviscoroll {args.command}: error: {exc}", file=sys.stderr)
            return 1
        if not isinstance(exc, SolveError):
            raise
        # a steady solver beyond its range (valid inputs, absurd groups): one line, exit 2
        print(f"viscoroll {args.command}: error: {exc}: no steady solution for these groups; "
              "from a scenario they come from the layer's moduli and viscosities (K = h pi E*/"
              "(2 V eta_n), C = h pi E*/(2 R lambda_n): docs/model.md section 3): check their "
              "values and SI units", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:  # Ctrl-C outside a run's steps (building, the closing check)
        sweep = sys.modules.get("transient.sweep")   # (loaded where a pool can raise it)
        try:
            hint = _sweep_interrupted_hint(args) if args.command == "sweep" else ""
        except KeyboardInterrupt:  # a second Ctrl-C: no hint
            hint = ""
        # SIGTERM during a sweep's pool (`transient.sweep.Terminated`): 128 + 15
        term = sweep is not None and isinstance(exc, sweep.Terminated)
        what, status = ("terminated", 143) if term else ("interrupted", 130)
        print(f"\nviscoroll {args.command}: {what}{hint}", file=sys.stderr)
        return status


#: commands after which the process ends without the interpreter's teardown: nothing
#: of theirs is left to close when `main` returns (the run file is closed and its lock
#: released, the compilation caches written, no child process), and the teardown cost a
#: short `viscoroll steady` 0.06 s of CPU and a warm `viscoroll run` 0.2-0.3 s of CPU,
#: 3-9 s of wall time on a loaded machine (measured, load average 7-14)
_NO_TEARDOWN = frozenset({"steady", "run", "check"})


def console() -> None:
    """The `viscoroll` console script: `main`, then exit with its status. After Ctrl-C
    (status 130, or 143 for a sweep's pool stopped by SIGTERM; a run file is closed by
    then) a process that loaded JAX ends without
    the interpreter's teardown, which can crash while XLA's compiler threads still run
    (seen when interrupting a run during its first chunk's compilation); so does it
    after the commands of _NO_TEARDOWN (stdout and stderr flushed first)."""
    status = main()
    # (a process that never loaded JAX, as a sweep whose pool ran the tasks, tears down as
    # usual after Ctrl-C: multiprocessing's finalizers then release the pool's semaphores,
    # which its resource tracker otherwise reported as "leaked")
    jax = "jax" in sys.modules or "jaxlib" in sys.modules
    if (status in (130, 143) and jax) or (len(sys.argv) > 1 and sys.argv[1] in _NO_TEARDOWN):
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):  # a closed pipe: nothing more can be written
                pass
        os._exit(status)
    sys.exit(status)


if __name__ == "__main__":  # pragma: no cover
    console()
