"""Choosing a run's exported weights by closed-loop success: the choice, its record, and
what export and report make of it (the scorer stands in for `awda-run` episodes)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from awda.eval.evaluate import model_settings
from awda.export.run import export_run
from awda.train.config import load_config
from awda.train.loop import train
from awda.train.report import write_report
from awda.train.select import SELECTION, chosen_weights, select_weights
from awda.train.synthetic import write_dataset


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    data = write_dataset(tmp_path_factory.mktemp("data"), size=24)
    over = [f"data.root={data}", "ema=0.8", "steps=4", "ckpt_every=4", "val_every=1000"]
    run_dir = tmp_path_factory.mktemp("run")
    train(load_config("quick", over).resolved(), run_dir)
    return run_dir


def _scorer(successes: dict[str, int], seen: list) -> object:
    def score(models: dict[str, Path]) -> dict[str, int]:
        seen.append({w: model_settings(m)[0] for w, m in models.items()})
        return successes

    return score


def test_the_weights_with_more_successes_are_exported(run: Path, tmp_path: Path) -> None:
    seen: list = []
    sel = select_weights(run, _scorer({"ema": 3, "raw": 5}, seen), episodes=10)
    assert sel["weights"] == "raw" and sel["step"] == 4
    ids = seen[0]
    assert ids["raw"] == ids["ema"] + "-raw"  # two models, told apart in the episodes
    assert json.loads((run / SELECTION).read_text())["successes"] == {"ema": 3, "raw": 5}
    assert chosen_weights(run, 4) == "raw"
    export_run(run, tmp_path / "m.onnx")  # "auto" follows the choice
    assert model_settings(tmp_path / "m.onnx")[0] == ids["raw"]
    text = write_report(run, pairs=2, out=tmp_path / "r.md").read_text()
    assert "(step 4, raw weights)" in text
    assert "weights: raw, chosen by closed-loop successes" in text
    assert "(ema 3, raw 5 of 10 episodes each)" in text


def test_a_tie_keeps_the_average(run: Path) -> None:
    assert select_weights(run, _scorer({"ema": 4, "raw": 4}, []), episodes=10)["weights"] == "ema"
    assert chosen_weights(run, 4) == "ema"


@pytest.mark.parametrize("text", ['{"step": 3, "weights": "raw"}', "{not json", '["raw"]'])
def test_a_stale_or_broken_record_is_ignored(run: Path, tmp_path: Path, text: str) -> None:
    copy = tmp_path / "run"
    copy.mkdir()
    (copy / SELECTION).write_text(text)
    assert chosen_weights(copy, 4) == "auto"


def test_the_choice_is_not_part_of_the_run() -> None:
    """Choosing after training leaves the run resumable with any choice settings."""
    a = load_config("cpu").resume_key()
    assert a == load_config("cpu", ["select_episodes=0", "select_seed=5"]).resume_key()
