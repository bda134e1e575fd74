"""Training runs: the quick preset learns; a killed run resumes from its last checkpoint."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from awda.export.run import export_run
from awda.train.checkpoint import list_checkpoints
from awda.train.config import load_config
from awda.train.loop import train
from awda.train.synthetic import write_dataset

ENV = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"}


@pytest.fixture(scope="module")
def data(tmp_path_factory) -> Path:
    return write_dataset(tmp_path_factory.mktemp("data"), size=48)


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open() as f:
        return list(csv.DictReader(f))


def test_quick_run_learns_and_exports(data: Path, tmp_path: Path) -> None:
    cfg = load_config("quick", [f"data.root={data}"]).resolved()
    train(cfg, tmp_path / "run")
    val = _rows(tmp_path / "run" / "val.csv")
    first, last = float(val[0]["soft_dtw"]), float(val[-1]["soft_dtw"])
    assert val[0]["step"] == "0" and val[-1]["step"] == str(cfg.steps)
    # The fixed validation set's loss must fall clearly below the untrained model's.
    assert last < 0.6 * first, (first, last)
    assert (tmp_path / "run" / "config.yaml").exists() and (tmp_path / "run" / "tb").is_dir()
    assert {"loss", "data_s", "compute_s", "samples_per_s"} <= set(
        _rows(tmp_path / "run" / "train.csv")[0]
    )
    assert (tmp_path / "run" / "pictures" / f"val_{cfg.steps:08d}.png").exists()
    report = export_run(tmp_path / "run")
    assert report["max_abs_error"] <= 1e-4 and report["real_inputs"] == 2


def test_killed_run_resumes_exactly(data: Path, tmp_path: Path) -> None:
    run = tmp_path / "run"
    cmd = [
        sys.executable,
        "-m",
        "awda.cli",
        "train",
        "--preset",
        "quick",
        "--data",
        str(data),
        "--run-dir",
        str(run),
        "--steps",
        "400",
        "--set",
        "ckpt_every=5",
        "--set",
        "val_every=1000",
        "--no-export",
    ]
    proc = subprocess.Popen(cmd, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and len(list_checkpoints(run / "checkpoints")) < 2:
        time.sleep(0.1)
    proc.send_signal(signal.SIGKILL)  # no clean-up: whatever was being written is cut off
    proc.wait()
    done = list_checkpoints(run / "checkpoints")
    assert done, "no checkpoint before the kill"
    killed_at = int(done[-1].stem.split("_")[1])
    assert 5 <= killed_at < 400
    over = [f"data.root={data}", f"steps={killed_at + 5}", "ckpt_every=5", "val_every=1000"]
    train(load_config("quick", over).resolved(), run)  # resumes at killed_at
    rows = _rows(run / "train.csv")
    assert int(rows[-1]["step"]) == killed_at + 5
    resumed = torch.load(list_checkpoints(run / "checkpoints")[-1], weights_only=False)
    assert resumed["step"] == killed_at + 5
    # The same run without the kill ends with the same weights: data, ADM and dropout are
    # all seeded by the step or restored, so resuming is exact.
    train(load_config("quick", over).resolved(), tmp_path / "ref")
    ref = torch.load(list_checkpoints(tmp_path / "ref" / "checkpoints")[-1], weights_only=False)
    for k, v in ref["model"].items():
        torch.testing.assert_close(resumed["model"][k], v, rtol=1e-5, atol=1e-6)
    other = load_config("quick", [*over, "lr=1e-3"]).resolved()
    with pytest.raises(ValueError, match="another config"):
        train(other, run)  # a different config must not silently continue the run


def test_wall_clock_budget_ends_the_run_with_a_checkpoint(data: Path, tmp_path: Path) -> None:
    """`minutes` stops long before `steps`, validates and checkpoints like a last step, and
    a resumed run counts the minutes already spent (so it stops at once)."""
    over = [f"data.root={data}", "steps=100000", "minutes=0.05", "val_every=100000"]
    cfg = load_config("quick", over).resolved()
    t0 = time.perf_counter()
    train(cfg, tmp_path / "run")
    assert time.perf_counter() - t0 < 120
    # training flushed subnormals to zero; after it, floats are IEEE again
    assert sys.float_info.min / 2 > 0.0
    ckpts = list_checkpoints(tmp_path / "run" / "checkpoints")
    state = torch.load(ckpts[-1], map_location="cpu", weights_only=True)
    assert 0 < state["step"] < 100000 and state["elapsed_s"] >= 3.0
    val = _rows(tmp_path / "run" / "val.csv")
    assert val[-1]["step"] == str(state["step"])  # the budget's end was validated
    train(cfg, tmp_path / "run")  # resumed: the budget is spent, nothing more runs
    again = list_checkpoints(tmp_path / "run" / "checkpoints")[-1]
    assert torch.load(again, map_location="cpu", weights_only=True)["step"] == state["step"]
    from awda.train.report import write_report

    text = write_report(tmp_path / "run", pairs=8).read_text()
    for row in ("| model |", "| copy-demo |", "| mean plan |", "## val", "## eval"):
        assert row in text, text
    assert (tmp_path / "run" / "learning_curve.png").stat().st_size > 1000


def test_demo_path_readout_trains_on_its_point_labels(data: Path, tmp_path: Path) -> None:
    """The demo-path readout's frame head learns: its tool-point error falls."""
    over = [
        f"data.root={data}",
        "model.readout=demo_path",
        "augment.shared_geometry=true",
        "adm=false",
        "steps=60",
        "log_every=5",
    ]
    cfg = load_config("quick", over).resolved()
    train(cfg, tmp_path / "run")
    rows = _rows(tmp_path / "run" / "train.csv")
    first, last = float(rows[0]["point_err_m"]), float(rows[-1]["point_err_m"])
    assert last < 0.8 * first, (first, last)
    bad = load_config("quick", [f"data.root={data}", "model.readout=demo_path"]).resolved()
    with pytest.raises(ValueError, match="shared_geometry"):
        train(bad, tmp_path / "bad")


