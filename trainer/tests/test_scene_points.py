"""Privileged scene labels: where each variation's object and goal start, and the
displacement a training pair carries."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from awda.data import scene_points
from awda.train.loss import delta_loss
from awda.train.samples import project_np, scene_delta
from awda.train.synthetic import make_trajectory, scene_start, write_dataset


def test_metaworld_points_are_measured_once_and_reproduce_the_variation(tmp_path: Path) -> None:
    pytest.importorskip("metaworld")
    got = scene_points.ensure(tmp_path, {"button-press-v3": {3, 7}})
    a, b = got["button-press-v3/3"], got["button-press-v3/7"]
    assert a.shape == (2, 3) and not np.allclose(a[0], b[0])  # variations differ
    again = scene_points.measure("button-press-v3", [3])["button-press-v3/3"]
    np.testing.assert_allclose(again, a, atol=1e-6)  # a reset reproduces the variation
    assert scene_points.read(tmp_path).keys() == got.keys()
    # a task that is not Meta-World's is never measured: it keeps only what the file has
    assert "no-such-task/1" not in scene_points.ensure(tmp_path, {"no-such-task": {1}})


def test_a_corrupt_points_file_is_named(tmp_path: Path) -> None:
    (tmp_path / scene_points.FILE).write_text("{not json")
    with pytest.raises(ValueError, match="scene_points.json"):
        scene_points.read(tmp_path)


def test_synthetic_store_labels_its_objects(tmp_path: Path) -> None:
    root = write_dataset(tmp_path, tasks=2, train=2, val=1, synth=1)
    points = scene_points.read(root)
    traj = make_trajectory(0, 1, "train")
    # the expert reaches the object at step 20: the label is where the object started
    np.testing.assert_allclose(points["synthetic-0-v0/1"][0], traj.tcp[20], atol=1e-5)
    np.testing.assert_allclose(points["synthetic-0-v0/1"], scene_start(0, 1), atol=1e-6)


def test_scene_delta_is_the_projected_displacement() -> None:
    demo, target = make_trajectory(0, 1, "train"), make_trajectory(0, 2, "train")
    points = {scene_points.key(t.task, t.seed): scene_start(0, t.seed) for t in (demo, target)}
    cam = target.camera.astype(np.float64)
    out = scene_delta(demo, target, cam, points)
    want = project_np(scene_start(0, 2).astype(float), cam) - project_np(
        scene_start(0, 1).astype(float), cam
    )
    np.testing.assert_allclose(out["delta"].numpy(), want, atol=1e-6)
    assert out["delta_known"] == 1 and out["delta"].abs().sum() > 0.01
    assert scene_delta(demo, demo, cam, {})["delta"].abs().sum() == 0  # a TS self-pair
    assert scene_delta(demo, target, cam, {})["delta_known"] == 0  # no label


def test_delta_loss_counts_only_labelled_samples() -> None:
    label = torch.zeros(2, 2, 3)
    pred = torch.zeros(2, 2, 3)
    pred[1] += 1.0  # wrong, but unlabelled
    assert delta_loss(pred, label, torch.tensor([1.0, 0.0])) == 0
    assert delta_loss(pred, label, torch.tensor([1.0, 1.0])) == pytest.approx(3.0)
    assert delta_loss(pred, label, torch.tensor([0.0, 0.0])) == 0


def test_points_are_read_after_the_kinematics_not_from_a_stale_reset() -> None:
    """window-open's reset observation reports its handle where the last forward pass left
    it; the measured point is the settled one (the next step's observation)."""
    pytest.importorskip("metaworld")
    from awda.families.metaworld.scene import make_env, reset_variation
    from awda.families.metaworld.scene_points import OBJECT

    env = make_env("window-open-v3", 0)
    got = scene_points.measure("window-open-v3", [5])["window-open-v3/5"]
    stale = reset_variation(env, 5)[OBJECT]
    after, *_ = env.step(np.zeros(4, np.float32))
    np.testing.assert_allclose(got[0], after[OBJECT], atol=2e-3)
    assert np.abs(stale - got[0]).max() > 0.02  # the bug this guards against
    env.close()
