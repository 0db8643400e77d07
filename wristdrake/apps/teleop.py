"""``wristdrake teleop``: drive the arm's hand by hand in Meshcat, in real time.

The operator commands the hand twist [wx, wy, wz, vx, vy, vz] in hand axes
(rad/s, m/s) with six Meshcat sliders, the keyboard (each key moves a slider by
one step) or a gamepad; buttons switch the method (resolved rate / coordinated),
reset the pose and stop, a slider sets ``singular_tolerance_deg`` (0 to 5 deg,
docs/controller.md). The controls panel also shows, live, the controller's
mode, the scale factor G and theta5.

Key bindings (also written in the controls' names in the Meshcat panel):

==========  ============================  ==========
key         effect                        step
==========  ============================  ==========
Q / A       wx + / -                      0.05 rad/s
W / S       wy + / -                      0.05 rad/s
E / D       wz + / -                      0.05 rad/s
U / J       vx + / -                      0.02 m/s
I / K       vy + / -                      0.02 m/s
O / L       vz + / -                      0.02 m/s
Space       zero twist
R           method: resolved rate
C           method: coordinated
H           reset the pose
Esc         stop
==========  ============================  ==========

Gamepad (standard mapping, added to the sliders, full deflection = slider
limit): left stick vx (right +) and vy (up +), right stick wx (right +) and wy
(up +), triggers wz (right +, left -), bumpers vz (right +, left -).

Parts: :class:`OperatorInput` (the operator as a LeafSystem with a
``commanded_twist`` output, in place of the scenario's command),
:class:`MethodSwitchController` (the controller with a method that can be
switched in its Context), :class:`TeleopButtons` (the method, reset and stop
buttons, their clicks in state), :func:`make_teleop` (the diagram, with named
exported ports), :class:`TeleopDisplays` (the live displays) and
:class:`TeleopSession` (the real-time loop: poll the buttons, act, step).
"""

import dataclasses
import math
import threading
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from wristdrake.apps.cli import number
from wristdrake.control import config as params
from wristdrake.control.config import DEG
from wristdrake.control.method_switch import MethodSwitchController
from wristdrake.scenarios import catalog as examples_index
from wristdrake.scenarios import scenario as scen
from wristdrake.scenarios.package_paths import add_package_path_argument, with_package_paths
from wristdrake.simulation import runner as simulation
from wristdrake.station import station
from wristdrake.viz import visualization
from wristdrake.viz.operator import OperatorInput, TeleopButtons

# Read-only displays (sliders the session overwrites).
MODE_DISPLAY = "mode: coord=1"
METHOD_DISPLAY = "method: coord=1"
SCALE_DISPLAY = "G (rate scale)"
THETA5_DISPLAY = "theta5 (deg)"
# The operator's control of controller.singular_tolerance_deg (deg): 0 to 5 by 0.1.
TOLERANCE_SLIDER = ("singular tolerance (deg)", 0.0, 5.0, 0.1)

DISPLAY_PERIOD = 0.125  # s of simulated time between updates of the displays
TRAIL_PERIOD = 1.0 / 16.0  # s between trail dots
# A session this far behind the wall clock (s) paces from the present step on
# (TeleopSession._resync_if_late): no burst of missed steps after a stall.
MAX_LAG_S = 0.1
TRAIL_DOTS = 480  # the trail keeps this many latest dots (30 s)
TRAIL_RADIUS = 0.007  # m, the dots seen from the wider teleop view

# Default start: elbow bent, forearm horizontal, wrist singular (theta5 = 0).
DEFAULT_POSITIONS_DEG = (0.0, 30.0, 60.0, 0.0, 0.0, 0.0)
CAMERA_IN_WORLD = (1.5, 0.95, 1.35)
CAMERA_TARGET = (0.68, 0.15, 0.97)


def default_scenario():
    """The teleop start: elbow bent, forearm horizontal, wrist singular; coordinated."""
    return scen.Scenario(
        name="teleop",
        duration=1.0,
        initial_positions_deg=list(DEFAULT_POSITIONS_DEG),
        command=[scen.CommandSegment(0.0, [0.0] * 6)],
    )


