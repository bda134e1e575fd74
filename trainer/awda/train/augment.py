"""Image augmentation with the geometry folded into the camera matrix M.

Crop (resized back), translate and flips are all affine maps of the normalised image
coordinates (u, v), so one 3x3 matrix A describes them: [u', v', 1] = A [u, v, 1]. The
image is warped by A with one grid_sample, and M' = T(A) M, where T(A) acts on
[u w, v w, w, 1] rows, so a robot-frame point projects through M' onto the same content.
Colour jitter (hue, saturation, value) is one 3x3 colour matrix per clip.
"""

from __future__ import annotations

import math

import numpy as np
import torch
import torch.nn.functional as F

from awda.train.config import AugmentConfig


def crop_translate_flip(
    rng: np.random.Generator, cfg: AugmentConfig, flip_h: bool, flip_v: bool
) -> np.ndarray:
    """A random 3x3 affine A of (u, v): crop (or pad, with `zoom_out`) then translate then
    the given flips."""
    cy, cx = cfg.crop
    ty, tx = cfg.translate
    # crop: keep u in [-1 + 2 l, 1 - 2 r], v in [-1 + 2 b, 1 - 2 t], stretched back to
    # [-1, 1]; with zoom_out a side may be negative: padded, the image shrinks
    lo = -1.0 if cfg.zoom_out else 0.0
    left, right, top, bottom = (
        rng.uniform(lo * cx, cx),
        rng.uniform(lo * cx, cx),
        rng.uniform(lo * cy, cy),
        rng.uniform(lo * cy, cy),
    )
    su, sv = 1.0 / (1 - left - right), 1.0 / (1 - top - bottom)
    cu, cv = left - right, bottom - top  # crop centre in (u, v)
    crop = np.array([[su, 0, -su * cu], [0, sv, -sv * cv], [0, 0, 1]])
    shift = np.array(
        [[1, 0, rng.uniform(-2 * tx, 2 * tx)], [0, 1, rng.uniform(-2 * ty, 2 * ty)], [0, 0, 1]]
    )
    flip = np.diag([-1.0 if flip_h else 1.0, -1.0 if flip_v else 1.0, 1.0])
    return flip @ shift @ crop


def fold_into_camera(affine: np.ndarray, camera: np.ndarray) -> np.ndarray:
    """M' such that M' p gives (A (u, v), w) for every p that M maps to (u, v, w)."""
    t = np.eye(4)
    t[:2, :3] = affine[:2, :3]  # u' w = a00 (u w) + a01 (v w) + a02 w
    return t @ camera


def warp(images: torch.Tensor, affine: np.ndarray, size: int) -> torch.Tensor:
    """Apply A to float images [N, 3, H, W] -> [N, 3, size, size] (zeros outside).

    grid_sample wants, for every output pixel, where to read in the input, in (x, y) with
    y pointing down (y = -v): theta = S A^-1 S with S = diag(1, -1).
    """
    s = np.diag([1.0, -1.0, 1.0])
    theta = (s @ np.linalg.inv(affine) @ s)[:2]
    theta_t = torch.tensor(theta, dtype=images.dtype).unsqueeze(0).expand(images.shape[0], 2, 3)
    grid = F.affine_grid(theta_t, [images.shape[0], 3, size, size], align_corners=False)
    return F.grid_sample(images, grid, mode="bilinear", padding_mode="zeros", align_corners=False)


def colour_matrix(rng: np.random.Generator, cfg: AugmentConfig) -> np.ndarray:
    """3x3 RGB matrix: hue rotation (about the grey axis, in YIQ), saturation, value."""
    angle = 2 * math.pi * rng.uniform(-cfg.hue, cfg.hue)
    sat = rng.uniform(1 - cfg.saturation, 1 + cfg.saturation)
    val = rng.uniform(1 - cfg.value, 1 + cfg.value)
    to_yiq = np.array([[0.299, 0.587, 0.114], [0.596, -0.274, -0.322], [0.211, -0.523, 0.312]])
    c, s = math.cos(angle), math.sin(angle)
    # Rotating the chroma plane (I, Q) shifts the hue; scaling it changes the saturation.
    rot = np.array([[1, 0, 0], [0, sat * c, -sat * s], [0, sat * s, sat * c]])
    return val * np.linalg.inv(to_yiq) @ rot @ to_yiq


def apply_colour(images: torch.Tensor, matrix: np.ndarray) -> torch.Tensor:
    """Float images [N, 3, H, W] in [0, 1] through a colour matrix, clipped to [0, 1]."""
    m = torch.tensor(matrix, dtype=images.dtype)
    return torch.einsum("ij,njhw->nihw", m, images).clamp_(0, 1)


def to_float(frames: np.ndarray) -> torch.Tensor:
    """uint8 [N, H, W, 3] -> float [N, 3, H, W] in [0, 1]."""
    # contiguous and writable (a copy only if not): from_numpy warns on read-only memory
    frames = np.require(frames, requirements=["C", "W"])
    return torch.from_numpy(frames).permute(0, 3, 1, 2).float() / 255.0


def to_uint8(images: torch.Tensor) -> np.ndarray:
    """float [N, 3, H, W] in [0, 1] -> uint8 [N, H, W, 3]."""
    return (images.permute(0, 2, 3, 1) * 255.0).round_().clamp_(0, 255).to(torch.uint8).numpy()


def resize(images: torch.Tensor, size: int) -> torch.Tensor:
    """Antialiased resize; a uniform resize leaves (u, v), hence M, unchanged."""
    if images.shape[-1] == size and images.shape[-2] == size:
        return images
    return F.interpolate(
        images, size=(size, size), mode="bilinear", antialias=True, align_corners=False
    )


def augment_clip(
    frames: np.ndarray,
    rng: np.random.Generator,
    cfg: AugmentConfig,
    size: int,
    flip_h: bool,
    flip_v: bool,
    affine: np.ndarray | None = None,
    colour: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Augment a clip of uint8 frames [N, H, W, 3] with one draw; returns (frames, A).

    `affine`, `colour`: use this geometry or colour matrix instead of drawing one (clips
    that must stay aligned or alike).
    """
    if affine is None:
        affine = crop_translate_flip(rng, cfg, flip_h, flip_v)
    if colour is None:
        colour = colour_matrix(rng, cfg)
    x = warp(resize(to_float(frames), size), affine, size)
    return to_uint8(apply_colour(x, colour)), affine
