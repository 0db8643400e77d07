"""Diagram factories and the scenario runner.

- :func:`add_wrist_controller`: the controller alone, wired to a user's plant.
- :func:`make_simulation`: command schedule + controller + integrator + plant +
  SceneGraph + probe tip + loggers (and Meshcat when one is passed), from a scenario.
- :func:`simulate`: runs a scenario and returns a :class:`RunLog`.
"""

import dataclasses
import math

import numpy as np

from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from wristdrake import arm
from wristdrake import scenario as scen
from wristdrake.controller import WristRateController
from wristdrake.integrator import JointRateIntegrator
from wristdrake.resolved_rate import MODE_NAMES
from wristdrake.systems import TwistSchedule

LOG_COLUMNS = ("t", "q1", "q2", "q3", "q4", "q5", "q6", "v1", "v2", "v3", "v4", "v5",
               "v6", "tip_x", "tip_y", "tip_z", "mode", "scale", "status", "fault")
# Columns a dynamic run adds after LOG_COLUMNS: the servo's desired angles (rad) and
# the joint torques applied (N m); q1..q6 are then the plant's measured angles.
DYNAMIC_COLUMNS = tuple(f"qd{i}" for i in range(1, 7)) + tuple(f"u{i}" for i in range(1, 7))
# Columns written as integers; logs written before status and fault existed end at scale.
_INT_COLUMNS = ("mode", "status", "fault")


@dataclasses.dataclass
class Simulation:
    """A built simulation diagram and handles to its parts (named as in the diagram)."""

    diagram: object
    plant: object
    arm: arm.ArmHandles
    scene_graph: object
    command: object
    controller: object
    integrator: JointRateIntegrator
    loggers: dict
    scenario: scen.Scenario
    lower: np.ndarray
    upper: np.ndarray
    rate_limits: np.ndarray
    kinematics: object = None
    meshcat: object = None
    visualizer: object = None
    station: object = None

    def create_context(self):
        """A context of the diagram with the arm at the scenario's initial state."""
        from wristdrake import station as st
        context = self.diagram.CreateDefaultContext()
        st.set_initial_state(self.station, context)
        return context


