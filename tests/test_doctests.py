"""The docstring examples of every module of the package run, and print what they say."""

import doctest
import importlib
import pkgutil

import pytest

import wristdrake

MODULES = sorted(
    m.name
    for m in pkgutil.walk_packages(wristdrake.__path__, "wristdrake.")
    if not m.name.startswith("wristdrake.examples.")
)
# Modules whose docstrings hold worked examples (checked below, so none goes unrun).
WITH_EXAMPLES = {
    "wristdrake.control.baselines",
    "wristdrake.analysis.borderlines",
    "wristdrake.scenarios.catalog",
    "wristdrake.arms.kinematics",
    "wristdrake.control.config",
    "wristdrake.control.resolved_rate",
    "wristdrake.scenarios.schedule",
    "wristdrake.control.status",
}


def _run(name):
    module = importlib.import_module(name)
    return doctest.testmod(
        module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE, report=False
    )


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_pass(name):
    result = _run(name)
    assert result.failed == 0, f"{name}: {result.failed} of {result.attempted} examples failed"


def test_the_worked_examples_are_found():
    assert WITH_EXAMPLES <= set(MODULES)
    for name in WITH_EXAMPLES:
        assert _run(name).attempted > 0, name
