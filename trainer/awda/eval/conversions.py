"""Conversions between simulator arrays and wire messages (data only, no decisions)."""

from __future__ import annotations

import numpy as np

from awda.link import messages as m
from awda.sim.types import DepthView as SimDepth


def camera_matrix(mat: np.ndarray) -> m.CameraMatrix:
    return m.CameraMatrix(tuple(tuple(float(x) for x in row) for row in np.asarray(mat)))


def intrinsics(view: SimDepth) -> m.Intrinsics:
    h, w = view.depth.shape
    fx, fy, cx, cy = (float(x) for x in view.intrinsics)
    return m.Intrinsics(width=w, height=h, fx=fx, fy=fy, cx=cx, cy=cy)


def rgb(img: np.ndarray) -> m.RgbView:
    img = np.ascontiguousarray(img, dtype=np.uint8)
    h, w, _ = img.shape
    return m.RgbView(width=w, height=h, data=img.tobytes())


def depth(view: SimDepth) -> m.DepthObservation:
    """u16 millimetres, 0 = no reading (also beyond 65.535 m, far past any profile's
    range): half the bytes of f32 metres, so half the CRC and COBS work per step
    (docs/BENCHMARKS.md, "Control step"); the localiser thresholds in centimetres."""
    h, w = view.depth.shape
    mm = np.round(np.asarray(view.depth, np.float64) * 1000.0)
    ok = np.isfinite(mm) & (mm > 0) & (mm <= 65535)
    data = np.where(ok, mm, 0).astype("<u2").tobytes()
    pose = m.Pose(
        position=tuple(float(x) for x in view.position),
        rotation=tuple(tuple(float(x) for x in row) for row in view.rotation),
    )
    return m.DepthObservation(m.DepthView(w, h, m.DepthUnit.MILLIMETRES, data), pose)


def waypoints(xyz: np.ndarray, bits: np.ndarray) -> tuple[m.Waypoint, ...]:
    """[K, 3] positions and [K] attribute bit masks -> wire waypoints."""
    return tuple(
        m.Waypoint(tuple(float(c) for c in p), m.AttributeMask(int(b)))
        for p, b in zip(np.asarray(xyz), np.asarray(bits), strict=True)
    )


def plan_to_json(report: m.PlanReport) -> list[dict]:
    """The runtime's plan as JSON rows: position, attribute bits, clamped flag."""
    return [
        {
            "position": [round(float(c), 5) for c in w.position],
            "attributes": int(w.attributes.bits),
            "clamped": bool(report.clamped >> i & 1),
        }
        for i, w in enumerate(report.plan.waypoints)
    ]


def pick_frames(count: int, limit: int) -> np.ndarray:
    """Indices of at most `limit` of `count` frames, evenly spaced, first and last kept."""
    if count <= limit:
        return np.arange(count)
    return np.unique(np.round(np.linspace(0, count - 1, limit)).astype(int))


def fit_images(frames: np.ndarray, size: int) -> np.ndarray:
    """uint8 [N, H, W, 3] -> [N, size, size, 3] by the trainer's own antialiased resize,
    so the model sees what it saw in training (a uniform resize leaves M unchanged)."""
    if frames.shape[1:3] == (size, size):
        return frames
    from awda.train.augment import resize, to_float, to_uint8

    return to_uint8(resize(to_float(frames), size))
