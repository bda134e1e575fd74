"""Camera geometry: the project's third-person camera and DESIGN.md's matrix `M`.

`M` (4x4) maps a robot-frame point [x, y, z, 1] to [u*w, v*w, w, 1]: w is the depth
along the optical axis, u runs -1 (left edge) .. +1 (right edge), v +1 (top) .. -1
(bottom) of the image as stored (row 0 at the top). MuJoCo cameras look along their -z
axis with +y up in the image, so an upright render needs no flip.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from awda.sim.types import DepthView

# Diagonal flips applied to stored images are folded into M by pre-multiplying these.
FLIP_NONE = np.eye(4)


@dataclass(frozen=True)
class LookAtCamera:
    """A fixed perspective camera given MuJoCo-free-camera style (degrees, metres)."""

    lookat: tuple[float, float, float]
    azimuth: float
    elevation: float
    distance: float
    fovy: float  # vertical field of view, degrees

    def position(self) -> np.ndarray:
        return np.asarray(self.lookat, float) - self.distance * self.forward()

    def forward(self) -> np.ndarray:
        a, e = np.radians(self.azimuth), np.radians(self.elevation)
        return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])

    def rotation(self) -> np.ndarray:
        """Camera-to-world rotation, columns = MuJoCo camera axes (x right, y up, z back)."""
        f = self.forward()
        x = np.cross(f, [0.0, 0.0, 1.0])
        x /= np.linalg.norm(x)
        y = np.cross(x, f)
        return np.stack([x, y, -f], axis=1)


# THE project's third-person camera: a zoomed corner view from the front right of the
# table (the arm enters from the left and rarely hides the objects), aimed at the table
# point (-0.205, 0.785, 0). Framed (the closest eye for this direction and fovy) so that
# the box x -0.36..0.30, y 0.35..0.92, z 0..0.45 (objects, goals, TS targets and the hand
# above them) lies inside |u|, |v| < 0.96; at 112 px the 4 cm puck is ~5 px wide.
THIRD_PERSON = LookAtCamera(
    lookat=(-0.205, 0.785, 0.0), azimuth=145.0, elevation=-35.0, distance=1.872, fovy=35.0
)


def focal_px(fovy_deg: float, height: int) -> float:
    """Focal length in pixels of a MuJoCo camera (square pixels, vertical fovy)."""
    return (height / 2.0) / np.tan(np.radians(fovy_deg) / 2.0)


def camera_matrix(
    pos: np.ndarray,
    rot: np.ndarray,
    fovy_deg: float,
    width: int,
    height: int,
    flip: np.ndarray = FLIP_NONE,
) -> np.ndarray:
    """M for a MuJoCo camera at `pos` with camera-to-world rotation `rot` (cam_xmat)."""
    rot = np.asarray(rot, float).reshape(3, 3)
    world_to_cam = np.eye(4)
    world_to_cam[:3, :3] = rot.T
    world_to_cam[:3, 3] = -rot.T @ np.asarray(pos, float)
    f = focal_px(fovy_deg, height)
    # cam (x right, y up, z back) -> (u*w, v*w, w): w = -z, u*w = x f/(W/2), v*w = y f/(H/2).
    intr = np.diag([f / (width / 2.0), f / (height / 2.0), -1.0, 1.0])
    return np.asarray(flip, float) @ intr @ world_to_cam


def project(m: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Robot-frame points [..., 3] -> (u, v, w) [..., 3]."""
    p = np.asarray(points, float)
    h = np.concatenate([p, np.ones(p.shape[:-1] + (1,))], axis=-1) @ np.asarray(m).T
    w = h[..., 2]
    return np.stack([h[..., 0] / w, h[..., 1] / w, w], axis=-1)


def unproject(m: np.ndarray, uvw: np.ndarray) -> np.ndarray:
    """(u, v, w) [..., 3] -> robot-frame points [..., 3] (the inverse of `project`)."""
    q = np.asarray(uvw, float)
    w = q[..., 2]
    h = np.stack([q[..., 0] * w, q[..., 1] * w, w, np.ones_like(w)], axis=-1)
    return (h @ np.linalg.inv(m).T)[..., :3]


def uv_to_pixel(uv: np.ndarray, width: int, height: int) -> np.ndarray:
    """Normalised (u, v) -> continuous (column, row); pixel centres sit at integer + 0.5."""
    uv = np.asarray(uv, float)
    return np.stack([(uv[..., 0] + 1) * width / 2, (1 - uv[..., 1]) * height / 2], axis=-1)


def opencv_pose(xpos: np.ndarray, xmat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """MuJoCo camera pose -> (position, 3x3 rotation) with OpenCV axes (x right, y down, z fwd).

    The rotation's columns are the OpenCV camera axes in the robot frame, so a camera-frame
    point p_c maps to the robot frame as position + R @ p_c.
    """
    rot = np.asarray(xmat, float).reshape(3, 3) @ np.diag([1.0, -1.0, -1.0])
    return np.asarray(xpos, float).copy(), rot


def opencv_intrinsics(
    fovy_deg: float, width: int, height: int
) -> tuple[float, float, float, float]:
    """(fx, fy, cx, cy) in pixels, OpenCV convention (pixel centres at integers)."""
    f = focal_px(fovy_deg, height)
    return f, f, (width - 1) / 2.0, (height - 1) / 2.0


def backproject_depth(view: DepthView, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """Robot-frame points of depth pixels (row, col) using the view's OpenCV intrinsics/pose."""
    fx, fy, cx, cy = view.intrinsics
    d = view.depth[rows, cols].astype(np.float64)
    pc = np.stack([(cols - cx) / fx * d, (rows - cy) / fy * d, d], axis=-1)
    return view.position + pc @ view.rotation.T
