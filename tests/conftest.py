"""Shared fixtures: the paper's scenarios run once per test session."""

from pathlib import Path

import pytest

from wristdrake import examples_index, simulation
from wristdrake import scenario as scen

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@pytest.fixture(scope="session")
def run_example():
    """run_example("basic_coordinated") -> RunLog of the shipped scenario of that name
    (examples/basic_coordinated.yaml; dead_band_1e-3: of examples/dead_band.yaml; cached)."""
    cache = {}

    def run(name):
        if name not in cache:
            cache[name] = simulation.simulate(
                scen.load_scenario(examples_index.scenario_path(name))
            )
        return cache[name]

    return run
