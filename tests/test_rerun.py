"""The lean simulation diagram and runs without rebuilding it.

- Every shipped scenario's RunLog is bitwise the one recorded before the diagram
  became lean (a TrajectorySource for the command, one log sink, the tip from the
  logged angles): ``tests/data/runlog_digests.json`` holds the SHA-256 of each
  field's float64 bytes, recorded with the seven-sink, TwistSchedule layout.
- The command trajectory is TwistSchedule.twist_at at every time, breaks included.
- ``simulation.run`` on a built simulation gives a fresh build's RunLog to the bit,
  after runs that ended at a joint limit, blocked, or with a poisoned context.
"""

import copy
import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.primitives import TrajectorySource, VectorLogSink

import wristdrake.simulation as mut
from wristdrake import fast, systems
from wristdrake import scenario as scen

ROOT = Path(__file__).resolve().parents[1]
DIGESTS = json.loads((Path(__file__).parent / "data" / "runlog_digests.json").read_text())
FIELDS = ("t", "q", "v", "tip", "mode", "scale", "status", "fault", "qd", "u")
# The drake the digests were recorded with (the kinematic runs match on every version).
RECORDED_DRAKE = "1.51.1"


def _drake_version():
    from importlib.metadata import version

    return version("drake")


def digest(log):
    out = {}
    for f in FIELDS:
        a = getattr(log, f)
        if a is not None:
            out[f] = hashlib.sha256(np.ascontiguousarray(a, dtype=float).tobytes()).hexdigest()
    return out


def assert_same_log(a, b):
    for f in FIELDS:
        x, y = getattr(a, f), getattr(b, f)
        if x is None:
            assert y is None, f
            continue
        np.testing.assert_array_equal(x, y, err_msg=f)
    np.testing.assert_array_equal(a.rate_limits, b.rate_limits)
    np.testing.assert_array_equal(a.lower, b.lower)
    np.testing.assert_array_equal(a.upper, b.upper)
    assert a.scenario == b.scenario


def load(relative):
    return scen.load_scenario(ROOT / relative)


@pytest.mark.parametrize("key", sorted(DIGESTS))
def test_every_shipped_run_is_bitwise_the_recorded_one(key, monkeypatch):
    # Source: the digests recorded from the diagram before it became lean, with
    # the pure-Python step (the compiled one agrees to rounding: tests/test_fast.py).
    monkeypatch.setattr(fast, "AVAILABLE", False)
    dynamic = key.startswith("dynamic:")
    if dynamic and _drake_version() != RECORDED_DRAKE:
        pytest.skip(
            f"the dynamic plant's digests are drake {RECORDED_DRAKE}'s; drake "
            f"{_drake_version()}'s contact solver rounds differently"
        )
    s = load(key.split(":", 1)[1] if dynamic else key)
    if dynamic:
        s.plant = scen.PlantScenario(type="dynamic")
    assert digest(mut.simulate(s)) == DIGESTS[key]


def test_the_diagram_has_one_sink_and_a_cxx_command():
    sim = mut.make_simulation(load("examples/basic_coordinated.yaml"))
    sinks = [sys for sys in sim.diagram.GetSystems() if isinstance(sys, VectorLogSink)]
    assert len(sinks) == 1 and sinks[0] is sim.logger
    assert isinstance(sim.command, TrajectorySource)
    assert not any(isinstance(sys, systems.TwistSchedule) for sys in sim.diagram.GetSystems())
    # q 6, rates 6, mode, scale, status, fault: 16 columns.
    assert sim.logger.get_input_port().size() == 16


def test_schedule_trajectory_is_twist_at_everywhere():
    # Source: TwistSchedule.twist_at (searchsorted side="right"), the reference.
    rng = np.random.default_rng(7)
    starts = [0.0, 0.5, 0.5, 1.25, math.nextafter(1.25, 2.0), 3.0, 1e6]
    segments = [(t, rng.normal(size=6)) for t in starts]
    reference = systems.TwistSchedule(segments)
    trajectory = systems.schedule_trajectory(segments)
    times = (
        list(starts)
        + [math.nextafter(t, -math.inf) for t in starts]
        + [math.nextafter(t, math.inf) for t in starts]
        + list(rng.uniform(-1, 5, 200))
        + [-1e9, 1e12]
    )
    for t in times:
        np.testing.assert_array_equal(
            trajectory.value(t).ravel(), reference.twist_at(t), err_msg=f"t = {t!r}"
        )


