"""The pick-place family end to end, tiny: both robots' data through `awda data robosuite`,
`awda data check`, then a held-out oracle episode through `awda eval` and `awda-run`."""

from __future__ import annotations

import json

import pytest

from awda.eval.link import find_runtime

pytest.importorskip("robosuite")
try:
    RUNTIME = str(find_runtime())
except FileNotFoundError:
    RUNTIME = None


def _awda(*argv: str) -> int:
    from awda.cli import main

    try:
        return int(main(list(argv)) or 0)
    except SystemExit as e:  # argparse and sub-commands may exit
        return int(e.code or 0)


def test_data_for_both_robots(tmp_path) -> None:
    root = tmp_path / "robosuite"
    rc = _awda("data", "robosuite", "--split", "eval", "--tasks", "pp-can-bin3",
               "--preset", "quick", "--out", str(root))  # fmt: skip
    assert rc == 0
    for robot in ("sawyer", "panda"):
        assert _awda("data", "check", str(root / robot)) == 0
        files = list((root / robot / "eval" / "expert" / "pp-can-bin3").glob("*.npz"))
        assert len(files) == 1
    # the held-out pair may not be made for training: refused before any work (exit 2)
    assert _awda("data", "robosuite", "--split", "train", "--tasks", "pp-can-bin3",
                 "--preset", "quick", "--out", str(root)) == 2  # fmt: skip


@pytest.mark.skipif(RUNTIME is None, reason="awda-run is not built")
def test_heldout_oracle_episode_through_the_runtime(tmp_path) -> None:
    out = tmp_path / "eval"
    rc = _awda("eval", "--oracle", "--tasks", "pp-can-bin2", "--episodes", "1",
               "--out", str(out), "--no-pictures")  # fmt: skip
    assert rc == 0
    rows = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert len(rows) == 1
    row = rows[0]
    assert row["task"] == "pp-can-bin2" and row["mode"] == "oracle"
    # the Panda profile was picked for the family; the runtime grasped with depth
    primitives = [t[0] for t in row["trace"]]
    assert "Grasp" in primitives and "Release" in primitives and row["depth_requests"] > 0
    assert row["expert"]["success"] and row["success"], row["failure"]
