"""The Scene: seeded variations, the third-person M against rendered pixels, eye-in-hand depth."""

from __future__ import annotations

import numpy as np
import pytest

from awda.sim import camera as cam


@pytest.fixture(scope="module")
def scene():
    from awda.families.metaworld.scene import Scene

    s = Scene("pick-place-v3", image_size=112, depth_size=64, seed=0)
    yield s
    s.close()


def test_variation_seeds_are_deterministic(scene) -> None:
    a = scene.reset(5)
    b = scene.reset(6)
    c = scene.reset(5)
    np.testing.assert_array_equal(a, c)
    assert not np.allclose(a[4:7], b[4:7])  # the puck moved


def test_camera_matrix_hits_rendered_objects(scene) -> None:
    for seed in (1, 2, 3):
        scene.reset(seed)
        img = scene.rgb()
        assert img.shape == (112, 112, 3) and img.dtype == np.uint8
        puck = scene.data.body("obj").xpos.copy()
        col, row = cam.uv_to_pixel(cam.project(scene.camera_matrix, puck)[:2], 112, 112)
        r, g, b = img[int(row), int(col)].astype(int)
        assert r > 60 and r > 2 * g and r > 2 * b, (seed, (r, g, b))  # the red puck


def test_hand_and_objects_in_view(scene) -> None:
    """The framing box (objects, goals, TS targets, hand) projects inside the image."""
    corners = np.array(
        [[x, y, z] for x in (-0.36, 0.30) for y in (0.35, 0.92) for z in (0.0, 0.45)]
    )
    uv = cam.project(scene.camera_matrix, corners)[:, :2]
    assert np.abs(uv).max() < 1.0


def test_eye_in_hand_depth_locates_the_puck(scene) -> None:
    from awda.data.synth import line_action
    from awda.sim.camera import backproject_depth

    scene.reset(4)
    puck = scene.data.body("obj").xpos.copy()
    for _ in range(60):  # hover 12 cm above the puck, as the grasp primitive would
        scene.env.step(line_action(scene.tcp(), puck + [0, 0, 0.12], 10.0))
    before = scene.rgb()
    view = scene.depth()
    np.testing.assert_array_equal(scene.rgb(), before)  # two renderers, one env: no mix-up
    assert view.depth.shape == (64, 64) and view.depth.dtype == np.float32
    np.testing.assert_allclose(view.rotation.T @ view.rotation, np.eye(3), atol=1e-9)
    assert view.rotation[2, 2] < -0.9  # z (forward) looks down
    rows, cols = np.nonzero(view.depth < 1.0)
    pts = backproject_depth(view, rows, cols)
    table = np.median(pts[:, 2])
    obj = pts[(pts[:, 2] > table + 0.01) & (pts[:, 2] < scene.tcp()[2] - 0.01)]
    assert len(obj) > 10
    assert np.linalg.norm(obj[:, :2].mean(0) - puck[:2]) < 0.01
    assert abs(table) < 0.02  # the table top is at z ~ 0


def test_scene_camera_is_the_project_camera(scene) -> None:
    spec = cam.THIRD_PERSON
    want = cam.camera_matrix(spec.position(), spec.rotation(), spec.fovy, 112, 112)
    np.testing.assert_allclose(scene.camera_matrix, want, atol=1e-9)


def test_eye_in_hand_depth_does_not_see_sites() -> None:
    """push's goal is a 2 cm site sphere on the table: a marker, no matter, so the depth
    camera must not show it (the grasp localiser once took it for the puck)."""
    from awda.data.synth import line_action
    from awda.families.metaworld.scene import Scene
    from awda.sim.camera import backproject_depth

    with Scene("push-v3", image_size=64, depth_size=64, seed=0) as s:
        s.reset(0)
        goal = s.model.site("goal").pos.copy()  # a world site; data's copy is stale here
        assert np.linalg.norm(goal[:2] - s.data.body("obj").xpos[:2]) > 0.1
        for _ in range(60):  # hover 12 cm above the goal
            s.env.step(line_action(s.tcp(), goal + [0, 0, 0.12], 10.0))
        view = s.depth()
        rows, cols = np.nonzero(view.depth < 1.0)
        pts = backproject_depth(view, rows, cols)
        near = np.linalg.norm(pts[:, :2] - goal[:2], axis=1) < 0.03
        assert near.sum() > 10  # the table around the goal is in view
        assert pts[near, 2].max() < 0.01, "a site shows in the depth image"


def test_the_first_image_shows_this_variation_not_the_last() -> None:
    """window-open places its window in reset_model by a body position, which reaches the
    rendered pose only at a forward pass; o1 must show the new variation, as the training
    frames (rendered from restored states) do."""
    import mujoco

    from awda.families.metaworld.scene import Scene

    with Scene("window-open-v3", image_size=64, depth_size=0) as s:
        s.reset(500000000)
        s.reset(500000001)
        first = s.rgb()
        mujoco.mj_forward(s.model, s.data)
        np.testing.assert_array_equal(first, s.rgb())
