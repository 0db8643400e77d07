"""Teleoperation without a browser: the operator system, the method switch, the session.

Browser messages (button clicks, gamepad) are injected into Meshcat as the page
would send them (msgpack maps, encoded here).
"""

import dataclasses
import math
import struct
import time
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

import wristdrake.apps.teleop as mut
from wristdrake.apps import cli
from wristdrake.control import controller as ctl
from wristdrake.control import method_switch
from wristdrake.control import resolved_rate as rr
from wristdrake.scenarios import scenario as scen
from wristdrake.simulation import runner as simulation
from wristdrake.viz import operator as operator_input
from wristdrake.viz import visualization

DEG = math.pi / 180.0


def _packb(obj):
    """A minimal msgpack encoder (maps, strings, floats, ints, bools, lists, None)."""
    if obj is None:
        return b"\xc0"
    if obj is True:
        return b"\xc3"
    if obj is False:
        return b"\xc2"
    if isinstance(obj, int):
        return b"\xd3" + struct.pack(">q", obj)
    if isinstance(obj, float):
        return b"\xcb" + struct.pack(">d", obj)
    if isinstance(obj, str):
        data = obj.encode()
        return b"\xdb" + struct.pack(">I", len(data)) + data
    if isinstance(obj, (list, tuple)):
        return b"\xdd" + struct.pack(">I", len(obj)) + b"".join(_packb(x) for x in obj)
    if isinstance(obj, dict):
        return (
            b"\xdf"
            + struct.pack(">I", len(obj))
            + b"".join(_packb(k) + _packb(v) for k, v in obj.items())
        )
    raise TypeError(obj)


def click(meshcat, name):
    meshcat._InjectWebsocketMessage(message=_packb({"type": "button", "name": name}))


def send_gamepad(meshcat, axes, buttons):
    meshcat._InjectWebsocketMessage(
        message=_packb(
            {
                "type": "gamepad",
                "name": "",
                "gamepad": {
                    "index": 0,
                    "button_values": [float(b) for b in buttons],
                    "axes": [float(a) for a in axes],
                },
            }
        )
    )


SLIDER = {axis: name for axis, (name, _, _) in enumerate(operator_input.TWIST_SLIDERS)}


@pytest.fixture
def meshcat():
    m = visualization.start_meshcat()
    yield m
    m.DeleteAddedControls()


def test_gamepad_mapping_and_dead_zone():
    # Full right stick right = +wx at its limit, left stick up = +vy, right
    # trigger half pressed = +wz / 2; a 0.05 deflection is inside the dead zone.
    twist = operator_input.gamepad_twist(
        [0.05, -1.0, 1.0, 0.0], [0, 0, 0, 0, 0, 1.0, 0, 0.5], max_angular=0.5, max_linear=0.2
    )
    np.testing.assert_allclose(twist, [0.5, 0.0, 0.25, 0.0, 0.2, 0.2])
    np.testing.assert_allclose(operator_input.gamepad_twist([], []), np.zeros(6))


def test_operator_output_is_the_sliders_plus_the_gamepad(meshcat):
    op = operator_input.OperatorInput(meshcat)
    context = op.CreateDefaultContext()
    np.testing.assert_array_equal(op.get_output_port().Eval(context), np.zeros(6))
    op.set_twist([0.1, -0.2, 0.3, 0.04, -0.06, 0.1])
    context.SetTime(1.0)  # a new time invalidates the cached output, as in a run
    np.testing.assert_allclose(
        op.get_output_port().Eval(context), [0.1, -0.2, 0.3, 0.04, -0.06, 0.1], atol=1e-12
    )
    # Gamepad: left stick right (vx + 0.2 * 0.5) adds to the slider's 0.04.
    send_gamepad(meshcat, [0.5, 0.0, 0.0, 0.0], [0.0] * 8)
    context.SetTime(2.0)
    np.testing.assert_allclose(
        op.get_output_port().Eval(context), [0.1, -0.2, 0.3, 0.14, -0.06, 0.1], atol=1e-12
    )
    # Slider values are clamped to the limits (0.5 rad/s, 0.2 m/s).
    op.set_twist([9.0, 0, 0, 0, 0, -9.0])
    np.testing.assert_allclose(op.slider_twist()[[0, 5]], [0.5, -0.2])


