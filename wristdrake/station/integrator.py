"""JointRateIntegrator: the paper's second-order Adams-Bashforth predictor (or Euler)."""

import math

import numpy as np
from pydrake.systems.framework import LeafSystem

from wristdrake.control.config import INTEGRATORS
from wristdrake.control.resolved_rate import MAX_ABS_LIMIT

SCHEMES = INTEGRATORS  # the schemes a ControllerConfig names (wristdrake.control.config)


def integrate_step(q, rates, history, started, period, scheme, lower, upper):
    """One integration step with the hard stop at the position limits.

    Args:
        q: joint positions (rad).
        rates: joint rates held over the step (rad/s).
        history: the rates of the previous step as the predictor remembers them.
        started: False for the first step, which is Euler under either scheme.
        period: step h (s).
        scheme: "ab2": q += h (1.5 v_k - 0.5 v_{k-1}); "euler": q += h v_k.
        lower, upper: position limits (rad).

    Returns:
        (new positions, new history).

    A joint whose rate is exactly zero is held and its history cleared, so a
    released command never makes the predictor drift the joint back. A joint that
    would reach or pass a limit is clamped at it and its history cleared: its
    motion stops. So a joint ends a step on a limit exactly when its history was
    cleared, which the controller, seeing q, can tell
    (:func:`wristdrake.control.resolved_rate.solve_step` keeps the same books). The
    controller already stops every joint at its limit itself; the clamp is the
    second guard. Non-finite rates hold every joint.
    """
    q = np.asarray(q, dtype=float)
    rates = np.asarray(rates, dtype=float)
    if not np.all(np.isfinite(rates)):
        return q.copy(), np.zeros_like(q)
    if scheme == "ab2" and started:
        step = period * (1.5 * rates - 0.5 * np.asarray(history, dtype=float))
    else:
        step = period * rates
    held = rates == 0.0
    step[held] = 0.0
    q_new = q + step
    new_history = rates.copy()
    new_history[held] = 0.0
    over = q_new >= upper
    under = q_new <= lower
    q_new[over] = np.asarray(upper)[over]
    q_new[under] = np.asarray(lower)[under]
    new_history[over | under] = 0.0
    return q_new, new_history


