"""Fast MuJoCo renderers: no multisampling, shadows or reflections (10x faster on llvmpipe)."""

from __future__ import annotations

import mujoco
import numpy as np


def fast_renderer(
    model: mujoco.MjModel, width: int, height: int, depth: bool = False
) -> mujoco.Renderer:
    """A Renderer that draws at `width` x `height`; set up before creation as MuJoCo needs."""
    model.vis.quality.offsamples = 0
    # Coarser spheres/capsules/planes: ~10% faster, mean pixel change 0.02 of 255.
    model.vis.quality.numslices = 12
    model.vis.quality.numstacks = 8
    model.vis.quality.numquads = 1
    # The offscreen buffer must hold the image; grow it rather than fail at 224 px.
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
    model.vis.global_.offheight = max(model.vis.global_.offheight, height)
    r = mujoco.Renderer(model, height=height, width=width)
    if depth:
        r.enable_depth_rendering()
    return r


def render(renderer: mujoco.Renderer, data: mujoco.MjData, camera: int) -> np.ndarray:
    """Render the current state from camera id `camera` (RGB uint8 or metric depth float32)."""
    renderer.update_scene(data, camera=camera)
    renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
    renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
    return renderer.render().copy()
