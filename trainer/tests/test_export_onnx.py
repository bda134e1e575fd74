"""ONNX export: DESIGN.md's tensors, opset 17, manifest in metadata and beside, self-check."""

from __future__ import annotations

import json

import numpy as np
import onnx
import pytest
import torch

from awda.export.manifest import build_manifest
from awda.export.onnx_export import (
    EnsembleHead,
    ExportCheckError,
    TaskHead,
    export_onnx,
    read_manifest,
    self_check,
)
from awda.model.config import ModelConfig
from awda.model.net import WaypointNet

torch.set_num_threads(1)
CFG = ModelConfig(image_size=32, frames=3, trunk_channels=[8, 16, 16], attn_dim=16, hidden=32)
KEYS = {
    "schema_version",
    "model_id",
    "preset",
    "inputs",
    "outputs",
    "normalisation",
    "frames",
    "height",
    "width",
    "waypoint_sets",
    "exported_set",
    "attributes",
    "attribute_threshold",
    "camera",
    "config_hash",
    "data",
}


def _export(tmp_path, real=None):
    net = WaypointNet(CFG)
    # Non-trivial BatchNorm statistics, so the check would catch train/eval mix-ups.
    for mod in net.modules():
        if isinstance(mod, torch.nn.modules.batchnorm._BatchNorm):
            mod.running_mean.uniform_(-0.5, 0.5)
            mod.running_var.uniform_(0.5, 2.0)
    net.eval()
    manifest = build_manifest(
        CFG,
        model_id="test-model",
        preset="quick",
        camera=np.eye(4).tolist(),
        config_hash="ab" * 8,
        attributes=["object_in_gripper"],
        data={
            "tasks": 2,
            "trajectories": 4,
            "synthesized": 1,
            "heldout_tasks": ["button-press-v3"],
        },
    )
    path = tmp_path / "m.onnx"
    return net, path, export_onnx(net, path, manifest, real)


def test_export_tensors_and_manifest(tmp_path) -> None:
    rng = np.random.default_rng(5)
    real = [
        (
            rng.integers(0, 256, (1, 3, 32, 32, 3), dtype=np.uint8),
            rng.integers(0, 256, (1, 32, 32, 3), dtype=np.uint8),
        )
    ]
    _, path, report = _export(tmp_path, real)
    assert report["max_abs_error"] <= 1e-4 and report["checked_inputs"] == 3
    model = onnx.load(str(path))
    assert model.opset_import[0].version == 17
    io = {
        v.name: (v.type.tensor_type.elem_type, [d.dim_value for d in v.type.tensor_type.shape.dim])
        for v in list(model.graph.input) + list(model.graph.output)
    }
    assert io == {
        "demo": (onnx.TensorProto.UINT8, [1, 3, 32, 32, 3]),
        "obs": (onnx.TensorProto.UINT8, [1, 32, 32, 3]),
        "waypoints": (onnx.TensorProto.FLOAT, [1, 5, 4]),
    }
    embedded = read_manifest(path)
    beside = json.loads((tmp_path / "m.onnx.manifest.json").read_text())
    assert embedded == beside and set(embedded) == KEYS
    assert embedded["inputs"][0]["shape"] == [1, 3, 32, 32, 3]
    assert embedded["outputs"][0] == {"name": "waypoints", "dtype": "f32", "shape": [1, 5, 4]}
    assert (tmp_path / "m.onnx.golden.npz").exists()
    # attention stays an einsum (no transposed softmax input for tract)
    assert "Einsum" in {n.op_type for n in model.graph.node}


def test_self_check_fails_loudly_on_a_mismatch(tmp_path) -> None:
    net, path, _ = _export(tmp_path)
    with torch.no_grad():
        net.readout.mlp[-1].bias.add_(1e-3)  # the graph now disagrees with PyTorch
    demo = np.zeros((1, 3, 32, 32, 3), np.uint8)
    obs = np.zeros((1, 32, 32, 3), np.uint8)
    with pytest.raises(ExportCheckError, match="differs"):
        self_check(path, TaskHead(net).eval(), [(demo, obs)])


def test_an_ensemble_exports_the_mean_of_its_nets(tmp_path) -> None:
    net, _, _ = _export(tmp_path)
    other = WaypointNet(CFG).eval()
    manifest = read_manifest(tmp_path / "m.onnx")
    report = export_onnx([net, other], tmp_path / "e.onnx", manifest)
    assert report["max_abs_error"] <= 1e-4  # onnxruntime against the torch mean
    demo = torch.randint(0, 256, (1, 3, 32, 32, 3), dtype=torch.uint8)
    obs = torch.randint(0, 256, (1, 32, 32, 3), dtype=torch.uint8)
    with torch.no_grad():
        got = EnsembleHead([net, other]).eval()(demo, obs)
        want = (TaskHead(net)(demo, obs) + TaskHead(other)(demo, obs)) / 2
    torch.testing.assert_close(got, want)
    wider = WaypointNet(ModelConfig(**{**CFG.__dict__, "hidden": 16}))
    with pytest.raises(ValueError, match="one model config"):
        export_onnx([net, wider], tmp_path / "x.onnx", manifest)
