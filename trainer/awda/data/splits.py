"""Task lists, split rules and variation-seed ranges: the one place that says what may go where.

Held-out tasks (the paper's four plus sweep-into, which the authors' code also holds out)
may appear only in the `eval` pool, never in `train`/`val` data or in synthesized (TS)
trajectories. Every writer calls `check_allowed` before it rolls anything out.
"""

from __future__ import annotations

from awda.families.pick_place.tasks import PP_HELDOUT_TASKS, PP_TASKS, PP_TRAIN_TASKS

ALL_TASKS: tuple[str, ...] = (
    "assembly-v3", "basketball-v3", "bin-picking-v3", "box-close-v3",
    "button-press-topdown-v3", "button-press-topdown-wall-v3", "button-press-v3",
    "button-press-wall-v3", "coffee-button-v3", "coffee-pull-v3", "coffee-push-v3",
    "dial-turn-v3", "disassemble-v3", "door-close-v3", "door-lock-v3", "door-open-v3",
    "door-unlock-v3", "hand-insert-v3", "drawer-close-v3", "drawer-open-v3",
    "faucet-open-v3", "faucet-close-v3", "hammer-v3", "handle-press-side-v3",
    "handle-press-v3", "handle-pull-side-v3", "handle-pull-v3", "lever-pull-v3",
    "pick-place-wall-v3", "pick-out-of-hole-v3", "pick-place-v3", "plate-slide-v3",
    "plate-slide-side-v3", "plate-slide-back-v3", "plate-slide-back-side-v3",
    "peg-insert-side-v3", "peg-unplug-side-v3", "soccer-v3", "stick-push-v3",
    "stick-pull-v3", "push-v3", "push-wall-v3", "push-back-v3", "reach-v3",
    "reach-wall-v3", "shelf-place-v3", "sweep-into-v3", "sweep-v3", "window-open-v3",
    "window-close-v3",
)  # fmt: skip

# The paper's four (easy: first two, hard: last two) plus sweep-into (reported separately).
HELDOUT_TASKS: tuple[str, ...] = (
    "button-press-v3",
    "pick-place-wall-v3",
    "window-open-v3",
    "door-unlock-v3",
    "sweep-into-v3",
)
TRAIN_TASKS: tuple[str, ...] = tuple(t for t in ALL_TASKS if t not in HELDOUT_TASKS)
# Ten training tasks whose oracle ceiling through awda-run is >= 0.95 (docs/BENCHMARKS.md,
# "Training-task probe"): closed-loop success on new variations of them tells whether a
# model has fit its training tasks, apart from the executor's limits. Demos: the val split.
TRAIN_PROBE_TASKS: tuple[str, ...] = (
    "coffee-button-v3",
    "door-close-v3",
    "drawer-close-v3",
    "drawer-open-v3",
    "faucet-open-v3",
    "handle-press-side-v3",
    "handle-press-v3",
    "plate-slide-v3",
    "push-v3",
    "window-close-v3",
)

# The robosuite pick-place family (Sawyer demos, Panda execution): its own task names,
# the same split rules. KNOWN_TASKS / ALL_HELDOUT_TASKS span both families.
KNOWN_TASKS: tuple[str, ...] = ALL_TASKS + PP_TASKS
ALL_HELDOUT_TASKS: tuple[str, ...] = HELDOUT_TASKS + PP_HELDOUT_TASKS
FAMILIES: tuple[str, ...] = ("metaworld", "pick-place")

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

    near = difflib.get_close_matches(name, KNOWN_TASKS, n=3)
    hint = f"; did you mean {', '.join(near)}?" if near else ""
    return f"unknown task {name!r}{hint} ('heldout' or 'pick-place' name the held-out sets)"


def check_allowed(task: str, split: str, origin: str) -> None:
    """Raise `SplitViolation` unless `task` may be generated into `split` with `origin`."""
    if task not in KNOWN_TASKS:
        raise SplitViolation(unknown_task(task))
    if split not in SPLITS or origin not in ORIGINS:
        raise SplitViolation(f"unknown split/origin {split!r}/{origin!r}")
    if (split, origin) not in SEED_BASE:
        raise SplitViolation(f"no {origin} trajectories in the {split} split")
    if split == "eval":
        if task not in ALL_HELDOUT_TASKS:
            raise SplitViolation(f"{task} is a training task: eval holds only held-out tasks")
    elif task in ALL_HELDOUT_TASKS:
        raise SplitViolation(f"{task} is held out: it may appear only in the eval pool")


def tasks_for_split(split: str, family: str = "metaworld") -> tuple[str, ...]:
    """The default task list of a split (of the Meta-World or the pick-place family)."""
    if family == "pick-place":
        return PP_HELDOUT_TASKS if split == "eval" else PP_TRAIN_TASKS
    return HELDOUT_TASKS if split == "eval" else TRAIN_TASKS


def variation_seed(split: str, origin: str, slot: int, retry: int) -> int:
    """The variation seed of attempt `retry` of trajectory slot `slot` (deterministic, disjoint)."""
    if not 0 <= slot < RETRY_STRIDE or not 0 <= retry < MAX_RETRIES:
        raise ValueError(f"slot {slot} / retry {retry} out of range")
    return SEED_BASE[(split, origin)] + retry * RETRY_STRIDE + slot
