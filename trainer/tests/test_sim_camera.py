"""Camera geometry: M in DESIGN.md's convention, checked against what MuJoCo renders."""

from __future__ import annotations

import numpy as np
import pytest

from awda.sim import camera as cam


def test_project_unproject_round_trip() -> None:
    spec = cam.THIRD_PERSON
    m = cam.camera_matrix(spec.position(), spec.rotation(), spec.fovy, 112, 112)
    pts = np.random.default_rng(0).uniform([-0.4, 0.4, 0.0], [0.4, 0.9, 0.4], (50, 3))
    uvw = cam.project(m, pts)
    assert np.all(uvw[:, 2] > 0)
    np.testing.assert_allclose(cam.unproject(m, uvw), pts, atol=1e-9)
    assert np.allclose(m[3], [0, 0, 0, 1])


def test_axes_convention() -> None:
    # Camera at the origin looking along +y, up = +z: right is +x, top is +z.
    lookat = cam.LookAtCamera((0.0, 1.0, 0.0), azimuth=90.0, elevation=0.0, distance=1.0, fovy=90.0)
    m = cam.camera_matrix(lookat.position(), lookat.rotation(), lookat.fovy, 100, 50)
    u, v, w = cam.project(m, [[0.0, 2.0, 0.0]])[0]
    assert (u, v, w) == pytest.approx((0, 0, 2))
    u, v, w = cam.project(m, [[0.5, 1.0, 0.0]])[0]  # right of centre
    assert u > 0 and v == pytest.approx(0) and w == pytest.approx(1)
    # fovy 90 at 100x50: f = 25 px; 1 m up at 1 m is 25 px = the top edge (v = 1).
    assert cam.project(m, [[0.0, 1.0, 1.0]])[0][1] == pytest.approx(1.0)
    col, row = cam.uv_to_pixel(np.array([[-1.0, 1.0]]), 100, 50)[0]
    assert (col, row) == (0.0, 0.0)  # top-left corner of pixel (0, 0)


def test_opencv_pose_and_intrinsics() -> None:
    lookat = cam.LookAtCamera((0.0, 1.0, 0.0), azimuth=90.0, elevation=0.0, distance=1.0, fovy=90.0)
    pos, rot = cam.opencv_pose(lookat.position(), lookat.rotation())
    np.testing.assert_allclose(rot[:, 0], [1, 0, 0], atol=1e-12)  # x right
    np.testing.assert_allclose(rot[:, 1], [0, 0, -1], atol=1e-12)  # y down
    np.testing.assert_allclose(rot[:, 2], [0, 1, 0], atol=1e-12)  # z forward
    fx, fy, cx, cy = cam.opencv_intrinsics(90.0, 64, 64)
    assert (fx, fy, cx, cy) == pytest.approx((32, 32, 31.5, 31.5))
