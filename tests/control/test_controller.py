"""WristRateController as a Drake system: ports, update, validation."""

import math

import numpy as np
import pytest

import wristdrake.control.controller as mut
from wristdrake.control import resolved_rate


def update(system, twist, q, context=None):
    context = context or system.CreateDefaultContext()
    system.GetInputPort("commanded_twist").FixValue(context, twist)
    system.GetInputPort("joint_positions").FixValue(context, q)
    state = system.EvalUniquePeriodicDiscreteUpdate(context)
    context.SetDiscreteState(state)
    return context


def test_ports_and_first_update_of_the_basic_maneuver():
    system = mut.WristRateController(method="resolved_rate")
    assert [system.get_input_port(i).get_name() for i in range(2)] == [
        "commanded_twist",
        "joint_positions",
    ]
    assert [system.get_output_port(i).get_name() for i in range(5)] == [
        "joint_rates",
        "mode",
        "scale",
        "status",
        "fault",
    ]
    context = update(system, [0.5, 0, 0, 0, 0, 0], np.zeros(6))
    # Eqs. 4-6 with eta = 1e-5: theta4_dot = -0.5 / 1e-5, scaled (eq. 13) to the 0.5 rad/s
    # limit: G = 1e-5; theta6_dot = -theta4_dot.
    np.testing.assert_allclose(
        system.GetOutputPort("joint_rates").Eval(context), [0, 0, 0, -0.5, 0, 0.5]
    )
    np.testing.assert_allclose(system.GetOutputPort("scale").Eval(context), [1e-5])
    assert system.GetOutputPort("mode").Eval(context)[0] == resolved_rate.MODE_RESOLVED_RATE
    assert int(system.GetOutputPort("status").Eval(context)[0]) & resolved_rate.STATUS_DEAD_BAND


def test_coordinated_mode_is_reported():
    system = mut.WristRateController(method="coordinated")
    context = update(system, [0.5, 0, 0, 0, 0, 0], np.zeros(6))
    assert system.GetOutputPort("mode").Eval(context)[0] == resolved_rate.MODE_COORDINATED
    np.testing.assert_allclose(
        system.GetOutputPort("joint_rates").Eval(context), [0, 0, 0, -0.5, 0, 0.5]
    )


def test_outputs_hold_between_updates():
    # The rates are discrete state: changing the inputs without an update changes nothing.
    system = mut.WristRateController(method="resolved_rate")
    context = update(system, [0.0, 0.2, 0, 0, 0, 0], np.radians([0, 20, 40, 0, 30, 0]))
    before = system.GetOutputPort("joint_rates").Eval(context).copy()
    system.GetInputPort("commanded_twist").FixValue(context, [0.0, -0.4, 0, 0, 0, 0])
    np.testing.assert_array_equal(system.GetOutputPort("joint_rates").Eval(context), before)


def test_period_sets_the_update_event():
    system = mut.WristRateController(period=0.001)
    attr = system.GetUniquePeriodicDiscreteUpdateAttribute()
    assert attr.period_sec() == 0.001 and attr.offset_sec() == 0.0


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(method="pinv"), "method"),
        (dict(dead_band=0.0), "dead_band"),
        (dict(dead_band=1.0), "dead_band"),
        (dict(dead_band=float("nan")), "dead_band"),
        (dict(coordination_band=-1e-4), "coordination_band"),
        (dict(rate_limits=(0.5,) * 5), "rate_limits"),
        (dict(rate_limits=(0.5, 0.5, 0.0, 0.5, 0.5, 0.5)), r"rate_limits\[2\]"),
        (dict(rate_limits=(0.5, 0.5, -1, 0.5, 0.5, 0.5)), r"rate_limits\[2\]"),
        (dict(period=0.0), "period"),
        (dict(period=-0.1), "period"),
        (dict(integrator="rk4"), "integrator"),
        (dict(position_lower=(0,) * 6, position_upper=(0,) * 6), "joint 1"),
        (dict(arm_singular_threshold=0), "arm_singular_threshold"),
    ],
)
def test_bad_parameters_are_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        mut.WristRateController(**kwargs)


def test_config_defaults_are_the_papers():
    c = mut.ControllerConfig()
    assert c.dead_band == 1e-5
    assert c.coordination_band == pytest.approx(math.radians(0.01))
    assert c.rate_limits == (0.5,) * 6
    assert c.period == 1 / 32