def test_zero_button_zeroes_the_sliders_at_the_next_poll(meshcat):
    op = operator_input.OperatorInput(meshcat, period=0.1)
    simulator = Simulator(op)
    op.set_twist([0.1, 0, 0, 0, 0, 0.02])
    simulator.AdvanceTo(0.15)
    np.testing.assert_allclose(op.slider_twist(), [0.1, 0, 0, 0, 0, 0.02])
    click(meshcat, operator_input.ZERO_BUTTON[0])
    simulator.AdvanceTo(0.25)  # the periodic publish at 0.2 s polls the button
    np.testing.assert_array_equal(op.slider_twist(), np.zeros(6))


def test_operator_rejects_bad_parameters(meshcat):
    with pytest.raises(ValueError, match="period"):
        operator_input.OperatorInput(meshcat, period=0.0)
    with pytest.raises(ValueError, match="angular_step"):
        operator_input.OperatorInput(meshcat, angular_step=1.0, max_angular=0.5)


@pytest.mark.parametrize("method", ctl.METHODS)
def test_method_switch_controller_matches_wrist_rate_controller(method):
    # Same equations, same state layout: a whole paper maneuver (basic maneuver,
    # figs. 4-5 and 7) must give identical logs.
    scenario = scen.load_scenario(text=f"controller: {{method: {method}}}\n")
    ref = simulation.simulate(scenario)
    config = simulation.make_simulation(scenario).controller.config
    sim = simulation.make_simulation(
        scenario, controller=method_switch.MethodSwitchController(config)
    )
    log = simulation.simulate(scenario, sim=sim)
    for name in ("q", "v", "mode", "scale", "status", "fault"):
        np.testing.assert_array_equal(getattr(log, name), getattr(ref, name), err_msg=name)


def test_method_switch_takes_effect_at_the_next_update():
    config = ctl.ControllerConfig(method="coordinated")
    c = method_switch.MethodSwitchController(config)
    context = c.CreateDefaultContext()
    c.GetInputPort("commanded_twist").FixValue(context, [0.5, 0, 0, 0, 0, 0])
    c.GetInputPort("joint_positions").FixValue(context, np.zeros(6))
    # Paper, basic maneuver first step (resolved_rate.py worked example): at the
    # singular zero pose the coordinated movement counter-rotates 4 and 6.
    state = c.EvalUniquePeriodicDiscreteUpdate(context)
    context.SetDiscreteState(state)
    np.testing.assert_allclose(
        c.GetOutputPort("joint_rates").Eval(context), [0, 0, 0, -0.5, 0, 0.5], atol=1e-12
    )
    assert c.GetOutputPort("mode").Eval(context)[0] == rr.MODE_COORDINATED
    c.set_method(context, "resolved_rate")
    c.reset(context)
    state = c.EvalUniquePeriodicDiscreteUpdate(context)
    context.SetDiscreteState(state)
    assert c.get_method(context) == "resolved_rate"
    assert c.GetOutputPort("mode").Eval(context)[0] == rr.MODE_RESOLVED_RATE
    # Eqs. 4 with the dead band (eta = 1e-5) and eq. 13: theta4_dot = -0.5 / 1e-5
    # is scaled to the 0.5 rad/s limit, so G = 1e-5 and theta6_dot = +0.5.
    np.testing.assert_allclose(
        c.GetOutputPort("joint_rates").Eval(context), [0, 0, 0, -0.5, 0, 0.5], atol=1e-9
    )
    assert c.GetOutputPort("scale").Eval(context)[0] == pytest.approx(1e-5, rel=1e-9)
    with pytest.raises(ValueError, match="method"):
        c.set_method(context, "damped")


