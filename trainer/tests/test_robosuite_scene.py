"""robosuite pick-place scenes: tasks, seeded placement, M against rendered pixels, depth."""

from __future__ import annotations

import numpy as np
import pytest
from optional import needs_robosuite

from awda.families.pick_place import tasks as rt
from awda.sim import camera as cam

needs_robosuite()


def test_sixteen_tasks_and_the_heldout_pair() -> None:
    assert len(rt.PP_TASKS) == 16 and len(set(rt.PP_TASKS)) == 16
    assert rt.task_name(13) == "pp-can-bin1"  # object = index // 4, bin = index % 4
    assert (rt.task_name(14), rt.task_name(15)) == rt.PP_HELDOUT_TASKS
    assert rt.parse_task("pp-can-bin2") == ("can", 2)
    assert set(rt.PP_TRAIN_TASKS) | set(rt.PP_HELDOUT_TASKS) == set(rt.PP_TASKS)
    with pytest.raises(ValueError):
        rt.parse_task("pp-can-bin4")


@pytest.fixture(scope="module")
def scene():
    from awda.families.pick_place.scene import PickPlaceScene

    s = PickPlaceScene("panda", image_size=112, depth_size=64, task="pp-can-bin2")
    yield s
    s.close()


def test_placement_is_seeded(scene) -> None:
    scene.reset(5)
    a = {o: scene.object_position(o) for o in rt.OBJECTS}
    scene.reset(6)
    b = {o: scene.object_position(o) for o in rt.OBJECTS}
    scene.reset(5)
    for o in rt.OBJECTS:
        np.testing.assert_allclose(scene.object_position(o), a[o], atol=1e-9)
        assert np.linalg.norm(a[o][:2] - b[o][:2]) > 1e-3  # every object moved
        assert -0.40 < scene.object_position(o)[1] < 0.10  # all four in bin 1 (base frame)


def test_camera_matrix_hits_the_objects(scene) -> None:
    """Each object's top, projected with M (base frame), lands on that object's pixels."""
    import mujoco

    seg = mujoco.Renderer(scene.model, 112, 112)
    seg.enable_segmentation_rendering()
    try:
        for seed in (1, 2):
            scene.reset(seed)
            seg.update_scene(scene.data, camera=scene.cam_id)
            ids = seg.render()[..., 0]  # geom id per pixel (objtype in channel 1)
            for o in rt.OBJECTS:
                top, _ = scene.object_extent(o)
                p = scene.object_position(o) + [0.0, 0.0, top - 0.01]
                col, row = cam.uv_to_pixel(cam.project(scene.camera_matrix, p)[:2], 112, 112)
                body = scene.model.geom_bodyid[ids[int(row), int(col)]]
                assert body == scene.obj_ids[o], (seed, o)
    finally:
        seg.close()


def test_bins_and_carried_objects_in_view(scene) -> None:
    corners = []
    bin1 = scene.to_base(np.array([0.1, -0.25, 0.8]))  # bin 1's centre on the table
    centres = [(scene.bin_centre(i), (0.1, 0.12)) for i in range(4)] + [(bin1, (0.15, 0.17))]
    for c, (hx, hy) in centres:
        for dx in (-hx, hx):
            for dy in (-hy, hy):
                for dz in (0.0, 0.35):
                    corners.append(c + [dx, dy, dz])
    scene.reset(1)
    for o in rt.OBJECTS:
        corners.append(scene.object_position(o))
    uvw = cam.project(scene.camera_matrix, np.array(corners))
    assert np.abs(uvw[:, :2]).max() < 0.935 and (uvw[:, 2] > 0).all()


