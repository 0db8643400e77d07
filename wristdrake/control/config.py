"""The method's parameters: one type, :class:`ControllerConfig`, and its checks.

Every entry point builds a :class:`ControllerConfig`, so every parameter is checked
here and its default is written here: the controller
(:class:`wristdrake.control.controller.WristRateController`, which re-exports the type), the
step functions (:func:`wristdrake.control.resolved_rate.solve_step`,
:func:`wristdrake.control.resolved_rate.step_parameters`), the scenario loader (the file's
``controller:`` block is a view in the file's units,
:class:`wristdrake.scenarios.scenario.ControllerScenario`, whose defaults are these), the
station, compare, sweep and soak. The baselines check their rate limits and period
with the same functions (:func:`check_positive`, :func:`check_six`), and every
"is this a number" question of the package is :func:`is_number`.

A bad value raises :class:`ParameterError` (a ``ValueError``) whose one-line message
starts with the field's name.

>>> ControllerConfig(dead_band=0.5).dead_band
0.5
>>> ControllerConfig(dead_band=1.5)
Traceback (most recent call last):
...
wristdrake.control.config.ParameterError: dead_band must be in (0, 1), got 1.5
"""

import copy
import dataclasses
import functools
import math

import numpy as np

from wristdrake.arms import kinematics
from wristdrake.control.resolved_rate import MAX_ABS_LIMIT

METHODS = ("resolved_rate", "coordinated")
# The schemes of wristdrake.station.integrator.JointRateIntegrator (its SCHEMES are these).
INTEGRATORS = ("ab2", "euler")

DEG = math.pi / 180.0
# The paper arm's joint limits (rad; models/arm.sdf) and the paper's rate limits M_i
# (rad/s): a controller built alone, without a model, uses them.
DEFAULT_LOWER = tuple(x * DEG for x in (-160, -135, -150, -270, -95, -270))
DEFAULT_UPPER = tuple(x * DEG for x in (160, 135, 150, 270, 95, 270))
PAPER_RATE_LIMITS = (0.5,) * 6
# singular_tolerance must stay below this (rad, 45 deg): a tube that wide is no
# longer "near the path", and the step's linearisation is meant for small eps.
MAX_SINGULAR_TOLERANCE = math.pi / 4


class ParameterError(ValueError):
    """A controller parameter that is malformed or out of range.

    Attributes:
        field: the :class:`ControllerConfig` field at fault (``"rate_limits"`` also
            for one entry of it); the message starts with it.
    """

    def __init__(self, field, message):
        super().__init__(message)
        self.field = field


def is_number(x):
    """True for a real number: a Python or numpy int or float, not a bool, not text."""
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(
        x, (bool, np.bool_)
    )


def is_finite_number(x):
    """True for a finite :func:`is_number` (an int that ``float()`` overflows is not)."""
    if not is_number(x):
        return False
    try:
        return math.isfinite(float(x))
    except OverflowError:  # an int beyond the largest float
        return False


def shown(value):
    """``repr(value)``, an integer of over 30 digits summarised (a one-line message)."""
    if is_number(value) and isinstance(value, (int, np.integer)) and abs(int(value)) >= 10**30:
        return f"an integer of {len(str(abs(int(value))))} digits"
    return repr(value)


def _field(name):
    return name.split("[")[0]


def check_choice(name, value, choices):
    """``value`` if it is one of ``choices``, else a :class:`ParameterError`."""
    if not isinstance(value, str) or value not in choices:
        raise ParameterError(
            _field(name), f"{name} must be one of {', '.join(choices)}; got {value!r}"
        )
    return value


def check_positive(name, value, allow_zero=False):
    """``value`` as a float; a :class:`ParameterError` unless finite and > 0 (>= 0)."""
    if not is_finite_number(value) or value < 0 or (value == 0 and not allow_zero):
        kind = "non-negative" if allow_zero else "positive"
        raise ParameterError(
            _field(name), f"{name} must be a {kind} finite number, got {shown(value)}"
        )
    return float(value)


def check_open_interval(name, value, lo, hi):
    """``value`` as a float; a :class:`ParameterError` unless in (lo, hi)."""
    if not is_number(value) or not lo < value < hi:
        raise ParameterError(
            _field(name), f"{name} must be in ({lo:g}, {hi:g}), got {shown(value)}"
        )
    return float(value)


