"""Offline validation: soft-DTW and "final interaction point within 10 cm" (DESIGN.md)."""

from __future__ import annotations

import torch

from awda.model.net import WaypointNet, select_head
from awda.model.waypoints import SETS
from awda.train.loss import to_robot_frame, waypoint_loss

THRESHOLD = 0.1  # the attribute is on above this raw value
WITHIN = 0.10  # metres


def predicted_interaction(points: torch.Tensor) -> torch.Tensor:
    """5-set (x, y, z, a...) [B, 5, 3 + k] -> the waypoint where attribute 0 first turns
    on, else the last waypoint: [B, 3]."""
    on = points[..., 3] > THRESHOLD if points.shape[-1] > 3 else torch.zeros_like(points[..., 0])
    first = torch.where(
        on.any(1), on.float().argmax(1), torch.full_like(on[:, 0], 4, dtype=torch.long)
    )
    return points[torch.arange(points.shape[0]), first, :3]


@torch.no_grad()
def evaluate(
    model: WaypointNet,
    loader: torch.utils.data.DataLoader,
    loss_cfg,  # noqa: ANN001
    device: torch.device,
) -> dict[str, float]:
    """Mean soft-DTW loss, interaction-point hit rate and median error over `loader`."""
    was_training = model.training
    model.eval()
    losses, errors = [], []
    for batch in loader:
        batch = {k: v.to(device) for k, v in batch.items()}
        out = model(batch["demo"].float() / 255.0, batch["obs"].float() / 255.0)
        pred = select_head(out, batch["head"])
        loss, _ = waypoint_loss(pred, batch["camera"], batch["start"], batch["target"], loss_cfg)
        losses.append(loss.item() * len(pred))
        a, b = SETS[-1]
        got = predicted_interaction(to_robot_frame(pred[:, a:b], batch["camera"]))
        errors.append((got - batch["interaction"]).norm(dim=-1).cpu())
    model.train(was_training)
    if not errors:
        return {}
    err = torch.cat(errors)
    return {
        "soft_dtw": sum(losses) / len(err),
        "within_10cm": (err < WITHIN).float().mean().item(),
        "median_error_m": err.median().item(),
        "samples": float(len(err)),
    }