def teleop_scenario(scenario=None):
    """The scenario teleop runs: ``scenario`` (:func:`default_scenario` by default)
    with a zero command (the operator commands), checked.

    Raises:
        ValueError (:class:`wristdrake.scenarios.scenario.ScenarioError`): a value that does not
            fit, named. (The model is checked when the station is built.)
    """
    scenario = _zero_command(scenario)
    scen.check_scenario(scenario)
    return scenario


def _zero_command(scenario):
    """``scenario`` (:func:`default_scenario` by default) with a zero command, unchecked."""
    if scenario is None:
        scenario = default_scenario()
    return dataclasses.replace(
        scenario,
        command=[scen.CommandSegment(0.0, [0.0] * 6)],
        controller=dataclasses.replace(scenario.controller),
    )


# The teleop diagram's exported outputs: (name, system, the system's port).
TELEOP_OUTPUTS = (
    ("commanded_twist", "command", "commanded_twist"),
    ("joint_positions", "station", "joint_positions"),
    ("tip_position", "station", "tip_position"),
    ("joint_rates", "controller", "joint_rates"),
    ("mode", "controller", "mode"),
    ("scale", "controller", "scale"),
    ("method", "buttons", "method"),
    ("resets", "buttons", "resets"),
    ("stops", "buttons", "stops"),
)


@dataclasses.dataclass
class Teleop:
    """A built teleop diagram (:func:`make_teleop`) and handles to its parts.

    Attributes:
        diagram: the Diagram ``teleop``.
        scenario: the scenario in force (its command is zero: the operator commands).
        operator: the :class:`OperatorInput` (system ``command``).
        controller: the :class:`MethodSwitchController` (``controller``).
        buttons: the :class:`TeleopButtons` (``buttons``).
        station: the :class:`wristdrake.station.station.Station` (``station``).
        initial_positions: the start (rad), within the limits.
    """

    diagram: object
    scenario: scen.Scenario
    operator: OperatorInput
    controller: MethodSwitchController
    buttons: TeleopButtons
    station: object
    initial_positions: np.ndarray

    @property
    def integrator(self):
        """The station's :class:`~wristdrake.station.integrator.JointRateIntegrator`."""
        return self.station.integrator

    @property
    def scene_graph(self):
        """The station's SceneGraph."""
        return self.station.scene_graph

    @property
    def arm(self):
        """The station's :class:`wristdrake.arms.model.ArmHandles`."""
        return self.station.arm

    @property
    def lower(self):
        """The joint lower limits in force (rad)."""
        return self.station.setup.lower

    @property
    def upper(self):
        """The joint upper limits in force (rad)."""
        return self.station.setup.upper

    def create_context(self):
        """A context of the diagram with the arm at the scenario's initial state."""
        context = self.diagram.CreateDefaultContext()
        station.set_initial_state(self.station, context)
        return context


