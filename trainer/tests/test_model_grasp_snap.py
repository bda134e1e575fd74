"""The grasp at MovedHead's "object now": which waypoints move, and when."""

from __future__ import annotations

import pytest
import torch

from awda.model.config import ModelConfig
from awda.model.grasp_snap import set_matrices, snap_grasp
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
    out = snap_grasp(plan, point, set_matrices())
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


def test_the_paper_timing_moves_the_pair_so_the_runtime_expects_the_point() -> None:
    """Under "end" the runtime expects a grasp's object half way (u, v) from the waypoint
    before the first "on" one, at the lower (the earlier) one's height: plan.rs."""
    plan = torch.rand(1, 1, 15, 5)
    plan[..., 3] = 0.0
    on = [2, 3, 5, 8, 9, 12, 13, 14]  # set (1, 3) from 2, (3, 6) from 3 (its first), ...
    plan[:, :, on, 3] = 0.2
    point = torch.tensor([[0.3, -0.4, 1.5]])
    out = snap_grasp(plan, point, set_matrices(), "end")
    moved = [i for i in range(15) if not torch.equal(out[0, 0, i], plan[0, 0, i])]
    assert moved == [1, 2, 3, 7, 8, 11, 12]
    for j, i in [(1, 2), (7, 8), (11, 12)]:
        expected = torch.cat(((out[0, 0, j, :2] + out[0, 0, i, :2]) / 2, out[0, 0, j, 2:3]))
        torch.testing.assert_close(expected, point[0])
        # one offset for both: the lift keeps its shape
        torch.testing.assert_close(
            out[0, 0, i, :3] - out[0, 0, j, :3], plan[0, 0, i, :3] - plan[0, 0, j, :3]
        )
    torch.testing.assert_close(out[0, 0, 3, :3], point[0])  # "on" from its set's start
    assert torch.equal(out[..., 3:], plan[..., 3:])
    with pytest.raises(ValueError, match="timing"):
        snap_grasp(plan, point, set_matrices(), "middle")


def test_the_rule_needs_moved_and_takes_the_loss_timing() -> None:
    with pytest.raises(ValueError, match="grasp_at_object needs displacement"):
        WaypointNet(ModelConfig(**{**BASE, "displacement": "mlp"}, grasp_at_object=True))
    for timing in ("start", "end"):
        over = ["model.grasp_at_object=true", f"loss.attr_from={timing}"]
        assert load_config("quick", over).resolved().model.grasp_timing == timing
    # off, the field stays at its default, so older runs keep their resume key
    assert load_config("quick", ["loss.attr_from=end"]).resolved().model.grasp_timing == "start"
