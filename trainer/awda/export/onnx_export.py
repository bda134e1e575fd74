"""Export head 0's 5-waypoint set to ONNX (u8 in, f32 out, static shapes) and check it.

The graph takes exactly DESIGN.md's tensors: `demo` u8 [1, T, H, W, 3] and `obs` u8
[1, H, W, 3]; conversion to float, /255 and the mean/std normalisation happen inside.
"""

from __future__ import annotations

import copy
import json
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import onnx
import torch
from torch import nn

from awda.export.copy_upsample import copy_upsamples
from awda.export.half import round_to_half, store_half
from awda.export.inner_softmax import unfuse_inner_softmaxes
from awda.export.manifest import manifest_json
from awda.export.per_frame_conv import split_batched_convs
from awda.export.prefix_attention import split_prefix_attention
from awda.export.space_to_depth import regroup_first_convs
from awda.link.manifest import ONNX_METADATA_KEY as METADATA_KEY
from awda.model.net import WaypointNet
from awda.model.waypoints import SETS

OPSET = 17
TOLERANCE = 1e-4


class ExportCheckError(RuntimeError):
    """onnxruntime and PyTorch disagree on the exported model."""


class TaskHead(nn.Module):
    """u8 images -> head 0's 5-waypoint set, raw (u, v, w, a...): what the runtime runs."""

    def __init__(self, net: WaypointNet) -> None:
        super().__init__()
        self.net = net
        self.first, self.last = SETS[-1]

    def forward(self, demo: torch.Tensor, obs: torch.Tensor) -> torch.Tensor:  # noqa: D102
        out = self.net(demo.float() / 255.0, obs.float() / 255.0)
        return out[:, 0, self.first : self.last]


class EnsembleHead(nn.Module):
    """The mean of several nets' TaskHead outputs, in one graph: a seed ensemble. The nets
    share one config, so (u, v, w) and the attribute values are on the same scales."""

    def __init__(self, nets: Sequence[WaypointNet]) -> None:
        super().__init__()
        self.heads = nn.ModuleList(TaskHead(n) for n in nets)

    def forward(self, demo: torch.Tensor, obs: torch.Tensor) -> torch.Tensor:  # noqa: D102
        return torch.stack([h(demo, obs) for h in self.heads]).mean(dim=0)


def _random_inputs(t: int, s: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return (
        rng.integers(0, 256, (1, t, s, s, 3), dtype=np.uint8),
        rng.integers(0, 256, (1, s, s, 3), dtype=np.uint8),
    )


def self_check(
    path: Path,
    head: nn.Module,
    inputs: list[tuple[np.ndarray, np.ndarray]],
    tolerance: float = TOLERANCE,
) -> float:
    """Max |onnxruntime - PyTorch| over `inputs`; raises ExportCheckError above `tolerance`."""
    import onnxruntime as ort

    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    worst = 0.0
    for idx, (demo, obs) in enumerate(inputs):
        (got,) = sess.run(["waypoints"], {"demo": demo, "obs": obs})
        with torch.no_grad():
            want = head(torch.from_numpy(demo), torch.from_numpy(obs)).numpy()
        if got.shape != want.shape or not np.isfinite(got).all():
            raise ExportCheckError(
                f"{path}: input {idx}: output {got.shape}, expected {want.shape}"
            )
        err = float(np.abs(got - want).max())
        worst = max(worst, err)
        if err > tolerance:
            raise ExportCheckError(
                f"{path}: onnxruntime differs from PyTorch by {err:.3g} > {tolerance}"
                f" on input {idx}"
            )
    return worst


def export_onnx(
    net: WaypointNet | Sequence[WaypointNet],
    path: str | Path,
    manifest: dict[str, Any],
    real_inputs: list[tuple[np.ndarray, np.ndarray]] | None = None,
    half: bool = False,
) -> dict[str, Any]:
    """Write `path` (+ `<path>.manifest.json`), check it, and return a report dict.

    Several nets (one config) are exported as their mean (`EnsembleHead`).
    `real_inputs` are (demo u8 [1, T, H, W, 3], obs u8 [1, H, W, 3]) pairs from real data;
    the check runs on them and on two random inputs. `half`: the weights rounded to and
    stored as float16 (`awda.export.half`; the nets passed in are not changed).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    nets = [net] if isinstance(net, WaypointNet) else list(net)
    if not nets or any(n.cfg != nets[0].cfg for n in nets):
        raise ValueError("an ensemble needs one or more nets of one model config")
    t, s = nets[0].cfg.frames, nets[0].cfg.image_size
    head = (TaskHead(nets[0]) if len(nets) == 1 else EnsembleHead(nets)).eval()
    if half:
        head = round_to_half(copy.deepcopy(head))
    demo, obs = (torch.from_numpy(a) for a in _random_inputs(t, s, 0))
    # The TorchScript-based exporter gives plain static-shape opset-17 graphs; tract loads
    # its output (DESIGN.md) and it needs no extra packages.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # the legacy exporter's notice
        torch.onnx.export(
            head,
            (demo, obs),
            str(path),
            input_names=["demo", "obs"],
            output_names=["waypoints"],
            opset_version=OPSET,
            dynamo=False,
            do_constant_folding=True,
        )
    model = onnx.load(str(path))
    halved = store_half(model) if half else 0
    per_frame = split_batched_convs(model)  # tract's faster convolution path
    copied = copy_upsamples(model)  # and its memory copies in place of Resize
    blocked = split_prefix_attention(model)  # and no work on masked-out scores
    regrouped = regroup_first_convs(model)  # and a deeper product for the RGB convolution
    unfused = unfuse_inner_softmaxes(model)  # and no strided softmax
    text = manifest_json(manifest)
    del model.metadata_props[:]
    model.metadata_props.add(key=METADATA_KEY, value=text)
    onnx.checker.check_model(model)
    onnx.save(model, str(path))
    Path(f"{path}.manifest.json").write_text(text + "\n")
    checks = [_random_inputs(t, s, 1), _random_inputs(t, s, 2)] + list(real_inputs or [])
    err = self_check(path, head, checks)
    if real_inputs:  # a golden pair for cross-language tests of the runtime
        d, o = real_inputs[0]
        with torch.no_grad():
            out = head(torch.from_numpy(d), torch.from_numpy(o)).numpy()
        np.savez_compressed(f"{path}.golden.npz", demo=d, obs=o, waypoints=out)
    return {
        "path": str(path),
        "max_abs_error": err,
        "checked_inputs": len(checks),
        "real_inputs": len(real_inputs or []),
        "bytes": path.stat().st_size,
        "float16_tensors": halved,
        "per_frame_convs": per_frame,
        "copied_upsamples": copied,
        "block_attentions": blocked,
        "regrouped_convs": regrouped,
        "unfused_softmaxes": unfused,
    }


def read_manifest(path: str | Path) -> dict[str, Any]:
    """The manifest embedded in an exported model's metadata."""
    model = onnx.load(str(path), load_external_data=False)
    for prop in model.metadata_props:
        if prop.key == METADATA_KEY:
            return json.loads(prop.value)
    raise KeyError(f"{path}: no {METADATA_KEY} metadata")
