"""The lean simulation diagram and runs without rebuilding it.

- Every shipped scenario's run gives the recorded numbers, on any machine (recorded
  from the lean diagram, whose runs were bitwise the older diagram's, seven sinks and
  a TwistSchedule command, on the machine that recorded those):
  ``tests/data/runlog_recorded.json`` holds, per run, the angles, rates and tip (and a
  dynamic arm's velocities and torques) at every 16th sample and the last, compared
  within :data:`RTOL` of each field's largest value, and the mode, fault and status at
  every sample, compared exactly. Not bit for bit: the last bits of numpy's
  vectorised math, OpenBLAS's kernels and the compiled step differ between CPUs and
  versions (measured: at most 1.7e-13 in rad/s, 8e-15 rad, 2e-12 N m). A last bit
  cannot turn this check into a failure: the same runs from initial angles changed by
  1e-12 of themselves (some 4,500 ulps, which keeps exact zeros zero as rounding does)
  pass it too (``test_the_recorded_comparison_survives_a_relative_perturbation``).
  Rewrite the file with ``python tests/simulation/test_rerun.py --record`` after a change that
  moves a run on purpose.
- The command trajectory is TwistSchedule.twist_at at every time, breaks included.
- ``simulation.run`` on a built simulation gives a fresh build's RunLog to the bit,
  after runs that ended at a joint limit, blocked, or with a poisoned context: one
  process, one machine, the same operations, so bitwise is the right check.
"""

import copy
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.primitives import TrajectorySource, VectorLogSink

import wristdrake.simulation.runner as mut
from wristdrake import kernel as fast
from wristdrake.scenarios import scenario as scen
from wristdrake.simulation import command as systems

ROOT = Path(__file__).resolve().parents[2]
RECORDED_PATH = Path(__file__).parents[1] / "data" / "runlog_recorded.json"
RECORDED = json.loads(RECORDED_PATH.read_text())
FIELDS = ("t", "q", "v", "tip", "mode", "scale", "status", "fault", "qd", "u")
# Compared as numbers (within RTOL of the field's largest |value|, at least 1 unit):
# 1e-9 is 5,000 x the largest difference measured between machines and 20 x the
# largest after the 1e-12 perturbation (5e-11 rad/s), and far below any change that
# matters (a micrometre, a microradian).
NUMBERS = ("t", "q", "v", "tip", "scale", "qd", "u")
RTOL = 1e-9
EVERY = 16  # the recorded samples: every 16th (half a second at 1/32 s) and the last
# The drake the dynamic runs were recorded with: another's discrete solver is another
# computation (the kinematic runs do not depend on drake's numerics).
RECORDED_DRAKE = "1.51.1"


def _drake_version():
    from importlib.metadata import version

    return version("drake")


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
    return scen.load_scenario(f"{ROOT / relative}")  # FILE#NAME: a named scenario of a file


def shipped_scenario(key):
    """The scenario of a recorded key ("dynamic:" first: on the dynamic arm)."""
    dynamic = key.startswith("dynamic:")
    s = load(key.split(":", 1)[1] if dynamic else key)
    if dynamic:
        s.plant = scen.PlantScenario(type="dynamic")
    return s


def summary(log):
    """What is recorded of a run: the numbers at the recorded samples, and the discrete
    outcome (the mode, fault and status at every sample)."""
    n = len(log.t)
    rows = sorted(set(range(0, n, EVERY)) | {n - 1})
    out = {"samples": n, "rows": rows}
    for f in NUMBERS:
        a = getattr(log, f)
        if a is not None:
            out[f] = np.asarray(a, dtype=float)[rows].tolist()
    out["mode"] = [int(x) for x in log.mode]
    out["fault"] = [int(x) for x in log.fault]
    out["status"] = [int(x) for x in log.status]
    return out


def assert_matches_recorded(got, recorded, where):
    assert got["samples"] == recorded["samples"], where
    assert got["rows"] == recorded["rows"], where
    assert sorted(k for k in got if k in NUMBERS) == sorted(k for k in recorded if k in NUMBERS)
    for f in NUMBERS:
        if f not in recorded:
            continue
        want = np.asarray(recorded[f])
        atol = RTOL * max(1.0, float(np.max(np.abs(want))))
        np.testing.assert_allclose(got[f], want, rtol=0, atol=atol, err_msg=f"{where}: {f}")
    for f in ("mode", "fault", "status"):
        assert got[f] == recorded[f], f"{where}: {f}"


