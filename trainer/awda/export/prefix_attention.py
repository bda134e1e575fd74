"""Masked attention over frames becomes one unmasked attention per block of queries, for
tract.

The non-local layers attend over the 11 frames' tokens with a frame-causal mask: a token
sees its own and earlier frames (`attention.frame_causal_mask`, 0 or -3e4 added to the
scores). Queries of frame f need only the keys of frames 0..f, so the scores, the mask's
Add and the softmax over the masked rest are wasted work: 7 % (the Add) and most of the
10 % of Softmax in tract's profile of the shipped pair. Every group of query rows whose
mask allows the same leading keys and blocks the rest becomes its own attention over those
keys (Slice, Einsum, Mul, Softmax, Einsum), and the groups' outputs are concatenated. A
masked score's exp() is 0 in float32, so the results are those of the masked graph up to
the order of the softmax's sums.
"""

from __future__ import annotations

import numpy as np
import onnx
from onnx import helper, numpy_helper

SCORES, MIX = b"bhqd,bhkd->bhqk", b"bhqk,bhkd->bhqd"
BLOCKED = -100.0  # a mask entry at or below this: exp() of the score is 0 in float32


def _to(cast: onnx.NodeProto) -> int:
    return next((helper.get_attribute_value(a) for a in cast.attribute if a.name == "to"), 0)


def _constants(g: onnx.GraphProto) -> dict[str, np.ndarray]:
    """Initializers, Constant outputs and float Casts of either, as arrays."""
    out = {t.name: numpy_helper.to_array(t) for t in g.initializer}
    for n in g.node:
        if n.op_type == "Constant" and n.attribute and n.attribute[0].name == "value":
            out[n.output[0]] = numpy_helper.to_array(n.attribute[0].t)
        elif n.op_type == "Cast" and n.input[0] in out and _to(n) == onnx.TensorProto.FLOAT:
            out[n.output[0]] = out[n.input[0]].astype(np.float32)
    return out


def prefix_blocks(mask: np.ndarray) -> list[tuple[int, int, int]] | None:
    """(first row, end row, keys) of each run of rows that allow the first `keys` keys and
    block the rest; None unless every row is such a prefix."""
    if mask.ndim != 2:
        return None
    allowed = mask == 0.0
    if not np.all(allowed | (mask <= BLOCKED)):
        return None
    keys = allowed.sum(1)
    if not all(allowed[r, : keys[r]].all() for r in range(len(keys))) or keys.min() == 0:
        return None
    blocks, start = [], 0
    for r in range(1, len(keys) + 1):
        if r == len(keys) or keys[r] != keys[start]:
            blocks.append((start, r, int(keys[start])))
            start = r
    return blocks


def _equation(node: onnx.NodeProto) -> bytes:
    attrs = {a.name: helper.get_attribute_value(a) for a in node.attribute}
    return attrs.get("equation", b"").replace(b" ", b"")


class _Graph:
    """Who produces and who reads each value, and the constants."""

    def __init__(self, g: onnx.GraphProto) -> None:
        self.consts = _constants(g)
        self.prod = {o: n for n in g.node for o in n.output}
        self.uses: dict[str, list[onnx.NodeProto]] = {}
        for n in g.node:
            for i in n.input:
                self.uses.setdefault(i, []).append(n)

    def only_use(self, node: onnx.NodeProto | None, op: str) -> onnx.NodeProto | None:
        """The single reader of `node`'s output, if it is an `op`."""
        readers = self.uses.get(node.output[0], []) if node is not None else []
        return readers[0] if len(readers) == 1 and readers[0].op_type == op else None

    def other(self, node: onnx.NodeProto, known: str | None) -> onnx.NodeProto | None:
        """The producer of `node`'s input that is not `known`."""
        return next((self.prod.get(i) for i in node.input if i != known), None)


