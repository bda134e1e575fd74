"""The bridge against a fake runtime: protocol flow, depth on request, and faults (a
runtime killed mid-episode, hung, sending garbage or an Error) become recorded failures."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from awda.eval import conversions as wire
from awda.eval.bridge import Bridge, Timeouts
from awda.eval.runtime_process import DEFAULT_PROFILE
from awda.link.profile import read_profile

FAKE = [sys.executable, str(Path(__file__).with_name("eval_fake_runtime.py"))]


@pytest.fixture(scope="module")
def scene():
    from awda.families.metaworld.scene import Scene

    s = Scene("reach-v3", image_size=64, depth_size=112)
    yield s
    s.close()


def _bridge(monkeypatch, fault: str = "") -> Bridge:
    monkeypatch.setenv("FAKE_FAULT", fault)
    return Bridge(FAKE, read_profile(DEFAULT_PROFILE), Timeouts(hello=20, plan=20, step=2))


def _plan(scene) -> tuple:
    start = scene.tcp()
    pts = np.array([start + [0.05, 0, 0], start + [0.05, 0.05, 0]])
    return wire.waypoints(pts, np.zeros(2, int))


def test_episode_runs_the_plan(scene, monkeypatch):
    b = _bridge(monkeypatch)
    try:
        r = b.run(scene, 0, 7, plan=_plan(scene), max_steps=60)
    finally:
        b.drop()
    assert r.fault is None
    assert r.steps == 60 and len(r.tcp) == 61
    assert len(r.plan) == 2 and r.summary["waypoints_reached"] == 2
    assert r.depth_requests > 0  # depth goes with the State after a want_depth Command
    end = np.array(r.plan[-1]["position"])
    assert np.linalg.norm(np.array(r.tcp[-1]) - end) < 0.02
    assert r.trace[0][0] == "Move" and sum(t[4] for t in r.trace) == 60


def test_demo_episode(scene, monkeypatch):
    b = _bridge(monkeypatch)
    demo = np.zeros((10, 112, 112, 3), np.uint8)  # pool size; the fake refuses non-64
    try:
        r = b.run(scene, 1, 8, demo=demo, max_steps=5, model_size=64)
    finally:
        b.drop()
    assert r.fault is None and r.steps == 5 and len(r.plan) == 1


@pytest.mark.parametrize(
    ("fault", "reason"),
    [
        ("kill:10", "runtime_crash"),
        ("hang:10", "runtime_hang"),
        ("garbage:10", "runtime_garbage"),
        ("error:10", "runtime_error"),
    ],
)
def test_faults_are_recorded_and_evaluation_goes_on(scene, monkeypatch, fault, reason):
    b = _bridge(monkeypatch, fault)
    try:
        r = b.run(scene, 0, 7, plan=_plan(scene), max_steps=40)
        assert r.fault is not None and r.fault.reason == reason
        assert r.steps == 10 and not r.success
        assert b.link is None  # dropped: the next episode starts a fresh runtime
        monkeypatch.setenv("FAKE_FAULT", "")
        again = b.run(scene, 1, 8, plan=_plan(scene), max_steps=20)
        assert again.fault is None and again.steps == 20
    finally:
        b.drop()


def test_missing_binary_is_a_recorded_fault(scene, tmp_path):
    """The bridge raises (it cannot start the runtime); the episode runner records that
    as a `bridge_error` row, a fault that makes `awda eval` exit non-zero."""
    from awda.eval.episodes import EpisodeSpec
    from awda.eval.results import is_fault
    from awda.eval.runner import RunSettings, run_episodes

    b = Bridge(["/nonexistent/awda-run"], read_profile(DEFAULT_PROFILE))
    with pytest.raises(FileNotFoundError):
        b.run(scene, 0, 7, plan=_plan(scene), max_steps=5)
    settings = RunSettings(
        runtime="/nonexistent/awda-run",
        profile=str(DEFAULT_PROFILE),
        model=None,
        model_id="oracle",
        mode="oracle",
        image_size=64,
        render_size=64,
        out=str(tmp_path),
        pictures=False,
        max_steps=5,
        oracle_iters=5,
    )
    rows = []
    run_episodes([EpisodeSpec("reach-v3", 0, 7, None, None)], settings, 1, rows.append)
    (row,) = rows
    assert row["failure"] == "bridge_error" and is_fault(row["failure"]), row
    assert "FileNotFoundError" in row["fault_detail"] and not row["success"]


def test_runtime_killed_from_outside_mid_episode(scene, monkeypatch):
    import os
    import signal

    b = _bridge(monkeypatch)

    def kill(step: int) -> None:
        if step == 12:
            os.kill(b.link.proc.pid, signal.SIGKILL)
            b.link.proc.wait()

    b.on_step = kill
    try:
        r = b.run(scene, 0, 7, plan=_plan(scene), max_steps=40)
        assert r.fault is not None and r.fault.reason == "runtime_crash"
        assert r.steps == 12 and b.link is None
    finally:
        b.drop()
