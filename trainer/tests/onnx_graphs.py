"""Small torch modules exported to ONNX and run in onnxruntime, for the graph-rewrite tests."""

from __future__ import annotations

import io

import numpy as np
import onnx
import onnxruntime as ort
import torch
from torch import nn


def export(net: nn.Module, *x: torch.Tensor) -> onnx.ModelProto:
    """`net` on inputs `x0, x1, ...` as an opset-17 graph (the project's exporter)."""
    buf = io.BytesIO()
    names = [f"x{i}" for i in range(len(x))]
    torch.onnx.export(net, x, buf, input_names=names, opset_version=17, dynamo=False)
    return onnx.load_from_string(buf.getvalue())


def run(model: onnx.ModelProto, *x: np.ndarray) -> list[np.ndarray]:
    """Every output of `model` on inputs `x0, x1, ...`."""
    sess = ort.InferenceSession(model.SerializeToString(), providers=["CPUExecutionProvider"])
    return sess.run(None, {f"x{i}": v for i, v in enumerate(x)})
