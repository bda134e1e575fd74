"""The pick-place family's expert reference for `awda eval`: the scripted expert in the
episode's own placement (the oracle's target, the yardstick of failure reasons)."""

from __future__ import annotations

import numpy as np

from awda.eval.expert import Reference
from awda.families.pick_place.scene import PickPlaceScene


def pick_place_reference(
    scene: PickPlaceScene, task: str, seed: int, steps_after_success: int = 5
) -> Reference:
    """Roll `PickPlaceExpert` in placement `seed` on the scene's robot; stop after success."""
    from awda.data import rollout
    from awda.data.config import load_config
    from awda.data.mining import mine_object_in_gripper
    from awda.data.robosuite_cli import DEFAULT_CONFIG
    from awda.families.pick_place.expert import ROBOT_PARAMS, PickPlaceExpert

    scene.task = task
    obs0 = scene.reset(seed)
    expert = PickPlaceExpert(task, ROBOT_PARAMS[scene.robot])
    rec = rollout.run_expert(scene, seed, expert, steps_after_success)
    arrays = rec.arrays()
    mining = load_config(DEFAULT_CONFIG, "cpu").mining
    attr = mine_object_in_gripper(arrays["gripper"], arrays["action"], mining)
    return Reference(
        tcp=arrays["tcp"].astype(np.float64),
        attributes=attr[:, None].astype(np.uint8),
        success=bool(arrays["success"].any()),
        object_start=np.asarray(obs0[4:7], float),
    )
