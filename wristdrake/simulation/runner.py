"""Diagram factories and the scenario runner.

- :func:`add_wrist_controller`: the controller alone, wired to a user's plant.
- :func:`add_closed_loop`: station + command + controller, wired, into a builder.
- :func:`make_simulation`: command schedule + controller + integrator + plant +
  SceneGraph + probe tip + loggers (and Meshcat when one is passed), from a scenario.
- :func:`simulate`: runs a scenario and returns a :class:`RunLog`.
- :func:`run`: runs a built simulation again, from new initial positions, command
  segments, controller parameters or duration, without rebuilding it.
"""

import copy
import dataclasses
import math

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem, OutputPort, PortDataType
from pydrake.systems.primitives import LogVectorOutput, Multiplexer

from wristdrake import outputs
from wristdrake.arms import fit
from wristdrake.arms import model as arm
from wristdrake.control.controller import ControllerConfig, WristRateController
from wristdrake.control.status import MODE_NAMES, status_names
from wristdrake.scenarios import scenario as scen
from wristdrake.simulation import command as systems
from wristdrake.station import station as st
from wristdrake.station.integrator import JointRateIntegrator

LOG_COLUMNS = (
    "t",
    "q1",
    "q2",
    "q3",
    "q4",
    "q5",
    "q6",
    "v1",
    "v2",
    "v3",
    "v4",
    "v5",
    "v6",
    "tip_x",
    "tip_y",
    "tip_z",
    "mode",
    "scale",
    "status",
    "fault",
)
# The column after LOG_COLUMNS: the status bits by name (wristdrake.control.status.status_names:
# "arm_damped|settling", empty for none); the numeric status column stays as it was.
STATUS_NAMES_COLUMN = "status_names"
# Columns a dynamic run adds after LOG_COLUMNS and STATUS_NAMES_COLUMN: the servo's
# desired angles (rad) and the joint torques applied (N m); q1..q6 are then the plant's
# measured angles.
DYNAMIC_COLUMNS = tuple(f"qd{i}" for i in range(1, 7)) + tuple(f"u{i}" for i in range(1, 7))
# The column a run with controller.singular_tolerance_deg > 0 adds last: how far the
# hand's orientation at each step lies from the exact commanded path (deg).
TOLERANCE_COLUMNS = ("orientation_deviation_deg",)
# Columns written as integers; logs written before status and fault existed end at scale.
_INT_COLUMNS = ("mode", "status", "fault")


@dataclasses.dataclass
class _RunState:
    """What a run of a built simulation changes, in one record :func:`run` replaces."""

    scenario: scen.Scenario
    setup: st.ArmSetup
    simulator: object = None
    # A copy of ``scenario`` as stored, that :func:`run` checks a rerun against: an
    # in-place change to ``sim.scenario`` (a plain dataclass) is a change to check,
    # not a new built simulation.
    built: scen.Scenario = dataclasses.field(init=False)

    def __post_init__(self):
        self.built = copy.deepcopy(self.scenario)


