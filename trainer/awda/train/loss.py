"""Soft-DTW between each predicted set's interpolated polyline and the ground truth."""

from __future__ import annotations

import torch

from awda.model.demo_path import cell_centres, gaussian_blob
from awda.model.softdtw import soft_dtw
from awda.model.waypoints import LABEL_SCALE, SETS, back_project, interpolate_set, project
from awda.train.config import LossConfig


def to_robot_frame(pred: torch.Tensor, camera: torch.Tensor) -> torch.Tensor:
    """[B, K, 3 + k] (u, v, w, a...) -> (x, y, z, a...) with each sample's camera."""
    return torch.cat((back_project(pred[..., :3], camera), pred[..., 3:]), -1)


def waypoint_loss(
    pred: torch.Tensor,
    camera: torch.Tensor,
    start: torch.Tensor,
    target: torch.Tensor,
    cfg: LossConfig,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Mean soft-DTW over the 5 sets and the batch; also the per-set means [5].

    pred [B, 15, 3 + k] raw, camera [B, 4, 4], start [B, 3] (ground-truth tcp at t = 0),
    target [B, P, 3 + k] (tcp, 0/1 attributes).
    """
    pts = to_robot_frame(pred, camera)
    per_set = [set_loss(pts[:, a:b], start, target, cfg).mean() for a, b in SETS]
    sets = torch.stack(per_set)
    return sets.mean(), sets.detach()


def set_loss(
    pts: torch.Tensor, start: torch.Tensor, target: torch.Tensor, cfg: LossConfig
) -> torch.Tensor:
    """Soft-DTW [B] of one set's waypoints pts [B, n, 3 + k] (robot frame, raw attributes)
    against target [B, P, 3 + k] (tcp, 0/1 attributes)."""
    # Both sides' attribute dims are scaled so that weight 0.2 is METHOD.md's loss exactly
    # while the meaning of the raw output (labels 0.2 * attr, threshold 0.1) never changes.
    scale = cfg.attr_weight / LABEL_SCALE
    gt = torch.cat((target[..., :3], target[..., 3:] * (LABEL_SCALE * scale)), -1)
    line = interpolate_set(pts, start, cfg.points, cfg.attr_from)
    line = torch.cat((line[..., :3], line[..., 3:] * scale), -1)
    return soft_dtw(line, gt, cfg.gamma)


def point_loss(
    points: torch.Tensor,
    camera: torch.Tensor,
    demo_tcp: torch.Tensor,
    start: torch.Tensor,
    demo_attr: torch.Tensor,
    cfg: LossConfig,
) -> tuple[torch.Tensor, torch.Tensor]:
    """The demo-path readout's per-frame supervision; also each point's error [B, T + 1] (m).

    points [B, T + 1, 3 + k] raw (u, v, w, attribute logits), demo frames then o1; labels
    are the recorded tool centre points (demo_tcp [B, T, 3], start [B, 3] for o1) and the
    demo frames' attributes [B, T, k]. Demo and o1 share the camera (shared augmentation).
    """
    xyz = back_project(points[..., :3].float(), camera)
    labels = torch.cat((demo_tcp, start.unsqueeze(1)), 1)
    err = (xyz - labels).abs().sum(-1)  # L1 in metres: robust while the head is far off
    t = demo_tcp.shape[1]
    k = points.shape[-1] - 3
    # summed over the attributes: a second one leaves the first one's weight as it was
    grip = torch.nn.functional.binary_cross_entropy_with_logits(
        points[:, :t, 3:].float(),
        demo_attr[..., :k],
        pos_weight=torch.tensor(cfg.grip_pos_weight),
        reduction="none",
    )
    grip = grip.mean((0, 1)).sum()
    dist = (xyz - labels).norm(dim=-1).detach()
    return cfg.point_weight * err.mean() + cfg.grip_weight * grip, dist


def batch_point_loss(
    points: torch.Tensor, batch: dict[str, torch.Tensor], cfg: LossConfig
) -> tuple[torch.Tensor, torch.Tensor]:
    """`point_loss` with its labels taken from a training or validation batch."""
    return point_loss(
        points, batch["camera"], batch["demo_tcp"], batch["start"], batch["demo_attr"], cfg
    )


def delta_loss(delta: torch.Tensor, label: torch.Tensor, known: torch.Tensor) -> torch.Tensor:
    """Mean L1 of the (object, goal) displacement [B, 2, 3] over the samples that have a
    label (known [B] 0/1: pick-place data carries none)."""
    err = (delta.float() - label).abs().sum((-1, -2))
    return (err * known).sum() / known.sum().clamp(min=1)


def scene_loss(
    scene: torch.Tensor, camera: torch.Tensor, label: torch.Tensor, known: torch.Tensor
) -> torch.Tensor:
    """Mean L1 (metres) of MovedHead's four points [B, 4, 3] (u, v, w) against the
    recorded object and goal positions [B, 4, 3] over the labelled samples (known [B])."""
    err = (back_project(scene.float(), camera) - label).abs().sum((-1, -2))
    return (err * known).sum() / known.sum().clamp(min=1)


HEATMAP_SIGMA_CELLS = 1.0  # the target blob's width, in cells of the heatmap


def heatmap_loss(
    logits: torch.Tensor, xyz: torch.Tensor, camera: torch.Tensor, known: torch.Tensor
) -> torch.Tensor:
    """Mean KL divergence from a one-cell Gaussian around each label's projection to the
    heatmap's softmax: logits [B, K, h*w] of a square map, labels xyz [B, K, 3] (metres),
    camera [B, 4, 4], known [B] 0/1. The soft-argmax L1 alone gives a diffuse map little
    gradient; this is the dense, per-cell signal (DSNT's and Transporter's lesson)."""
    cells = round(logits.shape[-1] ** 0.5)
    grid = cell_centres(cells, cells).to(logits.device)
    uv = project(xyz.double(), camera)[..., :2].float()
    target = gaussian_blob(uv, grid, cells, HEATMAP_SIGMA_CELLS)  # [B, K, hw]
    log_p = torch.log_softmax(logits.float(), -1)
    kl = (target * (torch.log(target.clamp(min=1e-12)) - log_p)).sum(-1).mean(-1)  # [B]
    return (kl * known).sum() / known.sum().clamp(min=1)
