"""PNGs a person can open: predicted waypoints and the ground truth drawn over o1."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from PIL import Image, ImageDraw

from awda.model.waypoints import ATTRIBUTE_ON as THRESHOLD
from awda.model.waypoints import SETS, project

SCALE = 3  # frames are small (48-112 px); enlarge so the marks are legible


def _pixel(uv: np.ndarray, size: int) -> tuple[float, float]:
    # inverse of u = (2c + 1)/W - 1, v = 1 - (2r + 1)/H, in enlarged pixels
    return ((uv[0] + 1) * size / 2) * SCALE, ((1 - uv[1]) * size / 2) * SCALE


def draw_sample(
    obs: np.ndarray, pred: np.ndarray, target_uv: np.ndarray, target_attr: np.ndarray
) -> Image.Image:
    """o1 (uint8 [H, W, 3]) with the ground-truth path (grey; red where the attribute is
    on) and the 5-set waypoints in order (white; yellow where predicted on)."""
    size = obs.shape[0]
    img = Image.fromarray(obs).resize((size * SCALE, size * SCALE), Image.NEAREST)
    d = ImageDraw.Draw(img)
    pts = [_pixel(p, size) for p in target_uv]
    for (a, b), on in zip(zip(pts, pts[1:], strict=False), target_attr[1:], strict=False):
        d.line([a, b], fill=(255, 60, 60) if on else (170, 170, 170), width=2)
    way = [_pixel(p[:2], size) for p in pred]
    d.line(way, fill=(255, 255, 255), width=1)
    for i, ((x, y), p) in enumerate(zip(way, pred, strict=True)):
        colour = (255, 220, 0) if p.shape[0] > 3 and p[3] > THRESHOLD else (255, 255, 255)
        d.ellipse([x - 4, y - 4, x + 4, y + 4], outline=colour, width=2)
        d.text((x + 5, y - 5), str(i + 1), fill=colour)
    return img


def save_grid(
    path: Path, batch: dict[str, torch.Tensor], pred: torch.Tensor, count: int = 6
) -> Path:
    """One row of `count` validation samples: pred [B, 15, 3 + k] raw, head-selected."""
    a, b = SETS[-1]
    n = min(count, pred.shape[0])
    uv = project(batch["target"][:n, :, :3].double(), batch["camera"][:n]).numpy()
    tiles = [
        draw_sample(
            batch["obs"][i].numpy(),
            pred[i, a:b].float().numpy(),
            uv[i],
            batch["target"][i, :, 3].numpy() > 0.5,
        )
        for i in range(n)
    ]
    w, h = tiles[0].size
    grid = Image.new("RGB", (w * n, h))
    for i, t in enumerate(tiles):
        grid.paste(t, (i * w, 0))
    path.parent.mkdir(parents=True, exist_ok=True)
    grid.save(path)
    return path
