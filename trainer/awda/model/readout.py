"""Spatial-softmax readout of the observation's map into waypoints for every head."""

from __future__ import annotations

import torch
from torch import nn


class SpatialSoftmax(nn.Module):
    """Per channel: softmax over positions, then the expected (x, y) on linspace(-1, 1)."""

    def __init__(self, height: int, width: int) -> None:
        super().__init__()
        ys, xs = torch.meshgrid(
            torch.linspace(-1, 1, height), torch.linspace(-1, 1, width), indexing="ij"
        )
        self.register_buffer("grid", torch.stack((xs.flatten(), ys.flatten()), 1), persistent=False)

    def forward(self, tokens: torch.Tensor) -> torch.Tensor:
        """tokens [B, h*w, C] -> [B, 2C] (all x then all y)."""
        p = torch.softmax(tokens, dim=1)  # over positions
        xy = torch.einsum("bpc,pk->bkc", p, self.grid)
        return xy.reshape(tokens.shape[0], -1)


class WaypointReadout(nn.Module):
    """[B, h*w, C] -> [B, heads, waypoints, 3 + k] raw (u, v, w, a...)."""

    def __init__(
        self,
        channels: int,
        height: int,
        width: int,
        hidden: int,
        dropout: float,
        heads: int,
        waypoints: int,
        attributes: int,
    ) -> None:
        super().__init__()
        self.shape = (heads, waypoints, 3 + attributes)
        self.softmax = SpatialSoftmax(height, width)
        self.mlp = nn.Sequential(
            nn.Linear(2 * channels, hidden),
            nn.Dropout(dropout),
            nn.ReLU(inplace=True),
            nn.Linear(hidden, heads * waypoints * (3 + attributes)),
        )

    def forward(self, tokens: torch.Tensor) -> torch.Tensor:  # noqa: D102
        return self.mlp(self.softmax(tokens)).view(tokens.shape[0], *self.shape)

    def init_depth(self, depth: float) -> None:
        """Start w at a typical camera depth so early back-projections land in the scene."""
        last = self.mlp[-1]
        with torch.no_grad():
            bias = last.bias.view(*self.shape)
            bias.zero_()
            bias[..., 2] = depth