def make_teleop(scenario, meshcat, *, method=None):
    """Build the teleop diagram: the station of ``scenario`` driven by the operator.

    .. pydrake_system::

        name: teleop
        output_ports:
        - commanded_twist
        - joint_positions
        - tip_position
        - joint_rates
        - mode
        - scale
        - method
        - resets
        - stops

    Systems (by name): ``command`` (an :class:`OperatorInput`, the sliders, keys
    and gamepad), ``controller`` (a :class:`MethodSwitchController`), ``station``
    (:func:`wristdrake.station.station.make_station`, with a MeshcatVisualizer and the
    hand axes), wired as in :func:`wristdrake.simulation.runner.make_simulation`, and
    ``buttons`` (:class:`TeleopButtons`); no log. The outputs are those systems'
    ports of the same names (:data:`TELEOP_OUTPUTS`). All poll at the control
    period.

    Args:
        scenario: its model, initial pose, limits and controller are used (not its
            command or duration, :func:`teleop_scenario`); None: :func:`default_scenario`.
        meshcat: a pydrake Meshcat; the controls are added to it.
        method: the method at the start; the scenario's by default.

    Returns:
        :class:`Teleop`.

    Raises:
        ValueError: a bad method; (:class:`wristdrake.scenarios.scenario.ScenarioError`) a
            scenario or model that does not fit, named.
    """
    if method is not None:
        params.check_choice("method", method, params.METHODS)
    scenario = _zero_command(scenario)  # checked once, by the station
    period = scenario.controller.period
    builder = DiagramBuilder()
    operator = OperatorInput(meshcat, period=period)

    def controller_of(setup):  # the station's resolved setup: the model parsed once
        config = setup.config
        if method is not None:
            config = dataclasses.replace(config, method=method)
        return MethodSwitchController(config)

    built, station_system, _, controller = simulation.add_closed_loop(
        builder, scenario, meshcat, command=operator, controller=controller_of
    )
    buttons = builder.AddNamedSystem(
        "buttons",
        TeleopButtons(meshcat, method=method or built.setup.config.method, period=period),
    )
    systems = {
        "command": operator,
        "station": station_system,
        "controller": controller,
        "buttons": buttons,
    }
    for name, system, port in TELEOP_OUTPUTS:
        builder.ExportOutput(systems[system].GetOutputPort(port), name)
    diagram = builder.Build()
    diagram.set_name("teleop")
    teleop = Teleop(
        diagram=diagram,
        scenario=scenario,
        operator=operator,
        controller=controller,
        buttons=buttons,
        station=built,
        initial_positions=built.initial_positions,
    )
    visualization.add_hand_axes(teleop)
    return teleop


@dataclasses.dataclass(frozen=True)
class Snapshot:
    """The session's state after a control step (SI units).

    Attributes:
        t: simulated time (s).
        q: joint positions (rad): the station's ``joint_positions``, the pose shown
            (for the dynamic arm the plant's measured angles, not the integrated
            desired ones).
        rates: the joint rates in force (rad/s).
        twist: the operator's command (rad/s, m/s).
        mode: 0 resolved rate, 1 coordinated.
        scale: the factor G.
        method: "resolved_rate" or "coordinated".
        resets: how many times the pose was reset.
    """

    t: float
    q: np.ndarray
    rates: np.ndarray
    twist: np.ndarray
    mode: int
    scale: float
    method: str
    resets: int


class TeleopDisplays:
    """The live, read-only displays of the controls panel: mode, method, G and theta5.

    Sliders the session overwrites (:data:`MODE_DISPLAY`, :data:`METHOD_DISPLAY`,
    :data:`SCALE_DISPLAY`, :data:`THETA5_DISPLAY`), at most once per
    :data:`DISPLAY_PERIOD` of simulated time unless forced. Not a system: the
    session calls :meth:`update` after its steps.

    Args:
        meshcat: a pydrake Meshcat.
        theta5_limits: joint 5's limits (rad), the theta5 slider's range.
    """

    def __init__(self, meshcat, *, theta5_limits):
        self._meshcat = meshcat
        lo5, hi5 = (x / DEG for x in theta5_limits)
        meshcat.AddSlider(MODE_DISPLAY, 0.0, 1.0, 1.0, 0.0)
        meshcat.AddSlider(METHOD_DISPLAY, 0.0, 1.0, 1.0, 0.0)
        meshcat.AddSlider(SCALE_DISPLAY, 0.0, 1.0, 0.001, 1.0)
        meshcat.AddSlider(THETA5_DISPLAY, lo5, hi5, 0.01, 0.0)
        self._last = -math.inf

    def update(self, snap, method, *, force=False):
        """Show :class:`Snapshot` ``snap`` with the method in force ``method``."""
        if not force and snap.t < self._last + DISPLAY_PERIOD:
            return
        self._last = snap.t
        self._meshcat.SetSliderValue(MODE_DISPLAY, float(snap.mode))
        self._meshcat.SetSliderValue(METHOD_DISPLAY, float(params.METHODS.index(method)))
        self._meshcat.SetSliderValue(SCALE_DISPLAY, snap.scale)
        self._meshcat.SetSliderValue(THETA5_DISPLAY, snap.q[4] / DEG)

    def delete(self):
        """Remove the displays from Meshcat."""
        for name in (MODE_DISPLAY, METHOD_DISPLAY, SCALE_DISPLAY, THETA5_DISPLAY):
            self._meshcat.DeleteSlider(name, strict=False)


