"""The scripted expert in the episode's own variation: the oracle's target and the
reference that failure reasons are measured against. Rendering-free (state only)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from awda.families.scene import Scene


@dataclass(frozen=True)
class Reference:
    """The expert's trajectory in one variation, with its mined attributes."""

    tcp: np.ndarray  # [S, 3]
    attributes: np.ndarray  # [S, k] uint8; column 0 "object in gripper"
    success: bool
    object_start: np.ndarray  # [3] the task's object at the start (`Scene.observed`)

    @property
    def num_steps(self) -> int:
        return int(self.tcp.shape[0])

    @property
    def grasps(self) -> bool:
        return bool(self.attributes[:, 0].any())

    def interaction_point(self) -> np.ndarray:
        """First grasp point when the expert grasps, else its final tcp (docs/DESIGN.md)."""
        on = np.flatnonzero(self.attributes[:, 0])
        return self.tcp[on[0] if len(on) else -1]


def expert_reference(scene: Scene, task: str, seed: int, steps_after_success: int = 5) -> Reference:
    """Roll the task's scripted expert in variation `seed`; stop a few steps after success.
    Its attributes (`EXECUTOR_ATTRIBUTES`) are mined with the family's `cpu` data preset."""
    from awda.data import rollout
    from awda.data.config import load_config
    from awda.data.mining import mine_executor_attributes
    from awda.families import registry

    family = registry.of_task(task)
    scene.task = task
    obs0 = scene.reset(seed)
    ctrl = family.expert(task, scene.robot)
    rec = rollout.run_expert(scene, seed, ctrl, steps_after_success)
    arrays = rec.arrays()
    mining = load_config(family.data_config, "cpu").mining
    attr = mine_executor_attributes(
        arrays["gripper"], arrays["action"], mining, arrays["object"], arrays["tcp"]
    )
    return Reference(
        tcp=arrays["tcp"].astype(np.float64),
        attributes=attr.astype(np.uint8),
        success=bool(arrays["success"].any()),
        object_start=scene.observed(obs0).object,
    )
