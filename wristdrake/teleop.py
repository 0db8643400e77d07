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
from pydrake.systems.framework import BasicVector, DiagramBuilder, EventStatus, LeafSystem

from wristdrake import controller as ctl
from wristdrake import params, simulation, station
from wristdrake import scenario as scen

MAX_ANGULAR = 0.5  # rad/s, slider limit of wx, wy, wz (the wrist rate limits)
MAX_LINEAR = 0.2  # m/s, slider limit of vx, vy, vz
ANGULAR_STEP = 0.05  # rad/s per key press
LINEAR_STEP = 0.02  # m/s per key press
GAMEPAD_DEAD_ZONE = 0.1  # stick deflection below this is ignored

# (slider name, decrement key, increment key); the keys are javascript key codes.
TWIST_SLIDERS = (
    ("wx rad/s [A- Q+]", "KeyA", "KeyQ"),
    ("wy rad/s [S- W+]", "KeyS", "KeyW"),
    ("wz rad/s [D- E+]", "KeyD", "KeyE"),
    ("vx m/s [J- U+]", "KeyJ", "KeyU"),
    ("vy m/s [K- I+]", "KeyK", "KeyI"),
    ("vz m/s [L- O+]", "KeyL", "KeyO"),
)
ZERO_BUTTON = ("Zero twist [Space]", "Space")
STOP_BUTTON = ("Stop [Esc]", "Escape")
RESET_BUTTON = ("Reset pose [H]", "KeyH")
METHOD_BUTTONS = {
    "resolved_rate": ("Resolved rate [R]", "KeyR"),
    "coordinated": ("Coordinated [C]", "KeyC"),
}
# The buttons of :class:`TeleopButtons`, (name, key code), in the panel's order.
SESSION_BUTTONS = (STOP_BUTTON, RESET_BUTTON, *METHOD_BUTTONS.values())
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

DEG = math.pi / 180.0
# Default start: elbow bent, forearm horizontal, wrist singular (theta5 = 0).
DEFAULT_POSITIONS_DEG = (0.0, 30.0, 60.0, 0.0, 0.0, 0.0)
CAMERA_IN_WORLD = (1.5, 0.95, 1.35)
CAMERA_TARGET = (0.68, 0.15, 0.97)


def _check_method(method):
    params.check_choice("method", method, params.METHODS)


def gamepad_twist(
    axes,
    button_values,
    *,
    max_angular=MAX_ANGULAR,
    max_linear=MAX_LINEAR,
    dead_zone=GAMEPAD_DEAD_ZONE,
):
    """The hand twist a gamepad (standard mapping) commands.

    Args:
        axes: stick axes [left x, left y, right x, right y], each in [-1, 1]
            (y is positive down, as browsers report it).
        button_values: button values in [0, 1]; 4/5 are the left/right bumpers,
            6/7 the left/right triggers.
        max_angular: rad/s at full deflection.
        max_linear: m/s at full deflection.
        dead_zone: deflections below this count as zero.

    Returns:
        [wx, wy, wz, vx, vy, vz] (rad/s, m/s).
    """

    def axis(i):
        x = float(axes[i]) if i < len(axes) else 0.0
        return 0.0 if abs(x) < dead_zone or not math.isfinite(x) else max(-1.0, min(1.0, x))

    def button(i):
        x = float(button_values[i]) if i < len(button_values) else 0.0
        return 0.0 if x < dead_zone or not math.isfinite(x) else min(1.0, x)

    return np.array(
        [
            max_angular * axis(2),
            -max_angular * axis(3),
            max_angular * (button(7) - button(6)),
            max_linear * axis(0),
            -max_linear * axis(1),
            max_linear * (button(5) - button(4)),
        ]
    )


