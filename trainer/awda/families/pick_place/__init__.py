"""The pick-place family: robosuite's bins scene, Sawyer demonstrations, Panda execution.

Sixteen tasks (object, bin), two held out; a data root holds one folder per robot.
Nothing here imports robosuite until a scene is built.
"""

from __future__ import annotations

import numpy as np

from awda.families.family import REPO, Family
from awda.families.pick_place.tasks import PP_HELDOUT_TASKS, PP_TASKS
from awda.families.scene import Controller, Scene

ROBOTS: tuple[str, ...] = ("sawyer", "panda")
# TS targets (tool centre point, base frame): over both bins, from just above the bin
# floors (z -0.11) to the carrying height; every point is within both arms' reach.
TS_LOW = (0.47, -0.38, -0.05)
TS_HIGH = (0.73, 0.50, 0.20)


def make_scene(robot: str, task: str, image_size: int, depth_size: int) -> Scene:
    from awda.families.pick_place.scene import PickPlaceScene

    return PickPlaceScene(robot, image_size=image_size, depth_size=depth_size, task=task)


def make_expert(task: str, robot: str) -> Controller:
    from awda.families.pick_place.expert import ROBOT_PARAMS, PickPlaceExpert

    return PickPlaceExpert(task, ROBOT_PARAMS[robot])


def scene_points(task: str, seeds: list[int]) -> dict[int, np.ndarray]:
    from awda.families.pick_place.scene_points import measure

    return measure(task, seeds)


def object_points(task: str, seeds: list[int]) -> dict[int, np.ndarray]:
    from awda.families.pick_place.scene_points import measure_objects

    return measure_objects(task, seeds)


def scene_objects(scene: Scene) -> np.ndarray:
    from awda.families.pick_place.scene_points import scene_objects as read

    return read(scene)  # type: ignore[arg-type] - the family's own scene


def ts_box(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    return np.array(TS_LOW), np.array(TS_HIGH)


FAMILY = Family(
    name="pick-place",
    command="robosuite",
    help="generate robosuite pick-place trajectories",
    tasks=PP_TASKS,
    heldout=PP_HELDOUT_TASKS,
    robots=ROBOTS,
    executor="panda",
    make_scene=make_scene,
    expert=make_expert,
    ts_box=ts_box,
    data_config=REPO / "configs" / "data" / "robosuite.yaml",
    profile=REPO / "profiles" / "robosuite-panda.toml",
    report_groups={"pick-place": PP_HELDOUT_TASKS},
    # the held-out pair (Sawyer demos, Panda execution); the later OSVI-WM has no number
    paper={"pick-place": {"awda_full1": 1.00, "t_osil": 0.10}},
    caveat=(
        "pick-place",
        "Pick-place: the paper's T-OSIL benchmark scenes; ours are robosuite 1.5.2's bins "
        "scene (mujoco 3.3.0), Sawyer demos, Panda execution through awda-run.",
    ),
    shares_scene=True,  # one env serves all 16 tasks: a task only changes the goal
    ts_key=lambda robot, task: f"{robot}/{task}",
    packages=("robosuite",),
    default_workers=1,
    scene_points=scene_points,  # in the base frame both robots share
    object_points=object_points,
    scene_objects=scene_objects,
)
