"""The operator in Meshcat: twist sliders, keys, a gamepad and the teleop's buttons, as systems."""

import math

import numpy as np
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from wristdrake.control import config as params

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
      :data:`wristdrake.control.controller.METHODS` (0 resolved rate, 1 coordinated): the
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
        params.check_choice("method", method, params.METHODS)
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
        params.check_choice("method", method, params.METHODS)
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
