"""Failure reasons in the paper's breakdown, measured against the expert of the same
variation: target not reached (4 cm), grasp failed (not lifted 5 cm), object dropped,
ran out of steps. Runtime faults keep their own reason (`runtime_*`)."""

from __future__ import annotations

import numpy as np

from awda.eval.expert import Reference

REACH_TOLERANCE = 0.04  # m: the tcp came this close to the expert's interaction point
LIFT_HEIGHT = 0.05  # m: the object rose this much above its start = lifted
REASONS = ("target_not_reached", "grasp_failed", "object_dropped", "ran_out_of_steps")


def failure_reason(
    success: bool, tcp: np.ndarray, obj: np.ndarray, ref: Reference, fault: str | None = None
) -> str | None:
    """None for a success; else the first reason that applies, in the breakdown's order."""
    if success:
        return None
    if fault:
        return fault
    tcp, obj = np.asarray(tcp, float), np.asarray(obj, float)
    target = ref.interaction_point()
    if np.min(np.linalg.norm(tcp - target, axis=1)) > REACH_TOLERANCE:
        return "target_not_reached"
    if ref.grasps:
        rise = obj[:, 2] - ref.object_start[2]
        if rise.max() < LIFT_HEIGHT:
            return "grasp_failed"
        if rise[-1] < LIFT_HEIGHT and _released_early(tcp, obj):
            return "object_dropped"
    return "ran_out_of_steps"


def _released_early(tcp: np.ndarray, obj: np.ndarray) -> bool:
    """After its highest point the object ended > 4 cm from the fingertips."""
    return bool(np.linalg.norm(tcp[-1] - obj[-1]) > REACH_TOLERANCE)