class TeleopSession:
    """The teleop diagram (:func:`make_teleop`) in Meshcat, stepped in real time.

    Each :meth:`step` polls the buttons (:meth:`TeleopButtons.poll`), does what
    they request (switch the method, reset the pose, stop), advances the
    simulator one control period (paced at ``realtime``) and updates the tip's
    trail and the displays. Everything runs in the thread that made the session
    (Meshcat's), except :meth:`snapshot` and :meth:`stop`, which another thread
    may call.

    Args:
        meshcat: a pydrake Meshcat.
        scenario: its initial pose, limits and controller are used (not its
            command or duration); :func:`default_scenario` by default.
        realtime: target real-time rate (1.0 = wall clock); 0 runs as fast as
            possible.
        method: the method at the start; the scenario's by default.
    """

    def __init__(self, meshcat, scenario=None, *, realtime=1.0, method=None):
        if not (params.is_finite_number(realtime) and realtime >= 0):
            raise ValueError(f"realtime must be a non-negative rate, got {realtime!r}")
        meshcat.Delete(visualization.ROOT)
        self.teleop = make_teleop(scenario, meshcat, method=method)
        self.operator = self.teleop.operator
        self.controller = self.teleop.controller
        self.buttons = self.teleop.buttons
        self._meshcat = meshcat
        self._period = self.teleop.scenario.controller.period
        self._displays = TeleopDisplays(
            meshcat, theta5_limits=(self.teleop.lower[4], self.teleop.upper[4])
        )
        name, lo, hi, step = TOLERANCE_SLIDER
        start = min(max(self.teleop.scenario.controller.singular_tolerance_deg, lo), hi)
        meshcat.AddSlider(name, lo, hi, step, start)
        self._tolerance_deg = None  # the slider value last applied
        meshcat.SetCameraPose(
            camera_in_world=np.array(CAMERA_IN_WORLD), target_in_world=np.array(CAMERA_TARGET)
        )

        self.simulator = Simulator(self.teleop.diagram, self.teleop.create_context())
        self.simulator.set_target_realtime_rate(float(realtime))
        self._realtime = float(realtime)
        self._pace_start = None  # (wall clock s, simulated s) the pacing counts from
        root = self.simulator.get_mutable_context()
        self._controller_context = self.controller.GetMyMutableContextFromRoot(root)
        self._buttons_context = self.buttons.GetMyMutableContextFromRoot(root)
        self._overlay = visualization.TipOverlay(
            meshcat,
            period=TRAIL_PERIOD,
            max_points=TRAIL_DOTS,
            radius=TRAIL_RADIUS,
            X_WB=visualization.base_pose_in_world(self.teleop.station),
        )
        self._lock = threading.Lock()
        self._stopped = False
        self.late_resyncs = 0  # the times pacing restarted after a stall (_resync_if_late)
        self._resets = 0
        self._reset_clicks = 0
        self._snapshot = None
        self.simulator.Initialize()
        self._after_step()

    @property
    def stopped(self):
        """True once the Stop button was pressed or :meth:`stop` called."""
        return self._stopped

    @property
    def scenario(self):
        """The scenario in force (its command is zero: the operator commands)."""
        return self.teleop.scenario

    def stop(self):
        """Stop :meth:`run` before its next step (from any thread)."""
        self._stopped = True

    def set_method(self, method):
        """Switch the controller's method ("resolved_rate" or "coordinated")."""
        self.buttons.set_method(self._buttons_context, method)
        self.controller.set_method(self._controller_context, method)
        self._displays.update(self._snapshot, method, force=True)

    def reset(self):
        """Back to the initial pose with a zero command, a fresh controller and the
        whole station as at the start (:func:`wristdrake.station.station.reset_state`: the
        integrator and, for the dynamic arm, the plant, at rest)."""
        self.operator.set_twist(np.zeros(6))
        station.reset_state(self.teleop.station, self.simulator.get_mutable_context())
        self.controller.reset(self._controller_context)
        self._overlay.clear()
        self._resets += 1
        self._after_step(force=True)

    def set_tolerance_deg(self, tolerance_deg):
        """Use ``singular_tolerance_deg`` = ``tolerance_deg`` from the next update."""
        self.controller.set_tolerance(self._controller_context, tolerance_deg * DEG)
        self._tolerance_deg = tolerance_deg

    def poll_buttons(self):
        """Poll the buttons and do what they request: the method, a reset, stop;
        and the tolerance slider (:data:`TOLERANCE_SLIDER`)."""
        value = float(self._meshcat.GetSliderValue(TOLERANCE_SLIDER[0]))
        if value != self._tolerance_deg:
            self.set_tolerance_deg(value)
        context = self._buttons_context
        self.buttons.poll(context)
        method = self.buttons.get_method(context)
        if method != self.controller.get_method(self._controller_context):
            self.set_method(method)
        resets = self.buttons.resets(context)
        if resets != self._reset_clicks:
            self._reset_clicks = resets
            self.reset()
        if self.buttons.stops(context):
            self.stop()

    def step(self):
        """Handle the buttons, then advance one control period (paced in real time)."""
        self.poll_buttons()
        if self._stopped:
            return
        t = self.simulator.get_context().get_time()
        self._resync_if_late(t)
        k = int(math.floor(t / self._period + 1e-9))
        self.simulator.AdvanceTo((k + 1) * self._period)
        self._after_step()

    def _resync_if_late(self, t):
        """After a stall (a busy machine, a debugger), pace from now: the simulator's
        real-time pacing would otherwise run the missed steps back to back, moving
        the arm through seconds of command in a burst. More than :data:`MAX_LAG_S`
        behind the wall clock, its pacing restarts at the present step."""
        if self._realtime <= 0:
            return
        now = time.monotonic()
        if self._pace_start is not None:
            wall0, sim0 = self._pace_start
            if (now - wall0) * self._realtime - (t - sim0) <= MAX_LAG_S:
                return
            self.late_resyncs += 1
        self.simulator.ResetStatistics()
        self._pace_start = (now, t)

    def run(self, *, duration=None, stop_event=None):
        """Step until Stop, :meth:`stop`, ``stop_event`` or ``duration`` s of simulated time.

        Returns:
            The last :class:`Snapshot`.
        """
        if duration is not None and not (math.isfinite(duration) and duration >= 0):
            raise ValueError(f"duration must be a non-negative number of seconds, got {duration!r}")
        while not self._stopped:
            if stop_event is not None and stop_event.is_set():
                break
            if duration is not None and (
                self.simulator.get_context().get_time() >= duration - 1e-9
            ):
                break
            self.step()
        return self.snapshot()

    def snapshot(self):
        """The latest :class:`Snapshot` (from any thread)."""
        with self._lock:
            return self._snapshot

    def close(self):
        """Remove the controls and the overlay from Meshcat."""
        self.operator.delete_controls()
        self.buttons.delete_controls()
        self._displays.delete()
        self._meshcat.DeleteSlider(TOLERANCE_SLIDER[0])
        self._meshcat.Delete(visualization.ROOT)

    def _after_step(self, force=False):
        root = self.simulator.get_context()
        diagram = self.teleop.diagram
        q = diagram.GetOutputPort("joint_positions").Eval(root).copy()
        method = self.controller.get_method(self._controller_context)
        snap = Snapshot(
            t=root.get_time(),
            q=q,
            rates=diagram.GetOutputPort("joint_rates").Eval(root).copy(),
            twist=self.operator.twist(),
            mode=int(diagram.GetOutputPort("mode").Eval(root)[0]),
            scale=float(diagram.GetOutputPort("scale").Eval(root)[0]),
            method=method,
            resets=self._resets,
        )
        with self._lock:
            self._snapshot = snap
        self._overlay.update(
            snap.t, diagram.GetOutputPort("tip_position").Eval(root), snap.mode, force=force
        )
        self._displays.update(snap, method, force=force)