class OperatorInput(LeafSystem):
    """The operator's hand twist from Meshcat sliders, keys and a gamepad.

    .. pydrake_system::

        name: OperatorInput
        output_ports:
        - commanded_twist

    ``commanded_twist`` is [wx, wy, wz, vx, vy, vz] in hand axes (rad/s, m/s):
    the six sliders (keys move them by a step, in the browser) plus the gamepad
    (:func:`gamepad_twist`) when one is connected, clamped to the sliders'
    limits. It is read from Meshcat whenever it is evaluated, so it takes no
    state. A periodic publish event handles the "Zero twist" button (it sets the
    sliders to zero).

    Args:
        meshcat: a pydrake Meshcat; the controls are added to it.
        period: how often the zero button is checked (in seconds).
        max_angular: slider limit of wx, wy, wz (in rad/s).
        max_linear: slider limit of vx, vy, vz (in m/s).
        angular_step: one key press on an angular slider (in rad/s).
        linear_step: one key press on a linear slider (in m/s).
    """

    def __init__(
        self,
        meshcat,
        *,
        period=1.0 / 32.0,
        max_angular=MAX_ANGULAR,
        max_linear=MAX_LINEAR,
        angular_step=ANGULAR_STEP,
        linear_step=LINEAR_STEP,
    ):
        super().__init__()
        for name, value in (
            ("period", period),
            ("max_angular", max_angular),
            ("max_linear", max_linear),
            ("angular_step", angular_step),
            ("linear_step", linear_step),
        ):
            if not (params.is_finite_number(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        if angular_step > max_angular:
            raise ValueError(
                f"angular_step {angular_step!r} must not exceed max_angular {max_angular!r}"
            )
        if linear_step > max_linear:
            raise ValueError(
                f"linear_step {linear_step!r} must not exceed max_linear {max_linear!r}"
            )
        self._meshcat = meshcat
        self._limits = np.array([max_angular] * 3 + [max_linear] * 3, dtype=float)
        steps = [angular_step] * 3 + [linear_step] * 3
        for (name, dec, inc), limit, step in zip(TWIST_SLIDERS, self._limits, steps):
            meshcat.AddSlider(
                name, -limit, limit, step, 0.0, decrement_keycode=dec, increment_keycode=inc
            )
        meshcat.AddButton(*ZERO_BUTTON)
        self._zero_clicks = meshcat.GetButtonClicks(ZERO_BUTTON[0])
        self.DeclareVectorOutputPort("commanded_twist", 6, self._calc_twist)
        self.DeclarePeriodicPublishEvent(period_sec=period, offset_sec=0.0, publish=self._poll)

    @property
    def limits(self):
        """The sliders' limits [3 x rad/s, 3 x m/s]."""
        return self._limits.copy()

    def slider_twist(self):
        """The six sliders' values (rad/s, m/s)."""
        return np.array([self._meshcat.GetSliderValue(name) for name, _, _ in TWIST_SLIDERS])

    def set_twist(self, twist):
        """Move the sliders to ``twist`` (clamped and rounded to their limits and steps)."""
        twist = np.asarray(twist, dtype=float).reshape(-1)
        if twist.shape != (6,) or not np.all(np.isfinite(twist)):
            raise ValueError(f"twist must be 6 finite numbers, got {twist.tolist()!r}")
        for (name, _, _), value in zip(TWIST_SLIDERS, twist):
            self._meshcat.SetSliderValue(name, float(value))

    def gamepad_twist(self):
        """The connected gamepad's twist, or zeros without one."""
        pad = self._meshcat.GetGamepad()
        if pad.index is None:
            return np.zeros(6)
        return gamepad_twist(
            pad.axes, pad.button_values, max_angular=self._limits[0], max_linear=self._limits[3]
        )

    def twist(self):
        """Sliders plus gamepad, clamped to the limits (rad/s, m/s)."""
        return np.clip(self.slider_twist() + self.gamepad_twist(), -self._limits, self._limits)

    def poll(self):
        """Handle the zero button: returns True when it was pressed since the last poll."""
        clicks = self._meshcat.GetButtonClicks(ZERO_BUTTON[0])
        if clicks != self._zero_clicks:
            self._zero_clicks = clicks
            self.set_twist(np.zeros(6))
            return True
        return False

    def delete_controls(self):
        """Remove this system's sliders and button from Meshcat."""
        for name, _, _ in TWIST_SLIDERS:
            self._meshcat.DeleteSlider(name, strict=False)
        self._meshcat.DeleteButton(ZERO_BUTTON[0], strict=False)

    def _poll(self, context):
        self.poll()

    def _calc_twist(self, context, output):
        output.SetFromVector(self.twist())


class MethodSwitchController(ctl.WristRateController):
    """The wrist-rate controller with a method that can be switched while it runs.

    .. pydrake_system::

        name: MethodSwitchController
        input_ports:
        - commanded_twist
        - joint_positions
        output_ports:
        - joint_rates
        - mode
        - scale
        - status
        - fault
        - orientation_deviation

    Ports, state and update are those of
    :class:`wristdrake.controller.WristRateController` (the same
    :func:`wristdrake.resolved_rate.solve_step` every ``period``, offset 0); the
    method ("resolved_rate" or "coordinated") is a numeric parameter of the
    Context, set with :meth:`set_method`, so switching it takes effect at the
    next update without rebuilding the diagram. The method in force is an input
    of the step (:meth:`step_method`), so the update runs the compiled law when
    numba is installed, whichever method; so is ``singular_tolerance``
    (:meth:`set_tolerance`, rad; the config of :meth:`step_parameters`).

    Args:
        config: a :class:`wristdrake.controller.ControllerConfig`; its method and
            tolerance are the defaults.
    """

    def __init__(self, config):
        super().__init__(config)
        self._params = {
            (m, config.singular_tolerance): dataclasses.replace(config, method=m)
            for m in params.METHODS
        }
        self._method_param = self.DeclareNumericParameter(
            BasicVector([float(params.METHODS.index(config.method))])
        )
        self._tolerance_param = self.DeclareNumericParameter(
            BasicVector([config.singular_tolerance])
        )

    def get_method(self, context):
        """The method in force in this system's ``context``."""
        return params.METHODS[
            int(round(context.get_numeric_parameter(self._method_param).GetAtIndex(0)))
        ]

    def set_method(self, context, method):
        """Switch to ``method`` ("resolved_rate" or "coordinated") from the next update."""
        _check_method(method)
        context.get_mutable_numeric_parameter(self._method_param).SetAtIndex(
            0, float(params.METHODS.index(method))
        )

    def get_tolerance(self, context):
        """The ``singular_tolerance`` (rad) in force in this system's ``context``."""
        return context.get_numeric_parameter(self._tolerance_param).GetAtIndex(0)

    def set_tolerance(self, context, tolerance):
        """Use ``singular_tolerance`` = ``tolerance`` (rad) from the next update (checked
        as :class:`~wristdrake.params.ControllerConfig` checks it). Lowered below the
        deviation in force, the hand closes on the path; set to 0, the exact path
        continues from where the hand is."""
        self._config_for(self.get_method(context), tolerance)
        context.get_mutable_numeric_parameter(self._tolerance_param).SetAtIndex(0, float(tolerance))

    def _config_for(self, method, tolerance):
        key = (method, float(tolerance))
        if key not in self._params:
            self._params[key] = dataclasses.replace(
                self.config, method=method, singular_tolerance=float(tolerance)
            )
        return self._params[key]

    def step_parameters(self, context):
        """The parameters of the tolerance in force (the method is the step's input)."""
        return self._config_for(self.config.method, self.get_tolerance(context))

    def step_method(self, context):
        """The method in force: an input of the step."""
        return self.get_method(context)


class TeleopButtons(LeafSystem):
    """The teleop's buttons in Meshcat (method, reset, stop), their clicks held in state.

    .. pydrake_system::

        name: TeleopButtons
        output_ports:
        - method
        - resets
        - stops

    Adds the buttons of :data:`METHOD_BUTTONS`, :data:`RESET_BUTTON` and
    :data:`STOP_BUTTON` (each with its key) to Meshcat. Every ``period`` (offset 0)
    a discrete update polls their click counts (``Meshcat.GetButtonClicks``) into
    the state; :meth:`poll` does the same at once. The outputs are state:

    - ``method``: the method requested, as its index in
      :data:`wristdrake.controller.METHODS` (0 resolved rate, 1 coordinated): the
      last method button clicked (of both clicked between two polls,
      coordinated), else the start method;
    - ``resets``: the Reset button's clicks since it was added;
    - ``stops``: the Stop button's clicks since it was added; from the first one
      on, the update returns ``EventStatus.ReachedTermination`` so that a
      Simulator stops (as manipulation's ``StopButton``).

    The system only counts; what a click does (switch the controller, reset the
    pose, stop) is up to whoever reads the outputs (:class:`TeleopSession`).

    Args:
        meshcat: a pydrake Meshcat; the buttons are added to it.
        method: the method at the start ("resolved_rate" or "coordinated").
        period: how often the buttons are polled (in seconds).
    """

    def __init__(self, meshcat, *, method="coordinated", period=1.0 / 32.0):
        super().__init__()
        _check_method(method)
        if not (params.is_finite_number(period) and period > 0):
            raise ValueError(f"period must be a positive number, got {period!r}")
        self._meshcat = meshcat
        self._method_names = [METHOD_BUTTONS[m][0] for m in params.METHODS]
        for name, key in SESSION_BUTTONS:
            meshcat.AddButton(name, key)  # (re)added: its click count starts at 0
        self._method_state = self.DeclareDiscreteState(
            BasicVector([float(params.METHODS.index(method))])
        )
        self._resets_state = self.DeclareDiscreteState(1)
        self._stops_state = self.DeclareDiscreteState(1)
        # The method buttons' click counts at the last poll (a change is a click).
        self._method_clicks_state = self.DeclareDiscreteState(len(params.METHODS))
        self.DeclareStateOutputPort("method", self._method_state)
        self.DeclareStateOutputPort("resets", self._resets_state)
        self.DeclareStateOutputPort("stops", self._stops_state)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=period, offset_sec=0.0, update=self._poll
        )

    def poll(self, context):
        """Poll the buttons now into this system's ``context``, as the periodic update does."""
        state = context.get_discrete_state().Clone()
        self._poll(context, state)
        context.SetDiscreteState(state)

    def get_method(self, context):
        """The method requested in this system's ``context``."""
        return params.METHODS[int(context.get_discrete_state(self._method_state).GetAtIndex(0))]

    def set_method(self, context, method):
        """Make ``method`` the one requested (as its button does)."""
        _check_method(method)
        context.SetDiscreteState(self._method_state, [float(params.METHODS.index(method))])

    def resets(self, context):
        """The Reset clicks counted in ``context``."""
        return int(context.get_discrete_state(self._resets_state).GetAtIndex(0))

    def stops(self, context):
        """The Stop clicks counted in ``context``."""
        return int(context.get_discrete_state(self._stops_state).GetAtIndex(0))

    def delete_controls(self):
        """Remove the buttons from Meshcat."""
        for name, _ in SESSION_BUTTONS:
            self._meshcat.DeleteButton(name, strict=False)

    def _poll(self, context, discrete_state):
        clicks = [float(self._meshcat.GetButtonClicks(name)) for name in self._method_names]
        before = context.get_discrete_state(self._method_clicks_state).value()
        method = context.get_discrete_state(self._method_state).GetAtIndex(0)
        for i, (now, then) in enumerate(zip(clicks, before)):
            if now != then:
                method = float(i)
        stops = float(self._meshcat.GetButtonClicks(STOP_BUTTON[0]))
        discrete_state.set_value(self._method_clicks_state, clicks)
        discrete_state.set_value(self._method_state, [method])
        discrete_state.set_value(
            self._resets_state, [float(self._meshcat.GetButtonClicks(RESET_BUTTON[0]))]
        )
        discrete_state.set_value(self._stops_state, [stops])
        if stops > 0:
            return EventStatus.ReachedTermination(self, "Stop was clicked")
        return EventStatus.Succeeded()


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
        ValueError (:class:`wristdrake.scenario.ScenarioError`): a value that does not
            fit, named. (The model is checked when the station is built.)
    """
    if scenario is None:
        scenario = default_scenario()
    scenario = dataclasses.replace(
        scenario,
        command=[scen.CommandSegment(0.0, [0.0] * 6)],
        controller=dataclasses.replace(scenario.controller),
    )
    scen.check_scenario(scenario)
    return scenario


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
        station: the :class:`wristdrake.station.Station` (``station``).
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
        """The station's :class:`~wristdrake.integrator.JointRateIntegrator`."""
        return self.station.integrator

    @property
    def scene_graph(self):
        """The station's SceneGraph."""
        return self.station.scene_graph

    @property
    def arm(self):
        """The station's :class:`wristdrake.arm.ArmHandles`."""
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
    (:func:`wristdrake.station.make_station`, with a MeshcatVisualizer and the
    hand axes), wired as in :func:`wristdrake.simulation.make_simulation`, and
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
        ValueError: a bad method; (:class:`wristdrake.scenario.ScenarioError`) a
            scenario or model that does not fit, named.
    """
    from wristdrake import visualization

    if method is not None:
        _check_method(method)
    scenario = teleop_scenario(scenario)
    config = station.resolve_arm(scenario).config
    if method is not None:
        config = dataclasses.replace(config, method=method)
    period = scenario.controller.period
    builder = DiagramBuilder()
    operator = OperatorInput(meshcat, period=period)
    built, station_system, _, controller = simulation.add_closed_loop(
        builder, scenario, meshcat, command=operator, controller=MethodSwitchController(config)
    )
    buttons = builder.AddNamedSystem(
        "buttons", TeleopButtons(meshcat, method=config.method, period=period)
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
    q0 = np.clip(np.array(scenario.initial_positions), built.setup.lower, built.setup.upper)
    teleop = Teleop(
        diagram=diagram,
        scenario=scenario,
        operator=operator,
        controller=controller,
        buttons=buttons,
        station=built,
        initial_positions=q0,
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
        from wristdrake import visualization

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
        whole station as at the start (:func:`wristdrake.station.reset_state`: the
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
        from wristdrake import visualization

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
        type=float,
        default=None,
        help="stop after this many seconds of simulated time (default: run until Stop or Ctrl-C)",
    )
    parser.add_argument(
        "--realtime",
        type=float,
        default=1.0,
        help="real-time rate (default 1; 0: as fast as possible)",
    )
    parser.add_argument(
        "--port",
        type=int,
        default=None,
        help="Meshcat port, 1024-65535 and free (default: the first free one from 7000)",
    )
    from wristdrake.cli import add_package_path_argument

    add_package_path_argument(parser)


def run(args):
    """``wristdrake teleop``: start Meshcat and drive the arm until Stop or Ctrl-C."""
    from wristdrake import visualization

    if args.duration is not None and not (math.isfinite(args.duration) and args.duration >= 0):
        raise ValueError(
            f"--duration must be a non-negative number of seconds, got {args.duration!r}"
        )
    if not (math.isfinite(args.realtime) and args.realtime >= 0):
        raise ValueError(f"--realtime must be a non-negative rate, got {args.realtime!r}")
    if args.port is not None:
        check_port(args.port)
    from wristdrake import examples_index
    from wristdrake.cli import with_package_paths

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