def test_schedule_trajectory_rejects_bad_starts():
    with pytest.raises(ValueError, match="must not decrease"):
        systems.schedule_trajectory([(1.0, np.zeros(6)), (0.5, np.zeros(6))])
    with pytest.raises(ValueError, match="finite"):
        systems.schedule_trajectory([(math.nan, np.zeros(6))])


def test_rerun_equals_fresh_build_after_a_limit_stop():
    # theta4_limit_coordinated ends with joint 4 on its limit (status at_limit).
    s = load("examples/theta4_limit_coordinated.yaml")
    sim = mut.make_simulation(s)
    first = mut.run(sim)
    assert int(first.status[-1]) & 64  # at_limit: the run really ended on a limit
    assert_same_log(first, mut.simulate(s))
    s2 = copy.deepcopy(s)
    s2.initial_positions_deg = [10.0, 20.0, 30.0, 40.0, 0.001, 60.0]
    s2.command = [
        scen.CommandSegment(start=0.0, twist=[0.1, 0.4, 0.0, 0.0, 0.05, 0.0]),
        scen.CommandSegment(start=1.0, twist=[0.0, 0.0, 0.3, 0.02, 0.0, 0.0]),
    ]
    s2.controller.dead_band = 1e-3
    s2.controller.method = "resolved_rate"
    s2.controller.limit_aware = True
    s2.duration = 3.0
    second = mut.run(sim, s2)
    assert_same_log(second, mut.simulate(s2))
    assert_same_log(mut.run(sim, s), first)


def test_rerun_keywords_equal_the_scenario_form():
    s = load("examples/basic_coordinated.yaml")
    sim = mut.make_simulation(s)
    q0 = np.radians([5.0, 10.0, 20.0, 30.0, 0.0, -40.0])
    segments = [(0.0, [0.5, 0.2, 0.0, 0.0, 0.0, 0.0])]
    controller = dataclasses_replace(s.controller, coordination_band_deg=0.5, rate_limits=[0.4] * 6)
    log = mut.run(sim, initial_positions=q0, segments=segments, controller=controller, duration=2.0)
    s2 = copy.deepcopy(s)
    s2.initial_positions_deg = [math.degrees(x) for x in q0]
    s2.command = [scen.CommandSegment(start=0.0, twist=[0.5, 0.2, 0.0, 0.0, 0.0, 0.0])]
    s2.controller = controller
    s2.duration = 2.0
    assert_same_log(log, mut.simulate(s2))
    np.testing.assert_array_equal(log.rate_limits, [0.4] * 6)
    assert np.max(np.abs(log.v)) <= 0.4


def dataclasses_replace(obj, **changes):
    import dataclasses

    return dataclasses.replace(obj, **changes)


def test_rerun_resets_a_poisoned_context():
    # Whatever the last run left (a fault, NaN rates, memory, a joint on its limit,
    # a late time), the next run starts from the defaults.
    s = load("examples/compare/lost_axis.yaml")
    sim = mut.make_simulation(s)
    mut.run(sim)
    context = sim._simulator.get_mutable_context()
    c = sim.controller.GetMyMutableContextFromRoot(context)
    for i in range(c.num_discrete_state_groups()):
        n = c.get_discrete_state(i).size()
        c.SetDiscreteState(i, np.full(n, np.nan if i == 0 else 3.0))
    sim.integrator.set_positions(sim.integrator.GetMyMutableContextFromRoot(context), sim.upper)
    assert_same_log(mut.run(sim), mut.simulate(s))


