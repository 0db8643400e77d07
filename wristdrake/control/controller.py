"""WristRateController: the paper's resolved-rate control as a Drake LeafSystem."""

import dataclasses
import time

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from wristdrake import kernel as fast
from wristdrake.control import resolved_rate as rr

# The parameter type lives with its checks (wristdrake.control.config); its public names
# here.
from wristdrake.control.config import INTEGRATORS, METHODS, ControllerConfig  # noqa: F401

# WristRateController's memory, (name, size) of each discrete state group: the
# clean rates (rad/s) and pending AB2 cancellation (rad/s) of the predictor's books
# (wristdrake.control.resolved_rate.StepMemory), the started flag (0 before the first update),
# singular_tolerance's tube: the tracking flag and the exact path's reference
# orientation (3x3, row by row), and the step's orientation deviation from the
# exact path (rad; also the output port ``orientation_deviation``, never read back).
MEMORY_GROUPS = (
    ("clean_rates", 6),
    ("pending", 6),
    ("started", 1),
    ("tracking", 1),
    ("reference", 9),
    ("orientation_deviation", 1),
)


class RateControllerSystem(LeafSystem):
    """Ports, state and the periodic update that every rate controller here shares.

    Inputs ``commanded_twist`` (6) and ``joint_positions`` (6); outputs, all discrete
    state updated every ``period`` seconds (offset 0) and held in between:
    ``joint_rates`` (6), ``mode``, ``scale``, ``status``, ``fault`` (1 each). A subclass
    supplies :meth:`compute`; with ``memory`` it also gets named discrete state groups
    (zero at the start) that :meth:`compute` reads and replaces.

    Args:
        period: the update period (in seconds).
        memory: (name, size) of each memory group, in the order :meth:`compute`
            takes them.
    """

    def __init__(self, *, period, memory=()):
        super().__init__()
        self._twist_input = self.DeclareVectorInputPort("commanded_twist", 6)
        self._positions_input = self.DeclareVectorInputPort("joint_positions", 6)
        self._rates_state = self.DeclareDiscreteState(6)
        self._mode_state = self.DeclareDiscreteState(1)
        self._scale_state = self.DeclareDiscreteState(BasicVector([1.0]))
        self._status_state = self.DeclareDiscreteState(1)
        self._fault_state = self.DeclareDiscreteState(1)
        self._memory_states = {name: self.DeclareDiscreteState(size) for name, size in memory}
        self._default_state = None  # the default context's, made on first use
        self.DeclareStateOutputPort("joint_rates", self._rates_state)
        self.DeclareStateOutputPort("mode", self._mode_state)
        self.DeclareStateOutputPort("scale", self._scale_state)
        self.DeclareStateOutputPort("status", self._status_state)
        self.DeclareStateOutputPort("fault", self._fault_state)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=period, offset_sec=0.0, update=self._timed_update
        )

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

    def memory_state(self, name):
        """The discrete state group (index) of memory group ``name``."""
        if name not in self._memory_states:
            raise ValueError(
                f"no memory group {name!r}; the groups: {', '.join(self._memory_states) or 'none'}"
            )
        return self._memory_states[name]

    def compute(self, context, twist, q, memory):
        """One update: returns (rates, mode, scale, status, fault, new memory or None);
        ``memory`` holds the memory groups' values in declaration order, as does
        the new memory."""
        raise NotImplementedError

    def reset(self, context):
        """The state of a default context in this system's ``context``: zero outputs
        (scale 1) and memory, as at the start; parameters are kept."""
        if self._default_state is None:
            self._default_state = self.CreateDefaultContext().get_discrete_state().Clone()
        context.SetDiscreteState(self._default_state)

    def _update(self, context, discrete_state):
        twist = self._twist_input.Eval(context)
        q = self._positions_input.Eval(context)
        memory = tuple(context.get_discrete_state(i).value() for i in self._memory_states.values())
        rates, mode, scale, status, fault, new_memory = self.compute(context, twist, q, memory)
        discrete_state.set_value(self._rates_state, rates)
        discrete_state.set_value(self._mode_state, [float(mode)])
        discrete_state.set_value(self._scale_state, [float(scale)])
        discrete_state.set_value(self._status_state, [float(status)])
        discrete_state.set_value(self._fault_state, [float(fault)])
        if self._memory_states:
            for index, value in zip(self._memory_states.values(), new_memory):
                discrete_state.set_value(index, value)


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
        - orientation_deviation

    ``commanded_twist`` is [wx, wy, wz, vx, vy, vz] in hand axes (rad/s, m/s;
    angular first, as Drake orders a SpatialVelocity); ``joint_positions`` the six
    joint angles (rad). Every ``period`` seconds (offset 0) the controller samples
    both and computes the rates with :func:`wristdrake.control.resolved_rate.solve_step`;
    the outputs are discrete state, held until the next update:

    - ``joint_rates`` (6, rad/s), never above ``rate_limits``, and never
      carrying a joint past its position limit within the next period, as the
      integrator named by ``integrator`` moves it ("euler" for any that holds
      the rate, e.g. Drake's ``Integrator`` or a velocity-servoed plant);
    - ``mode``: 0 resolved rate, 1 coordinated wrist movement (hand held still);
    - ``scale``: the factor G applied to the command (1 unscaled; 0 while the
      coordinated movement holds the hand, or on a fault);
    - ``status``: bit flags of :mod:`wristdrake.control.resolved_rate` (dead band,
      arm damping, AB2 settling, blocked, hold, limit slowed, at limit);
    - ``fault``: 0, or a code when an input had a NaN or infinity, or a joint
      position beyond +-1000 rad (the rates are then zero for that step; the
      next good input recovers);
    - ``orientation_deviation`` (rad): with ``singular_tolerance`` > 0, how far
      the hand's orientation at the update lies from the exact commanded path
      (:func:`wristdrake.control.resolved_rate.solve_tolerant_step`; at most the
      tolerance); 0 on the exact path.

    Build it from a :class:`ControllerConfig` or keyword arguments of one.
    """

    def __init__(self, config=None, **kwargs):
        if config is None:
            config = ControllerConfig(**kwargs)
        elif kwargs:
            config = dataclasses.replace(config, **kwargs)
        if not isinstance(config, ControllerConfig):
            raise ValueError(f"config must be a ControllerConfig, got {config!r}")
        super().__init__(period=config.period, memory=MEMORY_GROUPS)
        self._memory_groups = tuple(self.memory_state(name) for name, _ in MEMORY_GROUPS)
        self.DeclareStateOutputPort(
            "orientation_deviation", self.memory_state("orientation_deviation")
        )
        self._set_params(config)

    def _set_params(self, config):
        self._config = config
        # The law's parameters of the config in force, packed in one vector (of the
        # other configs step_parameters chose: made once per config object too,
        # rr.packed_parameters_of).
        self._parameters = rr.packed_parameters_of(config)
        self._method = rr.method_code(config.method)
        self._step_into = _step_function(config)

    @property
    def compiled(self):
        """True when the updates with :attr:`config` run the compiled law
        (``compiled`` set and numba installed: :mod:`wristdrake.kernel`)."""
        return _compiles(self._config)

    @property
    def config(self):
        """The :class:`ControllerConfig` in force."""
        return self._config

    def step_parameters(self, context):
        """The :class:`ControllerConfig` the next update in ``context`` uses (:attr:`config`;
        a subclass may choose another, as the teleop controller does by its tolerance).

        A config chosen here must have the built period; each config object is made
        into the law's parameters once.
        """
        return self._config

    def step_method(self, context):
        """The method ("resolved_rate" or "coordinated") of the next update in
        ``context``: an input of the step (:attr:`config`'s method; a subclass may
        switch it at run time, as the teleop controller does)."""
        return self._config.method

    def _parameters_for(self, config):
        """The law's parameters for ``config``."""
        if config is self._config:
            return self._parameters
        if config.period != self._config.period:
            raise ValueError(
                f"step_parameters gave period {config.period!r} s; the controller "
                f"was built for {self._config.period!r} s"
            )
        return rr.packed_parameters_of(config)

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
            raise ValueError(
                f"period {config.period!r} s differs from the built controller's "
                f"{self._config.period!r} s; build a new simulation"
            )
        self._set_params(config)

    def get_memory(self, context):
        """The :class:`~wristdrake.control.resolved_rate.StepMemory` in this system's ``context``
        (groups ``clean_rates``, ``pending``, ``started``, ``tracking``, ``reference``)."""
        clean, pending, started, tracking, reference, _ = (
            context.get_discrete_state(i).value() for i in self._memory_groups
        )
        return _step_memory((clean, pending, started, tracking, reference))

    def set_memory(self, context, memory):
        """Write a :class:`~wristdrake.control.resolved_rate.StepMemory` into ``context``."""
        clean, pending, started, tracking, reference, _ = self._memory_groups
        context.SetDiscreteState(clean, np.asarray(memory.clean_rates, dtype=float))
        context.SetDiscreteState(pending, np.asarray(memory.pending, dtype=float))
        context.SetDiscreteState(started, [1.0 if memory.started else 0.0])
        context.SetDiscreteState(tracking, [1.0 if memory.tracking else 0.0])
        context.SetDiscreteState(reference, _reference_vector(memory))

    def _update(self, context, discrete_state):
        """The periodic update: one call of the law that reads the memory groups and
        writes every group in place (Drake fills ``discrete_state`` with the current
        state before the update)."""
        config = self.step_parameters(context)
        method = self.step_method(context)
        view = discrete_state.get_mutable_value
        clean, pending, started, tracking, reference, deviation = self._memory_groups
        step_into = self._step_into if config is self._config else _step_function(config)
        step_into(
            self._positions_input.Eval(context),
            self._twist_input.Eval(context),
            self._parameters_for(config),
            self._method if method == self._config.method else rr.method_code(method),
            view(self._rates_state),
            view(self._mode_state),
            view(self._scale_state),
            view(self._status_state),
            view(self._fault_state),
            view(clean),
            view(pending),
            view(started),
            view(tracking),
            view(reference),
            view(deviation),
        )

    def compute(self, context, twist, q, memory):
        """:func:`wristdrake.control.resolved_rate.solve_step` with its memory as the groups of
        :data:`MEMORY_GROUPS` (the update itself calls the law in place)."""
        out = rr.solve_step(
            q,
            twist,
            self.step_parameters(context),
            _step_memory(memory[:5]),
            self.step_method(context),
        )
        mem = out.memory
        new_memory = (
            mem.clean_rates,
            mem.pending,
            [1.0 if mem.started else 0.0],
            [1.0 if mem.tracking else 0.0],
            _reference_vector(mem),
            [out.deviation],
        )
        return out.rates, out.mode, out.scale, out.status, out.fault, new_memory


def _compiles(config):
    """True when updates with ``config`` run the compiled law: ``compiled`` set and
    numba installed."""
    return config.compiled and fast.AVAILABLE


def _step_function(config):
    """:func:`wristdrake.control.resolved_rate.step_into`, compiled or (``compiled`` off, or
    no numba) as plain Python."""
    if _compiles(config):
        return rr.step_into
    return _plain_step_into


def _plain_step_into(*args):
    """:func:`wristdrake.control.resolved_rate.step_into` as plain Python (a non-finite input
    is faulted or rescued in the law, without numpy's warnings)."""
    with np.errstate(over="ignore", invalid="ignore"):
        fast.plain(rr.step_into)(*args)


def _step_memory(groups):
    """A :class:`~wristdrake.control.resolved_rate.StepMemory` from the values of the memory
    groups ``clean_rates``, ``pending``, ``started``, ``tracking``, ``reference``."""
    clean, pending, started, tracking, reference = groups
    on = bool(tracking[0])
    return rr.StepMemory(
        clean_rates=np.array(clean),
        pending=np.array(pending),
        started=bool(started[0]),
        tracking=on,
        reference=np.array(reference, dtype=float).reshape(3, 3) if on else None,
    )


def _reference_vector(memory):
    """The ``reference`` group's nine values of a StepMemory (zeros off the tube)."""
    if memory.reference is None:
        return np.zeros(9)
    return np.asarray(memory.reference, dtype=float).reshape(9)
