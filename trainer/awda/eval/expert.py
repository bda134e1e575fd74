"""The scripted expert in the episode's own variation: the oracle's target and the
reference that failure reasons are measured against. Rendering-free (state only)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from awda.sim.env import Scene


@dataclass(frozen=True)
class Reference:
    """The expert's trajectory in one variation, with its mined attribute."""

    tcp: np.ndarray  # [S, 3]
    attributes: np.ndarray  # [S, 1] uint8
    success: bool
    object_start: np.ndarray  # [3] first object position (obs[4:7])

    @property
    def num_steps(self) -> int:
        return int(self.tcp.shape[0])

    @property
    def grasps(self) -> bool:
        return bool(self.attributes.any())

    def interaction_point(self) -> np.ndarray:
        """First grasp point when the expert grasps, else its final tcp (DESIGN.md)."""
        on = np.flatnonzero(self.attributes[:, 0])
        return self.tcp[on[0] if len(on) else -1]


def expert_reference(scene: Scene, task: str, seed: int, steps_after_success: int = 5) -> Reference:
    """Roll the task's scripted expert in variation `seed`; stop a few steps after success."""
    from awda.families.pick_place.tasks import is_pick_place

    if is_pick_place(task):  # the robosuite pick-place family has its own expert
        from awda.eval.robosuite_reference import pick_place_reference

        return pick_place_reference(scene, task, seed, steps_after_success)
    from metaworld.policies import ENV_POLICY_MAP

    from awda.data import rollout
    from awda.data.config import load_config
    from awda.data.mining import mine_object_in_gripper

    policy = ENV_POLICY_MAP[task]()
    obs0 = scene.reset(seed)
    ctrl = lambda obs, _s: policy.get_action(obs)  # noqa: E731
    rec = rollout.run_expert(scene, seed, ctrl, steps_after_success)
    arrays = rec.arrays()
    attr = mine_object_in_gripper(arrays["gripper"], arrays["action"], load_config().mining)
    return Reference(
        tcp=arrays["tcp"].astype(np.float64),
        attributes=attr[:, None].astype(np.uint8),
        success=bool(arrays["success"].any()),
        object_start=np.asarray(obs0[4:7], float),
    )
