"""Which episodes an evaluation runs: task, fresh variation seed, demo from the eval pool."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from awda.data import splits

# Episode variations live above every data range of `splits` (disjoint by construction).
EPISODE_SEED_BASE = 50 * splits.RETRY_STRIDE * splits.MAX_RETRIES
EPISODES_PER_SEED = 10_000


@dataclass(frozen=True)
class EpisodeSpec:
    task: str
    episode: int
    variation: int  # the env's variation seed (also the runtime's episode seed)
    demo_path: str | None  # eval-pool trajectory (None in oracle mode)
    demo_seed: int | None


def resolve_tasks(text: str) -> list[str]:
    """A named set ('heldout', 'train-probe', a family's name for its held-out tasks) or
    comma-separated task names (a family may accept them without its suffix, as
    Meta-World's without -v3)."""
    from awda.families import registry

    sets = registry.task_sets()
    if text in sets:
        return list(sets[text])
    names = [registry.normalise(t.strip()) for t in text.split(",") if t.strip()]
    for t in names:
        if t not in registry.all_tasks():
            raise ValueError(splits.unknown_task(t))
    return names


def variation_seed(seed: int, episode: int) -> int:
    if not 0 <= episode < EPISODES_PER_SEED:
        raise ValueError(f"episode {episode} out of range")
    return EPISODE_SEED_BASE + seed * EPISODES_PER_SEED + episode


def plan_episodes(
    tasks: list[str], episodes: int, seed: int, data_root: Path | None, need_demo: bool
) -> list[EpisodeSpec]:
    """Every episode of the evaluation, deterministic in (task, episode, seed)."""
    from awda.families import registry

    pool: dict[str, list] = {}
    if need_demo:
        from awda.data.storage import TrajectoryStore

        if data_root is None:
            raise ValueError("model evaluation needs --data (a root with the eval pool)")
        if not Path(data_root).is_dir():
            raise FileNotFoundError(
                f"no eval pool at {data_root} (the demos the model is shown): make one with "
                f"`awda data {registry.of_tasks(tasks).command} --split eval --preset cpu "
                f"--per-task 5 "
                f"--tasks {','.join(tasks)} --out {data_root}`, or pass --data ROOT"
            )
        store = TrajectoryStore(data_root)
        for t in tasks:
            # a training task's demos come from its validation split (unseen variations)
            split = "eval" if t in registry.all_heldout() else "val"
            pool[t] = store.entries(split=split, origin="expert", task=t)
            if not pool[t]:
                raise ValueError(
                    f"{data_root}: no {split}-split demos of {t}; generate them with "
                    f"`awda data {registry.of_task(t).command} --split {split} --tasks {t} "
                    f"--out {data_root}`"
                )
    specs = []
    for ti, task in enumerate(tasks):
        for k in range(episodes):
            demo = None
            if need_demo:
                rng = np.random.default_rng([seed, ti, k, 0xE7A1])
                demo = pool[task][int(rng.integers(len(pool[task])))]
            specs.append(
                EpisodeSpec(
                    task=task,
                    episode=k,
                    variation=variation_seed(seed, k),
                    demo_path=str(demo.path) if demo else None,
                    demo_seed=int(demo.seed) if demo else None,
                )
            )
    return specs
