"""`awda export`: a run's checkpoint to ONNX + manifest, checked against PyTorch."""

from __future__ import annotations

import argparse


def cmd_export(args: argparse.Namespace) -> int:
    """Export and print where the model is."""
    from awda.export.onnx_export import ExportCheckError
    from awda.export.run import export_ensemble, export_run

    try:
        if len(args.run) == 1:
            report = export_run(
                args.run[0], args.out, args.checkpoint, args.weights, args.half_weights
            )
        elif args.out is None or args.checkpoint is not None:
            print("an ensemble (several --run) needs --out and takes no --checkpoint")
            return 2
        else:
            report = export_ensemble(args.run, args.out, args.weights, args.half_weights)
    except ExportCheckError as e:
        print(f"export check FAILED: {e}")
        return 1
    print(
        f"exported {report['checkpoint']} -> {report['path']} "
        f"(max |onnxruntime - torch| {report['max_abs_error']:.2g} on "
        f"{report['checked_inputs']} inputs, {report['real_inputs']} real)"
    )
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add `awda export`."""
    p = subparsers.add_parser("export", help="export a trained run to ONNX with its manifest")
    p.add_argument(
        "--run",
        required=True,
        action="append",
        help="run folder (holds config.yaml, checkpoints/); repeated: export the mean of "
        "the runs' plans (a seed ensemble)",
    )
    p.add_argument("--checkpoint", default=None, help="a checkpoint file (default: the newest)")
    p.add_argument("--out", default=None, help="model path (default <run>/export/<id>.onnx)")
    from awda.train.averaging import WEIGHTS

    p.add_argument(
        "--weights",
        choices=WEIGHTS,
        default="auto",
        help="the averaged weights (auto: where the run kept them), the optimiser's, or "
        "the second, slower average (ema_slow)",
    )
    p.add_argument(
        "--half-weights",
        action="store_true",
        help="weights stored as float16 (computed in float32): half the file",
    )
    p.set_defaults(func=cmd_export)
