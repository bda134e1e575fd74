"""Where a demo-path model's depth errors come from. Over a run's fixed pairs of the
validation split and of the eval pool, prints the camera-depth error (cm; its mean signed,
+ = too deep) and the image error (px at the model's input size) of each part the plan is
built from: the object's and the goal's points in demo frame 0 ("then") and in o1
("now"), the object's move (now - then, what the plan adds to the demo's path), and the
tool's point read in every demo frame (the path itself). It needs the `moved` head.

    python bench/depth_sources.py --run runs/s39-s0 [--pairs 240] [--weights auto]
"""

from __future__ import annotations

import argparse
from collections import defaultdict

import torch

Rows = defaultdict[str, list[torch.Tensor]]


def _errors(
    out: dict[str, torch.Tensor],
    batch: dict[str, torch.Tensor],
    half: float,
    rows: Rows,
) -> None:
    """Append this batch's per-part errors to `rows`; `half`: pixels per unit of the
    normalised image coordinates."""
    from awda.model.waypoints import project

    known = batch["scene_known"] > 0
    cam = batch["camera"].double()
    # object then, object now, goal then, goal now: [B, 4, 3] (u, v, w)
    truth = project(batch["scene_xyz"].double(), cam).float()
    scene = out["scene"].float()
    parts = {
        "object then": (scene[:, 0], truth[:, 0]),
        "object now": (scene[:, 1], truth[:, 1]),
        "goal now": (scene[:, 3], truth[:, 3]),
        "object move": (scene[:, 1] - scene[:, 0], truth[:, 1] - truth[:, 0]),
        "goal move": (scene[:, 3] - scene[:, 2], truth[:, 3] - truth[:, 2]),
    }
    for name, (got, want) in parts.items():
        rows[f"{name} w"].append(100 * (got[:, 2] - want[:, 2])[known])
        rows[f"{name} uv"].append(half * (got[:, :2] - want[:, :2]).norm(dim=-1)[known])
    tool = project(batch["demo_tcp"].double(), cam).float()  # [B, T, 3]
    got = out["points"][:, :-1].float()
    rows["demo tool w"].append(100 * (got[..., 2] - tool[..., 2]).flatten())
    # the same, shifted by o1's own tool-depth error (the robot knows where its tool is)
    now = project(batch["start"].double().unsqueeze(1), cam).float()[:, 0]  # [B, 3]
    shift = (out["points"][:, -1, 2].float() - now[:, 2]).unsqueeze(1)
    rows["o1 tool w"].append(100 * shift.flatten())
    rows["demo tool w, less o1's error"].append(
        100 * (got[..., 2] - shift - tool[..., 2]).flatten()
    )
    rows["demo tool uv"].append(
        half * (got[..., :2] - tool[..., :2]).norm(dim=-1).flatten()
    )


@torch.no_grad()
def main() -> None:
    from awda.export.run import load_run
    from awda.train.samples import FixedPairs, open_stores

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--run", required=True)
    ap.add_argument("--pairs", type=int, default=240)
    ap.add_argument("--weights", default="auto", help="auto, raw, ema or ema_slow")
    ap.add_argument("--task", default=None, help="only this task's pairs")
    args = ap.parse_args()
    cfg, _, net, weights = load_run(args.run, None, args.weights)
    if net.moved is None:
        raise SystemExit(f"{args.run}: no `moved` displacement head to take apart")
    net.eval()
    store, demo_store = open_stores(cfg)
    print(
        f"{args.run} ({weights} weights); median |error|, mean (signed), 90th percentile"
    )
    for split in ("val", "eval"):
        pairs = FixedPairs(store, cfg, split, args.pairs, demo_store=demo_store)
        if args.task:
            pairs.pairs = [p for p in pairs.pairs if p[1].task == args.task]
        if not len(pairs):
            continue
        rows: Rows = defaultdict(list)
        for batch in torch.utils.data.DataLoader(pairs, batch_size=30):
            out = net.forward_all(
                batch["demo"].float() / 255, batch["obs"].float() / 255
            )
            _errors(out, batch, cfg.model.image_size / 2, rows)
        print(f"{split} ({len(pairs)} pairs)")
        for name, parts in rows.items():
            v = torch.cat(parts)
            unit = "px" if name.endswith(" uv") else "cm"
            print(
                f"  {name:30s} {v.abs().median():6.2f} {unit}  mean {v.mean():+6.2f}"
                f"  p90 {v.abs().quantile(0.9):6.2f}  (n={len(v)})"
            )


if __name__ == "__main__":
    main()
