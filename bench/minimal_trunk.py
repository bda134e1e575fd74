"""A minimal model for timing tract against onnxruntime on convolutions alone: the shipped
model's conv trunk (`ConvTrunk([32, 64, 96, 128], 1)`, random weights, eval mode) on the
10 demo frames and o1, mean-pooled and mapped to the [1, 5, 5] output, under the shipped
model's manifest, so that `awda-run bench` loads and times it like the real file. Writes
`OUT/trunk-batched.onnx` (one batched convolution per layer, as exported) and
`OUT/trunk-split.onnx` (one per frame, as `awda export` writes them).

    PYTHONPATH=trainer python bench/minimal_trunk.py /tmp/mini
    awda-run bench --model /tmp/mini/trunk-split.onnx --threads 1 --runs 40 --steps 100 -q
"""

from __future__ import annotations

import argparse
from pathlib import Path

import onnx
import torch
from awda.export.per_frame_conv import split_batched_convs
from awda.link.manifest import ONNX_METADATA_KEY
from awda.model.trunks import ConvTrunk
from torch import nn

REPO = Path(__file__).resolve().parents[1]


class TrunkOnly(nn.Module):
    """(demo u8 [1, 10, 96, 96, 3], obs u8 [1, 96, 96, 3]) -> [1, 5, 5] through the trunk."""

    def __init__(self) -> None:
        super().__init__()
        self.trunk = ConvTrunk([32, 64, 96, 128], 1)
        self.out = nn.Linear(11 * 128, 25)

    def forward(self, demo: torch.Tensor, obs: torch.Tensor) -> torch.Tensor:
        x = torch.cat((demo[0], obs), 0).float().permute(0, 3, 1, 2) / 255.0
        return self.out(self.trunk(x).mean((2, 3)).reshape(1, -1)).reshape(1, 5, 5)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path)
    ap.add_argument(
        "--manifest", default=str(REPO / "models/metaworld-cpu.onnx.manifest.json")
    )
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(0)
    net = TrunkOnly().eval()
    demo = torch.randint(0, 255, (1, 10, 96, 96, 3), dtype=torch.uint8)
    obs = torch.randint(0, 255, (1, 96, 96, 3), dtype=torch.uint8)
    meta = Path(a.manifest).read_text().strip()
    for name, split in (("trunk-batched", False), ("trunk-split", True)):
        path = a.out / f"{name}.onnx"
        torch.onnx.export(
            net,
            (demo, obs),
            str(path),
            input_names=["demo", "obs"],
            output_names=["waypoints"],
            opset_version=17,
            dynamo=False,
        )
        model = onnx.load(str(path))
        convs = split_batched_convs(model) if split else 0
        model.metadata_props.add(key=ONNX_METADATA_KEY, value=meta)
        onnx.save(model, str(path))
        Path(f"{path}.manifest.json").write_text(meta + "\n")
        print(f"{path}: {convs} convolutions split per frame")


if __name__ == "__main__":
    main()
