"""Through the real `awda-run` binary (skipped until it is built): an oracle episode,
the runtime killed mid-episode, and (with AWDA_EVAL_MODEL=path/to/quick.onnx and an eval
pool under AWDA_EVAL_DATA, default data/ci) the CI two-episode model evaluation."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

from awda.eval.bridge import Bridge, Timeouts
from awda.eval.link import DEFAULT_PROFILE, find_runtime
from awda.link.profile import read_profile

try:
    RUNTIME = str(find_runtime())
except FileNotFoundError:
    RUNTIME = None
pytestmark = pytest.mark.skipif(RUNTIME is None, reason="awda-run is not built")


@pytest.fixture(scope="module")
def scene():
    from awda.sim.env import Scene

    s = Scene("pick-place-wall-v3", image_size=112, depth_size=112)
    yield s
    s.close()


def _oracle_plan(scene, seed: int):
    from awda.eval import wire
    from awda.eval.expert import expert_reference
    from awda.eval.oracle import fit_oracle

    ref = expert_reference(scene, "pick-place-wall-v3", seed)
    plan = fit_oracle(ref, scene.camera_matrix, iters=100)
    return wire.waypoints(plan.xyz, plan.bits)


def test_oracle_episode_through_the_runtime(scene):
    b = Bridge([RUNTIME, "--profile", str(DEFAULT_PROFILE)], read_profile(DEFAULT_PROFILE))
    try:
        r = b.run(scene, 0, 500_000_000, plan=_oracle_plan(scene, 500_000_000))
    finally:
        b.drop()
    assert r.fault is None, r.fault
    assert len(r.plan) == 5 and r.trace and r.summary is not None
    assert r.steps == 500 or r.success


def test_runtime_killed_mid_episode_is_a_recorded_failure(scene):
    b = Bridge(
        [RUNTIME, "--profile", str(DEFAULT_PROFILE)],
        read_profile(DEFAULT_PROFILE),
        Timeouts(step=5.0),
    )

    def kill(step: int) -> None:
        if step == 20 and b.link is not None:
            os.kill(b.link.proc.pid, signal.SIGKILL)

    b.on_step = kill
    try:
        plan = _oracle_plan(scene, 500_000_001)
        r = b.run(scene, 0, 500_000_001, plan=plan)
        assert r.fault is not None and r.fault.reason in ("runtime_crash", "runtime_hang")
        assert r.steps <= 21 and not r.success
        b.on_step = None
        again = b.run(scene, 1, 500_000_001, plan=plan, max_steps=30)
        assert again.fault is None and again.steps == 30
    finally:
        b.drop()


@pytest.mark.skipif("AWDA_EVAL_MODEL" not in os.environ, reason="no AWDA_EVAL_MODEL given")
def test_ci_two_episode_model_evaluation(tmp_path):
    from awda.eval.evaluate import evaluate
    from awda.eval.results import read_rows

    summary = evaluate(
        models=[Path(os.environ["AWDA_EVAL_MODEL"])],
        oracle=False,
        tasks=["button-press-v3"],
        episodes=2,
        seed=0,
        workers=1,
        out=tmp_path,
        data_root=Path(os.environ.get("AWDA_EVAL_DATA", "data/ci")),
        runtime=RUNTIME,
        profile=str(DEFAULT_PROFILE),
        log=lambda _s: None,
    )
    rows = read_rows(tmp_path / "episodes.jsonl")
    assert len(rows) == 2 and all(r["failure"] != "bridge_error" for r in rows)
    assert all(not (r["failure"] or "").startswith("runtime_") for r in rows), rows
    assert summary["model"]["tasks"]["button-press-v3"]["episodes"] == 2