@dataclasses.dataclass(frozen=True)
class Simulation:
    """A built simulation diagram and handles to its parts (named as in the diagram).

    Frozen: the parts are those built. The limits have one copy, the :attr:`setup` of the
    scenario last run (:attr:`scenario`; at first the built one), which :func:`run`
    resolves once and replaces as a whole; ``lower``, ``upper``, ``rate_limits`` and
    ``kinematics`` read it.
    """

    diagram: object
    plant: object
    arm: arm.ArmHandles
    scene_graph: object
    command: object
    controller: object
    integrator: JointRateIntegrator
    logger: object
    log_slices: dict
    station: st.Station
    meshcat: object = None
    visualizer: object = None
    _state: _RunState = dataclasses.field(default=None, repr=False, compare=False)

    @property
    def scenario(self):
        """The scenario last run (at first the one built)."""
        return self._state.scenario

    @property
    def setup(self):
        """The :class:`~wristdrake.station.station.ArmSetup` of :attr:`scenario`."""
        return self._state.setup

    @property
    def simulator(self):
        """The Simulator :func:`run` keeps and reuses (None before the first run)."""
        return self._state.simulator

    @property
    def lower(self):
        return self.setup.lower

    @property
    def upper(self):
        return self.setup.upper

    @property
    def rate_limits(self):
        return self.setup.rate_limits

    @property
    def kinematics(self):
        return self.setup.kinematics

    def initial_positions(self):
        """The start (rad) of :attr:`scenario`, clipped to the limits."""
        return np.clip(np.array(self.scenario.initial_positions), self.lower, self.upper)

    def create_context(self):
        """A context of the diagram with the arm at the scenario's initial state."""
        context = self.diagram.CreateDefaultContext()
        st.set_initial_state(self.station, context, self.initial_positions())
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
        kinematics: the arm's :class:`wristdrake.arms.kinematics.ArmKinematics`.
        qd: dynamic arm only: the servo's desired angles (rad), (N, 6); q is measured.
        u: dynamic arm only: the joint torques applied (N m), (N, 6), at t.
        effort_limits: dynamic arm only: the actuators' effort limits (N m).
        orientation_deviation: with ``controller.singular_tolerance_deg`` > 0
            only: the controller's distance of the hand's orientation at q from
            the exact commanded path (rad), (N,); None otherwise.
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
    orientation_deviation: np.ndarray = None

    def table(self):
        """The log as an (N, 18) array in :data:`LOG_COLUMNS` order."""
        return np.column_stack([self.t, self.q, self.v, self.tip, self.mode, self.scale])

    def write_csv(self, path):
        """Write ``log.csv``: header :data:`LOG_COLUMNS`, ``status_names`` (the status
        bits by name, :func:`wristdrake.control.status.status_names`), for a dynamic run
        :data:`DYNAMIC_COLUMNS` and with ``singular_tolerance_deg`` > 0
        :data:`TOLERANCE_COLUMNS`; one row per step.

        The file is written under a temporary name in the same folder and renamed
        when complete, so an interrupted write leaves no truncated ``path``.
        """
        rows = self.table()
        ints = np.column_stack([self.status, self.fault]).astype(np.int64)
        dynamic = self.qd is not None
        extra = np.column_stack([self.qd, self.u]) if dynamic else np.zeros((len(rows), 0))
        tube = self.orientation_deviation is not None
        if tube:
            extra = np.column_stack([extra, np.degrees(self.orientation_deviation)])
        header = (
            LOG_COLUMNS
            + (STATUS_NAMES_COLUMN,)
            + (DYNAMIC_COLUMNS if dynamic else ())
            + (TOLERANCE_COLUMNS if tube else ())
        )
        with outputs.atomic_open(path) as f:
            f.write(",".join(header) + "\n")
            for row, (status, fault), more in zip(rows, ints, extra):
                f.write(",".join(_fmt(x) for x in row[:16]))
                f.write(f",{int(row[16])},{_fmt(row[17])},{status},{fault},{status_names(status)}")
                if dynamic or tube:
                    f.write("," + ",".join(_fmt(x) for x in more))
                f.write("\n")

    def mode_names(self):
        """The mode of each row as text."""
        return [MODE_NAMES[int(m)] for m in self.mode]


def _fmt(x):
    return repr(float(x))


def read_csv(path):
    """Read a ``log.csv`` written by :meth:`RunLog.write_csv` into a dict of arrays.

    ``mode``, ``status`` and ``fault`` are integer arrays, the others float; the
    ``status_names`` text column is not returned (it is ``status`` by name). A log
    written before the ``status`` and ``fault`` columns existed (ending at
    ``scale``), or before ``status_names`` did, reads without those keys; a dynamic
    run's log has :data:`DYNAMIC_COLUMNS` too, and a run with
    ``singular_tolerance_deg`` > 0 :data:`TOLERANCE_COLUMNS` last.

    Raises:
        ValueError: a header that is not one of those forms, naming the file.
    """
    with open(path) as f:
        header = f.readline().strip().split(",")
    old = list(LOG_COLUMNS[: LOG_COLUMNS.index("scale") + 1])
    named = list(LOG_COLUMNS + (STATUS_NAMES_COLUMN,))
    forms = [list(LOG_COLUMNS), old, list(LOG_COLUMNS + DYNAMIC_COLUMNS), named]
    for more in (DYNAMIC_COLUMNS, TOLERANCE_COLUMNS, DYNAMIC_COLUMNS + TOLERANCE_COLUMNS):
        forms.append(named + list(more))
    if header not in forms:
        raise ValueError(f"{str(path)!r} is not a wristdrake log.csv: header {','.join(header)!r}")
    numeric = [i for i, name in enumerate(header) if name != STATUS_NAMES_COLUMN]
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2, usecols=numeric)
    if data.size == 0:
        data = np.zeros((0, len(numeric)))
    return {
        header[i]: (data[:, k].astype(np.int64) if header[i] in _INT_COLUMNS else data[:, k])
        for k, i in enumerate(numeric)
    }


