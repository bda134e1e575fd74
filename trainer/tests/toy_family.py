"""A third benchmark family of the project's own, small enough for a test: a MuJoCo scene
with a floating hand (a mocap body) and a goal marker; a task is "bring the tool centre
point to the goal", in one of three regions of the table. It is registered only by the
tests (`FAMILY`); docs/ADDING_A_FAMILY.md walks through it."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from awda.families.family import REPO, Family
from awda.sim import physics
from awda.sim.camera import LookAtCamera, opencv_intrinsics, opencv_pose
from awda.sim.render import fast_renderer, matrix_of, pose_camera, render
from awda.sim.types import DepthView, Observed, PhysicsState, Step

XML = """
<mujoco model="toy-reach">
  <option timestep="0.01"/>
  <visual><global offwidth="128" offheight="128"/></visual>
  <worldbody>
    <light pos="0 0.6 1.5" dir="0 0 -1"/>
    <geom name="table" type="plane" size="0.6 0.5 0.01" pos="0 0.65 0" rgba="0.7 0.7 0.6 1"/>
    <camera name="third" pos="0 0 1" mode="fixed"/>
    <body name="hand" mocap="true" pos="0 0.6 0.3">
      <geom type="box" size="0.02 0.02 0.02" rgba="0.2 0.3 0.9 1" contype="0" conaffinity="0"/>
      <site name="tcp" pos="0 0 -0.02" size="0.004"/>
      <camera name="eye" pos="0 0 0.05" fovy="90"/>
    </body>
    <body name="goal" mocap="true" pos="0 0.7 0.1">
      <geom type="sphere" size="0.02" rgba="0.9 0.2 0.2 1" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
</mujoco>
"""
THIRD_PERSON = LookAtCamera(
    lookat=(0.0, 0.65, 0.1), azimuth=90.0, elevation=-40.0, distance=1.3, fovy=45.0
)
START = np.array([0.0, 0.6, 0.3])  # the hand's tcp at reset is 2 cm below this
METRES_PER_UNIT = 0.01  # as the Meta-World profile, so `profiles/metaworld-sawyer.toml` fits
SUCCESS_DISTANCE = 0.03
# task -> goal box (low, high), inside the profile's workspace
REGIONS: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {
    "toy-reach-left": ((-0.25, 0.55, 0.05), (-0.10, 0.75, 0.20)),
    "toy-reach-right": ((0.10, 0.55, 0.05), (0.25, 0.75, 0.20)),
    "toy-reach-high": ((-0.10, 0.60, 0.25), (0.10, 0.75, 0.35)),
}
TASKS = tuple(REGIONS)
HELDOUT = ("toy-reach-high",)


class ToyScene:
    """The `awda.families.scene.Scene` of the toy family."""

    family = "toy"
    robot = "floater"
    action_scale = METRES_PER_UNIT

    def __init__(self, task: str, image_size: int = 64, depth_size: int = 0) -> None:
        self.task: str | None = task
        self.model = mujoco.MjModel.from_xml_string(XML)
        self.data = mujoco.MjData(self.model)
        self.image_size, self.depth_size = image_size, depth_size
        self.cam_id = pose_camera(self.model, "third", THIRD_PERSON)
        self.eye_id = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, "eye")
        self.tcp_id = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, "tcp")
        self._rgb = fast_renderer(self.model, image_size, image_size)
        self._depth = (
            fast_renderer(self.model, depth_size, depth_size, depth=True) if depth_size else None
        )
        mujoco.mj_forward(self.model, self.data)
        self.camera_matrix = matrix_of(self.model, self.data, self.cam_id, image_size)

    def reset(self, seed: int) -> np.ndarray:
        low, high = REGIONS[self.task or TASKS[0]]
        mujoco.mj_resetData(self.model, self.data)
        self.data.mocap_pos[0] = START
        self.data.mocap_pos[1] = np.random.default_rng(seed).uniform(low, high)
        mujoco.mj_forward(self.model, self.data)
        return self._obs()

    def step(self, action: np.ndarray) -> Step:
        a = np.clip(np.asarray(action, float), -1.0, 1.0)
        self.data.mocap_pos[0] += a[:3] * METRES_PER_UNIT
        mujoco.mj_step(self.model, self.data)
        goal = self.data.mocap_pos[1]
        return Step(self._obs(), bool(np.linalg.norm(self.tcp() - goal) < SUCCESS_DISTANCE), False)

    def _obs(self) -> np.ndarray:
        return np.concatenate([self.tcp(), [1.0], self.data.mocap_pos[1]])  # gripper always open

    def observed(self, obs: np.ndarray) -> Observed:
        return Observed(float(obs[3]), np.asarray(obs[4:7], float))

    def rgb(self) -> np.ndarray:
        return render(self._rgb, self.data, self.cam_id)

    def depth(self) -> DepthView:
        if self._depth is None:
            raise RuntimeError("no depth renderer (depth_size=0)")
        d = render(self._depth, self.data, self.eye_id).astype(np.float32)
        pos, rot = opencv_pose(self.data.cam_xpos[self.eye_id], self.data.cam_xmat[self.eye_id])
        fovy = float(self.model.cam_fovy[self.eye_id])
        return DepthView(d, pos, rot, opencv_intrinsics(fovy, self.depth_size, self.depth_size))

    def tcp(self) -> np.ndarray:
        return np.array(self.data.site_xpos[self.tcp_id], dtype=np.float64)

    def hand(self) -> np.ndarray:
        return np.array(self.data.mocap_pos[0], dtype=np.float64)

    def physics_state(self) -> PhysicsState:
        return physics.snapshot(self.data)

    def restore(self, state: PhysicsState) -> None:
        physics.restore(self.model, self.data, state)

    def close(self) -> None:
        for r in (self._rgb, self._depth):
            if r is not None:
                r.close()
        self._rgb = self._depth = None


class LineExpert:
    """Straight to the goal at gain 10 (the vector scaled to a largest component of 1)."""

    name = "toy-line"

    def __call__(self, obs: np.ndarray, scene: ToyScene) -> np.ndarray:
        delta = 10.0 * (np.asarray(obs[4:7]) - scene.tcp())
        peak = float(np.abs(delta).max())
        return np.append(delta / peak if peak > 1 else delta, -1.0)


def _scene(robot: str, task: str, image_size: int, depth_size: int) -> ToyScene:
    return ToyScene(task, image_size, depth_size)


def family(data_config: Path) -> Family:
    """The toy family with its data presets in `data_config` (a test's temporary file)."""
    return Family(
        name="toy",
        command="toy",
        help="generate toy reach trajectories",
        tasks=TASKS,
        heldout=HELDOUT,
        robots=("floater",),
        executor="floater",
        make_scene=_scene,
        expert=lambda task, robot: LineExpert(),
        ts_box=lambda scene: (np.array([-0.25, 0.55, 0.05]), np.array([0.25, 0.75, 0.35])),
        data_config=data_config,
        profile=REPO / "profiles" / "metaworld-sawyer.toml",
        report_groups={"toy": HELDOUT},
    )
