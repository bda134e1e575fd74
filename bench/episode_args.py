"""The arguments that pick one oracle episode, shared by the bench tools that replay one
(`trace_episode.py`, `record_depth.py`)."""

from __future__ import annotations

import argparse
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def episode_parser(doc: str) -> argparse.ArgumentParser:
    """A parser with --task, --seed, --episode (as `awda eval` numbers them), --profile
    and --runtime; the tool adds its own."""
    ap = argparse.ArgumentParser(description=doc.split("\n\n")[0])
    ap.add_argument("--task", required=True)
    ap.add_argument("--seed", type=int, default=0, help="as awda eval --seed")
    ap.add_argument(
        "--episode", type=int, default=0, help="episode index under that seed"
    )
    ap.add_argument(
        "--profile", default=str(REPO / "profiles" / "metaworld-sawyer.toml")
    )
    ap.add_argument("--runtime", default=None, help="awda-run binary (default: found)")
    return ap
