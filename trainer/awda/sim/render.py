"""Fast MuJoCo renderers: no multisampling, shadows or reflections (10x faster on llvmpipe)."""

from __future__ import annotations

import mujoco
import numpy as np

from awda.sim.camera import LookAtCamera, camera_matrix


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


def render(
    renderer: mujoco.Renderer,
    data: mujoco.MjData,
    camera: int,
    option: mujoco.MjvOption | None = None,
) -> np.ndarray:
    """Render the current state from camera id `camera` (RGB uint8 or metric depth float32);
    `option` picks the geom groups shown (None: MuJoCo's default)."""
    if option is None:
        renderer.update_scene(data, camera=camera)
    else:
        renderer.update_scene(data, camera=camera, scene_option=option)
    renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
    renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
    return renderer.render().copy()


def pose_camera(model: mujoco.MjModel, name: str, spec: LookAtCamera) -> int:
    """Re-pose the existing world-fixed camera `name` to `spec`; returns its id."""
    cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, spec.rotation().reshape(-1))
    model.cam_pos[cid] = spec.position()
    model.cam_quat[cid] = quat
    model.cam_fovy[cid] = spec.fovy
    return cid


def matrix_of(model: mujoco.MjModel, data: mujoco.MjData, camera: int, size: int) -> np.ndarray:
    """M (world frame) of camera id `camera` for a square `size` image, at the current state."""
    return camera_matrix(
        data.cam_xpos[camera], data.cam_xmat[camera], float(model.cam_fovy[camera]), size, size
    )
