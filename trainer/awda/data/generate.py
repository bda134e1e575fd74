"""Generate any family's trajectories: expert (keep successes) or synthesized (TS).

Work is a list of slots (split, origin, task, slot index). A slot tries variation seeds
`variation_seed(split, origin, slot, retry)` for retry = 0, 1, ... until a rollout is
kept, so every slot's outcome depends only on its own seeds: the same data set comes out
whatever the worker count, shard split or order, and a rerun skips finished slots.
The family (`awda.families`) supplies the scene, the expert and the TS box.
"""

from __future__ import annotations

import functools
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from awda.data import splits
from awda.data.config import GenerationConfig
from awda.data.storage import (
    ATTRIBUTE_NAMES,
    Trajectory,
    clean_stale_temporaries,
    is_intact,
    relative_path,
    save_trajectory,
)
from awda.families import registry
from awda.families.family import Family

if TYPE_CHECKING:  # the sim stack is imported inside workers only
    from awda.families.scene import Scene


@dataclass(frozen=True)
class Job:
    """Slots of one task (one env per job), run by one worker."""

    split: str
    origin: str
    task: str
    slots: tuple[int, ...]


@dataclass(frozen=True)
class SlotResult:
    task: str
    split: str
    origin: str
    slot: int
    seed: int | None  # None: every retry failed
    steps: int = 0
    grasped: bool = False
    skipped: bool = False  # already on disk
    attempts: int = 0
    seconds: float = 0.0  # wall clock
    cpu_seconds: float = 0.0  # this process's CPU time: the cost on a dedicated core
    error: str | None = None  # the last exception an attempt raised (it counts as failed)


def plan_jobs(
    split: str, origin: str, tasks: list[str], per_task: int, first_slot: int, chunk: int
) -> list[Job]:
    """All jobs of a request; refuses any task the split rules forbid (before any work)."""
    for task in tasks:
        splits.check_allowed(task, split, origin)
    jobs = []
    for task in tasks:
        slots = list(range(first_slot, first_slot + per_task))
        for k in range(0, len(slots), chunk):
            jobs.append(Job(split, origin, task, tuple(slots[k : k + chunk])))
    return jobs


def shard_jobs(jobs: list[Job], index: int, count: int) -> list[Job]:
    """Jobs of shard `index` of `count` (round robin, so every shard gets every kind)."""
    if not 0 <= index < count:
        raise ValueError(f"shard {index}/{count} out of range")
    return [j for k, j in enumerate(jobs) if k % count == index]


def existing_seed(
    root: Path, split: str, origin: str, task: str, slot: int, retries: int
) -> int | None:
    """The seed of the slot's file already on disk, if any (resumption). A file that is
    not whole (cut short by a full disk or a copy) is removed: the slot is made again."""
    for retry in range(retries):
        seed = splits.variation_seed(split, origin, slot, retry)
        path = root / relative_path(split, origin, task, seed)
        if not path.exists():
            continue
        if is_intact(path):
            return seed
        print(f"warning: {path} is damaged; making it again")
        path.unlink(missing_ok=True)
    return None


def provenance(
    cfg: GenerationConfig, family: Family | None = None, robot: str | None = None
) -> dict:
    """Package versions and settings that produced the data (and the robot, when the
    family has several)."""
    from importlib.metadata import PackageNotFoundError, version

    vers = {}
    extra = family.packages if family is not None else ()
    for pkg in ("metaworld", "mujoco", "gymnasium", "numpy", "awda", *extra):
        try:
            vers[pkg] = version(pkg)
        except PackageNotFoundError:
            vers[pkg] = None
    prov = {"packages": vers, "config": cfg.to_dict(), "renderer": os.environ.get("MUJOCO_GL")}
    if family is not None and len(family.robots) > 1:
        prov["robot"] = robot
    return prov


def _expert_rollout(scene: Scene, task: str, seed: int, cfg: GenerationConfig) -> tuple:
    from awda.data import rollout

    ctrl = registry.get(scene.family).expert(task, scene.robot)
    rec = rollout.run_expert(scene, seed, ctrl, cfg.steps_after_success)
    hit = rollout.first_success(rec)
    if hit is None:
        return None, {}
    name = getattr(ctrl, "name", type(ctrl).__name__)
    return rec, {"controller": name, "first_success": hit}


