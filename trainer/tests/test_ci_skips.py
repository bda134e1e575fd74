"""Under CI=true a skip fails the run (conftest.py); locally it stays a skip."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest_plugins = ["pytester"]

HERE = Path(__file__).parent
SKIPPING = {
    "test_marked": "import pytest\n\n@pytest.mark.skipif(True, reason='x')\ndef test_a():\n"
    "    pass\n",
    "test_called": "import pytest\n\ndef test_b():\n    pytest.skip('no binary')\n",
    "test_module": "from optional import needs\n\nneeds('no_such_module_xyz')\n\n"
    "def test_c():\n    pass\n",
    "test_importorskip": "import pytest\n\npytest.importorskip('no_such_module_xyz')\n\n"
    "def test_d():\n    pass\n",
}


@pytest.fixture()
def suite(pytester: pytest.Pytester) -> pytest.Pytester:
    pytester.makeconftest((HERE / "conftest.py").read_text())
    pytester.makepyfile(optional=(HERE / "optional.py").read_text(), **SKIPPING)
    return pytester


def test_skips_fail_under_ci(suite: pytest.Pytester, monkeypatch) -> None:
    monkeypatch.setenv("CI", "true")
    result = suite.runpytest_subprocess("-p", "no:cacheprovider", "--continue-on-collection-errors")
    result.assert_outcomes(failed=1, errors=3, skipped=0)  # setup and collection: errors
    result.stdout.fnmatch_lines(["*skipped under CI=true*no binary*"])
    result.stdout.fnmatch_lines(["*no_such_module_xyz*"])


def test_skips_stay_skips_locally(suite: pytest.Pytester, monkeypatch) -> None:
    monkeypatch.delenv("CI", raising=False)
    result = suite.runpytest_subprocess("-p", "no:cacheprovider")
    result.assert_outcomes(skipped=4)
