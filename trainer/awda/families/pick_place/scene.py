"""robosuite pick-place scenes (Milk, Bread, Cereal, Can; four target bins) for one robot.

The family of docs/METHOD.md ("Pick-place family"): all four objects on the table in every
episode at random positions; a task is (object, bin); success is the target object
released inside the target bin section. Sawyer scenes make the demonstrations, Panda
scenes are where the model's plans are executed.

Everything this module hands out is in the robot frame = the robot's base frame
(DESIGN.md), converted here from robosuite's world frame: tcp, objects, bins, the
camera matrix `M` and the eye-in-hand pose. The action is the project's 4-DOF one:
3 delta tool-centre-point position in the base frame (robosuite OSC, 5 cm per unit) +
gripper (-1 open, +1 close); the gripper's orientation is held at its reset value by
the scene, not by the caller (see `_Stepper`).

One scene per process; the robosuite env is built once (~6 s) and reset in place
(`hard_reset=False`) so the project's renderers stay valid across episodes.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from awda.families.pick_place.camera import THIRD_PERSON
from awda.families.pick_place.tasks import OBJECTS, parse_task
from awda.sim import camera as cam
from awda.sim import physics
from awda.sim.render import fast_renderer, matrix_of, pose_camera, render
from awda.sim.types import DepthView, Observed, PhysicsState, Step

PLACEMENT_MARGIN = (0.05, 0.08)  # object sampling box inset from bin 1's walls (x, y), m
# Placements are redrawn (same seeded generator) until no two objects sit within the
# footprint of the Panda's open hand around either (x, y half-sizes, m): its palm spans
# ~20 cm along the finger axis (base y) and landed on a tall box beside the short bread.
HAND_FOOTPRINT = (0.06, 0.12)
MAX_REDRAWS = 200
EYE_IN_HAND_HEIGHT = 0.10  # wrist camera above the tool centre point (m), looking down
# its field of view: robosuite's 75 degrees showed all four clustered objects and the
# bin walls at once, and the localiser hopped between them while centring
EYE_IN_HAND_FOVY = 45.0
GRIPPER_GROUP = 5  # render group of the gripper's geoms (hidden from the depth camera)
THIRD_PERSON_SLOT = "frontview"  # a world-fixed camera of the arena, re-posed
EYE_IN_HAND = "robot0_eye_in_hand"
# robosuite's own "released" test: reach reward 1 - tanh(10 d) < 0.6, i.e. the gripper
# is more than 4.24 cm from the object's centre.
RELEASE_DISTANCE = np.arctanh(0.4) / 10.0


@dataclass(frozen=True)
class RobotSpec:
    name: str  # robosuite robot name
    # finger-body separation (m) fully open and closed on nothing, measured
    # (docs/BENCHMARKS.md, pick-and-place): the opening is mapped to [0, 1] between them.
    open_gap: float
    closed_gap: float
    kp: float = 150.0  # OSC stiffness (robosuite's default 150)


ROBOTS: dict[str, RobotSpec] = {
    "panda": RobotSpec("Panda", open_gap=0.0781, closed_gap=0.0016),
    # the Sawyer's OSC drifts ~1 cm sideways while descending at the default stiffness,
    # enough for a finger to push a 4 cm box out of the grasp: it runs stiffer
    "sawyer": RobotSpec("Sawyer", open_gap=0.0412, closed_gap=0.0037, kp=150.0),
}


METRES_PER_UNIT = 0.05  # robosuite OSC output_max for position (m per action unit)
ROT_PER_UNIT = 0.5  # robosuite OSC_POSE output_max for rotation (rad per unit)


def _turn_back(current: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Axis-angle (base frame) of the rotation taking orientation `current` to `reference`."""
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, (reference @ current.T).reshape(-1))
    v = np.zeros(3)
    mujoco.mju_quat2Vel(v, q, 1.0)
    return v


class _Stepper:
    """The 4-DOF `step` over the robosuite env.

    robosuite's OSC_POSITION re-targets the orientation to wherever the hand is after
    every step ("achieved" goals), so the hand tilts freely: the Sawyer's rolled ~45
    degrees on the way down and missed the objects. Holding the whole reset orientation
    is too much (the Sawyer then stalls short of bin 1's far side), so the robot side of
    the 4-DOF interface runs OSC_POSE and only turns the gripper's axis back to its
    reset direction (pointing down) each step; yaw is left to the arm. Callers never
    see it.
    """

    def __init__(self, scene: PickPlaceScene):
        self._scene = scene

    def step(self, action: np.ndarray) -> Step:
        s = self._scene
        a = np.asarray(action, np.float64)
        rot = np.clip(_turn_back(s.eef_rotation(), s.hold_orientation) / ROT_PER_UNIT, -1, 1)
        s.rs_env.step(np.concatenate([a[:3], rot, a[3:4]]))
        return Step(s.observation(), s.success(), False)


