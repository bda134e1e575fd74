"""The waypoint network f(demo, obs): trunk -> positional encoding -> attention -> readout."""

from __future__ import annotations

import torch
from torch import nn

from awda.model.attention import NonLocalBlock, frame_causal_mask, sinusoidal_encoding
from awda.model.config import ModelConfig
from awda.model.readout import WaypointReadout
from awda.model.trunks import build_trunk


class WaypointNet(nn.Module):
    """Predicts every head's 15 waypoints (u, v, w, a...) from T demo frames and o1."""

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        self.cfg = cfg
        self.trunk = build_trunk(cfg)
        if cfg.image_size % self.trunk.stride:
            raise ValueError(f"image_size {cfg.image_size} not a multiple of {self.trunk.stride}")
        side = cfg.image_size // self.trunk.stride
        c = self.trunk.out_channels
        self.tokens_per_frame = side * side
        n = (cfg.frames + 1) * self.tokens_per_frame
        self.register_buffer("mean", torch.tensor(cfg.mean).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(cfg.std).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("pos", sinusoidal_encoding(n, c), persistent=False)
        self.register_buffer(
            "mask", frame_causal_mask(cfg.frames + 1, side * side), persistent=False
        )
        self.pos_drop = nn.Dropout(cfg.dropout)
        self.attn = nn.ModuleList(
            NonLocalBlock(c, cfg.attn_dim, cfg.attn_heads, cfg.dropout, cfg.attn_scale)
            for _ in range(cfg.attn_layers)
        )
        self.readout = WaypointReadout(
            c, side, side, cfg.hidden, cfg.dropout, cfg.heads, cfg.waypoints, cfg.attributes
        )

    def forward(self, demo: torch.Tensor, obs: torch.Tensor) -> torch.Tensor:
        """demo [B, T, H, W, 3], obs [B, H, W, 3], floats in [0, 1] -> [B, heads, 15, 3 + k]."""
        b, t = demo.shape[:2]
        frames = torch.cat((demo, obs.unsqueeze(1)), 1)  # [B, T + 1, H, W, 3], o1 last
        x = frames.flatten(0, 1).permute(0, 3, 1, 2)
        x = self.trunk((x - self.mean) / self.std)  # [B (T+1), C, h, w]
        c = x.shape[1]
        tokens = x.view(b, t + 1, c, -1).permute(0, 1, 3, 2).reshape(b, -1, c)  # time, then space
        tokens = self.pos_drop(tokens + self.pos)
        for block in self.attn:
            tokens = block(tokens, self.mask)
        return self.readout(tokens[:, -self.tokens_per_frame :])  # only o1's map is read out


def select_head(out: torch.Tensor, head: torch.Tensor) -> torch.Tensor:
    """[B, heads, 15, D] and per-sample head index [B] -> [B, 15, D]."""
    head = head.clamp(max=out.shape[1] - 1)  # single-head ablation: everyone uses head 0
    return out[torch.arange(out.shape[0], device=out.device), head]


def count_parameters(model: nn.Module) -> int:
    """Trainable parameter count."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)
