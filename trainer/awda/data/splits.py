"""Split rules and variation-seed ranges: the one place that says what may go where.

Each family declares its tasks and held-out tasks (`awda.families`); held-out tasks (for
Meta-World the paper's four plus sweep-into, which the authors' code also holds out)
may appear only in the `eval` pool, never in `train`/`val` data or in synthesized (TS)
trajectories. Every writer calls `check_allowed` before it rolls anything out.
"""

from __future__ import annotations

from awda.families import registry
from awda.families.metaworld.tasks import (  # noqa: F401 (the default family's lists)
    ALL_TASKS,
    HELDOUT_TASKS,
    TRAIN_PROBE_TASKS,
    TRAIN_TASKS,
)

# Every family's tasks: the same split rules hold for all of them.
KNOWN_TASKS: tuple[str, ...] = registry.all_tasks()
ALL_HELDOUT_TASKS: tuple[str, ...] = registry.all_heldout()
FAMILIES: tuple[str, ...] = tuple(f.name for f in registry.families())

SPLITS: tuple[str, ...] = ("train", "val", "eval")
ORIGINS: tuple[str, ...] = ("expert", "synth")

# Variation seeds: seed = base(split, origin) + retry * RETRY_STRIDE + slot index.
# Ranges are disjoint by construction, so a val variation is never a train variation.
RETRY_STRIDE = 1_000_000
MAX_RETRIES = 10
SEED_BASE: dict[tuple[str, str], int] = {
    ("train", "expert"): 0,
    ("train", "synth"): 10 * RETRY_STRIDE * MAX_RETRIES,
    ("val", "expert"): 20 * RETRY_STRIDE * MAX_RETRIES,
    ("val", "synth"): 30 * RETRY_STRIDE * MAX_RETRIES,
    ("eval", "expert"): 40 * RETRY_STRIDE * MAX_RETRIES,
}


class SplitViolation(ValueError):
    """A task/split/origin combination that would leak held-out tasks (or pollute eval)."""


def unknown_task(name: str) -> str:
    """The message for a task name that does not exist, with the nearest real ones."""
    import difflib

    near = difflib.get_close_matches(name, registry.all_tasks(), n=3)
    hint = f"; did you mean {', '.join(near)}?" if near else ""
    names = [f.name for f in registry.families()]
    sets = " or ".join(repr(n) for n in ("heldout", *names[1:]))
    return f"unknown task {name!r}{hint} ({sets} name the held-out sets)"


def check_allowed(task: str, split: str, origin: str) -> None:
    """Raise `SplitViolation` unless `task` may be generated into `split` with `origin`."""
    if task not in registry.all_tasks():  # asked each time: families may register late
        raise SplitViolation(unknown_task(task))
    heldout = registry.all_heldout()
    if split not in SPLITS or origin not in ORIGINS:
        raise SplitViolation(f"unknown split/origin {split!r}/{origin!r}")
    if (split, origin) not in SEED_BASE:
        raise SplitViolation(f"no {origin} trajectories in the {split} split")
    if split == "eval":
        if task not in heldout:
            raise SplitViolation(f"{task} is a training task: eval holds only held-out tasks")
    elif task in heldout:
        raise SplitViolation(f"{task} is held out: it may appear only in the eval pool")


def tasks_for_split(split: str, family: str | None = None) -> tuple[str, ...]:
    """The default task list of a split of a family (None: the default family)."""
    fam = registry.default() if family is None else registry.get(family)
    return fam.tasks_for_split(split)


def variation_seed(split: str, origin: str, slot: int, retry: int) -> int:
    """The variation seed of attempt `retry` of trajectory slot `slot` (deterministic, disjoint)."""
    if not 0 <= slot < RETRY_STRIDE or not 0 <= retry < MAX_RETRIES:
        raise ValueError(f"slot {slot} / retry {retry} out of range")
    return SEED_BASE[(split, origin)] + retry * RETRY_STRIDE + slot
