"""Reliability, second round: the controller's and the invariant checker's part.

One test (or a few) per item of the issue, named after it. Each reproduces the
reported attack and asserts the number that was wrong.
"""

import math

import numpy as np
import pytest
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import PdControllerGains
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    ConstantVectorSource,
    Integrator,
    LogVectorOutput,
    Multiplexer,
)

from wristdrake.analysis import invariants
from wristdrake.arms import kinematics
from wristdrake.arms import model as arm
from wristdrake.control import controller as ctl
from wristdrake.control import resolved_rate as rr
from wristdrake.simulation import loop
from wristdrake.simulation.runner import add_wrist_controller
from wristdrake.station import integrator as integ

DEG = math.pi / 180.0


def _params(method="coordinated", integrator="ab2", **kw):
    """The paper's parameters (ControllerConfig's defaults with the paper's hard stop at
    a joint limit, ``limit_aware=False``) with ``kw`` changed."""
    return ctl.ControllerConfig(
        method=method, integrator=integrator, **{"limit_aware": False, **kw}
    )


def _turns(trace):
    """The hand's rotation angle (rad) over each step k -> k + 1."""
    R = [kinematics.hand_rotation(q) for q in trace.q]
    return np.array([kinematics.rotation_angle(a, b) for a, b in zip(R[:-1], R[1:])])


def _report(trace, p, **kw):
    return invariants.check_invariants(
        trace,
        rate_limits=p.rate_limits,
        lower=p.position_lower,
        upper=p.position_upper,
        period=p.period,
        coordination_band=p.coordination_band,
        **kw,
    )


# --- item 1 ---------------------------------------------------------------------


@pytest.mark.parametrize("period", [1.0 / 32.0, 0.25])
def test_item01_ab2_memory_after_hard_stop(period):
    """Start [0, 30, 60, 0, 0, 265] deg, coordinated, AB2; wz = 0.5 until joint 6 stops
    at +270 deg, then wy = 0.5. At theta5 = 0 joints 4 and 6 turn about the same axis,
    so equal and opposite steps leave the hand exactly still: every coordinated step
    must move them by -d and +d and turn the hand by nothing (rounding: 1e-12 rad).
    Before the fix the first coordinated step moved theta4 +0.895 and theta6 -0.448 deg
    (hand turned 0.45 deg) at 1/32 s, and tens of degrees at 0.25 s."""
    p = _params(period=period)
    segments = [(0.0, np.array([0, 0, 0.5, 0, 0, 0])), (0.5, np.array([0, 0.5, 0, 0, 0, 0]))]
    n = int(round(8.0 / period))
    tr = loop.run_loop(np.radians([0, 30, 60, 0, 0, 265]), segments, p, n)
    assert tr.q[int(round(0.5 / period)), 5] == p.position_upper[5]  # joint 6 did stop at +270 deg
    coordinated = np.flatnonzero(tr.mode[:-1] == rr.MODE_COORDINATED)
    assert coordinated.size > 0
    dq = np.diff(tr.q, axis=0)[coordinated]
    np.testing.assert_allclose(dq[:, 3], -dq[:, 5], rtol=0, atol=1e-12)
    assert np.max(_turns(tr)[coordinated]) < 1e-12
    # At the limit the controller itself stops joint 6 (no outward rate) and says so.
    at_limit = (tr.q[:-1, 5] == p.position_upper[5]) & (tr.mode[:-1] == rr.MODE_RESOLVED_RATE)
    assert np.all(tr.v[:-1][at_limit, 5] == 0.0)
    assert np.all(tr.status[:-1][at_limit].astype(int) & rr.STATUS_AT_LIMIT)
    assert _report(tr, p)["violations"] == []


