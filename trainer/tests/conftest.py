"""Suite-wide rules. Under CI (CI=true, as CI services and `.ci/run` set it) a skipped
test is a failed one: a missing optional dependency (robosuite), an unbuilt `awda-run` or
an unset variable must fail the run, not shrink it. Locally, skips stay skips."""

from __future__ import annotations

import stat
import sys
from pathlib import Path

import pytest
from optional import CI

FAKE_RUNTIME = Path(__file__).with_name("eval_fake_runtime.py")


@pytest.fixture()
def fake_runtime(tmp_path: Path) -> str:
    """An executable standing in for awda-run (eval_fake_runtime.py; FAKE_FAULT picks a fault)."""
    exe = tmp_path / "awda-run-fake"
    exe.write_text(f'#!/bin/sh\nexec "{sys.executable}" "{FAKE_RUNTIME}" "$@"\n')
    exe.chmod(exe.stat().st_mode | stat.S_IXUSR)
    return str(exe)


def _fail_skip(report: pytest.TestReport | pytest.CollectReport) -> None:
    """Turn a skip report into a failure that says what was skipped and why."""
    reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else report.longrepr
    report.outcome = "failed"
    report.longrepr = f"skipped under CI=true (a CI run must not skip): {reason}"


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo):  # noqa: ANN201
    outcome = yield
    report = outcome.get_result()
    if CI and report.skipped and not hasattr(report, "wasxfail"):
        _fail_skip(report)


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector: pytest.Collector):  # noqa: ANN201
    outcome = yield
    report = outcome.get_result()
    if CI and report.skipped:
        _fail_skip(report)
