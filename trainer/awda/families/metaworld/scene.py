"""Meta-World v3 scenes: one task, any variation seed, the project's cameras and renderers.

One `Scene` per process (rendering several envs in one process can corrupt images).
Generation and evaluation both use it, so the camera the model is trained with is the
camera it is evaluated with.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np

from awda.sim import camera as cam
from awda.sim import physics
from awda.sim.render import fast_renderer, matrix_of, pose_camera, render
from awda.sim.types import DepthView, Observed, PhysicsState, Step

if TYPE_CHECKING:
    from metaworld.sawyer_xyz_env import SawyerXYZEnv

THIRD_PERSON_SLOT = "corner"  # an existing world-fixed camera, re-posed to THIRD_PERSON
EYE_IN_HAND = "gripperPOV"  # follows the hand, looks down; behindGripper is blocked by the arm


def make_env(task: str, seed: int) -> SawyerXYZEnv:
    """A goal-observable Meta-World env of `task` reset to variation `seed` (deterministic)."""
    from metaworld.env_dict import ALL_V3_ENVIRONMENTS_GOAL_OBSERVABLE as envs

    env = envs[f"{task}-goal-observable"](seed=seed)
    reset_variation(env, seed)
    return env


def reset_variation(env: SawyerXYZEnv, seed: int) -> np.ndarray:
    """Reset `env` to variation `seed`; returns the first observation.

    Only the env's own RNG picks variations (reset(seed=) is ignored in Meta-World), so we
    reseed it and let the next reset draw a fresh, seeded random vector.

    Many tasks place their objects in `reset_model` by writing body positions, which
    reach the bodies' world poses (what is rendered) only at the next forward pass:
    without one, an image taken now shows the previous variation's window, drawer or goal
    marker (window-open, drawer-open, pick-place-wall's goal, ...), while the training
    frames, rendered from restored states, show this one. So the kinematics are settled
    here; the observation returned is still reset's own (stale for those tasks), as the
    experts and the recorded data always had it.
    """
    u = env.unwrapped
    u.seed(seed)
    u._freeze_rand_vec = False
    u.seeded_rand_vec = True
    obs, _ = env.reset()
    mujoco.mj_forward(u.model, u.data)
    return obs


class Scene:
    """A task's env plus the project's third-person RGB and eye-in-hand depth renderers."""

    family = "metaworld"
    robot = "sawyer"

    def __init__(self, task: str, image_size: int = 112, depth_size: int = 64, seed: int = 0):
        self.task = task
        self.env = make_env(task, seed)
        self.model: mujoco.MjModel = self.env.unwrapped.model
        self.data: mujoco.MjData = self.env.unwrapped.data
        self.cam_id = pose_camera(self.model, THIRD_PERSON_SLOT, cam.THIRD_PERSON)
        self.eih_id = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, EYE_IN_HAND)
        self.image_size = image_size
        self.depth_size = depth_size
        self._rgb = fast_renderer(self.model, image_size, image_size)
        self._depth = (
            fast_renderer(self.model, depth_size, depth_size, depth=True) if depth_size else None
        )
        # Sites are markers, not matter: a depth sensor does not see them. push's goal is
        # a 2 cm sphere on the table that the grasp localiser took for the puck.
        self._matter = mujoco.MjvOption()
        self._matter.sitegroup[:] = 0
        mujoco.mj_forward(self.model, self.data)
        self.camera_matrix = matrix_of(self.model, self.data, self.cam_id, image_size)

    def reset(self, seed: int) -> np.ndarray:
        """Start variation `seed` (see `reset_variation`); returns the first observation."""
        return reset_variation(self.env, seed)

    @property
    def action_scale(self) -> float:
        """Metres the mocap target moves per action unit."""
        return float(self.env.unwrapped.action_scale)

    def step(self, action: np.ndarray) -> Step:
        obs, _, _, truncated, info = self.env.step(action)
        return Step(obs, bool(info.get("success", False)), bool(truncated))

    def observed(self, obs: np.ndarray) -> Observed:
        """Meta-World's obs[3] is the opening, obs[4:7] the first object."""
        return Observed(float(obs[3]), np.asarray(obs[4:7], float))

    def physics_state(self) -> PhysicsState:
        return physics.snapshot(self.data)

    def restore(self, state: PhysicsState) -> None:
        physics.restore(self.model, self.data, state)

    def rgb(self) -> np.ndarray:
        """Third-person RGB of the current state: uint8 [H, W, 3], upright, row 0 at top."""
        return render(self._rgb, self.data, self.cam_id)

    def depth(self) -> DepthView:
        """Eye-in-hand depth of the current state, with its pose and intrinsics."""
        if self._depth is None:
            raise RuntimeError("Scene was created without a depth renderer (depth_size=0)")
        d = render(self._depth, self.data, self.eih_id, self._matter).astype(np.float32)
        pos, rot = cam.opencv_pose(self.data.cam_xpos[self.eih_id], self.data.cam_xmat[self.eih_id])
        fovy = float(self.model.cam_fovy[self.eih_id])
        return DepthView(d, pos, rot, cam.opencv_intrinsics(fovy, self.depth_size, self.depth_size))

    def tcp(self) -> np.ndarray:
        """Tool centre point (fingertip centre), the project's end-effector point."""
        return np.array(self.env.unwrapped.tcp_center, dtype=np.float64)

    def hand(self) -> np.ndarray:
        return np.array(self.data.body("hand").xpos, dtype=np.float64)

    def close(self) -> None:
        """Free renderers and env (EGL prints teardown noise otherwise)."""
        for r in (self._rgb, self._depth):
            if r is not None:
                r.close()
        self._rgb = self._depth = None
        self.env.close()

    def __enter__(self) -> Scene:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