def test_item01_a_joint_on_a_limit_has_no_ab2_history():
    """The integrator clears the history of a joint that ends a step on a limit
    (integrate_step), and solve_step keeps the same books: with memory saying joint 6
    ran at 0.5 rad/s but q6 on its limit, the step predicts joint 6 from a zero
    history, as integrate_step then moves it."""
    p = _params("resolved_rate")
    q = np.radians([0, 30, 60, 10, 40, 270])
    memory = rr.StepMemory(clean_rates=np.array([0, 0, 0, 0, 0, 0.5]), started=True)
    twist = np.array([0.0, 0.0, -0.3, 0, 0, 0])  # turns joint 6 back off the limit
    out = rr.solve_step(q, twist, p, memory)
    fresh = rr.solve_step(q, twist, p, rr.StepMemory(started=True))
    np.testing.assert_array_equal(out.rates, fresh.rates)
    # integrate_step: a joint reaching its limit exactly is clamped, history cleared.
    q1, hist = integ.integrate_step(
        [0.0] * 6,
        [0, 0, 0, 0, 0, 1.0],
        np.zeros(6),
        False,
        1.0,
        "ab2",
        np.full(6, -1.0),
        np.full(6, 1.0),
    )
    assert q1[5] == 1.0 and hist[5] == 0.0


# --- item 2 ---------------------------------------------------------------------


def test_item02_landing_overshoot_after_zero_command():
    """Start [0, 30, 60, 0, 0, 89.5] deg, zero command 0.25 s, then wx = 0.5: joint 5's
    axis lies along X_H at theta6 = atan2(wx, wy) = 90 deg, so theta6 lands on 90 deg
    (not 90.25 deg as before: the integrator's started flag was set by the held steps
    and the controller's was not)."""
    p = _params()
    segments = [(0.0, np.zeros(6)), (0.25, np.array([0.5, 0, 0, 0, 0, 0]))]
    tr = loop.run_loop(np.radians([0, 30, 60, 0, 0, 89.5]), segments, p, 60)
    assert np.max(tr.q[:, 5]) <= 90 * DEG + 1e-12
    assert tr.q[-1, 5] == pytest.approx(90 * DEG, abs=1e-12)
    # A held step sets the controller's flag, as the integrator's.
    held = rr.solve_step(np.zeros(6), np.zeros(6), p, rr.StepMemory())
    assert held.memory.started


def test_item02_near_a_joint4_limit_the_hand_stays_still():
    """The same with theta4 = -269.5 deg: the landing takes theta4 to -270 deg, exactly
    its limit. An overshoot there is clamped on joint 4 only and turns the hand; now
    every coordinated step leaves the hand still (1e-12 rad) and theta4 stops on -270."""
    p = _params()
    segments = [(0.0, np.zeros(6)), (0.25, np.array([0.5, 0, 0, 0, 0, 0]))]
    tr = loop.run_loop(np.radians([0, 30, 60, -269.5, 0, 89.5]), segments, p, 60)
    coordinated = np.flatnonzero(tr.mode[:-1] == rr.MODE_COORDINATED)
    assert coordinated.size > 0
    assert np.max(_turns(tr)[coordinated]) < 1e-12
    assert np.min(tr.q[:, 3]) == pytest.approx(-270 * DEG, abs=1e-12)
    assert _report(tr, p)["violations"] == []


# --- item 3 ---------------------------------------------------------------------


def test_item03_limit_aware_never_lands_on_a_limit():
    """Limits +-270 deg, theta6 = 200 deg, wx = -0.5, limit_aware: the nearest target
    atan2(-0.5, 0) + 2 pi = 270 deg lies on the limit (joint 6 sat there 18 steps);
    the landing must pick one strictly inside (90 deg: d = -110 deg, theta4 to +110)."""
    p = _params(limit_aware=True)
    segments = [(0.0, np.array([-0.5, 0, 0, 0, 0, 0]))]
    tr = loop.run_loop(np.radians([0, 30, 60, 0, 0, 200]), segments, p, 300)
    margin = np.minimum(tr.q - np.array(p.position_lower), np.array(p.position_upper) - tr.q)
    assert np.min(margin) > 0.0
    landed = tr.q[np.flatnonzero(tr.mode == rr.MODE_COORDINATED)[-1] + 1]
    assert landed[5] == pytest.approx(90 * DEG, abs=1e-9)
    r = _report(tr, p, limit_aware=True)
    assert r["violations"] == [] and r["coordinated_steps"] > 0


def test_item03_target_keeps_a_margin():
    # coordination_target with margin: the on-limit candidate 270 deg is refused.
    lower, upper = [-270 * DEG] * 6, [270 * DEG] * 6
    target, _ = rr.coordination_target(0.0, 0.0, 200 * DEG, (-0.5, 0.0), lower, upper)
    assert target == pytest.approx(270 * DEG, abs=1e-12)
    target, _ = rr.coordination_target(
        0.0, 0.0, 200 * DEG, (-0.5, 0.0), lower, upper, margin=rr.ALIGN_TOLERANCE
    )
    assert target == pytest.approx(90 * DEG, abs=1e-12)


