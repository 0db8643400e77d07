"""Teleop and compare parse the model once and check the scenario once per build
(counters on the functions themselves: tests/resolve_counts.py)."""

import pytest
from resolve_counts import count_resolves

from wristdrake.apps import compare, teleop
from wristdrake.scenarios import scenario as scen
from wristdrake.viz import visualization


@pytest.fixture
def basic(examples):
    return scen.load_scenario(examples / "basic_coordinated.yaml")


def test_teleop_parses_the_model_once_and_checks_once(basic, monkeypatch):
    meshcat = visualization.start_meshcat()
    try:
        n = count_resolves(monkeypatch)
        built = teleop.make_teleop(basic, meshcat, method="resolved_rate")
        assert (n["parses"], n["checks"]) == (1, 1), n
        # The resolved limits are the file's (rate_limits 0.5 rad/s).
        assert built.station.setup.config.rate_limits == (0.5,) * 6
    finally:
        meshcat.DeleteAddedControls()


@pytest.mark.parametrize("controller", ["coordinated", "resolved_rate"])
def test_a_compare_run_parses_the_model_once_and_checks_once(basic, monkeypatch, controller):
    n = count_resolves(monkeypatch)
    log, metrics, times = compare.run_pair(controller, basic)
    assert (n["parses"], n["checks"]) == (1, 1), n
    # The run's config: one; the analysis reads the log's limits into one of its own.
    assert n["configs"] == 2, n
    assert log.scenario.controller.method == controller
    assert basic.controller.method == "coordinated"  # the caller's scenario is not changed
    assert len(times) == len(log.t)
