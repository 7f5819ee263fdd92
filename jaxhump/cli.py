"""The `jaxhump` command line: one subcommand per job.

Each subcommand lives in its own module, which provides `register(subparsers)`; the
module is imported only when it is registered, so `jaxhump --help` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from ._simulate import SolverError

# (module, attribute) of each subcommand's `register` function, in --help order.
_SUBCOMMANDS = [
    ("jaxhump._cli_simulate", "register"),
    ("jaxhump._cli_scan", "register"),
    ("jaxhump._cli_comfort", "register"),
    ("jaxhump._cli_sweep", "register"),
    ("optimize.cli", "register"),
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="jaxhump",
        description="Simulate, scan, rate and design consecutive speed-control humps. "
        "Speeds are in km/h, lengths in m, times in s.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module, attr in _SUBCOMMANDS:
        getattr(importlib.import_module(module), attr)(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ValueError, FileNotFoundError) as err:
        print(f"jaxhump {args.command}: error: {err}", file=sys.stderr)
        return 2
    except SolverError as err:
        # A failed integration is a message for the user (raise max_steps, ...), not a trace.
        print(f"jaxhump {args.command}: solver error: {err}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
