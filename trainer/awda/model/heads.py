"""The model factory beside the trunk factory: a config's readout name -> its modules.

A readout is the readout module proper plus any per-frame heads it reads from. A new
variant is one builder here (its module elsewhere in `awda.model`) and one config line
(`model.readout`); `WaypointNet` wires whatever the builder returns.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from torch import nn

from awda.model.config import ModelConfig
from awda.model.demo_path import DemoPathReadout, FramePointHead, MovedHead
from awda.model.object_maps import ObjectMapsHead
from awda.model.readout import WaypointReadout

DISPLACEMENTS = ("mlp", "moved")


@dataclass
class Heads:
    """What a readout adds to the trunk and attention."""

    readout: nn.Module
    points: FramePointHead | None = None  # every frame's tool point (demo-path family)
    moved: MovedHead | None = None  # object / goal points in demo frame 0 and o1
    objects: ObjectMapsHead | None = None  # every object kind's map (training only)


def _paper(cfg: ModelConfig, channels: int, side: int, fine_channels: int) -> Heads:
    if cfg.object_maps:
        raise ValueError("object_maps needs the demo_path readout")
    if cfg.grasp_at_object:
        raise ValueError("grasp_at_object needs the demo_path readout")
    return Heads(
        WaypointReadout(
            channels, side, side, cfg.hidden, cfg.dropout, cfg.heads, cfg.waypoints, cfg.attributes
        )
    )


def _demo_path(cfg: ModelConfig, channels: int, side: int, fine_channels: int) -> Heads:
    if cfg.displacement not in DISPLACEMENTS:
        raise ValueError(f"unknown displacement {cfg.displacement!r} ({', '.join(DISPLACEMENTS)})")
    fine, moved = 2 * side, cfg.displacement == "moved"
    if cfg.displacement_gate and not moved:
        raise ValueError("displacement_gate needs displacement: moved")
    select = cfg.object_select
    if select and not (moved and cfg.object_maps):
        raise ValueError("object_select needs displacement: moved and object_maps")
    if cfg.grasp_at_object and not moved:
        raise ValueError("grasp_at_object needs displacement: moved")
    # built in this order (points, moved, readout): it fixes how the seed initialises
    # them, so a preset retrains the model its run recorded
    points = FramePointHead(fine_channels, channels, fine, fine, cfg.attributes)
    mover = (
        MovedHead(fine_channels, channels, fine, fine, cfg.displacement_gate, cfg.moved_cue, select)
        if moved
        else None
    )
    readout = DemoPathReadout(
        channels, side, cfg.hidden, cfg.dropout, cfg.heads, cfg.frames, cfg.attributes, moved
    )
    objects = None  # built last: the modules above start as without it
    if cfg.object_maps:
        objects = ObjectMapsHead(fine_channels, channels, fine, fine, cfg.object_maps)
    return Heads(readout, points=points, moved=mover, objects=objects)


READOUTS: dict[str, Callable[[ModelConfig, int, int, int], Heads]] = {
    "paper": _paper,
    "demo_path": _demo_path,
}


def build_heads(cfg: ModelConfig, channels: int, side: int, fine_channels: int) -> Heads:
    """The modules of `cfg.readout` for a trunk of `channels` on a side x side map (and
    `fine_channels` on its stride / 2 map)."""
    if cfg.readout not in READOUTS:
        raise ValueError(f"unknown readout {cfg.readout!r} ({', '.join(READOUTS)})")
    return READOUTS[cfg.readout](cfg, channels, side, fine_channels)
