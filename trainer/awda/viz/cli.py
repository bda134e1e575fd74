"""`awda viz data`: PNG contact sheets of a trajectory data set (light imports only)."""

from __future__ import annotations

import argparse


def cmd_data(args: argparse.Namespace) -> int:
    from pathlib import Path

    from awda.data.storage import TrajectoryStore
    from awda.viz.contact import contact_sheet

    store = TrajectoryStore(args.root)
    tasks = args.tasks.split(",") if args.tasks else None
    out = Path(args.out)
    written = 0
    for split in [args.split] if args.split else sorted({e.split for e in store.entries()}):
        for origin in ("expert", "synth"):
            for task in store.tasks(split=split, origin=origin):
                if tasks and task not in tasks:
                    continue
                entries = store.entries(split=split, origin=origin, task=task)[: args.per_task]
                trajs = [store.load(e) for e in entries]
                path = contact_sheet(
                    trajs,
                    out / f"{split}-{origin}-{task}.png",
                    frames=args.frames,
                    scale=args.scale,
                )
                written += 1
                print(path)
    if not written:
        print("nothing matched")
        return 1
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("viz", help="pictures of data and results")
    sub = p.add_subparsers(dest="viz_command", required=True)
    d = sub.add_parser("data", help="contact sheets: frames, projected end-effector path, grasps")
    d.add_argument("root", help="data root")
    d.add_argument("--out", default="out/viz", help="folder for the PNGs")
    d.add_argument("--split", default=None)
    d.add_argument("--tasks", default=None, help="comma-separated task names (default: all)")
    d.add_argument("--per-task", type=int, default=3, help="rows (trajectories) per sheet")
    d.add_argument("--frames", type=int, default=8, help="frames per row")
    d.add_argument("--scale", type=int, default=2, help="pixel enlargement")
    d.set_defaults(func=cmd_data)
