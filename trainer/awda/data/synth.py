"""Trajectory synthesis (TS): drive the open hand through 1-3 random points in a training scene.

A data-generation controller (not the runtime's primitive): a straight line at gain 10,
the vector scaled so that its largest component is <= 1, tolerance 1 cm, <= 500 steps.
Targets are for the tool centre point, drawn uniformly in a box the family gives (for
Meta-World the authors' box cut to what the v3 hand can reach, `reachable_box`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from awda.families.metaworld.workspace import (
    WORKSPACE_HIGH,
    WORKSPACE_LOW,
    reachable_box,  # noqa: F401 (importable here too)
)
from awda.families.scene import Scene


@dataclass(frozen=True)
class SynthParams:
    min_points: int = 1
    max_points: int = 3
    tolerance: float = 0.01
    gain: float = 10.0
    max_steps_per_point: int = 150  # a point blocked by an object is given up, not chased
    max_steps: int = 500


def sample_targets(
    rng: np.random.Generator,
    params: SynthParams,
    low: np.ndarray | tuple = WORKSPACE_LOW,
    high: np.ndarray | tuple = WORKSPACE_HIGH,
) -> np.ndarray:
    """1..3 tcp targets drawn uniformly in the box [low, high]."""
    n = int(rng.integers(params.min_points, params.max_points + 1))
    return rng.uniform(low, high, size=(n, 3))


def line_action(tcp: np.ndarray, target: np.ndarray, gain: float) -> np.ndarray:
    """Gripper-open move towards `target`; scaling (not clipping) keeps the path straight."""
    delta = gain * (np.asarray(target) - np.asarray(tcp))
    peak = np.abs(delta).max()
    if peak > 1.0:
        delta = delta / peak
    return np.append(delta, -1.0)


class WaypointController:
    """Visits `targets` in order; `done` once the last is reached or given up."""

    def __init__(self, targets: np.ndarray, params: SynthParams):
        self.targets = np.asarray(targets, float)
        self.params = params
        self.index = 0
        self.steps_on_target = 0
        self.reached: list[bool] = []

    @property
    def done(self) -> bool:
        return self.index >= len(self.targets)

    def advance(self, tcp: np.ndarray) -> bool:
        """Move past every target reached (or given up) at `tcp`; True once all are done."""
        while not self.done:
            close = np.linalg.norm(tcp - self.targets[self.index]) <= self.params.tolerance
            if not close and self.steps_on_target < self.params.max_steps_per_point:
                break
            self.reached.append(bool(close))
            self.index += 1
            self.steps_on_target = 0
        return self.done

    def __call__(self, obs: np.ndarray, scene: Scene) -> np.ndarray:
        tcp = scene.tcp()
        if self.advance(tcp):
            return np.array([0.0, 0.0, 0.0, -1.0])
        self.steps_on_target += 1
        return line_action(tcp, self.targets[self.index], self.params.gain)
