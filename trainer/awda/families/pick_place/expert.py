"""Scripted pick-place expert for robosuite scenes (Sawyer and Panda alike).

Phases: above the object, descend, close, lift, above the target bin, lower, release,
retreat. It reads privileged object positions from the scene (it is the data
generator, not the policy under test) and speaks the project's 4-DOF action:
delta tool-centre point in the base frame (5 cm per unit) + gripper (-1 open, +1 close).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from awda.families.pick_place.scene import PickPlaceScene
from awda.families.pick_place.tasks import parse_task


@dataclass(frozen=True)
class ExpertParams:
    metres_per_unit: float = 0.05  # robosuite OSC_POSITION output_max
    # goal offset = gain x error: 1 puts the OSC goal on the target; the Sawyer's OSC
    # lags and stops short (steady-state error), so it gets a larger gain
    gain: float = 1.0
    # integral term (per step): removes the Sawyer OSC's steady-state error (it sags
    # ~1-2 cm under gravity and drifts sideways while descending); clamped at `i_max`
    ki: float = 0.0
    i_max: float = 0.05
    tolerance: float = 0.01  # a waypoint counts as reached within this distance (m)
    # tighter above the object: a finger landing on a box pushes it away
    above_tolerance: float = 0.005
    slow: float = 0.5  # largest action component while descending / lowering
    hover: float = 0.10  # above the object's top before descending (m)
    # lowest tcp height (base frame) of the approach: the cereal box stands 15 cm tall
    # (top ~0.065) and the open hand crossing bin 1 lower knocked it onto the bread
    travel_height: float = 0.13
    grip_below_top: float = 0.015  # tcp this far below the object's top, not below centre
    close_steps: int = 12  # gripper closing time before lifting
    carry_height: float = 0.30  # tcp above the bin floor while carrying (m)
    carry_slack: float = 0.04  # carrying: height error accepted above the bin
    drop_above_floor: float = 0.04  # object bottom this high above the bin floor at release
    release_steps: int = 10
    retreat: float = 0.10  # move up after release so the gripper leaves the object
    max_phase_steps: int = 150
    centre_steps: int = 30  # a phase that cannot reach its target moves on


# Per robot: the Sawyer's short fingers hold a box best near its top, the Panda's
# (measured: the bread slipped from it when grasped 1.5 cm below the top)
ROBOT_PARAMS: dict[str, ExpertParams] = {
    "panda": ExpertParams(grip_below_top=0.035),
    "sawyer": ExpertParams(grip_below_top=0.015),
}


def _move(delta: np.ndarray, metres_per_unit: float, gain: float, limit: float) -> np.ndarray:
    """Straight-line command towards `delta`, scaled (not clipped) to components <= limit."""
    a = gain * np.asarray(delta, float) / metres_per_unit
    m = float(np.abs(a).max())
    return a * (limit / m) if m > limit else a


class PickPlaceExpert:
    """A state machine over phases; call it as a rollout controller (obs, scene) -> action."""

    name = "pick-place-expert"  # recorded in each trajectory's provenance
    PHASES = ("above", "descend", "centre", "close", "lift", "carry", "lower", "release", "retreat")

    def __init__(self, task: str, params: ExpertParams = ExpertParams()):
        """`params`: ROBOT_PARAMS[robot] for the robot the expert drives."""
        self.obj, self.bin = parse_task(task)
        self.p = params
        self.phase = 0
        self.count = 0
        # the grasp point, fixed when the descent starts: chasing an object that a finger
        # nudged drags it along
        self.grip: np.ndarray | None = None
        self.hold_offset: float | None = None  # object bottom below the tcp while held
        self.integral = np.zeros(3)

    @property
    def phase_name(self) -> str:
        return self.PHASES[min(self.phase, len(self.PHASES) - 1)]

    def _targets(self, scene: PickPlaceScene) -> tuple[np.ndarray | None, float]:
        """(tcp target or None = hold still, gripper command) of the current phase."""
        p, name = self.p, self.phase_name
        obj = scene.object_position(self.obj)
        top, bottom = scene.object_extent(self.obj)
        floor = scene.bin_centre(self.bin)
        if name == "above":
            return np.array([obj[0], obj[1], max(obj[2] + top + p.hover, p.travel_height)]), -1.0
        if name in ("descend", "centre"):
            if self.grip is None:
                self.grip = np.array([obj[0], obj[1], obj[2] + max(0.0, top - p.grip_below_top)])
            return self.grip, -1.0
        if name == "close":
            return None, 1.0
        if name in ("lift", "carry", "lower"):
            tcp = scene.tcp()
            if self.hold_offset is None:
                self.hold_offset = float(tcp[2] - (obj[2] - bottom))
            carry_z = floor[2] + p.carry_height
            if name == "lift":
                return np.array([tcp[0], tcp[1], carry_z]), 1.0
            if name == "carry":
                return np.array([floor[0], floor[1], carry_z]), 1.0
            drop_z = floor[2] + p.drop_above_floor + self.hold_offset
            return np.array([floor[0], floor[1], drop_z]), 1.0
        if name == "release":
            return None, -1.0
        tcp = scene.tcp()
        return np.array([tcp[0], tcp[1], floor[2] + p.carry_height]), -1.0

    def __call__(self, obs: np.ndarray, scene: PickPlaceScene) -> np.ndarray:
        target, grip = self._targets(scene)
        tcp = np.asarray(obs[:3], float)
        self.count += 1
        if target is None:
            move = np.zeros(3)
            timed = {"close": self.p.close_steps, "release": self.p.release_steps}
            done = self.count >= timed.get(self.phase_name, 1)
        else:
            delta = target - tcp
            self.integral = np.clip(self.integral + self.p.ki * delta, -self.p.i_max, self.p.i_max)
            slow = self.phase_name in ("descend", "lower")
            move = _move(
                delta + self.integral,
                self.p.metres_per_unit,
                self.p.gain,
                self.p.slow if slow else 1.0,
            )
            # "centre": at the grasp height, re-centre on the grasp point before closing
            tight = self.phase_name in ("above", "centre")
            tol = self.p.above_tolerance if tight else self.p.tolerance
            done = float(np.linalg.norm(delta)) < tol
            if self.phase_name == "carry":
                # the far bin corner is at the edge of the Panda's reach: it cannot get
                # quite as high there, and any height this close clears the bin walls
                xy = float(np.linalg.norm(delta[:2]))
                done = xy < self.p.tolerance and abs(float(delta[2])) < self.p.carry_slack
            if self.phase_name == "lower":  # a tall box stops on the floor or a divider
                done = float(np.linalg.norm(delta)) < self.p.carry_slack
            limit = self.p.centre_steps if self.phase_name == "centre" else self.p.max_phase_steps
            done = done or self.count >= limit
        if done and self.phase < len(self.PHASES) - 1:
            self.phase += 1
            self.count = 0
        return np.concatenate([move, [grip]])