def _simulate_recorded(key, monkeypatch, perturb=0.0):
    # The pure-Python step, as recorded (the compiled one agrees to rounding:
    # tests/control/test_kernel.py, and to RTOL here).
    monkeypatch.setattr(fast, "AVAILABLE", False)
    if key.startswith("dynamic:") and _drake_version() != RECORDED_DRAKE:
        pytest.skip(
            f"the dynamic plant's numbers are drake {RECORDED_DRAKE}'s; drake "
            f"{_drake_version()}'s discrete solver is another computation"
        )
    s = shipped_scenario(key)
    if perturb:
        signs = np.resize([1.0, -1.0], 6)
        s.initial_positions_deg = [
            x * (1.0 + perturb * sign) for x, sign in zip(s.initial_positions_deg, signs)
        ]
    return summary(mut.simulate(s))


@pytest.mark.parametrize("key", sorted(RECORDED))
def test_every_shipped_run_gives_the_recorded_numbers(key, monkeypatch):
    # Source: the recorded runs (the module's docstring).
    assert_matches_recorded(_simulate_recorded(key, monkeypatch), RECORDED[key], key)


@pytest.mark.parametrize("key", sorted(RECORDED))
def test_the_recorded_comparison_survives_a_relative_perturbation(key, monkeypatch):
    # What another machine's last bits would do, a few thousand times over: the
    # initial angles changed by +-1e-12 of themselves (exact zeros stay zero, as under
    # rounding). Were a compared quantity on a threshold's edge (a status bit decided
    # by rounding noise, as the dead-band bit of the combined twists' sixth step was
    # before the kernel and the reference took one branch), this would fail.
    got = _simulate_recorded(key, monkeypatch, perturb=1e-12)
    assert_matches_recorded(got, RECORDED[key], f"{key}, perturbed")


def record():
    """Rewrite RECORDED_PATH from this machine's runs (pure-Python step)."""
    fast.AVAILABLE = False
    keys = sorted(RECORDED)
    out = {key: summary(mut.simulate(shipped_scenario(key))) for key in keys}
    RECORDED_PATH.write_text(json.dumps(out, indent=None, separators=(",", ":")) + "\n")
    print(f"wrote {RECORDED_PATH} ({len(out)} runs)")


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
    context = sim.simulator.get_mutable_context()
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


if __name__ == "__main__":
    if sys.argv[1:] != ["--record"]:
        sys.exit("usage: python tests/simulation/test_rerun.py --record")
    record()


@pytest.mark.parametrize(
    "change, match",
    [
        (lambda s: setattr(s, "duration", 2.0), r"^duration is 2\.0 here but 8\.0"),
        (lambda s: setattr(s.controller, "period", 1 / 64), r"^controller\.period is 0\.015625"),
        (lambda s: setattr(s.controller, "method", "resolved_rate"), r"^controller\.method is"),
        (lambda s: setattr(s, "initial_positions_deg", [0, 0, 0, 0, 10, 0]), "initial_positions"),
        (lambda s: setattr(s.plant, "type", "dynamic"), r"^plant\.type is 'dynamic'"),
    ],
)
def test_simulate_refuses_a_simulation_built_for_another_scenario(change, match):
    # Before: simulate(s2, sim=built_for_s1) ran s1 silently (or, with another period,
    # died in "expected 514 log samples, got 257", naming no field).
    s1 = load("examples/basic_coordinated.yaml")
    sim = mut.make_simulation(s1)
    s2 = copy.deepcopy(s1)
    change(s2)
    with pytest.raises(scen.ScenarioError, match=match):
        mut.simulate(s2, sim=sim)
    # The scenario it was built for (an equal copy) still runs, as the fresh build does.
    assert_same_log(mut.simulate(copy.deepcopy(s1), sim=sim), mut.simulate(s1))
