"""Contact sheets: one row per trajectory, frames with the end-effector path drawn over them.

The tool-centre-point path of every step is projected with the trajectory's own camera
matrix M, so a sheet checks frames, M and labels at once: the path must run through the
fingertips, and the "object in gripper" segments (orange) must start where the jaws
close on the object. Free motion is cyan; the dot marks the state a frame shows;
magenta crosses are a TS trajectory's targets.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from awda.data.storage import Trajectory
from awda.sim.camera import project, uv_to_pixel

FREE = (0, 230, 255)
GRASP = (255, 140, 0)
TARGET = (255, 60, 200)  # TS targets (magenta crosses)
LABEL_H = 14


def pick_frames(traj: Trajectory, count: int) -> np.ndarray:
    """Indices of `count` stored frames spread evenly (first and last included)."""
    n = traj.frames.shape[0]
    return np.unique(np.round(np.linspace(0, n - 1, min(count, n))).astype(int))


def draw_frame(traj: Trajectory, index: int, scale: int) -> Image.Image:
    """Stored frame `index`, enlarged, with the whole path and the current point."""
    frame = traj.frames[index]
    h, w = frame.shape[:2]
    img = Image.fromarray(frame).resize((w * scale, h * scale), Image.NEAREST)
    draw = ImageDraw.Draw(img)
    px = uv_to_pixel(project(traj.camera, traj.tcp)[:, :2], w, h) * scale
    attr = traj.attributes[:, 0].astype(bool)
    for t in range(len(px) - 1):
        colour = GRASP if attr[t + 1] else FREE
        draw.line([tuple(px[t]), tuple(px[t + 1])], fill=colour, width=max(1, scale // 2))
    targets = traj.provenance.get("rollout", {}).get("targets") or []
    if len(targets):
        for x, y in uv_to_pixel(project(traj.camera, np.asarray(targets))[:, :2], w, h) * scale:
            r = 2 * scale
            draw.line([(x - r, y - r), (x + r, y + r)], fill=TARGET, width=1)
            draw.line([(x - r, y + r), (x + r, y - r)], fill=TARGET, width=1)
    step = int(traj.frame_steps[index])
    x, y = px[step]
    r = 2 * scale
    draw.ellipse(
        [x - r, y - r, x + r, y + r],
        outline=(255, 255, 255),
        width=1,
        fill=GRASP if attr[step] else None,
    )
    return img


def trajectory_row(traj: Trajectory, frames: int, scale: int) -> Image.Image:
    tiles = [draw_frame(traj, i, scale) for i in pick_frames(traj, frames)]
    tw, th = tiles[0].size
    row = Image.new("RGB", (tw * frames, th + LABEL_H), (20, 20, 20))
    for k, tile in enumerate(tiles):
        row.paste(tile, (k * tw, LABEL_H))
    grasp = np.flatnonzero(traj.attributes[:, 0])
    text = (
        f"{traj.task} seed {traj.seed} {traj.split}/{traj.origin} steps {traj.num_steps} "
        f"grasp {f'steps {grasp[0]}-{grasp[-1]}' if grasp.size else 'none'} "
        f"success@{int(np.argmax(traj.success)) if traj.success.any() else '-'}"
    )
    ImageDraw.Draw(row).text((3, 1), text, fill=(255, 255, 255))
    return row


def contact_sheet(
    trajs: list[Trajectory], path: str | Path, frames: int = 8, scale: int = 2
) -> Path:
    """Write one PNG with a row per trajectory; returns its path."""
    rows = [trajectory_row(t, frames, scale) for t in trajs]
    width = max(r.size[0] for r in rows)
    sheet = Image.new("RGB", (width, sum(r.size[1] for r in rows)), (20, 20, 20))
    y = 0
    for r in rows:
        sheet.paste(r, (0, y))
        y += r.size[1]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    sheet.save(path)
    return path
