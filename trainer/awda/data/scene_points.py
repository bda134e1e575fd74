"""Where each variation's object and goal start: privileged labels for training only.

A Meta-World variation is fixed by its seed, so the manipulated object's and the goal's
start positions (obs[4:7] and obs[36:39] of the goal-observable env) are one reset away;
recording them beside the data costs ~25 ms per trajectory. Training uses them to supervise
how far the object and the goal moved between the demo's scene and the target's.
The file `ROOT/scene_points.json` maps "task/seed" to [object xyz, goal xyz]; it is
written atomically and extended when new trajectories appear.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np

FILE = "scene_points.json"
OBJECT, GOAL = slice(4, 7), slice(36, 39)


def key(task: str, seed: int) -> str:
    """The file's key of one variation."""
    return f"{task}/{seed}"


def read(root: str | Path) -> dict[str, np.ndarray]:
    """ "task/seed" -> [2, 3] (object, goal); empty when there is no file."""
    path = Path(root) / FILE
    if not path.exists():
        return {}
    try:
        raw = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise ValueError(f"{path}: unreadable ({e}); delete it to recompute") from e
    return {k: np.asarray(v, np.float32).reshape(2, 3) for k, v in raw.items()}


def write(root: str | Path, points: dict[str, np.ndarray]) -> None:
    """Replace the file with `points`, atomically."""
    root = Path(root)
    body = json.dumps({k: np.round(v, 6).tolist() for k, v in sorted(points.items())})
    fd, tmp = tempfile.mkstemp(dir=root, prefix=".tmp-", suffix=".json")
    with os.fdopen(fd, "w") as f:
        f.write(body)
    os.replace(tmp, root / FILE)


def settled(env) -> np.ndarray:  # noqa: ANN001 - a Meta-World env
    """[2, 3] (object, goal) of the env's current state. A reset's own observation can be
    stale: six tasks (dial-turn, drawer-open, faucet-open, lever-pull, window-close,
    window-open) read their object from sites that are only updated by the next forward
    pass, off by up to 20 cm (measured). So run the kinematics, then read."""
    import mujoco

    u = env.unwrapped
    mujoco.mj_forward(u.model, u.data)
    obs = u._get_obs()
    return np.stack((obs[OBJECT], obs[GOAL])).astype(np.float32)


def measure(task: str, seeds: list[int]) -> dict[str, np.ndarray]:
    """Reset `task` to each seed and read where its object and goal start."""
    from awda.sim.env import make_env, reset_variation

    env = make_env(task, seeds[0])
    try:
        out = {}
        for seed in seeds:
            reset_variation(env, seed)
            out[key(task, seed)] = settled(env)
        return out
    finally:
        env.close()


def measurable(task: str) -> bool:
    """A Meta-World task, whose variations a reset reproduces."""
    from metaworld.env_dict import ALL_V3_ENVIRONMENTS_GOAL_OBSERVABLE as envs

    return f"{task}-goal-observable" in envs


def ensure(root: str | Path, variations: dict[str, set[int]]) -> dict[str, np.ndarray]:
    """The points of every (task, seeds) in `variations`, measuring and saving missing ones
    of Meta-World tasks (others keep only what the file holds)."""
    root = Path(root)
    points = read(root)
    missing = {
        t: sorted(s for s in seeds if key(t, s) not in points)
        for t, seeds in variations.items()
        if measurable(t)
    }
    missing = {t: s for t, s in missing.items() if s}
    for task, seeds in sorted(missing.items()):
        points.update(measure(task, seeds))
    if missing:
        write(root, points)
    return points