def test_rerun_after_a_blocked_run():
    # Joint 6 at its upper limit and joint 4 at its lower: no coordination target
    # fits, the controller holds (status blocked) every step.
    s = load("examples/basic_coordinated.yaml")
    sim = mut.make_simulation(s)
    blocked = copy.deepcopy(s)
    blocked.initial_positions_deg = [0.0, 0.0, 0.0, -270.0, 0.0, 270.0]
    blocked.command = [scen.CommandSegment(start=0.0, twist=[0.3, 0.3, 0.0, 0.0, 0.0, 0.0])]
    log = mut.run(sim, blocked)
    assert_same_log(log, mut.simulate(blocked))
    assert_same_log(mut.run(sim, s), mut.simulate(s))


def test_rerun_on_the_dynamic_arm():
    s = load("examples/basic_coordinated.yaml")
    s.plant = scen.PlantScenario(type="dynamic")
    s.duration = 1.0
    sim = mut.make_simulation(s)
    mut.run(sim)
    s2 = copy.deepcopy(s)
    s2.initial_positions_deg = [0.0, 10.0, 20.0, 0.0, 5.0, 0.0]
    assert_same_log(mut.run(sim, s2), mut.simulate(s2))


@pytest.mark.parametrize(
    "change, match",
    [
        (lambda s: setattr(s, "integrator", "euler"), "integrator differs"),
        (lambda s: setattr(s, "model", "package://wristdrake/abb_irb2400.urdf"), "model differs"),
        (lambda s: setattr(s.controller, "period", 0.01), "controller.period"),
        (
            lambda s: setattr(s, "initial_positions_deg", [0, 0, 0, 0, 200.0, 0]),
            r"initial_positions_deg\[4\]",
        ),
        (lambda s: setattr(s, "duration", -1.0), "duration"),
    ],
)
def test_rerun_rejects_what_needs_a_rebuild_or_does_not_fit(change, match):
    s = load("examples/basic_coordinated.yaml")
    sim = mut.make_simulation(s)
    bad = copy.deepcopy(s)
    change(bad)
    with pytest.raises(scen.ScenarioError, match=match):
        mut.run(sim, bad)


def test_rerun_rejects_bad_keyword_values():
    sim = mut.make_simulation(load("examples/basic_coordinated.yaml"))
    with pytest.raises(scen.ScenarioError, match="initial_positions"):
        mut.run(sim, initial_positions=[0.0] * 5)
    with pytest.raises(scen.ScenarioError, match="initial_positions"):
        mut.run(sim, initial_positions=[0.0, 0.0, 0.0, 0.0, math.nan, 0.0])
    with pytest.raises(scen.ScenarioError, match="command"):
        mut.run(sim, segments=[(0.0, [0.0, 0.0, 0.0, 0.0, math.inf, 0.0])])
    with pytest.raises(ValueError, match="scenario must be a Scenario, got 'x'"):
        mut.run(sim, "x")  # (was a TypeError from dataclasses.replace)


@pytest.mark.parametrize(
    "change",
    [
        lambda s: setattr(s, "integrator", "euler"),
        lambda s: setattr(s, "position_limits_deg", {"4": [-132.0, 132.0]}),
        lambda s: setattr(s, "model", "package://wristdrake/abb_irb2400.urdf"),
    ],
)
def test_a_scenario_changed_in_place_after_the_build_is_checked(change):
    # The simulation keeps its own copy of the scenario it was built from, so the very
    # object passed to make_simulation, changed in place, is a new scenario for run()
    # to check (before, it compared the object with itself and ran the old diagram
    # with the new controller limits or integrator: a silent wrong motion).
    s = load("examples/theta4_limit_resolved_rate.yaml")
    sim = mut.make_simulation(s)
    change(s)
    with pytest.raises(scen.ScenarioError, match="differs from the built simulation"):
        mut.run(sim, s)


def test_a_rerun_keeps_its_own_copy_of_the_scenario():
    s = load("examples/basic_coordinated.yaml")
    sim = mut.make_simulation(s)
    other = copy.deepcopy(s)
    other.initial_positions_deg = [0.0, 30.0, 60.0, 0.0, 10.0, 0.0]
    mut.run(sim, other)
    other.initial_positions_deg[4] = 50.0  # the caller's object, after the run
    assert sim.scenario.initial_positions_deg[4] == 10.0
