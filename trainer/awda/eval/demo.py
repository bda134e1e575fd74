"""`awda demo`: the shipped model does one held-out task episode through `awda-run`.

On a fresh machine the only thing missing is a demonstration of the task: a few expert
demos of it are generated into the eval pool (held-out tasks are only ever demos).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from awda.eval.runtime_process import DEFAULT_PROFILE, REPO

DEFAULT_MODEL = REPO / "models" / "metaworld-cpu.onnx"
DEFAULT_TASK = "button-press-v3"
POOL_DEMOS = 2


def ensure_pool(root: Path, task: str, demos: int = POOL_DEMOS) -> None:
    """Generates `demos` expert demos of `task` into the eval pool at `root` if missing."""
    from awda.cli import main as awda_main
    from awda.data.storage import TrajectoryStore

    if root.is_dir() and len(TrajectoryStore(root).entries(split="eval", task=task)) >= demos:
        return
    args = ["data", "metaworld", "--split", "eval", "--preset", "cpu", "--tasks", task]
    awda_main(args + ["--per-task", str(demos), "--workers", "1", "--out", str(root)])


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

    if not model.is_file():
        raise FileNotFoundError(f"{model}: no model (train one with 'make train')")
    pool = out / "pool"
    ensure_pool(pool, task)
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
        profile=str(DEFAULT_PROFILE),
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
