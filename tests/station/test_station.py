"""The station: the arm's side of the diagram, kinematic and dynamic.

Sources: Drake's own kinematics of the plant (an independent computation), the
kinematic run of the same scenario (the paper's simulation), the actuators' effort
limits as the plant reports them.
"""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

import wristdrake.station.station as mut
from wristdrake.analysis import metrics as analysis
from wristdrake.apps import cli
from wristdrake.arms import model as arm
from wristdrake.scenarios import catalog as examples_index
from wristdrake.scenarios import scenario
from wristdrake.simulation import runner as simulation

EXAMPLES = examples_index.examples_dir()


def _station_run(text, rates, t_end):
    """The station of scenario ``text`` driven by constant ``rates`` until ``t_end``."""
    s = scenario.load_scenario(text=text)
    st = mut.make_station(s)
    builder = DiagramBuilder()
    station = builder.AddNamedSystem("station", st.diagram)
    src = builder.AddSystem(ConstantVectorSource(np.asarray(rates, dtype=float)))
    builder.Connect(src.get_output_port(), station.GetInputPort("joint_rates"))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    mut.set_initial_state(st, context)
    simulator = Simulator(diagram, context)
    simulator.AdvanceTo(t_end)
    return st, station, simulator.get_context()


@pytest.mark.parametrize("plant", ["kinematic", "dynamic"])
def test_every_pose_is_the_arms_pose(plant):
    """joint_positions, tip_position, hand_pose and the geometry agree with Drake's
    kinematics of the arm's angles at the end of a run (no stale pose anywhere)."""
    rates = [0.1, -0.2, 0.15, 0.3, -0.25, 0.2]
    st, station, context = _station_run(
        f"plant: {{type: {plant}}}\ninitial_positions_deg: [0, 10, 20, 30, 40, 50]\n", rates, 1.0
    )
    sc = station.GetMyContextFromRoot(context)
    q = station.GetOutputPort("joint_positions").Eval(sc)
    assert np.linalg.norm(q - np.radians([0, 10, 20, 30, 40, 50])) > 0.3  # it moved
    drake = arm.PlantKinematics(st.plant, st.arm)
    X = station.GetOutputPort("hand_pose").Eval(sc)
    np.testing.assert_allclose(X.GetAsMatrix4(), drake.hand_pose(q).GetAsMatrix4(), atol=1e-9)
    np.testing.assert_allclose(
        station.GetOutputPort("tip_position").Eval(sc), drake.probe_tip_position(q), atol=1e-9
    )
    # The scene graph draws the hand where the arm is.
    query = st.scene_graph.get_query_output_port().Eval(
        st.scene_graph.GetMyContextFromRoot(context)
    )
    frame = st.plant.GetBodyFrameIdOrThrow(st.arm.hand_frame.body().index())
    np.testing.assert_allclose(
        query.GetPoseInWorld(frame).GetAsMatrix4(), drake.hand_pose(q).GetAsMatrix4(), atol=1e-9
    )
    if plant == "dynamic":
        plant_q = st.plant.GetPositions(st.plant.GetMyContextFromRoot(context))
        np.testing.assert_array_equal(plant_q, q)  # the plant's state is the arm


def test_dynamic_station_tracks_a_slow_joint_command():
    """0.1 rad/s on every joint for 1.5 s: the measured angles follow the integrated
    rates within one plant step of motion (v dt = 0.1 mrad) plus 0.01 mrad (measured:
    0.100-0.104 mrad with the default gains)."""
    st, station, context = _station_run(
        "plant: {type: dynamic}\ninitial_positions_deg: [0, 10, 20, 30, 40, 50]\n", [0.1] * 6, 1.5
    )
    sc = station.GetMyContextFromRoot(context)
    q = station.GetOutputPort("joint_positions").Eval(sc)
    qd = station.GetOutputPort("desired_positions").Eval(sc)
    assert np.max(np.abs(q - qd)) < 0.1 * 1e-3 + 1e-5
    np.testing.assert_allclose(qd, np.radians([0, 10, 20, 30, 40, 50]) + 0.15, atol=1e-12)


def test_kinematic_station_is_todays_simulation():
    """The paper's basic maneuver through the station: the rates integrate exactly as
    the paper's AB2 loop (q_{k+1} = q_k + h (1.5 v_k - 0.5 v_{k-1})), to 1e-12."""
    s = scenario.load_scenario(text="name: basic\n")
    log = simulation.simulate(s)
    h = s.controller.period
    q = log.q[0].copy()
    previous = np.zeros(6)
    for k in range(len(log.t) - 1):
        v = log.v[k]
        step = h * (1.5 * v - 0.5 * previous) if k else h * v
        step[v == 0.0] = 0.0
        q = np.clip(q + step, log.lower, log.upper)
        previous = np.where(v == 0.0, 0.0, v)
        previous[(q == log.lower) | (q == log.upper)] = 0.0
        np.testing.assert_allclose(log.q[k + 1], q, atol=1e-12)


