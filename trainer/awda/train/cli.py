"""`awda train`: data if missing, then training (DDP under torchrun), then export.

`make train` runs `awda train --preset cpu`; CI runs the `quick` preset.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any


def _has_training_data(root: Path) -> bool:
    return root.is_dir() and any(root.glob("train/expert/*/*.npz"))


def _ensure_data(cfg, args: argparse.Namespace) -> None:  # noqa: ANN001
    """Write synthetic data or generate Meta-World data when the root has none."""
    root = Path(cfg.data.root)
    demos = cfg.data.demo_root
    if demos and not _has_training_data(Path(demos)):
        raise SystemExit(f"no training demonstrations at {demos} (data.demo_root)")
    if _has_training_data(root):
        return
    if args.synthetic:
        from awda.train.synthetic import write_dataset

        write_dataset(root, size=cfg.model.image_size)
        return
    if args.no_generate or not cfg.data.generate_preset:
        raise SystemExit(f"no training data at {root} (and generation is off)")
    if int(os.environ.get("WORLD_SIZE", "1")) > 1:
        raise SystemExit(f"no training data at {root}: generate it before torchrun")
    from awda.cli import main as awda_main

    print(f"no data at {root}: generating the {cfg.data.generate_preset!r} data set")
    status = awda_main(
        [
            "data",
            "metaworld",
            "--preset",
            cfg.data.generate_preset,
            "--split",
            "all",
            "--out",
            str(root),
            "--workers",
            str(args.workers),
        ]
    )
    if not _has_training_data(root):  # a few failed slots (status 1) are fine
        raise SystemExit(f"data generation failed (status {status})")


def _mean_of_last(path: Path, k: int) -> dict[str, float]:
    """DESIGN.md reports offline metrics as the mean over the last checkpoints."""
    import csv

    if not path.exists():
        return {}
    with path.open() as f:
        rows = [r for r in csv.DictReader(f) if r["step"] != "0"][-k:]
    if not rows:
        return {}
    mean = {
        key: sum(float(r[key]) for r in rows) / len(rows) for key in ("soft_dtw", "within_10cm")
    }
    return {**mean, "n": float(len(rows))}


def _select(cfg: Any, run_dir: Path) -> None:
    """Choose the exported weights by closed-loop success (train/select.py); without
    `awda-run` say so and keep the average."""
    from awda.eval.runtime_process import find_runtime
    from awda.train.select import probe_scorer, probe_tasks, select_weights

    try:
        find_runtime()
    except FileNotFoundError as e:
        print(f"weights: the average, not chosen by closed loop ({e})")
        return
    n = cfg.select_episodes
    score = probe_scorer(run_dir, Path(cfg.data.root), n, cfg.select_seed, cfg.threads)
    try:
        select_weights(run_dir, score, n * len(probe_tasks()))
    except (OSError, ValueError, RuntimeError) as e:  # the run itself is safe in its checkpoints
        print(f"weights: the average, the closed-loop choice failed ({e})")


def cmd_train(args: argparse.Namespace) -> int:
    """Resolve the config, make sure data exists, train, export."""
    from awda.train.config import load_config

    overrides = list(args.set or [])
    pairs = [("data.root", args.data), ("data.demo_root", args.demos)]
    pairs += [("steps", args.steps), ("minutes", args.minutes), ("ablation", args.ablation)]
    for key, val in pairs:
        if val is not None:
            overrides.append(f"{key}={val}")
    cfg = load_config(args.preset, overrides).resolved()
    run_dir = Path(
        args.run_dir
        or f"runs/{cfg.preset}" + ("" if cfg.ablation == "full" else f"-{cfg.ablation}")
    )
    _ensure_data(cfg, args)

    from awda.train.loop import train

    train(cfg, run_dir, init=args.init)
    if int(os.environ.get("RANK", "0")) != 0:
        return 0
    for split in ("val", "eval"):
        m = _mean_of_last(run_dir / f"{split}.csv", 3)
        if m:
            note = " (monitoring only)" if split == "eval" else ""
            print(
                f"{split}{note}, mean of the last {int(m['n'])} validations: soft-DTW "
                f"{m['soft_dtw']:.3f}, interaction point within 10 cm {m['within_10cm']:.2f}"
            )
    if cfg.ema and cfg.select_episodes > 0:
        _select(cfg, run_dir)
    from awda.train.report import write_report

    print(f"report: {write_report(run_dir)}")
    if args.no_export:
        return 0
    from awda.export.run import export_run

    out = args.export_to
    if args.make and not out:  # `make train`: the model that `make demo` and `make eval` use
        out = f"models/metaworld-{cfg.preset}.onnx"
    report = export_run(run_dir, out)
    print(
        f"model: {report['path']}\nmanifest: {report['path']}.manifest.json\n"
        f"export check: max |onnxruntime - torch| {report['max_abs_error']:.2g}"
    )
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add `awda train`."""
    p = subparsers.add_parser("train", help="train the waypoint model (data, train, export)")
    p.add_argument("--preset", default="cpu", help="quick, cpu, paper, or a YAML file")
    p.add_argument(
        "--run-dir",
        default=None,
        help="run folder (default runs/<preset>); an existing one is resumed",
    )
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override a setting, e.g. --set loss.attr_weight=0.05 (repeatable)",
    )
    p.add_argument("--data", default=None, help="data root (overrides data.root)")
    p.add_argument(
        "--demos", default=None, help="demonstrations' data root (overrides data.demo_root)"
    )
    p.add_argument("--steps", type=int, default=None)
    p.add_argument(
        "--minutes",
        type=float,
        default=None,
        help="wall-clock budget of training (resumes count what earlier parts used)",
    )
    p.add_argument(
        "--ablation", default=None, help="full, no_adm, no_ts, single_head, only_waypoints"
    )
    p.add_argument("--workers", type=int, default=2, help="data-generation worker processes")
    p.add_argument("--no-generate", action="store_true", help="fail instead of generating data")
    p.add_argument(
        "--synthetic",
        action="store_true",
        help="use a tiny synthetic data set (tests; never for real models)",
    )
    p.add_argument("--init", default=None, help="start a new run from this checkpoint's weights")
    p.add_argument("--no-export", action="store_true")
    p.add_argument("--export-to", default=None, help="model path (default <run>/export/)")
    p.add_argument(
        "--make", action="store_true", help="`make train`: export to models/metaworld-<preset>.onnx"
    )
    p.set_defaults(func=cmd_train)
