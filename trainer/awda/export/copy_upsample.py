"""Nearest upsamplings by whole factors become copies, for tract.

The frame, moved and object-map heads bring the trunk's coarse map up to the fine map's
size (`nn.Upsample(mode="nearest")`, 6 -> 12 cells), which exports as ONNX Resize. tract
evaluates Resize element by element through its general interpolation code: 7-11 % of a
plan of the shipped pair in its own profile (docs/BENCHMARKS.md, session 41). A nearest
upsampling by whole factors repeats each value along each spatial axis, which Unsqueeze,
Concat of the copies and Reshape say exactly, and tract runs as memory copies. (Expand in
place of Concat gives the same values, but tract's declutter pass then fails to move the
following 1x1 convolution through the broadcast.) The values are the same bit for bit.
"""

from __future__ import annotations

import numpy as np
import onnx
from onnx import helper, numpy_helper

from awda.export.graph_edit import replace_nodes, static_shapes


def _factors(node: onnx.NodeProto, shapes: dict[str, list[int]]) -> tuple[int, int] | None:
    """(fh, fw) of a Resize that repeats each value of a 4-d map by whole factors (torch's
    nearest export: asymmetric coordinates, floor); None for any other Resize."""
    if node.op_type != "Resize":
        return None
    attrs = {a.name: helper.get_attribute_value(a) for a in node.attribute}
    mode = (attrs.get("mode", b"nearest"), attrs.get("nearest_mode", b"round_prefer_floor"))
    asymmetric = attrs.get("coordinate_transformation_mode") == b"asymmetric"
    x, y = shapes.get(node.input[0]), shapes.get(node.output[0])
    if mode != (b"nearest", b"floor") or not asymmetric or not x or not y or len(x) != 4:
        return None
    if x[:2] != y[:2] or y[2] % x[2] or y[3] % x[3]:
        return None
    return y[2] // x[2], y[3] // x[3]


def copy_upsamples(model: onnx.ModelProto) -> int:
    """Rewrites, in place, every whole-factor nearest Resize as copies; returns how many."""
    shapes = static_shapes(model)
    g = model.graph

    def copies(node: onnx.NodeProto, count: int) -> list | None:
        f = _factors(node, shapes)
        if f is None:
            return None
        (fh, fw), (h, w) = f, shapes[node.input[0]][2:]
        p = f"{node.name or 'resize'}/copies{count}"
        constants = {
            f"{p}/axis4": [4],
            f"{p}/axis3": [3],
            f"{p}/wide": [0, 0, h, w * fw],  # 0: N and C as they are
            f"{p}/tall": [0, 0, h * fh, w * fw],
        }
        for name, value in constants.items():
            g.initializer.append(numpy_helper.from_array(np.array(value, np.int64), name))
        return [
            helper.make_node("Unsqueeze", [node.input[0], f"{p}/axis4"], [f"{p}/x5"]),
            helper.make_node("Concat", [f"{p}/x5"] * fw, [f"{p}/cols"], axis=4),
            helper.make_node("Reshape", [f"{p}/cols", f"{p}/wide"], [f"{p}/wide_out"]),
            helper.make_node("Unsqueeze", [f"{p}/wide_out", f"{p}/axis3"], [f"{p}/x5t"]),
            helper.make_node("Concat", [f"{p}/x5t"] * fh, [f"{p}/rows"], axis=3),
            helper.make_node("Reshape", [f"{p}/rows", f"{p}/tall"], list(node.output)),
        ]

    return replace_nodes(g, copies)