# --- items 4-6 ------------------------------------------------------------------


@pytest.mark.parametrize("speed", [1e-15, 1e-16, 1e-300])
def test_item04_tiny_linear_command_near_the_elbow_singularity(speed):
    """Every equation is linear in the command, so a 1e-16 m/s command must give the
    1 m/s rates times 1e-16, and the same status: the elbow filter's 'changed the
    command' test is relative. Before, |v| <= 1e-15 near theta3 = 0 came out 0.785
    rad off the command with status 0."""
    p = _params("resolved_rate", "euler")
    q = np.radians([10, 30, 2, 10, 40, 20])  # theta3 = 2 deg: within the filter's ~6 deg
    v = np.array([0, 0, 0, 0.3, -0.2, 0.25])
    big = rr.solve_step(q, 0.1 * v, p, rr.StepMemory())
    small = rr.solve_step(q, speed * v, p, rr.StepMemory())
    assert big.status & rr.STATUS_ARM_DAMPED
    assert small.status == big.status
    np.testing.assert_allclose(small.rates / speed, big.rates / 0.1, rtol=1e-9)


def test_item05_small_valid_dead_band():
    """dead_band 1e-12 and theta5 = 2e-12, just outside it: eq. 5's cancellation
    (theta4_dot = 0.5 / 2e-12 = 2.5e11, theta6_dot = -theta4_dot) costs 2.2e-16 x 2.5e11
    of wz. Before: 2.1e-5 rad off the command with status 0. Now the band is raised
    where that rounding would show (eta' = 1e-6 |num| / |w|) and status says so;
    where it is not raised the direction holds to 1e-7 rad."""
    p = _params("resolved_rate", "euler", dead_band=1e-12)
    twist = np.array([0.5, 0.0, 0.3, 0, 0, 0])
    for theta5 in (2e-12, 1e-9, 1e-7, 1e-4, 0.3):
        q = np.array([0.1, 0.4, 0.8, 0.2, theta5, 0.0])
        out = rr.solve_step(q, twist, p, rr.StepMemory())
        angle = invariants.direction_angle(kinematics.hand_jacobian(q), out.rates, twist)
        assert (out.status & rr.STATUS_DEAD_BAND) or angle < 1e-7, (theta5, angle)
    out = rr.solve_step(np.array([0.1, 0.4, 0.8, 0.2, 2e-12, 0.0]), twist, p, rr.StepMemory())
    assert out.status & rr.STATUS_DEAD_BAND
    # Away from the singularity the tiny eta changes nothing (eq. 4 exactly).
    rates, banded = rr.wrist_rates([0.5, 0.0, 0.3], 0.3, 0.0, 1e-12)
    assert not banded and rates[0] == pytest.approx(-0.5 / math.sin(0.3), rel=1e-15)


def test_item06_denormal_scale():
    """rate_limits 1e-6 and wx = 1.77e303: G = 1e-6 / |rate| is a subnormal float.
    max |v| / M must be <= 1 exactly (before: 1.00000000043) and the most loaded joint
    exactly at its limit, the direction kept (1e-12 rad)."""
    p = _params("resolved_rate", "euler", rate_limits=(1e-6,) * 6)
    twist = np.array([1.77e303, 0, 0, 0, 0, 0])
    # At theta5 = 0 eq. 6 gives theta4_dot = -wx / 1e-5 = -1.77e308: G = 5.6e-315.
    out = rr.solve_step(np.zeros(6), twist, p, rr.StepMemory())
    ratio = np.abs(out.rates) / 1e-6
    assert 0.0 < out.scale < 1e-310
    assert np.max(ratio) <= 1.0 and np.max(ratio) == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_allclose(out.rates, [0, 0, 0, -1e-6, 0, 1e-6], rtol=1e-15)
    # A regular pose: the direction is kept as well.
    q = np.array([0.1, 0.4, 0.8, 0.2, 0.6, 0.3])
    out = rr.solve_step(q, twist, p, rr.StepMemory())
    assert np.max(np.abs(out.rates) / 1e-6) <= 1.0
    assert invariants.direction_angle(kinematics.hand_jacobian(q), out.rates, twist) < 1e-12
    scaled, G = rr.scale_to_limits([3e303, -1.5e303, 1e300], [1e-6, 1e-6, 1e-6])
    assert scaled[0] == 1e-6 and scaled[1] == -0.5e-6 and 0.0 < G < 1e-300


