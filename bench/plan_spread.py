"""Does a trained model condition on its inputs? Prints, over a run's fixed validation
pairs, how far its plans' grasp and final points spread across pairs compared with the
ground truth's, and their errors. A model that ignores the demo and the image predicts
one mean plan: a spread near 0 cm while the ground truth's is tens of cm.

    python bench/plan_spread.py --run runs/robosuite-cpu [--checkpoint FILE] [--split val]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch


def _spread(points: torch.Tensor) -> float:
    """Root-mean-square distance of [N, 3] points from their mean, in cm."""
    return 100.0 * (points - points.mean(0)).norm(dim=-1).pow(2).mean().sqrt().item()


@torch.no_grad()
def main() -> None:
    from awda.model.net import WaypointNet
    from awda.model.waypoints import SETS
    from awda.train.averaging import run_weights
    from awda.train.checkpoint import list_checkpoints, load_checkpoint
    from awda.train.config import load_config
    from awda.train.loss import to_robot_frame
    from awda.train.metrics import predicted_interaction
    from awda.train.samples import FixedPairs, open_stores

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--run", required=True)
    ap.add_argument("--checkpoint", default=None, help="default: the newest")
    ap.add_argument("--split", default="val", choices=["val", "eval", "train"])
    ap.add_argument("--pairs", type=int, default=60)
    args = ap.parse_args()
    run = Path(args.run)
    cfg = load_config(str(run / "config.yaml")).resolved()
    ckpt = (
        Path(args.checkpoint)
        if args.checkpoint
        else list_checkpoints(run / "checkpoints")[-1]
    )
    model = WaypointNet(cfg.model)
    model.load_state_dict(run_weights(load_checkpoint(ckpt)))
    model.eval()
    store, demos = open_stores(cfg)
    pairs = FixedPairs(store, cfg, args.split, args.pairs, demo_store=demos)
    batch = torch.utils.data.default_collate([pairs[i] for i in range(len(pairs))])
    out = model(batch["demo"].float() / 255.0, batch["obs"].float() / 255.0)[:, 0]
    a, b = SETS[-1]
    pts = to_robot_frame(out[:, a:b], batch["camera"])
    grasp = predicted_interaction(pts, before_on=True)
    final = pts[:, -1, :3]
    gt_final = batch["target"][:, -1, :3]
    print(
        f"{ckpt} on {len(pairs)} {args.split} pairs ({cfg.data.root}, demos {cfg.data.demo_root})"
    )
    rows = [
        ("grasp point", grasp, batch["interaction"]),
        ("final point", final, gt_final),
    ]
    print(
        "| point | spread predicted (cm) | spread ground truth (cm) | median error (cm) |"
    )
    print("|---|---|---|---|")
    for name, pred, gt in rows:
        err = 100.0 * (pred - gt).norm(dim=-1).median().item()
        print(f"| {name} | {_spread(pred):.1f} | {_spread(gt):.1f} | {err:.1f} |")


if __name__ == "__main__":
    main()
