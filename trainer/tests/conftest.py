"""Suite-wide rules. Under CI (CI=true, as CI services and `.ci/run` set it) a skipped
test is a failed one: a missing optional dependency (robosuite), an unbuilt `awda-run` or
an unset variable must fail the run, not shrink it. Locally, skips stay skips."""

from __future__ import annotations

import pytest
from optional import CI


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
