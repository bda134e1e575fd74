"""`awda data ...`: generate, check and benchmark trajectory data sets (light imports only)."""

from __future__ import annotations

import argparse

# What `--split all` generates: (split, origin, key of the preset's per_task).
ALL_PARTS = (
    ("train", "expert", "train"),
    ("train", "synth", "synth"),
    ("val", "expert", "val"),
    ("eval", "expert", "eval"),
)


def _parts(args: argparse.Namespace) -> list[tuple[str, str, str]]:
    """(split, origin, per_task key) to generate. `--origin` defaults to everything for
    `--split all` and to expert for one split; given, it narrows either."""
    origin = args.origin or ("both" if args.split == "all" else "expert")
    if args.split == "all":
        return [p for p in ALL_PARTS if origin in ("both", p[1])]
    origins = ["expert", "synth"] if origin == "both" else [origin]
    return [(args.split, o, "synth" if o == "synth" else args.split) for o in origins]


def _shard(text: str) -> tuple[int, int]:
    try:
        i, n = (int(x) for x in text.split("/"))
    except ValueError as e:
        raise argparse.ArgumentTypeError(f"--shard wants i/n, got {text!r}") from e
    if not 0 <= i < n:
        raise argparse.ArgumentTypeError(f"--shard {text}: need 0 <= i < n")
    return i, n


def _add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--config", default=None, help="data config YAML (default configs/data/metaworld.yaml)"
    )
    p.add_argument(
        "--preset", default="cpu", help="preset in the config (quick, small, cpu, paper)"
    )
    p.add_argument(
        "--tasks",
        default="default",
        help="comma-separated task names, or 'default' (the split's own list)",
    )
    p.add_argument("--workers", type=int, default=2, help="worker processes (one renderer each)")
    p.add_argument("--image-size", type=int, default=None, help="override the preset's image size")


def _config(args: argparse.Namespace):
    import dataclasses

    from awda.data.config import load_config

    cfg = load_config(args.config, args.preset)
    if args.image_size:
        cfg = dataclasses.replace(cfg, image_size=args.image_size)
    return cfg


def _tasks(args: argparse.Namespace, split: str) -> list[str]:
    from awda.data import splits

    if args.tasks == "default":
        return list(splits.tasks_for_split(split))
    return [t.strip() for t in args.tasks.split(",") if t.strip()]


def _allowed(task: str, split: str, origin: str) -> bool:
    from awda.data import splits

    if task not in splits.ALL_TASKS:
        raise splits.SplitViolation(f"unknown task {task!r}")
    try:
        splits.check_allowed(task, split, origin)
    except splits.SplitViolation:
        return False
    return True


