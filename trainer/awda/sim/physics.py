"""Save and restore the MuJoCo state a frame depends on, so rollouts record physics only
and render the few states they store afterwards."""

from __future__ import annotations

import mujoco

from awda.sim.types import PhysicsState


def snapshot(data: mujoco.MjData) -> PhysicsState:
    """Positions, velocities and mocap targets (copies)."""
    return (data.qpos.copy(), data.qvel.copy(), data.mocap_pos.copy(), data.mocap_quat.copy())


def restore(model: mujoco.MjModel, data: mujoco.MjData, state: PhysicsState) -> None:
    """Put `state` back and recompute the derived quantities (positions of bodies, cameras)."""
    qpos, qvel, mpos, mquat = state
    data.qpos[:], data.qvel[:], data.mocap_pos[:], data.mocap_quat[:] = qpos, qvel, mpos, mquat
    mujoco.mj_forward(model, data)
