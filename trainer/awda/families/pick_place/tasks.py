"""The pick-place family's 16 tasks and its held-out pair (pure names, no simulator).

Task = (object, bin): object = index // 4, bin = index % 4 as in METHOD.md, named
`pp-<object>-bin<k>`. Held out: Can -> bins 2 and 3 (0-indexed); they may appear only
in the eval pool (`awda.data.splits.check_allowed` enforces it).
"""

from __future__ import annotations

OBJECTS: tuple[str, ...] = ("milk", "bread", "cereal", "can")  # robosuite's order
NUM_BINS = 4
PREFIX = "pp-"

PP_TASKS: tuple[str, ...] = tuple(f"{PREFIX}{o}-bin{b}" for o in OBJECTS for b in range(NUM_BINS))
PP_HELDOUT_TASKS: tuple[str, ...] = ("pp-can-bin2", "pp-can-bin3")
PP_TRAIN_TASKS: tuple[str, ...] = tuple(t for t in PP_TASKS if t not in PP_HELDOUT_TASKS)


def task_name(index: int) -> str:
    """Task number 0..15 -> name (object = index // 4, bin = index % 4)."""
    return PP_TASKS[index]


def parse_task(task: str) -> tuple[str, int]:
    """`pp-can-bin2` -> ("can", 2); ValueError for anything else."""
    if task not in PP_TASKS:
        raise ValueError(f"not a pick-place task: {task!r} (have {PP_TASKS[0]}..{PP_TASKS[-1]})")
    obj, bin_part = task[len(PREFIX) :].split("-")
    return obj, int(bin_part[3:])


def is_pick_place(task: str) -> bool:
    return task.startswith(PREFIX)