def test_session_moves_the_hand_as_commanded_then_resets(meshcat):
    # Start with theta5 = 30 deg, theta6 = 0 (no singularity): a command wx = 0.2
    # rad/s gives, by eqs. 3-5, theta5_dot = 0, theta4_dot = -wx / sin(30 deg)
    # = -0.4 rad/s and theta6_dot = -theta4_dot cos(30 deg) = 0.3464 rad/s.
    scenario = scen.load_scenario(text="initial_positions_deg: [0, 30, 60, 0, 30, 0]\n")
    session = mut.TeleopSession(meshcat, scenario, realtime=0.0)
    q0 = session.snapshot().q.copy()
    session.operator.set_twist([0.2, 0, 0, 0, 0, 0])
    session.step()  # the update at t = 0 sees q0 and the command
    snap = session.snapshot()
    np.testing.assert_allclose(snap.rates, [0, 0, 0, -0.4, 0, 0.4 * math.cos(30 * DEG)], atol=1e-12)
    assert snap.mode == rr.MODE_RESOLVED_RATE and snap.scale == 1.0
    snap = session.run(duration=1.0)
    assert snap.t == pytest.approx(1.0)
    np.testing.assert_array_equal(snap.q[:3], q0[:3])
    assert snap.q[3] < q0[3] - 0.3 and snap.q[5] > q0[5] + 0.25
    # The method buttons and the reset button (injected clicks, as from the page).
    click(meshcat, operator_input.METHOD_BUTTONS["resolved_rate"][0])
    click(meshcat, operator_input.RESET_BUTTON[0])
    session.step()
    snap = session.snapshot()
    assert snap.method == "resolved_rate" and snap.resets == 1
    np.testing.assert_allclose(snap.q, q0, atol=1e-12)  # one zero-command step after reset
    np.testing.assert_array_equal(snap.twist, np.zeros(6))
    click(meshcat, operator_input.STOP_BUTTON[0])
    snap = session.run(duration=100.0)
    assert session.stopped and snap.t < 2.0
    session.close()
    assert not meshcat.HasPath(visualization.ROOT)
    assert mut.SCALE_DISPLAY not in meshcat.GetSliderNames()


def test_reset_puts_the_dynamic_arm_back_as_a_fresh_start(meshcat):
    # The dynamic arm after 2 s of command: Reset must put the plant back too, so
    # the station's joint_positions (the pose shown) and the snapshot are q0 at
    # once and stay there (a zero command from rest), compared with the angles of
    # a fresh session's first snapshot.
    scenario = scen.load_scenario(
        text="initial_positions_deg: [0, 30, 60, 0, 20, 0]\nplant: {type: dynamic}\n"
    )
    session = mut.TeleopSession(meshcat, scenario, realtime=0.0)
    q0 = session.snapshot().q.copy()
    np.testing.assert_allclose(q0, np.array([0, 30, 60, 0, 20, 0]) * DEG, atol=1e-12)
    session.operator.set_twist([0.3, 0.2, 0, 0.05, 0, 0])
    for _ in range(64):
        session.step()
    root = session.simulator.get_context()
    measured = session.teleop.diagram.GetOutputPort("joint_positions")
    assert np.abs(measured.Eval(root) - q0).max() > 0.5  # it moved
    np.testing.assert_array_equal(session.snapshot().q, measured.Eval(root))
    click(meshcat, operator_input.RESET_BUTTON[0])
    session.step()
    np.testing.assert_allclose(measured.Eval(root), q0, atol=1e-6)
    np.testing.assert_array_equal(session.snapshot().q, measured.Eval(root))
    for _ in range(32):  # no uncommanded pull back over the next second
        session.step()
        np.testing.assert_allclose(session.snapshot().q, q0, atol=1e-6)
    session.close()


def test_session_shows_mode_scale_and_theta5(meshcat):
    # Paper's basic pose (singular) with wx = 0.5: the coordinated movement holds
    # the hand (mode 1, G = 0) while joints 4 and 6 counter-rotate.
    scenario = scen.load_scenario(text="initial_positions_deg: [0, 0, 0, 0, 0, 0]\n")
    session = mut.TeleopSession(meshcat, scenario, realtime=0.0)
    session.operator.set_twist([0.5, 0, 0, 0, 0, 0])
    snap = session.run(duration=1.0)
    assert snap.mode == rr.MODE_COORDINATED and snap.scale == 0.0
    assert meshcat.GetSliderValue(mut.MODE_DISPLAY) == 1.0
    assert meshcat.GetSliderValue(mut.SCALE_DISPLAY) == 0.0
    assert meshcat.GetSliderValue(mut.METHOD_DISPLAY) == 1.0  # coordinated
    # After the 90 deg counter-rotation (pi/2 / 0.5 = 3.14 s) joint 5 tilts the hand.
    snap = session.run(duration=4.0)
    assert snap.mode == rr.MODE_RESOLVED_RATE
    assert meshcat.GetSliderValue(mut.THETA5_DISPLAY) == pytest.approx(snap.q[4] / DEG, abs=0.01)
    assert abs(snap.q[4]) > 10 * DEG
    session.close()


def _buttons_outputs(buttons, context):
    return tuple(
        buttons.GetOutputPort(name).Eval(context)[0] for name in ("method", "resets", "stops")
    )


