"""Non-local self-attention over the stacked frames, with a frame-level causal mask."""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn


def sinusoidal_encoding(positions: int, channels: int) -> torch.Tensor:
    """[positions, channels] sin/cos encoding (base 10000) of a flat token index."""
    pos = torch.arange(positions, dtype=torch.float64).unsqueeze(1)
    freq = torch.exp(
        -math.log(10000.0) * torch.arange(0, channels, 2, dtype=torch.float64) / channels
    )
    pe = torch.zeros(positions, channels, dtype=torch.float64)
    pe[:, 0::2] = torch.sin(pos * freq)
    pe[:, 1::2] = torch.cos(pos * freq)[:, : channels // 2]
    return pe.float()


def frame_causal_mask(frames: int, tokens_per_frame: int) -> torch.Tensor:
    """[N, N] additive mask: a token sees its own and earlier frames' tokens."""
    f = torch.arange(frames).repeat_interleave(tokens_per_frame)
    allowed = f.view(1, -1) <= f.view(-1, 1)
    # Large and finite rather than -inf: no inf constants in the exported graph; and one
    # that float16 holds, so a half-weights export stores the mask in half too. A masked
    # score's exp() is 0 in float32 either way (below exp(-104)).
    return torch.where(allowed, 0.0, -3e4)


def attend(
    q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, mask: torch.Tensor, scale: float
) -> torch.Tensor:
    """softmax(q k^T * scale + mask) v over [B, heads, N, d].

    One function, two graphs of the same numbers (they agree to ~1e-6): torch's fused
    kernel in training, where forward + backward is ~3.5x faster on 2 CPU cores
    (docs/BENCHMARKS.md, "Training throughput"), and explicit einsums in the exported ONNX.
    """
    if torch.onnx.is_in_onnx_export():
        return einsum_attention(q, k, v, mask, scale)
    return F.scaled_dot_product_attention(q, k, v, attn_mask=mask, scale=scale)


def einsum_attention(
    q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, mask: torch.Tensor, scale: float
) -> torch.Tensor:
    """`attend` as two einsums: the softmax output stays untransposed, which tract runs
    ~20x faster than the exporter's decomposition of the fused op."""
    att = torch.softmax(torch.einsum("bhqd,bhkd->bhqk", q, k) * scale + mask, dim=-1)
    return torch.einsum("bhqk,bhkd->bhqd", att, v)


class NonLocalBlock(nn.Module):
    """q, k, v = 1x1 projections; out -> ReLU -> channel dropout -> residual -> BatchNorm.

    Tokens are [B, N, C]; a 1x1 Conv3d over [B, C, F, h, w] is the same map as a Linear
    on tokens, and Dropout1d / BatchNorm1d over [B, C, N] match Dropout3d / BatchNorm3d.
    """

    def __init__(self, channels: int, dim: int, heads: int, dropout: float, scale: str) -> None:
        super().__init__()
        if dim % heads:
            raise ValueError("attn_dim must divide by attn_heads")
        self.heads = heads
        self.q = nn.Linear(channels, dim, bias=False)
        self.k = nn.Linear(channels, dim, bias=False)
        self.v = nn.Linear(channels, dim, bias=False)
        self.out = nn.Linear(dim, channels)
        self.drop = nn.Dropout1d(dropout)
        self.norm = nn.BatchNorm1d(channels)
        self.scale = 1.0 / math.sqrt(channels if scale == "channels" else dim // heads)

    def forward(self, x: torch.Tensor, mask: torch.Tensor, last: int | None = None) -> torch.Tensor:
        """x [B, N, C], mask [N, N] additive -> [B, N, C]; with `last`, only the last `last`
        tokens' outputs, [B, last, C]. That is exact in eval mode, where batch norm works
        token by token; in training it would normalise over fewer tokens."""
        b = x.shape[0]

        def split(t: torch.Tensor) -> torch.Tensor:
            return t.view(b, t.shape[1], self.heads, -1).transpose(1, 2)  # [B, heads, N, d]

        xq, m = (x, mask) if last is None else (x[:, -last:], mask[-last:])
        q, k, v = split(self.q(xq)), split(self.k(x)), split(self.v(x))
        y = attend(q, k, v, m, self.scale).transpose(1, 2).reshape(b, xq.shape[1], -1)
        y = torch.relu(self.out(y)).transpose(1, 2)  # [B, C, N]
        y = self.norm(self.drop(y) + xq.transpose(1, 2))
        return y.transpose(1, 2)