def add_wrist_controller(
    builder, plant, handles, *, config, twist_source=None, positions_source=None, name="controller"
):
    """Add a :class:`WristRateController` for the arm ``handles`` in a user's diagram.

    The controller reads the arm's six joint angles; by default they are taken
    from ``plant``'s state output through a selector of the arm's joints, so it
    works with a plant that holds more than the arm. Its ``joint_rates`` output
    is the user's to connect (to an integrator, a velocity servo, ...).

    Args:
        builder: a DiagramBuilder that holds ``plant``.
        plant: a finalized MultibodyPlant that holds the arm.
        handles: the :class:`wristdrake.arms.ArmHandles` from :func:`wristdrake.arms.add_arm`.
        config: a :class:`wristdrake.control.controller.ControllerConfig`.
        twist_source: an output port of size 6 to connect to ``commanded_twist``.
        positions_source: an output port of size 6 to connect to
            ``joint_positions`` instead of the plant's state.
        name: the controller's name in the diagram.

    The arm's kinematics are read from ``plant`` (:func:`wristdrake.arms.fit.fit_arm_kinematics`)
    and replace ``config.arm``; the limits ``config`` does not give are the model's, and
    the ones it gives (in the model's joint convention) must lie within the model's
    (:func:`model_limits_config`).

    Returns:
        The controller system.

    Raises:
        TypeError: a ``builder`` that is not a DiagramBuilder, a ``config`` that is not a
            ControllerConfig, a source that is not an output port (each named).
        ValueError: a source port of the wrong size or of a system not in ``builder``, a
            ``plant`` not in ``builder`` (when its state is read), a ``name`` (or its
            ``NAME_joint_selector``) the builder already holds, or an arm outside
            the class; nothing is added to ``builder`` then.
    """
    # Every check before the first system is added: a refused call leaves the
    # builder as it was, so the corrected call can be made on the same builder.
    if not isinstance(builder, DiagramBuilder):
        raise TypeError(f"builder must be a DiagramBuilder, got {type(builder).__name__}")
    if not isinstance(config, ControllerConfig):
        raise TypeError(
            f"config must be a ControllerConfig (ControllerConfig(**values) for a "
            f"mapping), got {type(config).__name__}"
        )
    config = model_limits_config(config, plant, handles)
    held = builder.GetSystems()
    if twist_source is not None:
        _check_source("twist_source", twist_source, held)
    if positions_source is not None:
        _check_source("positions_source", positions_source, held)
    elif not any(system is plant for system in held):
        raise ValueError(
            "plant is not a system of this builder, so its state cannot be read; add it "
            "to the builder, or give positions_source"
        )
    if not isinstance(name, str) or not name:
        raise ValueError(f"name must be a non-empty string, got {name!r}")
    selector_name = f"{name}_joint_selector"
    for taken in (name,) if positions_source is not None else (name, selector_name):
        if builder.HasSubsystemNamed(taken):
            raise ValueError(
                f"name {name!r}: the builder already holds a system named {taken!r}; "
                "pass another name"
            )
    controller = builder.AddNamedSystem(name, WristRateController(config))
    if twist_source is not None:
        builder.Connect(twist_source, controller.get_input_port(0))
    if positions_source is None:
        from pydrake.systems.primitives import MatrixGain

        nx = plant.num_multibody_states()
        selector = np.zeros((6, nx))
        for i, joint in enumerate(handles.joints):
            selector[i, joint.position_start()] = 1.0
        gain = builder.AddNamedSystem(selector_name, MatrixGain(selector))
        builder.Connect(plant.get_state_output_port(), gain.get_input_port())
        positions_source = gain.get_output_port()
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
        not flag for flag in getattr(config, "limits_from_model", (False, False, False))
    )
    values = {}
    for field, given, model in (
        ("position_lower", lower_given, lower_m),
        ("position_upper", upper_given, upper_m),
        ("rate_limits", rates_given, rates_m),
    ):
        ours = np.array(getattr(config, field), dtype=float)
        for i, name in enumerate(names):
            m = float(model[i])
            if not given:
                if not _m.isfinite(m) or (field == "rate_limits" and not m > 0):
                    raise ValueError(
                        f"joint {i + 1} ({name}) has no finite {field} in the "
                        f"model ({m!r}); give {field} in the ControllerConfig"
                    )
                continue
            beyond = (
                ours[i] > m
                if field == "rate_limits"
                else ours[i] < m
                if field == "position_lower"
                else ours[i] > m
            )
            if beyond:
                raise ValueError(
                    f"{field}[{i}] = {float(ours[i])!r} is beyond the model's "
                    f"{m!r} for joint {i + 1} ({name})"
                )
        values[field] = tuple(float(x) for x in (ours if given else model))
    return dataclasses.replace(config, arm=fit.fit_arm_kinematics(plant, handles), **values)


