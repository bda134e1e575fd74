"""CI-sized end-to-end generation: two tasks, a few trajectories, mining and storage checks."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from awda.data import generate
from awda.data.cli_testing import data_parser
from awda.data.config import load_config
from awda.data.storage import TrajectoryStore

TASKS = ["pick-place-v3", "reach-v3"]


@pytest.fixture(scope="module")
def cfg():
    return dataclasses.replace(load_config(preset="quick"), chunk=2)


@pytest.fixture(scope="module")
def root(tmp_path_factory, cfg) -> Path:
    out = tmp_path_factory.mktemp("data")
    jobs = generate.plan_jobs("train", "expert", TASKS, 2, 0, cfg.chunk)
    jobs += generate.plan_jobs("train", "synth", TASKS, 1, 0, cfg.chunk)
    results = generate.generate(jobs, out, cfg, workers=2, progress=False)
    assert all(r.seed is not None for r in results)
    return out


def test_layout_and_contract(root: Path, cfg) -> None:
    store = TrajectoryStore(root)
    assert len(store.entries(origin="expert")) == 4 and len(store.entries(origin="synth")) == 2
    for e in store.entries():
        t = store.load(e)
        s = t.num_steps
        assert t.frames.shape[1:] == (cfg.image_size, cfg.image_size, 3)
        assert t.frame_steps[0] == 0 and t.frame_steps[-1] == s - 1
        # bracket sampling: 10 equal brackets of the video each hold >= 3 stored frames
        brackets = np.array_split(np.arange(t.frames.shape[0]), 10)
        assert min(len(b) for b in brackets) >= 3 or t.frames.shape[0] == s
        assert t.tcp.shape == (s, 3) and t.action.shape == (s, 4) and t.attributes.shape == (s, 2)
        assert np.all(np.abs(t.action) <= 1)
        np.testing.assert_allclose(t.hand - t.tcp, [[0, 0, 0.045]] * s, atol=0.02)
        assert t.provenance["packages"]["metaworld"] == "3.1.1"
        assert t.camera.shape == (4, 4) and t.camera.dtype == np.float64
        if t.origin == "expert":
            first = int(np.argmax(t.success))
            assert t.success.any() and s - 1 == first + cfg.steps_after_success
        else:
            assert not t.attributes.any() and np.all(t.action[:, 3] < 0)


def test_mining_in_generated_data(root: Path) -> None:
    store = TrajectoryStore(root)
    for e in store.entries(origin="expert"):
        t = store.load(e)
        assert t.attributes[:, 0].any() == (e.task == "pick-place-v3"), e
        # the second column is the expert's own close command
        np.testing.assert_array_equal(t.attributes[:, 1], t.action[:, 3] >= 0.1)


def test_ts_goes_through_its_targets(root: Path, cfg) -> None:
    """Each TS trajectory reaches its targets in order; a target it reports reached is
    within the tolerance at some step after the previous one was reached (the box is
    reachable by construction, so at least one target per trajectory is reached)."""
    store = TrajectoryStore(root)
    entries = store.entries(origin="synth")
    assert entries
    for e in entries:
        t = store.load(e)
        info = t.provenance["rollout"]
        targets = np.array(info["targets"])
        assert 1 <= len(targets) <= 3 and len(info["reached"]) == len(targets)
        assert any(info["reached"]), (e, info)
        after = 0  # the step at which the previous reached target was reached
        for target, reached in zip(targets, info["reached"], strict=True):
            near = np.flatnonzero(
                np.linalg.norm(t.tcp[after:] - target, axis=1) <= cfg.synth.tolerance + 1e-6
            )
            assert near.size or not reached, (e, target, info)
            if reached:
                after += int(near[0])


def test_rerun_skips_and_is_deterministic(root: Path, cfg, tmp_path: Path) -> None:
    jobs = generate.plan_jobs("train", "expert", TASKS, 2, 0, cfg.chunk)
    again = generate.generate(jobs, root, cfg, workers=1, progress=False)
    assert all(r.skipped for r in again)
    # The same slot generated elsewhere (another shard, machine or order) is identical.
    one = [generate.Job("train", "expert", "pick-place-v3", (1,))]
    generate.generate(one, tmp_path, cfg, workers=1, progress=False)
    a = TrajectoryStore(root).entries(task="pick-place-v3", origin="expert")[1]
    b = TrajectoryStore(tmp_path).entries()[0]
    ta, tb = TrajectoryStore(root).load(a), TrajectoryStore(tmp_path).load(b)
    for name, arr in ta.arrays().items():
        np.testing.assert_array_equal(arr, getattr(tb, name), err_msg=name)


def test_cli_check_and_viz(root: Path, tmp_path: Path) -> None:
    args = data_parser().parse_args(["data", "check", str(root)])
    assert args.func(args) == 0
    args = data_parser().parse_args(["viz", "data", str(root), "--out", str(tmp_path / "v")])
    assert args.func(args) == 0
    sheets = sorted((tmp_path / "v").glob("*.png"))
    assert len(sheets) == 4


def test_a_raising_attempt_fails_only_itself(tmp_path: Path, cfg, monkeypatch) -> None:
    real = generate.make_trajectory

    def flaky(scene, job, seed, cfg_, prov):  # noqa: ANN001, ANN202
        if seed % 10**8 < 10**6:  # retry 0 of every slot
            raise RuntimeError("simulated MuJoCo fault")
        return real(scene, job, seed, cfg_, prov)

    monkeypatch.setattr(generate, "make_trajectory", flaky)
    worker = generate.Worker(str(tmp_path), cfg)
    try:
        (res,) = worker.run_job(generate.Job("train", "synth", "reach-v3", (0,)))
    finally:
        worker.close()
    assert res.seed == 10**8 + 10**6 and res.attempts == 2
    assert "simulated MuJoCo fault" in res.error


def test_ts_paths_differ_between_tasks(root: Path) -> None:
    store = TrajectoryStore(root)
    paths = [store.load(e).provenance["rollout"]["targets"] for e in store.entries(origin="synth")]
    assert len(paths) == 2 and paths[0] != paths[1]  # same slot, two tasks


def test_a_killed_run_leaves_no_temporaries_and_a_cut_file_is_made_again(
    tmp_path: Path, cfg
) -> None:
    import subprocess
    import sys

    from awda.data.storage import load_trajectory

    job = [generate.Job("train", "expert", "reach-v3", (0,))]
    (first,) = generate.generate(job, tmp_path, cfg, workers=1, progress=False)
    (entry,) = TrajectoryStore(tmp_path).entries()
    folder = entry.path.parent
    # what kills leave behind: an older temporary, one of a writer that is gone, and a
    # final file cut short (a copy or a full disk)
    gone = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        capture_output=True,
        text=True,
        check=True,
    )
    stale = [folder / ".tmp-abc123.npz", folder / f".tmp-{gone.stdout.strip()}-x.npz"]
    for t in stale:
        t.write_bytes(b"PK\x03\x04 half a write")
    data = entry.path.read_bytes()
    entry.path.write_bytes(data[: len(data) // 2])
    (again,) = generate.generate(job, tmp_path, cfg, workers=1, progress=False)
    assert not again.skipped and again.seed == first.seed
    assert not any(t.exists() for t in stale)
    assert not list(tmp_path.glob("**/.tmp-*"))
    assert load_trajectory(entry.path).num_steps == first.steps
    # and a whole file is still skipped
    (third,) = generate.generate(job, tmp_path, cfg, workers=1, progress=False)
    assert third.skipped
