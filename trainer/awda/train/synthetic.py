"""A tiny renderer-free data set for tests and CI: dots on a table, seen by a pinhole camera.

Each task moves the end-effector from its start to a coloured object and then by a
task-specific offset, grasping on even-numbered tasks. Frames are drawn with numpy, so a
training run can prove that it learns without MuJoCo. Never used for real models.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from awda.data import scene_points
from awda.data.storage import ATTRIBUTE_NAMES, Trajectory, save_trajectory

OFFSETS = np.array([[0.15, 0.0, 0.15], [-0.15, 0.1, 0.1], [0.0, 0.2, 0.2], [0.1, -0.1, 0.25]])


def look_at_camera(eye: np.ndarray, target: np.ndarray, fovy_deg: float = 50.0) -> np.ndarray:
    """M (4x4) of a pinhole camera at `eye` looking at `target`, z up (DESIGN.md's M)."""
    fwd = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    f = 1.0 / np.tan(np.radians(fovy_deg) / 2)
    m = np.eye(4)
    for row, (axis, scale) in enumerate(((right, f), (up, f), (fwd, 1.0))):
        m[row, :3] = scale * axis
        m[row, 3] = -scale * axis @ eye
    return m


CAMERA = look_at_camera(np.array([0.0, -0.1, 0.8]), np.array([0.0, 0.65, 0.05]))


def _render(tcp: np.ndarray, obj: np.ndarray, colour: np.ndarray, size: int) -> np.ndarray:
    img = np.full((size, size, 3), 90, np.uint8)
    cols, rows = np.meshgrid(np.arange(size), np.arange(size))
    u, v = (2 * cols + 1) / size - 1, 1 - (2 * rows + 1) / size  # pixel centres (DESIGN.md)
    for point, col, radius in ((obj, colour, 0.09), (tcp, np.array([255, 255, 255]), 0.06)):
        p = CAMERA @ np.append(point, 1.0)
        mask = (u - p[0] / p[2]) ** 2 + (v - p[1] / p[2]) ** 2 < radius**2
        img[mask] = col
    return img


def scene_start(task: int, seed: int) -> np.ndarray:
    """[2, 3] (object, goal) where variation `seed` of `task` starts (its privileged labels)."""
    rng = np.random.default_rng([task, seed])
    rng.uniform(size=3)  # the start tcp, drawn first in make_trajectory
    obj = rng.uniform([-0.2, 0.55, 0.02], [0.2, 0.8, 0.02])
    return np.stack((obj, obj + OFFSETS[task % len(OFFSETS)])).astype(np.float32)


def make_trajectory(
    task: int, seed: int, split: str, size: int = 48, frames: int = 11, origin: str = "expert"
) -> Trajectory:
    """One synthetic trajectory of task `task` (0..3) in scene variation `seed`."""
    rng = np.random.default_rng([task, seed])
    start = rng.uniform([-0.2, 0.45, 0.15], [0.2, 0.6, 0.3])
    obj = rng.uniform([-0.2, 0.55, 0.02], [0.2, 0.8, 0.02])
    colour = rng.integers(60, 256, 3)
    if origin == "synth":  # a self-paired random reach, gripper open
        path = [start, rng.uniform([-0.3, 0.4, 0.05], [0.25, 0.9, 0.3])]
    else:
        path = [start, obj, obj + OFFSETS[task % len(OFFSETS)]]
    steps = 20
    tcp = np.concatenate(
        [np.linspace(a, b, steps, endpoint=False) for a, b in zip(path, path[1:], strict=False)]
        + [path[-1][None]]
    ).astype(np.float32)
    s = len(tcp)
    attr = np.zeros((s, len(ATTRIBUTE_NAMES)), np.uint8)
    if origin == "expert" and task % 2 == 0:
        attr[steps:] = 1  # holding the object, so the hand is closed too
    frame_steps = np.round(np.linspace(0, s - 1, frames)).astype(np.int32)
    obj_at = [tcp[t] if attr[t, 0] else obj for t in frame_steps]  # carried once grasped
    imgs = np.stack(
        [_render(tcp[t], o, colour, size) for t, o in zip(frame_steps, obj_at, strict=True)]
    )
    action = np.zeros((s, 4), np.float32)
    action[:-1, :3] = np.clip((tcp[1:] - tcp[:-1]) * 100, -1, 1)
    action[:, 3] = np.where(attr[:, 0], 1.0, -1.0)
    action[-1] = action[-2]
    return Trajectory(
        task=f"synthetic-{task}-v0",
        seed=seed,
        origin=origin,
        split=split,
        frames=imgs,
        frame_steps=frame_steps,
        tcp=tcp,
        hand=tcp + np.float32([0, 0, 0.045]),
        gripper=np.where(attr[:, 0], 0.4, 1.0).astype(np.float32),
        action=action,
        attributes=attr,
        success=np.arange(s) == s - 1,
        camera=CAMERA.copy(),
        attribute_names=list(ATTRIBUTE_NAMES),
    )


def write_dataset(
    root: str | Path, tasks: int = 4, train: int = 6, val: int = 2, synth: int = 4, size: int = 48
) -> Path:
    """Write a small synthetic store: train/val expert trajectories per task, TS, eval;
    the scene labels and, for `model.object_maps=1`, the one object's as every object's."""
    root = Path(root)
    starts: dict[str, np.ndarray] = {}
    for task in range(tasks):
        for i in [*range(train), *range(1000, 1000 + val)]:
            split = "train" if i < 1000 else "val"
            save_trajectory(make_trajectory(task, i, split, size), root)
            starts[scene_points.key(f"synthetic-{task}-v0", i)] = scene_start(task, i)
        for i in range(synth):
            save_trajectory(make_trajectory(task, 2000 + i, "train", size, origin="synth"), root)
    for i in range(2):  # an "eval" pool of one unseen task
        save_trajectory(make_trajectory(tasks, 3000 + i, "eval", size), root)
    scene_points.write(root, starts)
    scene_points.write(root, {k: v[:1] for k, v in starts.items()}, kind="objects")
    return root