def _check_source(name, port, held, size=6):
    """``port`` of the argument ``name``: an output port of size ``size`` of one of the
    systems ``held`` (the builder's), else a TypeError or ValueError naming ``name``."""
    if not isinstance(port, OutputPort):
        raise TypeError(f"{name} must be an output port (system.get_output_port()), got {port!r}")
    system = port.get_system()
    if not any(s is system for s in held):
        raise ValueError(
            f"{name}: the port {port.get_name()!r} is of a system that is not in this "
            f"builder ({system.get_name() or type(system).__name__!r}); add that system "
            f"to the builder first"
        )
    vector = port.get_data_type() == PortDataType.kVectorValued
    if not vector or port.size() != size:
        got = f"size {port.size()}" if vector else "an abstract-valued port"
        raise ValueError(f"{name} must be a port of size {size}, got {got} ({port.get_name()!r})")


def add_closed_loop(builder, scenario, meshcat=None, *, controller=None, command=None):
    """Add the closed loop of ``scenario`` to ``builder``: ``station``, ``command`` and
    ``controller`` (named so), wired as :func:`make_simulation` describes.

    Args: as :func:`make_simulation`'s.

    Returns:
        (the :class:`wristdrake.station.station.Station` built, and the station, command and
        controller systems as added).

    Raises:
        ValueError (:class:`wristdrake.scenarios.scenario.ScenarioError`): the scenario or
            model does not fit (named in the message).
    """
    built = st.make_station(scenario, meshcat)  # checks the scenario, resolves it once
    station = builder.AddNamedSystem("station", built.diagram)
    if command is None:
        command = systems.make_command_source(scenario.command_segments())
    command = builder.AddNamedSystem("command", command)
    if controller is None:
        controller = WristRateController(built.setup.config)
    elif callable(controller) and not isinstance(controller, LeafSystem):
        controller = controller(built.setup)  # made from the station's resolved setup
    controller = builder.AddNamedSystem("controller", controller)
    feedback = (
        "desired_positions"
        if built.dynamic and scenario.plant.feedback == "desired"
        else "joint_positions"
    )
    builder.Connect(systems.command_output(command), controller.GetInputPort("commanded_twist"))
    builder.Connect(station.GetOutputPort(feedback), controller.GetInputPort("joint_positions"))
    builder.Connect(controller.GetOutputPort("joint_rates"), station.GetInputPort("joint_rates"))
    return built, station, command, controller


