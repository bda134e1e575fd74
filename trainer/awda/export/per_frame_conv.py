"""Convolutions over several frames at once become one convolution per frame, for tract.

The network runs its trunk and frame head on the demo's frames and o1 as one batch of
T + 1 images. tract lowers a batched convolution to an eager im2col (a [k, n] matrix
materialised per call) and a matrix product; its lazy im2col, which gathers patches as
the product needs them, takes batch-1 convolutions only. Splitting each such convolution
into one per frame (Split, N Convs sharing the weights, Concat) moves every one of them
to the lazy path: one seed's model went from 30.5-31.2 to 23.3 ms per plan at one
thread, the shipped pair from 64-65 to 50-51 ms (docs/BENCHMARKS.md, session 39). The
arithmetic per output is the same, so the outputs agree with PyTorch as before (the
export self-check runs on the rewritten graph).
"""

from __future__ import annotations

import numpy as np
import onnx
from onnx import helper, numpy_helper, shape_inference

from awda.export.graph_edit import replace_nodes


def _batch_sizes(model: onnx.ModelProto) -> dict[str, int]:
    """Leading dimension of every value whose shape static inference can resolve."""
    inferred = shape_inference.infer_shapes(model, data_prop=True)
    sizes = {}
    for v in list(inferred.graph.value_info) + list(inferred.graph.input):
        dims = v.type.tensor_type.shape.dim
        if dims and dims[0].HasField("dim_value"):
            sizes[v.name] = dims[0].dim_value
    return sizes


def split_batched_convs(model: onnx.ModelProto) -> int:
    """Rewrites, in place, every Conv whose input has a batch N > 1 into N batch-1 Convs;
    returns how many were rewritten."""
    sizes = _batch_sizes(model)
    g = model.graph
    ones: dict[int, str] = {}

    def split(node: onnx.NodeProto, count: int) -> list | None:
        n = sizes.get(node.input[0], 1) if node.op_type == "Conv" else 1
        if n <= 1:
            return None
        if n not in ones:  # Split's sizes (opset 13+ takes them as an input)
            ones[n] = f"per_frame_split_{n}"
            g.initializer.append(numpy_helper.from_array(np.ones(n, np.int64), ones[n]))
        name = node.name or f"conv{count}"
        parts = [f"{name}/frame{i}" for i in range(n)]
        outs = [f"{name}/frame{i}_out" for i in range(n)]
        nodes = [helper.make_node("Split", [node.input[0], ones[n]], parts, axis=0)]
        for i in range(n):
            conv = helper.make_node("Conv", [parts[i], *node.input[1:]], [outs[i]])
            conv.attribute.extend(node.attribute)
            nodes.append(conv)
        nodes.append(helper.make_node("Concat", outs, list(node.output), axis=0))
        return nodes

    return replace_nodes(g, split)
