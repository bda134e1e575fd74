"""Through the real `awda-run` binary (skipped until it is built, a failure under CI): an
oracle episode that succeeds, the runtime killed mid-episode, and a two-episode model
evaluation without faults: the model is AWDA_EVAL_MODEL (default: the shipped
models/metaworld-cpu.onnx), its eval pool AWDA_EVAL_DATA (default: two expert demos of
button-press generated here)."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

from awda.eval.bridge import Bridge, Timeouts
from awda.eval.checks import contains_in_order, primitive_sequence
from awda.eval.runtime_process import DEFAULT_PROFILE, REPO, find_runtime
from awda.link.profile import read_profile

try:
    RUNTIME = str(find_runtime())
except FileNotFoundError:
    RUNTIME = None
pytestmark = pytest.mark.skipif(RUNTIME is None, reason="awda-run is not built")


@pytest.fixture(scope="module")
def scene():
    from awda.families.metaworld.scene import Scene

    s = Scene("pick-place-wall-v3", image_size=112, depth_size=112)
    yield s
    s.close()


def _oracle_plan(scene, seed: int):
    from awda.eval import conversions as wire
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
    # the oracle succeeds: it moves, grasps the puck and carries it over the wall to the
    # goal (Meta-World ends the episode at success, puck in hand: the expert the oracle
    # is fitted to never releases before it, so neither does the plan)
    assert r.success and r.summary["success"], (r.steps, r.trace)
    seq = primitive_sequence({"trace": r.trace})
    assert contains_in_order(seq, ["Move", "Grasp", "Carry"]), seq
    assert any(w["attributes"] & 1 for w in r.plan), r.plan  # object-in-gripper waypoints


def test_hand_closed_is_the_runtimes_second_attribute():
    """button-press-wall's expert presses with a closed hand past the wall: its oracle
    plan succeeds with the "hand closed" bit (EXECUTOR_ATTRIBUTES[1]) and fails without
    it, so the runtime reads bit 1 as the Python side writes it."""
    from awda.eval import conversions as wire
    from awda.eval.expert import expert_reference
    from awda.eval.oracle import fit_oracle
    from awda.families.metaworld.scene import Scene

    task, seed = "button-press-wall-v3", 500_000_000
    with Scene(task, image_size=112, depth_size=112) as sc:
        fit = fit_oracle(expert_reference(sc, task, seed), sc.camera_matrix, iters=100)
        assert (fit.bits & 2).any(), fit.bits
        results = []
        for bits in (fit.bits, fit.bits & ~2):
            b = Bridge([RUNTIME, "--profile", str(DEFAULT_PROFILE)], read_profile(DEFAULT_PROFILE))
            try:
                results.append(b.run(sc, 0, seed, plan=wire.waypoints(fit.xyz, bits)))
            finally:
                b.drop()
    closed, open_ = results
    assert closed.fault is None and open_.fault is None
    assert closed.success, closed.trace
    assert not open_.success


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


def test_ci_two_episode_model_evaluation(tmp_path):
    from awda.eval.demo import ensure_pool
    from awda.eval.evaluate import evaluate
    from awda.eval.results import is_fault, read_rows

    model = Path(os.environ.get("AWDA_EVAL_MODEL", REPO / "models" / "metaworld-cpu.onnx"))
    data = os.environ.get("AWDA_EVAL_DATA")
    if data is None:
        data = tmp_path / "pool"
        ensure_pool(data, "button-press-v3")
    summary = evaluate(
        models=[model],
        oracle=False,
        tasks=["button-press-v3"],
        episodes=2,
        seed=0,
        workers=1,
        out=tmp_path / "eval",
        data_root=Path(data),
        runtime=RUNTIME,
        profile=str(DEFAULT_PROFILE),
        pictures=False,
        max_steps=150,  # faults show early; the task outcome is not what is tested
        log=lambda _s: None,
    )
    rows = read_rows(tmp_path / "eval" / "episodes.jsonl")
    assert len(rows) == 2 and not any(is_fault(r["failure"]) for r in rows), rows
    assert all(r["plan"] and r["trace"] and r["summary"] for r in rows), rows
    assert summary["model"]["tasks"]["button-press-v3"]["episodes"] == 2


def test_the_pick_place_demo_runs_its_shipped_model(tmp_path):
    """`awda demo --family pick-place`: Sawyer demos made into the pool's own folder, the
    Panda's profile, one episode through awda-run without a fault."""
    from optional import ROBOSUITE, needs

    needs(*ROBOSUITE)
    from awda.eval.demo import SHIPPED, run_demo
    from awda.eval.results import is_fault

    shipped = SHIPPED["pick-place"]
    row = run_demo(shipped.model, shipped.task, tmp_path, runtime=RUNTIME)
    assert row["task"] == "pp-can-bin2" and not is_fault(row["failure"]), row
    assert row["demo_path"].startswith(str(tmp_path / "pool" / "sawyer"))
