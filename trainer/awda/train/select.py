"""Which of a run's weights it exports: the optimiser's or their moving average.

Neither wins every run: the average doubled a 1340-step run's held-out success and cost
two 780-step runs 0.11 and 0.055 (it lags a model that is still improving). The offline
interaction-point figures picked the wrong one in two of those three runs; closed-loop
success on new variations of training tasks (the probe's ten, never a held-out task)
picked the right one in all three (docs/BENCHMARKS.md, "choosing the weights"). So after
training both are exported, run on those tasks through `awda-run`, and the one with more
successes is the run's model (a tie keeps the average). `selection.json` records it.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from awda.link.manifest import write_atomic

SELECTION = "selection.json"
CANDIDATES = ("ema", "raw")  # a tie goes to the first
PROBE = "train-probe"

# Successes per candidate's model file, on the same episodes for every candidate.
Scorer = Callable[[dict[str, Path]], dict[str, int]]


def probe_tasks() -> list[str]:
    """The tasks the choice is made on: the family's probe set of training tasks."""
    from awda.eval.episodes import resolve_tasks

    return resolve_tasks(PROBE)


def _record(run_dir: Path, step: int) -> dict | None:
    """The run's choice for its checkpoint at `step`; None if absent, stale or broken."""
    try:
        sel = json.loads((Path(run_dir) / SELECTION).read_text())
    except (OSError, ValueError):
        return None
    ok = isinstance(sel, dict) and sel.get("step") == step and sel.get("weights") in CANDIDATES
    return sel if ok else None


def chosen_weights(run_dir: Path, step: int) -> str:
    """The weights `select` chose for this run's checkpoint at `step`, else "auto"."""
    sel = _record(run_dir, step)
    return sel["weights"] if sel else "auto"


def resolve_weights(run_dir: Path, state: dict, which: str = "auto") -> str:
    """`which` made concrete: for "auto", what `select_weights` chose for this checkpoint,
    else the average where the run kept one."""
    if which != "auto":
        return which
    chosen = chosen_weights(run_dir, int(state["step"]))
    return chosen if chosen != "auto" else ("ema" if "ema" in state else "raw")


def selection_line(run_dir: Path, step: int) -> str:
    """One sentence on how this checkpoint's weights were chosen ("" if they were not)."""
    sel = _record(run_dir, step)
    if not sel or "successes" not in sel:
        return ""
    counts = ", ".join(f"{w} {n}" for w, n in sel["successes"].items())
    return (
        f"weights: {sel['weights']}, chosen by closed-loop successes on new variations "
        f"of the probe's training tasks ({counts} of {sel.get('episodes', '?')} episodes each)"
    )


def select_weights(
    run_dir: Path, score: Scorer, episodes: int, log: Callable[[str], None] = print
) -> dict:
    """Export both candidates of the newest checkpoint, score them (`episodes` each, the
    same ones), record the winner."""
    from awda.export.run import export_run
    from awda.train.checkpoint import list_checkpoints, load_checkpoint

    run_dir = Path(run_dir)
    ckpts = list_checkpoints(run_dir / "checkpoints")
    if not ckpts:
        raise FileNotFoundError(f"{run_dir}: no checkpoint to choose weights from")
    state = load_checkpoint(ckpts[-1])
    step = int(state["step"])
    if "ema" not in state:
        return {"step": step, "weights": "raw"}  # the run kept no average
    models = {}
    for which in CANDIDATES:
        out = run_dir / "select" / f"{which}-s{step}.onnx"
        if not out.is_file():
            export_run(run_dir, out, checkpoint=ckpts[-1], weights=which)
        models[which] = out
    log(f"choosing the weights: {episodes} episodes for each of {', '.join(CANDIDATES)}")
    successes = score(models)
    best = max(CANDIDATES, key=lambda w: (successes[w], -CANDIDATES.index(w)))
    sel = {"step": step, "weights": best, "successes": successes, "episodes": episodes}
    write_atomic(run_dir / SELECTION, (json.dumps(sel, indent=1) + "\n").encode())
    log(f"weights: {best} ({', '.join(f'{w} {successes[w]}' for w in CANDIDATES)} successes)")
    return sel


def probe_scorer(run_dir: Path, data_root: Path, episodes: int, seed: int, workers: int) -> Scorer:
    """Closed-loop successes on the probe's training tasks through `awda-run`, `episodes`
    per task."""

    def score(models: dict[str, Path]) -> dict[str, int]:
        from awda.eval import results
        from awda.eval.cli import default_profile
        from awda.eval.evaluate import evaluate, model_settings
        from awda.eval.runtime_process import DEFAULT_PROFILE, find_runtime

        tasks = probe_tasks()
        out = Path(run_dir) / "select" / "probe"
        evaluate(
            models=list(models.values()),
            oracle=False,
            tasks=tasks,
            episodes=episodes,
            seed=seed,
            workers=workers,
            out=out,
            data_root=Path(data_root),
            runtime=str(find_runtime()),
            profile=str(default_profile(PROBE, DEFAULT_PROFILE)),
            pictures=False,
            log=lambda _: None,
        )
        rows = results.unique_rows(out / "episodes.jsonl")
        return {
            w: _successes(rows, model_settings(m)[0], tasks, episodes) for w, m in models.items()
        }

    return score


def _successes(rows: list[dict[str, Any]], model_id: str, tasks: list[str], episodes: int) -> int:
    return sum(
        bool(r["success"])
        for r in rows
        if r["model"] == model_id and r["task"] in tasks and r["episode"] < episodes
    )