# --- item 7 ---------------------------------------------------------------------


def test_item07_direction_angle_is_scale_invariant():
    """The same step scaled by 1e-160 has the same angle (it reported 3.2e-3 rad: the
    norm of a 1e-160 vector underflows)."""
    p = _params("resolved_rate", "euler")
    q = np.array([0.1, 0.4, 0.8, 0.2, 0.6, 0.3])
    twist = np.array([0.1, -0.05, 0.02, 0.01, 0.03, -0.02])
    v = rr.solve_step(q, twist, p, rr.StepMemory()).rates
    J = kinematics.hand_jacobian(q)
    reference = invariants.direction_angle(J, v, twist)
    assert reference < 1e-12
    for s in (1e-160, 1e-300, 1e150):
        assert invariants.direction_angle(J, v * s, twist * s) == pytest.approx(
            reference, abs=1e-12
        )


def test_item07_checker_checks_the_hand_orientation():
    """A coordinated step at theta5 = 0 that moves joints 4 and 6 by different amounts
    turns the hand about Z6 but leaves the probe tip (on Z6) where it was, so the
    tip test alone passed it (item 1). The orientation test reports it."""
    p = _params()
    tr = loop.run_loop(np.zeros(6), [(0.0, np.array([0.5, 0, 0, 0, 0, 0]))], p, 200)
    assert _report(tr, p)["violations"] == []
    tr.q[50, 3] += 1e-3  # joint 4 only: the hand turns 1e-3 rad, the tip stays put
    tr.tip[50] = kinematics.probe_tip_position(tr.q[50])
    lines = _report(tr, p)["violations"]
    assert any("hand turned" in line for line in lines), lines
    assert not any("probe tip" in line for line in lines)


def test_item07_checker_checks_the_step_after_a_landing():
    """After the basic maneuver's landing the command is pure wx at 0.5 rad/s: the
    hand may turn 1.5 h G |w| plus the bound's small terms. A step that also turns
    theta6 by 0.05 rad is reported."""
    p = _params()
    tr = loop.run_loop(np.zeros(6), [(0.0, np.array([0.5, 0, 0, 0, 0, 0]))], p, 200)
    k = int(np.flatnonzero(tr.mode == rr.MODE_COORDINATED)[-1]) + 1
    assert _report(tr, p)["landing_steps"] == 1
    tr.q[k + 1 :, 5] += 0.05
    lines = _report(tr, p)["violations"]
    assert any("after the coordinated movement" in line for line in lines), lines


def test_item07_checker_checks_limit_aware_never_reaches_a_limit():
    p = _params()
    tr = loop.run_loop(np.zeros(6), [(0.0, np.array([0.5, 0, 0, 0, 0, 0]))], p, 200)
    tr.q[150, 4] = p.position_upper[4]
    assert _report(tr, p)["violations"] == []  # on the limit is allowed without the option
    lines = _report(tr, p, limit_aware=True)["violations"]
    assert any("reached its limit" in line for line in lines), lines


# --- item 13 --------------------------------------------------------------------


def test_item13_huge_finite_positions_fault():
    """q2 = q3 = 1e308 with a linear command: a fault code and zero rates, through the
    Drake update too (it raised 'ValueError: math domain error' from inside it)."""
    p = _params("resolved_rate")
    q = np.array([0.0, 1e308, 1e308, 0.0, 0.5, 0.0])
    out = rr.solve_step(q, np.array([0, 0, 0, 0.01, 0, 0]), p, rr.StepMemory())
    assert out.fault == rr.FAULT_POSITIONS_OUT_OF_RANGE
    np.testing.assert_array_equal(out.rates, 0.0)
    system = ctl.WristRateController(method="resolved_rate")
    context = system.CreateDefaultContext()
    system.GetInputPort("commanded_twist").FixValue(context, [0, 0, 0, 0.01, 0, 0])
    system.GetInputPort("joint_positions").FixValue(context, q)
    context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))
    assert system.GetOutputPort("fault").Eval(context)[0] == rr.FAULT_POSITIONS_OUT_OF_RANGE
    # 1000 rad is still a position (beyond every limit: the controller holds the joint).
    out = rr.solve_step(
        np.array([0, 0.4, 0.8, 0, 0.5, 1000.0]), np.array([0, 0, 0.1, 0, 0, 0]), p, rr.StepMemory()
    )
    assert out.fault == rr.FAULT_NONE


