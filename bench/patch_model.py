"""Inference-only variants of an exported model whose runs are not at hand, by graph
surgery, for closed-loop experiments (docs/BENCHMARKS.md, session 39):

- `--zoom SU SV`: every frame magnified about its centre (across, down) right after the
  graph's u8 -> float casts, bilinear as the training crop's `grid_sample`, and the
  output's (u, v) divided by the factors: the net sees images at the training crop's
  mean magnification (1.078 x 1.057 for the default crop), at which it learnt depth;
- `--depth-offset D`: D metres added to every waypoint's camera depth w;
- `--per-frame-convs`, `--copy-upsamples`, `--block-attention`, `--regroup-first-convs`,
  `--unfuse-inner-softmaxes`: what `awda export` now does to every graph
  (`awda.export.per_frame_conv`, `.copy_upsample`, `.prefix_attention`, `.space_to_depth`,
  `.inner_softmax`), for a file exported before it; `--regroup-max-channels C` takes the
  block rewrite to inputs of up to C channels (session 43: slower past 3).

Writes the model and its manifest; a zoom or an offset suffixes the model id "-patched"
(the rewrites compute the same function and keep it).

    python bench/patch_model.py models/metaworld-cpu.onnx out/models/M.onnx --zoom 1.078 1.057
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import onnx
from awda.export.copy_upsample import copy_upsamples
from awda.export.inner_softmax import unfuse_inner_softmaxes
from awda.export.per_frame_conv import split_batched_convs
from awda.export.prefix_attention import split_prefix_attention
from awda.export.space_to_depth import MAX_CHANNELS, regroup_first_convs
from awda.link.manifest import ONNX_METADATA_KEY
from onnx import helper, numpy_helper

# the einsum that magnifies each input's rows, then its columns
EQUATIONS = {
    5: ("hH,btHWc->bthWc", "bthWc,wW->bthwc"),  # demo [1, T, H, W, 3]
    4: ("hH,bHWc->bhWc", "bhWc,wW->bhwc"),  # obs [1, H, W, 3]
}


def zoom_matrix(size: int, scale: float) -> np.ndarray:
    """[size, size] bilinear weights: output pixel i reads the input at the normalised
    coordinate c_i / scale (align_corners=False, zeros outside, as `grid_sample`)."""
    out = (2 * np.arange(size) + 1) / size - 1
    pos = ((out / scale + 1) * size - 1) / 2  # input pixel coordinate
    lo = np.floor(pos).astype(int)
    mat = np.zeros((size, size))
    for i, (j, f) in enumerate(zip(lo, pos - lo)):
        for col, weight in ((j, 1 - f), (j + 1, f)):
            if 0 <= col < size:
                mat[i, col] += weight
    return mat


def _rank(graph: onnx.GraphProto, name: str) -> int:
    (vi,) = [v for v in graph.input if v.name == name]
    return len(vi.type.tensor_type.shape.dim)


def add_zoom(model: onnx.ModelProto, su: float, sv: float) -> onnx.ModelProto:
    """The model with its inputs magnified and its (u, v) outputs scaled back."""
    g = model.graph
    size = g.input[0].type.tensor_type.shape.dim[-2].dim_value
    rows = zoom_matrix(size, sv).astype(np.float32)
    cols = zoom_matrix(size, su).astype(np.float32)
    g.initializer.extend(
        [
            numpy_helper.from_array(rows, "zoom_rows"),
            numpy_helper.from_array(cols, "zoom_cols"),
        ]
    )
    added = []
    for cast in [
        n for n in g.node if n.op_type == "Cast" and n.input[0] in ("demo", "obs")
    ]:
        old = cast.output[0]
        raw, half = f"{old}_unzoomed", f"{old}_rows"
        cast.output[0] = raw
        first, second = EQUATIONS[_rank(g, cast.input[0])]
        added.append(
            (
                cast,
                [
                    helper.make_node(
                        "Einsum", ["zoom_rows", raw], [half], equation=first
                    ),
                    helper.make_node(
                        "Einsum", [half, "zoom_cols"], [old], equation=second
                    ),
                ],
            )
        )
    for cast, nodes in added:
        at = list(g.node).index(cast) + 1
        for k, node in enumerate(nodes):
            g.node.insert(at + k, node)
    scale = np.ones(_width(g), np.float32)
    scale[:2] = (1 / su, 1 / sv)
    return _on_output(model, "Mul", scale, "zoom_back")


def _width(g: onnx.GraphProto) -> int:
    return g.output[0].type.tensor_type.shape.dim[-1].dim_value


def _on_output(
    model: onnx.ModelProto, op: str, value: np.ndarray, name: str
) -> onnx.ModelProto:
    """The output replaced by `op`(output, value)."""
    g = model.graph
    out = g.output[0].name
    (last,) = [n for n in g.node if out in n.output]
    last.output[list(last.output).index(out)] = f"{out}_{name}"
    g.initializer.append(numpy_helper.from_array(value, name))
    g.node.append(helper.make_node(op, [f"{out}_{name}", name], [out]))
    return model


def add_depth_offset(model: onnx.ModelProto, metres: float) -> onnx.ModelProto:
    """The model with `metres` added to every waypoint's w."""
    offset = np.zeros(_width(model.graph), np.float32)
    offset[2] = metres
    return _on_output(model, "Add", offset, "depth_offset")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("model")
    ap.add_argument("out")
    ap.add_argument("--zoom", type=float, nargs=2, metavar=("SU", "SV"))
    ap.add_argument("--depth-offset", type=float, default=0.0, metavar="METRES")
    ap.add_argument("--per-frame-convs", action="store_true")
    ap.add_argument("--copy-upsamples", action="store_true")
    ap.add_argument("--block-attention", action="store_true")
    ap.add_argument("--regroup-first-convs", action="store_true")
    ap.add_argument(
        "--regroup-max-channels", type=int, default=MAX_CHANNELS, metavar="C"
    )
    ap.add_argument("--unfuse-inner-softmaxes", action="store_true")
    args = ap.parse_args()
    model = onnx.load(args.model)
    if args.zoom:
        model = add_zoom(model, *args.zoom)
    if args.depth_offset:
        model = add_depth_offset(model, args.depth_offset)
    if args.per_frame_convs:
        print(f"{split_batched_convs(model)} convolutions split per frame")
    if args.copy_upsamples:
        print(f"{copy_upsamples(model)} nearest upsamplings written as copies")
    if args.block_attention:
        print(f"{split_prefix_attention(model)} masked attentions split into blocks")
    if args.regroup_first_convs:
        n = regroup_first_convs(model, args.regroup_max_channels)
        print(f"{n} convolutions regrouped over 2x2 blocks")
    if args.unfuse_inner_softmaxes:
        print(f"{unfuse_inner_softmaxes(model)} inner-axis softmaxes written out")
    (meta,) = [p for p in model.metadata_props if p.key == ONNX_METADATA_KEY]
    manifest = json.loads(meta.value)
    if args.zoom or args.depth_offset:
        manifest["model_id"] += "-patched"
        meta.value = json.dumps(manifest, indent=2)
    onnx.checker.check_model(model)
    onnx.save(model, args.out)
    Path(f"{args.out}.manifest.json").write_text(meta.value + "\n")
    print(
        f"{args.out}: {args.model}, zoom {args.zoom}, depth offset {args.depth_offset} m"
    )


if __name__ == "__main__":
    main()
