"""Per-episode pictures: demo frames, o1 with the plan drawn, the last frame; an index.

Waypoints: red = free space, green = object in gripper; brighter = later in the plan.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image, ImageDraw

from awda.sim import camera as cam

SCALE = 3  # pixels per image pixel in the picture
DEMO_FRAMES = 5


def picture_name(row: dict[str, Any]) -> str:
    safe = str(row["model"]).replace("/", "_")
    return f"{safe}/{row['mode']}/{row['task']}-{int(row['episode']):04d}.png"


def draw_plan(
    img: np.ndarray, plan: list[dict], camera: np.ndarray, scale: int = SCALE
) -> Image.Image:
    """o1 enlarged with the plan's waypoints projected through `camera`."""
    h, w, _ = img.shape
    pic = Image.fromarray(img).resize((w * scale, h * scale), Image.NEAREST)
    if not plan:
        return pic
    xyz = np.array([p["position"] for p in plan], float)
    px = cam.uv_to_pixel(cam.project(camera, xyz)[:, :2], w, h) * scale
    d = ImageDraw.Draw(pic)
    n = len(plan)
    d.line([tuple(p) for p in px], fill=(255, 255, 0), width=1)
    for i, (p, wp) in enumerate(zip(px, plan, strict=True)):
        level = int(90 + 165 * (i + 1) / n)
        colour = (0, level, 0) if wp["attributes"] & 1 else (level, 0, 0)
        r = 2 + scale
        d.ellipse([p[0] - r, p[1] - r, p[0] + r, p[1] + r], fill=colour, outline=(255, 255, 255))
        d.text((p[0] + r + 1, p[1] - r), str(i + 1), fill=(255, 255, 255))
    return pic


def episode_picture(
    path: Path,
    demo: np.ndarray | None,
    o1: np.ndarray,
    last: np.ndarray,
    plan: list[dict],
    camera: np.ndarray,
    title: str = "",
) -> None:
    """Top row: demo frames; bottom row: o1 + plan, last frame. Written as PNG."""
    h, w, _ = o1.shape
    tile = (w * SCALE, h * SCALE)
    demo_tiles = []
    if demo is not None and len(demo):
        idx = np.unique(np.round(np.linspace(0, len(demo) - 1, DEMO_FRAMES)).astype(int))
        small = (tile[0] * 2 // DEMO_FRAMES, tile[1] * 2 // DEMO_FRAMES)
        demo_tiles = [Image.fromarray(demo[i]).resize(small, Image.NEAREST) for i in idx]
    top = max((t.height for t in demo_tiles), default=0)
    width = max(2 * tile[0], sum(t.width for t in demo_tiles))
    pic = Image.new("RGB", (width, 14 + top + tile[1]), (30, 30, 30))
    ImageDraw.Draw(pic).text((4, 1), title, fill=(255, 255, 255))
    x = 0
    for t in demo_tiles:
        pic.paste(t, (x, 14))
        x += t.width
    pic.paste(draw_plan(o1, plan, camera), (0, 14 + top))
    pic.paste(Image.fromarray(last).resize(tile, Image.NEAREST), (tile[0], 14 + top))
    path.parent.mkdir(parents=True, exist_ok=True)
    pic.save(path)


def write_gif(path: Path, frames: list[np.ndarray], fps: float = 10.0) -> None:
    """An animated GIF of the episode (third-person view)."""
    imgs = [Image.fromarray(f) for f in frames]
    path.parent.mkdir(parents=True, exist_ok=True)
    imgs[0].save(path, save_all=True, append_images=imgs[1:], duration=int(1000 / fps), loop=0)


def write_index(out: Path, rows: list[dict[str, Any]]) -> Path:
    """pictures/index.md: one line per episode linking its picture."""
    lines = [
        "# Episode pictures",
        "",
        "| model | mode | task | episode | result | picture |",
        "|---|---|---|---|---|---|",
    ]
    for r in sorted(rows, key=lambda r: (r["model"], r["mode"], r["task"], r["episode"])):
        if not r.get("picture"):
            continue
        rel = Path(r["picture"]).relative_to("pictures")
        verdict = "success" if r["success"] else r.get("failure") or "fail"
        lines.append(
            f"| {r['model']} | {r['mode']} | {r['task']} | {r['episode']} | {verdict} "
            f"| [png]({rel})"
            + (f" [gif]({rel.with_suffix('.gif')})" if r.get("video") else "")
            + " |"
        )
    path = out / "pictures" / "index.md"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    return path
