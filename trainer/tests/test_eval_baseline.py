"""The copy-the-demo baseline: the demo's recorded path, fitted with five waypoints and
executed in a new variation through the real awda-run, on the models' own episodes."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from awda.eval.runtime_process import DEFAULT_PROFILE, find_runtime

try:
    RUNTIME = str(find_runtime())
except FileNotFoundError:
    RUNTIME = None
pytestmark = pytest.mark.skipif(RUNTIME is None, reason="awda-run is not built")
TASK = "button-press-v3"


@pytest.fixture(scope="module")
def pool(tmp_path_factory):
    root = tmp_path_factory.mktemp("pool")
    cmd = [sys.executable, "-m", "awda.cli", "data", "metaworld", "--split", "eval"]
    cmd += ["--preset", "quick", "--per-task", "1", "--tasks", TASK, "--workers", "1"]
    subprocess.run([*cmd, "--out", str(root)], check=True, capture_output=True)
    return root


def _baseline(pool, out, name: str, seed: int) -> dict:
    from awda.eval.evaluate import evaluate

    return evaluate(
        models=[],
        oracle=False,
        baselines=(name,),
        tasks=[TASK],
        episodes=1,
        seed=seed,
        workers=1,
        out=out,
        data_root=pool,
        runtime=RUNTIME,
        profile=str(DEFAULT_PROFILE),
        pictures=False,
        max_steps=150,
        log=lambda _: None,
    )


def test_copy_demo_runs_the_demos_path_on_the_model_episodes(pool, tmp_path) -> None:
    from awda.data.storage import TrajectoryStore, load_trajectory
    from awda.eval.episodes import plan_episodes

    summary = _baseline(pool, tmp_path, "copy-demo", 3)
    (row,) = [json.loads(line) for line in (tmp_path / "episodes.jsonl").open()]
    assert row["mode"] == "copy-demo" and "copy-demo" in summary
    assert row["failure"] not in ("bridge_error", "runtime_crash", "runtime_hang"), row
    # the same episode (variation and demo) a model evaluation with this seed would run
    (spec,) = plan_episodes([TASK], 1, 3, pool, need_demo=True)
    assert (row["variation"], row["demo_path"]) == (spec.variation, spec.demo_path)
    # the plan follows the demo's path, not the new variation's expert
    demo = load_trajectory(TrajectoryStore(pool).entries(split="eval")[0].path)
    final = np.array(row["plan"][-1]["position"])
    assert np.linalg.norm(final - demo.tcp[-1]) < 0.03


def test_unknown_baseline_is_refused(pool, tmp_path) -> None:
    with pytest.raises(ValueError, match="unknown baseline"):
        _baseline(pool, tmp_path, "average", 0)


def test_shift_demo_moves_the_demos_path_with_the_object(pool, tmp_path) -> None:
    """The privileged bound: the demo's path moved by the object's displacement (the demo
    presses a button, so it never grasps and the goal's shift is unused)."""
    from awda.data.scene_points import measure
    from awda.data.storage import TrajectoryStore, load_trajectory

    _baseline(pool, tmp_path, "shift-demo", 3)
    (row,) = [json.loads(line) for line in (tmp_path / "episodes.jsonl").open()]
    assert row["mode"] == "shift-demo", row
    assert row["failure"] not in ("bridge_error", "runtime_crash", "runtime_hang"), row
    demo = load_trajectory(TrajectoryStore(pool).entries(split="eval")[0].path)
    then = measure(TASK, [demo.seed])[f"{TASK}/{demo.seed}"][0]
    now = measure(TASK, [row["variation"]])[f"{TASK}/{row['variation']}"][0]
    final = np.array(row["plan"][-1]["position"])
    assert np.linalg.norm(now - then) > 0.02  # the variations differ
    assert np.linalg.norm(final - (demo.tcp[-1] + now - then)) < 0.03
