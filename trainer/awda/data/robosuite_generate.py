"""The robosuite backend of the data engine: pick-place trajectories by Sawyer or Panda.

Everything but the simulator is `awda.data.generate`'s: the job list, slots and seeds,
retries, sharding, resumption, the `.npz` format, mining and TS. A data root holds one
robot per folder, `ROOT/<robot>/<split>/<origin>/<task>/<seed>.npz`, so each is an
ordinary `TrajectoryStore` (Sawyer: the demonstrations; Panda: the executing robot's
trajectories, whose states and actions are the labels). A slot's seed gives the same
object placement for both robots.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from awda.data import generate
from awda.data.config import DataConfig
from awda.data.storage import Trajectory

if TYPE_CHECKING:
    from awda.families.pick_place.scene import PickPlaceScene

ROBOTS: tuple[str, ...] = ("sawyer", "panda")
# TS targets (tool centre point, base frame): over both bins, from just above the bin
# floors (z -0.11) to the carrying height; every point is within both arms' reach.
TS_LOW = (0.47, -0.38, -0.05)
TS_HIGH = (0.73, 0.50, 0.20)


def robot_root(root: str | Path, robot: str) -> Path:
    """Where one robot's trajectories live inside a pick-place data root."""
    if robot not in ROBOTS:
        raise ValueError(f"unknown robot {robot!r} (have {', '.join(ROBOTS)})")
    return Path(root) / robot


def _expert_rollout(scene: PickPlaceScene, task: str, seed: int, cfg: DataConfig) -> tuple:
    from awda.data import rollout
    from awda.families.pick_place.expert import ROBOT_PARAMS, PickPlaceExpert

    expert = PickPlaceExpert(task, ROBOT_PARAMS[scene.robot])
    rec = rollout.run_expert(scene, seed, expert, cfg.steps_after_success)
    hit = rollout.first_success(rec)
    if hit is None:
        return None, {"controller": "pick-place-expert", "last_phase": expert.phase_name}
    return rec, {"controller": "pick-place-expert", "first_success": hit}


def _synth_rollout(scene: PickPlaceScene, seed: int, cfg: DataConfig) -> tuple:
    key = f"{scene.robot}/{scene.task}"
    return generate.synth_rollout(scene, seed, cfg, key, np.array(TS_LOW), np.array(TS_HIGH))


class RobosuiteWorker(generate.Worker):
    """A data-engine worker whose scene is one robot's pick-place env (built once)."""

    def __init__(self, root: str, cfg: DataConfig, robot: str = "panda"):
        super().__init__(root, cfg)
        from importlib.metadata import version

        self.robot = robot
        packages = {**self.prov["packages"], "robosuite": version("robosuite")}
        self.prov = {**self.prov, "packages": packages, "robot": robot}

    def _scene(self, task: str) -> PickPlaceScene:
        from awda.families.pick_place.scene import PickPlaceScene

        # one env serves all 16 tasks: a task only changes the goal, not the scene
        if self.scene is None:
            self.scene = PickPlaceScene(self.robot, image_size=self.cfg.image_size, depth_size=0)
        self.scene.task = task
        return self.scene

    def make_trajectory(
        self, scene: PickPlaceScene, job: generate.Job, seed: int
    ) -> Trajectory | None:
        if job.origin == "expert":
            rec, info = _expert_rollout(scene, job.task, seed, self.cfg)
        else:
            rec, info = _synth_rollout(scene, seed, self.cfg)
        return generate.trajectory_from_rollout(scene, job, seed, rec, info, self.cfg, self.prov)


def worker_factory(robot: str) -> functools.partial:
    """A picklable `worker_cls` for `generate.generate` (spawned worker processes)."""
    robot_root(".", robot)  # validates the name
    return functools.partial(RobosuiteWorker, robot=robot)
