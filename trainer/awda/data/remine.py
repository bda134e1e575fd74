"""Recompute mined attributes of stored trajectories in place (no re-simulation).

Mining reads only stored arrays (the opening, the commands, and where the file has it
the object's path), so a changed threshold, or a file from before the second attribute,
needs no new rollouts; each changed file is
rewritten atomically with a fresh checksum. TS trajectories never grasp (their
"object in gripper" stays 0) and never close the hand.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from awda.data.mining import MiningParams, mine_executor_attributes
from awda.data.storage import ATTRIBUTE_NAMES, TrajectoryStore, save_trajectory


def remine(root: str | Path, params: MiningParams) -> tuple[int, int]:
    """Re-mine every trajectory under `root` into `ATTRIBUTE_NAMES`; returns (files seen,
    files changed)."""
    store = TrajectoryStore(root)
    seen = changed = 0
    for entry in store.entries():
        traj = store.load(entry)
        seen += 1
        attr = mine_executor_attributes(traj.gripper, traj.action, params, traj.object, traj.tcp)
        if entry.origin != "expert":
            attr[:, 0] = 0
        if np.array_equal(attr, traj.attributes) and traj.attribute_names == ATTRIBUTE_NAMES:
            continue
        traj.attributes, traj.attribute_names = attr, list(ATTRIBUTE_NAMES)
        cfg = dict(traj.provenance.get("config", {}))
        cfg["mining"] = dataclasses.asdict(params)
        traj.provenance = {**traj.provenance, "config": cfg, "remined": True}
        save_trajectory(traj, root)
        changed += 1
    return seen, changed
