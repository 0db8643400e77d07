"""WristRateController: the paper's resolved-rate control as a Drake LeafSystem."""

import dataclasses
import math
import time

import numpy as np

from pydrake.systems.framework import BasicVector, LeafSystem

from wristdrake import kinematics
from wristdrake import resolved_rate as rr

METHODS = ("resolved_rate", "coordinated")
INTEGRATORS = ("ab2", "euler")

DEG = math.pi / 180.0
DEFAULT_LOWER = tuple(x * DEG for x in (-160, -135, -150, -270, -95, -270))
DEFAULT_UPPER = tuple(x * DEG for x in (160, 135, 150, 270, 95, 270))
PAPER_RATE_LIMITS = (0.5,) * 6  # rad/s, the paper's M_i


@dataclasses.dataclass(frozen=True)
class ControllerConfig:
    """Parameters of :class:`WristRateController` (defaults are the paper's).

    Attributes:
        method: "resolved_rate" (eqs. 3-6 and rate scaling) or "coordinated"
            (the same plus the coordinated wrist movement of eq. 14).
        dead_band: eta of eq. 6 (dimensionless, in (0, 1)).
        coordination_band: delta5 of eq. 14 (in radians; 0.01 deg by default).
        rate_limits: M_i for joints 1-6 (in rad/s, positive). Not given (None),
            the model's: :func:`wristdrake.simulation.add_wrist_controller` takes
            them from the plant; a controller built alone uses the paper's 0.5.
            The same holds for the position limits (the paper arm's by default).
        position_lower: joint lower limits (in radians, finite, within
            +-:data:`~wristdrake.resolved_rate.MAX_ABS_LIMIT` = 100 rad): the
            controller never commands a joint past them and uses them to choose
            the coordinated movement's target.
        position_upper: joint upper limits (in radians, same bounds).
        period: control period (in seconds, positive).
        integrator: "ab2" or "euler": the scheme that integrates the rates
            downstream, so the coordinated movement lands on its target without
            overshoot ("euler" also fits any integrator that holds the rate).
        arm_singular_threshold: elbow-singularity filter threshold (in m/rad).
        arm_max_damping: the filter's damping at a zero singular value (in m/rad).
        limit_aware: instead of the hard stop at the joint-angle limits (a
            joint stops on its limit, the others go on, status ``at_limit``),
            slow the whole command uniformly as a joint approaches its limit, so
            the hand keeps the commanded direction and stops before any joint
            reaches one (:func:`wristdrake.resolved_rate.limit_scale`). Off by
            default (the paper's behaviour).
        arm: the arm's :class:`wristdrake.kinematics.ArmKinematics` (default: the
            paper's arm); :func:`wristdrake.arm.fit_arm_kinematics` reads it from a
            plant. Limits, rates and angles are in that model's joint convention.
        compiled: compute each update with the compiled kernel
            (:mod:`wristdrake.fast`, the same numbers to 1e-12) when numba is
            installed and ``WRISTDRAKE_NO_JIT`` is not set; False: always the
            pure-Python reference :func:`wristdrake.resolved_rate.solve_step`.
    """

    method: str = "coordinated"
    dead_band: float = 1e-5
    coordination_band: float = 0.01 * DEG
    rate_limits: tuple = None
    position_lower: tuple = None
    position_upper: tuple = None
    period: float = 1.0 / 32.0
    integrator: str = "euler"
    arm_singular_threshold: float = 0.02
    arm_max_damping: float = 0.02
    limit_aware: bool = False
    arm: kinematics.ArmKinematics = kinematics.PAPER_ARM
    compiled: bool = True

    def __post_init__(self):
        _check_choice("method", self.method, METHODS)
        _check_choice("integrator", self.integrator, INTEGRATORS)
        _check_open_interval("dead_band", self.dead_band, 0.0, 1.0)
        _check_positive("coordination_band", self.coordination_band)
        if self.coordination_band >= math.pi / 2:
            raise ValueError(
                f"coordination_band must be below pi/2 rad, got {self.coordination_band!r}")
        _check_positive("period", self.period)
        _check_positive("arm_singular_threshold", self.arm_singular_threshold)
        _check_positive("arm_max_damping", self.arm_max_damping, allow_zero=True)
        if not isinstance(self.arm, kinematics.ArmKinematics):
            raise ValueError(f"arm must be an ArmKinematics, got {self.arm!r}")
        if not isinstance(self.limit_aware, (bool, np.bool_)):
            raise ValueError(f"limit_aware must be true or false, got {self.limit_aware!r}")
        if not isinstance(self.compiled, (bool, np.bool_)):
            raise ValueError(f"compiled must be true or false, got {self.compiled!r}")
        # Limits not given are the model's: add_wrist_controller takes them from the
        # plant (limits_from_model says which); here they are the paper arm's.
        object.__setattr__(self, "limits_from_model", tuple(
            getattr(self, name) is None
            for name in ("rate_limits", "position_lower", "position_upper")))
        for name, default in (("rate_limits", PAPER_RATE_LIMITS),
                              ("position_lower", DEFAULT_LOWER),
                              ("position_upper", DEFAULT_UPPER)):
            if getattr(self, name) is None:
                object.__setattr__(self, name, default)
        rates = _check_six("rate_limits", self.rate_limits)
        for i, m in enumerate(rates):
            if not m > 0.0:
                raise ValueError(f"rate_limits[{i}] must be positive, got {m!r}")
        lower = _check_six("position_lower", self.position_lower)
        upper = _check_six("position_upper", self.position_upper)
        for name, values in (("position_lower", lower), ("position_upper", upper)):
            for i, v in enumerate(values):
                if not abs(v) <= rr.MAX_ABS_LIMIT:
                    raise ValueError(
                        f"{name}[{i}] must be finite and within +-{rr.MAX_ABS_LIMIT:g} rad, "
                        f"got {v!r}")
        for i in range(6):
            if not lower[i] < upper[i]:
                raise ValueError(
                    f"position limits of joint {i + 1}: lower {lower[i]!r} must be "
                    f"below upper {upper[i]!r}")
        object.__setattr__(self, "rate_limits", rates)
        object.__setattr__(self, "position_lower", lower)
        object.__setattr__(self, "position_upper", upper)

    def step_parameters(self):
        """The :class:`~wristdrake.resolved_rate.StepParameters` for one update."""
        return rr.StepParameters(
            method=self.method, dead_band=self.dead_band,
            coordination_band=self.coordination_band, rate_limits=self.rate_limits,
            lower=self.position_lower, upper=self.position_upper, period=self.period,
            integrator=self.integrator,
            arm_singular_threshold=self.arm_singular_threshold,
            arm_max_damping=self.arm_max_damping,
            limit_aware=bool(self.limit_aware), arm=self.arm)


