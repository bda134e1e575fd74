"""What a benchmark family declares: its tasks and splits, how to build its scenes and
experts, its data presets, robot profile and report groups. The stages (data, train,
eval) ask the registry (`awda.families.registry`) for these; none tests a family's name."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from awda.families.scene import Controller, Scene

REPO = Path(__file__).resolve().parents[3]


@dataclass(frozen=True)
class Family:
    name: str  # also the `--tasks NAME` of its held-out set
    command: str  # `awda data <command>` generates its trajectories
    help: str  # that command's one-line help
    tasks: tuple[str, ...]
    heldout: tuple[str, ...]  # only ever in the eval pool
    robots: tuple[str, ...]  # robots data is made with; with several, each writes OUT/<robot>
    executor: str  # the robot evaluation runs episodes on
    # (robot, task, image_size, depth_size) -> a scene; imports its simulator lazily
    make_scene: Callable[[str, str, int, int], Scene]
    expert: Callable[[str, str], Controller]  # (task, robot) -> its scripted expert
    ts_box: Callable[[Scene], tuple[np.ndarray, np.ndarray]]  # TS targets' box (tcp)
    data_config: Path  # configs/data/<file>.yaml: the family's data presets
    profile: Path  # the executor's robot profile
    report_groups: dict[str, tuple[str, ...]]  # group -> tasks, in report order
    paper: dict[str, dict[str, float]] = field(default_factory=dict)  # group -> reported rates
    caveat: tuple[str, str] | None = None  # (group, text) printed under a table showing it
    named_sets: dict[str, tuple[str, ...]] = field(default_factory=dict)  # more `--tasks` names
    shares_scene: bool = False  # one scene serves every task (a task only sets the goal)
    ts_key: Callable[[str, str], str] = lambda robot, task: task  # (robot, task) -> TS rng key
    task_suffix: str = ""  # appended to a bare task name on the command line
    packages: tuple[str, ...] = ()  # recorded in provenance beside the common ones
    default_workers: int = 2
    # (task, seeds) -> seed -> [2, 3] (object, goal) start positions: privileged training
    # labels (awda/data/scene_points.py); None: the family records none
    scene_points: Callable[[str, list[int]], dict[int, np.ndarray]] | None = None
    # where every object of the scene starts, [K, 3] per seed in a fixed order: the labels
    # of the per-kind object heatmaps; None: the family records none
    object_points: Callable[[str, list[int]], dict[int, np.ndarray]] | None = None
    # a scene's current (object, goal) [2, 3], for the shift-demo bound; None: not offered
    scene_objects: Callable[[Scene], np.ndarray] | None = None

    @property
    def train_tasks(self) -> tuple[str, ...]:
        return tuple(t for t in self.tasks if t not in self.heldout)

    def tasks_for_split(self, split: str) -> tuple[str, ...]:
        """The default task list of a split: held-out tasks for eval, the others else."""
        return self.heldout if split == "eval" else self.train_tasks

    def data_root(self, out: str | Path, robot: str) -> Path:
        """Where `robot`'s trajectories live under a data root given on the command line."""
        if robot not in self.robots:
            raise ValueError(f"unknown robot {robot!r} (have {', '.join(self.robots)})")
        return Path(out) / robot if len(self.robots) > 1 else Path(out)

    def scene_for(
        self, current: Scene | None, robot: str, task: str, image_size: int, depth_size: int
    ) -> Scene:
        """A scene of `task`: `current` when it can serve it, else a new one (`current`
        is closed: one scene per process)."""
        keep = (
            current is not None
            and getattr(current, "family", None) == self.name
            and getattr(current, "robot", robot) == robot
            and (self.shares_scene or current.task == task)
        )
        if not keep:
            if current is not None:
                current.close()
            current = self.make_scene(robot, task, image_size, depth_size)
        current.task = task
        return current
