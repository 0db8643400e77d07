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

Each field's doc, unit, check, scenario-file key and how the step kernel reads it are
written once, as its field metadata (:func:`parameter`); the scenario's view, the
constructor's checks, :func:`kernel_values` and :func:`parameter_table` (the table in
docs/controller.md) read them from ``dataclasses.fields(ControllerConfig)``.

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

DEG = math.pi / 180.0  # rad per degree: the package's one, for the *_deg edges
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


class Check:
    """The check of one :class:`ControllerConfig` field (its ``metadata["check"]``):
    called with the field's name and value, it returns the value to store or raises
    :class:`ParameterError`; :attr:`text` says what it accepts (the docs table).

    ``kind`` is one of ``"choice"`` (``choices``), ``"open"`` (in ``(lo, hi)``),
    ``"positive"`` (``allow_zero``: >= 0; ``below``: and < ``below``), ``"flag"``,
    ``"six"`` (six finite numbers, ``positive`` or within +-``bound``) and
    ``"instance"`` (of ``cls``).
    """

    def __init__(self, kind, **options):
        self.kind, self.options = kind, options

    def __call__(self, name, value):
        o = self.options
        if self.kind == "choice":
            return check_choice(name, value, o["choices"])
        if self.kind == "open":
            return check_open_interval(name, value, o["lo"], o["hi"])
        if self.kind == "flag":
            return check_bool(name, value)
        if self.kind == "instance":
            if not isinstance(value, o["cls"]):
                raise ParameterError(name, f"{name} must be an {o['cls'].__name__}, got {value!r}")
            return value
        if self.kind == "positive":
            value = check_positive(name, value, allow_zero=o.get("allow_zero", False))
            below = o.get("below")
            if below is not None and value >= below:
                raise ParameterError(name, f"{name} must be below {o['below_text']}, got {value!r}")
            return value
        # "six": infinite entries pass check_six to be refused with the bound.
        values = check_six(name, value, finite=not o.get("bound"))
        for i, v in enumerate(values):
            if o.get("positive") and not v > 0.0:
                raise ParameterError(name, f"{name}[{i}] must be positive, got {v!r}")
            if o.get("bound") and not abs(v) <= o["bound"]:
                raise ParameterError(
                    name, f"{name}[{i}] must be finite and within +-{o['bound']:g} rad, got {v!r}"
                )
        return values

    def words(self, scale=1.0):
        """A "positive" check in words, its bound in a unit ``scale`` SI units large
        (``positive and below 90``: a scenario's ``_deg`` key)."""
        o = self.options
        bound = f"{o['below'] / scale:g}" if o.get("below") is not None else None
        if o.get("allow_zero"):
            return "a non-negative number" + (f" below {bound}" if bound else "")
        return "positive" + (f" and below {bound}" if bound else "")

    def text(self, scale=1.0, unit=""):
        """What the check accepts, in a unit ``scale`` SI units large (the docs table)."""
        o = self.options
        if self.kind == "choice":
            return "one of " + ", ".join(f"`{c}`" for c in o["choices"])
        if self.kind == "open":
            return f"in ({o['lo']:g}, {o['hi']:g})"
        if self.kind == "flag":
            return "true or false"
        if self.kind == "instance":
            return f"an `{o['cls'].__name__}`"
        if self.kind == "positive":
            text = ">= 0" if o.get("allow_zero") else "> 0"
            if o.get("below") is not None:
                text += f", < {o['below'] / scale:g}" + (f" {unit}" if unit else "")
            return text
        if o.get("positive"):
            return "6 numbers > 0"
        return f"6 numbers within +-{o['bound']:g} rad"


def parameter(default, doc, check, *, unit="", file_key=None, file_scale=1.0, kernel=None):
    """A :class:`ControllerConfig` field with its schema in ``metadata``, the one place
    each parameter is described (see :func:`parameter_table`, :func:`kernel_values`):

    - ``doc``: one line, what it is; ``unit``: its SI unit (``""``: dimensionless).
    - ``check``: a :class:`Check`, run by the constructor.
    - ``file_key``: its key in a scenario's ``controller:`` block (None: not there);
      ``file_scale``: SI units per file unit (:data:`DEG` for a ``_deg`` key).
    - ``kernel``: how the kernel reads it, a function of the config returning a float
      or a tuple of floats (None: the kernel does not).
    """
    return dataclasses.field(
        default=default,
        metadata={
            "doc": doc,
            "unit": unit,
            "check": check,
            "file_key": file_key,
            "file_scale": file_scale,
            "kernel": kernel,
        },
    )


def _same(name):
    return lambda c: getattr(c, name)


def _is(name, value):
    return lambda c: 1.0 if getattr(c, name) == value else 0.0


