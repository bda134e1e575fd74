"""Writes the runtime's test model: a tiny random-weight network with exactly the model
tensors of DESIGN.md (inputs `demo` u8 [1, T, H, W, 3] and `obs` u8 [1, H, W, 3], output
`waypoints` f32 [1, 5, 3 + k], static shapes, opset 17), its manifest (beside it and in
the ONNX metadata), and a golden input with onnxruntime's output for the tract test.

    .venv/bin/python tests/models/make_test_model.py

Deterministic (seed 0). The network has the parts that matter to tract: uint8 input cast
and normalised in the graph, convolutions, attention written as einsum, a softmax, and
bounded heads so that every waypoint back-projects in front of the camera.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
import torch
from torch import nn

T, S, K = 4, 32, 1
HERE = Path(__file__).resolve().parent
NAME = "tiny-random"
# A camera 1 m above (0, 0.7, 0) looking straight down: u = x / w, v = (y - 0.7) / w,
# w = 1 - z. The heads keep w in [0.6, 1.0], so waypoints lie between z = 0 and 0.4.
CAMERA = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, -0.7], [0.0, 0.0, -1.0, 1.0], [0.0, 0.0, 0.0, 1.0]]
MEAN, STD = [0.485, 0.456, 0.406], [0.229, 0.224, 0.225]


class Tiny(nn.Module):
    def __init__(self) -> None:
        super().__init__()
        self.trunk = nn.Sequential(
            nn.Conv2d(3, 8, 3, stride=2, padding=1), nn.ReLU(),
            nn.Conv2d(8, 16, 3, stride=2, padding=1), nn.ReLU(),
        )
        self.q, self.k, self.v = (nn.Linear(16, 16, bias=False) for _ in range(3))
        self.head = nn.Linear(32, 5 * (3 + K))
        self.register_buffer("mean", torch.tensor(MEAN).view(1, 3, 1, 1))
        self.register_buffer("std", torch.tensor(STD).view(1, 3, 1, 1))

    def forward(self, demo: torch.Tensor, obs: torch.Tensor) -> torch.Tensor:
        frames = torch.cat([demo[0], obs], 0).float() / 255.0  # [T + 1, H, W, 3]
        x = (frames.permute(0, 3, 1, 2) - self.mean) / self.std
        f = self.trunk(x)  # [T + 1, 16, 8, 8]
        tokens = f.flatten(2).permute(0, 2, 1).reshape(1, -1, 16)  # [1, N, 16]
        q, k, v = self.q(tokens), self.k(tokens), self.v(tokens)
        att = torch.softmax(torch.einsum("bnc,bmc->bnm", q, k) / 4.0, -1)
        y = torch.einsum("bnm,bmc->bnc", att, v) + tokens
        obs_tokens = y[:, -64:]
        z = torch.cat([obs_tokens.mean(1), obs_tokens.amax(1)], -1)
        out = self.head(z).view(1, 5, 3 + K)
        uv = 0.4 * torch.tanh(out[..., :2])
        w = 0.6 + 0.4 * torch.sigmoid(out[..., 2:3])
        return torch.cat([uv, w, out[..., 3:]], -1)


def manifest() -> dict:
    return {
        "schema_version": 1,
        "model_id": NAME,
        "preset": "test",
        "inputs": [
            {"name": "demo", "dtype": "u8", "shape": [1, T, S, S, 3]},
            {"name": "obs", "dtype": "u8", "shape": [1, S, S, 3]},
        ],
        "outputs": [{"name": "waypoints", "dtype": "f32", "shape": [1, 5, 3 + K]}],
        "normalisation": {"mean": MEAN, "std": STD},
        "frames": T,
        "height": S,
        "width": S,
        "waypoint_sets": [1, 2, 3, 4, 5],
        "exported_set": 5,
        "attributes": ["object_in_gripper"],
        "attribute_threshold": 0.1,
        "camera": CAMERA,
        "config_hash": "none",
        "data": {"tasks": 0, "trajectories": 0, "synthesized": 0, "heldout_tasks": []},
    }


def main() -> None:
    torch.manual_seed(0)
    net = Tiny().eval()
    rng = np.random.default_rng(0)
    demo = rng.integers(0, 256, (1, T, S, S, 3), dtype=np.uint8)
    obs = rng.integers(0, 256, (1, S, S, 3), dtype=np.uint8)
    path = HERE / f"{NAME}.onnx"
    torch.onnx.export(
        net, (torch.from_numpy(demo), torch.from_numpy(obs)), str(path),
        input_names=["demo", "obs"], output_names=["waypoints"],
        opset_version=17, dynamo=False, do_constant_folding=True,
    )
    model = onnx.load(str(path))
    text = json.dumps(manifest(), indent=2)
    model.metadata_props.add(key="awda_manifest", value=text)
    onnx.checker.check_model(model)
    onnx.save(model, str(path))
    Path(f"{path}.manifest.json").write_text(text + "\n")
    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    (out,) = sess.run(["waypoints"], {"demo": demo, "obs": obs})
    with torch.no_grad():
        ref = net(torch.from_numpy(demo), torch.from_numpy(obs)).numpy()
    assert np.abs(out - ref).max() < 1e-5, np.abs(out - ref).max()
    demo.tofile(HERE / f"{NAME}.demo.u8")
    obs.tofile(HERE / f"{NAME}.obs.u8")
    out.astype("<f4").tofile(HERE / f"{NAME}.waypoints.f32")
    print(f"{path}: {path.stat().st_size} bytes; onnxruntime output {out.reshape(5, -1).tolist()}")


if __name__ == "__main__":
    main()
