"""WristRateController: the paper's resolved-rate control as a Drake LeafSystem."""

import dataclasses
import time

import numpy as np

from pydrake.systems.framework import BasicVector, LeafSystem

from wristdrake import resolved_rate as rr
# The parameter type lives with its checks (wristdrake.params); these are its public names here.
from wristdrake.params import INTEGRATORS, METHODS, ControllerConfig  # noqa: F401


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
        # The compiled kernel's packed parameters, or None for the Python reference.
        self._packed = (fast.pack_parameters(config)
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
        """The :class:`ControllerConfig` the next update in ``context`` uses (:attr:`config`;
        a subclass may choose another, as the teleop controller does by its method)."""
        return self._config

    def set_config(self, config):
        """Use ``config`` from the next update on (no diagram rebuild).

        The parameters are replaced; the update event keeps its period, so
        ``config.period`` must be the built one.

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
