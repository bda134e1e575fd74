"""Where each variation's object and goal start: privileged labels for training only.

A family that can say (its `Family.scene_points`; Meta-World by env resets, ~25 ms per
variation) records them beside the data; training uses them to supervise how far the
object and the goal moved between the demo's scene and the target's. The file
`ROOT/scene_points.json` maps "task/seed" to [object xyz, goal xyz]; it is written
atomically and extended when new trajectories appear.

A family that can also say where every object of its scene starts (its
`Family.object_points`: pick-place's four, in a fixed order) records those in
`ROOT/object_points.json` ("task/seed" -> [K, 3]), the labels of the per-kind object
heatmaps (`model.object_maps`). Every function takes the kind, "scene" or "objects".
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np

FILE = "scene_points.json"
FILES = {"scene": FILE, "objects": "object_points.json"}


def key(task: str, seed: int) -> str:
    """The file's key of one variation."""
    return f"{task}/{seed}"


def read(root: str | Path, kind: str = "scene") -> dict[str, np.ndarray]:
    """ "task/seed" -> [2, 3] (object, goal), or [K, 3] for "objects"; empty when there is
    no file."""
    path = Path(root) / FILES[kind]
    if not path.exists():
        return {}
    try:
        raw = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise ValueError(f"{path}: unreadable ({e}); delete it to recompute") from e
    rows = 2 if kind == "scene" else -1
    return {k: np.asarray(v, np.float32).reshape(rows, 3) for k, v in raw.items()}


def write(root: str | Path, points: dict[str, np.ndarray], kind: str = "scene") -> None:
    """Replace the kind's file with `points`, atomically."""
    root = Path(root)
    body = json.dumps({k: np.round(v, 6).tolist() for k, v in sorted(points.items())})
    fd, tmp = tempfile.mkstemp(dir=root, prefix=".tmp-", suffix=".json")
    with os.fdopen(fd, "w") as f:
        f.write(body)
    os.replace(tmp, root / FILES[kind])


def measure(task: str, seeds: list[int], kind: str = "scene") -> dict[str, np.ndarray]:
    """ "task/seed" -> the kind's points for `task`'s variations, measured by its family;
    empty where no family records them for it."""
    from awda.families import registry

    try:
        family = registry.of_task(task)
    except KeyError:  # synthetic test data: no simulator to ask
        return {}
    measurer = family.scene_points if kind == "scene" else family.object_points
    if measurer is None:
        return {}
    return {key(task, s): p for s, p in measurer(task, seeds).items()}


def ensure(
    root: str | Path, variations: dict[str, set[int]], kind: str = "scene"
) -> dict[str, np.ndarray]:
    """The points of every (task, seeds) in `variations`, measuring and saving the missing
    ones that the task's family can measure (others keep only what the file holds)."""
    root = Path(root)
    points = read(root, kind)
    missing = {
        t: sorted(s for s in seeds if key(t, s) not in points) for t, seeds in variations.items()
    }
    new: dict[str, np.ndarray] = {}
    for task, seeds in sorted(missing.items()):
        if seeds:
            new.update(measure(task, seeds, kind))
    if new:
        points.update(new)
        write(root, points, kind)
    return points