def test_buttons_count_clicks_in_the_context_state(meshcat):
    buttons = operator_input.TeleopButtons(meshcat, method="coordinated", period=0.1)
    simulator = Simulator(buttons)
    context = simulator.get_mutable_context()
    # Outputs (method index of ctl.METHODS, reset clicks, stop clicks) at the start.
    assert _buttons_outputs(buttons, context) == (1.0, 0.0, 0.0)
    click(meshcat, operator_input.METHOD_BUTTONS["resolved_rate"][0])
    click(meshcat, operator_input.RESET_BUTTON[0])
    click(meshcat, operator_input.RESET_BUTTON[0])
    assert _buttons_outputs(buttons, context) == (1.0, 0.0, 0.0)  # not polled yet
    simulator.AdvanceTo(0.05)  # the update at t = 0 polls
    assert _buttons_outputs(buttons, context) == (0.0, 2.0, 0.0)
    assert buttons.get_method(context) == "resolved_rate" and buttons.resets(context) == 2
    # The counts are the context's state, not the system's: a fresh context starts over.
    fresh = buttons.CreateDefaultContext()
    assert _buttons_outputs(buttons, fresh) == (1.0, 0.0, 0.0)
    # Both method buttons between two polls: coordinated (the later in METHODS) wins;
    # a single click of one switches to it, whichever was in force.
    click(meshcat, operator_input.METHOD_BUTTONS["coordinated"][0])
    click(meshcat, operator_input.METHOD_BUTTONS["resolved_rate"][0])
    buttons.poll(context)  # at once, without simulating
    assert buttons.get_method(context) == "coordinated"
    click(meshcat, operator_input.METHOD_BUTTONS["resolved_rate"][0])
    buttons.poll(context)
    assert buttons.get_method(context) == "resolved_rate"
    buttons.poll(context)  # no new click: unchanged
    assert buttons.get_method(context) == "resolved_rate"
    buttons.set_method(context, "coordinated")
    assert _buttons_outputs(buttons, context) == (1.0, 2.0, 0.0)
    with pytest.raises(ValueError, match="method"):
        buttons.set_method(context, "damped")
    buttons.delete_controls()
    assert operator_input.STOP_BUTTON[0] not in meshcat.GetButtonNames()


def test_stop_button_terminates_a_simulation_at_the_next_poll(meshcat):
    # As manipulation's StopButton: the update after the click requests termination.
    buttons = operator_input.TeleopButtons(meshcat, period=0.1)
    simulator = Simulator(buttons)
    simulator.AdvanceTo(0.25)
    click(meshcat, operator_input.STOP_BUTTON[0])
    status = simulator.AdvanceTo(10.0)
    assert status.reason() == status.ReturnReason.kReachedTerminationCondition
    assert simulator.get_context().get_time() == pytest.approx(0.3)  # the poll at 0.3 s
    assert buttons.stops(simulator.get_context()) == 1


def test_a_method_click_acts_on_the_next_update_and_set_method_holds(meshcat):
    # Paper's basic pose (theta5 = 0, singular), wx = 0.5 rad/s. Resolved rate
    # (eqs. 4, 6, 13): mode 0, G = 1e-5 (theta4_dot = -0.5 / 1e-5 scaled to the 0.5
    # rad/s limit). Coordinated (eq. 14): mode 1, G = 0, the hand held.
    scenario = scen.load_scenario(text="initial_positions_deg: [0, 0, 0, 0, 0, 0]\n")
    session = mut.TeleopSession(meshcat, scenario, realtime=0.0, method="resolved_rate")
    session.operator.set_twist([0.5, 0, 0, 0, 0, 0])
    session.step()
    snap = session.snapshot()
    assert snap.method == "resolved_rate" and snap.mode == rr.MODE_RESOLVED_RATE
    assert snap.scale == pytest.approx(1e-5, rel=1e-9)
    # A click before a step switches the update of that very step.
    click(meshcat, operator_input.METHOD_BUTTONS["coordinated"][0])
    session.step()
    snap = session.snapshot()
    assert snap.method == "coordinated" and snap.mode == rr.MODE_COORDINATED
    assert snap.scale == 0.0
    assert meshcat.GetSliderValue(mut.METHOD_DISPLAY) == 1.0
    # set_method from the code is not undone by the buttons' (unchanged) state.
    session.set_method("resolved_rate")
    session.step()
    session.step()
    snap = session.snapshot()
    assert snap.method == "resolved_rate" and snap.mode == rr.MODE_RESOLVED_RATE
    assert meshcat.GetSliderValue(mut.METHOD_DISPLAY) == 0.0
    session.close()


