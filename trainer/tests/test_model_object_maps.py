"""Per-kind object heatmaps, the kind the demo moved, and its maps in MovedHead."""

from __future__ import annotations

import pytest
import torch

from awda.model.config import ModelConfig
from awda.model.demo_path import cell_centres
from awda.model.net import WaypointNet
from awda.model.object_maps import chosen_maps, moved_kind


def _peaked(cells: list[int], hw: int) -> torch.Tensor:
    """[1, len(cells), hw] logits, each kind sharply at its cell."""
    maps = torch.full((1, len(cells), hw), -20.0)
    for k, c in enumerate(cells):
        maps[0, k, c] = 20.0
    return maps


def test_the_kind_that_moved_during_the_demo_is_chosen_and_found_in_o1() -> None:
    """Kinds 0 and 2 stay put from the demo's first frame to its last, kind 1 moves: kind
    1 is chosen, and its maps (then, now) are what comes out."""
    hw = 36
    first, last = _peaked([3, 9, 14], hw), _peaked([3, 33, 14], hw)
    kind = moved_kind(first, last, cell_centres(6, 6))
    assert kind.argmax().item() == 1 and kind[0, 1] > 0.99
    now = _peaked([5, 20, 30], hw)
    out = chosen_maps(torch.stack((first, now), 1), kind)  # [1, 2, hw]
    assert out.shape == (1, 2, hw)
    assert out[0, 0].argmax().item() == 9 and out[0, 1].argmax().item() == 20
    assert out.sum(-1).allclose(torch.ones(1, 2))


def test_object_select_replaces_the_object_points_and_needs_the_maps() -> None:
    base = {"readout": "demo_path", "displacement": "moved", "image_size": 32, "frames": 3}
    base["trunk_channels"] = [8, 16, 16]
    with pytest.raises(ValueError, match="object_select"):
        WaypointNet(ModelConfig(**base, object_select=True))
    with pytest.raises(ValueError, match="object_maps needs"):
        WaypointNet(ModelConfig(image_size=32, frames=3, object_maps=4))
    torch.manual_seed(0)
    net = WaypointNet(ModelConfig(**base, object_maps=4, object_select=True)).eval()
    demo, obs = torch.rand(2, 3, 32, 32, 3), torch.rand(2, 32, 32, 3)
    out = net(demo, obs, everything=True)
    assert out["object_maps"].shape == (2, 8, 64) and out["scene"].shape == (2, 4, 3)
    # the object's (u, v) then and now are the chosen kind's soft-argmax, not MovedHead's
    k = net.objects(*_maps_of(net, demo, obs, [0, 3, 2])).view(2, 3, 4, -1)
    grid = cell_centres(8, 8)
    want = chosen_maps(k[:, :2], moved_kind(k[:, 0], k[:, 2], grid)) @ grid
    torch.testing.assert_close(out["scene"][:, :2, :2], want, atol=1e-5, rtol=1e-4)


def _maps_of(net: WaypointNet, demo: torch.Tensor, obs: torch.Tensor, which: list[int]):
    """The trunk's (fine, coarse) maps of frames `which` (o1 is frame T), batch-major."""
    frames = torch.cat((demo, obs.unsqueeze(1)), 1)
    x = (frames.flatten(0, 1).permute(0, 3, 1, 2) - net.mean) / net.std
    fine, coarse = net.trunk.pyramid(x)
    n = frames.shape[1]
    pick = [b * n + i for b in range(frames.shape[0]) for i in which]
    return fine[pick], coarse[pick]