def _match(gr: _Graph, softmax: onnx.NodeProto):
    """(scores Einsum, Mul, Add, the Mul's scale name, mask, mixing Einsum) of a masked
    attention around a last-axis Softmax, or None."""
    axis = {a.name: helper.get_attribute_value(a) for a in softmax.attribute}.get("axis", -1)
    add = gr.prod.get(softmax.input[0])
    if axis != -1 or add is None or add.op_type != "Add":
        return None
    mask = next((i for i in add.input if i in gr.consts), None)
    mul = gr.other(add, mask)
    if mask is None or mul is None or mul.op_type != "Mul":
        return None
    scale = next((i for i in mul.input if i in gr.consts and gr.consts[i].size == 1), None)
    scores, mix = gr.other(mul, scale), gr.only_use(softmax, "Einsum")
    if scale is None or scores is None or scores.op_type != "Einsum" or mix is None:
        return None
    if _equation(scores) != SCORES or _equation(mix) != MIX:
        return None
    if gr.only_use(scores, "Mul") is not mul or gr.only_use(mul, "Add") is not add:
        return None
    if gr.only_use(add, "Softmax") is not softmax:
        return None
    return scores, mul, add, scale, gr.consts[mask], mix


def _block(name: str, q: str, k: str, v: str, scale: str, rows: tuple[int, int, int]):
    """Initializers and nodes of one block's attention: its query rows over its keys."""
    r0, r1, keys = rows
    bounds = {"q0": [r0], "q1": [r1], "k0": [0], "k1": [keys], "axis": [2]}
    inits = [
        numpy_helper.from_array(np.array(v, np.int64), f"{name}/{b}") for b, v in bounds.items()
    ]
    qb, kb, vb, ax = f"{name}/q", f"{name}/k", f"{name}/v", f"{name}/axis"
    nodes = [
        helper.make_node("Slice", [q, f"{name}/q0", f"{name}/q1", ax], [qb]),
        helper.make_node("Slice", [k, f"{name}/k0", f"{name}/k1", ax], [kb]),
        helper.make_node("Slice", [v, f"{name}/k0", f"{name}/k1", ax], [vb]),
        helper.make_node("Einsum", [qb, kb], [f"{name}/s"], equation=SCORES.decode()),
        helper.make_node("Mul", [f"{name}/s", scale], [f"{name}/ss"]),
        helper.make_node("Softmax", [f"{name}/ss"], [f"{name}/a"], axis=-1),
        helper.make_node("Einsum", [f"{name}/a", vb], [f"{name}/o"], equation=MIX.decode()),
    ]
    return inits, nodes, f"{name}/o"


def split_prefix_attention(model: onnx.ModelProto) -> int:
    """Rewrites, in place, every frame-causal masked attention as per-block attentions;
    returns how many were rewritten."""
    g = model.graph
    gr = _Graph(g)
    plans = {}
    for node in g.node:
        if node.op_type == "Softmax" and (m := _match(gr, node)) is not None:
            mask = m[4].reshape(m[4].shape[-2:]) if m[4].ndim >= 2 else m[4]
            blocks = prefix_blocks(mask) if m[4].size == mask.size else None
            if blocks:
                plans[id(m[5])] = (node, m, blocks)
    gone = {id(n) for node, m, _ in plans.values() for n in (m[0], m[1], m[2], node)}
    nodes, count = [], 0
    for node in g.node:
        if id(node) in gone:
            continue
        if id(node) not in plans:
            nodes.append(node)
            continue
        softmax, (scores, _, _, scale, _, mix), blocks = plans[id(node)]
        (q, k), v = scores.input, mix.input[1]
        outs = []
        for b, rows in enumerate(blocks):
            name = f"{softmax.name or 'attention'}/blocks{count}/{b}"
            inits, block, out = _block(name, q, k, v, scale, rows)
            g.initializer.extend(inits)
            nodes += block
            outs.append(out)
        op = ("Identity", {}) if len(outs) == 1 else ("Concat", {"axis": 2})
        nodes.append(helper.make_node(op[0], outs, list(mix.output), **op[1]))
        count += 1
    del g.node[:]
    g.node.extend(nodes)
    return count
