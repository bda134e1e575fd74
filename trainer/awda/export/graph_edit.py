"""What the export's graph rewrites share: the static shapes of a graph's values, and one
pass that puts new nodes in the place of the nodes a rewrite matches."""

from __future__ import annotations

from collections.abc import Callable

import onnx
from onnx import shape_inference


def static_shapes(model: onnx.ModelProto) -> dict[str, list[int]]:
    """Every value's shape where static inference resolves all of its dimensions."""
    inferred = shape_inference.infer_shapes(model, data_prop=True)
    shapes = {}
    for v in list(inferred.graph.value_info) + list(inferred.graph.input):
        dims = v.type.tensor_type.shape.dim
        if dims and all(d.HasField("dim_value") for d in dims):
            shapes[v.name] = [d.dim_value for d in dims]
    return shapes


def replace_nodes(
    graph: onnx.GraphProto, replace: Callable[[onnx.NodeProto, int], list | None]
) -> int:
    """Calls `replace(node, replaced so far)` on every node in order; the nodes it returns
    stand in that node's place (None: the node stays). Returns how many were replaced.
    Initializers a rewrite needs it appends to `graph` itself."""
    nodes, count = [], 0
    for node in list(graph.node):
        new = replace(node, count)
        if new is None:
            nodes.append(node)
            continue
        nodes += new
        count += 1
    del graph.node[:]
    graph.node.extend(nodes)
    return count