def synth_rollout(
    scene: Scene, seed: int, cfg: GenerationConfig, key: str, low: np.ndarray, high: np.ndarray
) -> tuple:
    """A TS rollout through 1-3 targets drawn in the box [low, high] (tcp frame)."""
    import zlib

    from awda.data import rollout, synth

    # The TS path comes from the scene's seed and `key` (the task: else slot i would
    # follow the same path in all 45 tasks); crc32 is stable across processes, unlike hash().
    rng = np.random.default_rng([seed, zlib.crc32(key.encode()), 0x75])
    ctrl = synth.WaypointController(synth.sample_targets(rng, cfg.synth, low, high), cfg.synth)
    rec = rollout.run(
        scene,
        seed,
        ctrl,
        max_steps=cfg.synth.max_steps,
        stop=lambda r: ctrl.advance(r.tcp[-1].astype(np.float64)),
    )
    return rec, {
        "controller": "ts-waypoints",
        "targets": ctrl.targets.round(5).tolist(),
        "reached": ctrl.reached,
    }


def _synth_rollout(scene: Scene, seed: int, cfg: GenerationConfig) -> tuple:
    family = registry.get(scene.family)
    low, high = family.ts_box(scene)
    key = family.ts_key(scene.robot, scene.task)
    return synth_rollout(scene, seed, cfg, key, np.asarray(low), np.asarray(high))


def make_trajectory(
    scene: Scene, job: Job, seed: int, cfg: GenerationConfig, prov: dict
) -> Trajectory | None:
    """One rollout in variation `seed`, or None when an expert fails it."""
    if job.origin == "expert":
        rec, info = _expert_rollout(scene, job.task, seed, cfg)
    else:
        rec, info = _synth_rollout(scene, seed, cfg)
    return trajectory_from_rollout(scene, job, seed, rec, info, cfg, prov)


def trajectory_from_rollout(
    scene: Scene, job: Job, seed: int, rec: Any, info: dict, cfg: GenerationConfig, prov: dict
) -> Trajectory | None:
    """A recorded rollout mined, rendered and packed; None when there was none."""
    from awda.data import rollout
    from awda.data.mining import mine_executor_attributes

    if rec is None or rec.num_states < 2:
        return None
    arrays = rec.arrays()
    if job.origin == "expert":
        attr = mine_executor_attributes(
            arrays["gripper"], arrays["action"], cfg.mining, arrays["object"], arrays["tcp"]
        )
    else:  # TS never grasps and never closes the hand
        attr = np.zeros((rec.num_states, len(ATTRIBUTE_NAMES)), np.uint8)
    steps = rollout.frame_schedule(rec.num_states, cfg.max_frames)
    return Trajectory(
        task=job.task,
        seed=seed,
        origin=job.origin,
        split=job.split,
        frames=rollout.render_steps(scene, rec, steps),
        frame_steps=steps,
        attributes=attr,
        camera=scene.camera_matrix.copy(),
        attribute_names=list(ATTRIBUTE_NAMES),
        provenance={**prov, "rollout": info},
        **arrays,
    )