class JointRateIntegrator(LeafSystem):
    """Integrates held joint rates into joint positions, stopping at the limits.

    .. pydrake_system::

        name: JointRateIntegrator
        input_ports:
        - joint_rates
        output_ports:
        - joint_positions

    A discrete system with the controller's period. Its update fires half a
    period after the controller's (offset = period / 2), so it integrates the
    rates the controller computed at t_k from q_k, and ``joint_positions`` shows
    q_{k+1} when the controller next samples it at t_{k+1}: exactly the paper's
    loop, q_{k+1} = q_k + h (1.5 v_k - 0.5 v_{k-1}), with no extra step of delay.

    Its state is three named discrete groups: the positions (6, rad;
    :attr:`positions_state`, the output), the predictor's ``history`` (6, rad/s;
    :attr:`history_state`) and ``started`` (a 1-vector flag, 0 until the first
    step; :attr:`started_state`). Each update is :func:`integrate_step`, through
    the compiled kernel :func:`wristdrake.control.kernel.integrate_into` when numba is
    installed (the same numbers, bit for bit).

    Args:
        period: step h (in seconds), the controller's period.
        scheme: "ab2" (the paper's predictor; first step Euler) or "euler".
        lower: position lower limits (in radians, six, finite, within +-100 rad).
        upper: position upper limits (in radians, six, finite, within +-100 rad).
        initial_positions: q_0 (in radians, six); must lie within the limits.
        compiled: use the compiled kernel when available (False: always the
            Python :func:`integrate_step`).
    """

    def __init__(self, *, period, scheme, lower, upper, initial_positions, compiled=True):
        super().__init__()
        if not (isinstance(period, (int, float)) and math.isfinite(period) and period > 0):
            raise ValueError(f"period must be a positive number of seconds, got {period!r}")
        if scheme not in SCHEMES:
            raise ValueError(f"integrator must be one of {', '.join(SCHEMES)}; got {scheme!r}")
        self._lower = _six("lower", lower)
        self._upper = _six("upper", upper)
        q0 = _six("initial_positions", initial_positions)
        for name, values in (("lower", self._lower), ("upper", self._upper)):
            if np.any(np.abs(values) > MAX_ABS_LIMIT):
                raise ValueError(
                    f"{name} limits must lie within +-{MAX_ABS_LIMIT:g} rad, "
                    f"got {values.tolist()!r}"
                )
        for i in range(6):
            if not self._lower[i] < self._upper[i]:
                raise ValueError(
                    f"joint {i + 1}: lower limit {float(self._lower[i])!r} must "
                    f"be below upper limit {float(self._upper[i])!r}"
                )
            if not self._lower[i] <= q0[i] <= self._upper[i]:
                raise ValueError(
                    f"initial_positions[{i}] = {float(q0[i])!r} rad is outside the limits "
                    f"[{float(self._lower[i])!r}, {float(self._upper[i])!r}] of joint {i + 1}"
                )
        if not isinstance(compiled, (bool, np.bool_)):
            raise ValueError(f"compiled must be true or false, got {compiled!r}")
        self._period = float(period)
        self._ab2 = scheme == "ab2"
        from wristdrake.control import kernel as fast

        self._kernel = fast.integrate_into if compiled and fast.AVAILABLE else _integrate_into
        self._rates_input = self.DeclareVectorInputPort("joint_rates", 6)
        self._q_state = self.DeclareDiscreteState(q0)
        self._history_state = self.DeclareDiscreteState(6)
        self._started_state = self.DeclareDiscreteState(1)
        self._default_state = None  # the default context's, made on first use
        self.DeclareStateOutputPort("joint_positions", self._q_state)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=self._period, offset_sec=self._period / 2.0, update=self._update
        )

    @property
    def lower(self):
        """Position lower limits (rad)."""
        return self._lower.copy()

    @property
    def upper(self):
        """Position upper limits (rad)."""
        return self._upper.copy()

    @property
    def compiled(self):
        """True when the updates run the compiled kernel (:mod:`wristdrake.control.kernel`)."""
        return self._kernel is not _integrate_into

    @property
    def positions_state(self):
        """The discrete state group of the positions (6, rad)."""
        return self._q_state

    @property
    def history_state(self):
        """The discrete state group of the predictor's history (6, rad/s)."""
        return self._history_state

    @property
    def started_state(self):
        """The discrete state group of the started flag (1: 0 before the first step)."""
        return self._started_state

    def history(self, context):
        """(history (6, rad/s), started) in this system's ``context``."""
        return (
            context.get_discrete_state(self._history_state).value().copy(),
            bool(context.get_discrete_state(self._started_state).value()[0]),
        )

    def set_positions(self, context, q):
        """Set q in this system's ``context`` and restart the predictor (Euler next):
        the default context's history and flag, then q (clipped to the limits)."""
        q = np.clip(_six("q", q), self._lower, self._upper)
        if self._default_state is None:
            self._default_state = self.CreateDefaultContext().get_discrete_state().Clone()
        context.SetDiscreteState(self._default_state)
        context.SetDiscreteState(self._q_state, q)

    def _update(self, context, discrete_state):
        # Drake fills discrete_state with the current state before the update, so the
        # kernel reads and overwrites the groups in place (one call each).
        self._kernel(
            self._rates_input.Eval(context),
            discrete_state.get_mutable_value(self._q_state),
            discrete_state.get_mutable_value(self._history_state),
            discrete_state.get_mutable_value(self._started_state),
            self._period,
            self._ab2,
            self._lower,
            self._upper,
        )


def _integrate_into(rates, q, history, started, period, ab2, lower, upper):
    """:func:`integrate_step` on the state groups in place (the kernel's Python form)."""
    q[:], history[:] = integrate_step(
        q, rates, history, started[0] != 0.0, period, "ab2" if ab2 else "euler", lower, upper
    )
    started[0] = 1.0


def _six(name, values):
    a = np.asarray(values, dtype=float).reshape(-1)
    if a.shape != (6,):
        raise ValueError(f"{name} must have 6 entries, got {a.size}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {a.tolist()!r}")
    return a