def _is_number(x):
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool)


def _check_choice(name, value, choices):
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(choices)}; got {value!r}")


def _check_positive(name, value, allow_zero=False):
    """``value`` as a float; a ValueError naming ``name`` unless finite and > 0 (>= 0)."""
    if not _is_number(value) or not math.isfinite(value) or value < 0 or (
            value == 0 and not allow_zero):
        kind = "non-negative" if allow_zero else "positive"
        raise ValueError(f"{name} must be a {kind} finite number, got {value!r}")
    return float(value)


def _check_open_interval(name, value, lo, hi):
    if not _is_number(value) or not lo < value < hi:
        raise ValueError(f"{name} must be in ({lo:g}, {hi:g}), got {value!r}")


def _check_six(name, values):
    try:
        values = tuple(values)
    except TypeError:
        raise ValueError(f"{name} must be a list of 6 numbers, got {values!r}") from None
    if len(values) != 6:
        raise ValueError(f"{name} must have 6 entries, got {len(values)}")
    for i, v in enumerate(values):
        if not _is_number(v) or math.isnan(v):
            raise ValueError(f"{name}[{i}] must be a number, got {v!r}")
    return tuple(float(v) for v in values)


class RateControllerSystem(LeafSystem):
    """Ports, state and the periodic update that every rate controller here shares.

    Inputs ``commanded_twist`` (6) and ``joint_positions`` (6); outputs, all discrete
    state updated every ``period`` seconds (offset 0) and held in between:
    ``joint_rates`` (6), ``mode``, ``scale``, ``status``, ``fault`` (1 each). A subclass
    supplies :meth:`compute`; with ``memory_size`` > 0 it also gets a memory vector
    (discrete state, zero at the start) that :meth:`compute` reads and replaces.

    Args:
        period: the update period (in seconds).
        memory_size: the length of the memory vector.
    """

    def __init__(self, *, period, memory_size=0):
        super().__init__()
        self._twist_input = self.DeclareVectorInputPort("commanded_twist", 6)
        self._positions_input = self.DeclareVectorInputPort("joint_positions", 6)
        self._rates_state = self.DeclareDiscreteState(6)
        self._mode_state = self.DeclareDiscreteState(1)
        self._scale_state = self.DeclareDiscreteState(BasicVector([1.0]))
        self._status_state = self.DeclareDiscreteState(1)
        self._fault_state = self.DeclareDiscreteState(1)
        self._memory_size = memory_size
        self._memory_state = self.DeclareDiscreteState(memory_size) if memory_size else None
        self.DeclareStateOutputPort("joint_rates", self._rates_state)
        self.DeclareStateOutputPort("mode", self._mode_state)
        self.DeclareStateOutputPort("scale", self._scale_state)
        self.DeclareStateOutputPort("status", self._status_state)
        self.DeclareStateOutputPort("fault", self._fault_state)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=period, offset_sec=0.0, update=self._timed_update)

    # The update timer: None, or a function given each update's wall time (s).
    _update_timer = None

    def set_update_timer(self, record):
        """Time every periodic update: after each one, ``record(seconds)`` gets its wall
        time (``time.perf_counter`` around the update callback: reading the inputs,
        computing, writing the state; Drake's event dispatch around it is not
        included). ``None`` stops the timing."""
        self._update_timer = record

    def _timed_update(self, context, discrete_state):
        record = self._update_timer
        if record is None:
            return self._update(context, discrete_state)
        start = time.perf_counter()
        result = self._update(context, discrete_state)
        record(time.perf_counter() - start)
        return result

    def compute(self, context, twist, q, memory):
        """One update: returns (rates, mode, scale, status, fault, new memory or None)."""
        raise NotImplementedError

    def reset(self, context):
        """Zero the outputs and the memory in this system's ``context`` (as at the start)."""
        context.SetDiscreteState(self._rates_state, np.zeros(6))
        context.SetDiscreteState(self._mode_state, [0.0])
        context.SetDiscreteState(self._scale_state, [1.0])
        context.SetDiscreteState(self._status_state, [0.0])
        context.SetDiscreteState(self._fault_state, [0.0])
        if self._memory_state is not None:
            context.SetDiscreteState(self._memory_state, np.zeros(self._memory_size))

    def _update(self, context, discrete_state):
        twist = self._twist_input.Eval(context)
        q = self._positions_input.Eval(context)
        memory = (context.get_discrete_state(self._memory_state).value()
                  if self._memory_state is not None else None)
        rates, mode, scale, status, fault, new_memory = self.compute(
            context, twist, q, memory)
        discrete_state.set_value(self._rates_state, rates)
        discrete_state.set_value(self._mode_state, [float(mode)])
        discrete_state.set_value(self._scale_state, [float(scale)])
        discrete_state.set_value(self._status_state, [float(status)])
        discrete_state.set_value(self._fault_state, [float(fault)])
        if self._memory_state is not None:
            discrete_state.set_value(self._memory_state, new_memory)


