"""Our own Meta-World experts, where the library's policy cannot be imitated."""

from __future__ import annotations

import numpy as np
import pytest

from awda.data.rollout import run_expert
from awda.families.metaworld.expert import (
    BoxCloseExpert,
    HandlePullExpert,
    MetaWorldExpert,
    SweepIntoExpert,
    make_expert,
)


def test_make_expert_picks_ours_only_where_we_have_one() -> None:
    assert isinstance(make_expert("handle-pull-v3", "sawyer"), HandlePullExpert)
    assert isinstance(make_expert("sweep-into-v3", "sawyer"), SweepIntoExpert)
    assert isinstance(make_expert("box-close-v3", "sawyer"), BoxCloseExpert)
    assert isinstance(make_expert("handle-pull-side-v3", "sawyer"), MetaWorldExpert)


def _scene(task: str):
    from awda.families.metaworld.scene import Scene

    return Scene(task, image_size=64, depth_size=32, seed=0)


@pytest.fixture(scope="module")
def scene():
    with _scene("handle-pull-v3") as s:
        yield s


@pytest.mark.parametrize("variation", [500000000, 500000005, 500000012])
def test_handle_pull_expert_lifts_the_bar_in_one_straight_stroke(scene, variation) -> None:
    """5 and 12 start with the hand over the bar (it must not press down on it). The
    library's policy saws back and forth in y (~4 cm) on its way up; ours keeps y fixed."""
    rec = run_expert(scene, variation, HandlePullExpert(), steps_after_success=0)
    arr = rec.arrays()
    assert arr["success"].any() and rec.num_states < 120
    rising = arr["tcp"][np.argmin(arr["tcp"][:, 2]) :]  # from the lowest point on
    assert np.ptp(rising[:, 1]) < 0.01
    assert np.all(arr["action"][:, 3] == 1.0)  # the hand stays closed


def _ours_where_theirs_fails(scene, task: str, variation: int, ours, states: int) -> dict:
    """Our expert's rollout arrays where the library's policy fails in 500 steps; ours
    must succeed within `states`."""
    theirs = run_expert(scene, variation, MetaWorldExpert(task), 0)
    assert not theirs.arrays()["success"].any()
    rec = run_expert(scene, variation, ours, steps_after_success=0)
    arr = rec.arrays()
    assert arr["success"].any() and rec.num_states < states
    return arr


@pytest.fixture(scope="module")
def sweep_scene():
    with _scene("sweep-into-v3") as s:
        yield s


@pytest.mark.parametrize("variation", [500000006, 500000016])
def test_sweep_into_expert_succeeds_where_the_library_policy_drags_the_cube_back(
    sweep_scene, variation
) -> None:
    """In these two the cube starts near the hand: the library's policy lands its closed
    fingers on the cube and drags it away from the hole (fails in 500 steps)."""
    arr = _ours_where_theirs_fails(sweep_scene, "sweep-into-v3", variation, SweepIntoExpert(), 120)
    low = arr["tcp"][:, 2] < arr["tcp"][0, 2] - 0.04  # once the hand is well down
    assert low.any()
    assert np.all(arr["action"][: np.argmax(low), 3] == -1.0)  # it went down open


@pytest.fixture(scope="module")
def box_scene():
    with _scene("box-close-v3") as s:
        yield s


@pytest.mark.parametrize("variation", [500000001, 500000003])
def test_box_close_expert_closes_where_the_library_policy_chases_the_lid(
    box_scene, variation
) -> None:
    """Here the library's policy takes the lid off centre and then chases it with the
    hand to the workspace's edge (no success in 500 steps); ours carries the lid."""
    arr = _ours_where_theirs_fails(box_scene, "box-close-v3", variation, BoxCloseExpert(), 250)
    assert arr["tcp"][:, 0].max() < 0.2  # never off towards the edge
