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

    parser = argparse.ArgumentParser(
        prog="viscoroll",
        description="Rolling/sliding contact of an elastic cylinder on a base with a "
        "thin Maxwell coating: steady (moving-frame) and transient solutions.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    steady_cli.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ValueError as exc:
        msg = str(exc).replace("\n", "; ")
        print(f"viscoroll {args.command}: error: {msg}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
