"""A stride-2 3x3 convolution on a few channels becomes a 2x2 convolution over the image's
2x2 blocks, for tract.

The trunk's first convolution reads the RGB frame (3 channels, 96 x 96, stride 2), a
product of depth 27 per output. tract's im2col path runs it at about a quarter of the
speed it reaches on the later layers: 6.2 ms of a 40 ms plan of the shipped pair, against
onnxruntime's 1.7 ms (docs/BENCHMARKS.md, session 42). Regrouping each 2x2 block of
pixels into channels (space to depth: [N, C, H, W] -> [N, 4C, H/2, W/2], by Reshape and
Transpose) turns the same convolution into a stride-1 2x2 one with 4C input channels,
padded only at the top and left: output (i, j) reads blocks i-1 and i, j-1 and j. Each
of the nine taps lands on one (block offset, position in block) pair, and the tenth to
sixteenth pairs get zero weights, so the result is the same sum in another order: the
values agree to float rounding (about 1e-7), not bit for bit.
"""

from __future__ import annotations

import numpy as np
import onnx
from onnx import helper, numpy_helper

from awda.export.graph_edit import replace_nodes, static_shapes

# Channels up to this are regrouped: the product's depth is small there, and the 16/9
# more multiply-adds cost less than tract's im2col saves.
MAX_CHANNELS = 4
# Tap d of a 3-tap stride-2 axis with padding 1 reads row 2i + d - 1: block i - 1 + a at
# position p within it, for (a, p) below.
_TAP = ((0, 1), (1, 0), (1, 1))


def _eligible(
    node: onnx.NodeProto, shapes: dict[str, list[int]], graph: _Graph, max_channels: int
) -> bool:
    """A Conv with kernel 3, stride 2, padding 1, no dilation or groups, on an input of
    at most `max_channels` channels and even size, whose weight is stored (`_stored`)."""
    if node.op_type != "Conv" or len(node.input) < 2:
        return False
    a = {x.name: helper.get_attribute_value(x) for x in node.attribute}
    x = shapes.get(node.input[0])
    return (
        a.get("kernel_shape") == [3, 3]
        and a.get("strides") == [2, 2]
        and a.get("pads") == [1, 1, 1, 1]
        and a.get("dilations", [1, 1]) == [1, 1]
        and a.get("group", 1) == 1
        and a.get("auto_pad", b"NOTSET") == b"NOTSET"
        and x is not None
        and len(x) == 4
        and x[1] <= max_channels
        and x[2] % 2 == 0
        and x[3] % 2 == 0
        and _stored(graph, node.input[1]) is not None
    )


def block_weights(w: np.ndarray) -> np.ndarray:
    """[O, C, 3, 3] stride-2 weights -> [O, 4C, 2, 2] over blocks; channel p * 2C + q * C + c
    holds pixel (p, q) of each block's channel c (the order `_blocks` writes)."""
    o, c = w.shape[:2]
    out = np.zeros((o, 2, 2, c, 2, 2), w.dtype)  # [O, p, q, C, a, b]
    for dy, (a, p) in enumerate(_TAP):
        for dx, (b, q) in enumerate(_TAP):
            out[:, p, q, :, a, b] = w[:, :, dy, dx]
    return out.reshape(o, 4 * c, 2, 2)


class _Graph:
    """The graph's producers and initializers by value name, looked up once per rewrite."""

    def __init__(self, g: onnx.GraphProto) -> None:
        self.g = g
        self.producers = {o: n for n in g.node for o in n.output}
        self.inits = {i.name: i for i in g.initializer}


def _stored(graph: _Graph, name: str) -> tuple[np.ndarray, onnx.NodeProto | None] | None:
    """A weight's stored value and the Cast in front of it, if any: an initializer or a
    Constant, directly or behind a Cast (half-precision weights); None for anything else
    (a weight computed in the graph, which the rewrite leaves alone)."""
    cast, node = None, graph.producers.get(name)
    if node is not None and node.op_type == "Cast":
        cast, name = node, node.input[0]
        node = graph.producers.get(name)
    if name in graph.inits:
        return numpy_helper.to_array(graph.inits[name]), cast
    value = next((a for a in node.attribute if a.name == "value"), None) if node else None
    if node is not None and node.op_type == "Constant" and value is not None:
        return numpy_helper.to_array(value.t), cast
    return None


