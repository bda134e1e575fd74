"""Outcome checks on an evaluation's results, for CI's end-to-end steps:

    python -m awda.eval.checks OUT --episodes 2 [--success] [--primitives Grasp,Release]
        [--workspace profiles/metaworld-sawyer.toml [--unclamped]]

`OUT/episodes.jsonl` must hold exactly `--episodes` rows, none ending in a fault; with
`--success` every episode succeeded; with `--primitives` every episode's executed
primitives include those in that order; with `--workspace` every episode's plan (as the
runtime executes it) has waypoints, all inside the profile's workspace, and with
`--unclamped` none of them had to be clamped into it (a quick CI model's predictions
are often outside it: the runtime clamps them, and that is what is checked without
`--unclamped`). Exit status 0 when every check holds, 1 (naming each failure) when one
does not.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from awda.eval.results import is_fault, unique_rows

TOLERANCE = 1e-4  # m: positions are rounded to 5 decimals in the results


def primitive_sequence(row: dict[str, Any]) -> list[str]:
    """The primitives an episode executed, in order, repeats and holds left out."""
    out: list[str] = []
    for prim, *_ in row.get("trace", []):
        if prim != "Hold" and (not out or out[-1] != prim):
            out.append(prim)
    return out


def contains_in_order(seq: list[str], wanted: list[str]) -> bool:
    """`wanted` is a subsequence of `seq`."""
    it = iter(seq)
    return all(any(p == w for p in it) for w in wanted)


def _where(row: dict[str, Any]) -> str:
    return f"{row['mode']} {row['task']} #{row['episode']}"


def check_rows(
    rows: list[dict[str, Any]],
    episodes: int,
    success: bool = False,
    primitives: list[str] | None = None,
    workspace: tuple[list[float], list[float]] | None = None,
    unclamped: bool = False,
) -> list[str]:
    """Every failed check as a sentence (empty: all hold)."""
    problems = []
    if len(rows) != episodes:
        problems.append(f"{len(rows)} episodes, expected {episodes}")
    for r in rows:
        where = _where(r)
        if is_fault(r.get("failure")):
            problems.append(f"{where}: fault {r['failure']}: {r.get('fault_detail')}")
            continue
        if success and not r["success"]:
            problems.append(f"{where}: failed ({r['failure']}) in {r['steps']} steps")
        if primitives and not contains_in_order(primitive_sequence(r), primitives):
            seq = " -> ".join(primitive_sequence(r))
            problems.append(f"{where}: primitives {seq or 'none'} lack {' -> '.join(primitives)}")
        if workspace is not None:
            plan = r.get("plan", [])
            problems += [f"{where}: {p}" for p in _plan_problems(plan, *workspace, unclamped)]
    return problems


def _plan_problems(
    plan: list[dict[str, Any]], low: list[float], high: list[float], unclamped: bool
) -> list[str]:
    if not plan:
        return ["no plan"]
    out = []
    for i, w in enumerate(plan):
        p = w["position"]
        inside = zip(p, low, high, strict=True)
        if not all(lo - TOLERANCE <= x <= hi + TOLERANCE for x, lo, hi in inside):
            out.append(f"waypoint {i} {p} outside the workspace {low}..{high}")
        if unclamped and w.get("clamped"):
            out.append(f"waypoint {i} {p} was clamped into the workspace")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m awda.eval.checks", description=__doc__)
    ap.add_argument("out", help="an `awda eval --out` folder")
    ap.add_argument("--episodes", type=int, required=True, help="rows expected")
    ap.add_argument("--success", action="store_true", help="every episode must succeed")
    ap.add_argument("--primitives", default=None, help="comma-separated, in order")
    ap.add_argument("--workspace", default=None, help="robot profile TOML: plans inside it")
    ap.add_argument("--unclamped", action="store_true", help="no waypoint clamped into it")
    args = ap.parse_args(argv)
    workspace = None
    if args.workspace:
        from awda.link.profile import read_profile

        ws = read_profile(args.workspace).workspace
        workspace = (list(ws.low), list(ws.high))
    rows = unique_rows(Path(args.out) / "episodes.jsonl")
    primitives = args.primitives.split(",") if args.primitives else None
    problems = check_rows(rows, args.episodes, args.success, primitives, workspace, args.unclamped)
    for p in problems:
        print(f"check failed: {args.out}: {p}", file=sys.stderr)
    if not problems:
        seqs = sorted({" -> ".join(primitive_sequence(r)) for r in rows})
        clamped = sum(bool(w.get("clamped")) for r in rows for w in r.get("plan", []))
        print(
            f"checks passed: {args.out}: {len(rows)} episodes, no faults; primitives {seqs}; "
            f"{clamped} waypoints clamped into the workspace"
        )
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
