"""`awda predict`: frames + scene + camera -> plan.json + plan.png (onnx engine on a tiny
exported model; the runtime engine against the fake peer), and the CLI wiring."""

from __future__ import annotations

import json
import stat
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from PIL import Image

from awda.cli import build_parser
from awda.eval.predict import predict
from awda.sim.camera import THIRD_PERSON, camera_matrix

FAKE = Path(__file__).with_name("eval_fake_runtime.py")
CAM = camera_matrix(THIRD_PERSON.position(), THIRD_PERSON.rotation(), THIRD_PERSON.fovy, 32, 32)


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> dict[str, Path]:
    from awda.export.manifest import build_manifest
    from awda.export.onnx_export import export_onnx
    from awda.model.config import ModelConfig
    from awda.model.net import WaypointNet

    torch.set_num_threads(1)
    root = tmp_path_factory.mktemp("predict")
    cfg = ModelConfig(image_size=32, frames=3, trunk_channels=[8, 16, 16], attn_dim=16, hidden=32)
    net = WaypointNet(cfg).eval()
    man = build_manifest(
        cfg,
        model_id="tiny",
        preset="quick",
        camera=CAM.tolist(),
        config_hash="ab" * 8,
        attributes=["object_in_gripper"],
        data={},
    )
    model = root / "tiny.onnx"
    export_onnx(net, model, man)
    frames = root / "demo"
    frames.mkdir()
    rng = np.random.default_rng(0)
    for i in range(7):  # a different size than the model's: predict resizes
        Image.fromarray(rng.integers(0, 255, (48, 48, 3), np.uint8)).save(frames / f"{i:03d}.png")
    scene = root / "scene.png"
    Image.fromarray(rng.integers(0, 255, (64, 64, 3), np.uint8)).save(scene)
    camera = root / "camera.json"
    camera.write_text(json.dumps({"camera": CAM.tolist()}))
    return {"model": model, "demo": frames, "image": scene, "camera": camera, "root": root}


def test_predict_onnx_engine(inputs, tmp_path):
    plan = predict(
        model=inputs["model"],
        demo=inputs["demo"],
        image=inputs["image"],
        camera=inputs["camera"],
        out=tmp_path,
        engine="onnx",
    )
    assert len(plan["waypoints"]) == 5 and plan["demo_frames"] == 7
    assert json.loads((tmp_path / "plan.json").read_text())["model_id"] == "tiny"
    assert Image.open(tmp_path / "plan.png").size == (320, 320)


def test_predict_runtime_engine_speaks_the_protocol(inputs, tmp_path, monkeypatch):
    monkeypatch.setenv("FAKE_SIZE", "32")  # the tiny model's size; the fake refuses others
    exe = tmp_path / "awda-run-fake"
    exe.write_text(f'#!/bin/sh\nexec "{sys.executable}" "{FAKE}" "$@"\n')
    exe.chmod(exe.stat().st_mode | stat.S_IXUSR)
    plan = predict(
        model=inputs["model"],
        demo=inputs["demo"],
        image=inputs["image"],
        camera=inputs["camera"],
        out=tmp_path / "out",
        runtime=str(exe),
    )
    assert plan["engine"] == "runtime" and len(plan["waypoints"]) == 1


def test_cli_registers_eval_and_predict():
    p = build_parser()
    a = p.parse_args(["eval", "--oracle", "--out", "x", "--episodes", "2"])
    assert a.func.__name__ == "cmd_eval" and a.tasks == "heldout"
    a = p.parse_args(
        ["predict", "--model", "m", "--demo", "d", "--image", "i", "--camera", "c", "--out", "o"]
    )
    assert a.func.__name__ == "cmd_predict"
