"""Copied upsamplings: the same values bit for bit, and only whole-factor nearest ones."""

from __future__ import annotations

import numpy as np
import onnx
import torch
from onnx_graphs import export, run
from torch import nn

from awda.export.copy_upsample import copy_upsamples


class _Heads(nn.Module):
    """A coarse map brought up to the fine one's size (nearest, 2 x 3) and concatenated, as
    the frame head does, and a bilinear upsampling that must stay a Resize."""

    def __init__(self) -> None:
        super().__init__()
        self.up = nn.Upsample(size=(8, 12), mode="nearest")
        self.smooth = nn.Upsample(scale_factor=2, mode="bilinear", align_corners=False)
        self.conv = nn.Conv2d(5, 2, 1)

    def forward(self, fine: torch.Tensor, coarse: torch.Tensor) -> tuple[torch.Tensor, ...]:  # noqa: D102
        y = self.conv(torch.cat((fine, self.up(coarse)), 1))
        return y, self.smooth(coarse)


def test_nearest_upsamplings_become_copies_with_the_same_values() -> None:
    torch.manual_seed(0)
    fine, coarse = torch.rand(3, 2, 8, 12), torch.rand(3, 3, 4, 4)
    model = export(_Heads().eval(), fine, coarse)
    want = run(model, fine.numpy(), coarse.numpy())
    assert copy_upsamples(model) == 1  # the nearest one; bilinear is not a copy
    onnx.checker.check_model(model)
    ops = [n.op_type for n in model.graph.node]
    assert ops.count("Resize") == 1 and ops.count("Unsqueeze") >= 2
    got = run(model, fine.numpy(), coarse.numpy())
    for g, w in zip(got, want, strict=True):
        assert np.array_equal(g, w)


def test_a_fractional_factor_stays_a_resize() -> None:
    model = export(nn.Upsample(size=(6, 6), mode="nearest").eval(), torch.rand(1, 2, 4, 4))
    before = model.SerializeToString()
    assert copy_upsamples(model) == 0
    assert model.SerializeToString() == before
