"""JointRateIntegrator: the paper's second-order Adams-Bashforth predictor (or Euler)."""

import math

import numpy as np
from pydrake.systems.framework import LeafSystem

from wristdrake import kernel as fast
from wristdrake.control import config as params
from wristdrake.control.config import INTEGRATORS
from wristdrake.control.resolved_rate import MAX_ABS_LIMIT, displacement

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
    second guard. Non-finite rates hold every joint. A thin wrapper of
    :func:`integrate_into`.
    """
    q_new = np.array(q, dtype=float)
    new_history = np.array(history, dtype=float)
    flag = np.array([1.0 if started else 0.0])
    integrate_into(
        np.asarray(rates, dtype=float),
        q_new,
        new_history,
        flag,
        float(period),
        scheme == "ab2",
        np.asarray(lower, dtype=float),
        np.asarray(upper, dtype=float),
    )
    return q_new, new_history


@fast.jit
def integrate_into(rates, q, history, started, period, ab2, lower, upper):
    """:func:`integrate_step` in place on the integrator's state groups.

    Args:
        rates: joint rates held over the step (rad/s, six).
        q: joint positions (rad, six): read, then overwritten with the new ones.
        history: the predictor's rates of the previous step (six): read, then
            overwritten with the new history.
        started: a 1-vector, 0 before the first step (Euler under either scheme);
            set to 1.
        period: step h (s).
        ab2: True for the AB2 predictor, False for Euler.
        lower, upper: position limits (rad, six).

    Each joint moves by :func:`wristdrake.control.resolved_rate.displacement` (the AB2
    rule, written once), then stops at a limit it reaches.
    """
    finite = True
    for i in range(6):
        finite = finite and math.isfinite(rates[i])
    predict = started[0] != 0.0
    started[0] = 1.0
    if not finite:  # every joint held, the history cleared
        for i in range(6):
            history[i] = 0.0
        return
    for i in range(6):
        x = q[i] + displacement(rates[i], history[i], period, ab2, predict)
        # A held joint (rate zero) keeps no history: no predictor drift after it.
        new_history = rates[i] if rates[i] != 0.0 else 0.0
        if x >= upper[i]:
            x = upper[i]
            new_history = 0.0
        elif x <= lower[i]:
            x = lower[i]
            new_history = 0.0
        q[i] = x
        history[i] = new_history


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
    the law :func:`integrate_into`, compiled when numba is installed (the same
    numbers, bit for bit).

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
        # Any real number as ControllerConfig takes it (numpy's float32 too), as a float.
        if not (params.is_finite_number(period) and period > 0):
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
        self._check_within("initial_positions", q0)
        if not isinstance(compiled, (bool, np.bool_)):
            raise ValueError(f"compiled must be true or false, got {compiled!r}")
        self._period = float(period)
        self._ab2 = scheme == "ab2"
        compiled = bool(compiled) and fast.AVAILABLE
        self._kernel = integrate_into if compiled else fast.plain(integrate_into)
        self._compiled = compiled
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
        """True when the updates run the compiled kernel (:mod:`wristdrake.kernel`)."""
        return self._compiled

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
        the default context's history and flag, then q.

        Raises:
            ValueError: a q outside the limits, named as the constructor names one.
        """
        q = _six("q", q)
        self._check_within("q", q)
        if self._default_state is None:
            self._default_state = self.CreateDefaultContext().get_discrete_state().Clone()
        context.SetDiscreteState(self._default_state)
        context.SetDiscreteState(self._q_state, q)

    def _check_within(self, name, q):
        for i in range(6):
            if not self._lower[i] <= q[i] <= self._upper[i]:
                raise ValueError(
                    f"{name}[{i}] = {float(q[i])!r} rad is outside the limits "
                    f"[{float(self._lower[i])!r}, {float(self._upper[i])!r}] of joint {i + 1}"
                )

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


def _six(name, values):
    a = np.asarray(values, dtype=float).reshape(-1)
    if a.shape != (6,):
        raise ValueError(f"{name} must have 6 entries, got {a.size}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {a.tolist()!r}")
    return a
