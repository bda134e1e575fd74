"""Where Meta-World's tool centre point can go: the authors' TS box cut to the v3 hand."""

from __future__ import annotations

import numpy as np

# The authors' box for trajectory-synthesis targets (tcp, world frame).
WORKSPACE_LOW = (-0.344, 0.350, 0.044)
WORKSPACE_HIGH = (0.256, 0.900, 0.344)
TCP_BELOW_HAND = 0.045  # the fingertip centre hangs this far below the hand body


def reachable_box(mocap_low: np.ndarray, mocap_high: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The authors' box cut to where the tcp can go: v3 clips the hand (mocap) target to
    [mocap_low, mocap_high], and its y >= 0.40 excludes the box's nearest 5 cm."""
    below = np.array([0.0, 0.0, TCP_BELOW_HAND])
    low = np.maximum(WORKSPACE_LOW, np.asarray(mocap_low) - below)
    high = np.minimum(WORKSPACE_HIGH, np.asarray(mocap_high) - below)
    return low, high
