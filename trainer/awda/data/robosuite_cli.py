"""`awda data robosuite ...`: pick-place trajectories through the same engine (light imports).

Same options and exit codes as `awda data metaworld` (docs/DATA.md), plus `--robot`;
each robot writes `OUT/<robot>/...`, an ordinary data root.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from awda.data.config import DataConfig
    from awda.data.generate import Job

DEFAULT_CONFIG = Path(__file__).resolve().parents[3] / "configs" / "data" / "robosuite.yaml"


def _robots(text: str) -> list[str]:
    from awda.data.robosuite_generate import ROBOTS

    names = list(ROBOTS) if text == "both" else [t.strip() for t in text.split(",") if t.strip()]
    bad = [n for n in names if n not in ROBOTS]
    if bad or not names:
        raise argparse.ArgumentTypeError(f"--robot: {text!r} (have {', '.join(ROBOTS)}, both)")
    return names


def _tasks(args: argparse.Namespace, split: str) -> list[str]:
    from awda.data import splits

    if args.tasks == "default":
        return list(splits.tasks_for_split(split, family="pick-place"))
    return [t.strip() for t in args.tasks.split(",") if t.strip()]


def _allowed(task: str, split: str, origin: str) -> bool:
    from awda.data import splits

    try:
        splits.check_allowed(task, split, origin)
    except splits.SplitViolation:
        return False
    return True


def plan(args: argparse.Namespace, cfg: DataConfig) -> list[Job]:
    """The job list of a request (the same for every robot); raises SplitViolation."""
    from awda.data import generate as gen
    from awda.data.cli import _parts
    from awda.data.splits import SplitViolation
    from awda.families.pick_place import tasks as rt

    jobs = []
    for split, origin, key in _parts(args):
        n = args.per_task if args.per_task is not None else cfg.per_task[key]
        tasks = _tasks(args, split)
        unknown = [t for t in tasks if not rt.is_pick_place(t) or t not in rt.PP_TASKS]
        if unknown:
            raise SplitViolation(f"not pick-place tasks: {', '.join(unknown)}")
        if args.split == "all":  # each listed task goes where it belongs (train or eval)
            tasks = [t for t in tasks if _allowed(t, split, origin)]
        jobs += gen.plan_jobs(split, origin, tasks, n, args.seed, cfg.chunk)
    return jobs


def cmd_robosuite(args: argparse.Namespace) -> int:
    import json

    from awda.data import generate as gen
    from awda.data import robosuite_generate as rg
    from awda.data.cli import _config
    from awda.data.splits import SplitViolation

    cfg = _config(args)
    try:
        jobs = plan(args, cfg)
    except SplitViolation as e:
        print(f"refused: {e}")
        return 2
    shard_i, shard_n = args.shard
    jobs = gen.shard_jobs(jobs, shard_i, shard_n)
    status = 0
    for robot in args.robot:
        out = rg.robot_root(args.out, robot)
        results = gen.generate(
            jobs, out, cfg, workers=args.workers, worker_cls=rg.worker_factory(robot)
        )
        made = [r for r in results if r.seed is not None and not r.skipped]
        failed = [r for r in results if r.seed is None]
        tries = sum(r.attempts for r in results if not r.skipped)
        summary = {
            "robot": robot,
            "shard": f"{shard_i}/{shard_n}",
            "generated": len(made),
            "skipped_existing": sum(r.skipped for r in results),
            "failed_slots": len(failed),
            "failed": [f"{r.split}/{r.origin}/{r.task}#{r.slot}" for r in failed],
            "attempts": tries,
            "errors": [f"{r.task}#{r.slot}: {r.error}" for r in results if r.error],
            "provenance": gen.provenance(cfg),
        }
        logs = out / "_logs"
        logs.mkdir(parents=True, exist_ok=True)
        (logs / f"shard-{shard_i}-of-{shard_n}.json").write_text(json.dumps(summary, indent=1))
        print(
            f"{robot}: {len(made)} generated in {tries} attempts, "
            f"{summary['skipped_existing']} already there, {len(failed)} slots failed -> {out}"
        )
        status = 1 if failed else status
    return status


def register_robosuite(sub: argparse._SubParsersAction) -> None:
    from awda.data.cli import _add_common, _shard

    g = sub.add_parser("robosuite", help="generate robosuite pick-place trajectories")
    _add_common(g)
    g.set_defaults(config=str(DEFAULT_CONFIG), workers=1)
    g.add_argument("--robot", type=_robots, default=["sawyer", "panda"],
                   help="sawyer, panda, a comma list or both (default both)")  # fmt: skip
    g.add_argument("--split", choices=["train", "val", "eval", "all"], required=True)
    g.add_argument("--origin", choices=["expert", "synth", "both"], default=None,
                   help="default: both with --split all, else expert")  # fmt: skip
    g.add_argument("--per-task", type=int, default=None)
    g.add_argument("--out", required=True, help="data root; each robot writes OUT/<robot>")
    g.add_argument("--shard", type=_shard, default=(0, 1), help="i/n: run shard i of n")
    g.add_argument("--seed", type=int, default=0, help="first trajectory slot")
    g.set_defaults(func=cmd_robosuite)