def cmd_metaworld(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path

    from awda.data import generate as gen
    from awda.data.splits import SplitViolation

    cfg = _config(args)
    try:
        jobs = []
        for split, origin, key in _parts(args):
            n = args.per_task if args.per_task is not None else cfg.per_task[key]
            tasks = _tasks(args, split)
            if args.split == "all":  # each listed task goes where it belongs (train or eval)
                tasks = [t for t in tasks if _allowed(t, split, origin)]
            jobs += gen.plan_jobs(split, origin, tasks, n, args.seed, cfg.chunk)
    except SplitViolation as e:
        print(f"refused: {e}")
        return 2
    shard_i, shard_n = args.shard
    jobs = gen.shard_jobs(jobs, shard_i, shard_n)
    out = Path(args.out)
    results = gen.generate(jobs, out, cfg, workers=args.workers)
    made = [r for r in results if r.seed is not None and not r.skipped]
    failed = [r for r in results if r.seed is None]
    errors = [f"{r.split}/{r.origin}/{r.task}#{r.slot}: {r.error}" for r in results if r.error]
    summary = {
        "shard": f"{shard_i}/{shard_n}",
        "generated": len(made),
        "skipped_existing": sum(r.skipped for r in results),
        "failed_slots": len(failed),
        "failed": [f"{r.split}/{r.origin}/{r.task}#{r.slot}" for r in failed],
        "errors": errors,
        "provenance": gen.provenance(cfg),
    }
    logs = out / "_logs"
    logs.mkdir(parents=True, exist_ok=True)
    (logs / f"shard-{shard_i}-of-{shard_n}.json").write_text(json.dumps(summary, indent=1))
    for line in errors[:10]:
        print(f"error: {line}")
    print(
        f"{len(made)} generated, {summary['skipped_existing']} already there, "
        f"{len(failed)} slots failed, {len(errors)} attempts raised -> {out}"
    )
    return 1 if failed else 0


def cmd_check(args: argparse.Namespace) -> int:
    from collections import Counter

    from awda.data import splits
    from awda.data.storage import CorruptTrajectoryError, TrajectoryStore

    try:
        store = TrajectoryStore(args.root)
    except (FileNotFoundError, splits.SplitViolation) as err:
        print(f"BAD {err}")
        return 1
    bad = 0
    counts: Counter = Counter()
    grasped: Counter = Counter()
    for e in store.entries():
        try:
            splits.check_allowed(e.task, e.split, e.origin)
            t = store.load(e)
        except (CorruptTrajectoryError, splits.SplitViolation) as err:
            print(f"BAD {err}")
            bad += 1
            continue
        counts[(e.split, e.origin)] += 1
        grasped[(e.split, e.origin)] += int(t.attributes.any())
    for (split, origin), n in sorted(counts.items()):
        g = grasped[(split, origin)]
        print(f"{split:5s} {origin:6s} {n:6d} trajectories, {g} with a grasp")
    print(f"{len(store)} files, {bad} bad")
    return 1 if bad else 0


def cmd_remine(args: argparse.Namespace) -> int:
    from awda.data.remine import remine

    seen, changed = remine(args.root, _config(args).mining)
    print(f"{seen} expert trajectories, {changed} re-labelled")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from awda.data.bench import run_bench

    return run_bench(args, _config(args), _tasks)


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("data", help="trajectory data sets")
    sub = p.add_subparsers(dest="data_command", required=True)

    g = sub.add_parser("metaworld", help="generate Meta-World expert / TS trajectories")
    _add_common(g)
    g.add_argument("--split", choices=["train", "val", "eval", "all"], required=True)
    g.add_argument("--origin", choices=["expert", "synth", "both"], default=None,
                   help="default: both with --split all, else expert")  # fmt: skip
    g.add_argument(
        "--per-task", type=int, default=None, help="trajectories per task (default: the preset's)"
    )
    g.add_argument("--out", required=True, help="data root folder")
    g.add_argument("--shard", type=_shard, default=(0, 1), help="i/n: run shard i of n")
    g.add_argument(
        "--seed", type=int, default=0, help="first trajectory slot (variation seeds follow from it)"
    )
    g.set_defaults(func=cmd_metaworld)

    from awda.data.robosuite_cli import register_robosuite  # the pick-place family

    register_robosuite(sub)

    c = sub.add_parser("check", help="verify every trajectory file of a data root")
    c.add_argument("root")
    c.set_defaults(func=cmd_check)

    r = sub.add_parser("remine", help="recompute mined attributes with the config's settings")
    r.add_argument("root")
    r.add_argument("--config", default=None)
    r.add_argument("--preset", default="cpu")
    r.add_argument("--image-size", type=int, default=None)
    r.set_defaults(func=cmd_remine)

    b = sub.add_parser("bench", help="measure generation throughput, extrapolate the full set")
    _add_common(b)
    b.add_argument("--per-task", type=int, default=4)
    b.add_argument("--out", default=None, help="where to write (default: a temp folder)")
    b.add_argument("--markdown", default=None, help="append the result table to this file")
    b.set_defaults(func=cmd_bench)
