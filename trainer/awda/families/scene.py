"""The interface every benchmark family's scene offers the data engine, the evaluation
bridge and the oracle. Positions are in the robot frame, the tcp is the tool centre
point, and `camera_matrix` is docs/DESIGN.md's `M` for `rgb()`'s size."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Protocol

import numpy as np

if TYPE_CHECKING:  # kept light: the registry is read by every command's parser
    import mujoco

    from awda.sim.types import DepthView, Observed, PhysicsState, Step


class Scene(Protocol):
    """One simulated robot in one family's scene; one per process (rendering)."""

    family: str  # the name of the family that made it
    robot: str  # the robot it simulates (one of the family's `robots`)
    task: str | None  # the task whose goal and success signal apply
    model: mujoco.MjModel
    data: mujoco.MjData
    camera_matrix: np.ndarray  # float64 [4, 4]
    image_size: int  # third-person frames are image_size x image_size
    depth_size: int  # eye-in-hand depth images (0: no depth renderer)

    @property
    def action_scale(self) -> float:
        """Metres of tool motion per action unit (what a profile's scale is divided by)."""
        ...

    def reset(self, seed: int) -> np.ndarray:
        """Start variation `seed` (deterministic); returns the first observation."""
        ...

    def step(self, action: np.ndarray) -> Step:
        """Apply a 4-DOF action (delta tcp in [-1, 1] per axis, gripper -1 open .. +1 close)."""
        ...

    def observed(self, obs: np.ndarray) -> Observed:
        """The named fields of an observation."""
        ...

    def rgb(self) -> np.ndarray:
        """Third-person RGB, uint8 [H, W, 3], upright, row 0 at the top."""
        ...

    def depth(self) -> DepthView:
        """Eye-in-hand depth with its pose and intrinsics."""
        ...

    def tcp(self) -> np.ndarray:
        """Tool centre point [3]."""
        ...

    def hand(self) -> np.ndarray:
        """Hand body position [3]."""
        ...

    def physics_state(self) -> PhysicsState:
        """What `restore` needs to re-render the current state."""
        ...

    def restore(self, state: PhysicsState) -> None:
        """Return to a state recorded by `physics_state`."""
        ...

    def close(self) -> None:
        """Free renderers and the simulator."""
        ...


Controller = Callable[[np.ndarray, Scene], np.ndarray]  # (obs, scene) -> action [4]
