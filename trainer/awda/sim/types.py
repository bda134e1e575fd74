"""Values every scene hands out, whatever its simulator: a step, named observation fields,
an eye-in-hand depth view."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np


class Step(NamedTuple):
    """What one control step returned."""

    obs: np.ndarray  # the simulator's raw observation (read it through `Scene.observed`)
    success: bool  # the task's success signal at this state (not latched)
    truncated: bool  # the simulator will not step further


class Observed(NamedTuple):
    """The fields of an observation the project reads."""

    gripper: float  # opening, 0 closed .. 1 open
    object: np.ndarray  # [3] robot frame: the task's object (lifts and drops are measured on it)


@dataclass
class DepthView:
    """An eye-in-hand depth image with what is needed to back-project it (OpenCV axes)."""

    depth: np.ndarray  # float32 [H, W], metric z-depth along the optical axis, row 0 at top
    position: np.ndarray  # [3] camera centre in the robot frame
    rotation: np.ndarray  # [3, 3] columns = camera x right, y down, z forward (robot frame)
    intrinsics: tuple[float, float, float, float]  # fx, fy, cx, cy in pixels


PhysicsState = tuple[np.ndarray, ...]  # enough of the simulator's state to re-render it