@dataclasses.dataclass(frozen=True)
class ControllerConfig:
    """Parameters of the method (SI units; the defaults are the paper's where it gives them).

    Checked on construction (:class:`ParameterError` naming the field); scalars
    are stored as floats, flags as bools, the six-vectors as tuples of floats.
    Each field's unit, scenario-file key, check and one-line doc are its
    ``dataclasses.fields(ControllerConfig)`` metadata (:func:`parameter`); the table
    in docs/controller.md is :func:`parameter_table`.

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
            overshoot ("euler" also fits any integrator that holds the rate). The
            default here is "euler", for a controller in the user's own diagram, whose
            integrator the config cannot know; a scenario's config takes the scenario's
            ``integrator`` (default "ab2": the paper's scheme, and the
            :class:`~wristdrake.station.integrator.JointRateIntegrator` its simulation
            builds), so the two agree in every simulation the library builds.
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
            paper's arm); :func:`wristdrake.arms.fit.fit_arm_kinematics` reads it from a
            plant. Limits, rates and angles are in that model's joint convention.
        compiled: run the law (:mod:`wristdrake.control.resolved_rate`) compiled
            (:mod:`wristdrake.kernel`, the same numbers to 1e-12) when numba is
            installed and ``WRISTDRAKE_NO_JIT`` is not set; False: always the
            same functions as plain Python.
    """

    method: str = parameter(
        "coordinated",
        "resolved_rate: eqs. 3-6 and rate scaling; coordinated: the same plus eq. 14",
        Check("choice", choices=METHODS),
        file_key="method",
        kernel=_is("method", "coordinated"),
    )
    dead_band: float = parameter(
        1e-5,
        "eta of eq. 6 (the paper's 1e-5)",
        Check("open", lo=0.0, hi=1.0),
        file_key="dead_band",
        kernel=_same("dead_band"),
    )
    coordination_band: float = parameter(
        0.01 * DEG,
        "delta5 of eq. 14 (the paper's 0.01 deg)",
        Check("positive", below=math.pi / 2, below_text="pi/2 rad"),
        unit="rad",
        file_key="coordination_band_deg",
        file_scale=DEG,
        kernel=_same("coordination_band"),
    )
    rate_limits: tuple = parameter(
        None,
        "M_i of joints 1-6 (not given: the model's; alone: the paper's 0.5)",
        Check("six", positive=True),
        unit="rad/s",
        file_key="rate_limits",
        kernel=_same("rate_limits"),
    )
    position_lower: tuple = parameter(
        None,
        "joint lower limits (file: the model's, `position_limits_deg:` overrides)",
        Check("six", bound=MAX_ABS_LIMIT),
        unit="rad",
        kernel=lambda c: c.canonical.position_lower,  # as the equations use them
    )
    position_upper: tuple = parameter(
        None,
        "joint upper limits (file: as position_lower)",
        Check("six", bound=MAX_ABS_LIMIT),
        unit="rad",
        kernel=lambda c: c.canonical.position_upper,
    )
    period: float = parameter(
        1.0 / 32.0,
        "control period h (the paper's 1/32 s)",
        Check("positive"),
        unit="s",
        file_key="period",
        kernel=_same("period"),
    )
    integrator: str = parameter(
        "euler",
        "the scheme integrating the rates downstream. Alone `euler`: right for anything "
        "that holds the rate over the period (Drake's `Integrator`, a velocity servo); a "
        "scenario's is its `integrator:` (default `ab2`, the paper's Adams-Bashforth, "
        "which its simulation builds)",
        Check("choice", choices=INTEGRATORS),
        kernel=_is("integrator", "ab2"),
    )
    arm_singular_threshold: float = parameter(
        0.02,
        "elbow filter threshold on an arm of the paper's size (scaled by the arm's reach)",
        Check("positive"),
        unit="m/rad",
        file_key="arm_singular_threshold",
        kernel=lambda c: c.arm_filter[0],
    )
    arm_max_damping: float = parameter(
        0.02,
        "elbow filter damping at a zero singular value (scaled the same way)",
        Check("positive", allow_zero=True),
        unit="m/rad",
        file_key="arm_max_damping",
        kernel=lambda c: c.arm_filter[1],
    )
    limit_aware: bool = parameter(
        True,
        "slow the whole command near a joint-angle limit (false: the paper's hard stop)",
        Check("flag"),
        file_key="limit_aware",
        kernel=_is("limit_aware", True),
    )
    singular_tolerance: float = parameter(
        0.0,
        "eps: how far the hand may leave the exact path near theta5 = 0 (0: exact)",
        Check(
            "positive",
            allow_zero=True,
            below=MAX_SINGULAR_TOLERANCE,
            below_text=f"{MAX_SINGULAR_TOLERANCE!r} rad (45 deg)",
        ),
        unit="rad",
        file_key="singular_tolerance_deg",
        file_scale=DEG,
        kernel=_same("singular_tolerance"),
    )
    arm: kinematics.ArmKinematics = parameter(
        kinematics.PAPER_ARM,
        "the arm's kinematics (file: read from the model)",
        Check("instance", cls=kinematics.ArmKinematics),
    )
    compiled: bool = parameter(
        True,
        "use the compiled kernel when numba is installed",
        Check("flag"),
    )
    # Which of rate_limits, position_lower, position_upper are the model's (not given):
    # set by the constructor; a field so that dataclasses.replace() carries it over.
    limits_from_model: tuple = dataclasses.field(default=None, repr=False, compare=False)

    def __post_init__(self):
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
                object.__setattr__(self, name, default)
                flags.append(True)
            else:
                flags.append(
                    bool(
                        before is not None
                        and before[i]
                        and check_six(name, value, finite=False) == default
                    )
                )
        object.__setattr__(self, "limits_from_model", tuple(flags))
        checked = _checked_values({f.name: getattr(self, f.name) for f in PARAMETERS})
        for name, value in checked.items():
            object.__setattr__(self, name, value)

    def kernel_values(self):
        """:func:`kernel_values` of this config: what the law reads of it, by field name."""
        return kernel_values(self)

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


