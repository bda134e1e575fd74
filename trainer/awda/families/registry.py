"""The one list of benchmark families, and the questions the stages ask of it.

A family is one folder under `awda/families/` whose package defines `FAMILY`; adding one
is adding its module to `BUILTIN` (or `register(...)` at run time, as the toy family of
the tests does)."""

from __future__ import annotations

import importlib

from awda.families.family import Family

BUILTIN: tuple[str, ...] = (
    "awda.families.metaworld",
    "awda.families.pick_place",
)
_FAMILIES: dict[str, Family] = {}


def _load() -> dict[str, Family]:
    if not _FAMILIES:
        for module in BUILTIN:
            register(importlib.import_module(module).FAMILY)
    return _FAMILIES


def register(family: Family) -> None:
    """Add (or replace) a family; its task names must not collide with another's."""
    others = {t for f in _FAMILIES.values() if f.name != family.name for t in f.tasks}
    clash = others & set(family.tasks)
    if clash:
        raise ValueError(f"family {family.name}: tasks {sorted(clash)} belong to another")
    _FAMILIES[family.name] = family


def unregister(name: str) -> None:
    _FAMILIES.pop(name, None)


def families() -> tuple[Family, ...]:
    return tuple(_load().values())


def get(name: str) -> Family:
    fams = _load()
    if name not in fams:
        raise KeyError(f"unknown family {name!r} (have {', '.join(fams)})")
    return fams[name]


def default() -> Family:
    """The first family: what a command means when it names none."""
    return families()[0]


def of_task(task: str) -> Family:
    for f in families():
        if task in f.tasks:
            return f
    raise KeyError(f"no family has a task {task!r}")


def of_tasks(tasks: list[str] | tuple[str, ...]) -> Family:
    """The family the tasks belong to: names no family has are ignored (synthetic test
    data), none left means the default family, and of several the first that is not the
    default wins."""
    known = [f for f in families() if any(t in f.tasks for t in tasks)]
    others = [f for f in known if f is not default()]
    return others[0] if others else default()


def all_tasks() -> tuple[str, ...]:
    return tuple(t for f in families() for t in f.tasks)


def all_heldout() -> tuple[str, ...]:
    return tuple(t for f in families() for t in f.heldout)


def task_sets() -> dict[str, tuple[str, ...]]:
    """Names a `--tasks` option accepts for a set: each family's name (its held-out
    tasks) and its named sets."""
    out: dict[str, tuple[str, ...]] = {}
    for f in families():
        out.update(f.named_sets)
        out[f.name] = f.heldout
    return out


def normalise(name: str) -> str:
    """A task name as given on a command line -> the family's own spelling (a bare
    Meta-World name gets its suffix)."""
    if name in all_tasks():
        return name
    for f in families():
        if f.task_suffix and not name.endswith(f.task_suffix):
            return name + f.task_suffix
    return name


def report_groups() -> dict[str, tuple[str, ...]]:
    return {g: ts for f in families() for g, ts in f.report_groups.items()}


def paper_numbers() -> dict[str, dict[str, float]]:
    return {g: v for f in families() for g, v in f.paper.items()}


def caveats() -> tuple[tuple[str, str], ...]:
    return tuple(f.caveat for f in families() if f.caveat)
