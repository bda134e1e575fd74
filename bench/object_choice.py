"""Does a pick-place model know which object the demo handled, and where it is now?
Prints, over a run's fixed pairs, in pixels at the model's input size:

- the grasp cue (`model.moved_cue`: the frame head's tool point at the onset of "object
  in gripper") against the demo's object in demo frame 0, with the frame head's own
  attribute and with the recorded one;
- the frame head's tool point at the demo frame where it is lowest (back-projected with
  the sample's camera, which the network itself never sees);
- with object maps: each kind's soft-argmax against its label in o1, how often the kind
  that moved most during the demo (`object_maps.moved_kind`) is the task's object, and
  that kind's map in o1 against the object's label ("object now");
- MovedHead's own "object now";
- the plan's grasp waypoint (where "object in gripper" first turns on, or the waypoint
  before it under the paper's timing) against the object now.

    python bench/object_choice.py --run runs/pp-s32-moved [--checkpoint F] [--split val]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

WITHIN_PX = 6.0


def _px(uv: torch.Tensor, label: torch.Tensor, size: int) -> torch.Tensor:
    """(u, v) distances in pixels of a size x size image (u and v span 2)."""
    return (uv.float() - label.float()).norm(dim=-1) * size / 2


@torch.no_grad()
def measure(net, batch: dict, size: int, before_on: bool) -> dict[str, torch.Tensor]:
    """Per-sample pixel errors (and 0/1 hits) of one batch."""
    from awda.model.demo_path import cell_centres, grasp_cue
    from awda.model.net import select_head
    from awda.model.object_maps import chosen_maps, moved_kind
    from awda.model.waypoints import SETS, back_project, project
    from awda.train.metrics import predicted_interaction

    out = net(batch["demo"].float() / 255, batch["obs"].float() / 255, everything=True)
    cam, demo_pts = batch["camera"], out["points"][:, :-1]
    cells = round(out["point_maps"].shape[-1] ** 0.5)
    grid = cell_centres(cells, cells)
    uv_of = lambda i: project(batch["scene_xyz"][:, i : i + 1].double(), cam)[:, 0, :2]
    then, now = uv_of(0), uv_of(1)
    rec = demo_pts.clone()
    rec[..., 3] = (
        batch["demo_attr"][..., 0] * 40 - 20
    )  # the recorded attribute as a logit
    low = back_project(demo_pts[..., :3].float(), cam)[..., 2].argmin(1)
    r = {
        "cue (own attribute) vs object then": _px(
            grasp_cue(demo_pts, grid, cells) @ grid, then, size
        ),
        "cue (recorded attribute) vs object then": _px(
            grasp_cue(rec, grid, cells) @ grid, then, size
        ),
        "lowest tool point vs object then": _px(
            demo_pts[torch.arange(len(low)), low, :2], then, size
        ),
        "MovedHead object now": _px(out["scene"][:, 1, :2], now, size),
    }
    a, b = SETS[-1]
    plan = select_head(out["plan"], batch["head"])[:, a:b]
    grasp = predicted_interaction(plan, before_on=before_on)
    r["plan's grasp waypoint vs object now"] = _px(grasp[:, :2], now, size)
    if "object_maps" in out:
        k = out["object_maps"].shape[1] // 2
        labels = project(batch["objects_xyz"][:, k:].double(), cam)[..., :2]
        where = torch.softmax(out["object_maps"].float(), -1)
        r["every kind in o1 vs its label"] = _px(
            where[:, k:] @ grid, labels, size
        ).flatten()
        last = net.objects(*_frame_maps(net, batch, -2)).float()
        kind = moved_kind(out["object_maps"][:, :k], last, grid)
        truth = (
            (batch["objects_xyz"][:, k:] - batch["scene_xyz"][:, 1:2])
            .norm(dim=-1)
            .argmin(-1)
        )
        r["kind moved in the demo is the task's (hit)"] = (
            kind.argmax(-1) == truth
        ).float()
        chosen = chosen_maps(out["object_maps"].view(len(kind), 2, k, -1), kind)
        r["moved kind's map in o1 vs object now"] = _px(chosen[:, 1] @ grid, now, size)
    return r


def _frame_maps(net, batch: dict, index: int) -> tuple[torch.Tensor, torch.Tensor]:
    """The trunk's (fine, coarse) maps of demo frame `index`."""
    x = batch["demo"][:, index].float().permute(0, 3, 1, 2) / 255
    return net.trunk.pyramid((x - net.mean) / net.std)


def main() -> None:
    from awda.model.net import WaypointNet
    from awda.train.averaging import run_weights
    from awda.train.checkpoint import list_checkpoints, load_checkpoint
    from awda.train.config import load_config
    from awda.train.samples import FixedPairs, open_stores

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--run", required=True, type=Path)
    ap.add_argument("--checkpoint", default=None, help="default: the newest")
    ap.add_argument("--split", default="val", choices=["val", "eval", "train"])
    ap.add_argument("--pairs", type=int, default=60)
    args = ap.parse_args()
    torch.set_num_threads(1)
    cfg = load_config(str(args.run / "config.yaml")).resolved()
    ckpt = args.checkpoint or list_checkpoints(args.run / "checkpoints")[-1]
    net = WaypointNet(cfg.model)
    net.load_state_dict(run_weights(load_checkpoint(ckpt), "auto"))
    net.eval()
    store, demos = open_stores(cfg)
    ds = FixedPairs(store, cfg, args.split, args.pairs, demo_store=demos)
    rows: dict[str, list[torch.Tensor]] = {}
    before_on = cfg.loss.attr_from == "end"  # where the runtime expects the grasp
    for batch in torch.utils.data.DataLoader(ds, batch_size=30):
        for name, v in measure(net, batch, cfg.model.image_size, before_on).items():
            rows.setdefault(name, []).append(v)
    print(
        f"{args.run} {Path(ckpt).name}, {len(ds)} {args.split} pairs, {cfg.model.image_size} px"
    )
    print(f"| measure | median px | within {WITHIN_PX:g} px |")
    print("|---|---|---|")
    for name, parts in rows.items():
        v = torch.cat(parts)
        if name.endswith("(hit)"):
            print(f"| {name} | – | {v.mean().item():.2f} |")
        else:
            print(
                f"| {name} | {v.median().item():.1f} | {(v < WITHIN_PX).float().mean().item():.2f} |"
            )


if __name__ == "__main__":
    main()