class WristRateController(RateControllerSystem):
    """Joint rates for a commanded hand twist, through the wrist singularity.

    .. pydrake_system::

        name: WristRateController
        input_ports:
        - commanded_twist
        - joint_positions
        output_ports:
        - joint_rates
        - mode
        - scale
        - status
        - fault

    ``commanded_twist`` is [wx, wy, wz, vx, vy, vz] in hand axes (rad/s, m/s;
    angular first, as Drake orders a SpatialVelocity); ``joint_positions`` the six
    joint angles (rad). Every ``period`` seconds (offset 0) the controller samples
    both and computes the rates with :func:`wristdrake.resolved_rate.solve_step`;
    the outputs are discrete state, held until the next update:

    - ``joint_rates`` (6, rad/s), never above ``rate_limits``, and never
      carrying a joint past its position limit within the next period, as the
      integrator named by ``integrator`` moves it ("euler" for any that holds
      the rate, e.g. Drake's ``Integrator`` or a velocity-servoed plant);
    - ``mode``: 0 resolved rate, 1 coordinated wrist movement (hand held still);
    - ``scale``: the factor G applied to the command (1 unscaled; 0 while the
      coordinated movement holds the hand, or on a fault);
    - ``status``: bit flags of :mod:`wristdrake.resolved_rate` (dead band,
      arm damping, AB2 settling, blocked, hold, limit slowed, at limit);
    - ``fault``: 0, or a code when an input had a NaN or infinity, or a joint
      position beyond +-1000 rad (the rates are then zero for that step; the
      next good input recovers).

    Build it from a :class:`ControllerConfig` or keyword arguments of one.
    """

    def __init__(self, config=None, **kwargs):
        if config is None:
            config = ControllerConfig(**kwargs)
        elif kwargs:
            config = dataclasses.replace(config, **kwargs)
        if not isinstance(config, ControllerConfig):
            raise ValueError(f"config must be a ControllerConfig, got {config!r}")
        # Memory: clean rates (6), pending AB2 cancellation (6), started flag (1).
        super().__init__(period=config.period, memory_size=13)
        self._set_params(config)

    def _set_params(self, config):
        from wristdrake import fast
        self._config = config
        self._params = config.step_parameters()
        # The compiled kernel's packed parameters, or None for the Python reference.
        self._packed = (fast.pack_parameters(self._params)
                        if config.compiled and fast.AVAILABLE else None)
        self._fast_step = fast.step

    @property
    def compiled(self):
        """True when the updates run the compiled kernel (:mod:`wristdrake.fast`)."""
        return self._packed is not None

    @property
    def config(self):
        """The :class:`ControllerConfig` in force."""
        return self._config

    def step_parameters(self, context):
        """The :class:`~wristdrake.resolved_rate.StepParameters` of the next update."""
        return self._params

    def set_config(self, config):
        """Use ``config`` from the next update on (no diagram rebuild).

        Only the numbers of :class:`~wristdrake.resolved_rate.StepParameters` are
        replaced; the update event keeps its period, so ``config.period`` must be
        the built one.

        Raises:
            ValueError: not a :class:`ControllerConfig`, or another period.
        """
        if not isinstance(config, ControllerConfig):
            raise ValueError(f"config must be a ControllerConfig, got {config!r}")
        if config.period != self._config.period:
            raise ValueError(f"period {config.period!r} s differs from the built controller's "
                             f"{self._config.period!r} s; build a new simulation")
        self._set_params(config)

    def _update(self, context, discrete_state):
        """The periodic update; with the compiled kernel one call, its result vector
        written by slices (:data:`wristdrake.fast.RESULT_SIZE` layout)."""
        if self._packed is None or type(self).step_parameters is not (
                WristRateController.step_parameters):
            return super()._update(context, discrete_state)
        out = self._fast_step(self._positions_input.Eval(context),
                              self._twist_input.Eval(context), self._packed,
                              context.get_discrete_state(self._memory_state).value())
        discrete_state.set_value(self._rates_state, out[0:6])
        discrete_state.set_value(self._mode_state, out[6:7])
        discrete_state.set_value(self._scale_state, out[7:8])
        discrete_state.set_value(self._status_state, out[8:9])
        discrete_state.set_value(self._fault_state, out[9:10])
        discrete_state.set_value(self._memory_state, out[10:23])

    def compute(self, context, twist, q, memory):
        """:func:`wristdrake.resolved_rate.solve_step`, with its memory as state
        (through the compiled kernel when :attr:`compiled`)."""
        if self._packed is not None and type(self).step_parameters is (
                WristRateController.step_parameters):
            out = self._fast_step(q, twist, self._packed, memory)
            return (out[0:6], out[6], out[7], out[8], out[9], out[10:23])
        step_memory = rr.StepMemory(clean_rates=np.array(memory[0:6]),
                                    pending=np.array(memory[6:12]), started=bool(memory[12]))
        out = rr.solve_step(q, twist, self.step_parameters(context), step_memory)
        mem = out.memory
        new_memory = np.concatenate(
            [mem.clean_rates, mem.pending, [1.0 if mem.started else 0.0]])
        return out.rates, out.mode, out.scale, out.status, out.fault, new_memory