@pytest.mark.parametrize(
    "name, value",
    [
        ("position_upper", math.inf),
        ("position_lower", -math.inf),
        ("position_upper", 1e6),
        ("position_lower", -100.5),
    ],
)
def test_item13_infinite_or_huge_limits_are_refused(name, value):
    kw = {name: tuple([value] + list(getattr(ctl.ControllerConfig(), name)[1:]))}
    with pytest.raises(ValueError, match=rf"{name}\[0\] must be finite and within \+-100 rad"):
        ctl.ControllerConfig(**kw)


def test_item13_integrator_refuses_them_too():
    with pytest.raises(ValueError, match="upper"):
        integ.JointRateIntegrator(
            period=0.1,
            scheme="ab2",
            lower=[-1] * 6,
            upper=[math.inf] + [1] * 5,
            initial_positions=[0] * 6,
        )
    with pytest.raises(ValueError, match="lower limits must lie within"):
        integ.JointRateIntegrator(
            period=0.1,
            scheme="ab2",
            lower=[-1e6] + [-1] * 5,
            upper=[1] * 6,
            initial_positions=[0] * 6,
        )


def test_item13_widest_limits_still_find_the_nearest_target():
    """Limits of +-100 rad (the widest allowed): the coordinated target is still the
    least rotation, atan2(wx, wy) + k pi nearest theta6 = 50 rad."""
    lower, upper = [-100.0] * 6, [100.0] * 6
    target, _ = rr.coordination_target(0.0, 0.0, 50.0, (0.5, 0.0), lower, upper)
    k = round((50.0 - math.pi / 2) / math.pi)
    assert target == pytest.approx(math.pi / 2 + k * math.pi, abs=1e-12)


# --- item 16 --------------------------------------------------------------------

# Tolerance for positions integrated by Drake (rad): the controller's last step ends
# exactly on the limit in real numbers; Drake's error-controlled integrator sums it
# in substeps, each rounding at 2.2e-16 |q| (measured: below 4e-13 rad).
DRAKE_ROUNDING = 1e-12


