"""A parser with only the data and viz sub-commands (tests and scripts; no other stage needed)."""

from __future__ import annotations

import argparse


def data_parser() -> argparse.ArgumentParser:
    from awda.data import cli as data_cli
    from awda.viz import cli as viz_cli

    parser = argparse.ArgumentParser(prog="awda")
    sub = parser.add_subparsers(dest="command", required=True)
    data_cli.register(sub)
    viz_cli.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = data_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    import sys

    sys.exit(main())