def _make_env(robot: str):  # -> robosuite PickPlace subclass instance
    import logging

    from robosuite.controllers import load_composite_controller_config
    from robosuite.environments.manipulation.pick_place import PickPlace

    class AllObjectsPickPlace(PickPlace):
        # No translucent "target" objects in bin 2: robosuite's fixed object->bin hint
        # would show in every image and contradict the (object, bin) tasks.
        def _construct_visual_objects(self) -> None:
            self.visual_objects = []

        def _get_placement_initializer(self) -> None:
            # robosuite's sampler, with the objects kept PLACEMENT_MARGIN from bin 1's
            # walls (robosuite: 5 cm): the Panda's palm is ~20 cm wide along the finger
            # axis and landed on a wall top when grasping the 5 cm bread beside it.
            from robosuite.utils.placement_samplers import (
                SequentialCompositeSampler,
                UniformRandomSampler,
            )

            half = np.asarray(self.model.mujoco_arena.table_full_size[:2]) / 2
            hx, hy = half - PLACEMENT_MARGIN
            self.placement_initializer = SequentialCompositeSampler(name="ObjectSampler")
            self.placement_initializer.append_sampler(
                UniformRandomSampler(
                    name="CollisionObjectSampler", mujoco_objects=self.objects,
                    x_range=[-hx, hx], y_range=[-hy, hy], rotation=self.z_rotation,
                    rotation_axis="z", ensure_object_boundary_in_range=True,
                    ensure_valid_placement=True, reference_pos=self.bin1_pos,
                    z_offset=self.z_offset, rng=self.rng,
                )
            )  # fmt: skip

    # robosuite warns on every env about controller parts these arms lack (legs, base...)
    logging.getLogger("robosuite_logs").setLevel(logging.ERROR)
    cfg = load_composite_controller_config(controller="BASIC", robot=ROBOTS[robot].name)
    arm = cfg["body_parts"]["right"]
    rot = [ROT_PER_UNIT] * 3
    arm.update(
        type="OSC_POSE",
        output_max=[METRES_PER_UNIT] * 3 + rot,
        output_min=[-METRES_PER_UNIT] * 3 + [-r for r in rot],
        kp=ROBOTS[robot].kp,
    )
    return AllObjectsPickPlace(
        robots=ROBOTS[robot].name,
        controller_configs=cfg,
        has_renderer=False,
        has_offscreen_renderer=False,
        use_camera_obs=False,
        use_object_obs=False,
        reward_shaping=False,
        control_freq=20,
        horizon=100_000,
        ignore_done=True,
        hard_reset=False,
        initialization_noise=None,
        single_object_mode=0,
        # small yaw only: the 4-DOF action keeps the gripper's orientation fixed, so a
        # box turned 90 degrees could not be grasped across its narrow side
        z_rotation=(-np.pi / 12, np.pi / 12),
        seed=0,
    )


