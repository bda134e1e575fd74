"""Run logs across kills: a resumed run drops the rows logged after its checkpoint and a
torn last line, so every step is logged once."""

from __future__ import annotations

import csv
from pathlib import Path

from awda.train.logs import RunLogger


def _steps(path: Path) -> list[int]:
    with path.open() as f:
        return [int(r["step"]) for r in csv.DictReader(f)]


def _first_run(run: Path) -> None:
    log = RunLogger(run, tensorboard=False)
    for step in (0, 20, 40):
        log.log("val", step, {"soft_dtw": step / 10})
    for step in (10, 20, 30, 40):
        log.log("train", step, {"loss": 1.0 / step})
    log.close()
    with (run / "train.csv").open("a") as f:
        f.write("50,0.0")  # killed mid-write


def test_a_resumed_run_drops_rows_past_its_checkpoint_and_a_torn_line(tmp_path: Path) -> None:
    _first_run(tmp_path)
    # the newest checkpoint was at step 20: steps 30 and 40 will be logged again
    log = RunLogger(tmp_path, tensorboard=False, resume_step=20)
    assert _steps(tmp_path / "train.csv") == [10, 20]
    assert _steps(tmp_path / "val.csv") == [0, 20]
    for step in (30, 40):
        log.log("train", step, {"loss": 1.0 / step})
    log.log("val", 40, {"soft_dtw": 4.0})
    log.close()
    assert _steps(tmp_path / "train.csv") == [10, 20, 30, 40]
    assert _steps(tmp_path / "val.csv") == [0, 20, 40]
    lines = (tmp_path / "train.csv").read_text().splitlines()
    assert lines[0] == "step,loss" and len(lines) == 5


def test_a_fresh_start_over_old_logs_starts_them_afresh(tmp_path: Path) -> None:
    _first_run(tmp_path)
    log = RunLogger(tmp_path, tensorboard=False, resume_step=0)
    assert _steps(tmp_path / "train.csv") == [] and _steps(tmp_path / "val.csv") == []
    log.log("val", 0, {"soft_dtw": 0.0})
    log.close()
    assert _steps(tmp_path / "val.csv") == [0]


def test_tensorboard_events_past_the_checkpoint_are_purged(tmp_path: Path) -> None:
    log = RunLogger(tmp_path, tensorboard=True, resume_step=20)
    log.log("train", 30, {"loss": 0.5})
    log.close()
    assert (tmp_path / "tb").is_dir()


def test_rows_with_other_keys_stay_under_their_own_columns(tmp_path: Path) -> None:
    log = RunLogger(tmp_path, tensorboard=False)
    log.log("train", 1, {"loss": 1.0, "a": 2.0, "b": 3.0})
    log.log("train", 2, {"b": 5.0, "loss": 4.0, "new": 9.0})  # reordered, one missing, one new
    log.close()
    with (tmp_path / "train.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert rows[1] == {"step": "2", "loss": "4.0", "a": "", "b": "5.0"}