def test_frames_first_phase_then_the_plan_with_its_displacement_labels(
    data: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The first minutes train the frame head alone (no plan loss logged), then the whole
    model with the displacement loss; the log's columns stay aligned across the phases.
    The loop's clock ticks 0.1 s per reading, so the switch does not depend on the box."""
    import types

    from awda.train import loop

    clock = iter(range(10**9))
    monkeypatch.setattr(loop, "time", types.SimpleNamespace(perf_counter=lambda: next(clock) / 10))
    over = [
        f"data.root={data}",
        "model.readout=demo_path",
        "augment.shared_geometry=true",
        "steps=40",
        "log_every=2",
        "frames_first_minutes=0.1",
        "loss.delta_weight=2",
        "model.displacement=moved",
        "loss.scene_weight=1",
        "loss.heatmap_weight=0.5",
        "model.object_maps=1",
    ]
    train(load_config("quick", over).resolved(), tmp_path / "run")
    rows = _rows(tmp_path / "run" / "train.csv")
    first = [r for r in rows if r["sdtw"] == "nan"]
    later = [r for r in rows if r["sdtw"] != "nan"]
    assert first and later and rows.index(later[0]) == len(first)  # one switch, in order
    assert all(r["delta_l1"] == "nan" for r in first)
    assert all(0 <= float(r["delta_l1"]) < 5 and float(r["point_err_m"]) < 2 for r in later)
    # the synthetic store labels its objects: MovedHead is supervised in both phases
    scene = [float(r["scene_l1_m"]) for r in rows]
    assert all(0 < x < 10 for x in scene) and min(scene[-5:]) < max(scene[:5]), scene
    heat = [float(r["heat_kl"]) for r in rows]  # the tool's and MovedHead's maps, both phases
    assert all(0 < x < 50 for x in heat) and min(heat[-5:]) < max(heat[:5]), heat
    objects = [float(r["objects_kl"]) for r in rows]  # the object maps, both phases
    assert all(0 < x < 50 for x in objects) and min(objects[-5:]) < max(objects[:5]), objects
    val = _rows(tmp_path / "run" / "val.csv")[-1]
    assert 0 <= float(val["delta_l1"]) < 5 and 0 <= float(val["demo_grip_recall"]) <= 1
    assert 0 <= float(val["object_now_median_m"]) < 2
    assert 0 <= float(val["objects_px_median"]) < 48  # the synthetic images' width
    paper = [f"data.root={data}", "frames_first_minutes=1"]
    with pytest.raises(ValueError, match="frame head"):
        train(load_config("quick", paper).resolved(), tmp_path / "bad")


def test_heatmap_loss_is_least_on_the_label_and_skips_unlabelled_samples() -> None:
    """A map peaked on the cell the label projects to scores near 0, one peaked elsewhere
    far more; unlabelled samples add nothing; the loss has a gradient for the logits."""
    from awda.model.demo_path import cell_centres
    from awda.model.waypoints import back_project
    from awda.train.loss import heatmap_loss

    camera = torch.eye(4).unsqueeze(0).repeat(2, 1, 1)  # xyz = (u w, v w, w)
    grid = cell_centres(8, 8)
    cell = 19
    xyz = back_project(torch.tensor([[[*grid[cell].tolist(), 1.0]]]).repeat(2, 1, 1), camera)
    blob = -(grid - grid[cell]).pow(2).sum(-1) / (2 * (2 / 8) ** 2)  # the target's shape
    right = blob.view(1, 1, 64).repeat(2, 1, 1)
    wrong = right.roll(18, -1)
    both = torch.ones(2)
    good = heatmap_loss(right, xyz, camera, both)
    assert good < 1e-4 and heatmap_loss(wrong, xyz, camera, both) > 2
    mixed = torch.cat((right[:1], wrong[1:])).requires_grad_()
    assert torch.isclose(heatmap_loss(mixed, xyz, camera, torch.tensor([1.0, 0.0])), good)
    heatmap_loss(mixed, xyz, camera, both).backward()
    assert mixed.grad.abs().sum() > 0