def test_item16_controller_with_drakes_integrator_keeps_the_limits():
    """README example 2 (coordinated, Drake's Integrator(6), wx = 0.5) for 10 s: the
    coordinated move lays joint 5 along X_H, then theta5 runs to its 95 deg limit and
    stops there (it ended at 196 deg before). Every joint stays within its limits."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.0), builder)
    handles = arm.add_arm(plant)
    plant.Finalize()
    lower, upper, _ = arm.joint_limits(plant, handles)
    twist = builder.AddSystem(ConstantVectorSource([0.5, 0, 0, 0, 0, 0]))
    q = builder.AddSystem(Integrator(6))
    controller = add_wrist_controller(
        builder,
        plant,
        handles,
        config=ctl.ControllerConfig(method="coordinated", integrator="euler", limit_aware=False),
        twist_source=twist.get_output_port(),
        positions_source=q.get_output_port(),
    )
    builder.Connect(controller.GetOutputPort("joint_rates"), q.get_input_port())
    q_log = LogVectorOutput(q.get_output_port(), builder, 1.0 / 128.0)
    status_log = LogVectorOutput(controller.GetOutputPort("status"), builder, 1.0 / 32.0)
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(10.0)
    Q = q_log.FindLog(simulator.get_context()).data().T
    assert np.max(Q - upper) <= DRAKE_ROUNDING and np.max(lower - Q) <= DRAKE_ROUNDING
    assert Q[-1, 4] == pytest.approx(95 * DEG, abs=DRAKE_ROUNDING)  # stopped on the limit
    status = status_log.FindLog(simulator.get_context()).data()[0].astype(int)
    assert np.any(status & rr.STATUS_AT_LIMIT)


def test_item16_controller_with_a_discrete_servoed_plant_keeps_the_limits():
    """A discrete MultibodyPlant (time_step = period) whose joints are PD-servoed to a
    desired state [integral of the rates, the rates]; the controller reads the desired
    positions it commands. Before, the desired theta5 wound far past 95 deg. The
    desired positions stay within the limits (Drake's rounding) and the plant, which
    tracks a target that never passes a limit, within them too (no gravity, so no
    steady offset; 1e-9 rad for the servo's rounding)."""
    h = 1.0 / 32.0
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=h, discrete_contact_approximation="sap"), builder
    )
    handles = arm.add_arm(plant)
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
    for i in plant.GetJointActuatorIndices():
        plant.get_mutable_joint_actuator(i).set_controller_gains(PdControllerGains(p=10.0, d=1.0))
    plant.Finalize()
    lower, upper, rates = arm.joint_limits(plant, handles)
    twist = builder.AddSystem(ConstantVectorSource([0.5, 0, 0, 0, 0, 0]))
    q_desired = builder.AddSystem(Integrator(6))
    config = ctl.ControllerConfig(
        method="coordinated",
        integrator="euler",
        period=h,
        position_lower=tuple(lower),
        position_upper=tuple(upper),
        rate_limits=tuple(rates),
    )
    controller = add_wrist_controller(
        builder,
        plant,
        handles,
        config=config,
        twist_source=twist.get_output_port(),
        positions_source=q_desired.get_output_port(),
    )
    builder.Connect(controller.GetOutputPort("joint_rates"), q_desired.get_input_port())
    desired = builder.AddSystem(Multiplexer([6, 6]))
    builder.Connect(q_desired.get_output_port(), desired.get_input_port(0))
    builder.Connect(controller.GetOutputPort("joint_rates"), desired.get_input_port(1))
    builder.Connect(
        desired.get_output_port(), plant.get_desired_state_input_port(handles.model_instance)
    )
    qd_log = LogVectorOutput(q_desired.get_output_port(), builder, h / 4.0)
    x_log = LogVectorOutput(plant.get_state_output_port(), builder, h)
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(10.0)
    Qd = qd_log.FindLog(simulator.get_context()).data().T
    Q = x_log.FindLog(simulator.get_context()).data().T[:, :6]
    assert np.max(Qd - upper) <= DRAKE_ROUNDING and np.max(lower - Qd) <= DRAKE_ROUNDING
    assert np.max(Q - upper) <= 1e-9 and np.max(lower - Q) <= 1e-9
    assert Q[-1, 4] == pytest.approx(95 * DEG, abs=1e-6)  # the plant got there


@pytest.mark.parametrize("integrator", ["euler", "ab2"])
def test_item16_a_joint_is_never_commanded_past_its_limit(integrator):
    """solve_step alone: joint 5 0.2 deg below its limit, a command that drives it
    outward at 0.5 rad/s (0.9 deg a step). The step's displacement, as the named
    integrator makes it, ends exactly on the limit; the next step (on the limit)
    sends joint 5 nothing; the other joints keep their rates and status says so."""
    p = _params("resolved_rate", integrator)
    q = np.radians([0, 30, 60, 0, 94.8, 90])
    twist = np.array([0.5, 0, 0, 0, 0, 0])  # eq. 3: theta5_dot = wx sin(theta6) = 0.5
    memory = rr.StepMemory(clean_rates=np.array([0, 0, 0, 0, 0.5, 0]), started=True)
    out = rr.solve_step(q, twist, p, memory)
    assert out.status & rr.STATUS_AT_LIMIT
    history = memory.clean_rates + memory.pending
    step = rr.predicted_displacement(out.rates[4], history[4], p, True)
    assert q[4] + step == pytest.approx(p.position_upper[4], abs=1e-15)
    q1, _ = integ.integrate_step(
        q,
        out.rates,
        history,
        True,
        p.period,
        integrator,
        np.array(p.position_lower),
        np.array(p.position_upper),
    )
    assert q1[4] == pytest.approx(p.position_upper[4], abs=1e-15) and q1[4] <= p.position_upper[4]
    q1[4] = p.position_upper[4]
    again = rr.solve_step(q1, twist, p, out.memory)
    assert again.rates[4] == 0.0 and again.status & rr.STATUS_AT_LIMIT
