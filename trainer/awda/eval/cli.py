"""`awda eval` (held-out closed-loop evaluation) and `awda predict` (one demo in, a plan
out), both through the `awda-run` binary. Heavy imports happen inside the handlers."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

# Exit status of `awda eval` and `awda demo`: 0 when every episode ran (a failed task
# included), FAULT_EXIT when some episode ended in a fault, 2 for a usage error.
FAULT_EXIT = 3
EXIT_STATUS_HELP = (
    "exit status: 0 when every episode ran to an outcome (failing the task is an outcome), "
    f"{FAULT_EXIT} when any episode ended in a fault (runtime crash or hang, garbage or an "
    "error from the runtime, a refused model, a bridge error), 2 for nothing to evaluate"
)
DEMO_EXIT_STATUS_HELP = (
    "exit status: 0 when the episode ran to an outcome (success or a failed task), "
    f"{FAULT_EXIT} when it ended in a fault (runtime crash or hang, garbage or an error "
    "from the runtime, a refused model, a bridge error)"
)


def _faults(summary: dict[str, Any]) -> dict[str, int]:
    """Fault reasons and their counts over every mode of an evaluation summary."""
    from awda.eval.results import is_fault

    out: dict[str, int] = {}
    for entry in summary.values():
        for reason, n in entry.get("failures", {}).items():
            if is_fault(reason):
                out[reason] = out.get(reason, 0) + n
    return out


def _checkpoint_models(args: argparse.Namespace, out: Path) -> list[Path]:
    """Export the run's last N (or listed) checkpoints; returns the ONNX paths."""
    from awda.export.run import export_run
    from awda.train.checkpoint import list_checkpoints

    run = Path(args.run)
    spec = args.checkpoints
    if spec in (None, "all"):
        ckpts = list_checkpoints(run / "checkpoints")
    elif spec.isdigit():
        ckpts = list_checkpoints(run / "checkpoints")[-int(spec) :]
    else:
        ckpts = [Path(p) for p in spec.split(",")]
    if not ckpts:
        raise FileNotFoundError(f"{run}: no checkpoints (train one with `awda train`)")
    models = []
    for ck in ckpts:
        target = out / "models" / f"{ck.stem}.onnx"
        if not target.exists():
            report = export_run(run, target, ck)
            print(f"exported {ck} -> {report['path']}")
        models.append(target)
    return models


def default_profile(tasks: str, metaworld: Path) -> Path:
    """The robot that executes the tasks: their family's profile when they all belong to
    one family other than the default one."""
    from awda.eval.episodes import resolve_tasks
    from awda.families import registry

    names = resolve_tasks(tasks)
    fam = registry.of_tasks(names)
    one = all(t in fam.tasks for t in names)
    return fam.profile if names and one and fam is not registry.default() else metaworld


def cmd_eval(args: argparse.Namespace) -> int:
    from awda.eval.episodes import resolve_tasks
    from awda.eval.evaluate import check_setup, evaluate
    from awda.eval.runtime_process import DEFAULT_PROFILE, find_runtime

    out = Path(args.out)
    models = [Path(args.model)] if args.model else []
    if args.run:
        models += _checkpoint_models(args, out)
    if not models and not args.oracle and not args.baseline:
        print("nothing to evaluate: give --model, --run [--checkpoints], --oracle or --baseline")
        return 2
    runtime = str(find_runtime(args.runtime))
    profile = args.profile or str(default_profile(args.tasks, DEFAULT_PROFILE))
    out.mkdir(parents=True, exist_ok=True)
    check_setup(out, runtime, profile)
    summary = evaluate(
        models=models,
        oracle=args.oracle,
        tasks=resolve_tasks(args.tasks),
        episodes=args.episodes,
        seed=args.seed,
        workers=args.workers,
        out=out,
        data_root=Path(args.data) if args.data else None,
        runtime=runtime,
        profile=profile,
        pictures=not args.no_pictures,
        video_every=args.video_every,
        max_steps=args.max_steps,
        baselines=tuple(args.baseline or ()),
    )
    print((out / "summary.md").read_text())
    if not summary:
        return 1
    faults = _faults(summary)
    if faults:
        listed = ", ".join(f"{k} {v}" for k, v in sorted(faults.items()))
        print(
            f"awda eval: episodes ended in a fault: {listed} (see {out}/episodes.jsonl)",
            file=sys.stderr,
        )
        return FAULT_EXIT
    return 0


def cmd_predict(args: argparse.Namespace) -> int:
    from awda.eval.predict import predict

    plan = predict(
        model=Path(args.model),
        demo=Path(args.demo),
        image=Path(args.image),
        camera=Path(args.camera),
        out=Path(args.out),
        runtime=args.runtime,
        profile=args.profile,
        engine=args.engine,
    )
    print(f"{len(plan['waypoints'])} waypoints -> {args.out}")
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from awda.eval.demo import SHIPPED, describe, run_demo
    from awda.eval.results import is_fault
    from awda.families import registry

    shipped = SHIPPED[args.family]
    row = run_demo(
        Path(args.model or shipped.model),
        registry.normalise(args.task or shipped.task),
        Path(args.out),
        seed=args.seed,
        record=Path(args.record) if args.record else None,
        runtime=args.runtime,
    )
    print(describe(row))
    if is_fault(row["failure"]):
        print(
            f"awda demo: the episode ended in a fault: {row.get('fault_detail')}", file=sys.stderr
        )
        return FAULT_EXIT
    return 0


