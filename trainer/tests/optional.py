"""Optional dependencies of some tests. Under CI (CI=true, as CI services and `.ci/run`
set it) what a test needs must be there: a missing or broken install fails the test;
locally it skips it, with the import error as the reason (conftest.py turns any other
skip into a failure under CI too)."""

from __future__ import annotations

import importlib
import os

import pytest

CI = os.environ.get("CI", "").strip().lower() in ("1", "true", "yes")

# What awda.families.pick_place.scene imports: robosuite is installed without its dependencies
# (make setup), so `import robosuite` alone does not prove that these import.
ROBOSUITE = (
    "robosuite",
    "robosuite.controllers",
    "robosuite.environments.manipulation.pick_place",
    "robosuite.utils.placement_samplers",
)


def needs(*modules: str) -> None:
    """Import `modules`; under CI an import error propagates, else the test (or module)
    is skipped."""
    for name in modules:
        try:
            importlib.import_module(name)
        except ImportError as e:
            if CI:
                raise
            pytest.skip(f"{name} does not import: {e}", allow_module_level=True)


def needs_robosuite() -> None:
    needs(*ROBOSUITE)
