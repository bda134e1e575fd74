"""Roll a scripted controller through a `Scene`, recording state per step for cheap replay.

Rendering is the expensive part, so a rollout records only physics state; frames are
rendered afterwards by restoring the states that will be stored (`render_steps`).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from awda.families.scene import Controller, Scene
from awda.sim.types import PhysicsState

MAX_STEPS = 500  # Meta-World truncates here; stepping a raw env further raises


@dataclass
class Recording:
    """Per-state arrays of one rollout (S states, S-1 actions, the last repeated on save)."""

    tcp: list[np.ndarray] = field(default_factory=list)
    hand: list[np.ndarray] = field(default_factory=list)
    gripper: list[float] = field(default_factory=list)
    object: list[np.ndarray] = field(default_factory=list)  # the task's object (mining)
    action: list[np.ndarray] = field(default_factory=list)
    success: list[bool] = field(default_factory=list)
    physics: list[PhysicsState] = field(default_factory=list)

    def record_state(self, scene: Scene, obs: np.ndarray, success: bool) -> None:
        self.tcp.append(scene.tcp())
        self.hand.append(scene.hand())
        seen = scene.observed(obs)
        self.gripper.append(seen.gripper)
        self.object.append(seen.object)
        self.success.append(bool(success))
        self.physics.append(scene.physics_state())

    @property
    def num_states(self) -> int:
        return len(self.tcp)

    def truncate(self, num_states: int) -> None:
        for name in ("tcp", "hand", "gripper", "object", "success", "physics"):
            del getattr(self, name)[num_states:]
        del self.action[num_states - 1 :]

    def arrays(self) -> dict[str, np.ndarray]:
        act = np.asarray(self.action, np.float32).reshape(-1, 4)
        act = np.concatenate([act, act[-1:]], axis=0)  # no command follows the last state
        return {
            "tcp": np.asarray(self.tcp, np.float32),
            "hand": np.asarray(self.hand, np.float32),
            "gripper": np.asarray(self.gripper, np.float32),
            "object": np.asarray(self.object, np.float32).reshape(-1, 3),
            "action": act,
            "success": np.asarray(self.success, bool),
        }


def run(
    scene: Scene,
    seed: int,
    controller: Controller,
    max_steps: int = MAX_STEPS,
    stop: Callable[[Recording], bool] | None = None,
) -> Recording:
    """Reset to variation `seed` and step `controller` until `stop` says so or `max_steps`."""
    obs = scene.reset(seed)
    rec = Recording()
    rec.record_state(scene, obs, False)
    for _ in range(min(max_steps, MAX_STEPS)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # experts warn that their gains exceed the clip
            act = np.clip(np.asarray(controller(obs, scene), np.float64), -1.0, 1.0)
        obs, success, truncated = scene.step(act)
        rec.action.append(act.astype(np.float32))
        rec.record_state(scene, obs, success)
        if truncated or (stop is not None and stop(rec)):
            break
    return rec


def first_success(rec: Recording) -> int | None:
    """The state index of the first success, or None."""
    hits = np.flatnonzero(rec.success)
    return int(hits[0]) if hits.size else None


def run_expert(
    scene: Scene, seed: int, controller: Controller, steps_after_success: int
) -> Recording:
    """`run` that stops `steps_after_success` states after the first success (or at the
    step limit), so the last state is success + that many."""

    def stop(rec: Recording) -> bool:
        hit = first_success(rec)
        return hit is not None and rec.num_states - 1 >= hit + steps_after_success

    return run(scene, seed, controller, stop=stop)


def frame_schedule(num_states: int, max_frames: int) -> np.ndarray:
    """Which states to store as frames: all if few, else `max_frames` evenly spaced
    (the first and last always included), so 10 brackets hold >= 3 frames each."""
    if num_states <= max_frames:
        return np.arange(num_states, dtype=np.int32)
    return np.unique(np.round(np.linspace(0, num_states - 1, max_frames)).astype(np.int32))


def render_steps(scene: Scene, rec: Recording, steps: np.ndarray) -> np.ndarray:
    """Restore each listed state and render it from the third-person camera."""
    frames = []
    for t in steps:
        scene.restore(rec.physics[int(t)])
        frames.append(scene.rgb())
    return np.stack(frames).astype(np.uint8)
