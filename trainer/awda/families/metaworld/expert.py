"""Meta-World's scripted experts as rollout controllers."""

from __future__ import annotations

import numpy as np

from awda.families.scene import Scene


class MetaWorldExpert:
    """The task's `metaworld.policies` expert; it reads the goal from the observation."""

    def __init__(self, task: str) -> None:
        from metaworld.policies import ENV_POLICY_MAP

        self.policy = ENV_POLICY_MAP[task]()
        self.name = type(self.policy).__name__  # recorded in each trajectory's provenance

    def __call__(self, obs: np.ndarray, scene: Scene) -> np.ndarray:
        return self.policy.get_action(obs)


def make_expert(task: str, robot: str) -> MetaWorldExpert:
    return MetaWorldExpert(task)
