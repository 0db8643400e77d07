"""Resolve once: a model parsed once per build, a scenario checked once per load and once
per run, one ControllerConfig per run, one copy of the limits in a frozen Simulation.

Counts are read with counters on the functions themselves (tests/resolve_counts.py); the
limits are compared with an independent parse (:func:`wristdrake.station.resolve_arm`,
a new plant) and with the file's own numbers.
"""

import dataclasses
import math

import numpy as np
import pytest
from resolve_counts import count_resolves, zero

from wristdrake.scenarios import scenario as scen
from wristdrake.simulation import runner as mut
from wristdrake.station import station as st


@pytest.fixture
def basic(examples):
    return scen.load_scenario(examples / "basic_coordinated.yaml")


def test_a_simulate_checks_once_builds_one_config_and_parses_once(basic, monkeypatch):
    n = count_resolves(monkeypatch)
    log = mut.simulate(basic)
    assert n == {"checks": 1, "configs": 1, "parses": 1}, n
    assert len(log.t) == mut.num_steps(basic) + 1


def test_a_load_checks_once_and_builds_no_config(examples, monkeypatch):
    n = count_resolves(monkeypatch)
    scen.load_scenario(examples / "basic_coordinated.yaml")
    assert n == {"checks": 1, "configs": 0, "parses": 0}, n


def test_a_rerun_checks_once_builds_one_config_and_parses_nothing(basic, monkeypatch):
    n = count_resolves(monkeypatch)
    sim = mut.make_simulation(basic)
    zero(n)
    changed = dataclasses.replace(
        basic, controller=dataclasses.replace(basic.controller, rate_limits=[0.4] * 6)
    )
    log = mut.run(sim, changed)
    assert n == {"checks": 1, "configs": 1, "parses": 0}, n
    # One copy of the limits: the simulation, its log and its resolved setup agree, and
    # they are the file's numbers (the rerun's 0.4 rad/s, the station's position limits).
    np.testing.assert_array_equal(sim.rate_limits, [0.4] * 6)
    np.testing.assert_array_equal(log.rate_limits, sim.rate_limits)
    np.testing.assert_array_equal(sim.setup.config.rate_limits, sim.rate_limits)
    np.testing.assert_array_equal(sim.lower, sim.station.setup.lower)
    assert sim.scenario.controller.rate_limits == [0.4] * 6


def test_simulation_and_station_are_frozen(basic):
    sim = mut.make_simulation(basic)
    for obj, name in (
        (sim, "rate_limits"),
        (sim, "lower"),
        (sim, "scenario"),
        (sim, "station"),
        (sim.station, "setup"),
        (sim.station, "initial_positions"),
    ):
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(obj, name, None)


def test_one_parsed_model_resolves_each_scenario_as_a_new_parse_does(basic, monkeypatch):
    n = count_resolves(monkeypatch)
    model = st.ArmModel.load(basic)
    assert n["parses"] == 1
    tighter = dataclasses.replace(basic, position_limits_deg={"5": [-80.0, 80.0]})
    slower = dataclasses.replace(
        basic, controller=dataclasses.replace(basic.controller, rate_limits=[0.3] * 6)
    )
    got = [model.resolve(s) for s in (basic, tighter, slower)]
    assert n["parses"] == 1, "resolving parsed the model again"
    assert got[1].lower[4] == pytest.approx(math.radians(-80.0), abs=1e-15)
    assert got[1].upper[4] == pytest.approx(math.radians(80.0), abs=1e-15)
    np.testing.assert_array_equal(got[2].rate_limits, [0.3] * 6)
    for s, setup in zip((basic, tighter, slower), got):
        fresh = st.resolve_arm(s)  # a new plant, parsed again
        for f in dataclasses.fields(fresh.config):
            if f.name != "arm":  # the fitted arm: its numbers below (arrays inside)
                assert getattr(setup.config, f.name) == getattr(fresh.config, f.name), f.name
        assert setup.kinematics.lengths == fresh.kinematics.lengths
        assert setup.kinematics.signs == fresh.kinematics.signs
        np.testing.assert_allclose(setup.kinematics.p_HT, fresh.kinematics.p_HT, atol=1e-15)
        assert setup.joint_names == fresh.joint_names


