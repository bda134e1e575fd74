"""Weights and constants stored as float16 in the ONNX file, computed in float32: half
the file size.

The nets' batch norms are folded into their convolutions and their parameters and
buffers rounded to float16 first, so the float32 graph that PyTorch runs and the one
that onnxruntime runs after `Cast(float16 -> float32)` hold the same values, and the
export self-check stays exact (the exporter would otherwise fold each batch norm into
its convolution's weights after the rounding, giving products that float16 does not
hold). Only tensors that float16 holds exactly are stored as float16; the rest stay
float32.
"""

from __future__ import annotations

import numpy as np
import onnx
import torch
from onnx import TensorProto, helper, numpy_helper
from torch import nn

MIN_ELEMENTS = 256  # smaller tensors are not worth a Cast node


def fold_batchnorm(module: nn.Module) -> nn.Module:
    """Folds each BatchNorm2d that follows a Conv2d in an `nn.Sequential` into it, in
    place (eval mode: running statistics); other batch norms stay."""
    from torch.nn.utils.fusion import fuse_conv_bn_eval

    for seq in [m for m in module.modules() if isinstance(m, nn.Sequential)]:
        for i in range(len(seq) - 1):
            conv, bn = seq[i], seq[i + 1]
            if isinstance(conv, nn.Conv2d) and isinstance(bn, nn.BatchNorm2d):
                seq[i], seq[i + 1] = fuse_conv_bn_eval(conv, bn), nn.Identity()
    return module


@torch.no_grad()
def round_to_half(module: nn.Module) -> nn.Module:
    """Folds the batch norms (`fold_batchnorm`), then rounds every float parameter and
    buffer of `module` to float16 precision, in place (values float16 cannot hold,
    beyond ±65504, stay as they are)."""
    fold_batchnorm(module.eval())
    for p in [*module.parameters(), *module.buffers()]:  # buffers: masks, position codes
        if p.is_floating_point():
            h = p.half().float()
            p.copy_(torch.where(torch.isfinite(h), h, p))
    return module


def _halved(x: np.ndarray | None) -> np.ndarray | None:
    """x as float16 if it is a large float32 tensor that float16 holds exactly."""
    if x is None or x.dtype != np.float32 or x.size < MIN_ELEMENTS:
        return None
    h = x.astype(np.float16)
    return h if np.array_equal(h.astype(np.float32), x) else None


def _cast(src: str, dst: str) -> onnx.NodeProto:
    return helper.make_node("Cast", [src], [dst], to=TensorProto.FLOAT, name=f"{dst}.cast")


def store_half(model: onnx.ModelProto) -> int:
    """Stores each float32 initializer and Constant that float16 holds exactly as
    float16, behind a Cast to float32 under its old name; returns how many."""
    graph = model.graph
    kept, nodes, count = [], [], 0
    for init in graph.initializer:
        h = _halved(numpy_helper.to_array(init))
        if h is None:
            kept.append(init)
            continue
        kept.append(numpy_helper.from_array(h, f"{init.name}.f16"))
        nodes.append(_cast(f"{init.name}.f16", init.name))
        count += 1
    for node in graph.node:  # a Cast right after its source keeps the graph sorted
        nodes.append(node)
        value = node.attribute[0] if node.op_type == "Constant" and node.attribute else None
        h = _halved(numpy_helper.to_array(value.t)) if value and value.name == "value" else None
        if h is None:
            continue
        out = node.output[0]
        value.t.CopyFrom(numpy_helper.from_array(h, value.t.name))
        node.output[0] = f"{out}.f16"
        nodes.append(_cast(node.output[0], out))
        count += 1
    del graph.initializer[:]
    graph.initializer.extend(kept)
    del graph.node[:]
    graph.node.extend(nodes)
    return count
