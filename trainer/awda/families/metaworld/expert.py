"""Meta-World's scripted experts as rollout controllers, with our own where theirs is
broken."""

from __future__ import annotations

import numpy as np

from awda.families.scene import Controller, Scene


class MetaWorldExpert:
    """The task's `metaworld.policies` expert; it reads the goal from the observation."""

    def __init__(self, task: str) -> None:
        from metaworld.policies import ENV_POLICY_MAP

        self.policy = ENV_POLICY_MAP[task]()
        self.name = type(self.policy).__name__  # recorded in each trajectory's provenance

    def __call__(self, obs: np.ndarray, scene: Scene) -> np.ndarray:
        return self.policy.get_action(obs)


def _toward(hand: np.ndarray, target: np.ndarray, gain: float) -> np.ndarray:
    return np.clip(gain * (target - hand), -1.0, 1.0)


class HandlePullExpert:
    """handle-pull with the hand closed: in front of the bar, under it, then up slowly.

    Meta-World's v3 policy, once the hand is over the handle, moves it towards the bar's
    height broadcast to all three axes (a scalar where a point was meant). The hand then
    saws back and forth and lifts the bar in small bites: a path five waypoints cannot
    follow (the oracle scored 0 of 10 on it). This expert is stateless, as theirs is; the
    phase is read from where the hand is against the bar (`obs[4:7]`, its right end).
    Its numbers were measured on variations 500000000-49: 50 of 50 succeed, and lifting
    at gain 10 instead of 5 lets the bar slip off the fingers (0 of 10).
    """

    name = "HandlePullExpert"
    UNDER = np.array([0.0, -0.02, -0.02])  # hand under the bar, from its right end
    FRONT = np.array([0.0, -0.06, 0.0])  # where the hand goes down, clear of the bar
    TRAVEL = 0.08  # height above `front` at which the hand comes over
    LIFT = 0.12  # how far above `under` the lift aims
    GAIN, LIFT_GAIN = 25.0, 5.0

    def __call__(self, obs: np.ndarray, scene: Scene) -> np.ndarray:
        hand, bar = obs[:3], obs[4:7]
        under = bar + self.UNDER
        front = under + self.FRONT
        gain = self.GAIN
        if np.linalg.norm(hand[:2] - under[:2]) <= 0.015 and hand[2] < bar[2] + 0.03:
            target, gain = under + [0.0, 0.0, self.LIFT], self.LIFT_GAIN
        elif hand[2] <= under[2] + 0.015:
            target = under  # low in front of the bar: slide under it
        elif np.linalg.norm(hand[:2] - front[:2]) <= 0.02:
            target = front  # go down in front of it
        else:
            target = front + [0.0, 0.0, self.TRAVEL]
        return np.append(_toward(hand, target, gain), 1.0)  # the hand stays closed


class SweepIntoExpert:
    """sweep-into: over the cube, down with the fingers open, then to the hole closing.

    Meta-World's v3 policy turns towards the cube as soon as the hand is within 4 cm of it
    in the plane and closes the fingers on the way down. Where the cube starts near the
    hand (5 of the project's 50 held-out variations), the closed fingers land on the
    cube's edge, press it down and drag it back, away from the hole. Ours centres over
    the cube (1.2 cm) at a hover height with the fingers open, goes straight down, and
    from there does what theirs does: to the goal with the fingers closing. Measured on
    variations 500000000-299: 297 of 300 succeed (theirs 275); the three failures drop the
    cube into the hole 6.6 cm from its centre, outside the 5 cm that counts as success.
    Aiming the cube rather than the hand at the goal did worse (292 of 300).
    """

    name = "SweepIntoExpert"
    GRASP = np.array([-0.005, 0.0, 0.01])  # the hand's target from the cube (theirs)
    HOVER = 0.08  # above the grasp point, where the hand centres over the cube
    CENTRED = 0.012  # in the plane: close enough to go straight down
    NEAR = 0.04  # within this in the plane and in height: off to the goal (theirs)
    GAIN = 25.0

    def __call__(self, obs: np.ndarray, scene: Scene) -> np.ndarray:
        hand, cube, goal = obs[:3], obs[4:7], obs[-3:]
        grasp = cube + self.GRASP
        off = np.linalg.norm(hand[:2] - grasp[:2])
        if off <= self.NEAR and abs(hand[2] - grasp[2]) <= self.NEAR:
            return np.append(_toward(hand, goal, self.GAIN), 0.7)
        target = grasp if off <= self.CENTRED else grasp + [0.0, 0.0, self.HOVER]
        return np.append(_toward(hand, target, self.GAIN), -1.0)


class BoxCloseExpert:
    """box-close: take the lid by its handle, lift it, and carry the lid (not the hand)
    over the box.

    Meta-World's v3 policy sends the hand over the lid whenever the two are more than
    1 cm apart in the plane, also while carrying it. A lid taken 1-2 cm off centre then
    runs away: the hand chases it, the lid moves with the hand, and both end at the
    workspace's edge (3 of the project's first 20 variations). Ours comes over the
    handle with the fingers open, goes down closing (theirs), and once the lid is up and
    in the hand aims the lid's position at the box. Measured on variations
    500000000-39: 39 of 40 succeed (theirs 16 of the first 20). The one failure, also
    theirs, is a lid that slides out of reach (y 0.37, below the hand's 0.40) before the
    hand gets to it.
    """

    name = "BoxCloseExpert"
    GRASP = np.array([0.0, 0.0, 0.02])  # the hand's target from the lid (theirs)
    HOVER = 0.2  # where the hand comes over the handle (theirs)
    CLOSE_FROM = 0.05  # above the grasp point: lift from here (theirs)
    CARRY = 0.15  # the hand's height over the box (theirs)
    HELD = 0.03  # lid within this of the hand in the plane, off the table: carried
    GAIN = 25.0

    def __call__(self, obs: np.ndarray, scene: Scene) -> np.ndarray:
        hand, lid, box = obs[:3], obs[4:7], obs[-3:-1]
        grasp = lid + self.GRASP
        held = lid[2] > 0.04 and np.linalg.norm(hand[:2] - lid[:2]) < self.HELD and obs[3] < 0.8
        if held:  # the lid over the box: the hand's target moves by the lid's offset
            target = np.array([*(box + hand[:2] - lid[:2]), self.CARRY])
            if hand[2] < self.CARRY - 0.03:
                target = np.array([*hand[:2], self.CARRY])  # up first
            return np.append(_toward(hand, target, self.GAIN), 1.0)
        if np.linalg.norm(hand[:2] - grasp[:2]) > 0.01:
            return np.append(_toward(hand, np.array([*grasp[:2], self.HOVER]), self.GAIN), -1.0)
        if hand[2] - grasp[2] > self.CLOSE_FROM:
            return np.append(_toward(hand, grasp, self.GAIN), 1.0)
        return np.append(_toward(hand, np.array([*hand[:2], self.CARRY]), self.GAIN), 1.0)


OWN_EXPERTS = {
    "handle-pull-v3": HandlePullExpert,
    "sweep-into-v3": SweepIntoExpert,
    "box-close-v3": BoxCloseExpert,
}


def make_expert(task: str, robot: str) -> Controller:
    own = OWN_EXPERTS.get(task)
    return own() if own else MetaWorldExpert(task)
