"""Pure pieces of rollouts: the frame schedule and the TS straight-line controller."""

from __future__ import annotations

import numpy as np
import pytest

from awda.data.rollout import frame_schedule
from awda.data.synth import (
    SynthParams,
    WaypointController,
    line_action,
    reachable_box,
    sample_targets,
)


@pytest.mark.parametrize("states", [2, 20, 31, 32, 73, 500])
def test_frame_schedule(states: int) -> None:
    fs = frame_schedule(states, 31)
    assert fs[0] == 0 and fs[-1] == states - 1 and np.all(np.diff(fs) > 0)
    assert len(fs) == min(states, 31)
    if states > 31:
        brackets = np.array_split(np.arange(len(fs)), 10)
        assert min(len(b) for b in brackets) >= 3


def test_line_action_scales_not_clips() -> None:
    a = line_action(np.zeros(3), np.array([0.3, 0.1, 0.0]), 10.0)
    np.testing.assert_allclose(a, [1.0, 1 / 3, 0.0, -1.0])  # direction kept, gripper open
    a = line_action(np.zeros(3), np.array([0.01, -0.02, 0.0]), 10.0)
    np.testing.assert_allclose(a, [0.1, -0.2, 0.0, -1.0])


def test_targets_in_the_workspace() -> None:
    rng = np.random.default_rng(0)
    for _ in range(50):
        t = sample_targets(rng, SynthParams())
        assert 1 <= len(t) <= 3
        assert np.all(t >= [-0.344, 0.35, 0.044]) and np.all(t <= [0.256, 0.9, 0.344])


def test_reachable_box_respects_the_v3_hand_limits() -> None:
    low, high = reachable_box(np.array([-0.5, 0.4, 0.05]), np.array([0.5, 1.0, 0.5]))
    np.testing.assert_allclose(low, [-0.344, 0.40, 0.044])  # y: the hand stops at 0.40
    np.testing.assert_allclose(high, [0.256, 0.9, 0.344])


def test_controller_advances_and_gives_up() -> None:
    params = SynthParams(max_steps_per_point=3)
    ctrl = WaypointController(np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]), params)
    assert not ctrl.advance(np.array([0.0, 0.0, 0.005]))  # first reached, second pending
    assert ctrl.reached == [True] and ctrl.index == 1
    ctrl.steps_on_target = 3
    assert ctrl.advance(np.zeros(3)) and ctrl.reached == [True, False]
