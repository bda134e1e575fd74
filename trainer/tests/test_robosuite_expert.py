"""The scripted pick-place expert succeeds for both robots, and mining sees its grasp."""

from __future__ import annotations

import numpy as np
import pytest
from optional import needs_robosuite

needs_robosuite()


@pytest.mark.parametrize("robot", ["panda", "sawyer"])
def test_expert_places_the_object_in_the_target_bin(robot: str) -> None:
    from awda.data import rollout
    from awda.data.mining import MiningParams, mine_object_in_gripper
    from awda.families.pick_place.expert import PickPlaceExpert
    from awda.families.pick_place.scene import PickPlaceScene

    task = "pp-bread-bin1"
    with PickPlaceScene(robot, image_size=64, depth_size=0, task=task) as scene:
        rec = rollout.run(scene, 1005, PickPlaceExpert(task))
        assert any(rec.success), f"{robot} failed {task}"
        assert scene.in_bin("bread", 1) and not scene.in_bin("bread", 0)
        arrays = rec.arrays()
    # openings: 1 open; the bread holds the jaws well above "closed on nothing" (0)
    attr = mine_object_in_gripper(
        arrays["gripper"], arrays["action"], MiningParams(closed_on_nothing=0.1)
    )
    on = np.flatnonzero(attr)
    assert on.size > 10
    lift = arrays["tcp"][on[0] : on[-1] + 1, 2]
    assert lift.max() - arrays["tcp"][on[0], 2] > 0.1  # carried up while labelled


def test_panda_approach_clears_the_cereal_box() -> None:
    """Variation 1 puts the bread beside the 15 cm cereal box: an approach lower than
    `travel_height` knocked the box onto the bread and the fingers landed on it."""
    from awda.data import rollout
    from awda.families.pick_place.expert import ROBOT_PARAMS, PickPlaceExpert
    from awda.families.pick_place.scene import PickPlaceScene

    task = "pp-bread-bin0"
    with PickPlaceScene("panda", image_size=32, depth_size=0, task=task) as scene:
        rec = rollout.run(scene, 1, PickPlaceExpert(task, ROBOT_PARAMS["panda"]))
        assert any(rec.success)
