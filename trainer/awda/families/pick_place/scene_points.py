"""Where a pick-place variation's object and goal start (privileged labels, training and
the shift-demo bound only).

A variation is fixed by its seed: robosuite's samplers are reseeded, and the placement
does not depend on the robot (both stand at the same base pose, so their base frames
are one frame). The object is the task's; the goal is its target section's centre on
bin 2's floor (`measure_objects`: every object's centre instead). One scene per process
serves every task (the family shares its scene).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from awda.families.pick_place.tasks import OBJECTS, parse_task

if TYPE_CHECKING:
    from awda.families.pick_place.scene import PickPlaceScene

_SCENE: list[PickPlaceScene] = []  # the process's measuring scene, built on first use


def scene_objects(scene: PickPlaceScene) -> np.ndarray:
    """[2, 3] (object, goal) of a scene's current variation, base frame."""
    obj, section = parse_task(scene.task)
    return np.stack((scene.object_position(obj), scene.bin_centre(section))).astype(np.float32)


def all_objects(scene: PickPlaceScene) -> np.ndarray:
    """[4, 3] every object's centre (OBJECTS' order), base frame."""
    return np.stack([scene.object_position(o) for o in OBJECTS]).astype(np.float32)


def _scene(task: str) -> PickPlaceScene:
    """The process's measuring scene, set to `task`."""
    from awda.families.pick_place.scene import PickPlaceScene

    parse_task(task)  # a clear error before a scene is built
    if not _SCENE:  # no renderer is used: the smallest image, no depth camera
        _SCENE.append(PickPlaceScene("panda", image_size=8, depth_size=0, task=task))
    _SCENE[0].task = task
    return _SCENE[0]


def _each(
    task: str, seeds: list[int], read: Callable[[PickPlaceScene], np.ndarray]
) -> dict[int, np.ndarray]:
    """Seed -> `read(scene)` after resetting the measuring scene to each variation."""
    scene = _scene(task)
    out = {}
    for seed in seeds:
        scene.reset(seed)
        out[seed] = read(scene)
    return out


def measure(task: str, seeds: list[int]) -> dict[int, np.ndarray]:
    """Seed -> [2, 3] (object, goal) for each variation of `task`."""
    return _each(task, seeds, scene_objects)


def measure_objects(task: str, seeds: list[int]) -> dict[int, np.ndarray]:
    """Seed -> [4, 3] (every object, OBJECTS' order) for each variation of `task`."""
    return _each(task, seeds, all_objects)