def make_simulation(scenario, meshcat=None, *, log=True, controller=None, command=None):
    """Build the simulation diagram of ``scenario``: a station and what drives it.

    Systems (by name): ``station`` (:func:`wristdrake.station.station.make_station`: the
    arm, kinematic or dynamic, with its ``integrator``, ``scene_graph`` and, for
    the dynamic arm, ``plant``), ``command`` (a Drake ``TrajectorySource`` of the
    scenario's segments, :func:`wristdrake.simulation.command.make_command_source`),
    ``controller`` (:class:`WristRateController`) and, with ``log``, one
    ``VectorLogSink`` ``log`` sampling at the control period, fed by a C++
    ``Multiplexer`` ``log_columns`` of the joint positions, the controller's rates,
    mode, scale, status and fault (for the dynamic arm also the servo's desired
    angles and the joint torques); :attr:`Simulation.log_slices` names its rows.
    The tip is not logged: :func:`read_logs` computes it from the logged angles
    with the arm's kinematics, as the station's ``tip_position`` does. The controller reads
    the station's ``joint_positions`` (kinematic, or dynamic with
    ``plant.feedback: measured``) or ``desired_positions`` (dynamic, ``desired``).

    Args:
        scenario: a :class:`wristdrake.scenarios.scenario.Scenario`.
        meshcat: a pydrake Meshcat; when given, a MeshcatVisualizer is added.
        log: add the loggers.
        controller: a LeafSystem with the controller's ports (``commanded_twist``
            and ``joint_positions`` in; ``joint_rates``, ``mode``, ``scale``,
            ``status`` and ``fault`` out) to use instead of a
            :class:`WristRateController` built from the scenario (baselines), or a
            function of the station's :class:`~wristdrake.station.station.ArmSetup`
            returning one (the model parsed once, for the station and the controller).
        command: a LeafSystem with a ``commanded_twist`` output (6) to use instead
            of the scenario's schedule (an operator, say).

    Returns:
        :class:`Simulation`.

    Raises:
        ValueError (:class:`wristdrake.scenarios.scenario.ScenarioError`): the scenario or
            model does not fit (named in the message).
    """
    builder = DiagramBuilder()
    built, station, command, controller = add_closed_loop(
        builder, scenario, meshcat, controller=controller, command=command
    )
    period = scenario.controller.period

    logger, slices = None, {}
    if log:
        ports = [
            ("q", station.GetOutputPort("joint_positions")),
            ("rates", controller.GetOutputPort("joint_rates")),
            ("mode", controller.GetOutputPort("mode")),
            ("scale", controller.GetOutputPort("scale")),
            ("status", controller.GetOutputPort("status")),
            ("fault", controller.GetOutputPort("fault")),
        ]
        if built.dynamic:
            ports += [
                ("qd", station.GetOutputPort("desired_positions")),
                ("u", station.GetOutputPort("joint_torques")),
            ]
        if logs_tube(scenario) and controller.HasOutputPort("orientation_deviation"):
            ports.append(("deviation", controller.GetOutputPort("orientation_deviation")))
        sizes = [port.size() for _, port in ports]
        mux = builder.AddNamedSystem("log_columns", Multiplexer(sizes))
        start = 0
        for i, ((key, port), size) in enumerate(zip(ports, sizes)):
            builder.Connect(port, mux.get_input_port(i))
            slices[key] = slice(start, start + size)
            start += size
        logger = LogVectorOutput(mux.get_output_port(), builder, period)
        logger.set_name("log")

    diagram = builder.Build()
    diagram.set_name("wristdrake_simulation")
    return Simulation(
        diagram=diagram,
        plant=built.plant,
        arm=built.arm,
        scene_graph=built.scene_graph,
        command=command,
        controller=controller,
        integrator=built.integrator,
        logger=logger,
        log_slices=slices,
        meshcat=meshcat,
        visualizer=built.visualizer,
        station=built,
        # A copy: a later change to the caller's scenario object is a
        # new scenario for run() to check, not a silent edit of this one.
        _state=_RunState(copy.deepcopy(scenario), built.setup),
    )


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
    ``realtime`` sets the simulator's target real-time rate. A ``sim`` given must be
    built for this very scenario (equal field by field; another is a
    :class:`~wristdrake.scenarios.scenario.ScenarioError` naming the first field that differs:
    :func:`run` reruns a built simulation with a changed scenario).
    """
    if sim is None:
        sim = make_simulation(scenario, meshcat)
    else:
        where = _first_difference(scenario, sim.scenario)
        if where is not None:
            field, mine, built = where
            raise scen.ScenarioError(
                f"{field} is {mine!r} here but {built!r} in the scenario the simulation "
                f"was built for; build one for it (make_simulation), or rerun the built one "
                f"with simulation.run(sim, scenario)"
            )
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


def logs_tube(scenario):
    """True when a simulation of ``scenario`` logs the orientation deviation
    (``controller.singular_tolerance_deg`` > 0, :data:`TOLERANCE_COLUMNS`)."""
    return scenario.controller.singular_tolerance_deg > 0


def _first_difference(a, b, prefix=""):
    """(field path, a's value, b's value) of the first field where dataclasses ``a`` and
    ``b`` differ (nested blocks by their dotted path), or None when they are equal."""
    if not (dataclasses.is_dataclass(a) and type(a) is type(b)):
        return None if _equal(a, b) else (prefix.rstrip(".") or "scenario", a, b)
    for field in dataclasses.fields(a):
        x, y = getattr(a, field.name), getattr(b, field.name)
        if dataclasses.is_dataclass(x) and type(x) is type(y):
            found = _first_difference(x, y, f"{prefix}{field.name}.")
            if found is not None:
                return found
        elif not _equal(x, y):
            return f"{prefix}{field.name}", x, y
    return None


def _equal(x, y):
    try:
        return bool(x == y)
    except ValueError:  # numpy arrays: elementwise
        return bool(np.array_equal(x, y))


# Scenario fields that run() may change without a rebuild; any other must be the built one's.
RERUN_FIELDS = ("name", "duration", "initial_positions_deg", "command", "controller")


def run(
    sim, scenario=None, *, initial_positions=None, segments=None, controller=None, duration=None
):
    """Run the built simulation ``sim`` again and return its :class:`RunLog`.

    The diagram is not rebuilt: its simulator (kept in ``sim``) gets a new default
    context (the integrator's positions and history, the controller's outputs
    and memory, the dynamic plant's state, the log, all as built), the
    integrator (and the dynamic plant) the new start, the command source the new
    segments and the controller the new parameters. The log is the one a
    fresh ``simulate(make_simulation(new_scenario))`` gives, to the last bit.

    Args:
        sim: a :class:`Simulation` from :func:`make_simulation` (with ``log``).
        scenario: the scenario to run (default: ``sim.scenario``); it may differ
            from the built one only in :data:`RERUN_FIELDS` (name, duration,
            initial angles, command, controller block except ``period``, and
            ``singular_tolerance_deg`` only between values > 0, or 0 and 0:
            :func:`logs_tube`).
        initial_positions: six joint angles (rad, model convention) replacing the
            scenario's ``initial_positions_deg`` (stored there in degrees; the run
            starts from that scenario's angles, as a fresh build of it does).
        segments: [(start s, twist [wx, wy, wz, vx, vy, vz] rad/s, m/s)]
            replacing the scenario's command.
        controller: a :class:`wristdrake.scenarios.scenario.ControllerScenario` replacing
            the scenario's controller block (same ``period``).
        duration: the run's duration (s).

    Returns:
        :class:`RunLog`; ``sim.scenario`` (and ``sim.setup``, whose limits
        ``sim.rate_limits`` reads) become the run's.

    Raises:
        ValueError (:class:`wristdrake.scenarios.scenario.ScenarioError`): a value that does
            not fit, named; a change that needs a rebuild (another model, plant,
            integrator, position limits or period), named.
    """
    if sim.logger is None:
        raise ValueError("this simulation was built with log=False: it has no log to run")
    # The run's own copy (a change to the caller's object later is not this run's).
    s = copy.deepcopy(sim.scenario if scenario is None else scenario)
    scen.check_is_scenario(s, "run")
    if initial_positions is not None:
        q0 = np.asarray(initial_positions, dtype=float).reshape(-1)
        if q0.shape != (6,) or not np.all(np.isfinite(q0)):
            raise scen.ScenarioError(
                f"initial_positions must be 6 finite angles (rad), got {initial_positions!r}"
            )
        s.initial_positions_deg = [math.degrees(x) for x in q0]
    if segments is not None:
        s.command = [
            scen.CommandSegment(start=float(t), twist=[float(x) for x in w]) for t, w in segments
        ]
    if controller is not None:
        s.controller = controller
    if duration is not None:
        s.duration = duration
    built = sim._state.built
    for field in dataclasses.fields(scen.Scenario):
        if field.name not in RERUN_FIELDS and getattr(s, field.name) != getattr(built, field.name):
            raise scen.ScenarioError(
                f"{field.name} differs from the built simulation's; build a new one "
                f"(make_simulation) for it"
            )
    if s.controller.period != built.controller.period:
        raise scen.ScenarioError(
            f"controller.period {s.controller.period!r} s differs from the built "
            f"simulation's {built.controller.period!r} s; build a new one for it"
        )
    if logs_tube(s) != logs_tube(built):
        raise scen.ScenarioError(
            f"controller.singular_tolerance_deg {s.controller.singular_tolerance_deg!r} "
            f"with the built simulation's {built.controller.singular_tolerance_deg!r}: "
            f"0 and > 0 log different columns; build a new one for it"
        )
    scen.check_scenario(s)
    setup = sim.station.model.resolve(s)  # the model parsed at the build, not again
    q0 = np.clip(np.array(s.initial_positions), setup.lower, setup.upper)
    if isinstance(sim.controller, WristRateController):
        sim.controller.set_config(setup.config)
    elif s.controller != built.controller:
        raise scen.ScenarioError(
            f"the controller {sim.controller.get_name()!r} takes no controller parameters"
        )
    if s.command != built.command:
        systems.set_command_segments(sim.command, s.command_segments())

    dynamic = sim.station.dynamic
    if dynamic:
        # The servo gains as a fresh build of s sets them (by default they depend on the
        # start pose's inertia): the plant's default parameters, which the new context
        # below puts in force.
        sim.station.model.set_servo_gains(s)
    # A new default context: every state, parameter, cache entry and log as built
    # (the dynamic plant keeps its last step's actuation where a reused context
    # would still show it at t = 0).
    context = sim.diagram.CreateDefaultContext()
    simulator = sim.simulator
    if simulator is None:
        simulator = Simulator(sim.diagram, context)
    else:
        simulator.reset_context(context)
    sim.integrator.set_positions(sim.integrator.GetMyMutableContextFromRoot(context), q0)
    st.set_initial_state(sim.station, context, q0)
    object.__setattr__(sim, "_state", _RunState(s, setup, simulator))
    h = s.controller.period
    n = num_steps(s)
    simulator.Initialize()
    simulator.AdvanceTo((n + 1) * h)
    return read_logs(sim, context, n)


def read_logs(sim, root_context, n):
    """Assemble the :class:`RunLog` of the first ``n + 1`` steps from the log sink.

    The sink's rows are split by :attr:`Simulation.log_slices`; the tip is the
    arm's :meth:`~wristdrake.arms.kinematics.ArmKinematics.tip_position` of each logged
    q (the station's ``tip_position`` output, computed only for the rows kept).
    """
    if sim.logger is None:
        raise ValueError("this simulation was built with log=False: it has no log")
    sink_log = sim.logger.FindLog(root_context)
    table = sink_log.data()
    times = sink_log.sample_times()
    if len(times) < n + 2:
        raise RuntimeError(f"expected {n + 2} log samples, got {len(times)}")
    data = {k: table[cols] for k, cols in sim.log_slices.items()}
    q = data["q"][:, : n + 1].T.copy()
    tip = np.array([sim.kinematics.tip_position(row) for row in q]).reshape(-1, 3)

    def ctrl(key):
        return data[key][:, 1 : n + 2].T

    return RunLog(
        t=times[: n + 1].copy(),
        q=q,
        v=ctrl("rates").copy(),
        tip=tip,
        mode=ctrl("mode")[:, 0].copy(),
        scale=ctrl("scale")[:, 0].copy(),
        status=ctrl("status")[:, 0].copy(),
        fault=ctrl("fault")[:, 0].copy(),
        scenario=sim.scenario,
        lower=sim.lower.copy(),
        upper=sim.upper.copy(),
        rate_limits=sim.rate_limits.copy(),
        kinematics=sim.kinematics,
        qd=data["qd"][:, : n + 1].T.copy() if "qd" in data else None,
        u=data["u"][:, : n + 1].T.copy() if "u" in data else None,
        effort_limits=sim.station.effort_limits,
        orientation_deviation=ctrl("deviation")[:, 0].copy() if "deviation" in data else None,
    )
