"""The waypoint network f(demo, obs): trunk -> positional encoding -> attention -> readout."""

from __future__ import annotations

import torch
from torch import nn

from awda.model.attention import NonLocalBlock, frame_causal_mask, sinusoidal_encoding
from awda.model.config import ModelConfig
from awda.model.demo_path import FramePointHead, MovedHead, displacement, grasp_cue
from awda.model.grasp_snap import set_matrices, snap_grasp
from awda.model.heads import build_heads
from awda.model.object_maps import ObjectMapsHead, chosen_maps, moved_kind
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
        heads = build_heads(cfg, c, side, self.trunk.fine_channels)
        # attribute names fixed: they are the state dict's keys
        self.points: FramePointHead | None = heads.points
        self.moved: MovedHead | None = heads.moved
        self.objects: ObjectMapsHead | None = heads.objects
        self.readout: nn.Module = heads.readout
        if cfg.grasp_at_object:
            self.register_buffer("grasp_mats", set_matrices(), persistent=False)

    def forward(
        self, demo: torch.Tensor, obs: torch.Tensor, everything: bool = False
    ) -> torch.Tensor | dict[str, torch.Tensor]:
        """demo [B, T, H, W, 3], obs [B, H, W, 3], floats in [0, 1] -> [B, heads, 15, 3 + k]
        (with `everything`, the dict of `forward_all`)."""
        out = self.forward_all(demo, obs)
        return out if everything else out["plan"]

    def forward_all(self, demo: torch.Tensor, obs: torch.Tensor) -> dict[str, torch.Tensor]:
        """{"plan": [B, heads, 15, 3 + k]} and, for the demo-path readout, "points":
        [B, T + 1, 3 + k] (u, v, w, attribute logits) of the tool in every frame, o1 last,
        and "delta": [B, heads, 2, 3], the object's and the goal's (u, v, w) displacement
        demo -> o1 (as the plan uses it: gated if the model has the gate); with `MovedHead`,
        "scene" [B, 4, 3]: object then, now, goal then, now (u, v, w), and with its gate
        "gate" [B, 2]."""
        b, t = demo.shape[:2]
        frames = torch.cat((demo, obs.unsqueeze(1)), 1)  # [B, T + 1, H, W, 3], o1 last
        x = (frames.flatten(0, 1).permute(0, 3, 1, 2) - self.mean) / self.std
        if self.points is None:
            fine, x = None, self.trunk(x)  # [B (T+1), C, h, w]
        else:
            fine, x = self.trunk.pyramid(x)
        c = x.shape[1]
        tokens = x.reshape(b, t + 1, c, -1).permute(0, 1, 3, 2).reshape(b, -1, c)
        tokens = self.pos_drop(tokens + self.pos)  # time, then space
        for i, block in enumerate(self.attn):
            # only o1's map is read out: outside training the last layer computes only
            # o1's tokens (the same numbers, an 11th of that layer's attention)
            last = i == len(self.attn) - 1 and not self.training
            tokens = block(tokens, self.mask, self.tokens_per_frame if last else None)
        o1 = tokens[:, -self.tokens_per_frame :]
        if self.points is None:
            return {"plan": self.readout(o1)}
        heads = self._frame_heads(fine, x, b, t + 1)
        moved = displacement(heads["scene"], heads.get("gate")) if "scene" in heads else None
        plan, delta = self.readout(heads["points"][:, :t], o1, moved)
        if self.cfg.grasp_at_object and not self.training:
            plan = snap_grasp(plan, heads["scene"][:, 1], self.grasp_mats, self.cfg.grasp_timing)
        return {"plan": plan, "delta": delta, **heads}

    def _frame_heads(
        self, fine: torch.Tensor, x: torch.Tensor, b: int, n: int
    ) -> dict[str, torch.Tensor]:
        """The per-frame heads on the trunk maps of n frames per sample (first = demo frame
        0, last = o1): "points" [B, n, 3 + k] and their heatmaps' logits "point_maps"
        [B, n, h*w]; with `MovedHead`, "scene" [B, 4, 3], "scene_maps" [B, 4, h*w] (and
        "gate" [B, 2] if it has one); with object maps, "object_maps" [B, 2K, h*w] (demo
        frame 0's K, then o1's)."""
        points, maps = self.points.forward_maps(fine, x)
        out = {"points": points.view(b, n, -1), "point_maps": maps.view(b, n, -1)}
        f, c = fine.view(b, n, *fine.shape[1:]), x.view(b, n, *x.shape[1:])
        chosen = None
        if self.objects is not None:
            select = self.moved is not None and self.moved.select
            # demo frame 0, o1, and to choose the kind the demo's last frame
            which = [0, n - 1, n - 2] if select else [0, n - 1]
            fs = torch.stack([f[:, i] for i in which], 1).flatten(0, 1)
            cs = torch.stack([c[:, i] for i in which], 1).flatten(0, 1)
            every = self.objects(fs, cs).view(b, len(which), -1, maps.shape[-1])  # [B, F, K, hw]
            out["object_maps"] = every[:, :2].flatten(1, 2)  # [B, 2K, hw]
            if select:
                kind = moved_kind(every[:, 0], every[:, 2], self.objects.grid)
                chosen = chosen_maps(every[:, :2], kind)
        if self.moved is not None:
            cue = None
            if self.moved.cue:  # the demo's frames are all but the last (o1)
                cue = grasp_cue(out["points"][:, :-1], self.moved.grid, self.moved.up.size[0])
            out["scene"], gate, out["scene_maps"] = self.moved(
                f[:, 0], c[:, 0], f[:, -1], c[:, -1], cue, chosen
            )
            if gate is not None:
                out["gate"] = gate
        return out

    def frame_heads(self, frames: torch.Tensor) -> dict[str, torch.Tensor]:
        """[B, N, H, W, 3] in [0, 1] -> the frame heads alone, no attention (the
        frames-first phase of training): see `_frame_heads`."""
        if self.points is None:
            raise ValueError("frame_heads needs the demo_path readout")
        b, n = frames.shape[:2]
        x = (frames.flatten(0, 1).permute(0, 3, 1, 2) - self.mean) / self.std
        fine, x = self.trunk.pyramid(x)
        return self._frame_heads(fine, x, b, n)

    def init_depth(self, depth: float) -> None:
        """Start the depth outputs at a typical camera depth, so early back-projections
        land in the scene."""
        if self.points is not None:
            self.points.depth0.fill_(depth)
        if self.moved is not None:
            self.moved.depth0.fill_(depth)
        else:
            self.readout.init_depth(depth)


def select_head(out: torch.Tensor, head: torch.Tensor) -> torch.Tensor:
    """[B, heads, 15, D] and per-sample head index [B] -> [B, 15, D]."""
    head = head.clamp(max=out.shape[1] - 1)  # single-head ablation: everyone uses head 0
    return out[torch.arange(out.shape[0], device=out.device), head]


def count_parameters(model: nn.Module) -> int:
    """Trainable parameter count."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)
