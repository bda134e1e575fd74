"""Storage: round trip, atomic writes, integrity errors that name the file, the store index."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from awda.data.storage import (
    CorruptTrajectoryError,
    Trajectory,
    TrajectoryStore,
    load_trajectory,
    save_trajectory,
)


def make_traj(
    task: str = "reach-v3",
    seed: int = 7,
    origin: str = "expert",
    split: str = "train",
    steps: int = 12,
) -> Trajectory:
    rng = np.random.default_rng(seed)
    fs = np.array([0, 3, 6, steps - 1], np.int32)
    return Trajectory(
        task=task,
        seed=seed,
        origin=origin,
        split=split,
        frames=rng.integers(0, 255, (len(fs), 8, 8, 3), dtype=np.uint8),
        frame_steps=fs,
        tcp=rng.normal(size=(steps, 3)).astype(np.float32),
        hand=rng.normal(size=(steps, 3)).astype(np.float32),
        gripper=rng.uniform(size=steps).astype(np.float32),
        action=rng.uniform(-1, 1, (steps, 4)).astype(np.float32),
        attributes=(rng.uniform(size=(steps, 2)) > 0.5).astype(np.uint8),
        success=np.arange(steps) > steps - 3,
        camera=np.eye(4),
        provenance={"note": "test"},
    )


def test_round_trip(tmp_path: Path) -> None:
    t = make_traj()
    path = save_trajectory(t, tmp_path)
    assert path == tmp_path / "train/expert/reach-v3/000000007.npz"
    u = load_trajectory(path)
    for name, a in t.arrays().items():
        np.testing.assert_array_equal(getattr(u, name), a)
        assert getattr(u, name).dtype == a.dtype
    assert (u.task, u.seed, u.origin, u.split) == ("reach-v3", 7, "expert", "train")
    assert u.attribute_names == ["object_in_gripper", "hand_closed"] and u.provenance == {
        "note": "test"
    }
    assert not list(path.parent.glob(".tmp-*"))


@pytest.mark.parametrize("damage", ["truncate", "flip", "garbage"])
def test_corrupt_file_names_itself(tmp_path: Path, damage: str) -> None:
    path = save_trajectory(make_traj(), tmp_path)
    raw = bytearray(path.read_bytes())
    if damage == "truncate":
        raw = raw[: len(raw) // 2]
    elif damage == "flip":
        raw[len(raw) // 3] ^= 0xFF
    else:
        raw = bytearray(b"not a zip at all")
    path.write_bytes(bytes(raw))
    with pytest.raises(CorruptTrajectoryError, match=str(path)):
        load_trajectory(path)


def test_tampered_array_fails_checksum(tmp_path: Path) -> None:
    import json

    t = make_traj()
    path = save_trajectory(t, tmp_path)
    with np.load(path) as z:
        items = {k: z[k] for k in z.files}
    items["tcp"] = items["tcp"] + 1  # valid zip, valid shapes, wrong content
    np.savez_compressed(path, **items)
    with pytest.raises(CorruptTrajectoryError, match="checksum"):
        load_trajectory(path)
    assert json.loads(str(items["meta"]))["sha256"]


def test_validate_rejects_inconsistent_shapes() -> None:
    t = make_traj()
    t.gripper = t.gripper[:-1]
    with pytest.raises(ValueError, match="gripper"):
        t.validate()
    t = make_traj()
    t.frame_steps = np.array([1, 3, 6, 11], np.int32)
    with pytest.raises(ValueError, match="frame_steps"):
        t.validate()


def test_store_lists_and_loads_lazily(tmp_path: Path) -> None:
    save_trajectory(make_traj("reach-v3", 1), tmp_path)
    save_trajectory(make_traj("reach-v3", 2, origin="synth"), tmp_path)
    save_trajectory(make_traj("push-v3", 3, split="val"), tmp_path)
    (tmp_path / "train/expert/reach-v3/.tmp-unfinished.npz").write_bytes(b"")
    store = TrajectoryStore(tmp_path)
    assert len(store) == 3
    assert [e.seed for e in store.entries(split="train", origin="expert")] == [1]
    assert [e.task for e in store.entries(split="val")] == ["push-v3"]
    assert store.tasks(split="train") == ["reach-v3"]
    assert store.load(store.entries(origin="synth")[0]).origin == "synth"
    with pytest.raises(FileNotFoundError):
        TrajectoryStore(tmp_path / "missing")


def test_store_refuses_a_leaked_heldout_task(tmp_path: Path) -> None:
    from awda.data.splits import SplitViolation

    save_trajectory(make_traj("button-press-v3", 1, split="eval"), tmp_path)
    assert len(TrajectoryStore(tmp_path)) == 1  # the eval pool may hold it
    save_trajectory(make_traj("button-press-v3", 2, split="train"), tmp_path)
    with pytest.raises(SplitViolation, match="button-press-v3"):
        TrajectoryStore(tmp_path)


def test_the_object_path_is_stored_and_files_without_it_still_load(tmp_path: Path) -> None:
    t = make_traj()
    assert "object" not in t.arrays()  # files from before the array
    u = load_trajectory(save_trajectory(t, tmp_path))
    assert u.object is None
    t.object = np.arange(36, dtype=np.float32).reshape(12, 3)
    u = load_trajectory(save_trajectory(t, tmp_path))
    np.testing.assert_array_equal(u.object, t.object)
    t.object = np.zeros((11, 3), np.float32)  # one row short of the steps
    with pytest.raises(ValueError, match="object"):
        t.validate()
