"""Attribute mining on synthetic sequences and on real Meta-World v3 rollouts."""

from __future__ import annotations

import numpy as np
import pytest

from awda.data.mining import (
    EXECUTOR_ATTRIBUTES,
    MiningParams,
    mine_executor_attributes,
    mine_hand_closed,
    mine_object_in_gripper,
)


def sequence(n_open: int, closing: int, plateau: float, n_hold: int, n_release: int = 0):
    """Gripper opening and actions: open, a close command, jaws settle on `plateau`."""
    s = np.concatenate(
        [
            np.ones(n_open),
            np.linspace(1.0, plateau, closing),
            np.full(n_hold, plateau),
            np.linspace(plateau, 1.0, n_release) if n_release else np.zeros(0),
        ]
    )
    cmd = np.concatenate([-np.ones(n_open), np.ones(closing + n_hold), -np.ones(n_release)])
    act = np.zeros((s.size, 4))
    act[:, 3] = cmd
    return s, act


def test_grasp_labelled_from_onset_while_closed() -> None:
    s, a = sequence(10, 15, 0.40, 30, n_release=10)
    attr = mine_object_in_gripper(s, a)
    on = np.flatnonzero(attr)
    assert on.size > 0
    # g turns on once the jaws are within d steps of stopping; onset = first hit + 4.
    assert 10 <= on[0] <= 10 + 15 + 4
    assert attr[10 + 15 + 5 : 10 + 15 + 30].all()  # held
    assert not attr[-10:].any()  # released: the command opens, the label goes off
    assert np.all(np.diff(on) == 1)


def test_closing_on_nothing_not_labelled() -> None:
    s, a = sequence(10, 13, 0.30, 40)
    assert not mine_object_in_gripper(s, a).any()


def test_open_gripper_never_labelled() -> None:
    s = np.ones(50)
    a = np.zeros((50, 4))
    a[:, 3] = -1
    assert not mine_object_in_gripper(s, a).any()


def test_still_closing_is_not_a_grasp() -> None:
    # Commanded closed, jaws still moving fast the whole time: s_{t+d} - s_t < delta.
    s = np.linspace(1.0, 0.0, 40)
    a = np.zeros((40, 4))
    a[:, 3] = 1
    a = a[:]
    assert not mine_object_in_gripper(s[:30], a[:30]).any()


def test_threshold_is_a_parameter() -> None:
    s, a = sequence(10, 13, 0.36, 30)
    assert mine_object_in_gripper(s, a).any()
    assert not mine_object_in_gripper(s, a, MiningParams(closed_on_nothing=0.37)).any()


def test_short_and_edge_sequences() -> None:
    assert mine_object_in_gripper(np.ones(2), np.zeros((2, 4))).tolist() == [0, 0]
    s, a = sequence(0, 1, 0.5, 12)  # closed from the start, near the end of the array
    out = mine_object_in_gripper(s, a)
    assert out.dtype == np.uint8 and out.shape == s.shape


# --- real rollouts (MuJoCo, one env at a time) ---------------------------------------


def _expert(task: str, seed: int):
    from metaworld.policies import ENV_POLICY_MAP

    from awda.data import rollout
    from awda.families.metaworld.scene import Scene

    policy = ENV_POLICY_MAP[task]()
    with Scene(task, image_size=32, depth_size=0) as scene:
        rec = rollout.run(
            scene,
            seed,
            lambda obs, _s: policy.get_action(obs),
            max_steps=150,
            stop=lambda r: any(r.success),
        )
    return rec.arrays()


@pytest.mark.parametrize("seed", [0, 1])
def test_pick_place_expert_grasps(seed: int) -> None:
    arr = _expert("pick-place-v3", seed)
    attr = mine_object_in_gripper(arr["gripper"], arr["action"])
    assert arr["success"][-1]
    on = np.flatnonzero(attr)
    assert on.size > 5
    # The label starts while the hand is low (at the puck), not in the air above it.
    assert arr["tcp"][on[0], 2] < 0.06


def test_thin_stick_grasp_is_labelled() -> None:
    """The thinnest object held apart from the peg: must clear the closed-on-nothing bar."""
    arr = _expert("stick-push-v3", 0)
    attr = mine_object_in_gripper(arr["gripper"], arr["action"])
    assert attr.sum() > 10
    assert arr["gripper"][attr.astype(bool)].min() > MiningParams().closed_on_nothing


def test_button_press_expert_never_grasps() -> None:
    arr = _expert("button-press-v3", 0)
    assert arr["success"][-1]
    assert not mine_object_in_gripper(arr["gripper"], arr["action"]).any()


