"""Attribute mining from gripper opening and commands only.

"object in gripper" (METHOD.md):

    g_t = c_t  and  (s_{t+d} - s_t > delta)  and  (s_t > closed_on_nothing)

c_t: the gripper is commanded closed (action[3] >= close_cmd); the second term says the
jaws have stopped closing; the third rejects jaws that stopped because they met each
other. g is smoothed with a forward box filter (width `window`, kept where the sum is
>= `min_hits`); the grasp onset is the first kept step + `onset_delay`, and the
attribute is 1 from the onset on wherever c_t holds.

"hand closed" is c_t itself: Meta-World's experts push, pull and press with the hand
closed in some tasks and open in others (docs/BENCHMARKS.md, "The hand during free
moves"); the executor closes the hand on a free move towards a waypoint that has it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# The attributes of plans fitted without a model (oracle, copy-demo), in the order the
# runtime assumes for a SetPlan without a model (awda-core's `table` module).
EXECUTOR_ATTRIBUTES = ("object_in_gripper", "hand_closed")


@dataclass(frozen=True)
class MiningParams:
    close_cmd: float = 0.1  # action[3] at or above this counts as "close" (c_t)
    lookahead: int = 10  # d
    delta: float = -0.05  # opening change over d steps above this = jaws stopped
    # v3, measured (docs/DATA.md): jaws closed on nothing settle at <= 0.297; the thinnest
    # objects held apart from the peg (sticks, shelf-place block) at >= 0.32.
    closed_on_nothing: float = 0.31
    window: int = 6
    min_hits: int = 4
    onset_delay: int = 4


def mine_object_in_gripper(
    gripper: np.ndarray, action: np.ndarray, params: MiningParams = MiningParams()
) -> np.ndarray:
    """Per-step "object in gripper" (uint8 [S]) from opening s [S] and actions [S, 4]."""
    s = np.asarray(gripper, dtype=np.float64)
    n = s.shape[0]
    closing = np.asarray(action, dtype=np.float64)[:, 3] >= params.close_cmd
    ahead = s[np.minimum(np.arange(n) + params.lookahead, n - 1)]  # clamp at the end
    g = closing & (ahead - s > params.delta) & (s > params.closed_on_nothing)
    hits = np.convolve(g.astype(np.int64), np.ones(params.window, np.int64))[params.window - 1 :]
    # hits[t] = sum of g[t : t + window]
    kept = np.flatnonzero(hits >= params.min_hits)
    attr = np.zeros(n, dtype=np.uint8)
    if kept.size:
        onset = int(kept[0]) + params.onset_delay
        attr[onset:] = closing[onset:]
    return attr


def mine_hand_closed(action: np.ndarray, params: MiningParams = MiningParams()) -> np.ndarray:
    """Per-step "hand closed" (uint8 [S]): the gripper is commanded closed."""
    return (np.asarray(action, dtype=np.float64)[:, 3] >= params.close_cmd).astype(np.uint8)


def mine_executor_attributes(
    gripper: np.ndarray, action: np.ndarray, params: MiningParams = MiningParams()
) -> np.ndarray:
    """uint8 [S, 2]: the `EXECUTOR_ATTRIBUTES` columns."""
    grasp = mine_object_in_gripper(gripper, action, params)
    return np.stack((grasp, mine_hand_closed(action, params)), 1)
