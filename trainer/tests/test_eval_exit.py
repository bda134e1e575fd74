"""Exit status of `awda eval` and `awda demo`: 0 when episodes ran to an outcome (a
failed task included), non-zero when an episode ended in a fault."""

from __future__ import annotations

from pathlib import Path

import pytest

from awda.cli import main
from awda.eval.cli import FAULT_EXIT
from awda.eval.results import is_fault, read_rows


def _eval(out: Path, runtime: str) -> int:
    argv = ["eval", "--oracle", "--tasks", "button-press", "--episodes", "1"]
    return main(
        argv + ["--max-steps", "20", "--no-pictures", "--runtime", runtime, "--out", str(out)]
    )


def test_a_failed_task_exits_zero(tmp_path, fake_runtime, monkeypatch) -> None:
    monkeypatch.setenv("FAKE_FAULT", "")
    assert _eval(tmp_path / "eval", fake_runtime) == 0
    (row,) = read_rows(tmp_path / "eval" / "episodes.jsonl")
    assert not row["success"] and row["failure"] and not is_fault(row["failure"]), row


@pytest.mark.parametrize("fault", ["kill:3", "garbage:3", "error:3"])
def test_a_runtime_fault_exits_non_zero(tmp_path, fake_runtime, monkeypatch, fault) -> None:
    monkeypatch.setenv("FAKE_FAULT", fault)
    assert _eval(tmp_path / "eval", fake_runtime) == FAULT_EXIT
    (row,) = read_rows(tmp_path / "eval" / "episodes.jsonl")
    assert is_fault(row["failure"]), row
    # resuming the same evaluation still reports the recorded fault
    monkeypatch.setenv("FAKE_FAULT", "")
    assert _eval(tmp_path / "eval", fake_runtime) == FAULT_EXIT


def test_a_runtime_that_exits_at_once_exits_non_zero(tmp_path, capsys) -> None:
    assert _eval(tmp_path / "eval", "/bin/false") == FAULT_EXIT
    assert "runtime_crash 1" in capsys.readouterr().err


def test_an_explicit_runtime_that_is_missing_is_not_replaced(tmp_path, capsys) -> None:
    """Refused with a message naming the path (status 2), never run with another binary."""
    from awda.eval.runtime_process import find_runtime

    with pytest.raises(FileNotFoundError, match="/nonexistent/awda-run"):
        find_runtime("/nonexistent/awda-run")
    assert _eval(tmp_path / "eval", "/nonexistent/awda-run") == 2
    assert "/nonexistent/awda-run" in capsys.readouterr().err
    assert not (tmp_path / "eval" / "episodes.jsonl").exists()


@pytest.mark.parametrize(
    "failure,status",
    [(None, 0), ("target_not_reached", 0), ("ran_out_of_steps", 0)]
    + [(f, FAULT_EXIT) for f in ("runtime_crash", "runtime_hang", "runtime_error", "bridge_error")],
)
def test_demo_exit_status(tmp_path, monkeypatch, failure, status) -> None:
    import awda.eval.demo as demo

    row = {"task": "button-press-v3", "variation": 0, "demo_seed": 1, "steps": 3}
    row |= {"success": failure is None, "failure": failure, "trace": [], "picture": "p.png"}
    seen = {}

    def fake_run_demo(model, task, out, seed=0, record=None, runtime=None):  # noqa: ANN001, ANN202
        seen["runtime"] = runtime
        return row

    monkeypatch.setattr(demo, "run_demo", fake_run_demo)
    assert main(["demo", "--runtime", "/bin/false", "--out", str(tmp_path)]) == status
    assert seen["runtime"] == "/bin/false"


@pytest.mark.parametrize(
    "reason,fault",
    [(None, False), ("target_not_reached", False), ("grasp_failed", False)]
    + [("object_dropped", False), ("ran_out_of_steps", False), ("bridge_error", True)]
    + [(f"runtime_{k}", True) for k in ("crash", "hang", "garbage", "error", "protocol")],
)
def test_fault_reasons(reason, fault) -> None:
    assert is_fault(reason) is fault
