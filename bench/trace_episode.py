"""Trace one oracle (or copy-demo) episode through the real `awda-run`, step by step.

Prints the plan the runtime prepared, then one line per stretch of the runtime's trace
(primitive, waypoint, status, first step, steps) with the tool centre point, the task's
object and the gripper opening where the stretch begins and ends. It is the tool for
"why does this task fail": the executor's view and the scene's side by side.

    MUJOCO_GL=egl PYTHONPATH=trainer .venv/bin/python bench/trace_episode.py \
        --task coffee-pull --seed 0 --episode 3 [--every 10]
"""

from __future__ import annotations

import tempfile

import numpy as np
from episode_args import episode_parser


def _fmt(v: list[float]) -> str:
    return "(" + ", ".join(f"{float(x):+.3f}" for x in v) + ")"


def trace(
    task: str, seed: int, episode: int, profile: str, runtime: str | None, every: int
):
    from awda.eval.episodes import EpisodeSpec, resolve_tasks, variation_seed
    from awda.eval.runner import EpisodeRunner, RunSettings
    from awda.eval.runtime_process import find_runtime

    (task,) = resolve_tasks(task)
    variation = variation_seed(seed, episode)
    with tempfile.TemporaryDirectory() as tmp:
        s = RunSettings.oracle(str(find_runtime(runtime)), profile, tmp)
        runner = EpisodeRunner(s)
        rolls: list = []
        run = runner.bridge.run
        runner.bridge.run = lambda *a, **k: rolls.append(run(*a, **k)) or rolls[-1]
        try:
            row = runner.run(
                EpisodeSpec(task, 0, variation, demo_path=None, demo_seed=None)
            )
        finally:
            runner.close()
    roll = rolls[0]
    tcp, obj, grip = np.asarray(roll.tcp), np.asarray(roll.obj), roll.grip
    print(
        f"{task} variation {variation}: success {row['success']}, steps {row['steps']}, "
        f"failure {row['failure']}, fit p95 {row['oracle_fit_cm']} cm, "
        f"expert success {row['expert']['success']} in {row['expert']['steps']} steps"
    )
    for i, w in enumerate(row["plan"]):
        print(f"  waypoint {i}: {_fmt(w['position'])} attributes {w['attributes']}")
    for prim, wp, status, first, n in row["trace"]:
        a, b = first, min(first + n, len(tcp) - 1)
        print(
            f"{first:4d}+{n:<4d} {prim:<8} wp {wp} {status:<22} tcp {_fmt(tcp[a])} -> "
            f"{_fmt(tcp[b])}  object {_fmt(obj[a])} -> {_fmt(obj[b])}  "
            f"gripper {grip[a]:.2f} -> {grip[b]:.2f}"
        )
    if every:
        for t in range(0, len(tcp), every):
            print(
                f"  step {t:4d} tcp {_fmt(tcp[t])} object {_fmt(obj[t])} "
                f"gripper {grip[t]:.2f}"
            )


def main() -> None:
    ap = episode_parser(__doc__)
    ap.add_argument("--every", type=int, default=0, help="also print every N-th step")
    a = ap.parse_args()
    trace(a.task, a.seed, a.episode, a.profile, a.runtime, a.every)


if __name__ == "__main__":
    main()