def check_bool(name, value):
    """``value`` as a bool; a :class:`ParameterError` unless a bool (or numpy's)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ParameterError(_field(name), f"{name} must be true or false, got {value!r}")
    return bool(value)


def check_six(name, values, *, finite=True):
    """Six finite numbers (``finite=False``: not NaN) as a tuple of floats, else a
    :class:`ParameterError`."""
    try:
        values = tuple(values)
    except TypeError:
        raise ParameterError(name, f"{name} must be a list of 6 numbers, got {values!r}") from None
    if len(values) != 6:
        raise ParameterError(name, f"{name} must have 6 entries, got {len(values)}")
    for i, v in enumerate(values):
        infinite = isinstance(v, (float, np.floating)) and math.isinf(v)
        if not (is_finite_number(v) or (infinite and not finite)):
            kind = "a finite number" if finite or is_number(v) else "a number"
            raise ParameterError(name, f"{name}[{i}] must be {kind}, got {shown(v)}")
    return tuple(float(v) for v in values)


@dataclasses.dataclass(frozen=True)
class ControllerConfig:
    """Parameters of the method (SI units; the defaults are the paper's where it gives them).

    Checked on construction (:class:`ParameterError` naming the field); scalars
    are stored as floats, flags as bools, the six-vectors as tuples of floats.

    Attributes:
        method: "resolved_rate" (eqs. 3-6 and rate scaling) or "coordinated"
            (the same plus the coordinated wrist movement of eq. 14).
        dead_band: eta of eq. 6 (dimensionless, in (0, 1); the paper's 1e-5).
        coordination_band: delta5 of eq. 14 (in radians, below pi/2; the paper's
            0.01 deg).
        rate_limits: M_i for joints 1-6 (in rad/s, positive). Not given (None),
            the model's: :func:`wristdrake.simulation.runner.add_wrist_controller` takes
            them from the plant; a controller built alone uses the paper's 0.5.
            The same holds for the position limits (the paper arm's by default).
        position_lower: joint lower limits (in radians, finite, within
            +-:data:`~wristdrake.control.resolved_rate.MAX_ABS_LIMIT` = 100 rad): the
            controller never commands a joint past them and uses them to choose
            the coordinated movement's target.
        position_upper: joint upper limits (in radians, same bounds).
        period: control period (in seconds, positive; the paper's 1/32 s).
        integrator: "ab2" or "euler": the scheme that integrates the rates
            downstream, so the coordinated movement lands on its target without
            overshoot ("euler" also fits any integrator that holds the rate).
        arm_singular_threshold: elbow-singularity filter threshold (in m/rad on an
            arm of the paper's size; on any arm it is scaled by the arm's
            :attr:`~wristdrake.arms.kinematics.OpwLengths.length_scale`, its reach
            c2 + hypot(a2, c3) over the paper's 0.864 m: :attr:`arm_filter`).
        arm_max_damping: the filter's damping at a zero singular value (in m/rad,
            scaled the same way).
        limit_aware: instead of the hard stop at the joint-angle limits (a
            joint stops on its limit, the others go on, status ``at_limit``),
            slow the whole command uniformly as a joint approaches its limit, so
            the hand keeps the commanded direction and stops before any joint
            reaches one (:func:`wristdrake.control.resolved_rate.limit_scale`). On by
            default; False is the paper's hard stop (its scenarios say so).
        singular_tolerance: eps, how far (in radians, >= 0, below
            :data:`MAX_SINGULAR_TOLERANCE`) the hand's orientation may leave the
            exact commanded path near the wrist singularity so that the wrist cuts
            through theta5 = 0 instead of swinging around it
            (:func:`wristdrake.control.resolved_rate.solve_tolerant_step`). 0 (default):
            the exact path, the paper's method.
        arm: the arm's :class:`wristdrake.arms.kinematics.ArmKinematics` (default: the
            paper's arm); :func:`wristdrake.arms.model.fit_arm_kinematics` reads it from a
            plant. Limits, rates and angles are in that model's joint convention.
        compiled: run the law (:mod:`wristdrake.control.resolved_rate`) compiled
            (:mod:`wristdrake.kernel`, the same numbers to 1e-12) when numba is
            installed and ``WRISTDRAKE_NO_JIT`` is not set; False: always the
            same functions as plain Python.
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
    limit_aware: bool = True
    singular_tolerance: float = 0.0
    arm: kinematics.ArmKinematics = kinematics.PAPER_ARM
    compiled: bool = True
    # Which of rate_limits, position_lower, position_upper are the model's (not given):
    # set by the constructor; a field so that dataclasses.replace() carries it over.
    limits_from_model: tuple = dataclasses.field(default=None, repr=False, compare=False)

    def __post_init__(self):
        def store(name, value):
            object.__setattr__(self, name, value)

        check_choice("method", self.method, METHODS)
        check_choice("integrator", self.integrator, INTEGRATORS)
        store("dead_band", check_open_interval("dead_band", self.dead_band, 0.0, 1.0))
        band = check_positive("coordination_band", self.coordination_band)
        if band >= math.pi / 2:
            raise ParameterError(
                "coordination_band", f"coordination_band must be below pi/2 rad, got {band!r}"
            )
        store("coordination_band", band)
        store("period", check_positive("period", self.period))
        store(
            "arm_singular_threshold",
            check_positive("arm_singular_threshold", self.arm_singular_threshold),
        )
        store(
            "arm_max_damping",
            check_positive("arm_max_damping", self.arm_max_damping, allow_zero=True),
        )
        if not isinstance(self.arm, kinematics.ArmKinematics):
            raise ParameterError("arm", f"arm must be an ArmKinematics, got {self.arm!r}")
        store("limit_aware", check_bool("limit_aware", self.limit_aware))
        tolerance = check_positive("singular_tolerance", self.singular_tolerance, allow_zero=True)
        if tolerance >= MAX_SINGULAR_TOLERANCE:
            raise ParameterError(
                "singular_tolerance",
                f"singular_tolerance must be below {MAX_SINGULAR_TOLERANCE!r} rad (45 deg), "
                f"got {tolerance!r}",
            )
        store("singular_tolerance", tolerance)
        store("compiled", check_bool("compiled", self.compiled))
        # Limits not given are the model's: add_wrist_controller takes them from the
        # plant (limits_from_model says which); here they are the paper arm's. A copy
        # made by dataclasses.replace() passes the flags on: a limit still equal to
        # the default it was given is still the model's.
        before = self.limits_from_model
        if before is not None and not (
            isinstance(before, tuple)
            and len(before) == 3
            and all(isinstance(b, (bool, np.bool_)) for b in before)
        ):
            raise ParameterError(
                "limits_from_model",
                f"limits_from_model is set by the constructor (three "
                f"flags or None), got {before!r}",
            )
        flags = []
        for i, (name, default) in enumerate(
            (
                ("rate_limits", PAPER_RATE_LIMITS),
                ("position_lower", DEFAULT_LOWER),
                ("position_upper", DEFAULT_UPPER),
            )
        ):
            value = getattr(self, name)
            if value is None:
                store(name, default)
                flags.append(True)
            else:
                flags.append(
                    bool(
                        before is not None
                        and before[i]
                        and check_six(name, value, finite=False) == default
                    )
                )
        store("limits_from_model", tuple(flags))
        rates = check_six("rate_limits", self.rate_limits)
        for i, m in enumerate(rates):
            if not m > 0.0:
                raise ParameterError("rate_limits", f"rate_limits[{i}] must be positive, got {m!r}")
        # (Infinite position limits pass here to be refused with the +-100 rad bound.)
        lower = check_six("position_lower", self.position_lower, finite=False)
        upper = check_six("position_upper", self.position_upper, finite=False)
        for name, values in (("position_lower", lower), ("position_upper", upper)):
            for i, v in enumerate(values):
                if not abs(v) <= MAX_ABS_LIMIT:
                    raise ParameterError(
                        name,
                        f"{name}[{i}] must be finite and within +-{MAX_ABS_LIMIT:g} rad, got {v!r}",
                    )
        for i in range(6):
            if not lower[i] < upper[i]:
                raise ParameterError(
                    "position_lower",
                    f"position limits of joint {i + 1}: lower {lower[i]!r} "
                    f"must be below upper {upper[i]!r}",
                )
        store("rate_limits", rates)
        store("position_lower", lower)
        store("position_upper", upper)

    @functools.cached_property
    def arm_filter(self):
        """(threshold, damping) of the elbow filter on this arm (m/rad): the two
        parameters times the arm's length scale (its reach / 0.864 m), so that the same
        arm built 10 times larger filters the same poses the same way (the singular
        values of the wrist-centre Jacobian scale with the arm). The paper's arm: the
        parameters themselves, to the bit."""
        scale = self.arm.lengths.length_scale
        if scale == 1.0:
            return self.arm_singular_threshold, self.arm_max_damping
        return self.arm_singular_threshold * scale, self.arm_max_damping * scale

    @functools.cached_property
    def canonical(self):
        """These parameters with the limits as canonical angles (what the equations use).

        For an arm whose canonical angles are its joints (the paper's), ``self``;
        otherwise a copy with the limits mapped by
        :meth:`~wristdrake.arms.kinematics.ArmKinematics.canonical_limits` and the arm
        reduced to its canonical lengths (not checked again: the image of checked
        limits, which may lie up to the joint offsets beyond +-100 rad).
        """
        if self.arm.canonical_is_model:
            return self
        lower, upper = self.arm.canonical_limits(self.position_lower, self.position_upper)
        view = copy.copy(self)  # the fields as they are, without __post_init__
        for name, value in (
            ("position_lower", tuple(lower)),
            ("position_upper", tuple(upper)),
            ("arm", kinematics.ArmKinematics(lengths=self.arm.lengths)),
        ):
            object.__setattr__(view, name, value)
        return view
