"""Attribute mining from gripper opening and commands, and where the opening cannot tell,
from the object's path.

"object in gripper" (METHOD.md):

    g_t = c_t  and  (s_{t+d} - s_t > delta)  and  (s_t > closed_on_nothing)

c_t: the gripper is commanded closed (action[3] >= close_cmd); the second term says the
jaws have stopped closing; the third rejects jaws that stopped because they met each
other. g is smoothed with a forward box filter (width `window`, kept where the sum is
>= `min_hits`); the grasp onset is the first kept step + `onset_delay`, and the
attribute is 1 from the onset on wherever c_t holds.

Jaws closed on a thin object (peg-insert-side's peg: 0.293-0.308; box-close's lid
handle) read as closed on nothing (<= 0.297). So when the opening finds no hold at all,
and the recorded object path is given, a closed stretch that carries the object (it
rises `carry_rise` and moves `carry_shift` in the plane from where it was when the hand
closed, within `carry_reach` of the tool) counts as a hold, the third term dropped.
Pushing moves the object without lifting it, a pulled handle rises without moving in
the plane, and a lever pushed up stays 4.4 cm or more from the tool, so none counts:
over three variations of each training task only peg-insert-side and box-close change.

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
    carry_rise: float = 0.02  # m above where the object was when the hand closed
    carry_shift: float = 0.03  # m in the plane from there
    carry_reach: float = 0.035  # m from the tool centre point (a lever pushed up: 0.044)


def _carrying_stretches(
    closing: np.ndarray, obj: np.ndarray, tcp: np.ndarray, params: MiningParams
) -> np.ndarray:
    """bool [S]: inside a closed stretch during which the object is carried, measured
    from where it was when the stretch began (the reset's own observation skipped: in
    some tasks it is stale, box-close's lid 8 cm above where it lies)."""
    if not closing.any():
        return closing
    stretch = np.cumsum(np.diff(closing.astype(np.int64), prepend=0) == 1) * closing
    first = np.maximum(np.flatnonzero(np.diff(stretch, prepend=0) > 0), 1)
    start = obj[first[np.maximum(stretch - 1, 0)]]  # [S, 3]: its stretch's start
    carried = (
        closing
        & (obj[:, 2] - start[:, 2] > params.carry_rise)
        & (np.linalg.norm(obj[:, :2] - start[:, :2], axis=1) > params.carry_shift)
        & (np.linalg.norm(obj - tcp, axis=1) < params.carry_reach)
    )
    ids = np.unique(stretch[carried])
    return np.isin(stretch, ids[ids > 0])


def mine_object_in_gripper(
    gripper: np.ndarray,
    action: np.ndarray,
    params: MiningParams = MiningParams(),
    obj: np.ndarray | None = None,
    tcp: np.ndarray | None = None,
) -> np.ndarray:
    """Per-step "object in gripper" (uint8 [S]) from opening s [S] and actions [S, 4];
    `obj` and `tcp` [S, 3] (the object's and the tool's path) where recorded."""
    s = np.asarray(gripper, dtype=np.float64)
    n = s.shape[0]
    closing = np.asarray(action, dtype=np.float64)[:, 3] >= params.close_cmd
    ahead = s[np.minimum(np.arange(n) + params.lookahead, n - 1)]  # clamp at the end
    stopped = closing & (ahead - s > params.delta)
    attr = _onset_on(stopped & (s > params.closed_on_nothing), closing, params)
    if attr.any() or obj is None or tcp is None:
        return attr
    obj, tcp = np.asarray(obj, np.float64), np.asarray(tcp, np.float64)
    return _onset_on(stopped & _carrying_stretches(closing, obj, tcp, params), closing, params)


def _onset_on(g: np.ndarray, closing: np.ndarray, params: MiningParams) -> np.ndarray:
    """The attribute from per-step hits g: smoothed, onset found, on wherever closed."""
    n = g.shape[0]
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
    gripper: np.ndarray,
    action: np.ndarray,
    params: MiningParams = MiningParams(),
    obj: np.ndarray | None = None,
    tcp: np.ndarray | None = None,
) -> np.ndarray:
    """uint8 [S, 2]: the `EXECUTOR_ATTRIBUTES` columns."""
    grasp = mine_object_in_gripper(gripper, action, params, obj, tcp)
    return np.stack((grasp, mine_hand_closed(action, params)), 1)
