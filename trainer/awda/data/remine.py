"""Recompute mined attributes of stored expert trajectories in place (no re-simulation).

Mining reads only the stored gripper opening and commands, so a changed threshold
needs no new rollouts; each file is rewritten atomically with a fresh checksum.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from awda.data.mining import MiningParams, mine_object_in_gripper
from awda.data.storage import TrajectoryStore, save_trajectory


def remine(root: str | Path, params: MiningParams) -> tuple[int, int]:
    """Re-mine every expert trajectory under `root`; returns (files seen, files changed)."""
    store = TrajectoryStore(root)
    seen = changed = 0
    for entry in store.entries(origin="expert"):
        traj = store.load(entry)
        seen += 1
        attr = mine_object_in_gripper(traj.gripper, traj.action, params)[:, None]
        if np.array_equal(attr, traj.attributes):
            continue
        traj.attributes = attr
        cfg = dict(traj.provenance.get("config", {}))
        cfg["mining"] = dataclasses.asdict(params)
        traj.provenance = {**traj.provenance, "config": cfg, "remined": True}
        save_trajectory(traj, root)
        changed += 1
    return seen, changed