def test_teleop_diagram_exports_named_ports(meshcat):
    teleop = mut.make_teleop(None, meshcat, method="resolved_rate")
    diagram = teleop.diagram
    assert diagram.get_name() == "teleop"
    assert [diagram.get_output_port(i).get_name() for i in range(diagram.num_output_ports())] == [
        name for name, _, _ in mut.TELEOP_OUTPUTS
    ]
    assert diagram.num_input_ports() == 0
    context = teleop.create_context()
    # The default start (0, 30, 60, 0, 0, 0 deg), resolved rate, nothing clicked.
    np.testing.assert_allclose(
        diagram.GetOutputPort("joint_positions").Eval(context),
        np.radians(mut.DEFAULT_POSITIONS_DEG),
        atol=1e-15,
    )
    assert diagram.GetOutputPort("method").Eval(context)[0] == 0.0
    assert (
        teleop.controller.get_method(teleop.controller.GetMyContextFromRoot(context))
        == "resolved_rate"
    )
    # tip_position is the station's: the arm's own kinematics at those angles.
    np.testing.assert_allclose(
        diagram.GetOutputPort("tip_position").Eval(context),
        teleop.station.setup.kinematics.tip_position(np.radians(mut.DEFAULT_POSITIONS_DEG)),
        atol=1e-12,
    )


def test_session_rejects_bad_arguments(meshcat):
    with pytest.raises(ValueError, match="realtime"):
        mut.TeleopSession(meshcat, realtime=-1.0)
    with pytest.raises(ValueError, match="method"):
        mut.TeleopSession(meshcat, method="damped")


def test_cli_teleop_runs_for_a_bounded_time(capsys):
    rc = cli.main(["teleop", "--duration", "0.5", "--realtime", "0", "--method", "resolved_rate"])
    out = capsys.readouterr().out
    assert rc == 0
    assert "Meshcat: http://" in out
    assert "duration reached at t = 0.50 s" in out and "method resolved_rate" in out


def test_cli_teleop_bad_values_exit_2(capsys):
    assert cli.main(["teleop", "--realtime", "-1"]) == 2
    assert "--realtime" in capsys.readouterr().err
    assert cli.main(["teleop", "--duration", "nan"]) == 2
    assert "--duration" in capsys.readouterr().err


def test_cli_teleop_refuses_a_model_before_starting_meshcat(tmp_path, capfd, monkeypatch):
    # A prismatic joint 3: outside the arm class (tests/arms/test_reliability_models.py).
    from wristdrake.arms import model as arm

    def no_meshcat(**kwargs):
        raise AssertionError("Meshcat started before the model was checked")

    # (Drake logs Meshcat's URL line through Python's logging, which pytest captures.)
    monkeypatch.setattr(visualization, "start_meshcat", no_meshcat)
    text = (
        (arm.models_dir() / "arm.sdf")
        .read_text()
        .replace('<joint name="joint3" type="revolute">', '<joint name="joint3" type="prismatic">')
    )
    model = tmp_path / "model.sdf"
    model.write_text(text)
    s = tmp_path / "s.yaml"
    s.write_text(f"model: {model}\n")
    rc = cli.main(["teleop", "--scenario", str(s), "--duration", "0", "--realtime", "0"])
    out, err = capfd.readouterr()
    assert rc == 2
    assert err.strip().splitlines() == [
        "wristdrake: error: model: joint 'joint3' is prismatic; the arm must have six "
        "revolute joints"
    ], err
    assert "Meshcat" not in out + err


def test_a_stalled_session_resumes_at_the_wall_clock_not_in_a_burst(meshcat):
    # Drake's real-time pacing alone would run the steps missed during a stall back to
    # back (the arm moving through 0.5 s of command at once); the session restarts its
    # pacing when it is more than MAX_LAG_S behind, so the steps after the stall keep
    # the wall clock's pace: 8 steps take at least 7 periods of wall time.
    session = mut.TeleopSession(meshcat, mut.default_scenario(), realtime=1.0)
    period = session._period
    for _ in range(3):
        session.step()
    assert session.late_resyncs == 0
    time.sleep(5 * mut.MAX_LAG_S)
    start = time.monotonic()
    for _ in range(8):
        session.step()
    assert time.monotonic() - start >= 7 * period
    assert session.late_resyncs == 1
    session.close()


