"""`awda data ...`: generate, check and benchmark trajectory data sets (light imports only)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from awda.data.config import GenerationConfig
    from awda.data.generate import Job, SlotResult
    from awda.families.family import Family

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
        "--config", default=None, help="data config YAML (default: the family's presets file)"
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


def _config(args: argparse.Namespace) -> GenerationConfig:
    import dataclasses

    from awda.data.config import load_config

    cfg = load_config(args.config, args.preset)
    if args.image_size:
        cfg = dataclasses.replace(cfg, image_size=args.image_size)
    return cfg


def _family(args: argparse.Namespace) -> Family:
    from awda.families import registry

    return registry.get(getattr(args, "family", None) or registry.default().name)


def _tasks(args: argparse.Namespace, split: str) -> list[str]:
    if args.tasks == "default":
        return list(_family(args).tasks_for_split(split))
    return [t.strip() for t in args.tasks.split(",") if t.strip()]


def _allowed(task: str, split: str, origin: str) -> bool:
    from awda.data import splits

    try:
        splits.check_allowed(task, split, origin)
    except splits.SplitViolation:
        return False
    return True


def plan(args: argparse.Namespace, cfg: GenerationConfig) -> list[Job]:
    """The job list of a request (the same for every robot); raises SplitViolation for
    a task the split rules forbid or one of another family (before any work)."""
    from awda.data import generate as gen
    from awda.data import splits

    family = _family(args)
    jobs = []
    for split, origin, key in _parts(args):
        n = args.per_task if args.per_task is not None else cfg.per_task[key]
        tasks = _tasks(args, split)
        unknown = [t for t in tasks if t not in family.tasks]
        if unknown:
            if unknown[0] not in splits.KNOWN_TASKS:
                raise splits.SplitViolation(splits.unknown_task(unknown[0]))
            raise splits.SplitViolation(f"not {family.name} tasks: {', '.join(unknown)}")
        if args.split == "all":  # each listed task goes where it belongs (train or eval)
            tasks = [t for t in tasks if _allowed(t, split, origin)]
        jobs += gen.plan_jobs(split, origin, tasks, n, args.seed, cfg.chunk)
    return jobs


def write_shard_log(
    out: Path,
    shard: tuple[int, int],
    results: list[SlotResult],
    cfg: GenerationConfig,
    family: Family,
    robot: str,
) -> dict[str, Any]:
    """ROOT/_logs/shard-i-of-n.json: what this run made, skipped and failed."""
    import json

    from awda.data import generate as gen

    where = {id(r): f"{r.split}/{r.origin}/{r.task}#{r.slot}" for r in results}
    failed = [r for r in results if r.seed is None]
    summary = {
        **({"robot": robot} if len(family.robots) > 1 else {}),
        "shard": f"{shard[0]}/{shard[1]}",
        "generated": sum(r.seed is not None and not r.skipped for r in results),
        "skipped_existing": sum(r.skipped for r in results),
        "failed_slots": len(failed),
        "failed": [where[id(r)] for r in failed],
        "attempts": sum(r.attempts for r in results if not r.skipped),
        "errors": [f"{where[id(r)]}: {r.error}" for r in results if r.error],
        "provenance": gen.provenance(cfg, family, robot),
    }
    logs = out / "_logs"
    logs.mkdir(parents=True, exist_ok=True)
    (logs / f"shard-{shard[0]}-of-{shard[1]}.json").write_text(json.dumps(summary, indent=1))
    return summary


def cmd_generate(args: argparse.Namespace) -> int:
    """`awda data <family command>`: every robot of the request, one data root each."""
    from awda.data import generate as gen
    from awda.data.splits import SplitViolation

    family = _family(args)
    cfg = _config(args)
    try:
        jobs = plan(args, cfg)
    except SplitViolation as e:
        print(f"refused: {e}")
        return 2
    jobs = gen.shard_jobs(jobs, *args.shard)
    status = 0
    for robot in getattr(args, "robot", None) or family.robots[:1]:
        out = family.data_root(args.out, robot)
        worker = gen.worker_factory(family.name, robot)
        results = gen.generate(jobs, out, cfg, workers=args.workers, worker_cls=worker)
        summary = write_shard_log(out, args.shard, results, cfg, family, robot)
        for line in summary["errors"][:10]:
            print(f"error: {line}")
        prefix = f"{robot}: " if len(family.robots) > 1 else ""
        print(
            f"{prefix}{summary['generated']} generated in {summary['attempts']} attempts, "
            f"{summary['skipped_existing']} already there, {summary['failed_slots']} slots "
            f"failed, {len(summary['errors'])} attempts raised -> {out}"
        )
        status = 1 if summary["failed_slots"] else status
    return status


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
        grasped[(e.split, e.origin)] += int(t.attributes[:, 0].any())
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

    from awda.families import registry

    for family in registry.families():
        _register_family(sub, family)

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


def _robots(family: Family) -> Any:
    """The `--robot` parser of a family with several robots."""

    def parse(text: str) -> list[str]:
        names = family.robots if text == "both" else [t.strip() for t in text.split(",")]
        bad = [n for n in names if n not in family.robots]
        if bad or not names:
            have = ", ".join(family.robots)
            raise argparse.ArgumentTypeError(f"--robot: {text!r} (have {have}, both)")
        return list(names)

    return parse


def _register_family(sub: argparse._SubParsersAction, family: Family) -> None:
    g = sub.add_parser(family.command, help=family.help)
    _add_common(g)
    g.set_defaults(config=str(family.data_config), workers=family.default_workers)
    if len(family.robots) > 1:
        names = ", ".join(family.robots)
        g.add_argument("--robot", type=_robots(family), default=list(family.robots),
                       help=f"{names}, a comma list or both (default both)")  # fmt: skip
    g.add_argument("--split", choices=["train", "val", "eval", "all"], required=True)
    g.add_argument("--origin", choices=["expert", "synth", "both"], default=None,
                   help="default: both with --split all, else expert")  # fmt: skip
    g.add_argument(
        "--per-task", type=int, default=None, help="trajectories per task (default: the preset's)"
    )
    out_help = "data root" + ("; each robot writes OUT/<robot>" if len(family.robots) > 1 else "")
    g.add_argument("--out", required=True, help=out_help)
    g.add_argument("--shard", type=_shard, default=(0, 1), help="i/n: run shard i of n")
    g.add_argument(
        "--seed", type=int, default=0, help="first trajectory slot (variation seeds follow from it)"
    )
    g.set_defaults(func=cmd_generate, family=family.name)
