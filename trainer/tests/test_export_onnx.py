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
    "attributes_from",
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


def test_half_weights_halve_the_file_and_stay_exact(tmp_path) -> None:
    net, path, full = _export(tmp_path)
    manifest = read_manifest(path)
    before = {k: v.clone() for k, v in net.state_dict().items()}
    report = export_onnx(net, tmp_path / "h.onnx", manifest, half=True)
    # the check compares onnxruntime with the rounded net: as exact as the float32 export
    assert report["max_abs_error"] <= 1e-4 and report["float16_tensors"] > 0
    weights = [
        sum(i.ByteSize() for i in onnx.load(str(p)).graph.initializer)
        for p in (path, tmp_path / "h.onnx")
    ]
    assert weights[1] < 0.6 * weights[0] and report["bytes"] < full["bytes"]
    for k, v in net.state_dict().items():  # the caller's net keeps its weights
        torch.testing.assert_close(v, before[k], rtol=0, atol=0)
    model = onnx.load(str(tmp_path / "h.onnx"))
    casts = [n for n in model.graph.node if n.op_type == "Cast" and n.name.endswith(".cast")]
    assert len(casts) == report["float16_tensors"]  # initializers and Constant nodes
    # and the plan moves by no more than float16's rounding of the weights does
    import onnxruntime as ort

    demo = np.random.default_rng(3).integers(0, 256, (1, 3, 32, 32, 3), dtype=np.uint8)
    obs = np.random.default_rng(4).integers(0, 256, (1, 32, 32, 3), dtype=np.uint8)
    run = [
        ort.InferenceSession(str(p), providers=["CPUExecutionProvider"]).run(
            ["waypoints"], {"demo": demo, "obs": obs}
        )[0]
        for p in (path, tmp_path / "h.onnx")
    ]
    assert 0 < np.abs(run[0] - run[1]).max() < 1e-2


def test_object_maps_stay_out_of_the_exported_graph(tmp_path) -> None:
    """The object heatmaps train the trunk only: a model with them exports the very graph
    of one without (the head is built last, so every other weight starts the same)."""
    demo_path = {**CFG.__dict__, "readout": "demo_path", "displacement": "moved"}
    graphs = []
    for k in (0, 4):
        torch.manual_seed(0)
        net = WaypointNet(ModelConfig(**{**demo_path, "object_maps": k})).eval()
        manifest = read_manifest(_export(tmp_path)[1])
        export_onnx(net, tmp_path / f"o{k}.onnx", manifest)
        graphs.append(onnx.load(str(tmp_path / f"o{k}.onnx")).graph)
    assert [n.op_type for n in graphs[0].node] == [n.op_type for n in graphs[1].node]
    assert len(graphs[0].initializer) == len(graphs[1].initializer)


def test_object_select_exports_the_maps_and_matches_torch(tmp_path) -> None:
    """With object_select the held kind's map feeds MovedHead: in the graph, and exact."""
    cfg = {**CFG.__dict__, "readout": "demo_path", "displacement": "moved", "moved_cue": True}
    net = WaypointNet(ModelConfig(**{**cfg, "object_maps": 4, "object_select": True})).eval()
    report = export_onnx(net, tmp_path / "s.onnx", read_manifest(_export(tmp_path)[1]))
    assert report["max_abs_error"] <= 1e-4


@pytest.mark.parametrize("timing", ["start", "end"])
def test_grasp_at_object_exports_and_matches_torch(tmp_path, timing: str) -> None:
    """The grasp rule (comparisons, products, clamps) is in the graph and exact; every
    frame reads "held", so each set's first waypoint is snapped."""
    cfg = {**CFG.__dict__, "readout": "demo_path", "displacement": "moved"}
    rule = {"grasp_at_object": True, "grasp_timing": timing}
    net = WaypointNet(ModelConfig(**{**cfg, **rule})).eval()
    with torch.no_grad():
        net.points.net[-1].bias[2] = 10.0
    report = export_onnx(net, tmp_path / "g.onnx", read_manifest(_export(tmp_path)[1]))
    assert report["max_abs_error"] <= 1e-4
    ops = {n.op_type for n in onnx.load(str(tmp_path / "g.onnx")).graph.node}
    assert {"Greater", "Clip"} <= ops
