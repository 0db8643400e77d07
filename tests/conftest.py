"""Shared fixtures: the source tree's scenarios, and the paper's scenarios run once per session."""

from pathlib import Path

import pytest

from wristdrake.scenarios import scenario as scen
from wristdrake.simulation import runner as simulation

_EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@pytest.fixture(scope="session")
def examples():
    """The source tree's ``examples/`` folder (a ``Path``)."""
    return _EXAMPLES


@pytest.fixture(scope="session")
def run_example(examples):
    """run_example("basic_coordinated") -> RunLog of examples/basic_coordinated.yaml (cached)."""
    cache = {}

    def run(name):
        if name not in cache:
            cache[name] = simulation.simulate(scen.load_scenario(examples / f"{name}.yaml"))
        return cache[name]

    return run
