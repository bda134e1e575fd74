"""A softmax over an inner axis becomes its arithmetic, for tract.

The demo-path readout's pointer takes a softmax over the 36 tokens of each of 128
channels ([1, 36, 128], axis 1). tract runs a softmax fast only over the trailing axes of
a contiguous tensor; over an inner axis it walks one strided view per row through ndarray
(0.43 ms a call, against 0.04 ms for the same work as the ops below; docs/BENCHMARKS.md,
session 42). Putting the axis last by Transposes does not help: tract's optimiser moves
the axes back. So such a softmax is written out as ReduceMax, Sub, Exp, ReduceSum and
Div over its axis, which is how a softmax is defined (the max taken out first, so exp
never overflows); the values agree to float rounding. Softmaxes over the last axis
(attention) are left alone: there tract's fused kernel is faster than the parts.
"""

from __future__ import annotations

import numpy as np
import onnx
from onnx import helper, numpy_helper

from awda.export.graph_edit import replace_nodes, static_shapes


def _inner_axis(node: onnx.NodeProto, shapes: dict[str, list[int]]) -> int | None:
    """The axis of a Softmax over a known-rank input when it is not the last one."""
    if node.op_type != "Softmax" or node.input[0] not in shapes:
        return None
    rank = len(shapes[node.input[0]])
    axis = next((helper.get_attribute_value(a) for a in node.attribute if a.name == "axis"), -1)
    axis %= rank
    return axis if axis != rank - 1 else None


def unfuse_inner_softmaxes(model: onnx.ModelProto) -> int:
    """Rewrites, in place, every Softmax over an inner axis as its arithmetic; returns how
    many."""
    shapes = static_shapes(model)
    opset = next(o.version for o in model.opset_import if o.domain in ("", "ai.onnx"))
    g = model.graph

    def parts(node: onnx.NodeProto, _: int) -> list | None:
        axis = _inner_axis(node, shapes)
        if axis is None:
            return None
        x, p = node.input[0], f"{node.output[0]}/parts"
        g.initializer.append(numpy_helper.from_array(np.array([axis], np.int64), f"{p}/axis"))
        return [
            _reduce_max(x, f"{p}/max", axis, f"{p}/axis", opset),
            helper.make_node("Sub", [x, f"{p}/max"], [f"{p}/shifted"]),
            helper.make_node("Exp", [f"{p}/shifted"], [f"{p}/exp"]),
            helper.make_node("ReduceSum", [f"{p}/exp", f"{p}/axis"], [f"{p}/sum"], keepdims=1),
            helper.make_node("Div", [f"{p}/exp", f"{p}/sum"], list(node.output)),
        ]

    return replace_nodes(g, parts)


def _reduce_max(x: str, out: str, axis: int, axis_name: str, opset: int) -> onnx.NodeProto:
    """ReduceMax over one axis: an attribute up to opset 17, an input from 18 on."""
    if opset >= 18:
        return helper.make_node("ReduceMax", [x, axis_name], [out], keepdims=1)
    return helper.make_node("ReduceMax", [x], [out], axes=[axis], keepdims=1)