# Ports teleop may serve Meshcat on: unprivileged TCP ports.
PORT_RANGE = (1024, 65535)


def check_port(port):
    """Refuse a Meshcat port outside :data:`PORT_RANGE` or already in use.

    In use is tested by binding a TCP socket to the port on every interface (as
    Meshcat does) and closing it again.

    Raises:
        ValueError: naming the port.
    """
    import errno
    import socket

    lo, hi = PORT_RANGE
    if isinstance(port, bool) or not isinstance(port, int) or not lo <= port <= hi:
        raise ValueError(f"--port must be a TCP port in {lo}-{hi}, got {port!r}")
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        try:
            probe.bind(("", port))
        except OSError as e:
            why = "in use" if e.errno == errno.EADDRINUSE else (e.strerror or str(e))
            raise ValueError(f"--port {port} is not free ({why})") from None


def add_arguments(parser):
    """Arguments of ``wristdrake teleop``."""
    parser.add_argument(
        "--scenario",
        default=None,
        help="scenario YAML or shipped name (any arm): its model, initial "
        "pose, limits and controller "
        "(its command is ignored); default: elbow bent, wrist singular",
    )
    parser.add_argument(
        "--method",
        choices=params.METHODS,
        default=None,
        help="method at the start (default: the scenario's, coordinated)",
    )
    parser.add_argument(
        "--duration",
        type=number(float),
        default=None,
        help="stop after this many seconds of simulated time (default: run until Stop or Ctrl-C)",
    )
    parser.add_argument(
        "--realtime",
        type=number(float),
        default=1.0,
        help="real-time rate (default 1; 0: as fast as possible)",
    )
    parser.add_argument(
        "--port",
        type=number(int),
        default=None,
        help="Meshcat port, 1024-65535 and free (default: the first free one from 7000)",
    )
    add_package_path_argument(parser)


