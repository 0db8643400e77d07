"""Shared fixtures: the source tree's scenarios, and the paper's scenarios run once per session."""

from pathlib import Path

import pytest

from wristdrake.scenarios import catalog
from wristdrake.scenarios import scenario as scen
from wristdrake.simulation import runner as simulation

_EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@pytest.fixture(scope="session")
def examples():
    """The source tree's ``examples/`` folder (a ``Path``)."""
    return _EXAMPLES


@pytest.fixture(scope="session")
def run_example():
    """run_example("basic_coordinated") -> RunLog of the shipped scenario of that name
    (examples/basic_coordinated.yaml; dead_band_1e-3: of examples/dead_band.yaml; cached)."""
    cache = {}

    def run(name):
        if name not in cache:
            cache[name] = simulation.simulate(scen.load_scenario(catalog.scenario_path(name)))
        return cache[name]

    return run
