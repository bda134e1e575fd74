"""The `awda` command: one entry point, one sub-command module per stage of the data flow."""

from __future__ import annotations

import argparse
import importlib
import os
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


# A user's mistake (a missing file, data set or model, a bad name or value) ends in its
# message and status 2; the messages say what is missing and how to make it.
# AWDA_DEBUG=1 shows the traceback instead.
USER_ERRORS = (
    FileNotFoundError,
    NotADirectoryError,
    IsADirectoryError,
    PermissionError,
    ValueError,
)


def main(argv: list[str] | None = None) -> int:
    """Run the `awda` command line; returns the process exit status."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except USER_ERRORS as e:
        if os.environ.get("AWDA_DEBUG"):
            raise
        print(f"awda {args.command}: {_text(e)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"awda {args.command}: interrupted", file=sys.stderr)
        return 130


def _text(e: BaseException) -> str:
    """The message of `e`; an OSError without one of ours names its file."""
    if isinstance(e, OSError) and e.filename is not None and e.strerror:
        return f"{e.filename}: {e.strerror}"
    return str(e) or type(e).__name__


if __name__ == "__main__":
    sys.exit(main())
