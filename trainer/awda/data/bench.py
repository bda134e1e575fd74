"""`awda data bench`: time generation on a task subset and extrapolate to the full data set.

The full set (issue 3): 45 training tasks x 100 expert + 45 x 100 TS, plus the eval pool
5 x 100, at the preset's image size. Each part is timed on its own (wall clock, with the
worker pool's start-up included), so the estimate charges every part its own cost.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from awda.data import generate, splits
from awda.data.config import GenerationConfig

FULL_SET = (
    ("train", "expert", 45 * 100),
    ("train", "synth", 45 * 100),
    ("eval", "expert", 5 * 100),
)


def bench_part(
    split: str,
    origin: str,
    tasks: list[str],
    per_task: int,
    root: Path,
    cfg: GenerationConfig,
    workers: int,
) -> dict:
    jobs = generate.plan_jobs(split, origin, tasks, per_task, 0, cfg.chunk)
    t0 = time.perf_counter()
    res = generate.generate(jobs, root, cfg, workers=workers, progress=False)
    wall = time.perf_counter() - t0
    made = [r for r in res if r.seed is not None and not r.skipped]
    return {
        "split": split,
        "origin": origin,
        "tasks": len(tasks),
        "trajectories": len(made),
        "wall_s": round(wall, 2),
        "traj_per_s": round(len(made) / wall, 3),
        "cpu_s_per_traj": round(sum(r.cpu_seconds for r in made) / max(1, len(made)), 3),
        "mean_steps": round(sum(r.steps for r in made) / max(1, len(made)), 1),
        "attempts": sum(r.attempts for r in made),
    }


def run_bench(
    args: argparse.Namespace,
    cfg: GenerationConfig,
    tasks_of: Callable[[argparse.Namespace, str], list[str]],
) -> int:
    if args.tasks == "default":  # every 5th training task: a spread of kinds, cheap to run
        train_tasks = list(splits.TRAIN_TASKS[::5])
        eval_tasks = list(splits.HELDOUT_TASKS[:2])
    else:
        train_tasks = [t for t in tasks_of(args, "train") if t not in splits.HELDOUT_TASKS]
        eval_tasks = [t for t in tasks_of(args, "train") if t in splits.HELDOUT_TASKS]
    cfg_b = cfg if args.per_task >= cfg.chunk else _with_chunk(cfg, args.per_task)
    with tempfile.TemporaryDirectory(prefix="awda-bench-") as tmp:
        root = Path(args.out) if args.out else Path(tmp)
        parts = [
            bench_part(
                s,
                o,
                eval_tasks if s == "eval" else train_tasks,
                args.per_task,
                root,
                cfg_b,
                args.workers,
            )
            for s, o, _ in FULL_SET
        ]
    pairs = list(zip(FULL_SET, parts, strict=True))
    wall = sum(n / p["traj_per_s"] for (_, _, n), p in pairs)
    # CPU time does not count waiting for a shared core: the cost with the cores to ourselves.
    cpu = sum(n * p["cpu_s_per_traj"] for (_, _, n), p in pairs) / max(1, args.workers)
    result = {
        "image_size": cfg.image_size,
        "workers": args.workers,
        "chunk": cfg_b.chunk,
        "parts": parts,
        "full_set_trajectories": sum(n for *_, n in FULL_SET),
        "full_set_estimate_min": round(wall / 60, 1),
        "full_set_estimate_dedicated_min": round(cpu / 60, 1),
    }
    print(json.dumps(result, indent=1))
    if args.markdown:
        _append_markdown(Path(args.markdown), result)
    return 0


def _with_chunk(cfg: GenerationConfig, chunk: int) -> GenerationConfig:
    import dataclasses

    return dataclasses.replace(cfg, chunk=chunk)


def _append_markdown(path: Path, result: dict) -> None:
    lines = [
        f"\n`awda data bench` at {result['image_size']} px, {result['workers']} workers, "
        f"{result['chunk']} trajectories per env:\n",
        "| part | tasks | trajectories | wall s | traj/s | CPU s/traj | mean steps |",
        "|---|---|---|---|---|---|---|",
    ]
    for p in result["parts"]:
        lines.append(
            f"| {p['split']}/{p['origin']} | {p['tasks']} | {p['trajectories']} | "
            f"{p['wall_s']} | {p['traj_per_s']} | {p['cpu_s_per_traj']} | "
            f"{p['mean_steps']} |"
        )
    lines.append(
        f"\nFull set ({result['full_set_trajectories']} trajectories) estimate: "
        f"**{result['full_set_estimate_min']} min** at the measured wall-clock rate, "
        f"**{result['full_set_estimate_dedicated_min']} min** from CPU time with "
        f"{result['workers']} dedicated cores.\n"
    )
    with path.open("a") as f:
        f.write("\n".join(lines) + "\n")