class PickPlaceScene:
    """One robot's pick-place env with the project's cameras; `task` picks the goal."""

    def __init__(
        self,
        robot: str = "panda",
        image_size: int = 112,
        depth_size: int = 64,
        task: str | None = None,
    ):
        if robot not in ROBOTS:
            raise ValueError(f"unknown robot {robot!r} (have {sorted(ROBOTS)})")
        self.robot = robot
        self.spec = ROBOTS[robot]
        self.task = task
        self.rs_env = _make_env(robot)
        self.rs_env.reset()
        self.model: mujoco.MjModel = self.rs_env.sim.model._model
        self.data: mujoco.MjData = self.rs_env.sim.data._data
        self.env = _Stepper(self)
        self.image_size, self.depth_size = image_size, depth_size
        self._ids()
        self._free_base_joint()
        self._gripper_group()
        self._mount_eye_in_hand()
        self.hold_orientation = self.eef_rotation()
        self.cam_id = pose_camera(self.model, THIRD_PERSON_SLOT, THIRD_PERSON)
        self.eih_id = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, EYE_IN_HAND)
        self._rgb = fast_renderer(self.model, image_size, image_size)
        self._depth = (
            fast_renderer(self.model, depth_size, depth_size, depth=True) if depth_size else None
        )
        mujoco.mj_forward(self.model, self.data)
        m_world = matrix_of(self.model, self.data, self.cam_id, image_size)
        self.camera_matrix = m_world @ self.base_to_world()

    def _ids(self) -> None:
        m, body = self.model, mujoco.mjtObj.mjOBJ_BODY
        self.base_id = mujoco.mj_name2id(m, body, "robot0_base")
        self.hand_id = mujoco.mj_name2id(m, body, "robot0_right_hand")
        self.eef_site = self.rs_env.robots[0].eef_site_id["right"]
        self.obj_ids = {n: self.rs_env.obj_body_id[n.capitalize()] for n in OBJECTS}
        grip = self.rs_env.robots[0].gripper["right"]
        # the two finger bodies: parents of the pad geoms robosuite names for the gripper
        pads = [grip.important_geoms["left_finger"][0], grip.important_geoms["right_finger"][0]]
        self.finger_ids = [
            int(m.geom_bodyid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, g)]) for g in pads
        ]

    def _free_base_joint(self) -> None:
        """Stop the base's collision geom from touching link 0: on the Sawyer that contact
        locks the shoulder pan joint j0 (the constraint force cancels its torque), and
        the arm then reaches sideways only by rolling the hand ~45 degrees."""
        gid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, "robot0_base_col")
        if gid >= 0:
            self.model.geom_contype[gid] = 0
            self.model.geom_conaffinity[gid] = 0

    # ---- frames -------------------------------------------------------------------
    def base_to_world(self) -> np.ndarray:
        """4x4 transform of base-frame points to world points (the base does not move)."""
        t = np.eye(4)
        t[:3, :3] = self.data.xmat[self.base_id].reshape(3, 3)
        t[:3, 3] = self.data.xpos[self.base_id]
        return t

    def to_base(self, p_world: np.ndarray) -> np.ndarray:
        r = self.data.xmat[self.base_id].reshape(3, 3)
        return (np.asarray(p_world, float) - self.data.xpos[self.base_id]) @ r

    # ---- episode --------------------------------------------------------------------
    def reset(self, seed: int) -> np.ndarray:
        """Variation `seed`: object placement from robosuite's samplers, reseeded."""
        rng = np.random.default_rng(seed)
        self.rs_env.rng = rng
        for sampler in self.rs_env.placement_initializer.samplers.values():
            sampler.rng = rng
        for _ in range(MAX_REDRAWS):
            self.rs_env.reset()
            mujoco.mj_forward(self.model, self.data)
            if self._graspable_placement():
                break
        self.hold_orientation = self.eef_rotation()
        return self.observation()

    def eef_rotation(self) -> np.ndarray:
        """Orientation of the grip site in the base frame (3x3)."""
        r_base = self.data.xmat[self.base_id].reshape(3, 3)
        return r_base.T @ self.data.site_xmat[self.eef_site].reshape(3, 3)

    def _graspable_placement(self) -> bool:
        xy = np.array([self.object_position(o)[:2] for o in OBJECTS])
        gap = np.abs(xy[:, None, :] - xy[None, :, :])
        close = (gap[..., 0] < HAND_FOOTPRINT[0]) & (gap[..., 1] < HAND_FOOTPRINT[1])
        return not close[~np.eye(len(OBJECTS), dtype=bool)].any()

    # ---- the Scene interface (awda.families.scene) ----------------------------------
    family = "pick-place"
    action_scale = METRES_PER_UNIT

    def step(self, action: np.ndarray) -> Step:
        return self.env.step(action)

    def observed(self, obs: np.ndarray) -> Observed:
        return Observed(float(obs[3]), np.asarray(obs[4:7], float))

    def physics_state(self) -> PhysicsState:
        return physics.snapshot(self.data)

    def restore(self, state: PhysicsState) -> None:
        physics.restore(self.model, self.data, state)

    def observation(self) -> np.ndarray:
        """[tcp xyz, gripper opening, target object xyz] (base frame; zeros for the
        object while no task is set), read through `observed`."""
        obj = np.zeros(3)
        if self.task is not None:
            obj = self.object_position(parse_task(self.task)[0])
        return np.concatenate([self.tcp(), [self.gripper_opening()], obj])

    def tcp(self) -> np.ndarray:
        """Tool centre point (robosuite's grip site between the fingertips), base frame."""
        return self.to_base(self.data.site_xpos[self.eef_site])

    def hand(self) -> np.ndarray:
        return self.to_base(self.data.xpos[self.hand_id])

    def gripper_opening(self) -> float:
        """Finger separation mapped to [0, 1]: 1 fully open, 0 closed on nothing."""
        a, b = self.finger_ids
        gap = float(np.linalg.norm(self.data.xpos[a] - self.data.xpos[b]))
        s = (gap - self.spec.closed_gap) / (self.spec.open_gap - self.spec.closed_gap)
        return float(np.clip(s, 0.0, 1.0))

    def object_position(self, name: str) -> np.ndarray:
        return self.to_base(self.data.xpos[self.obj_ids[name]])

    def object_extent(self, name: str) -> tuple[float, float]:
        """(height of the top above the centre, of the bottom below it), metres."""
        obj = self.rs_env.objects[OBJECTS.index(name)]
        return float(obj.top_offset[2]), float(-obj.bottom_offset[2])

    def bin_centre(self, index: int) -> np.ndarray:
        """Centre of target section `index` at the bin floor, base frame."""
        return self.to_base(self.rs_env.target_bin_placements[index])

    def in_bin(self, name: str, index: int) -> bool:
        """robosuite's test: object centre inside section `index` of bin 2 (and not held)."""
        world = self.data.xpos[self.obj_ids[name]]
        tcp = self.data.site_xpos[self.eef_site]
        released = float(np.linalg.norm(tcp - world)) > RELEASE_DISTANCE
        return bool(not self.rs_env.not_in_bin(world, index) and released)

    def success(self) -> bool:
        if self.task is None:
            return False
        obj, index = parse_task(self.task)
        return self.in_bin(obj, index)

    # ---- cameras --------------------------------------------------------------------
    def rgb(self) -> np.ndarray:
        """Third-person RGB: uint8 [H, W, 3], upright, row 0 at the top."""
        return render(self._rgb, self.data, self.cam_id, self._with_gripper)

    def _mount_eye_in_hand(self) -> None:
        """Re-mount the wrist camera EYE_IN_HAND_HEIGHT straight above the tool centre
        point, looking straight down. robosuite's Panda camera sits 3.7 cm off-centre,
        tilted 7 degrees, so an object right under the fingers images 17 px off centre
        and the runtime's nearest-the-centre rule picked a bin wall (as tall as the can)
        instead. The hand keeps its reset orientation (`_Stepper`), so the mount is exact.
        """
        m, d = self.model, self.data
        mujoco.mj_forward(m, d)
        cid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, EYE_IN_HAND)
        body = int(m.cam_bodyid[cid])
        r_body = d.xmat[body].reshape(3, 3)
        x_now = d.cam_xmat[cid].reshape(3, 3)[:, 0]
        x = np.array([x_now[0], x_now[1], 0.0]) / np.linalg.norm(x_now[:2])
        z = np.array([0.0, 0.0, 1.0])  # MuJoCo cameras look along -z: straight down
        r_cam = np.stack([x, np.cross(z, x), z], axis=1)
        p_cam = d.site_xpos[self.eef_site] + [0.0, 0.0, EYE_IN_HAND_HEIGHT]
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, (r_body.T @ r_cam).reshape(-1))
        m.cam_pos[cid] = r_body.T @ (p_cam - d.xpos[body])
        m.cam_quat[cid] = quat
        m.cam_fovy[cid] = EYE_IN_HAND_FOVY
        mujoco.mj_forward(m, d)

    def _below_hand(self, body: int) -> bool:
        """Whether `body` is the hand or hangs from it (fingers, pads, camera mount)."""
        while body > 0:
            if body == self.hand_id:
                return True
            body = int(self.model.body_parentid[body])
        return False

    def _gripper_group(self) -> None:
        """Move the gripper's visible geoms to their own render group, so the depth
        camera can leave them out while the third-person camera shows them."""
        self._with_gripper, self._no_gripper = mujoco.MjvOption(), mujoco.MjvOption()
        shown = np.flatnonzero(self._with_gripper.geomgroup)  # MuJoCo's default: 0, 1, 2
        m = self.model
        for gid in range(m.ngeom):
            if self._below_hand(int(m.geom_bodyid[gid])) and m.geom_group[gid] in shown:
                m.geom_group[gid] = GRIPPER_GROUP
        self._with_gripper.geomgroup[GRIPPER_GROUP] = 1
        self._no_gripper.geomgroup[GRIPPER_GROUP] = 0
        for opt in (self._with_gripper, self._no_gripper):
            opt.sitegroup[:] = 0  # robosuite's grip-site markers are no part of the scene

    def depth(self) -> DepthView:
        """Eye-in-hand metric z-depth with its pose (OpenCV axes) in the base frame.

        The gripper is masked out (rendered invisible), as a real robot self-filters its
        own fingers from its wrist camera: the Panda's fingertips hang ~1 cm below the
        tool centre point, in view, and the runtime's localiser took them for an object.
        """
        if self._depth is None:
            raise RuntimeError("scene was created without a depth renderer (depth_size=0)")
        d = render(self._depth, self.data, self.eih_id, self._no_gripper).astype(np.float32)
        pos, rot = cam.opencv_pose(self.data.cam_xpos[self.eih_id], self.data.cam_xmat[self.eih_id])
        r_base = self.data.xmat[self.base_id].reshape(3, 3)
        fovy = float(self.model.cam_fovy[self.eih_id])
        intr = cam.opencv_intrinsics(fovy, self.depth_size, self.depth_size)
        return DepthView(d, self.to_base(pos), r_base.T @ rot, intr)

    def close(self) -> None:
        for r in (self._rgb, self._depth):
            if r is not None:
                r.close()
        self._rgb = self._depth = None
        self.rs_env.close()

    def __enter__(self) -> PickPlaceScene:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
