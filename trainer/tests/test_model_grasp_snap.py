"""The grasp at MovedHead's "object now": which waypoints move, and when."""

from __future__ import annotations

import pytest
import torch

from awda.model.config import ModelConfig
from awda.model.grasp_snap import prefix_counts, snap_grasp
from awda.model.net import WaypointNet
from awda.model.waypoints import SETS
from awda.train.config import load_config

BASE = {"readout": "demo_path", "displacement": "moved", "image_size": 32, "frames": 3}


def test_only_each_sets_first_on_waypoint_moves_to_the_point() -> None:
    plan = torch.rand(1, 2, 15, 5)
    plan[..., 3] = 0.0  # attribute 0 off everywhere ...
    # ... but here: set (3, 6) from 4, set (6, 10) from 7, set (10, 15) from 12
    on = [4, 5, 7, 8, 9, 12, 14]
    plan[:, :, on, 3] = 0.2
    point = torch.tensor([[0.3, -0.4, 1.5]])
    out = snap_grasp(plan, point, prefix_counts())
    moved = [i for i in range(15) if not torch.equal(out[0, :, i], plan[0, :, i])]
    assert moved == [4, 7, 12]
    for i in moved:
        assert torch.equal(out[0, :, i, :3], point.expand(2, 3))
        assert torch.equal(out[0, :, i, 3:], plan[0, :, i, 3:])  # attributes kept
    assert [b - a for a, b in SETS] == [1, 2, 3, 4, 5]


def _nets() -> tuple[WaypointNet, WaypointNet]:
    """The same weights without and with the rule; every frame reads "held", so each set's
    first waypoint is its first "on" one."""
    torch.manual_seed(0)
    plain = WaypointNet(ModelConfig(**BASE, trunk_channels=[8, 16, 16]))
    with torch.no_grad():
        plain.points.net[-1].bias[2] = 10.0
    snapping = WaypointNet(ModelConfig(**BASE, trunk_channels=[8, 16, 16], grasp_at_object=True))
    snapping.load_state_dict(plain.state_dict())
    return plain, snapping


def test_the_net_grasps_at_object_now_outside_training_only() -> None:
    plain, snapping = _nets()
    demo, obs = torch.rand(2, 3, 32, 32, 3), torch.rand(2, 32, 32, 3)
    with torch.no_grad():
        want = plain.eval()(demo, obs, everything=True)
        got = snapping.eval()(demo, obs)
        firsts = [a for a, _ in SETS]
        now = want["scene"][:, 1]
        for i in firsts:
            torch.testing.assert_close(got[:, :, i, :3], now[:, None].expand(-1, 2, -1))
        rest = [i for i in range(15) if i not in firsts]
        assert torch.equal(got[:, :, rest], want["plan"][:, :, rest])
        # training trains the plan itself: the rule is off there
        torch.manual_seed(1)
        train_plain = plain.train()(demo, obs)
        torch.manual_seed(1)
        assert torch.equal(snapping.train()(demo, obs), train_plain)


def test_the_rule_needs_moved_and_the_start_timing() -> None:
    with pytest.raises(ValueError, match="grasp_at_object needs displacement"):
        WaypointNet(ModelConfig(**{**BASE, "displacement": "mlp"}, grasp_at_object=True))
    with pytest.raises(ValueError, match="attr_from: start"):
        load_config("quick", ["model.grasp_at_object=true"]).resolved()
