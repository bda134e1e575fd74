"""Block attentions: the frame-causal masked attention's values, without the masked work."""

from __future__ import annotations

import numpy as np
import onnx
import torch
from onnx_graphs import export, run
from torch import nn

from awda.export.prefix_attention import prefix_blocks, split_prefix_attention
from awda.model.attention import einsum_attention, frame_causal_mask


class _Attention(nn.Module):
    """Masked attention over 3 frames of 4 tokens, and the last frame's queries alone."""

    def __init__(self, mask: torch.Tensor) -> None:
        super().__init__()
        self.register_buffer("mask", mask)

    def forward(self, q: torch.Tensor, k: torch.Tensor, v: torch.Tensor):  # noqa: D102
        every = einsum_attention(q, k, v, self.mask, 0.5)
        last = einsum_attention(q[:, :, -4:], k, v, self.mask[-4:], 0.5)
        return every, last


def test_frame_causal_attention_splits_into_blocks_with_the_same_values() -> None:
    torch.manual_seed(0)
    q, k, v = (torch.randn(1, 2, 12, 8) for _ in range(3))
    model = export(_Attention(frame_causal_mask(3, 4)).eval(), q, k, v)
    want = run(model, q.numpy(), k.numpy(), v.numpy())
    assert split_prefix_attention(model) == 2
    onnx.checker.check_model(model)
    ops = [n.op_type for n in model.graph.node]
    assert ops.count("Softmax") == 3 + 1 and "Add" not in ops  # 3 blocks; the last: 1
    got = run(model, q.numpy(), k.numpy(), v.numpy())
    for g, w in zip(got, want, strict=True):
        np.testing.assert_allclose(g, w, atol=1e-6)


def test_prefix_blocks_read_the_mask() -> None:
    mask = frame_causal_mask(3, 2).numpy()
    assert prefix_blocks(mask) == [(0, 2, 2), (2, 4, 4), (4, 6, 6)]
    assert prefix_blocks(mask[-2:]) == [(0, 2, 6)]
    assert prefix_blocks(mask.T) is None  # allows a suffix, not a prefix
    assert prefix_blocks(np.full((2, 2), -1.0, np.float32)) is None  # a soft mask


def test_a_soft_mask_stays_as_it_is() -> None:
    torch.manual_seed(0)
    q, k, v = (torch.randn(1, 2, 12, 8) for _ in range(3))
    model = export(_Attention(torch.randn(12, 12)).eval(), q, k, v)
    before = model.SerializeToString()
    assert split_prefix_attention(model) == 0
    assert model.SerializeToString() == before
