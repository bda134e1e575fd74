"""Per-frame convolutions: the same outputs, and only batched convolutions split."""

from __future__ import annotations

import numpy as np
import onnx
import torch
from onnx_graphs import export, run
from torch import nn

from awda.export.per_frame_conv import split_batched_convs


class _Frames(nn.Module):
    """A batch of 3 frames through two convs, then one conv on their mean (batch 1)."""

    def __init__(self) -> None:
        super().__init__()
        self.a = nn.Conv2d(3, 4, 3, 2, 1)
        self.b = nn.Conv2d(4, 4, 1)
        self.c = nn.Conv2d(4, 2, 3, 1, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # noqa: D102
        y = self.b(torch.relu(self.a(x.reshape(3, 3, 16, 16))))
        return self.c(y.mean(0, keepdim=True))


def test_batched_convs_split_and_agree() -> None:
    torch.manual_seed(0)
    x = torch.rand(1, 9, 16, 16)
    model = export(_Frames().eval(), x)
    (want,) = run(model, x.numpy())
    assert split_batched_convs(model) == 2  # a and b; c sees a batch of 1
    onnx.checker.check_model(model)
    ops = [n.op_type for n in model.graph.node]
    assert ops.count("Conv") == 3 + 3 + 1 and ops.count("Split") == 2
    np.testing.assert_allclose(run(model, x.numpy())[0], want, atol=1e-6)


def test_nothing_to_split_leaves_the_graph() -> None:
    model = export(nn.Conv2d(3, 2, 3), torch.rand(1, 3, 8, 8))
    before = model.SerializeToString()
    assert split_batched_convs(model) == 0
    assert model.SerializeToString() == before