def test_objects_are_several_pixels_wide_at_the_model_size(scene) -> None:
    """The view is made for the objects: each one's smaller bounding-box side at 96 px,
    median over variations, is >= 5 px (the far-side view before: 3-4 px)."""
    import mujoco

    seg = mujoco.Renderer(scene.model, 96, 96)
    seg.enable_segmentation_rendering()
    widths: dict[str, list[int]] = {o: [] for o in rt.OBJECTS}
    try:
        for seed in range(6):
            scene.reset(seed)
            seg.update_scene(scene.data, camera=scene.cam_id)
            ids = seg.render()[..., 0]
            body = np.where(ids >= 0, scene.model.geom_bodyid[np.clip(ids, 0, None)], -1)
            for o in rt.OBJECTS:
                rows, cols = np.nonzero(body == scene.obj_ids[o])
                side = min(np.ptp(rows), np.ptp(cols)) + 1 if len(rows) else 0
                widths[o].append(int(side))
    finally:
        seg.close()
    assert all(np.median(w) >= 5 for w in widths.values()), widths


def test_eye_in_hand_depth_back_projects_onto_the_table(scene) -> None:
    from awda.sim.camera import backproject_depth

    scene.reset(3)
    view = scene.depth()
    assert view.depth.shape == (64, 64) and view.depth.dtype == np.float32
    # OpenCV axes looking down: camera z is the base frame's -z
    assert view.rotation[:, 2] @ [0.0, 0.0, -1.0] > 0.95
    np.testing.assert_allclose(view.rotation.T @ view.rotation, np.eye(3), atol=1e-9)
    fx, fy, cx, cy = view.intrinsics
    assert fx == fy and cx == cy == 31.5
    rows, cols = np.mgrid[28:36, 28:36]
    pts = backproject_depth(view, rows.ravel(), cols.ravel())
    # straight below the hand at reset: bin 1's floor or an object on it, not beyond
    floor = scene.bin_centre(0)[2]
    assert (pts[:, 2] > floor - 0.03).all() and (pts[:, 2] < floor + 0.2).all()
    assert np.abs(pts[:, :2] - view.position[:2]).max() < 0.1


def test_success_needs_the_target_bin(scene) -> None:
    scene.reset(1)
    assert not scene.success()  # the can starts in bin 1


def test_scene_points_are_the_task_object_and_its_section(scene) -> None:
    """The privileged labels of a variation (training only): the task's object where the
    variation places it, and its target section; measured on a scene of its own."""
    from awda.families.pick_place.scene_points import measure, scene_objects

    points = measure("pp-bread-bin3", [4, 7])
    scene.reset(4)
    np.testing.assert_allclose(points[4][0], scene.object_position("bread"), atol=1e-6)
    np.testing.assert_allclose(points[4][1], scene.bin_centre(3), atol=1e-6)
    assert np.linalg.norm(points[7][0] - points[4][0]) > 1e-3  # another placement
    np.testing.assert_allclose(scene_objects(scene)[1], scene.bin_centre(2), atol=1e-6)
    with pytest.raises(ValueError):
        measure("pick-place-wall-v3", [0])


def test_object_points_are_every_object_in_a_fixed_order(scene, tmp_path) -> None:
    """The object heatmaps' labels: all four objects' centres in OBJECTS' order, the
    task's own object where its scene points put it; ensured into their own file."""
    from awda.data import scene_points
    from awda.families.pick_place.scene_points import measure, measure_objects
    from awda.families.pick_place.tasks import OBJECTS

    every = measure_objects("pp-bread-bin3", [4])[4]
    assert every.shape == (len(OBJECTS), 3)
    np.testing.assert_allclose(every[OBJECTS.index("bread")], measure("pp-bread-bin3", [4])[4][0])
    assert np.linalg.norm(every[0, :2] - every[3, :2]) > 0.03  # distinct objects
    got = scene_points.ensure(tmp_path, {"pp-bread-bin3": {4}}, kind="objects")
    np.testing.assert_allclose(got["pp-bread-bin3/4"], every, atol=1e-6)
    assert (tmp_path / "object_points.json").exists()
    assert not (tmp_path / scene_points.FILE).exists()  # the scene labels are apart