def run(args):
    """``wristdrake teleop``: start Meshcat and drive the arm until Stop or Ctrl-C."""
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration >= 0):
        raise ValueError(
            f"--duration must be a non-negative number of seconds, got {args.duration!r}"
        )
    if not (math.isfinite(args.realtime) and args.realtime >= 0):
        raise ValueError(f"--realtime must be a non-negative rate, got {args.realtime!r}")
    if args.port is not None:
        check_port(args.port)
    scenario = teleop_scenario(
        scen.load_scenario(examples_index.resolve_scenario(args.scenario))
        if args.scenario
        else None
    )
    scenario = with_package_paths(scenario, args.package_path)
    # The model and the station are checked (built once, without Meshcat) before
    # Meshcat starts, so that a refusal is the only line printed.
    station.make_station(scenario)
    try:
        meshcat = visualization.start_meshcat(port=args.port)
    except RuntimeError as e:  # Drake could not open the port after all
        raise ValueError(
            f"--port {args.port}: Meshcat could not start: "
            f"{str(e).strip().splitlines()[0] if str(e).strip() else e!r}"
        ) from None
    session = TeleopSession(meshcat, scenario, realtime=args.realtime, method=args.method)
    print(f"Meshcat: {meshcat.web_url()}", flush=True)
    print(
        "Keys: Q/A W/S E/D = wx wy wz +/-, U/J I/K O/L = vx vy vz +/-, Space = zero, "
        "R = resolved rate, C = coordinated, H = reset, Esc = stop (or Ctrl-C)",
        flush=True,
    )
    started = time.monotonic()
    try:
        snap = session.run(duration=args.duration)
        how = "stopped" if session.stopped else "duration reached"
    except KeyboardInterrupt:
        snap = session.snapshot()
        how = "interrupted"
    finally:
        session.close()
    q_deg = ", ".join(f"{x / DEG:.1f}" for x in snap.q)
    print(
        f"teleop {how} at t = {snap.t:.2f} s ({time.monotonic() - started:.1f} s wall); "
        f"method {snap.method}; q = [{q_deg}] deg",
        flush=True,
    )
    return 0