def test_memory_is_named_state_groups():
    # The predictor's books are three discrete state groups (resolved_rate.StepMemory):
    # after the basic maneuver's first AB2 step they hold solve_step's memory (the
    # independent reference): clean rates 0, the whole coordinated rate pending
    # ([0, 0, 0, -0.5, 0, 0.5] rad/s, resolved_rate._coordinated's books), started.
    system = mut.WristRateController(method="coordinated", integrator="ab2")
    context = update(system, [0.5, 0, 0, 0, 0, 0], np.zeros(6))
    memory = system.get_memory(context)
    ref = resolved_rate.solve_step(
        np.zeros(6),
        np.array([0.5, 0, 0, 0, 0, 0]),
        system.step_parameters(context),
        resolved_rate.StepMemory(),
    )
    np.testing.assert_array_equal(memory.clean_rates, ref.memory.clean_rates)
    np.testing.assert_array_equal(memory.pending, [0, 0, 0, -0.5, 0, 0.5])
    assert memory.started is True and ref.memory.started is True
    for name, size in mut.MEMORY_GROUPS:
        index = system.memory_state(name)
        assert context.get_discrete_state(index).size() == size, name
    np.testing.assert_array_equal(
        context.get_discrete_state(system.memory_state("pending")).value(), ref.memory.pending
    )
    with pytest.raises(ValueError, match="no memory group 'history'"):
        system.memory_state("history")


def test_set_memory_is_read_by_the_next_update():
    # A memory written into the context is the one the next update uses: the same
    # result as solve_step with that memory (AB2 books of a running resolved-rate move).
    system = mut.WristRateController(method="resolved_rate", integrator="ab2")
    q = np.radians([0, 20, 40, 10, 30, 0])
    twist = np.array([0.0, 0.2, 0.1, 0, 0, 0])
    memory = resolved_rate.StepMemory(
        clean_rates=np.full(6, 0.1), pending=np.zeros(6), started=True
    )
    context = system.CreateDefaultContext()
    system.set_memory(context, memory)
    update(system, twist, q, context)
    ref = resolved_rate.solve_step(q, twist, system.step_parameters(context), memory)
    np.testing.assert_allclose(
        system.GetOutputPort("joint_rates").Eval(context), ref.rates, rtol=1e-12, atol=1e-12
    )
    np.testing.assert_allclose(
        system.get_memory(context).clean_rates, ref.memory.clean_rates, rtol=1e-12, atol=1e-12
    )


def test_reset_takes_the_default_context_state():
    system = mut.WristRateController(method="coordinated", integrator="ab2")
    context = update(system, [0.5, 0, 0, 0, 0, 0], np.zeros(6))
    assert system.get_memory(context).started
    system.reset(context)
    default = system.CreateDefaultContext()
    for i in range(default.num_discrete_state_groups()):
        np.testing.assert_array_equal(
            context.get_discrete_state(i).value(), default.get_discrete_state(i).value()
        )
    assert system.GetOutputPort("scale").Eval(context)[0] == 1.0  # the declared default
    assert not system.get_memory(context).started


def test_update_timer_records_each_update_and_changes_nothing():
    # The timer is given the wall time of every update and nothing else; the outputs are
    # those of an untimed controller (paper, basic maneuver's first step at the singular
    # zero pose: the coordinated movement counter-rotates joints 4 and 6).
    timed, plain = mut.WristRateController(), mut.WristRateController()
    times = []
    timed.set_update_timer(times.append)
    ctx_timed = update(timed, [0.5, 0, 0, 0, 0, 0], np.zeros(6))
    ctx_plain = update(plain, [0.5, 0, 0, 0, 0, 0], np.zeros(6))
    assert len(times) == 1 and 0.0 < times[0] < 1.0  # s
    np.testing.assert_allclose(
        timed.GetOutputPort("joint_rates").Eval(ctx_timed), [0, 0, 0, -0.5, 0, 0.5], atol=1e-12
    )
    for name in ("joint_rates", "mode", "scale", "status", "fault"):
        np.testing.assert_array_equal(
            timed.GetOutputPort(name).Eval(ctx_timed),
            plain.GetOutputPort(name).Eval(ctx_plain),
            err_msg=name,
        )
    ctx_timed.SetTime(1.0)  # a new time: the update is computed again, not cached
    update(timed, [0.5, 0, 0, 0, 0, 0], np.zeros(6), ctx_timed)
    assert len(times) == 2
    timed.set_update_timer(None)
    ctx_timed.SetTime(2.0)
    update(timed, [0.5, 0, 0, 0, 0, 0], np.zeros(6), ctx_timed)
    assert len(times) == 2
