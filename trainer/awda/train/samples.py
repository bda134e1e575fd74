"""Training and validation samples: (demo frames, o1, camera, start, ground-truth points).

A task-driven sample pairs two different trajectories of one task (demo, target); a TS
sample pairs a synthesized trajectory with itself and is routed to head 1. The demo may
come from another data root (`data.demo_root`: another robot's demonstrations, as in the
pick-place family, Sawyer demos -> Panda targets); it is then never the target's own
variation (slot seed). Everything a sample draws comes from a generator seeded by
(seed, index), so a run is reproducible and resumes exactly.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import torch

from awda.data import scene_points
from awda.data.splits import ALL_HELDOUT_TASKS
from awda.data.storage import CorruptTrajectoryError, Entry, Trajectory, TrajectoryStore
from awda.families import registry
from awda.train.augment import (
    augment_clip,
    colour_matrix,
    fold_into_camera,
    resize,
    to_float,
    to_uint8,
)
from awda.train.config import Config

TASK_HEAD, TS_HEAD = 0, 1
ScenePoints = dict[str, np.ndarray]  # "task/seed" -> [2, 3] (object, goal) start points
MAX_REDRAWS = 5
MAX_BAD_FILES = 20  # per loader process


def bracket_indices(n: int, t: int, rng: np.random.Generator | None) -> np.ndarray:
    """t frame indices out of n: one per equal bracket, first and last forced.

    With rng None the middle of each bracket is taken (deterministic validation).
    """
    edges = np.linspace(0, n, t + 1)
    lo = np.floor(edges[:-1]).astype(int)
    hi = np.maximum(np.ceil(edges[1:]).astype(int) - 1, lo)  # inclusive; short videos repeat
    idx = (lo + hi) // 2 if rng is None else rng.integers(lo, hi + 1)
    idx = np.clip(idx, 0, n - 1)
    idx[0], idx[-1] = 0, n - 1
    return idx


def attribute_columns(traj: Trajectory, k: int) -> np.ndarray:
    """[S, k] float: the first k stored attributes (a model learns a prefix of what the
    data holds, in storage's `ATTRIBUTE_NAMES` order)."""
    if traj.attributes.shape[1] < k:
        raise ValueError(
            f"{traj.task} seed {traj.seed}: {traj.attributes.shape[1]} stored attribute(s) "
            f"{traj.attribute_names}, the model has {k}: run `awda data remine` on its root"
        )
    return traj.attributes[:, :k].astype(np.float32)


def ground_truth(traj: Trajectory, points: int, k: int = 1) -> np.ndarray:
    """[points, 3 + k]: tcp and 0/1 attributes at evenly spaced steps of the whole trajectory."""
    steps = np.round(np.linspace(0, traj.num_steps - 1, points)).astype(int)
    return np.concatenate((traj.tcp[steps], attribute_columns(traj, k)[steps]), 1)


def interaction_point(traj: Trajectory) -> np.ndarray:
    """The first grasp point when the trajectory grasps, else its final tcp (DESIGN.md)."""
    on = np.flatnonzero(traj.attributes[:, 0]) if traj.attributes.shape[1] else []
    return traj.tcp[on[0] if len(on) else -1].astype(np.float32)


def open_stores(cfg: Config) -> tuple[TrajectoryStore, TrajectoryStore | None]:
    """(targets, demos) of a config; demos None: they come from the targets' own store."""
    demos = TrajectoryStore(cfg.data.demo_root) if cfg.data.demo_root else None
    return TrajectoryStore(cfg.data.root), demos


def _by_task(store: TrajectoryStore, split: str) -> dict[str, list[Entry]]:
    by_task: dict[str, list[Entry]] = {}
    for e in store.entries(split=split, origin="expert"):
        by_task.setdefault(e.task, []).append(e)
    return by_task


def _pairable(targets: dict[str, list[Entry]], demos: dict[str, list[Entry]]) -> list[str]:
    """Tasks with a target and a demo of another variation (sorted)."""
    out = []
    for task, ts in sorted(targets.items()):
        seeds = {e.seed for e in demos.get(task, [])}
        if len(seeds) >= 2 or (seeds and seeds != {e.seed for e in ts}):
            out.append(task)
    return out


def draw_pair(
    demos: list[Entry], targets: list[Entry], rng: np.random.Generator
) -> tuple[Entry, Entry]:
    """(demo, target) of one task from different variations (different slot seeds)."""
    if demos is targets:
        a, b = rng.choice(len(targets), 2, replace=False)
        return demos[a], targets[b]
    seeds = {e.seed for e in demos}
    if len(seeds) == 1:  # the one demoed variation cannot be its own target
        targets = [e for e in targets if e.seed not in seeds]
    target = targets[rng.integers(len(targets))]
    others = [e for e in demos if e.seed != target.seed]
    return others[rng.integers(len(others))], target


class _Cache:
    """Decoded trajectories kept up to a byte budget (per process); no eviction."""

    def __init__(self, store: TrajectoryStore, budget_mb: int) -> None:
        self.store, self.budget, self.used = store, budget_mb * 2**20, 0
        self.items: dict[Any, Trajectory] = {}

    def get(self, entry: Entry) -> Trajectory:
        traj = self.items.get(entry.path)
        if traj is None:
            traj = self.store.load(entry)
            size = traj.frames.nbytes + traj.tcp.nbytes * 4
            if self.used + size <= self.budget:
                self.items[entry.path], self.used = traj, self.used + size
        return traj


def project_np(xyz: np.ndarray, camera: np.ndarray) -> np.ndarray:
    """Robot-frame xyz [K, 3] -> (u, v, w) [K, 3] (awda.model.waypoints.project, in numpy)."""
    p = np.concatenate((xyz, np.ones((len(xyz), 1))), 1) @ camera.T
    return np.concatenate((p[:, :2] / p[:, 2:3], p[:, 2:3]), 1)


def scene_delta(
    demo: Trajectory, target: Trajectory, camera: np.ndarray, points: ScenePoints
) -> dict[str, torch.Tensor]:
    """How far the object and the goal moved from the demo's scene to the target's, in the
    sample's (u, v, w): "delta" [2, 3] and "delta_known" (0 where no label exists); and
    where they were and are, "scene_xyz" [4, 3] (object then, now, goal then, now) with
    "scene_known"."""
    then = points.get(scene_points.key(demo.task, demo.seed))
    now = points.get(scene_points.key(target.task, target.seed))
    if then is None or now is None:
        zero = torch.zeros(2, 3)
        unknown = {"scene_xyz": torch.zeros(4, 3), "scene_known": torch.tensor(0.0)}
        # a TS self-pair: nothing moved, wherever the objects are
        return {"delta": zero, "delta_known": torch.tensor(float(demo is target)), **unknown}
    uvw = project_np(np.concatenate((then, now)).astype(np.float64), camera)
    # object then, object now, goal then, goal now (MovedHead's order)
    xyz = np.stack((then[0], now[0], then[1], now[1])).astype(np.float32)
    return {
        "delta": torch.from_numpy((uvw[2:] - uvw[:2]).astype(np.float32)),
        "delta_known": torch.tensor(1.0),
        "scene_xyz": torch.from_numpy(xyz),
        "scene_known": torch.tensor(1.0),
    }


def object_labels(
    demo: Trajectory, target: Trajectory, objects: ScenePoints, k: int
) -> dict[str, torch.Tensor]:
    """Where each of the scene's k objects starts in the demo's scene and in the target's:
    "objects_xyz" [2k, 3] (then, now) and "objects_known" (0 where either is unlabelled)."""
    then = objects.get(scene_points.key(demo.task, demo.seed))
    now = objects.get(scene_points.key(target.task, target.seed))
    if then is None or now is None:
        return {"objects_xyz": torch.zeros(2 * k, 3), "objects_known": torch.tensor(0.0)}
    if len(then) != k or len(now) != k:
        raise ValueError(f"model.object_maps is {k} but the data label {len(then)} objects")
    xyz = np.concatenate((then, now)).astype(np.float32)
    return {"objects_xyz": torch.from_numpy(xyz), "objects_known": torch.tensor(1.0)}


def scene_labels(
    store: TrajectoryStore, demo_store: TrajectoryStore | None, split: str, kind: str = "scene"
) -> ScenePoints:
    """Object and goal start points (or with kind "objects" every object's) of the expert
    variations of one split (measured once where the task's family can, then read from
    each data root). With another robot's demos, the demos' variations come from their
    own root: a family records its points in the base frame its robots share
    (pick-place), or records none."""
    points: ScenePoints = {}
    for s in (store,) if demo_store is None else (demo_store, store):
        variations: dict[str, set[int]] = {}
        for e in s.entries(split=split, origin="expert"):
            variations.setdefault(e.task, set()).add(e.seed)
        if variations:
            points.update(scene_points.ensure(s.root, variations, kind))
    return points


def _object_labels(
    store: TrajectoryStore, demo_store: TrajectoryStore | None, split: str, cfg: Config
) -> ScenePoints:
    """Every object's start points where the model has object heatmaps, else none."""
    if not cfg.model.object_maps:
        return {}
    return scene_labels(store, demo_store, split, kind="objects")


def _sample(
    demo: Trajectory,
    target: Trajectory,
    head: int,
    cfg: Config,
    rng: np.random.Generator | None,
    points: ScenePoints | None = None,
    objects: ScenePoints | None = None,
) -> dict[str, Any]:
    """One sample; rng None: no augmentation, middle-of-bracket frames. `points`: object
    and goal labels; `objects`: every object's (read with `model.object_maps`)."""
    m = cfg.model
    idx = bracket_indices(len(demo.frames), m.frames, rng)
    camera = target.camera.astype(np.float64)
    if rng is not None and cfg.augment.enabled:
        # Flips are shared by demo and target (a mirrored task needs a mirrored demo);
        # crop, translate and colour are drawn separately for each, unless shared.
        a = cfg.augment
        fh, fv = rng.random() < a.flip_h, rng.random() < a.flip_v
        colour = colour_matrix(rng, a) if a.shared_colour else None
        demo_frames, shared = augment_clip(
            demo.frames[idx], rng, a, m.image_size, fh, fv, colour=colour
        )
        obs, affine = augment_clip(
            target.frames[:1],
            rng,
            a,
            m.image_size,
            fh,
            fv,
            affine=shared if a.shared_geometry else None,
            colour=colour,
        )
        camera = fold_into_camera(affine, camera)
    else:
        demo_frames = to_uint8(resize(to_float(demo.frames[idx]), m.image_size))
        obs = to_uint8(resize(to_float(target.frames[:1]), m.image_size))
    k = m.object_maps
    return {
        **(object_labels(demo, target, objects or {}, k) if k else {}),
        "demo": torch.from_numpy(demo_frames),
        "obs": torch.from_numpy(obs[0]),
        "camera": torch.from_numpy(camera),
        "start": torch.from_numpy(target.tcp[0].astype(np.float32)),
        "target": torch.from_numpy(ground_truth(target, cfg.data.gt_points, m.attributes)),
        "interaction": torch.from_numpy(interaction_point(target)),
        # the demo's own, for the copy-the-demo baseline of the offline metrics
        "demo_interaction": torch.from_numpy(interaction_point(demo)),
        **demo_labels(demo, idx, m.attributes),
        **scene_delta(demo, target, camera, points or {}),
        "head": torch.tensor(head),
    }


def demo_labels(demo: Trajectory, idx: np.ndarray, k: int = 1) -> dict[str, torch.Tensor]:
    """Privileged labels of the chosen demo frames: tool centre point and attributes."""
    steps = demo.frame_steps[idx]
    return {
        "demo_tcp": torch.from_numpy(demo.tcp[steps].astype(np.float32)),
        "demo_attr": torch.from_numpy(attribute_columns(demo, k)[steps]),
    }


class TrainPairs(torch.utils.data.Dataset):
    """Index i -> a random training sample drawn with a generator seeded by (seed, i)."""

    def __init__(
        self, store: TrajectoryStore, cfg: Config, demo_store: TrajectoryStore | None = None
    ) -> None:
        """`demo_store`: where demos come from (None: `store`, the targets' own)."""
        self.cfg, self.cache = cfg, _Cache(store, cfg.data.cache_mb)
        by_task = _by_task(store, "train")
        demo_by_task = by_task if demo_store is None else _by_task(demo_store, "train")
        names = _pairable(by_task, demo_by_task)
        self.tasks = {t: by_task[t] for t in names}
        self.demos = {t: demo_by_task[t] for t in names}
        synth = store.entries(split="train", origin="synth")
        self.synth = synth if cfg.data.use_ts else []
        # every listed file counts, even one that is never drawn
        leaked = (set(by_task) | set(demo_by_task) | {e.task for e in synth}) & set(
            ALL_HELDOUT_TASKS
        )
        if leaked:
            raise ValueError(f"held-out tasks in the training data: {sorted(leaked)}")
        if not self.tasks:
            raise ValueError(f"{store.root}: no training task with demos of 2 variations")
        self.task_names = list(self.tasks)
        self.points = scene_labels(store, demo_store, "train")
        self.objects = _object_labels(store, demo_store, "train", cfg)
        self.bad = 0

    def __len__(self) -> int:
        return 2**62  # indices are (step, rank, slot); the sampler never runs out

    def __getitem__(self, index: int) -> dict[str, Any]:
        # An unreadable file costs a warning and a redraw, not an hour of training; the
        # redraw is seeded too, so the run stays reproducible. Too many is an error.
        for attempt in range(MAX_REDRAWS):
            try:
                return self._draw(np.random.default_rng([self.cfg.seed, index, attempt]))
            except CorruptTrajectoryError as e:
                self.bad += 1
                warnings.warn(f"skipping a sample: {e}", stacklevel=2)
                if self.bad > MAX_BAD_FILES:
                    raise
        raise RuntimeError(f"sample {index}: {MAX_REDRAWS} draws hit unreadable files")

    def _draw(self, rng: np.random.Generator) -> dict[str, Any]:
        if self.synth and rng.random() < self.cfg.data.ts_fraction:
            traj = self.cache.get(self.synth[rng.integers(len(self.synth))])
            return _sample(traj, traj, TS_HEAD, self.cfg, rng, self.points, self.objects)
        task = self.task_names[rng.integers(len(self.task_names))]
        demo, target = draw_pair(self.demos[task], self.tasks[task], rng)
        pair = self.cache.get(demo), self.cache.get(target)
        return _sample(*pair, TASK_HEAD, self.cfg, rng, self.points, self.objects)

    def summary(self) -> dict[str, Any]:
        """Data counts for the manifest."""
        return {
            "tasks": len(self.tasks),
            "trajectories": sum(map(len, self.tasks.values())),
            "demo_trajectories": sum(map(len, self.demos.values())),
            "synthesized": len(self.synth),
            "heldout_tasks": list(registry.of_tasks(list(self.tasks)).heldout),
        }


class FixedPairs(torch.utils.data.Dataset):
    """A fixed list of unaugmented (demo, target) pairs of one split, for validation."""

    def __init__(
        self,
        store: TrajectoryStore,
        cfg: Config,
        split: str,
        count: int,
        seed: int = 1234,
        demo_store: TrajectoryStore | None = None,
    ) -> None:
        """`demo_store`: where demos come from (None: `store`)."""
        self.cfg, self.store = cfg, store
        self.demo_store = store if demo_store is None else demo_store
        by_task = _by_task(store, split)
        demo_by_task = by_task if demo_store is None else _by_task(demo_store, split)
        tasks = _pairable(by_task, demo_by_task)
        rng = np.random.default_rng(seed)
        self.points = scene_labels(store, demo_store, split) if tasks else {}
        self.objects = _object_labels(store, demo_store, split, cfg) if tasks else {}
        self.pairs: list[tuple[Entry, Entry]] = []
        for i in range(count if tasks else 0):  # round robin over tasks: every task counts
            task = tasks[i % len(tasks)]
            self.pairs.append(draw_pair(demo_by_task[task], by_task[task], rng))

    def __len__(self) -> int:
        return len(self.pairs)

    def __getitem__(self, index: int) -> dict[str, Any]:
        demo, target = self.pairs[index]
        pair = self.demo_store.load(demo), self.store.load(target)
        return _sample(*pair, TASK_HEAD, self.cfg, None, self.points, self.objects)


class StepBatches(torch.utils.data.Sampler):
    """Batches of indices for steps start, start + 1, ...: rank r of w takes its own slice."""

    def __init__(self, start_step: int, batch: int, rank: int = 0, world: int = 1) -> None:
        self.start, self.batch, self.rank, self.world = start_step, batch, rank, world

    def __iter__(self):  # noqa: ANN204
        step = self.start
        while True:
            base = (step * self.world + self.rank) * self.batch
            yield list(range(base, base + self.batch))
            step += 1
