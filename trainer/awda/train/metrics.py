"""Offline validation: soft-DTW and "final interaction point within 10 cm" (DESIGN.md)."""

from __future__ import annotations

from pathlib import Path

import torch

from awda.model.demo_path import cell_centres
from awda.model.net import WaypointNet, select_head
from awda.model.waypoints import ATTRIBUTE_ON as THRESHOLD
from awda.model.waypoints import SETS, back_project, project
from awda.train.config import LossConfig
from awda.train.loss import batch_point_loss, to_robot_frame, waypoint_loss

WITHIN = 0.10  # metres


def tool_depth_error(points: torch.Tensor, batch: dict[str, torch.Tensor]) -> torch.Tensor:
    """Signed depth error (m, + = too deep) of the tool points read in the demo frames
    [B, T]: w against the recorded tool centre point projected through the sample's M.
    The crop augmentation biases it by +3.8 cm (docs/BENCHMARKS.md, "the crop that biased it")."""
    label = project(batch["demo_tcp"].float(), batch["camera"].float())[..., 2]
    return points[:, : label.shape[1], 2].float() - label


def predicted_interaction(points: torch.Tensor, before_on: bool = False) -> torch.Tensor:
    """5-set (x, y, z, a...) [B, 5, 3 + k] -> [B, 3]: the waypoint where attribute 0 first
    turns on (DESIGN.md), else the last waypoint.

    `before_on` takes the waypoint before the first "on" one instead: interpolated points
    carry their segment's *end* attribute, so a perfect plan puts the grasp there and the
    first "on" waypoint part-way up the lift (docs/BENCHMARKS.md, oracle plans).
    """
    b, k = points.shape[:2]
    if points.shape[-1] > 3:
        on = points[..., 3] > THRESHOLD
    else:
        on = torch.zeros(b, k, dtype=torch.bool, device=points.device)
    first = on.float().argmax(1)
    if before_on:
        first = (first - 1).clamp(min=0)
    idx = torch.where(on.any(1), first, torch.full_like(first, k - 1))
    return points[torch.arange(b, device=points.device), idx, :3]


def object_map_error(out: dict[str, torch.Tensor], batch: dict[str, torch.Tensor]) -> torch.Tensor:
    """Pixels from each object's label to its heatmap's soft-argmax in o1, over the
    labelled samples: [n * K]."""
    maps = out["object_maps"].float()
    k = maps.shape[1] // 2
    cells = round(maps.shape[-1] ** 0.5)
    grid = cell_centres(cells, cells).to(maps.device)
    uv = torch.softmax(maps[:, k:], -1) @ grid  # [B, K, 2], o1's half
    label = project(batch["objects_xyz"][:, k:].double(), batch["camera"])[..., :2]
    px = (uv - label.float()).norm(dim=-1) * batch["obs"].shape[1] / 2  # u, v span 2
    return px[batch["objects_known"] > 0].flatten()


@torch.no_grad()
def evaluate(
    model: WaypointNet,
    loader: torch.utils.data.DataLoader,
    loss_cfg: LossConfig,
    device: torch.device,
    picture: Path | None = None,
) -> dict[str, float]:
    """Mean soft-DTW, interaction-point hit rates and median error over `loader`; with
    `picture`, the first batch's predictions are drawn into that PNG."""
    was_training = model.training
    model.eval()
    losses, errors, errors_before, copied, point_err = [], [], [], [], []
    grips, held, moved, scene, gates, depth, objects = [], [], [], [], [], [], []
    for batch in loader:
        batch = {k: v.to(device) for k, v in batch.items()}
        out = model(batch["demo"].float() / 255.0, batch["obs"].float() / 255.0, everything=True)
        pred = select_head(out["plan"], batch["head"])
        if "points" in out:
            _, dist = batch_point_loss(out["points"], batch, loss_cfg)
            point_err.append(dist[:, :-1].flatten().cpu())  # the demo frames'
            depth.append(tool_depth_error(out["points"], batch).flatten().cpu())
            t = batch["demo_attr"].shape[1]
            grips.append((out["points"][:, :t, 3] > 0).flatten().cpu())
            held.append((batch["demo_attr"][..., 0] > 0.5).flatten().cpu())
            shift = select_head(out["delta"], batch["head"]) - batch["delta"]
            moved.append(shift.abs().sum((-1, -2))[batch["delta_known"] > 0].cpu())
        if "scene" in out:  # the object's point in o1: the one the plan moves with
            at = back_project(out["scene"][:, 1:2].float(), batch["camera"])[:, 0]
            err = (at - batch["scene_xyz"][:, 1]).norm(dim=-1)
            scene.append(err[batch["scene_known"] > 0].cpu())
        if "gate" in out:
            gates.append(out["gate"].float().cpu())
        if "object_maps" in out:
            objects.append(object_map_error(out, batch).cpu())
        copied.append((batch["demo_interaction"] - batch["interaction"]).norm(dim=-1).cpu())
        loss, _ = waypoint_loss(pred, batch["camera"], batch["start"], batch["target"], loss_cfg)
        losses.append(loss.item() * len(pred))
        a, b = SETS[-1]
        pts = to_robot_frame(pred[:, a:b], batch["camera"])
        errors.append((predicted_interaction(pts) - batch["interaction"]).norm(dim=-1).cpu())
        near = predicted_interaction(pts, before_on=True) - batch["interaction"]
        errors_before.append(near.norm(dim=-1).cpu())
        if picture is not None:
            from awda.train.pictures import save_grid

            save_grid(picture, {k: v.cpu() for k, v in batch.items()}, pred.cpu())
            picture = None
    model.train(was_training)
    if not errors:
        return {}
    err, err_before, copy = torch.cat(errors), torch.cat(errors_before), torch.cat(copied)
    extra = {}
    if point_err:
        pe = torch.cat(point_err)
        g, h, d = torch.cat(grips), torch.cat(held), torch.cat(moved)
        extra = {
            "demo_point_median_m": pe.median().item(),
            "demo_point_within_3cm": (pe < 0.03).float().mean().item(),
            "demo_point_depth_bias_m": torch.cat(depth).mean().item(),
            # "object in gripper" per demo frame: hits among held frames, false alarms
            "demo_grip_recall": g[h].float().mean().item() if h.any() else float("nan"),
            "demo_grip_false": g[~h].float().mean().item() if (~h).any() else float("nan"),
            "delta_l1": d.mean().item() if len(d) else float("nan"),
        }
        if scene:
            at = torch.cat(scene)
            extra["object_now_median_m"] = at.median().item() if len(at) else float("nan")
        if objects:  # every object kind found in o1, pixels at the model's input size
            px = torch.cat(objects)
            extra["objects_px_median"] = px.median().item() if len(px) else float("nan")
        if gates:  # how far the plan trusts the (object, goal) moves, on average
            gate = torch.cat(gates).mean(0)
            extra["object_gate"], extra["goal_gate"] = gate[0].item(), gate[1].item()
    return {
        "soft_dtw": sum(losses) / len(err),
        "within_10cm": (err < WITHIN).float().mean().item(),
        "median_error_m": err.median().item(),
        "within_10cm_before_on": (err_before < WITHIN).float().mean().item(),
        "samples": float(len(err)),
        # the trivial policy: the demo's own interaction point, copied into this scene
        "copy_demo_within_10cm": (copy < WITHIN).float().mean().item(),
        "copy_demo_median_error_m": copy.median().item(),
        **extra,
    }
