"""Exports the trainer's `cpu` preset network with random weights for `awda-run bench`:
the real architecture (conv trunk, attention, spatial softmax readout) at its real size,
so tract and onnxruntime are timed on what the robot will run. Not committed: written to
`out/bench/` (ignored), in a few seconds.

    .venv/bin/python runtime/cli/bench/make_bench_model.py [OUT.onnx]
"""

from __future__ import annotations

import sys
from pathlib import Path

import torch

from awda.export.manifest import build_manifest
from awda.export.onnx_export import export_onnx
from awda.model.net import WaypointNet
from awda.train.config import load_config

ROOT = Path(__file__).resolve().parents[3]


def main() -> None:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "out/bench/cpu-random.onnx"
    torch.manual_seed(0)
    cfg = load_config("cpu").resolved()
    net = WaypointNet(cfg.model).eval()
    camera = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, -0.7], [0.0, 0.0, -1.0, 1.0], [0.0, 0.0, 0.0, 1.0]]
    manifest = build_manifest(
        cfg.model,
        model_id="bench-cpu-random",
        preset=cfg.preset,
        camera=camera,
        config_hash="random-weights",
        attributes=["object_in_gripper"][: cfg.model.attributes],
        data={},
    )
    report = export_onnx(net, out, manifest)
    params = sum(p.numel() for p in net.parameters())
    print(f"{out}: {report['bytes']} bytes, {params} parameters, export check {report['max_abs_error']:.2e}")


if __name__ == "__main__":
    main()
