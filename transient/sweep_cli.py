"""`viscoroll sweep SWEEP.toml --out SWEEP.nc [--workers N | --scheduler ADDRESS]
[--processes N] [--resume | --overwrite] [--quiet]`.

The command line of `transient.sweep.run_sweep` (docs/sweep.md). Bad input (a
`ValueError` naming the key) exits with status 2 through `transient.cli.main`.
"""

from __future__ import annotations

import sys

__all__ = ["register"]


def register(subparsers) -> None:
    """Add the `sweep` subcommand to a `viscoroll` parser."""
    p = subparsers.add_parser(
        "sweep", help="curves and maps: steady or transient solutions over axes of operating points",
        description="Sweep the product of the axes of a sweep file (TOML, docs/sweep.md) in "
        "steady (moving-frame) or transient mode, and write one netCDF-compatible HDF5 file "
        "(xarray.open_dataset(path, engine='h5netcdf')). A failing point is recorded and the "
        "sweep goes on; the file is valid after every finished task.")
    p.add_argument("sweep", metavar="SWEEP.toml", help="sweep file (docs/sweep.md)")
    p.add_argument("--out", required=True, metavar="SWEEP.nc", help="output file")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, metavar="N", help="start a local Dask cluster of N workers")
    g.add_argument("--scheduler", metavar="ADDRESS",
                   help="submit to a running Dask scheduler, e.g. tcp://HOST:8786")
    g.add_argument("--processes", type=int, metavar="N",
                   help="worker processes of the local pool, each on its own core or share of "
                   "the cores (default: steady, the cores; transient, 1: this process only)")
    h = p.add_mutually_exclusive_group()
    h.add_argument("--resume", action="store_true", help="keep the finished points of --out")
    h.add_argument("--overwrite", action="store_true", help="replace an existing --out")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.set_defaults(func=_cmd_sweep)


def _cmd_sweep(args) -> int:
    from .cli import prepare_output_file
    from .sweep import STATUS, load_sweep, run_sweep, warning_kinds

    spec = load_sweep(args.sweep)
    prepare_output_file(args.out, "sweep file", "sweep.nc")
    res = run_sweep(spec, args.out, workers=args.workers, scheduler=args.scheduler,
                    processes=args.processes, resume=args.resume, overwrite=args.overwrite,
                    progress=not args.quiet)
    n_ok = int((res.status == STATUS["ok"]).sum())
    n_fail = int((res.status == STATUS["failed"]).sum())
    print(f"{args.out}: {res.status.size} points, {n_ok} ok, {n_fail} failed")
    failed = res.status.ravel() == STATUS["failed"]
    for m in sorted({str(m) for m, f in zip(res.message.ravel(), failed) if f and m})[:5]:
        print(f"  failed: {m}", file=sys.stderr)
    # ok points outside the model's assumptions (`transient.sweep.point_warnings`): each kind
    # once, with its count
    kinds = {}
    for m, f in zip(res.message.ravel(), failed):
        for kind in (warning_kinds(str(m)) if not f else ()):
            kinds[kind] = kinds.get(kind, 0) + 1
    for kind, n in sorted(kinds.items(), key=lambda kv: -kv[1]):
        print(f"  warning: {n} ok point{'s' * (n != 1)}: {kind} (the variable message gives the "
              "numbers)", file=sys.stderr)
    return 0