def test_dynamic_basic_maneuver_stays_near_the_kinematic_one():
    """Coordinated basic maneuver on the dynamic arm, default gains, desired-angle
    feedback: the measured probe tip within 5 mm of the kinematic run's at every step
    (measured: 1.6 mm, at the joint-5 limit), completed, no rate reversal."""
    kin = simulation.simulate(scenario.load_scenario(text="name: k\n"))
    dyn = simulation.simulate(scenario.load_scenario(text="plant: {type: dynamic}\n"))
    assert np.max(np.linalg.norm(dyn.tip - kin.tip, axis=1)) < 5e-3
    m = analysis.analyze(dyn)
    assert m.completed
    assert sum(m.rate_reversals) == 0
    assert all(r <= 1.0 for r in m.dynamic.max_torque_ratio)


def test_measured_feedback_runs_and_differs():
    """feedback: measured reads the plant's angles: the controller sees the servo lag
    (a different log), feedback: desired reads the integrated angles."""
    a = simulation.simulate(
        scenario.load_scenario(text="plant: {type: dynamic, feedback: measured}\nduration: 5\n")
    )
    b = simulation.simulate(
        scenario.load_scenario(text="plant: {type: dynamic, feedback: desired}\nduration: 5\n")
    )
    assert np.max(np.abs(a.v - b.v)) > 1e-6


def test_effort_limits_saturate_and_are_counted(tmp_path):
    """A model whose joint-4 and joint-6 actuators are weak (0.5 N m) under the
    resolved-rate oscillation: the logged torques never exceed a limit, and the
    metrics count the steps at the limit."""
    sdf = (arm.models_dir() / "arm.sdf").read_text()
    sdf = sdf.replace("<effort>24.2</effort>", "<effort>0.5</effort>").replace(
        "<effort>21.3</effort>", "<effort>0.5</effort>"
    )
    (tmp_path / "weak.sdf").write_text(sdf)
    s = scenario.load_scenario(
        text=f"model: {tmp_path / 'weak.sdf'}\nduration: 4\n"
        f"controller: {{method: resolved_rate}}\n"
        f"plant: {{type: dynamic}}\n"
    )
    sim = simulation.make_simulation(s)
    st = sim.station
    np.testing.assert_allclose(st.effort_limits, [97.6, 186.4, 89.4, 0.5, 20.1, 0.5])
    log = simulation.simulate(s, sim=sim)
    assert np.all(np.abs(log.u) <= st.effort_limits * (1 + 1e-12))
    m = analysis.analyze(log)
    assert m.dynamic.torque_limit_steps[3] > 0
    assert m.dynamic.max_torque_ratio[3] == pytest.approx(1.0)


def test_effort_limits_hold_between_control_steps(tmp_path):
    """The station's joint_torques sampled at every plant step (1 ms) of a saturating
    run: never above the effort limits."""
    sdf = (
        (arm.models_dir() / "arm.sdf")
        .read_text()
        .replace("<effort>24.2</effort>", "<effort>0.5</effort>")
    )
    (tmp_path / "weak.sdf").write_text(sdf)
    s = scenario.load_scenario(
        text=f"model: {tmp_path / 'weak.sdf'}\n"
        f"controller: {{method: resolved_rate}}\n"
        f"plant: {{type: dynamic}}\n"
    )
    st = mut.make_station(s)
    builder = DiagramBuilder()
    station = builder.AddSystem(st.diagram)
    from wristdrake.control.controller import WristRateController
    from wristdrake.simulation.command import TwistSchedule

    ctrl = builder.AddSystem(WristRateController(st.setup.config))
    cmd = builder.AddSystem(TwistSchedule(s.command_segments()))
    builder.Connect(cmd.get_output_port(), ctrl.GetInputPort("commanded_twist"))
    builder.Connect(
        station.GetOutputPort("desired_positions"), ctrl.GetInputPort("joint_positions")
    )
    builder.Connect(ctrl.GetOutputPort("joint_rates"), station.GetInputPort("joint_rates"))
    sink = LogVectorOutput(station.GetOutputPort("joint_torques"), builder, s.plant.time_step)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    mut.set_initial_state(st, context)
    Simulator(diagram, context).AdvanceTo(4.0)
    u = sink.FindLog(context).data().T
    assert len(u) >= 4000
    assert np.all(np.abs(u) <= st.effort_limits * (1 + 1e-12))
    assert np.sum(np.abs(u[:, 3]) >= 0.5 * (1 - 1e-9)) > 10  # it did saturate