class Worker:
    """Per-process generator state: one robot of one family, and the scene of the current
    task (one env per process)."""

    def __init__(
        self, root: str, cfg: GenerationConfig, family: str | None = None, robot: str | None = None
    ):
        self.root = Path(root)
        self.cfg = cfg
        self.family = registry.default() if family is None else registry.get(family)
        self.robot = robot or self.family.robots[0]
        self.scene = None
        self.prov = provenance(cfg, self.family, self.robot)

    def _scene(self, task: str) -> Scene:
        size = self.cfg.image_size
        self.scene = self.family.scene_for(self.scene, self.robot, task, size, 0)
        return self.scene

    def _fresh_scene(self, task: str) -> Scene:
        """Drop a scene whose simulator state may be broken and build it again."""
        if self.scene is not None:
            self.scene.close()
            self.scene = None
        return self._scene(task)

    def make_trajectory(self, scene: Scene, job: Job, seed: int) -> Trajectory | None:
        """One attempt at a slot."""
        return make_trajectory(scene, job, seed, self.cfg, self.prov)

    def run_job(self, job: Job) -> list[SlotResult]:
        splits.check_allowed(job.task, job.split, job.origin)  # again, in case of direct use
        out = []
        for slot in job.slots:
            t0, c0 = time.perf_counter(), time.process_time()
            done = existing_seed(
                self.root, job.split, job.origin, job.task, slot, self.cfg.max_retries
            )
            if done is not None:
                out.append(SlotResult(job.task, job.split, job.origin, slot, done, skipped=True))
                continue
            scene = self._scene(job.task)
            result = SlotResult(job.task, job.split, job.origin, slot, None)
            error = None
            for retry in range(self.cfg.max_retries):
                seed = splits.variation_seed(job.split, job.origin, slot, retry)
                try:
                    traj = self.make_trajectory(scene, job, seed)
                except Exception as e:  # a simulator fault fails this attempt, not the run
                    error = f"seed {seed}: {type(e).__name__}: {e}"
                    scene = self._fresh_scene(job.task)
                    continue
                if traj is not None:
                    save_trajectory(traj, self.root)
                    result = SlotResult(
                        job.task,
                        job.split,
                        job.origin,
                        slot,
                        seed,
                        steps=traj.num_steps,
                        grasped=bool(traj.attributes[:, 0].any()),
                        attempts=retry + 1,
                        seconds=time.perf_counter() - t0,
                        cpu_seconds=time.process_time() - c0,
                        error=error,
                    )
                    break
            else:
                result = SlotResult(
                    job.task,
                    job.split,
                    job.origin,
                    slot,
                    None,
                    attempts=self.cfg.max_retries,
                    seconds=time.perf_counter() - t0,
                    cpu_seconds=time.process_time() - c0,
                    error=error,
                )
            out.append(result)
        return out

    def close(self) -> None:
        if self.scene is not None:
            self.scene.close()
            self.scene = None


def worker_factory(family: str, robot: str) -> functools.partial:
    """A picklable `worker_cls` for `generate` (spawned worker processes)."""
    registry.get(family).data_root(".", robot)  # validates the robot's name
    return functools.partial(Worker, family=family, robot=robot)


_WORKER: Worker | None = None


def _init_worker(
    root: str, cfg: GenerationConfig, worker_cls: Callable[..., Worker] = Worker
) -> None:
    global _WORKER
    os.environ.setdefault("LP_NUM_THREADS", "1")  # llvmpipe threads: one per worker
    import atexit

    _WORKER = worker_cls(root, cfg)
    atexit.register(_WORKER.close)


def _run_job(job: Job) -> list[SlotResult]:
    assert _WORKER is not None
    return _WORKER.run_job(job)


def generate(
    jobs: list[Job],
    root: str | Path,
    cfg: GenerationConfig,
    workers: int = 1,
    progress: bool = True,
    worker_cls: Callable[..., Worker] = Worker,
) -> list[SlotResult]:
    """Run `jobs` on `workers` processes (spawned: each gets its own GL context).

    `worker_cls(root, cfg)` builds each process's worker: `Worker` (the default family's
    first robot) or `worker_factory(family, robot)`."""
    import multiprocessing as mp

    from tqdm import tqdm

    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    stale = clean_stale_temporaries(root)
    if stale and progress:
        print(f"removed {len(stale)} temporaries of an interrupted run under {root}")
    results: list[SlotResult] = []
    bar = tqdm(total=sum(len(j.slots) for j in jobs), unit="traj", disable=not progress)
    if workers <= 1:
        _init_worker(str(root), cfg, worker_cls)
        try:
            for job in jobs:
                results += _run_job(job)
                bar.update(len(job.slots))
        finally:
            assert _WORKER is not None
            _WORKER.close()
    else:
        ctx = mp.get_context("spawn")
        init = (str(root), cfg, worker_cls)
        with ctx.Pool(workers, initializer=_init_worker, initargs=init) as pool:
            for res in pool.imap_unordered(_run_job, jobs):
                results += res
                bar.update(len(res))
    bar.close()
    return results
