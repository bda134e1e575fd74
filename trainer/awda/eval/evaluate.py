"""`awda eval`: plan episodes, resume, run them through the runtime, summarise."""

from __future__ import annotations

import json
import platform
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from awda.eval import results
from awda.eval.episodes import plan_episodes
from awda.eval.runner import RunSettings, run_episodes

# Policies without a model, run on the same episodes as the models they are shown beside.
BASELINES = ("copy-demo", "shift-demo")


def _digest(path: str | Path) -> str:
    import hashlib

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def check_setup(out: Path, runtime: str, profile: str) -> None:
    """`awda eval` resumes a folder only with the runtime and profile that ran its
    episodes: they would otherwise be reported as this setup's. A folder without episodes
    takes the setup given (`setup.json`); one with them and another binary or profile is
    refused."""
    from awda.link.manifest import write_atomic

    setup = {"runtime_sha256": _digest(runtime), "profile_sha256": _digest(profile)}
    path = out / "setup.json"
    if path.is_file() and results.done_keys(out / "episodes.jsonl"):
        before = json.loads(path.read_text())
        changed = [k.removesuffix("_sha256") for k, v in setup.items() if before.get(k) != v]
        if changed:
            raise ValueError(
                f"{out} holds episodes run with another {' and '.join(changed)}: "
                "pass a new --out (or delete the folder) to evaluate this one"
            )
        return
    write_atomic(path, (json.dumps(setup, indent=1) + "\n").encode())


def manifest_path(model: Path) -> Path:
    """`<model>.onnx.manifest.json` (what `awda export` writes), else `<name>.manifest.json`."""
    beside = Path(f"{model}.manifest.json")
    return beside if beside.exists() else model.with_suffix(".manifest.json")


def model_settings(model: Path) -> tuple[str, int]:
    """(model id, image size) from the manifest beside the ONNX file."""
    from awda.link.manifest import read_manifest

    if not model.is_file():
        raise FileNotFoundError(
            f"no model at {model}: train and export one with `make train`, "
            "or use the shipped models/metaworld-cpu.onnx"
        )
    if not manifest_path(model).is_file():
        raise FileNotFoundError(
            f"{model}: no manifest beside it ({model}.manifest.json); "
            "`awda export` writes one with each model"
        )
    man = read_manifest(manifest_path(model))
    if man.height != man.width:
        raise ValueError(f"{model}: non-square images ({man.height}x{man.width}) unsupported")
    return man.model_id, man.height


def evaluate(
    *,
    models: list[Path],
    oracle: bool,
    tasks: list[str],
    episodes: int,
    seed: int,
    workers: int,
    out: Path,
    data_root: Path | None,
    runtime: str,
    profile: str,
    pictures: bool = True,
    max_steps: int = 500,
    image_size: int = 112,
    timeouts: dict[str, float] | None = None,
    oracle_iters: int = 200,
    video_every: int = 0,
    record: Path | None = None,
    baselines: tuple[str, ...] = (),
    log: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Evaluate each model (and/or the oracle) on `tasks`; returns the summary."""
    out.mkdir(parents=True, exist_ok=True)
    path = out / "episodes.jsonl"
    results.repair_tail(path)
    done = results.done_keys(path)
    runs: list[tuple[RunSettings, list]] = []
    common = dict(
        runtime=runtime,
        profile=profile,
        out=str(out),
        pictures=pictures,
        max_steps=max_steps,
        timeouts=timeouts or {},
        oracle_iters=oracle_iters,
        video_every=video_every,
        record=str(record) if record else None,
    )
    if record and (workers != 1 or len(models) + oracle != 1):
        raise ValueError("recording needs one worker and one model (or the oracle alone)")
    if oracle:
        s = RunSettings(
            model=None,
            model_id="oracle",
            mode="oracle",
            image_size=image_size,
            render_size=image_size,
            **common,
        )
        runs.append((s, plan_episodes(tasks, episodes, seed, None, need_demo=False)))
    for name in baselines:  # the same episodes (variations and demos) as the models
        if name not in BASELINES:
            raise ValueError(f"unknown baseline {name!r} ({', '.join(BASELINES)})")
        specs = plan_episodes(tasks, episodes, seed, data_root, need_demo=True)
        size = _pool_frame_size(specs)
        s = RunSettings(
            model=None, model_id=name, mode=name, image_size=size, render_size=size, **common
        )
        runs.append((s, specs))
    for model in models:
        model_id, size = model_settings(model)
        if any(r.model_id == model_id for r, _ in runs):
            log(f"{model}: model {model_id} is already in this evaluation; skipped")
            continue
        specs = plan_episodes(tasks, episodes, seed, data_root, need_demo=True)
        s = RunSettings(
            model=str(model),
            model_id=model_id,
            mode="model",
            image_size=size,
            render_size=_pool_frame_size(specs),
            **common,
        )
        runs.append((s, specs))
    t0 = time.perf_counter()
    new = 0
    for s, specs in runs:
        todo = [e for e in specs if (s.model_id, s.mode, e.task, e.episode) not in done]
        log(
            f"{s.mode} {s.model_id}: {len(todo)} episodes to run "
            f"({len(specs) - len(todo)} already done)"
        )

        def on_row(row: dict[str, Any]) -> None:
            nonlocal new
            results.append_row(path, row)
            new += 1
            verdict = "ok  " if row["success"] else "FAIL"
            log(
                f"  {verdict} {row['task']} #{row['episode']} steps {row['steps']} "
                f"{row.get('failure') or ''} ({row.get('seconds', 0):.1f} s)"
            )

        if todo:
            run_episodes(todo, s, workers, on_row)
    wall = time.perf_counter() - t0
    keep = {(s.model_id, s.mode) for s, _ in runs}
    rows = [
        r
        for r in results.unique_rows(path)
        if (r["model"], r["mode"]) in keep and r["task"] in tasks and r["episode"] < episodes
    ]
    meta = {
        "command": "awda eval",
        "tasks": ",".join(tasks),
        "episodes per task": episodes,
        "seed": seed,
        "workers": workers,
        "machine": f"{platform.node()} ({platform.machine()}, {_cpus()} CPUs)",
        "runtime": runtime,
        "episodes run now": new,
        "episodes/s (this invocation)": round(new / wall, 3) if new and wall > 0 else None,
    }
    from awda.eval.summary import write_summary

    summary = write_summary(out, rows, meta)
    if pictures:
        from awda.eval.pictures import write_index

        write_index(out, rows)
    (out / "models.json").write_text(json.dumps([str(m) for m in models], indent=1) + "\n")
    return summary


def _pool_frame_size(specs: list) -> int:
    """The eval pool's frame size: scenes render o1 at it, as the training data did."""
    from awda.data.storage import load_trajectory

    frames = load_trajectory(specs[0].demo_path).frames
    if frames.shape[1] != frames.shape[2]:
        raise ValueError(f"{specs[0].demo_path}: non-square frames {frames.shape[1:3]}")
    return int(frames.shape[1])


def _cpus() -> int:
    import os

    return len(os.sched_getaffinity(0))
