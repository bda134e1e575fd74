"""Augmentation folded into M: a labelled 3-D point lands on the same image content."""

from __future__ import annotations

import numpy as np
import pytest

from awda.train.augment import augment_clip, crop_translate_flip, fold_into_camera
from awda.train.config import AugmentConfig
from awda.train.synthetic import CAMERA


def _pixel(camera: np.ndarray, point: np.ndarray, size: int) -> tuple[int, int]:
    p = camera @ np.append(point, 1.0)
    u, v = p[0] / p[2], p[1] / p[2]
    # invert u = (2c + 1)/W - 1, v = 1 - (2r + 1)/H
    return int(round(((u + 1) * size - 1) / 2)), int(round(((1 - v) * size - 1) / 2))


def _image_with_marker(point: np.ndarray, size: int) -> np.ndarray:
    img = np.zeros((size, size, 3), np.uint8)
    c, r = _pixel(CAMERA, point, size)
    img[r - 2 : r + 3, c - 2 : c + 3] = (255, 0, 0)  # a 5x5 red marker on the point
    return img


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("flips", [(False, False), (True, False), (False, True), (True, True)])
@pytest.mark.parametrize("zoom_out", [False, True])
def test_point_projects_onto_its_marker_after_augmentation(
    seed: int, flips: tuple, zoom_out: bool
) -> None:
    size = 96
    point = np.array([0.08, 0.7, 0.05])
    img = _image_with_marker(point, size)
    cfg = AugmentConfig(hue=0.0, saturation=0.0, value=0.0, zoom_out=zoom_out)  # geometry
    out, affine = augment_clip(img[None], np.random.default_rng(seed), cfg, size, *flips)
    c, r = _pixel(fold_into_camera(affine, CAMERA), point, size)
    assert 0 <= c < size and 0 <= r < size
    red = out[0, :, :, 0].astype(float) * (out[0, :, :, 1] < 80)
    rows, cols = np.nonzero(red > 60)
    # the marker's centre of mass is where M' puts the point (sub-pixel resampling blur)
    assert abs(np.average(cols, weights=red[rows, cols]) - c) <= 1.0
    assert abs(np.average(rows, weights=red[rows, cols]) - r) <= 1.0


def test_augmentation_changes_the_camera_and_keeps_depth() -> None:
    a = crop_translate_flip(np.random.default_rng(0), AugmentConfig(), True, False)
    m = fold_into_camera(a, CAMERA)
    assert not np.allclose(m, CAMERA)
    np.testing.assert_allclose(m[2:], CAMERA[2:])  # w (depth) and the last row are untouched


def test_colour_jitter_keeps_range_and_changes_colours() -> None:
    img = np.random.default_rng(1).integers(0, 256, (2, 32, 32, 3), dtype=np.uint8)
    cfg = AugmentConfig(crop=(0.0, 0.0), translate=(0.0, 0.0))
    out, affine = augment_clip(img, np.random.default_rng(2), cfg, 32, False, False)
    np.testing.assert_allclose(affine, np.eye(3), atol=1e-12)
    assert out.dtype == np.uint8 and out.shape == img.shape
    assert np.abs(out.astype(int) - img).mean() > 3


def test_zoom_out_shrinks_as_often_as_it_magnifies() -> None:
    rng = np.random.default_rng(0)
    scales = {
        z: np.array(
            [
                crop_translate_flip(rng, AugmentConfig(zoom_out=z), False, False)[0, 0]
                for _ in range(2000)
            ]
        )
        for z in (False, True)
    }
    assert scales[False].min() >= 1.0  # the crop only magnifies
    assert (scales[True] < 1.0).mean() > 0.4 and (scales[True] > 1.0).mean() > 0.4
    assert abs(np.median(scales[True]) - 1.0) < 0.01