BAD_PLANT = [
    ("unknown_type", "plant: {type: rigid}\n", r"plant\.type must be one of kinematic, dynamic"),
    (
        "negative_gain",
        "plant: {type: dynamic, kp: [1, 1, 1, -1, 1, 1]}\n",
        r"plant\.kp\[3\] must be positive",
    ),
    (
        "time_step_too_long",
        "plant: {type: dynamic, time_step: 0.05}\n",
        r"plant\.time_step must be in \[1e-05, controller\.period = 0\.03125\] s, got 0\.05",
    ),
    ("unknown_field", "plant: {type: dynamic, stiffness: 3}\n", r"unknown plant field 'stiffness'"),
    (
        "bad_feedback",
        "plant: {type: dynamic, feedback: both}\n",
        r"plant\.feedback must be one of desired, measured",
    ),
]


@pytest.mark.parametrize("text, pattern", [c[1:] for c in BAD_PLANT], ids=[c[0] for c in BAD_PLANT])
def test_bad_plant_block_is_one_line(tmp_path, capsys, text, pattern):
    import re

    (tmp_path / "s.yaml").write_text(text)
    assert cli.main(["simulate", str(tmp_path / "s.yaml"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and re.search(pattern, err), err


def test_model_without_inertias_is_refused_for_dynamic(tmp_path, capsys):
    sdf = (arm.models_dir() / "arm.sdf").read_text().replace("<mass>4.8</mass>", "<mass>0</mass>")
    sdf = sdf.replace(
        "<ixx>0.066</ixx><iyy>0.0735</iyy><izz>0.0125</izz>", "<ixx>0</ixx><iyy>0</iyy><izz>0</izz>"
    )
    (tmp_path / "massless.sdf").write_text(sdf)
    (tmp_path / "s.yaml").write_text("model: massless.sdf\nplant: {type: dynamic}\n")
    assert cli.main(["simulate", str(tmp_path / "s.yaml"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "model: link 'link3' has no mass; plant: dynamic needs the model's inertias" in err
    # The same model runs kinematically (masses do not matter there).
    (tmp_path / "k.yaml").write_text("model: massless.sdf\nduration: 1\n")
    assert cli.main(["simulate", str(tmp_path / "k.yaml"), "--out", str(tmp_path / "k")]) == 0


def test_model_without_transmissions_gets_actuators_from_its_limits(tmp_path):
    """The shipped ABB URDF without its <transmission> elements: Drake makes no
    actuators, the station makes one per joint with the file's <limit effort>
    (1300, 2600, 800, 100, 100, 50 N m), the same as with the transmissions."""
    urdf = (arm.models_dir() / "abb_irb2400.urdf").read_text()
    start = urdf.index("  <transmission")
    end = urdf.rindex("</transmission>") + len("</transmission>\n")
    (tmp_path / "bare.urdf").write_text(urdf[:start] + urdf[end:])
    text = "plant: {type: dynamic}\ninitial_positions_deg: [0, 20, 10, 0, 0, 0]\nduration: 0.1\n"
    bare = mut.make_station(
        scenario.load_scenario(text=f"model: {tmp_path / 'bare.urdf'}\n" + text)
    )
    shipped = mut.make_station(
        scenario.load_scenario(text="model: package://wristdrake/abb_irb2400.urdf\n" + text)
    )
    np.testing.assert_array_equal(bare.effort_limits, [1300, 2600, 800, 100, 100, 50])
    np.testing.assert_array_equal(bare.effort_limits, shipped.effort_limits)
    np.testing.assert_allclose(bare.kp, shipped.kp, rtol=1e-12)


def test_dynamic_log_csv_and_metrics(tmp_path):
    """log.csv of a dynamic run ends with qd1..qd6, u1..u6; metrics.json adds the
    tracking, torque-ratio and limit-step figures (six each)."""
    import json

    (tmp_path / "s.yaml").write_text("plant: {type: dynamic}\nduration: 1\n")
    assert cli.main(["simulate", str(tmp_path / "s.yaml"), "--out", str(tmp_path / "o")]) == 0
    header = (tmp_path / "o" / "log.csv").read_text().splitlines()[0].split(",")
    assert header[-12:] == [f"qd{i}" for i in range(1, 7)] + [f"u{i}" for i in range(1, 7)]
    assert header[:20] == list(simulation.LOG_COLUMNS)
    m = json.loads((tmp_path / "o" / "metrics.json").read_text())
    for key in ("max_tracking_error_rad", "max_torque_ratio", "torque_limit_steps"):
        assert len(m[key]) == 6
    data = simulation.read_csv(tmp_path / "o" / "log.csv")
    assert np.max(np.abs(data["q4"] - data["qd4"])) == pytest.approx(
        m["max_tracking_error_rad"][3], rel=1e-12
    )


class _PlantLikeSampler(LeafSystem):
    """Copies its input into its state at every plant step h_p, through a discrete
    update, as MultibodyPlant's discrete step reads its desired-state input: an update
    of another system at the same time is not yet seen."""

    def __init__(self, time_step):
        super().__init__()
        self.DeclareVectorInputPort("x", 12)
        self.DeclarePeriodicDiscreteUpdateEvent(time_step, 0.0, self._update)
        self.DeclareDiscreteState(12)

    def _update(self, context, state):
        state.set_value(self.get_input_port().Eval(context))


@pytest.mark.parametrize("time_step", [1 / 64, 1 / 128, 1 / 100, 0.001, 0.0025, 0.03125])
def test_servo_setpoint_is_continuous_whatever_the_plant_step(time_step):
    # At constant rate v with Euler steps, q_k = k h v, so the continuous setpoint the
    # docs promise is q_d(t) = v t exactly (up to rounding) at every plant step, the
    # ones at the integrator's update times included. Before, a step dividing half the
    # period saw round(t / h) round a half up every other update: q_d fell back by v h
    # (the 1/64 s and 1/128 s cases).
    from wristdrake.station.integrator import JointRateIntegrator

    h = 1 / 32
    v = np.array([0.5, -0.3, 0.2, 0.1, -0.4, 0.25])
    builder = DiagramBuilder()
    rates = builder.AddSystem(ConstantVectorSource(v))
    integ = builder.AddSystem(
        JointRateIntegrator(
            period=h, scheme="euler", lower=[-10] * 6, upper=[10] * 6, initial_positions=[0] * 6
        )
    )
    setpoint = builder.AddSystem(mut.ServoSetpoint(h))
    sampler = builder.AddSystem(_PlantLikeSampler(time_step))
    builder.Connect(rates.get_output_port(), integ.get_input_port())
    builder.Connect(integ.get_output_port(), setpoint.GetInputPort("integrated_positions"))
    builder.Connect(rates.get_output_port(), setpoint.GetInputPort("joint_rates"))
    builder.Connect(setpoint.get_output_port(), sampler.get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    sampler_context = sampler.GetMyContextFromRoot(context)
    n = int(round(1.0 / time_step))
    worst = 0.0
    for i in range(1, n + 1):
        # The state after the step at (i - 1) h_p holds q_d sampled at that time.
        simulator.AdvanceTo(i * time_step)
        sampled = sampler_context.get_discrete_state_vector().value()
        t = (i - 1) * time_step
        worst = max(worst, float(np.max(np.abs(sampled[:6] - v * t))))
        np.testing.assert_array_equal(sampled[6:], v)
    assert worst < 1e-12, f"q_d off v t by {worst:.3g} rad (v h = {0.5 * h:.3g})"


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("kp", [600.0] * 5, r"plant\.kp must have 6 entries, got 5"),
        ("kd", [20.0] * 7, r"plant\.kd must have 6 entries, got 7"),
        ("kp", [600.0] * 5 + [-1.0], r"plant\.kp\[5\] must be a finite positive number, got -1\.0"),
        (
            "kd",
            [math.nan] + [20.0] * 5,
            r"plant\.kd\[0\] must be a finite positive number, got nan",
        ),
        (
            "kp",
            [600.0] * 5 + [math.inf],
            r"plant\.kp\[5\] must be a finite positive number, got inf",
        ),
        ("kp", [600.0] * 5 + [True], r"plant\.kp\[5\] must be a finite positive number, got True"),
        ("kd", "20", r"plant\.kd must be a list of 6 numbers, got '20'"),
    ],
)
def test_gains_set_from_python_are_checked(field, value, match):
    # docs/dynamic.md: "anything else stops with one line naming the field". Before, 5
    # entries left joint 6 unservoed, 7 ran, and a negative, NaN or inf gain ended the
    # interpreter through Drake's SystemExit (no `except Exception` catches it).
    s = scenario.load_scenario(EXAMPLES / "basic_coordinated.yaml")
    s.duration = 0.25
    s.plant = scenario.PlantScenario(type="dynamic")
    setattr(s.plant, field, value)
    with pytest.raises(scenario.ScenarioError, match=match):
        simulation.simulate(s)
    with pytest.raises(scenario.ScenarioError, match=match):
        mut.make_station(s)


def test_gains_from_python_may_be_a_tuple_or_an_array():
    s = scenario.load_scenario(EXAMPLES / "basic_coordinated.yaml")
    s.duration = 0.25
    s.plant = scenario.PlantScenario(type="dynamic", kp=tuple([600.0] * 6), kd=np.full(6, 20.0))
    station = mut.make_station(s)
    np.testing.assert_array_equal(station.kp, [600.0] * 6)
    np.testing.assert_array_equal(station.kd, [20.0] * 6)
