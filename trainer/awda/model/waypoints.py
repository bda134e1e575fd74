"""Waypoint geometry: the 1..5 sets, camera projection and the interpolated polyline."""

from __future__ import annotations

import torch

# Slices of the 15 predicted waypoints: independent sets of 1, 2, 3, 4 and 5 waypoints.
SETS: list[tuple[int, int]] = [(0, 1), (1, 3), (3, 6), (6, 10), (10, 15)]
EXPORTED_SET = 5
# Attribute outputs (and labels) are 0.2 x the probability, so a raw output is "on" above
# 0.1: the threshold the manifest gives the runtime, and every reader of plans here.
LABEL_SCALE = 0.2
ATTRIBUTE_ON = LABEL_SCALE / 2


def back_project(uvw: torch.Tensor, camera: torch.Tensor) -> torch.Tensor:
    """(u, v, w) [B, K, 3] in normalised image space -> robot-frame xyz [B, K, 3].

    M maps [x, y, z, 1] to [u w, v w, w, 1], so xyz = M^-1 [u w, v w, w, 1]: linear in the
    outputs, no division, well-behaved gradients even for a bad early w.
    """
    u, v, w = uvw.unbind(-1)
    hom = torch.stack((u * w, v * w, w, torch.ones_like(w)), -1)
    inv = torch.linalg.inv(camera.to(torch.float64)).to(uvw.dtype)
    return torch.einsum("bij,bkj->bki", inv, hom)[..., :3]


def project(xyz: torch.Tensor, camera: torch.Tensor) -> torch.Tensor:
    """Robot-frame xyz [B, K, 3] -> (u, v, w) [B, K, 3]."""
    hom = torch.cat((xyz, torch.ones_like(xyz[..., :1])), -1)
    p = torch.einsum("bij,bkj->bki", camera.to(xyz.dtype), hom)
    w = p[..., 2:3]
    return torch.cat((p[..., :2] / w, w), -1)


ATTR_FROM = ("end", "start")


def interpolate_set(
    points: torch.Tensor, start: torch.Tensor, total: int = 60, attr_from: str = "end"
) -> torch.Tensor:
    """One set's waypoints [B, k, 3 + a] from start [B, 3] -> polyline [B, (total // k) k, 3 + a]
    (one point more with `attr_from` "start").

    Each segment (previous waypoint -> this one, the first from the start) gets total // k
    points ending at the waypoint. With `attr_from` "end" (the paper's) every point carries
    its segment's end attribute. With "start" it carries the attribute of the waypoint the
    segment leaves (the first segment 0: the robot starts holding nothing, its hand open),
    and the last waypoint with its own attribute closes the line: a grasp waypoint must
    then be "on" for the lift after it to match, where "end" fits "off at the grasp, on at
    the lift" about as well as "on at the grasp" (docs/BENCHMARKS.md, pick-place).
    """
    if attr_from not in ATTR_FROM:
        raise ValueError(f"attr_from {attr_from!r} not in {ATTR_FROM}")
    b, k, d = points.shape
    n = total // k
    prev = torch.cat((start.unsqueeze(1), points[:, :-1, :3]), 1)  # [B, k, 3]
    frac = torch.arange(1, n + 1, dtype=points.dtype, device=points.device) / n  # (0, 1]
    xyz = prev.unsqueeze(2) + frac.view(1, 1, n, 1) * (points[:, :, :3] - prev).unsqueeze(2)
    attrs = points[:, :, 3:]
    if attr_from == "start":
        attrs = torch.cat((torch.zeros_like(attrs[:, :1]), attrs[:, :-1]), 1)
    attr = attrs.unsqueeze(2).expand(b, k, n, d - 3)
    line = torch.cat((xyz, attr), -1).reshape(b, k * n, d)
    return line if attr_from == "end" else torch.cat((line, points[:, -1:]), 1)
