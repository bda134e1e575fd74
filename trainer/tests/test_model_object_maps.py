"""Per-kind object heatmaps and the held kind's map in o1."""

from __future__ import annotations

import pytest
import torch

from awda.model.config import ModelConfig
from awda.model.net import WaypointNet
from awda.model.object_maps import demo_object_map


def _peaked(cells: list[int], hw: int) -> torch.Tensor:
    """[1, len(cells), hw] logits, each kind sharply at its cell."""
    maps = torch.full((1, len(cells), hw), -20.0)
    for k, c in enumerate(cells):
        maps[0, k, c] = 20.0
    return maps


def test_the_kind_under_the_cue_is_looked_up_in_o1() -> None:
    """Kind 0 sits at cell 3 and kind 1 at cell 9 in demo frame 0; the grasp blob is on
    cell 9, so the output is o1's map of kind 1 (at cell 20), not kind 0's (cell 5)."""
    hw = 36
    maps = torch.cat((_peaked([3, 9], hw), _peaked([5, 20], hw)), 1)  # then, now
    cue = torch.zeros(1, hw)
    cue[0, 9] = 1.0
    out = demo_object_map(maps, cue)
    assert out.shape == (1, hw) and out.argmax().item() == 20
    assert out[0, 20] == pytest.approx(hw, rel=1e-3) and out[0, 5] < 1e-3


def test_object_select_needs_the_cue_and_the_maps() -> None:
    base = {"readout": "demo_path", "displacement": "moved", "image_size": 32, "frames": 3}
    base["trunk_channels"] = [8, 16, 16]
    with pytest.raises(ValueError, match="object_select"):
        WaypointNet(ModelConfig(**base, object_maps=4, object_select=True))
    with pytest.raises(ValueError, match="object_maps needs"):
        WaypointNet(ModelConfig(image_size=32, frames=3, object_maps=4))
    net = WaypointNet(ModelConfig(**base, object_maps=4, moved_cue=True, object_select=True))
    out = net(torch.rand(2, 3, 32, 32, 3), torch.rand(2, 32, 32, 3), everything=True)
    assert out["object_maps"].shape == (2, 8, 64) and out["scene"].shape == (2, 4, 3)