def _weight(graph: _Graph, name: str, made: dict[str, str]) -> tuple[str, list]:
    """The regrouped weight's value name and the nodes that make it (a Cast where the
    original had one); `made` holds the weights regrouped already."""
    if name in made:
        return made[name], []
    g, stored = graph.g, _stored(graph, name)
    assert stored is not None  # `_eligible` checked it
    value, cast = stored
    blocked, nodes = f"{name}/blocks", []
    if cast is None:
        g.initializer.append(numpy_helper.from_array(block_weights(value), blocked))
    else:
        g.initializer.append(numpy_helper.from_array(block_weights(value), f"{blocked}.stored"))
        nodes.append(helper.make_node("Cast", [f"{blocked}.stored"], [blocked], to=_cast_to(cast)))
    made[name] = blocked
    return blocked, nodes


def _cast_to(cast: onnx.NodeProto) -> int:
    return next(helper.get_attribute_value(a) for a in cast.attribute if a.name == "to")


def _blocks(g: onnx.GraphProto, x: str, shape: list[int], p: str) -> tuple[str, list]:
    """[N, C, H, W] -> [N, 4C, H/2, W/2]: pixel (p, q) of each 2x2 block's channel c in
    channel p * 2C + q * C + c."""
    n, c, h, w = shape
    constants = {
        f"{p}/split": [n, c, h // 2, 2, w // 2, 2],
        f"{p}/merged": [n, 4 * c, h // 2, w // 2],
    }
    for name, value in constants.items():
        g.initializer.append(numpy_helper.from_array(np.array(value, np.int64), name))
    return f"{p}/out", [
        helper.make_node("Reshape", [x, f"{p}/split"], [f"{p}/x6"]),
        helper.make_node("Transpose", [f"{p}/x6"], [f"{p}/t6"], perm=[0, 3, 5, 1, 2, 4]),
        helper.make_node("Reshape", [f"{p}/t6", f"{p}/merged"], [f"{p}/out"]),
    ]


def regroup_first_convs(model: onnx.ModelProto, max_channels: int = MAX_CHANNELS) -> int:
    """Rewrites, in place, every eligible Conv (see `_eligible`) over 2x2 blocks; returns
    how many."""
    shapes = static_shapes(model)
    g = model.graph
    graph, made = _Graph(g), {}

    def regroup(node: onnx.NodeProto, _: int) -> list | None:
        if not _eligible(node, shapes, graph, max_channels):
            return None
        p = f"{node.output[0]}/space_to_depth"
        x, reshape = _blocks(g, node.input[0], shapes[node.input[0]], p)
        w, make_w = _weight(graph, node.input[1], made)
        conv = helper.make_node(
            "Conv",
            [x, w, *node.input[2:]],
            list(node.output),
            name=node.name,
            kernel_shape=[2, 2],
            strides=[1, 1],
            pads=[1, 1, 0, 0],  # block row / column -1 at the top and left edge
        )
        return [*reshape, *make_w, conv]

    count = replace_nodes(g, regroup)
    _drop_unused_weights(g, list(made))
    return count


def _drop_unused_weights(g: onnx.GraphProto, names: list[str]) -> None:
    """The original 3x3 weights no node reads any more: the Casts and Constants that made
    them, and their initializers."""
    for _ in range(2):  # a Cast first, then the Constant behind it
        read = {i for n in g.node for i in n.input} | {o.name for o in g.output}
        for n in [n for n in g.node if n.op_type in ("Cast", "Constant")]:
            if n.output[0] in names and n.output[0] not in read:
                names += list(n.input)
                g.node.remove(n)
    read = {i for n in g.node for i in n.input} | {o.name for o in g.output}
    kept = [i for i in g.initializer if i.name not in names or i.name in read]
    del g.initializer[:]
    g.initializer.extend(kept)