def test_closing_on_nothing_in_sim() -> None:
    from awda.data import rollout
    from awda.families.metaworld.scene import Scene

    def close_in_air(obs: np.ndarray, scene) -> np.ndarray:
        return np.array([0.0, 0.0, 0.5, 1.0])  # move up, away from everything; close

    with Scene("reach-v3", image_size=32, depth_size=0) as scene:
        rec = rollout.run(scene, 0, close_in_air, max_steps=40)
    arr = rec.arrays()
    assert arr["gripper"][-1] < 0.31  # the jaws met
    assert not mine_object_in_gripper(arr["gripper"], arr["action"]).any()


def test_hand_closed_is_the_close_command() -> None:
    s, a = sequence(10, 13, 0.30, 40)  # closes on nothing: no grasp, but a closed hand
    attr = mine_executor_attributes(s, a)
    assert attr.shape == (s.size, len(EXECUTOR_ATTRIBUTES)) and attr.dtype == np.uint8
    assert not attr[:, 0].any()
    assert not attr[:10, 1].any() and attr[10:, 1].all()
    # the command threshold is the grasp's
    a[:, 3] = 0.05
    assert not mine_hand_closed(a).any()
    assert mine_hand_closed(a, MiningParams(close_cmd=0.05)).all()


@pytest.mark.parametrize(("task", "closed"), [("handle-pull-v3", True), ("door-lock-v3", False)])
def test_experts_push_with_the_hand_they_need(task: str, closed: bool) -> None:
    """handle-pull's expert lifts the handle with a closed hand, door-lock's turns the
    lock with an open one: the attribute says which (docs/BENCHMARKS.md)."""
    arr = _expert(task, 0)
    hand = mine_hand_closed(arr["action"])
    assert hand[20:].mean() > 0.9 if closed else hand.mean() < 0.1


def _carried_path(n: int, start: int, rise: float, shift: float) -> tuple[np.ndarray, np.ndarray]:
    """Object and tool paths [n, 3]: the object moves with the tool from `start` on, to
    `rise` up and `shift` across by the end."""
    f = np.clip((np.arange(n) - start) / max(n - start - 1, 1), 0.0, 1.0)[:, None]
    obj = np.array([0.0, 0.6, 0.02]) + f * np.array([shift, 0.0, rise])
    return obj, obj + np.array([0.0, 0.0, 0.01])


def test_an_object_carried_at_the_empty_opening_is_labelled_from_its_path() -> None:
    s, a = sequence(10, 13, 0.295, 40)  # the peg: held at the closed-on-nothing opening
    assert not mine_object_in_gripper(s, a).any()
    obj, tcp = _carried_path(s.size, 25, rise=0.10, shift=0.20)
    attr = mine_object_in_gripper(s, a, obj=obj, tcp=tcp)
    on = np.flatnonzero(attr)
    assert on.size > 20 and 10 <= on[0] <= 10 + 13 + 4 + 6
    # lifted straight up (a handle, a lever) or pushed along the table: not held
    for rise, shift in ((0.10, 0.0), (0.0, 0.20)):
        obj, tcp = _carried_path(s.size, 25, rise=rise, shift=shift)
        assert not mine_object_in_gripper(s, a, obj=obj, tcp=tcp).any(), (rise, shift)
    # an object that moves on its own, away from the tool, is not held either
    obj, _ = _carried_path(s.size, 25, rise=0.10, shift=0.20)
    assert not mine_object_in_gripper(s, a, obj=obj, tcp=obj + 0.1).any()


def test_the_path_is_not_asked_where_the_opening_shows_a_hold() -> None:
    s, a = sequence(10, 15, 0.40, 30, n_release=10)
    obj, tcp = _carried_path(s.size, 5, rise=0.10, shift=0.20)  # "carried" from step 5
    np.testing.assert_array_equal(
        mine_object_in_gripper(s, a, obj=obj, tcp=tcp), mine_object_in_gripper(s, a)
    )


def test_peg_insert_side_expert_grasp_is_labelled() -> None:
    """The peg reads as nothing in the opening; its path shows it carried."""
    from awda.data import rollout
    from awda.families.metaworld.scene import Scene

    policy = "peg-insert-side-v3"
    with Scene(policy, image_size=32, depth_size=0) as scene:
        from awda.families.metaworld.expert import make_expert

        rec = rollout.run_expert(scene, 500000000, make_expert(policy, "sawyer"), 5)
    arr = rec.arrays()
    assert arr["success"][-1]
    assert not mine_object_in_gripper(arr["gripper"], arr["action"]).any()
    attr = mine_object_in_gripper(arr["gripper"], arr["action"], obj=arr["object"], tcp=arr["tcp"])
    on = np.flatnonzero(attr)
    assert on.size > 10
    # on from where the jaws closed on the peg, on the table, not in the air
    assert arr["tcp"][on[0], 2] < 0.06
