"""The weights' moving average and the learning rate's decay: the maths, and a run that
keeps, resumes and exports the average."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
import torch

from awda.export.onnx_export import read_manifest
from awda.export.run import export_ensemble, export_run
from awda.train.averaging import WeightAverage, lr_factor, run_weights
from awda.train.checkpoint import list_checkpoints, load_checkpoint
from awda.train.config import load_config
from awda.train.loop import train
from awda.train.synthetic import write_dataset


def test_the_average_follows_the_weights_at_its_decay() -> None:
    model = torch.nn.Sequential(torch.nn.Linear(3, 2), torch.nn.BatchNorm1d(2))
    avg = WeightAverage(model, 0.75)
    start = model[0].weight.detach().clone()
    with torch.no_grad():
        model[0].weight.add_(4.0)
        model[1].running_mean.fill_(7.0)
    avg.update(model, 1000)
    torch.testing.assert_close(avg.module[0].weight, start + 1.0)  # a quarter of the way
    avg.update(model, 0)  # the first step: 1/10 stays, the rest follows the weights
    torch.testing.assert_close(avg.module[0].weight, start + 4.0 - 0.3)
    torch.testing.assert_close(avg.module[1].running_mean, torch.full((2,), 7.0))  # copied
    assert not any(p.requires_grad for p in avg.module.parameters())
    with pytest.raises(ValueError, match="decay"):
        WeightAverage(model, 1.0)


def test_lr_factor_is_flat_then_linear_to_the_floor() -> None:
    assert lr_factor(0.9, 0.0, 0.1) == 1.0
    assert lr_factor(0.7, 0.25, 0.1) == 1.0
    assert lr_factor(0.875, 0.25, 0.1) == pytest.approx(0.55)
    assert lr_factor(1.0, 0.25, 0.1) == pytest.approx(0.1)
    assert lr_factor(1.5, 0.25, 0.1) == pytest.approx(0.1)  # a resumed run past its budget


def test_run_weights_picks_the_average_where_there_is_one() -> None:
    both = {"model": {"w": 1}, "ema": {"w": 2}}
    assert run_weights(both) == {"w": 2} and run_weights(both, "raw") == {"w": 1}
    assert run_weights({"model": {"w": 1}}) == {"w": 1}
    with pytest.raises(ValueError, match="no averaged"):
        run_weights({"model": {"w": 1}}, "ema")
    slow = {**both, "ema_slow": {"w": 3}}
    assert run_weights(slow) == {"w": 2} and run_weights(slow, "ema_slow") == {"w": 3}
    with pytest.raises(ValueError, match="no slow average"):
        run_weights(both, "ema_slow")


@pytest.fixture(scope="module")
def data(tmp_path_factory) -> Path:
    return write_dataset(tmp_path_factory.mktemp("data"), size=24)


def test_a_run_keeps_resumes_and_exports_its_average(data: Path, tmp_path: Path) -> None:
    over = [f"data.root={data}", "ema=0.5", "ema_slow=0.95", "lr_decay=0.5", "log_every=1"]
    over.append("val_every=1000")
    cfg = load_config("quick", [*over, "steps=12", "ckpt_every=6"]).resolved()
    train(cfg, tmp_path / "b")
    *_, half, last = list_checkpoints(tmp_path / "b" / "checkpoints")
    b = load_checkpoint(last)
    last.unlink()  # as if killed after step 6: the run resumes from `half`
    train(cfg, tmp_path / "b")
    a = load_checkpoint(last)
    assert load_checkpoint(half)["step"] == 6 and a["step"] == 12
    for key in ("ema", "ema_slow"):  # both averages resume exactly, like the weights
        for k, v in b[key].items():
            torch.testing.assert_close(a[key][k], v, rtol=1e-5, atol=1e-6)
    apart = [(b["ema"][k] - v).abs().max().item() for k, v in b["ema_slow"].items()]
    assert max(apart) > 1e-5  # the slow average is its own
    moved = [(b["ema"][k] - v).abs().max().item() for k, v in b["model"].items()]
    assert max(moved) > 1e-4  # the average is not the weights
    with (tmp_path / "b" / "train.csv").open() as f:
        lrs = [float(r["lr"]) for r in csv.DictReader(f)]
    # flat for the first half of the steps, then falling towards 0.1 x lr
    assert lrs[0] == cfg.lr and lrs[-1] < 0.3 * cfg.lr and lrs == sorted(lrs, reverse=True)
    ema = export_run(tmp_path / "b", tmp_path / "ema.onnx")
    raw = export_run(tmp_path / "b", tmp_path / "raw.onnx", weights="raw")
    assert ema["max_abs_error"] <= 1e-4 and raw["max_abs_error"] <= 1e-4
    assert (tmp_path / "ema.onnx").read_bytes() != (tmp_path / "raw.onnx").read_bytes()
    slow = export_run(tmp_path / "b", tmp_path / "slow.onnx", weights="ema_slow")
    assert slow["max_abs_error"] <= 1e-4
    assert read_manifest(tmp_path / "slow.onnx")["model_id"].endswith("-slow")
    # an ensemble of a run with itself plans what the run plans
    export_ensemble([tmp_path / "b", tmp_path / "b"], tmp_path / "ens.onnx", weights="ema")
    one, two = (np.load(tmp_path / f"{m}.onnx.golden.npz")["waypoints"] for m in ("ema", "ens"))
    np.testing.assert_allclose(two, one, atol=1e-6)
    assert "-ens2-" in read_manifest(tmp_path / "ens.onnx")["model_id"]
    from awda.train.report import write_report

    text = write_report(tmp_path / "b", pairs=4, weights="raw", out=tmp_path / "r.md").read_text()
    assert "(step 12, raw weights)" in text and "| model |" in text
