"""The first convolution over 2x2 blocks: the same values to float rounding, float32 and
float16-behind-Cast weights, and only stride-2 3x3 convolutions on a few channels."""

from __future__ import annotations

import numpy as np
import onnx
import torch
from onnx_graphs import export, run
from torch import nn

from awda.export.half import round_to_half, store_half
from awda.export.per_frame_conv import split_batched_convs
from awda.export.space_to_depth import block_weights, regroup_first_convs


def _trunk() -> nn.Module:
    torch.manual_seed(0)
    return nn.Sequential(
        nn.Conv2d(3, 32, 3, 2, 1), nn.ReLU(), nn.Conv2d(32, 8, 3, 2, 1), nn.ReLU()
    ).eval()


def test_the_rgb_convolution_is_regrouped_with_the_same_values() -> None:
    x = torch.rand(2, 3, 16, 12)
    model = export(_trunk(), x)
    want = run(model, x.numpy())[0]
    assert regroup_first_convs(model) == 1  # the 32-channel one stays
    assert "0.weight" not in {i.name for i in model.graph.initializer}
    onnx.checker.check_model(model)
    convs = [n for n in model.graph.node if n.op_type == "Conv"]
    kernels = [next(a.ints for a in c.attribute if a.name == "kernel_shape") for c in convs]
    assert [list(k) for k in kernels] == [[2, 2], [3, 3]]
    np.testing.assert_allclose(run(model, x.numpy())[0], want, atol=1e-6)


def test_a_weight_held_in_a_constant_node_is_regrouped_and_the_node_dropped() -> None:
    x = torch.rand(1, 3, 8, 8)
    model = export(_trunk(), x)
    want = run(model, x.numpy())[0]
    g = model.graph
    (w,) = [i for i in g.initializer if i.name == "0.weight"]
    g.initializer.remove(w)
    g.node.insert(0, onnx.helper.make_node("Constant", [], ["0.weight"], value=w))
    assert regroup_first_convs(model) == 1
    onnx.checker.check_model(model)
    assert not [n for n in g.node if n.op_type == "Constant" and n.output[0] == "0.weight"]
    np.testing.assert_allclose(run(model, x.numpy())[0], want, atol=1e-6)


def test_a_computed_weight_is_left_alone() -> None:
    x = torch.rand(1, 3, 8, 8)
    model = export(_trunk(), x)
    g = model.graph
    conv = next(n for n in g.node if n.op_type == "Conv")
    g.node.insert(0, onnx.helper.make_node("Identity", ["0.weight"], ["0.weight.id"]))
    conv.input[1] = "0.weight.id"
    assert regroup_first_convs(model) == 0


def test_half_weights_and_per_frame_convolutions_share_one_regrouped_weight() -> None:
    x = torch.rand(3, 3, 8, 8)
    model = export(round_to_half(_trunk()), x)
    assert store_half(model) > 0
    want = run(model, x.numpy())[0]
    assert split_batched_convs(model) == 2
    assert regroup_first_convs(model) == 3  # one per frame
    onnx.checker.check_model(model)
    blocked = [i for i in model.graph.initializer if "/blocks" in i.name]
    assert len(blocked) == 1 and blocked[0].data_type == onnx.TensorProto.FLOAT16
    names = {i.name for i in model.graph.initializer}
    assert "0.weight.f16" not in names and "2.weight.f16" in names  # the old 3x3 one is gone
    np.testing.assert_allclose(run(model, x.numpy())[0], want, atol=1e-6)


def test_every_tap_lands_once_and_the_rest_is_zero() -> None:
    w = np.arange(1, 2 * 3 * 9 + 1, dtype=np.float32).reshape(2, 3, 3, 3)
    b = block_weights(w)
    assert b.shape == (2, 12, 2, 2)
    assert np.count_nonzero(b) == w.size
    assert sorted(b[b != 0].tolist()) == sorted(w.ravel().tolist())


def test_other_convolutions_stay() -> None:
    for conv in (nn.Conv2d(3, 4, 3, 1, 1), nn.Conv2d(3, 4, 5, 2, 2), nn.Conv2d(16, 4, 3, 2, 1)):
        model = export(conv.eval(), torch.rand(1, conv.in_channels, 8, 8))
        before = model.SerializeToString()
        assert regroup_first_convs(model) == 0
        assert model.SerializeToString() == before
    odd = export(nn.Conv2d(3, 4, 3, 2, 1).eval(), torch.rand(1, 3, 9, 8))
    assert regroup_first_convs(odd) == 0