def test_a_parsed_model_refuses_a_scenario_of_another_model(basic, examples):
    model = st.ArmModel.load(basic)
    other = dataclasses.replace(basic, model=str(examples / "no_such_arm.urdf"))
    with pytest.raises(scen.ScenarioError, match="ArmModel.load"):
        model.resolve(other)


@pytest.mark.parametrize(
    "value, shown",
    [
        (None, "got None"),
        ("basic_coordinated.yaml", "got 'basic_coordinated.yaml' (str; load the file with"),
        ({"duration": 1.0}, "got {'duration': 1.0} (dict)"),
        (3, "got 3 (int)"),
        (list(range(100)), "got [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16"),
    ],
)
def test_a_parsed_model_names_what_it_was_given_instead_of_a_scenario(basic, value, shown):
    """Before: AttributeError ('NoneType' object has no attribute 'model')."""
    model = st.ArmModel.load(basic)
    calls = {
        "ArmModel.resolve": lambda: model.resolve(value),
        "ArmModel.load": lambda: st.ArmModel.load(value),
        "ArmModel.servo_gains": lambda: model.servo_gains(value),
        "ArmModel.servo_gains ": lambda: model.set_servo_gains(value),
        "ArmModel.load  ": lambda: st.resolve_arm(value),
        "make_station": lambda: st.make_station(value),
        "check_scenario": lambda: scen.check_scenario(value),
    }
    if value is not None:  # run(sim, scenario=None) reruns sim.scenario
        calls["run"] = lambda: mut.run(mut.make_simulation(basic), scenario=value)
    for where, call in calls.items():
        with pytest.raises(scen.ScenarioError) as raised:
            call()
        line = str(raised.value)
        assert line.startswith(f"{where.strip()}: scenario must be a Scenario, {shown}"), line
        assert "\n" not in line and len(line) < 200, line


@pytest.mark.parametrize(
    "field, value", [("dead_band", 1.5), ("period", -0.01), ("coordination_band_deg", -1.0)]
)
def test_the_check_without_a_config_names_a_bad_value_as_the_config_does(basic, field, value):
    # The scenario's check no longer builds a ControllerConfig: its message must still be
    # the one the config itself gives for that value.
    bad = dataclasses.replace(basic, controller=dataclasses.replace(basic.controller))
    setattr(bad.controller, field, value)
    with pytest.raises(scen.ScenarioError) as checked:
        scen.check_scenario(bad)
    with pytest.raises(scen.ScenarioError) as built:
        scen.controller_config(bad, lower=[-3.0] * 6, upper=[3.0] * 6, rate_limits=[1.0] * 6)
    assert str(checked.value) == str(built.value)
    assert field in str(checked.value)


def test_a_change_made_in_place_to_sim_scenario_is_checked_as_a_new_scenario():
    # Source: run()'s contract (a change that needs a rebuild is refused, named). The
    # Simulation is frozen but its scenario is a plain dataclass: editing it in place
    # must not run the built diagram under another integrator or plant, and a rerun
    # field changed in place (the duration) is honoured, as a new scenario's is.
    from wristdrake import scenarios as catalog
    from wristdrake import simulation as sim_module

    sim = sim_module.make_simulation(catalog.load_example("basic_coordinated"))
    sim.scenario.integrator = "euler"
    with pytest.raises(ValueError, match="integrator differs from the built"):
        sim_module.run(sim)
    sim.scenario.integrator = "ab2"
    sim.scenario.plant.type = "dynamic"
    with pytest.raises(ValueError, match="plant differs from the built"):
        sim_module.run(sim)
    sim.scenario.plant.type = "kinematic"
    sim.scenario.duration = 1.0
    log = sim_module.run(sim)
    assert len(log.t) == 33  # 1 s at 1/32 s: 32 steps and the start
