"""`awda demo`: the shipped model does one held-out task episode through `awda-run`.

On a fresh machine the only thing missing is a demonstration of the task: a few expert
demos of it are generated into the eval pool (held-out tasks are only ever demos).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from awda.eval.runtime_process import REPO

POOL_DEMOS = 2


@dataclass(frozen=True)
class Shipped:
    """A family's shipped model, the held-out task its demo runs, and how its demos are
    made: the `awda data` arguments, and the pool's subfolder they land in."""

    model: Path
    task: str
    data: tuple[str, ...]
    demo_folder: str = ""


SHIPPED = {
    "metaworld": Shipped(
        REPO / "models" / "metaworld-cpu.onnx",
        "button-press-v3",
        ("data", "metaworld", "--split", "eval", "--preset", "cpu"),
    ),
    # Sawyer demos, as the model was trained on; the Panda executes
    "pick-place": Shipped(
        REPO / "models" / "pick-place-cpu.onnx",
        "pp-can-bin2",
        ("data", "robosuite", "--robot", "sawyer", "--split", "eval", "--origin", "expert")
        + ("--preset", "medium"),
        "sawyer",
    ),
}
DEFAULT_MODEL, DEFAULT_TASK = SHIPPED["metaworld"].model, SHIPPED["metaworld"].task


def ensure_pool(root: Path, task: str, demos: int = POOL_DEMOS) -> Path:
    """Generates `demos` expert demos of `task` into the eval pool at `root` if missing;
    returns the folder that holds them (a data root)."""
    from awda.cli import main as awda_main
    from awda.data.storage import TrajectoryStore
    from awda.families import registry

    shipped = SHIPPED[registry.of_task(task).name]
    store = root / shipped.demo_folder
    if store.is_dir() and len(TrajectoryStore(store).entries(split="eval", task=task)) >= demos:
        return store
    args = [*shipped.data, "--tasks", task, "--per-task", str(demos), "--workers", "1"]
    awda_main([*args, "--out", str(root)])
    return store


def run_demo(
    model: Path,
    task: str,
    out: Path,
    seed: int = 0,
    record: Path | None = None,
    runtime: str | None = None,
) -> dict[str, Any]:
    """One episode of `task` with a fresh variation; returns its results row (a fault
    is in it as `failure`, see `awda.eval.outcome.is_fault`). `runtime`: the awda-run
    binary (None: found as `find_runtime` does)."""
    from awda.eval import results
    from awda.eval.evaluate import evaluate
    from awda.eval.runtime_process import find_runtime
    from awda.families import registry

    if not model.is_file():
        raise FileNotFoundError(f"{model}: no model (train one with 'make train')")
    pool = ensure_pool(out / "pool", task)
    episode = out / "episode"
    (episode / "episodes.jsonl").unlink(missing_ok=True)  # a demo always runs afresh
    evaluate(
        models=[model],
        oracle=False,
        tasks=[task],
        episodes=1,
        seed=seed,
        workers=1,
        out=episode,
        data_root=pool,
        runtime=str(find_runtime(runtime)),
        profile=str(registry.of_task(task).profile),
        record=record,
        log=lambda _: None,
    )
    (row,) = results.unique_rows(episode / "episodes.jsonl")
    row["picture"] = str(episode / row["picture"])
    return row


def describe(row: dict[str, Any]) -> str:
    """What a newcomer needs to see: the verdict, the plan's primitives, the picture."""
    verdict = "SUCCESS" if row["success"] else f"failure ({row['failure']})"
    prims = " -> ".join(f"{p}@{w}" for p, w, *_ in row["trace"] if p != "Hold")
    return (
        f"{row['task']} (variation {row['variation']}, demo {row['demo_seed']}): {verdict} "
        f"in {row['steps']} steps\n  primitives: {prims}\n  picture: {row['picture']}"
    )