def cmd_golden(args: argparse.Namespace) -> int:
    from awda.eval.golden import GOLDEN_ROOT, regenerate
    from awda.families import registry

    model, task = Path(args.model), registry.normalise
    try:
        changed = regenerate(model, task(args.task), task(args.oracle_task), args.overwrite)
    except FileExistsError as e:
        print(f"refused: {e}")
        return 1
    print(f"{GOLDEN_ROOT / model.stem}: {', '.join(changed) or 'unchanged'}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add `awda eval`, `awda predict`, `awda demo` and `awda golden`."""
    from awda.eval.demo import DEFAULT_MODEL, DEFAULT_TASK, SHIPPED

    d = subparsers.add_parser(
        "demo",
        help="the shipped model does one held-out episode",
        description="The shipped model does one held-out task episode through awda-run.",
        epilog=DEMO_EXIT_STATUS_HELP,
    )
    d.add_argument(
        "--family", default="metaworld", choices=sorted(SHIPPED), help="whose shipped model"
    )
    d.add_argument("--model", default=None, help="ONNX model (default: the family's)")
    d.add_argument("--task", default=None, help="held-out task (default: the family's)")
    d.add_argument("--seed", type=int, default=0, help="picks the variation")
    d.add_argument("--out", default="out/demo", help="output folder")
    d.add_argument("--record", default=None, help="awda-run --record FILE of the episode")
    d.add_argument("--runtime", default=None, help="awda-run binary (default: found)")
    d.set_defaults(func=cmd_demo)

    g = subparsers.add_parser("golden", help="regenerate a shipped model's golden outputs")
    g.add_argument("--model", default=str(DEFAULT_MODEL), help="ONNX model in models/")
    g.add_argument("--task", default=DEFAULT_TASK, help="held-out task of the model episode")
    g.add_argument("--oracle-task", default="pick-place-wall", help="task of the oracle episode")
    g.add_argument("--overwrite", action="store_true", help="replace goldens that changed")
    g.set_defaults(func=cmd_golden)

    e = subparsers.add_parser(
        "eval",
        help="closed-loop evaluation on held-out tasks via awda-run",
        description="Closed-loop evaluation on held-out tasks through awda-run.",
        epilog=EXIT_STATUS_HELP,
    )
    e.add_argument("--model", default=None, help="ONNX model (manifest beside it)")
    e.add_argument("--run", default=None, help="training run folder (with --checkpoints)")
    e.add_argument(
        "--checkpoints",
        default=None,
        help="with --run: N (the last N), 'all', or comma-separated files",
    )
    e.add_argument(
        "--oracle",
        action="store_true",
        help="also run oracle plans (5 waypoints fitted to the episode's expert)",
    )
    e.add_argument(
        "--baseline",
        action="append",
        choices=["copy-demo", "shift-demo"],
        help="also run a policy without a model on the same episodes: copy-demo = the "
        "demo's recorded path fitted with 5 waypoints and executed in the new scene; "
        "shift-demo = that path moved by the object's displacement (privileged)",
    )
    e.add_argument(
        "--tasks",
        default="heldout",
        help="'heldout' (Meta-World), 'pick-place' (Can -> bins 2, 3), 'train-probe' (ten "
        "training tasks, demos from the val split), 'train' (Meta-World's 45), 'all' (its "
        "50) or comma-separated names",
    )
    e.add_argument("--episodes", type=int, default=20, help="episodes per task")
    e.add_argument("--seed", type=int, default=0)
    e.add_argument("--workers", type=int, default=1, help="processes (one env + renderer each)")
    e.add_argument("--out", required=True, help="results folder (resumes if it exists)")
    e.add_argument(
        "--data",
        default="data/metaworld-small",
        help="data root holding the eval pool (demos of held-out tasks)",
    )
    e.add_argument(
        "--runtime",
        default=None,
        help="awda-run binary (default: $AWDA_RUN, then cargo target folders, then PATH)",
    )
    e.add_argument("--profile", default=None, help="robot profile TOML")
    e.add_argument("--max-steps", type=int, default=500)
    e.add_argument("--no-pictures", action="store_true")
    e.add_argument(
        "--video-every",
        type=int,
        default=0,
        help="also write a GIF per episode from every k-th step (0: none)",
    )
    e.set_defaults(func=cmd_eval)

    p = subparsers.add_parser("predict", help="one demo video + one scene image -> a plan")
    p.add_argument("--model", required=True, help="ONNX model (manifest beside it)")
    p.add_argument("--demo", required=True, help="video file or folder of frames")
    p.add_argument("--image", required=True, help="scene image (o1)")
    p.add_argument("--camera", required=True, help="JSON: the scene camera's 4x4 M")
    p.add_argument("--out", required=True, help="output folder (plan.json, plan.png)")
    p.add_argument("--runtime", default=None, help="awda-run binary (default: found)")
    p.add_argument("--profile", default=None, help="robot profile TOML")
    p.add_argument(
        "--engine",
        choices=["runtime", "onnx"],
        default="runtime",
        help="runtime (awda-run, the product path) or onnx (onnxruntime preview)",
    )
    p.set_defaults(func=cmd_predict)
