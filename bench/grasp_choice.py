"""Where did closed-loop plans look for their object? Prints, over an `awda eval` run's
episodes, how far three candidate grasp points lie from the episode's own expert grasp
(in the table plane): the waypoint before the first "object in gripper" one, that
waypoint itself, and the middle of the segment between them (what the runtime's
`grasp_point` takes). Also their correlation with the expert's grasp across episodes:
a plan that reads its image moves with the object (near 1), a mean plan does not (near 0).

    python bench/grasp_choice.py out/eval-pp-s31-start [more eval folders] [--mode copy-demo]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def candidates(plan: list[dict]) -> dict[str, np.ndarray] | None:
    """The three candidate points (x, y) of one plan; None without an "on" waypoint after
    the first."""
    on = [i for i, w in enumerate(plan) if w["attributes"] & 1]
    if not on or on[0] == 0:
        return None
    before = np.array(plan[on[0] - 1]["position"][:2])
    at = np.array(plan[on[0]]["position"][:2])
    return {"before": before, "at": at, "middle": 0.5 * (before + at)}


def summarise(folder: Path, mode: str) -> None:
    """Print one eval folder's table for the episodes of policy `mode`."""
    rows = [json.loads(line) for line in (folder / "episodes.jsonl").open()]
    rows = [r for r in rows if r.get("mode") == mode and r.get("expert")]
    found = [(candidates(r["plan"]), r) for r in rows]
    found = [(c, r) for c, r in found if c is not None]
    if not found:
        print(f"{folder}: no {mode} episode with a grasp")
        return
    truth = np.array([r["expert"]["interaction_point"][:2] for _, r in found])
    success = np.array([bool(r["success"]) for _, r in found])
    print(
        f"\n{folder} ({mode}): {len(found)} of {len(rows)} episodes grasp;"
        f" success {success.mean():.2f}"
    )
    print("| point | median cm | within 6 cm | success when within | corr x / y |")
    print("|---|---|---|---|---|")
    for name in ("before", "at", "middle"):
        p = np.array([c[name] for c, _ in found])
        d = 100 * np.linalg.norm(p - truth, axis=1)
        near = d < 6
        when = f"{success[near].mean():.2f}" if near.any() else "-"
        cx, cy = (np.corrcoef(p[:, i], truth[:, i])[0, 1] for i in (0, 1))
        print(
            f"| {name} | {np.median(d):.1f} | {near.mean():.2f} | {when} | {cx:.2f} / {cy:.2f} |"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("folders", nargs="+", type=Path)
    ap.add_argument("--mode", default="model", help="the policy: model, copy-demo, ...")
    args = ap.parse_args()
    for folder in args.folders:
        summarise(folder, args.mode)


if __name__ == "__main__":
    main()