# The parameters (every field but limits_from_model), each with its schema.
PARAMETERS = tuple(f for f in dataclasses.fields(ControllerConfig) if "check" in f.metadata)


def _checked_values(values):
    """``values`` (every field of :data:`PARAMETERS`) as each field's own check (its
    schema's ``metadata["check"]``) returns it, and the position limits' order checked.

    Raises:
        ParameterError: the first value that does not fit, named.
    """
    out = {f.name: f.metadata["check"](f.name, values[f.name]) for f in PARAMETERS}
    lower, upper = out["position_lower"], out["position_upper"]
    for i in range(6):
        if not lower[i] < upper[i]:
            raise ParameterError(
                "position_lower",
                f"position limits of joint {i + 1}: lower {lower[i]!r} "
                f"must be below upper {upper[i]!r}",
            )
    return out


def check_parameters(**values):
    """The checks ``ControllerConfig(**values)`` makes, without building one (a
    pre-check of values whose config is built later, once).

    >>> check_parameters(dead_band=1.5)
    Traceback (most recent call last):
    ...
    wristdrake.control.config.ParameterError: dead_band must be in (0, 1), got 1.5

    Raises:
        ParameterError: the first value that does not fit, named as the constructor
            names it.
    """
    unknown = sorted(set(values) - {f.name for f in PARAMETERS})
    if unknown:
        raise TypeError(f"check_parameters() got unknown parameters {unknown}")
    defaults = {
        "rate_limits": PAPER_RATE_LIMITS,
        "position_lower": DEFAULT_LOWER,
        "position_upper": DEFAULT_UPPER,
    }
    full = {}
    for f in PARAMETERS:
        value = values.get(f.name, f.default)
        full[f.name] = defaults[f.name] if value is None and f.name in defaults else value
    _checked_values(full)


def file_parameters():
    """The parameters of a scenario's ``controller:`` block: (field, file key, SI units
    per file unit), in the config's order (the view
    :class:`wristdrake.scenarios.scenario.ControllerScenario` is made from them)."""
    return tuple(
        (f, f.metadata["file_key"], f.metadata["file_scale"])
        for f in PARAMETERS
        if f.metadata["file_key"] is not None
    )


def kernel_values(config):
    """The values the step kernel reads, by field name, in the config's order: floats
    and tuples of floats (flags and choices as 1.0 / 0.0, the limits as canonical
    angles, the elbow filter scaled to the arm: each field's ``metadata["kernel"]``).

    >>> kernel_values(ControllerConfig())["method"], kernel_values(ControllerConfig())["period"]
    (1.0, 0.03125)
    """
    return {f.name: f.metadata["kernel"](config) for f in PARAMETERS if f.metadata["kernel"]}


def _shown_default(f, scale):
    default = f.default
    if default is None:
        return "the model's"
    if isinstance(default, bool):
        return "true" if default else "false"
    if isinstance(default, str):
        return f"`{default}`"
    if isinstance(default, float):
        return f"{default / scale:.6g}"
    return "the paper's arm"


def parameter_table():
    """The Markdown table of the controller's parameters, from their schema (in
    docs/controller.md between the ``parameter-table`` markers; a test compares)."""
    rows = [
        "| `ControllerConfig` field | scenario file | unit | default (file's unit) | accepts "
        "| meaning |",
        "|---|---|---|---|---|---|",
    ]
    for f in PARAMETERS:
        m = f.metadata
        key, scale = m["file_key"], m["file_scale"]
        file_unit = "deg" if scale == DEG else m["unit"]
        where = f"`controller.{key}`" if key else "-"
        unit = m["unit"] or "-"
        if key and file_unit != m["unit"]:
            unit += f" (file: {file_unit})"
        rows.append(
            f"| `{f.name}` | {where} | {unit} | {_shown_default(f, scale)} "
            f"| {m['check'].text(scale, file_unit)} | {m['doc']} |"
        )
    return "\n".join(rows) + "\n"
