"""The pick-place family end to end, tiny: both robots' data through `awda data robosuite`,
`awda data check`, a held-out oracle episode through `awda eval` and `awda-run`, and a
few training steps on Sawyer demos paired with Panda targets (`--demos`) whose model then
runs a held-out episode on the Panda from a Sawyer demo (the cross-robot path; a 4-step
model is not expected to succeed)."""

from __future__ import annotations

import json

import pytest
from optional import needs_robosuite

from awda.eval.runtime_process import find_runtime

needs_robosuite()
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


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    root = tmp_path_factory.mktemp("robosuite")
    tasks = "pp-milk-bin0,pp-can-bin3"
    rc = _awda("data", "robosuite", "--split", "all", "--origin", "both",
               "--tasks", tasks, "--preset", "quick", "--out", str(root))  # fmt: skip
    assert rc == 0
    # training pairs two expert trajectories of a task: a second Panda one (resumes slot 0)
    rc = _awda("data", "robosuite", "--split", "train", "--robot", "panda", "--per-task", "2",
               "--tasks", "pp-milk-bin0", "--preset", "quick", "--out", str(root))  # fmt: skip
    assert rc == 0
    return root


def test_data_for_both_robots(root) -> None:
    for robot in ("sawyer", "panda"):
        assert _awda("data", "check", str(root / robot)) == 0
        assert len(list((root / robot / "eval" / "expert" / "pp-can-bin3").glob("*.npz"))) == 1
        assert len(list((root / robot / "train").glob("*/pp-milk-bin0/*.npz"))) >= 2
        assert not (root / robot / "train" / "expert" / "pp-can-bin3").exists()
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


@pytest.mark.skipif(RUNTIME is None, reason="awda-run is not built")
def test_train_sawyer_demos_panda_targets_then_run(root, tmp_path) -> None:
    run = tmp_path / "run"
    rc = _awda("train", "--preset", "robosuite-quick", "--data", str(root / "panda"),
               "--demos", str(root / "sawyer"), "--steps", "4", "--set", "val_every=4",
               "--set", "ckpt_every=4", "--set", "data.val_samples=2",
               "--run-dir", str(run), "--no-generate")  # fmt: skip
    assert rc == 0
    assert f"demo_root: {root / 'sawyer'}" in (run / "config.yaml").read_text()
    (model,) = (run / "export").glob("*.onnx")
    out = tmp_path / "eval"
    rc = _awda("eval", "--model", str(model), "--tasks", "pp-can-bin3", "--episodes", "1",
               "--data", str(root / "sawyer"), "--out", str(out), "--no-pictures",
               "--max-steps", "60")  # fmt: skip
    assert rc == 0
    (line,) = (out / "episodes.jsonl").read_text().splitlines()
    row = json.loads(line)
    assert row["mode"] == "model" and "/sawyer/eval/expert/pp-can-bin3/" in row["demo_path"]
    assert len(row["plan"]) == 5 and row["failure"] != "bridge_error"
