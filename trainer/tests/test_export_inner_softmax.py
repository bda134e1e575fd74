"""Inner-axis softmaxes written out: the same values to float rounding, last-axis ones left."""

from __future__ import annotations

import numpy as np
import onnx
import torch
from onnx_graphs import export, run
from torch import nn

from awda.export.inner_softmax import unfuse_inner_softmaxes


class _Pointer(nn.Module):
    """A softmax over tokens [B, N, C] (axis 1), as the readout's pointer, and one over the
    last axis, as attention."""

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:  # noqa: D102
        return torch.softmax(x, 1), torch.softmax(x, -1)


def test_an_inner_softmax_becomes_its_arithmetic() -> None:
    x = torch.randn(2, 36, 5) * 30  # large logits: the max must come out first
    model = export(_Pointer().eval(), x)
    want = run(model, x.numpy())
    assert unfuse_inner_softmaxes(model) == 1
    onnx.checker.check_model(model)
    ops = [n.op_type for n in model.graph.node]
    assert ops.count("Softmax") == 1 and "ReduceMax" in ops
    got = run(model, x.numpy())
    for g, w in zip(got, want, strict=True):
        assert np.all(np.isfinite(g))
        np.testing.assert_allclose(g, w, atol=1e-6)


def test_a_last_axis_softmax_stays() -> None:
    model = export(nn.Softmax(-1).eval(), torch.randn(1, 4, 6))
    before = model.SerializeToString()
    assert unfuse_inner_softmaxes(model) == 0
    assert model.SerializeToString() == before