@dataclasses.dataclass
class RunLog:
    """One row per control step, t = 0, h, 2h, ... duration (SI units).

    Attributes:
        t: times (s), shape (N,).
        q: joint positions (rad), (N, 6), at t.
        v: joint rates the controller computed at t from q (rad/s), (N, 6).
        tip: probe tip in base coordinates (m), (N, 3), at q.
        mode: 0 resolved rate, 1 coordinated, (N,).
        scale: the factor G, (N,).
        status: status bits, (N,).
        fault: fault codes, (N,).
        scenario: the scenario that ran.
        lower, upper: the joint position limits in force (rad).
        rate_limits: the controller's rate limits in force (rad/s).
        kinematics: the arm's :class:`wristdrake.kinematics.ArmKinematics`.
        qd: dynamic arm only: the servo's desired angles (rad), (N, 6); q is measured.
        u: dynamic arm only: the joint torques applied (N m), (N, 6), at t.
        effort_limits: dynamic arm only: the actuators' effort limits (N m).
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tip: np.ndarray
    mode: np.ndarray
    scale: np.ndarray
    status: np.ndarray
    fault: np.ndarray
    scenario: scen.Scenario
    lower: np.ndarray
    upper: np.ndarray
    rate_limits: np.ndarray
    kinematics: object = None
    qd: np.ndarray = None
    u: np.ndarray = None
    effort_limits: np.ndarray = None

    def table(self):
        """The log as an (N, 18) array in :data:`LOG_COLUMNS` order."""
        return np.column_stack([self.t, self.q, self.v, self.tip, self.mode, self.scale])

    def write_csv(self, path):
        """Write ``log.csv``: header :data:`LOG_COLUMNS`, one row per step.

        The file is written under a temporary name in the same folder and renamed
        when complete, so an interrupted write leaves no truncated ``path``.
        """
        from wristdrake import outputs
        rows = self.table()
        ints = np.column_stack([self.status, self.fault]).astype(np.int64)
        dynamic = self.qd is not None
        extra = np.column_stack([self.qd, self.u]) if dynamic else np.zeros((len(rows), 0))
        with outputs.atomic_open(path) as f:
            f.write(",".join(LOG_COLUMNS + (DYNAMIC_COLUMNS if dynamic else ())) + "\n")
            for row, (status, fault), more in zip(rows, ints, extra):
                f.write(",".join(_fmt(x) for x in row[:16]))
                f.write(f",{int(row[16])},{_fmt(row[17])},{status},{fault}")
                if dynamic:
                    f.write("," + ",".join(_fmt(x) for x in more))
                f.write("\n")

    def mode_names(self):
        """The mode of each row as text."""
        return [MODE_NAMES[int(m)] for m in self.mode]


def _fmt(x):
    return repr(float(x))


def read_csv(path):
    """Read a ``log.csv`` written by :meth:`RunLog.write_csv` into a dict of arrays.

    ``mode``, ``status`` and ``fault`` are integer arrays, the others float. A log
    written before the ``status`` and ``fault`` columns existed (ending at
    ``scale``) reads without those keys; a dynamic run's log has
    :data:`DYNAMIC_COLUMNS` too.

    Raises:
        ValueError: a header that is not :data:`LOG_COLUMNS` (or its older form
            ending at ``scale``), naming the file.
    """
    with open(path) as f:
        header = f.readline().strip().split(",")
    old = list(LOG_COLUMNS[:LOG_COLUMNS.index("scale") + 1])
    if header not in (list(LOG_COLUMNS), old, list(LOG_COLUMNS + DYNAMIC_COLUMNS)):
        raise ValueError(f"{str(path)!r} is not a wristdrake log.csv: header "
                         f"{','.join(header)!r}")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if data.size == 0:
        data = np.zeros((0, len(header)))
    return {name: (data[:, i].astype(np.int64) if name in _INT_COLUMNS else data[:, i])
            for i, name in enumerate(header)}


def add_wrist_controller(builder, plant, handles, *, config, twist_source=None,
                         positions_source=None, name="controller"):
    """Add a :class:`WristRateController` for the arm ``handles`` in a user's diagram.

    The controller reads the arm's six joint angles; by default they are taken
    from ``plant``'s state output through a selector of the arm's joints, so it
    works with a plant that holds more than the arm. Its ``joint_rates`` output
    is the user's to connect (to an integrator, a velocity servo, ...).

    Args:
        builder: a DiagramBuilder that holds ``plant``.
        plant: a finalized MultibodyPlant that holds the arm.
        handles: the :class:`wristdrake.arm.ArmHandles` from :func:`wristdrake.arm.add_arm`.
        config: a :class:`wristdrake.controller.ControllerConfig`.
        twist_source: an output port of size 6 to connect to ``commanded_twist``.
        positions_source: an output port of size 6 to connect to
            ``joint_positions`` instead of the plant's state.
        name: the controller's name in the diagram.

    The arm's kinematics are read from ``plant`` (:func:`wristdrake.arm.fit_arm_kinematics`)
    and replace ``config.arm``; the limits ``config`` does not give are the model's, and
    the ones it gives (in the model's joint convention) must lie within the model's
    (:func:`model_limits_config`).

    Returns:
        The controller system.

    Raises:
        ValueError: a source port of the wrong size, or an arm outside the class.
    """
    config = model_limits_config(config, plant, handles)
    controller = builder.AddNamedSystem(name, WristRateController(config))
    if twist_source is not None:
        _check_port_size("twist_source", twist_source, 6)
        builder.Connect(twist_source, controller.get_input_port(0))
    if positions_source is None:
        from pydrake.systems.primitives import MatrixGain
        nx = plant.num_multibody_states()
        selector = np.zeros((6, nx))
        for i, joint in enumerate(handles.joints):
            selector[i, joint.position_start()] = 1.0
        gain = builder.AddNamedSystem(f"{name}_joint_selector", MatrixGain(selector))
        builder.Connect(plant.get_state_output_port(), gain.get_input_port())
        positions_source = gain.get_output_port()
    _check_port_size("positions_source", positions_source, 6)
    builder.Connect(positions_source, controller.GetInputPort("joint_positions"))
    return controller


def model_limits_config(config, plant, handles):
    """``config`` for the arm ``handles`` of ``plant``: the arm's kinematics fitted from
    the plant, and the limits the config does not give taken from the model.

    Limits the config gives must lie within the model's (a tighter range is fine).

    Raises:
        ValueError: an arm outside the class, a model limit that is missing where
            the config gives none, or a config limit beyond the model's (named).
    """
    import math as _m
    lower_m, upper_m, rates_m = arm.joint_limits(plant, handles)
    names = [j.name() for j in handles.joints]
    rates_given, lower_given, upper_given = (
        not flag for flag in getattr(config, "limits_from_model", (False, False, False)))
    values = {}
    for field, given, model in (("position_lower", lower_given, lower_m),
                                ("position_upper", upper_given, upper_m),
                                ("rate_limits", rates_given, rates_m)):
        ours = np.array(getattr(config, field), dtype=float)
        for i, name in enumerate(names):
            m = float(model[i])
            if not given:
                if not _m.isfinite(m) or (field == "rate_limits" and not m > 0):
                    raise ValueError(f"joint {i + 1} ({name}) has no finite {field} in the "
                                     f"model ({m!r}); give {field} in the ControllerConfig")
                continue
            beyond = (ours[i] > m if field == "rate_limits"
                      else ours[i] < m if field == "position_lower" else ours[i] > m)
            if beyond:
                raise ValueError(f"{field}[{i}] = {float(ours[i])!r} is beyond the model's "
                                 f"{m!r} for joint {i + 1} ({name})")
        values[field] = tuple(float(x) for x in (ours if given else model))
    return dataclasses.replace(config, arm=arm.fit_arm_kinematics(plant, handles), **values)


def _check_port_size(name, port, size):
    if port.size() != size:
        raise ValueError(f"{name} must be a port of size {size}, got size {port.size()} "
                         f"({port.get_name()!r})")


def make_simulation(scenario, meshcat=None, *, log=True, controller=None, command=None):
    """Build the simulation diagram of ``scenario``: a station and what drives it.

    Systems (by name): ``station`` (:func:`wristdrake.station.make_station`: the
    arm, kinematic or dynamic, with its ``integrator``, ``scene_graph`` and, for
    the dynamic arm, ``plant``), ``command`` (:class:`TwistSchedule`),
    ``controller`` (:class:`WristRateController`) and, with ``log``,
    VectorLogSinks ``log_q``, ``log_rates``, ``log_tip``, ``log_mode``,
    ``log_scale``, ``log_status`` and ``log_fault`` (for the dynamic arm also
    ``log_qd`` and ``log_u``) sampling at the control period. The controller reads
    the station's ``joint_positions`` (kinematic, or dynamic with
    ``plant.feedback: measured``) or ``desired_positions`` (dynamic, ``desired``).

    Args:
        scenario: a :class:`wristdrake.scenario.Scenario`.
        meshcat: a pydrake Meshcat; when given, a MeshcatVisualizer is added.
        log: add the loggers.
        controller: a LeafSystem with the controller's ports (``commanded_twist``
            and ``joint_positions`` in; ``joint_rates``, ``mode``, ``scale``,
            ``status`` and ``fault`` out) to use instead of a
            :class:`WristRateController` built from the scenario (baselines).
        command: a LeafSystem with a ``commanded_twist`` output (6) to use instead
            of the scenario's :class:`TwistSchedule` (an operator, say).

    Returns:
        :class:`Simulation`.

    Raises:
        ValueError (:class:`wristdrake.scenario.ScenarioError`): the scenario or
            model does not fit (named in the message).
    """
    from wristdrake import station as st

    scen.check_scenario(scenario)
    period = scenario.controller.period
    built = st.make_station(scenario, meshcat)
    builder = DiagramBuilder()
    station = builder.AddNamedSystem("station", built.diagram)
    if command is None:
        command = TwistSchedule(scenario.command_segments())
    command = builder.AddNamedSystem("command", command)
    if controller is None:
        controller = WristRateController(built.setup.config)
    controller = builder.AddNamedSystem("controller", controller)
    feedback = ("desired_positions" if built.dynamic and scenario.plant.feedback == "desired"
                else "joint_positions")
    builder.Connect(command.GetOutputPort("commanded_twist"),
                    controller.GetInputPort("commanded_twist"))
    builder.Connect(station.GetOutputPort(feedback), controller.GetInputPort("joint_positions"))
    builder.Connect(controller.GetOutputPort("joint_rates"), station.GetInputPort("joint_rates"))

    loggers = {}
    if log:
        ports = [("q", station.GetOutputPort("joint_positions")),
                 ("rates", controller.GetOutputPort("joint_rates")),
                 ("tip", station.GetOutputPort("tip_position")),
                 ("mode", controller.GetOutputPort("mode")),
                 ("scale", controller.GetOutputPort("scale")),
                 ("status", controller.GetOutputPort("status")),
                 ("fault", controller.GetOutputPort("fault"))]
        if built.dynamic:
            ports += [("qd", station.GetOutputPort("desired_positions")),
                      ("u", station.GetOutputPort("joint_torques"))]
        for key, port in ports:
            sink = LogVectorOutput(port, builder, period)
            sink.set_name(f"log_{key}")
            loggers[key] = sink

    diagram = builder.Build()
    diagram.set_name("wristdrake_simulation")
    setup = built.setup
    return Simulation(diagram=diagram, plant=built.plant, arm=built.arm,
                      scene_graph=built.scene_graph, command=command, controller=controller,
                      integrator=built.integrator, loggers=loggers, scenario=scenario,
                      lower=setup.lower, upper=setup.upper, rate_limits=setup.rate_limits,
                      kinematics=setup.kinematics, meshcat=meshcat,
                      visualizer=built.visualizer, station=built)


def resolve_arm(scenario, *, check_initial=True):
    """The arm, limits and controller configuration of ``scenario``: see
    :func:`wristdrake.station.resolve_arm`."""
    from wristdrake import station as st
    return st.resolve_arm(scenario, check_initial=check_initial)


def num_steps(scenario):
    """Control steps in the run: rows are t = 0 ... N h with N h <= duration."""
    return int(math.floor(scenario.duration / scenario.controller.period + 1e-9))


def simulate(scenario, meshcat=None, *, sim=None, monitor=None, realtime=None):
    """Run ``scenario`` and return its :class:`RunLog`.

    The controller's outputs are discrete state updated at t_k; a log sink
    sampling at t_k sees them as they were before that update, so the runner
    simulates one period past the end and pairs q_k with the sample taken at
    t_{k+1} (the rates computed from q_k). The tip is the station's. A
    ``monitor`` (a function of the root context returning an EventStatus) is
    called by the simulator every step (progress, a real-time display);
    ``realtime`` sets the simulator's target real-time rate.
    """
    if sim is None:
        sim = make_simulation(scenario, meshcat)
    h = scenario.controller.period
    n = num_steps(scenario)
    simulator = Simulator(sim.diagram, sim.create_context())
    if monitor is not None:
        simulator.set_monitor(monitor)
    if realtime:
        simulator.set_target_realtime_rate(realtime)
    simulator.Initialize()
    simulator.AdvanceTo((n + 1) * h)
    return read_logs(sim, simulator.get_context(), n)


def read_logs(sim, root_context, n):
    """Assemble the :class:`RunLog` of the first ``n + 1`` steps from the loggers."""
    data = {k: sink.FindLog(root_context).data() for k, sink in sim.loggers.items()}
    times = sim.loggers["q"].FindLog(root_context).sample_times()
    if len(times) < n + 2:
        raise RuntimeError(f"expected {n + 2} log samples, got {len(times)}")

    def ctrl(key):
        return data[key][:, 1:n + 2].T

    return RunLog(
        t=times[:n + 1].copy(),
        q=data["q"][:, :n + 1].T.copy(),
        v=ctrl("rates").copy(),
        tip=data["tip"][:, :n + 1].T.copy(),
        mode=ctrl("mode")[:, 0].copy(),
        scale=ctrl("scale")[:, 0].copy(),
        status=ctrl("status")[:, 0].copy(),
        fault=ctrl("fault")[:, 0].copy(),
        scenario=sim.scenario, lower=sim.lower.copy(), upper=sim.upper.copy(),
        rate_limits=sim.rate_limits.copy(), kinematics=sim.kinematics,
        qd=data["qd"][:, :n + 1].T.copy() if "qd" in data else None,
        u=data["u"][:, :n + 1].T.copy() if "u" in data else None,
        effort_limits=(sim.station.effort_limits.copy()
                       if sim.station is not None and sim.station.dynamic else None))
