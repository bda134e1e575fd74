"""The `awda` command: one entry point, one sub-command module per stage of the data flow."""

from __future__ import annotations

import argparse
import importlib
import sys

# Each module defines `register(subparsers)`, adding its sub-command with `func` set.
SUBCOMMAND_MODULES = [
    "awda.link.cli",
    "awda.data.cli",
    "awda.viz.cli",
    "awda.train.cli",
    "awda.train.report",
    "awda.export.cli",
    "awda.eval.cli",
]


def build_parser() -> argparse.ArgumentParser:
    """Build the parser with every stage's sub-commands."""
    parser = argparse.ArgumentParser(prog="awda", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    for name in SUBCOMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the `awda` command line; returns the process exit status."""
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
