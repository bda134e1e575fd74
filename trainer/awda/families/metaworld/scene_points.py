"""Where a Meta-World variation's object and goal start (privileged labels, training and
the shift-demo bound only).

A variation is fixed by its seed, so the start positions (obs[4:7] and obs[36:39] of the
goal-observable env) are one reset away, ~25 ms each. A reset's own observation can be
stale, though: six tasks (dial-turn, drawer-open, faucet-open, lever-pull, window-close,
window-open) read their object from sites that only the next forward pass updates, off by
up to 20 cm (measured over three variations of every task). So the kinematics run first.
"""

from __future__ import annotations

import numpy as np

OBJECT, GOAL = slice(4, 7), slice(36, 39)


def settled(env) -> np.ndarray:  # noqa: ANN001 - a Meta-World env
    """[2, 3] (object, goal) of the env's current state, read after a forward pass."""
    import mujoco

    u = env.unwrapped
    mujoco.mj_forward(u.model, u.data)
    obs = u._get_obs()
    return np.stack((obs[OBJECT], obs[GOAL])).astype(np.float32)


def scene_objects(scene) -> np.ndarray:  # noqa: ANN001 - the family's Scene
    """[2, 3] (object, goal) of a Meta-World scene's current variation."""
    return settled(scene.env)


def measure(task: str, seeds: list[int]) -> dict[int, np.ndarray]:
    """Seed -> [2, 3] (object, goal) for each variation of `task`."""
    from awda.families.metaworld.scene import make_env, reset_variation

    env = make_env(task, seeds[0])
    try:
        out = {}
        for seed in seeds:
            reset_variation(env, seed)
            out[seed] = settled(env)
        return out
    finally:
        env.close()