def test_method_switch_controller_runs_the_compiled_kernel_with_either_method(monkeypatch):
    """Teleop's controller runs compiled: the method in force is an input of the step
    (step_method), so no update calls the plain-Python step (before, its
    step_parameters override sent every update to it). The rates are solve_step's
    (the same law, called directly) to 1e-12, and each
    method gives its own: at theta5 = 0.005 deg (inside the coordination band), a tilt
    command counter-rotates joints 4 and 6 (coordinated) or runs eqs. 3-6."""
    from wristdrake import kernel as fast
    from wristdrake.control import controller as controller_module

    if not fast.AVAILABLE:
        pytest.skip("the compiled kernel is not installed (numba)")
    q = np.radians([0.0, 20.0, 40.0, 10.0, 0.005, 30.0])
    twist = np.array([0.2, -0.1, 0.05, 0.0, 0.0, 0.0])
    config = ctl.ControllerConfig(method="coordinated")
    expected = {
        m: rr.solve_step(q, twist, dataclasses.replace(config, method=m), rr.StepMemory())
        for m in ctl.METHODS
    }
    assert expected["coordinated"].mode == rr.MODE_COORDINATED
    assert expected["resolved_rate"].mode == rr.MODE_RESOLVED_RATE
    kernel_calls = []
    real = rr.step_into

    def counted(*args):
        kernel_calls.append(1)
        return real(*args)

    def no_python_step(*args):
        raise AssertionError("the pure-Python step ran")

    monkeypatch.setattr(controller_module.rr, "step_into", counted)
    c = method_switch.MethodSwitchController(config)
    monkeypatch.setattr(controller_module.rr, "solve_step", no_python_step)
    context = c.CreateDefaultContext()
    c.GetInputPort("commanded_twist").FixValue(context, twist)
    c.GetInputPort("joint_positions").FixValue(context, q)
    for k, method in enumerate(["coordinated", "resolved_rate", "coordinated"]):
        c.set_method(context, method)
        c.reset(context)
        state = c.EvalUniquePeriodicDiscreteUpdate(context)
        context.SetDiscreteState(state)
        assert len(kernel_calls) == k + 1
        ref = expected[method]
        assert c.GetOutputPort("mode").Eval(context)[0] == ref.mode, method
        np.testing.assert_allclose(
            c.GetOutputPort("joint_rates").Eval(context), ref.rates, rtol=1e-12, atol=1e-12
        )


def test_teleop_draws_the_trail_in_world_coordinates_on_a_ceiling_arm(meshcat, tmp_path):
    """Teleop's tip trail is drawn where the tip is in the world: the ABB welded upside
    down 2.5 m up and turned (its URDF's world joint), after a second of a command.
    Source: Drake's CalcPointsPositions of the tip in the world frame at the session's q."""
    from pydrake.multibody.plant import MultibodyPlant

    from wristdrake.arms import model as arm

    examples = Path(__file__).resolve().parents[2] / "examples"
    scenario = scen.load_scenario(examples / "arms" / "abb_irb2400_singular_tilt.yaml")
    text = (examples.parent / "models" / "abb_irb2400.urdf").read_text()
    mount = (
        '<link name="world"/><joint name="mount" type="fixed"><parent link="world"/>'
        '<child link="base_link"/><origin xyz="0.4 -0.3 2.5" rpy="3.141592653589793 0 0.7"/>'
        '</joint><link name="base_link">'
    )
    model = tmp_path / "abb_on_the_ceiling.urdf"
    model.write_text(text.replace('<link name="base_link">', mount, 1))
    scenario.model = str(model)
    session = mut.TeleopSession(meshcat, scenario, realtime=0.0)
    session.operator.set_twist([0.0, 0.0, 0.5, 0.0, 0.0, 0.0])
    snap = session.run(duration=1.0)
    plant = MultibodyPlant(0.0)
    handles = arm.add_arm(plant, url=scenario.model, spec=scenario.arm.spec())
    plant.Finalize()
    context = plant.CreateDefaultContext()
    for joint, angle in zip(handles.joints, snap.q):
        joint.set_angle(context, float(angle))
    tip = plant.CalcPointsPositions(
        context, handles.hand_frame, np.array([[0.1], [0.0], [0.0]]), plant.world_frame()
    )[:, 0]
    assert tip[2] < 2.0  # hanging below the mount
    np.testing.assert_allclose(session._overlay.points[-1], tip, atol=1e-9)
