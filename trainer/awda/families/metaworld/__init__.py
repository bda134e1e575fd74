"""The Meta-World family: 45 training tasks, 5 held out, one simulated Sawyer."""

from __future__ import annotations

import numpy as np

from awda.families.family import REPO, Family
from awda.families.metaworld.expert import make_expert
from awda.families.metaworld.tasks import ALL_TASKS, HELDOUT_TASKS, TRAIN_PROBE_TASKS, TRAIN_TASKS
from awda.families.scene import Scene

EASY = ("button-press-v3", "pick-place-wall-v3")
HARD = ("window-open-v3", "door-unlock-v3")


def make_scene(robot: str, task: str, image_size: int, depth_size: int) -> Scene:
    from awda.families.metaworld.scene import Scene as MetaWorldScene

    return MetaWorldScene(task, image_size=image_size, depth_size=depth_size)


def scene_points(task: str, seeds: list[int]) -> dict[int, np.ndarray]:
    from awda.families.metaworld.scene_points import measure

    return measure(task, seeds)


def scene_objects(scene: Scene) -> np.ndarray:
    from awda.families.metaworld.scene_points import scene_objects as read

    return read(scene)


def ts_box(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    from awda.families.metaworld.workspace import reachable_box

    u = scene.env.unwrapped  # type: ignore[attr-defined]  # the Meta-World scene's env
    return reachable_box(u.mocap_low, u.mocap_high)


FAMILY = Family(
    name="metaworld",
    command="metaworld",
    help="generate Meta-World expert / TS trajectories",
    tasks=ALL_TASKS,
    heldout=HELDOUT_TASKS,
    robots=("sawyer",),
    executor="sawyer",
    make_scene=make_scene,
    expert=make_expert,
    ts_box=ts_box,
    data_config=REPO / "configs" / "data" / "metaworld.yaml",
    profile=REPO / "profiles" / "metaworld-sawyer.toml",
    report_groups={
        "easy": EASY,
        "hard": HARD,
        "all": EASY + HARD,
        "sweep-into": ("sweep-into-v3",),
        "train-probe": TRAIN_PROBE_TASKS,  # new variations of training tasks, not held out
    },
    # docs/METHOD.md's table (Meta-World v2, mujoco-py): AWDA Full-1 / T-OSIL / OSVI-WM
    paper={
        "easy": {"awda_full1": 0.66, "t_osil": 0.50, "later_best": 0.96},
        "hard": {"awda_full1": 0.30, "t_osil": 0.07, "later_best": 0.715},
        "all": {"awda_full1": 0.48, "t_osil": 0.28, "later_best": 0.838},
    },
    caveat=(
        "all",
        "Paper numbers: Meta-World v2 (mujoco-py), 20 episodes per task per snapshot, "
        "standard errors over snapshots. Ours: Meta-World v3 (mujoco 3.3.0).",
    ),
    named_sets={
        "heldout": HELDOUT_TASKS,
        "train-probe": TRAIN_PROBE_TASKS,
        "train": TRAIN_TASKS,  # the 45 (oracle ceiling; a model is shown val demos)
        "all": ALL_TASKS,  # the 50 v3 tasks
    },
    task_suffix="-v3",
    scene_points=scene_points,
    scene_objects=scene_objects,
)
