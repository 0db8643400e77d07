"""The paper's second-order Adams-Bashforth predictor with the hard stop."""

import numpy as np
import pytest

import wristdrake.station.integrator as mut

LOWER = np.full(6, -1.0)
UPPER = np.full(6, 1.0)
H = 1 / 32


def test_ab2_formula_and_euler_first_step():
    q = np.zeros(6)
    v0 = np.array([0.1, 0.2, 0.3, -0.1, -0.2, -0.3])
    q1, hist = mut.integrate_step(q, v0, np.zeros(6), False, H, "ab2", LOWER, UPPER)
    np.testing.assert_allclose(q1, H * v0)  # first step: Euler
    v1 = 2 * v0
    q2, _ = mut.integrate_step(q1, v1, hist, True, H, "ab2", LOWER, UPPER)
    np.testing.assert_allclose(q2, q1 + H * (1.5 * v1 - 0.5 * v0))  # AB2 predictor
    q2e, _ = mut.integrate_step(q1, v1, hist, True, H, "euler", LOWER, UPPER)
    np.testing.assert_allclose(q2e, q1 + H * v1)


def test_hard_stop_clamps_and_stops_the_joint():
    q = np.array([0.99, 0, 0, 0, 0, -0.99])
    v = np.array([0.5, 0, 0, 0, 0, -0.5])
    q1, hist = mut.integrate_step(q, v, v, True, H, "ab2", LOWER, UPPER)
    assert q1[0] == 1.0 and q1[5] == -1.0
    assert hist[0] == 0.0 and hist[5] == 0.0  # motion stopped: no history carried on
    # Back inward from the limit it moves again (from a clean history: 1.5 h v).
    q2, _ = mut.integrate_step(q1, -v, hist, True, H, "ab2", LOWER, UPPER)
    np.testing.assert_allclose(q2[0], 1.0 - 1.5 * H * 0.5)


def test_zero_rate_holds_the_joint():
    # The predictor would move a joint back by h v_prev / 2 when its rate drops to zero;
    # a joint commanded exactly zero is held instead.
    q = np.full(6, 0.2)
    q1, hist = mut.integrate_step(q, np.zeros(6), np.full(6, 0.5), True, H, "ab2", LOWER, UPPER)
    np.testing.assert_array_equal(q1, q)
    np.testing.assert_array_equal(hist, np.zeros(6))


def test_non_finite_rates_hold_every_joint():
    q = np.full(6, 0.2)
    q1, _ = mut.integrate_step(
        q, [np.nan, 0, 0, 0, 0, 0.1], np.zeros(6), True, H, "ab2", LOWER, UPPER
    )
    np.testing.assert_array_equal(q1, q)


def test_system_validates_and_integrates():
    with pytest.raises(ValueError, match="initial_positions"):
        mut.JointRateIntegrator(
            period=H, scheme="ab2", lower=LOWER, upper=UPPER, initial_positions=[2, 0, 0, 0, 0, 0]
        )
    with pytest.raises(ValueError, match="integrator"):
        mut.JointRateIntegrator(
            period=H, scheme="rk4", lower=LOWER, upper=UPPER, initial_positions=np.zeros(6)
        )
    with pytest.raises(ValueError, match="period"):
        mut.JointRateIntegrator(
            period=0, scheme="ab2", lower=LOWER, upper=UPPER, initial_positions=np.zeros(6)
        )
    system = mut.JointRateIntegrator(
        period=H, scheme="ab2", lower=LOWER, upper=UPPER, initial_positions=np.zeros(6)
    )
    context = system.CreateDefaultContext()
    system.get_input_port().FixValue(context, np.full(6, 0.5))
    for _ in range(3):
        context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))
    # Euler, then AB2 with a constant rate: three steps of h * 0.5.
    np.testing.assert_allclose(system.get_output_port().Eval(context), np.full(6, 3 * H * 0.5))
    system.set_positions(context, np.full(6, 0.1))
    np.testing.assert_allclose(system.get_output_port().Eval(context), np.full(6, 0.1))


def test_named_state_and_set_positions_restarts_the_predictor():
    system = mut.JointRateIntegrator(
        period=H, scheme="ab2", lower=LOWER, upper=UPPER, initial_positions=np.zeros(6)
    )
    context = system.CreateDefaultContext()
    assert system.history(context)[1] is False  # the default: not started
    system.get_input_port().FixValue(context, np.full(6, 0.5))
    for _ in range(2):
        context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))
    history, started = system.history(context)
    np.testing.assert_array_equal(history, np.full(6, 0.5))
    assert started is True
    np.testing.assert_array_equal(context.get_discrete_state(system.history_state).value(), history)
    system.set_positions(context, np.full(6, 0.1))
    history, started = system.history(context)
    np.testing.assert_array_equal(history, np.zeros(6))  # the default context's
    assert started is False
    context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))
    # Restarted: the first step is Euler, q = 0.1 + h v (AB2 would add 1.5 h v).
    np.testing.assert_array_equal(
        context.get_discrete_state(system.positions_state).value(), np.full(6, 0.1 + H * 0.5)
    )
    assert context.get_discrete_state(system.started_state).value()[0] == 1.0


def test_set_positions_refuses_q_outside_the_limits_as_the_constructor_does():
    # Before, set_positions clamped q to the limits: the run started from another pose
    # than the one asked for, silently.
    system = mut.JointRateIntegrator(
        period=H, scheme="ab2", lower=LOWER, upper=UPPER, initial_positions=np.zeros(6)
    )
    context = system.CreateDefaultContext()
    system.set_positions(context, np.full(6, 0.3))
    with pytest.raises(
        ValueError, match=r"^q\[0\] = 2.0 rad is outside the limits \[-1.0, 1.0\] of joint 1$"
    ):
        system.set_positions(context, [2.0, 0, 0, 0, 0, 0])
    with pytest.raises(ValueError, match=r"^q\[5\] = -1.5 rad is outside"):
        system.set_positions(context, [0, 0, 0, 0, 0, -1.5])
    # The refused call left the state as it was.
    np.testing.assert_array_equal(system.get_output_port().Eval(context), np.full(6, 0.3))
    # On a limit is within (the hard stop puts joints there).
    system.set_positions(context, UPPER)
    np.testing.assert_array_equal(system.get_output_port().Eval(context), UPPER)


def test_period_is_taken_as_controller_config_takes_it():
    from wristdrake.control.config import ControllerConfig

    kwargs = dict(scheme="euler", lower=LOWER, upper=UPPER, initial_positions=np.zeros(6))
    period = np.float32(0.03)
    assert ControllerConfig(period=period).period == float(period)
    system = mut.JointRateIntegrator(period=period, **kwargs)
    assert system.GetUniquePeriodicDiscreteUpdateAttribute().period_sec() == float(period)
    # Refused by both: a bool, text, zero, NaN.
    for bad in (True, "0.03", 0.0, np.float32("nan")):
        with pytest.raises(ValueError, match="period must be a positive"):
            mut.JointRateIntegrator(period=bad, **kwargs)
        with pytest.raises(ValueError, match="period must be a positive"):
            ControllerConfig(period=bad)


def test_compiled_switch():
    kwargs = dict(period=H, scheme="euler", lower=LOWER, upper=UPPER, initial_positions=np.zeros(6))
    assert not mut.JointRateIntegrator(compiled=False, **kwargs).compiled
    with pytest.raises(ValueError, match="compiled"):
        mut.JointRateIntegrator(compiled="no", **kwargs)
