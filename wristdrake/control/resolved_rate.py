"""The control law: the paper's rate equations as plain functions of numbers (no Drake
Context), written once in the subset of Python that numba compiles.

Each function marked ``@fast.jit`` runs compiled when numba is installed and as plain
Python otherwise (:mod:`wristdrake.kernel`; :func:`wristdrake.kernel.plain` gives the
plain-Python form of any of them). Units: radians, rad/s, metres, m/s. Twists are
[wx, wy, wz, vx, vy, vz] in hand axes (angular first, as Drake orders a SpatialVelocity).

- :func:`wrist_rates_of`: eqs. 3-5 with the dead band of eq. 6.
- :func:`arm_rates_of`: joints 1-3 from the commanded linear velocity, with a
  singular-value filter at the elbow singularity (documented there).
- :func:`scale_to_limits_of`: steps 1-3 of the paper (eq. 13), uniform scaling.
- :func:`coordination_candidate`: the least rotation of joints 4 and 6 (equal and
  opposite) that lays joint 5's axis along the commanded rotation, within limits.
- :func:`limit_scale_of`, :func:`stop_at_limits`, :func:`limit_step`,
  :func:`displacement`: the position limits (``limit_aware``'s finite-time
  approach), with each joint's next displacement predicted as the integrator will
  make it (the AB2 rule, once).
- :func:`tolerant_track` and its helpers: ``singular_tolerance``'s tube.
- :func:`step`, :func:`step_into`: one control update combining them on
  :class:`StepParameters` (a ControllerConfig's numbers, by field name),
  :class:`Memory` and :class:`Outputs`; ``step_into`` on a controller's state
  groups, in place (what the LeafSystem calls).
- :func:`solve_step`: :func:`step` on a ControllerConfig and a :class:`StepMemory`
  (a thin wrapper), like :func:`wrist_rates`, :func:`scale_to_limits`,
  :func:`coordination_target`, :func:`limit_scale`, :func:`predicted_displacement`
  and :func:`canonical_rooms` for theirs.

Worked example (paper, basic maneuver, first step): at the singular zero pose a
command wx = 0.5 rad/s makes joints 4 and 6 counter-rotate at the rate limit:

>>> import numpy as np
>>> from wristdrake.control.config import ControllerConfig
>>> p = ControllerConfig(integrator="ab2", limit_aware=False)  # the paper's
>>> out = solve_step(np.zeros(6), np.array([0.5, 0, 0, 0, 0, 0]), p, StepMemory())
>>> np.round(out.rates, 6).tolist()
[0.0, 0.0, 0.0, -0.5, 0.0, 0.5]
"""

import collections
import dataclasses
import math
import typing
from typing import Annotated, NamedTuple

import numpy as np

from wristdrake import kernel as fast
from wristdrake.arms import kinematics
from wristdrake.control import status
from wristdrake.control.status import FAULT_NAMES, MODE_NAMES, Fault, Mode, Status  # noqa: F401

# Modes and faults as integers (the compiled kernel's constants): aliases of
# wristdrake.control.status.Mode and Fault, their one enumeration.
MODE_RESOLVED_RATE = int(Mode.RESOLVED_RATE)
MODE_COORDINATED = int(Mode.COORDINATED)

# Status bits: conditions in force during a step (several may be set), as integers
# (the compiled kernel's constants); their one enumeration is wristdrake.control.status.Status.
STATUS_DEAD_BAND = int(Status.DEAD_BAND)  # eq. 6 replaced sin(theta5), changed theta4_dot
STATUS_ARM_DAMPED = int(Status.ARM_DAMPED)  # elbow-singularity filter changed joints 1-3
STATUS_SETTLING = int(Status.SETTLING)  # AB2 history cancellation around a coordinated move
STATUS_BLOCKED = int(Status.BLOCKED)  # coordinated move wanted, no target within the limits
STATUS_HOLD = int(Status.HOLD)  # zero command: every joint held
STATUS_LIMIT_SLOWED = int(Status.LIMIT_SLOWED)  # limit_aware slowed the whole command
STATUS_AT_LIMIT = int(Status.AT_LIMIT)  # a joint's rate cut to stop at (or short of) its limit
STATUS_TOLERANCE = int(Status.TOLERANCE)  # singular_tolerance: a step in the tube
STATUS_NAMES = status.STATUS_NAMES  # every controller's bits, by name

# Fault codes (0 = none): the step outputs zero rates and holds the arm.
FAULT_NONE = int(Fault.NONE)
FAULT_TWIST_NOT_FINITE = int(Fault.TWIST_NOT_FINITE)
FAULT_POSITIONS_NOT_FINITE = int(Fault.POSITIONS_NOT_FINITE)
FAULT_RATES_NOT_FINITE = int(Fault.RATES_NOT_FINITE)
FAULT_POSITIONS_OUT_OF_RANGE = int(Fault.POSITIONS_OUT_OF_RANGE)

# Joint position limits must lie within +-MAX_ABS_LIMIT (rad, about 16 turns): beyond
# it an angle has lost the precision a control step needs, and the coordinated
# movement's search over the candidates theta6* + k pi stays short (at most 64).
MAX_ABS_LIMIT = 100.0
# A joint position beyond +-MAX_ABS_POSITION (rad) is no measurement of a joint that
# the limits above bound: the step faults (FAULT_POSITIONS_OUT_OF_RANGE) and holds.
MAX_ABS_POSITION = 1000.0

# Below this |(w456_x, w456_y)| (rad/s) a command has no tilt part to align with.
TILT_TOLERANCE = 1e-9
# Joint 6 within this of its coordination target counts as aligned (rad).
ALIGN_TOLERANCE = 1e-9
# AB2 cancellation terms below this (rad/s) are dropped.
TAIL_CUTOFF = 1e-12
# The elbow filter counts as changing the command when it changes the wrist-centre
# velocity by more than this fraction of the command's own size (relative).
ARM_DAMPED_TOLERANCE = 1e-12
# Eq. 6 also applies where |sin theta5| < WRIST_RELATIVE_FLOOR |numerator| / |w456|:
# closer to the singularity the rounding of eq. 5 (2.2e-16 |theta4_dot|) exceeds
# 2.2e-16 / WRIST_RELATIVE_FLOOR = 2.2e-10 of the hand's rotation, whatever eta is.
WRIST_RELATIVE_FLOOR = 1e-6
# With joints 1-3 moving, w456 = w_c - w123 holds the rounding of the arm's share, which
# the law's two forms compute with different 3x3 primitives (fast.svd3, fast.solve3):
# an eq. 4 numerator within ALIGNED_TOLERANCE |w123| + 16 eps |w456| of
# zero is the tilt along joint 5's axis to rounding, and eq. 6 does not count as
# changing theta4_dot then (status dead_band; the rates are as they were). With w123 = 0
# both compute w456 = w_c exactly and the numerator's own sign decides, as before.
ALIGNED_TOLERANCE = 1e-12
# A command whose largest component exceeds this (rad/s or m/s) is solved divided by
# that component, so no intermediate of the step can overflow (see solve_step).
HUGE_TWIST = 1e100
# limit_aware (limit_step): a joint at its rate limit M brakes to rest on the way to a
# position limit over this time, at the deceleration a = M / LIMIT_BRAKE_TIME (s) ...
LIMIT_BRAKE_TIME = 0.125
# ... and comes to rest this far (rad) inside the limit (as the coordinated landing does,
# ALIGN_TOLERANCE), so that no rounding of the step can carry it onto the limit.
LIMIT_MARGIN = 1e-9
EPS = fast.EPS  # float64 machine epsilon


# --- the law's inputs -----------------------------------------------------------------
# Which method a step runs (an input of each step, so a controller may switch it at
# run time): the index into wristdrake.control.config.METHODS.
METHOD_RESOLVED_RATE = 0
METHOD_COORDINATED = 1


# The law's array fields, by shape (the packed layout reads these).
Vector3 = Annotated[np.ndarray, (3,)]
Vector6 = Annotated[np.ndarray, (6,)]
Matrix3 = Annotated[np.ndarray, (3, 3)]


class StepParameters(NamedTuple):
    """A :class:`~wristdrake.control.config.ControllerConfig` as the law reads it (numbers and
    float arrays only, so that the compiled functions take it): :func:`step_parameters`.

    The ControllerConfig fields of the same name (``dead_band``,
    ``coordination_band``, ``rate_limits``, ``period``, ``limit_aware``,
    ``singular_tolerance``); the limits as canonical angles (``position_lower``,
    ``position_upper``) and in the model's joints (``model_lower``,
    ``model_upper``); ``ab2`` for ``integrator`` "ab2"; the elbow filter's
    (``filter_threshold``, ``filter_damping``) = ``arm_filter``; the arm's
    canonical lengths (``a1``, ``b``, ``c2`` and the forearm's ``k``, ``psi3``),
    and its map to the model (``canonical_is_model``, ``signs``, ``offsets``,
    ``R_FH``, ``p_FH``: :class:`~wristdrake.arms.kinematics.ArmKinematics`).
    """

    dead_band: float
    coordination_band: float
    rate_limits: Vector6
    period: float
    limit_aware: bool
    singular_tolerance: float
    position_lower: Vector6
    position_upper: Vector6
    model_lower: Vector6
    model_upper: Vector6
    ab2: bool
    filter_threshold: float
    filter_damping: float
    a1: float
    b: float
    c2: float
    k: float
    psi3: float
    canonical_is_model: bool
    signs: Vector6
    offsets: Vector6
    R_FH: Matrix3
    p_FH: Vector3


def _packed_layout(fields):
    """(offsets, ends, shapes) of a named tuple's fields packed one after another in
    one float64 vector, from its annotations: a float or bool takes one number, an
    ``Annotated[np.ndarray, shape]`` its size (row by row)."""
    hints = typing.get_type_hints(fields, include_extras=True)
    offsets, ends, shapes, at = [], [], [], 0
    for name in fields._fields:
        hint = hints[name]
        if hint in (float, bool):
            shape = ()
        elif typing.get_origin(hint) is Annotated and typing.get_args(hint)[0] is np.ndarray:
            shape = tuple(typing.get_args(hint)[1])
        else:
            raise TypeError(f"{fields.__name__}.{name}: no packed layout for {hint!r}")
        offsets.append(at)
        at += math.prod(shape)
        ends.append(at)
        shapes.append(shape)
    layout = collections.namedtuple(f"{fields.__name__}Layout", fields._fields)
    return layout(*offsets), layout(*ends), layout(*shapes)


# Where each StepParameters field lies in the packed vector (pack_parameters): made
# from the field names and annotations above, never written by hand. The compiled law
# reads these as constants.
PARAMETERS_AT, PARAMETERS_END, PARAMETER_SHAPES = _packed_layout(StepParameters)
PARAMETERS_SIZE = PARAMETERS_END[-1]


def pack_parameters(P):
    """:class:`StepParameters` ``P`` as one float64 vector (:data:`PARAMETERS_AT`), the
    form a controller hands the compiled law per call (:func:`step_into`): one array
    crosses from Python instead of 23 fields. :func:`unpack_parameters` inverts it.

    Raises:
        ValueError: a field whose shape is not the layout's.
    """
    packed = np.empty(PARAMETERS_SIZE)
    for name, at, end, shape in zip(P._fields, PARAMETERS_AT, PARAMETERS_END, PARAMETER_SHAPES):
        value = np.asarray(getattr(P, name), dtype=float)
        if value.shape != shape:
            raise ValueError(f"StepParameters.{name} has shape {value.shape}, not {shape}")
        packed[at:end] = value.reshape(-1)
    return packed


@fast.jit
def unpack_parameters(v):
    """The :class:`StepParameters` of a vector of :func:`pack_parameters`, each field by
    name at its generated place (:data:`PARAMETERS_AT`, :data:`PARAMETERS_END`); the
    arrays are views of ``v``."""
    at, end = PARAMETERS_AT, PARAMETERS_END
    return StepParameters(
        dead_band=v[at.dead_band],
        coordination_band=v[at.coordination_band],
        rate_limits=v[at.rate_limits : end.rate_limits],
        period=v[at.period],
        limit_aware=v[at.limit_aware] != 0.0,
        singular_tolerance=v[at.singular_tolerance],
        position_lower=v[at.position_lower : end.position_lower],
        position_upper=v[at.position_upper : end.position_upper],
        model_lower=v[at.model_lower : end.model_lower],
        model_upper=v[at.model_upper : end.model_upper],
        ab2=v[at.ab2] != 0.0,
        filter_threshold=v[at.filter_threshold],
        filter_damping=v[at.filter_damping],
        a1=v[at.a1],
        b=v[at.b],
        c2=v[at.c2],
        k=v[at.k],
        psi3=v[at.psi3],
        canonical_is_model=v[at.canonical_is_model] != 0.0,
        signs=v[at.signs : end.signs],
        offsets=v[at.offsets : end.offsets],
        R_FH=v[at.R_FH : end.R_FH].reshape(3, 3),
        p_FH=v[at.p_FH : end.p_FH],
    )


# The StepParameters fields that are ControllerConfig fields of the same name.


def _floats(values):
    return np.array(values, dtype=float)


def step_parameters(p):
    """The :class:`StepParameters` of :class:`~wristdrake.control.config.ControllerConfig` ``p``:
    the config's fields as its schema says the law reads them
    (:func:`~wristdrake.control.config.kernel_values`: the ones of the same name, the
    integrator as ``ab2``, the elbow filter scaled to the arm), and the arm's geometry."""
    values = p.kernel_values()
    arm = p.arm
    lengths = arm.lengths
    k, psi3 = lengths.forearm
    shared = {name: _floats(values[name]) for name in StepParameters._fields if name in values}
    return StepParameters(
        **{name: v.reshape(-1) if v.ndim else float(v) for name, v in shared.items()},
        model_lower=_floats(p.position_lower),
        model_upper=_floats(p.position_upper),
        ab2=values["integrator"] != 0.0,
        filter_threshold=float(values["arm_singular_threshold"]),
        filter_damping=float(values["arm_max_damping"]),
        a1=float(lengths.a1),
        b=float(lengths.b),
        c2=float(lengths.c2),
        k=float(k),
        psi3=float(psi3),
        canonical_is_model=bool(arm.canonical_is_model),
        signs=_floats(arm.signs),
        offsets=_floats(arm.offsets),
        R_FH=_floats(arm.R_FH).reshape(3, 3),
        p_FH=_floats(arm.p_FH).reshape(3),
    )


class Memory(NamedTuple):
    """What the law reads of a step's memory (:class:`StepMemory` as numbers and
    arrays): ``clean`` and ``pending`` (six each), ``started``, ``tracking`` and the
    tube's ``reference`` (3x3)."""

    clean: np.ndarray
    pending: np.ndarray
    started: bool
    tracking: bool
    reference: np.ndarray


class Outputs(NamedTuple):
    """The arrays a step writes: the ``rates`` (six) and the new memory's ``clean``,
    ``pending`` (six each) and ``reference`` (3x3); the new ``started`` is always
    True."""

    rates: np.ndarray
    clean: np.ndarray
    pending: np.ndarray
    reference: np.ndarray


def method_code(method):
    """The step's method input (:data:`METHOD_RESOLVED_RATE` or
    :data:`METHOD_COORDINATED`) of a method name of ``wristdrake.control.config.METHODS``."""
    if method not in _METHOD_CODES:
        raise ValueError(f"method must be one of {', '.join(_METHOD_CODES)}; got {method!r}")
    return _METHOD_CODES[method]


_METHOD_CODES = {"resolved_rate": METHOD_RESOLVED_RATE, "coordinated": METHOD_COORDINATED}


# --- the equations --------------------------------------------------------------------
@fast.jit
def displacement(rate, history, h, ab2, started):
    """The displacement (rad) the integrator makes with ``rate`` over one period h (s).

    The rule of :func:`wristdrake.station.integrator.integrate_step` before its hard stop
    (the paper's predictor, written once): a rate of exactly zero holds the joint;
    otherwise AB2, h (1.5 rate - 0.5 history), once ``started`` with ``ab2``, else
    Euler, h rate (also what any integrator that holds the rate over the period
    makes). ``history``: the rate the integrator remembers from the previous step.

    >>> displacement(1.0, 0.5, 0.1, True, True)
    0.125
    """
    if rate == 0.0:
        return 0.0
    if ab2 and started:
        return h * (1.5 * rate - 0.5 * history)
    return h * rate


@fast.jit
def rate_for_step(d, history, h, ab2, started):
    """The rate that makes the integrator move exactly ``d`` (rad) this step: the
    inverse of :func:`displacement` for a nonzero rate."""
    if ab2 and started:
        return (d / h + 0.5 * history) / 1.5
    return d / h


@fast.jit
def _clip(x, lo, hi):
    """``x`` within [lo, hi] (a NaN passes through, as np.clip's)."""
    if x < lo:
        return lo
    if x > hi:
        return hi
    return x


@fast.jit
def wrist_rates_of(w456, theta5, theta6, dead_band):
    """Eqs. 3-5 with the dead band of eq. 6.

    Args:
        w456: the wrist's share of the hand angular velocity, hand axes (rad/s;
            a float array of 3).
        theta5, theta6: wrist angles (rad).
        dead_band: eta of eq. 6, in (0, 1).

    Returns:
        (rates of joints 4, 5, 6 in rad/s, True when eq. 6 changed theta4_dot).

    The band is relative as well as absolute: eq. 6 uses
    eta' = max(eta, :data:`WRIST_RELATIVE_FLOOR` |numerator| / |w456|), so a tiny
    eta (say 1e-12) never lets the cancellation in eq. 5 spoil the direction
    unreported (eta' <= max(eta, 1e-6)).

    >>> rates, banded = wrist_rates_of(np.array([0.5, 0.0, 0.0]), 0.0, 0.0, 1e-3)
    >>> rates.round(6).tolist(), bool(banded)
    ([-500.0, 0.0, 500.0], True)
    """
    wx, wy, wz = w456[0], w456[1], w456[2]
    s6, c6 = math.sin(theta6), math.cos(theta6)
    s5, c5 = math.sin(theta5), math.cos(theta5)
    theta5_dot = wx * s6 + wy * c6  # eq. 3
    numerator = -wx * c6 + wy * s6
    band = dead_band
    if numerator != 0.0:
        peak = max(abs(wx), abs(wy), abs(wz))  # |w456| without overflow or underflow
        size = peak * math.sqrt((wx / peak) ** 2 + (wy / peak) ** 2 + (wz / peak) ** 2)
        band = max(band, WRIST_RELATIVE_FLOOR * (abs(numerator) / size))
    banded = abs(s5) < band
    if banded:
        s5 = band * (1.0 if s5 >= 0.0 else -1.0)  # eq. 6, sgn(0) = +1
    theta4_dot = numerator / s5  # eq. 4
    theta6_dot = wz - theta4_dot * c5  # eq. 5
    out = np.empty(3)
    out[0], out[1], out[2] = theta4_dot, theta5_dot, theta6_dot
    return out, banded and numerator != 0.0


@fast.jit
def arm_rates_of(v_B, q, P):
    """Joints 1-3 rates that move the wrist centre at ``v_B`` (base axes, m/s).

    Elbow-singularity treatment: the wrist-centre Jacobian J = U S V^T is inverted
    with a singular-value filter: each 1/s_i becomes s_i / (s_i^2 + l_i^2) with
    l_i^2 = (1 - (s_i / threshold)^2) max_damping^2 when s_i < threshold, else 0.
    Well-conditioned directions are exact; a lost direction (s_i = 0, e.g. along
    the straight arm at theta3 = 0, or s_i at most 3 eps s_1, numpy's rank
    tolerance, where s_i is rounding noise) gets no motion at all instead of a
    blow-up, also with ``max_damping`` 0, and a nearly lost one is attenuated
    smoothly.

    ``q`` are canonical angles and ``v_B`` is in canonical base axes
    (:class:`wristdrake.arms.kinematics.ArmKinematics`; for the paper's arm, the base);
    (threshold, max_damping) = ``P.filter_threshold``, ``P.filter_damping``. The
    filter counts as changing the command when it changes the wrist-centre
    velocity J u by more than :data:`ARM_DAMPED_TOLERANCE` of |v_B| (relative, so
    a command of 1e-16 m/s is judged as one of 1 m/s).

    Returns:
        (rates of joints 1-3 in rad/s, True when the filter changed anything).
    """
    if v_B[0] == 0.0 and v_B[1] == 0.0 and v_B[2] == 0.0:
        return np.zeros(3), False
    threshold, max_damping = P.filter_threshold, P.filter_damping
    J = kinematics.wrist_centre_jacobian_of(q, P.a1, P.b, P.c2, P.k, P.psi3)
    # Fast path: s_min >= |det J| / (s_1 s_2) >= 2 |det J| / |J|_F^2; when that bound
    # clears the threshold no singular value is filtered and the inverse is exact.
    det = (
        J[0, 0] * (J[1, 1] * J[2, 2] - J[1, 2] * J[2, 1])
        - J[0, 1] * (J[1, 0] * J[2, 2] - J[1, 2] * J[2, 0])
        + J[0, 2] * (J[1, 0] * J[2, 1] - J[1, 1] * J[2, 0])
    )
    frobenius2 = 0.0
    for i in range(3):
        for j in range(3):
            frobenius2 += J[i, j] * J[i, j]
    if 2.0 * abs(det) >= threshold * frobenius2:
        return fast.solve3(J, v_B), False
    U, S, Vt = fast.svd3(J)
    coeff = np.empty(3)
    size = 0.0  # |v_B| to a factor sqrt(3), never underflows
    for i in range(3):
        coeff[i] = U[0, i] * v_B[0] + U[1, i] * v_B[1] + U[2, i] * v_B[2]
        size = max(size, abs(coeff[i]))
    gains = np.empty(3)
    damped = False
    # A singular value at rounding level of the largest is a lost direction (numpy's
    # rank tolerance): no motion along it, whatever the damping (with none, 1/s of
    # rounding noise would otherwise pick the motion).
    lost_below = S[0] * 3.0 * fast.EPS
    for i in range(3):
        s = S[i]
        if s <= lost_below:
            gains[i] = 0.0
            lost = abs(coeff[i]) / size if size > 0.0 else 0.0
            damped = damped or lost > ARM_DAMPED_TOLERANCE
        elif s < threshold:
            lam2 = (1.0 - (s / threshold) ** 2) * max_damping**2
            gains[i] = s / (s * s + lam2) if s * s + lam2 > 0.0 else 0.0
            # J u differs from v_B along U_i by (1 - s_i g_i) coeff_i.
            lost = (1.0 - s * gains[i]) * (abs(coeff[i]) / size) if size > 0.0 else 0.0
            damped = damped or lost > ARM_DAMPED_TOLERANCE
        else:
            gains[i] = 1.0 / s
    u = np.empty(3)
    for r in range(3):
        u[r] = (
            Vt[0, r] * gains[0] * coeff[0]
            + Vt[1, r] * gains[1] * coeff[1]
            + Vt[2, r] * gains[2] * coeff[2]
        )
    return u, damped


@fast.jit
def scale_to_limits_of(rates, limits):
    """Steps 1-3 (eq. 13): the scale G <= 1 that brings every |rate_i| within limits_i.

    G = limit_k / |rate_k| for the joint k that most exceeds its limit, so every
    rate is scaled by the same factor and the hand keeps the commanded direction.
    A limit of zero (no head room) stops the motion (G = 0).

    The rates are divided by |rate_k| before they are multiplied by limit_k, so
    that a G below the normal floats (a command of 1e303 against limits of 1e-6)
    loses no precision, and the result is clipped to the limits: max |rate_i| /
    limit_i <= 1 holds exactly, not to a rounding.

    Args:
        rates, limits: float arrays of one size (rad/s).

    Returns:
        (scaled rates, G).

    >>> scaled, G = scale_to_limits_of(np.array([1.0, -0.25]), np.array([0.5, 0.5]))
    >>> scaled.tolist(), float(G)
    ([0.5, -0.125], 0.5)
    """
    n = rates.shape[0]
    G, k = 1.0, -1
    for i in range(n):
        if abs(rates[i]) > limits[i] and limits[i] / abs(rates[i]) < G:
            G, k = limits[i] / abs(rates[i]), i
    out = rates.copy()
    if k < 0:
        return out, G
    if limits[k] == 0.0:
        return np.zeros(n), 0.0
    peak = abs(rates[k])
    for i in range(n):
        out[i] = _clip((rates[i] / peak) * limits[k], -limits[i], limits[i])
    return out, G


def wrist_rates(w456, theta5, theta6, dead_band):
    """:func:`wrist_rates_of` (eqs. 3-6) of any sequence of three (rad/s)."""
    rates, banded = wrist_rates_of(_floats(w456), float(theta5), float(theta6), float(dead_band))
    return rates, bool(banded)


def scale_to_limits(rates, limits):
    """:func:`scale_to_limits_of` (eq. 13) of any two sequences of one size."""
    scaled, G = scale_to_limits_of(_floats(rates), _floats(limits))
    return scaled, float(G)


@fast.jit
def coordination_candidate(theta4, theta5, theta6, wx, wy, lower, upper, margin):
    """:func:`coordination_target` in the law's form: (found, target, direction)."""
    phi = math.atan2(wx, wy)
    k_lo = int(math.ceil((lower[5] - phi) / math.pi - 1e-12))
    k_hi = int(math.floor((upper[5] - phi) / math.pi + 1e-12))
    slack = -margin if margin > 0.0 else 1e-12
    found = False
    best_d, best_direction, best_target = 0.0, 1, 0.0
    for k in range(k_lo, k_hi + 1):
        target = phi + k * math.pi
        if target < lower[5] - slack or target > upper[5] + slack:
            continue
        d = target - theta6
        theta4_new = theta4 - d
        if theta4_new < lower[3] - slack or theta4_new > upper[3] + slack:
            continue
        direction = 1 if k % 2 == 0 else -1
        if direction > 0 and theta5 >= upper[4]:
            continue
        if direction < 0 and theta5 <= lower[4]:
            continue
        key_d = round(abs(d), 9)
        if not found or key_d < best_d or (key_d == best_d and direction > best_direction):
            found = True
            best_d, best_direction, best_target = key_d, direction, target
    return found, best_target, best_direction


def coordination_target(theta4, theta5, theta6, w_tilt, lower, upper, margin=0.0):
    """The coordinated wrist movement's target for joint 6, or None if none fits.

    Joint 5's axis in hand axes is (sin theta6, cos theta6, 0); it lies along the
    commanded tilt (wx, wy) at theta6* = atan2(wx, wy) + k pi (k even: joint 5 then
    moves positive, k odd: negative). Joints 4 and 6 turn by -d and +d, d = theta6* -
    theta6, which keeps theta4 + theta6 and so the hand still at theta5 = 0. Among
    the candidates whose theta4 and theta6 stay inside the limits, and whose joint-5
    direction is open, the least |d| wins; a tie goes to joint 5 moving positive.
    With ``margin`` > 0 (``limit_aware``) a candidate must leave theta4 and theta6
    more than ``margin`` inside their limits: the landing never reaches a limit.
    (A thin wrapper of :func:`coordination_candidate`.)

    Args:
        theta4, theta5, theta6: wrist angles (rad).
        w_tilt: (wx, wy) of the wrist's share of the command, hand axes (rad/s).
        lower, upper: joint position limits, six each (rad).
        margin: how far inside the limits the target must stay (rad); 0 allows
            a target on a limit (the paper's hard stop).

    Returns:
        (theta6 target in rad, +1 or -1 for joint 5's direction) or None.
    """
    found, target, direction = coordination_candidate(
        float(theta4),
        float(theta5),
        float(theta6),
        float(w_tilt[0]),
        float(w_tilt[1]),
        _floats(lower),
        _floats(upper),
        float(margin),
    )
    return (target, direction) if found else None


@dataclasses.dataclass
class StepMemory:
    """What a step remembers of earlier steps (the controller's discrete state).

    Attributes:
        clean_rates: the rates the integrator's history holds once the
            cancellation terms are taken out (rad/s, six).
        pending: AB2 history to cancel at the next step (rad/s, six).
        started: False before the first step (the integrator's first step is Euler).
            Every step sets it, a held or faulted one too, as the integrator's
            started flag is set by every step it makes.

        tracking: True while ``singular_tolerance`` holds the hand in the tube
            around the exact path (:func:`solve_tolerant_step`), off it.
        reference: while tracking, the exact path's orientation where the hand
            should be now (3x3, the canonical hand frame in the canonical base);
            None otherwise.

    ``clean_rates + pending`` is the rate sent last step: the history the
    integrator holds, except for a joint that now sits at a limit, whose history
    the integrator cleared (it stopped there); :func:`solve_step` clears it too.
    """

    clean_rates: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(6))
    pending: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(6))
    started: bool = False
    tracking: bool = False
    reference: np.ndarray = None


@dataclasses.dataclass
class StepResult:
    """One step's outputs and the memory for the next one.

    ``deviation`` (rad): how far the orientation of the pose the step was given
    lies from the exact commanded path (0 off ``singular_tolerance``'s tube)."""

    rates: np.ndarray
    mode: int
    scale: float
    status: int
    fault: int
    memory: StepMemory
    deviation: float = 0.0


@fast.jit
def limit_step(room, rate_limit, period):
    """The largest displacement (rad) ``limit_aware`` allows in one step toward a limit.

    min(h sqrt(2 a r), r - LIMIT_MARGIN), never below 0, with r the distance (rad)
    to the limit the joint moves toward, h the period and a = M / LIMIT_BRAKE_TIME
    the joint's deceleration (M its rate limit). Why: a joint may approach at most
    at the speed sqrt(2 a r) from which it can still stop in the room left at the
    deceleration a, so it arrives in finite time (the continuous approach
    dr/dt = -sqrt(2 a r) takes sqrt(2 r0 / a); each step lowers sqrt(r) by at least
    h sqrt(a / 2), so at most sqrt(2 r0 / a) / h steps) and the rate its steps
    make falls by at most 2 a h a step (the last step covers the room left to
    LIMIT_MARGIN exactly, from a rate of at most 2 a h + LIMIT_MARGIN / h).
    The rate limit binds above the room max(M^2 / (2 a), M h + LIMIT_MARGIN), so
    farther from a limit nothing changes; at the paper's h = 1/32 s,
    M^2 / (2 a) = M LIMIT_BRAKE_TIME / 2 is 2 M h, the two steps of motion within
    which :func:`wristdrake.analysis.analyze` counts a joint as stopped at its
    limit, and braking costs at most LIMIT_BRAKE_TIME / 2 = 2 h against running
    into the limit at the rate limit (the former rule, a quarter of the room a
    step, began at 4 M h and never arrived: the room shrank about tenfold every
    0.25 s). The joint rests LIMIT_MARGIN inside its limit: strictly within, as
    every step's rounding stays far below it.

    Args:
        room: distance to the limit (rad; negative counts as 0).
        rate_limit: M of the joint (rad/s).
        period: h (s).

    >>> limit_step(0.0625, 1.0, 1.0 / 32.0)  # h sqrt(2 (1 / 0.125) 0.0625) = h
    0.03125
    """
    r = room - LIMIT_MARGIN
    if not r > 0.0:
        return 0.0
    brake = period * math.sqrt(2.0 * (rate_limit / LIMIT_BRAKE_TIME) * room)
    return brake if brake < r else r


@fast.jit
def limit_scale_of(u, tail, history, started, room_up, room_down, P):
    """The joint-limit factor G_L in [0, 1] of ``limit_aware`` for rates ``u``.

    Every joint's next displacement, as the integrator will make it with rates
    ``G_L u + tail`` (AB2 with the previous rates ``history``, which
    :func:`solve_step` has cleared for a joint the integrator stopped on a limit),
    must stay within :func:`limit_step` of the joint's distance to the limit it
    moves toward (``room_up``, ``room_down``: :func:`canonical_rooms`).
    The largest G_L that satisfies every joint scales all six rates together, so
    the hand keeps the commanded direction and slows down; a joint at its limit
    with an outward rate gives G_L = 0: the hand stops.

    Returns:
        G_L (1.0 when no joint is near a limit in the direction it moves).
    """
    h = P.period
    limits = P.rate_limits
    G = 1.0
    for i in range(6):
        if u[i] == 0.0:
            continue
        if (u[i] > 0.0 and room_up[i] <= 0.0) or (u[i] < 0.0 and room_down[i] <= 0.0):
            return 0.0
        step_up = limit_step(room_up[i], limits[i], h)
        step_down = limit_step(room_down[i], limits[i], h)
        # displacement a G + b within [-step_down, step_up]
        if P.ab2 and started:
            a, b = 1.5 * h * u[i], h * (1.5 * tail[i] - 0.5 * history[i])
        else:
            a, b = h * u[i], h * tail[i]
        if a == 0.0:
            continue  # u underflowed in h u: the step cannot carry it anywhere
        if a > 0.0:
            G = min(G, (step_up - b) / a)
        else:
            G = min(G, (step_down + b) / -a)
    return min(max(G, 0.0), 1.0)


@fast.jit
def stop_at_limits(u, tail, history, started, room_up, room_down, P):
    """Cut (in ``u``, in place) the rate of every joint that this step would carry
    past a position limit; True when one was cut.

    Such a joint gets the rate whose displacement ends exactly on its limit
    (nothing further once it is there); with ``P.limit_aware`` the step of
    :func:`limit_step` instead, so it never reaches it. The
    other joints keep their rates.
    """
    h, ab2 = P.period, P.ab2
    limits = P.rate_limits
    stopped = False
    for i in range(6):
        step = displacement(u[i] + tail[i], history[i], h, ab2, started)
        up = max(room_up[i], 0.0)
        down = max(room_down[i], 0.0)
        if P.limit_aware:
            # limit_scale keeps every step within limit_step of the room; only a
            # step that would reach the limit (a rate limit_scale cannot scale,
            # e.g. an AB2 cancellation term alone) is cut, to that step.
            if step >= up and step > 0.0:
                allowed = limit_step(up, limits[i], h)
            elif step <= -down and step < 0.0:
                allowed = -limit_step(down, limits[i], h)
            else:
                continue
        elif step > up:
            allowed = up
        elif step < -down:
            allowed = -down
        else:
            continue
        stopped = True
        if allowed == 0.0 and (history[i] == 0.0 or not started or not ab2):
            new_rate = 0.0  # held: the integrator does not move it at all
        else:
            new_rate = rate_for_step(allowed, history[i], h, ab2, started)
        u[i] = _clip(new_rate, -limits[i], limits[i]) - tail[i]
    return stopped


@fast.jit
def _aligned_to_rounding(w456, w123_size, theta6):
    """True when eq. 4's numerator is zero to the rounding of w456 = w_c - w123
    (:data:`ALIGNED_TOLERANCE`); the infinity norms bound each share's size."""
    numerator = -w456[0] * math.cos(theta6) + w456[1] * math.sin(theta6)
    w456_size = max(abs(w456[0]), abs(w456[1]), abs(w456[2]))
    return abs(numerator) <= ALIGNED_TOLERANCE * w123_size + 16.0 * EPS * w456_size


@fast.jit
def _held(out, fault, status, mode):
    """Zero rates: every joint held (the integrator clears a held joint's history).

    The integrator still makes its step (holding every joint), so its started
    flag is set afterwards, and so is the memory's. Returns (mode, scale, status,
    fault)."""
    for i in range(6):
        out.rates[i] = 0.0
        out.clean[i] = 0.0
        out.pending[i] = 0.0
    return mode, (1.0 if status == STATUS_HOLD else 0.0), status, fault


@fast.jit
def _coordinated(d, clean, pending, started, tail, P, status, out):
    """Joints 4 and 6 equal and opposite toward joint 6's target, others held."""
    rates, new_clean, new_pending = out.rates, out.clean, out.pending
    limits, h, ab2 = P.rate_limits, P.period, P.ab2
    entering = (
        ab2
        and started
        and (
            clean[0] != 0.0
            or clean[1] != 0.0
            or clean[2] != 0.0
            or clean[4] != 0.0
            or clean[3] != -clean[5]
        )
    )
    clean_prev6 = clean[5]
    if entering:
        # Start the counter-rotation from a clean history: cancel what came before.
        for i in range(6):
            tail[i] = pending[i] / 3.0 + clean[i] / 3.0
        clean_prev6 = 0.0
    tail[0] = tail[1] = tail[2] = tail[4] = 0.0  # those joints output exactly zero: held
    r_max = max(0.0, min(limits[3] - abs(tail[3]), limits[5] - abs(tail[5])))
    direction = 1.0 if d > 0 else -1.0
    full = displacement(direction * r_max, clean_prev6, h, ab2, started)
    if abs(full) >= abs(d):  # the landing step
        u6 = _clip(rate_for_step(d, clean_prev6, h, ab2, started), -r_max, r_max)
    else:
        u6 = direction * r_max
    any_tail = False
    for i in range(6):
        u = -u6 if i == 3 else (u6 if i == 5 else 0.0)
        rates[i] = u + tail[i]
        any_tail = any_tail or tail[i] != 0.0
        if ab2:
            # The next step starts from a clean history, whether it lands, goes on or
            # leaves the movement: this one's rates are cancelled (a third each step).
            # In the movement that changes nothing (rates M with the last third
            # cancelled move h M, as M with AB2's memory does); leaving it without a
            # landing, the counter-rotation's memory can no longer turn the hand
            # (it would when the next step holds joint 4 and not joint 6).
            new_clean[i] = 0.0
            new_pending[i] = rates[i]
        else:
            new_clean[i] = u
            new_pending[i] = tail[i]
    if entering and any_tail:
        status |= STATUS_SETTLING
    return MODE_COORDINATED, 0.0, status, FAULT_NONE


@fast.jit
def exact_step(q, twist, P, method, memory, room_up, room_down, out):
    """:func:`solve_step` on the exact path for one twist in canonical angles and
    canonical wrist twist, without the overflow rescue; rates and the new memory
    into ``out`` (:class:`Outputs`); returns (mode, scale, status,
    fault). ``room_up``, ``room_down``: :func:`canonical_rooms`."""
    clean, pending, started = memory.clean, memory.pending, memory.started
    rates, new_clean, new_pending = out.rates, out.clean, out.pending
    limits, ab2 = P.rate_limits, P.ab2
    for i in range(6):
        if not math.isfinite(twist[i]):
            return _held(out, FAULT_TWIST_NOT_FINITE, 0, 0)
    for i in range(6):
        if not math.isfinite(q[i]):
            return _held(out, FAULT_POSITIONS_NOT_FINITE, 0, 0)
    for i in range(6):
        if abs(q[i]) > MAX_ABS_POSITION:
            return _held(out, FAULT_POSITIONS_OUT_OF_RANGE, 0, 0)
    zero = True
    for i in range(6):
        zero = zero and twist[i] == 0.0
    if zero:
        return _held(out, FAULT_NONE, STATUS_HOLD, 0)
    # The integrator cleared the history of every joint it left on a limit.
    on_limit = False
    for i in range(6):
        on_limit = on_limit or room_up[i] <= 0.0 or room_down[i] <= 0.0
    if on_limit:
        clean = clean.copy()
        pending = pending.copy()
        for i in range(6):
            if room_up[i] <= 0.0 or room_down[i] <= 0.0:
                clean[i] = 0.0
                pending[i] = 0.0

    status = 0
    u = np.zeros(6)
    R = np.empty((3, 3))
    if twist[3] != 0.0 or twist[4] != 0.0 or twist[5] != 0.0:
        kinematics.hand_rotation_into(q, R)
        v_B = np.empty(3)
        for r in range(3):
            v_B[r] = R[r, 0] * twist[3] + R[r, 1] * twist[4] + R[r, 2] * twist[5]
        u123, damped = arm_rates_of(v_B, q, P)
        u[0], u[1], u[2] = u123[0], u123[1], u123[2]
        if damped:
            status |= STATUS_ARM_DAMPED
    w456 = np.empty(3)
    w123_size = 0.0  # |w123| (infinity norm), for the dead band's rounding test
    arm_moves = u[0] != 0.0 or u[1] != 0.0 or u[2] != 0.0
    if arm_moves:
        # eq. 2: w456 = w_c - w123, w123 = R^T [z, y1, y1] u[0:3], y1 = Rz(q1) Y.
        s1, c1 = math.sin(q[0]), math.cos(q[0])
        for r in range(3):
            w123 = R[2, r] * u[0] + (-R[0, r] * s1 + R[1, r] * c1) * (u[1] + u[2])
            w456[r] = twist[r] - w123
            w123_size = max(w123_size, abs(w123))
    else:
        w456[0], w456[1], w456[2] = twist[0], twist[1], twist[2]  # eq. 2, w123 = 0

    tail = np.zeros(6)
    if ab2:
        for i in range(6):
            tail[i] = pending[i] / 3.0
            if abs(tail[i]) < TAIL_CUTOFF:
                tail[i] = 0.0

    theta4, theta5, theta6 = q[3], q[4], q[5]
    tilt = math.hypot(w456[0], w456[1])
    if method == METHOD_COORDINATED and abs(theta5) < P.coordination_band and tilt > TILT_TOLERANCE:
        margin = ALIGN_TOLERANCE if P.limit_aware else 0.0
        found, target, _ = coordination_candidate(
            theta4,
            theta5,
            theta6,
            w456[0],
            w456[1],
            P.position_lower,
            P.position_upper,
            margin,
        )
        if not found:
            return _held(out, FAULT_NONE, STATUS_BLOCKED, 1)
        d = target - theta6
        if abs(d) > ALIGN_TOLERANCE:
            # Joints 4 and 6 move together or not at all: neither may pass a limit.
            d_max = min(room_up[5], room_down[3])
            d_min = max(-room_down[5], -room_up[3])
            d = min(max(d, d_min), d_max) if d_min <= d_max else 0.0
            if d == 0.0:
                return _held(out, FAULT_NONE, STATUS_BLOCKED, 1)
            return _coordinated(d, clean, pending, started, tail, P, status, out)

    u456, banded = wrist_rates_of(w456, theta5, theta6, P.dead_band)
    u[3], u[4], u[5] = u456[0], u456[1], u456[2]
    if banded and arm_moves and _aligned_to_rounding(w456, w123_size, theta6):
        banded = False
    if banded:
        status |= STATUS_DEAD_BAND
    headroom = np.empty(6)
    for i in range(6):
        headroom[i] = max(limits[i] - abs(tail[i]), 0.0)
    u, G = scale_to_limits_of(u, headroom)
    history = clean + pending
    if P.limit_aware:
        G_limit = limit_scale_of(u, tail, history, started, room_up, room_down, P)
        if G_limit < 1.0:
            for i in range(6):
                u[i] = u[i] * G_limit
            G *= G_limit
            status |= STATUS_LIMIT_SLOWED
    if stop_at_limits(u, tail, history, started, room_up, room_down, P):
        status |= STATUS_AT_LIMIT
    any_tail = False
    for i in range(6):
        rates[i] = _clip(u[i] + tail[i], -limits[i], limits[i])
        any_tail = any_tail or tail[i] != 0.0
        new_clean[i] = u[i]
        new_pending[i] = tail[i]
    if any_tail:
        status |= STATUS_SETTLING
    return MODE_RESOLVED_RATE, G, status, FAULT_NONE


# --- singular_tolerance: a bounded tube around the exact path -----------------------
# The exact step's G below this starts the look-ahead for a cut through theta5 = 0
# (when the singularity slows it, not a joint limit: a step slowed or cut by a limit
# never starts the tube, so that a tube a limit blocked, which ended where the hand
# was, does not start again from there at once):
# 1, as soon as the exact path is slowed at all (from then on every step on it lags;
# turning joint 4 onto the chord takes, near the singularity, as long as the hand
# takes to reach the closest approach from where G first drops below 1).
TOLERANCE_TRIGGER_SCALE = 1.0
# A cut starts when the commanded path passes within this fraction of eps of theta5 = 0.
TOLERANCE_CUT_FRACTION = 0.9
# Deviation (rad) below which the hand counts as back on the exact path.
BACK_ON_PATH = 1e-9
# A command whose wrist-centre velocity is below this (m/s) is a rotation about the
# wrist centre: the only command the tube applies to (joints 1-3 held).
PURE_ROTATION = 1e-9
# The progress along the path tried each step in the tube, fastest first (1: the
# command in force, 0: the reference waits and the hand closes on it).
TOLERANCE_PROGRESS = (1.0, 0.5, 0.25, 0.125, 0.0)
# Before the closest approach the chord step is tried at progress 1, 1 - 1/16, ..., 0:
# the fastest that keeps within the tube (finer than the steps above, as every
# step short of 1 is lag that is never made up).
TOLERANCE_CHORD_STEPS = 16
# Gauss-Newton iterations of the least-deviation step, and its regularisation
# (rad^2): at theta5 = 0 it picks the least counter-rotation of joints 4 and 6.
TOLERANCE_ITERATIONS = 4
TOLERANCE_REGULARISATION = 1e-10
# After the reference passes the closest approach the tube narrows by this many eps
# per second of commanded motion (1: back on the path 1 s after the crossing); a step
# that cannot keep within it at any progress closes on the reference standing still.
TOLERANCE_RETURN_RATE = 1.0
# The tube's way out of a pass behind serves the hand within this angle (rad) of the
# singularity (|theta5| < 10 deg): the singular neighbourhood, where 1 / sin(theta5)
# makes joints 4 and 6 the ones that slow the hand.
TOLERANCE_NEAR = math.radians(10.0)
# A tube step standing still (s = 0) must bring the hand this much (rad) nearer the
# reference; else the tube is blocked (a joint limit in the way) and ends.
TOLERANCE_HEADWAY = 1e-9


@fast.jit
def _hand_rotation(theta):
    R = np.empty((3, 3))
    kinematics.hand_rotation_into(theta, R)
    return R


@fast.jit
def rotation_log(R):
    """The rotation vector v (rad) with R = exp([v]x), |v| in [0, pi].

    >>> np.round(rotation_log(rotation_exp(np.array([0.1, -0.2, 0.3]))), 12).tolist()
    [0.1, -0.2, 0.3]
    """
    vee = np.empty(3)
    vee[0] = 0.5 * (R[2, 1] - R[1, 2])
    vee[1] = 0.5 * (R[0, 2] - R[2, 0])
    vee[2] = 0.5 * (R[1, 0] - R[0, 1])
    angle = kinematics.rotation_angle_of(np.eye(3), R)
    s = math.sin(angle)
    if angle < 1e-6:
        return vee * (1.0 + angle * angle / 6.0)  # angle / sin(angle)
    if angle < math.pi - 1e-6:
        return vee * (angle / s)
    # Near a half turn: R + R^T = 2 cos(a) I + 2 (1 - cos(a)) n n^T gives the axis,
    # the skew part its sign.
    c = math.cos(angle)
    N = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            N[i, j] = (0.5 * (R[i, j] + R[j, i]) - (c if i == j else 0.0)) / (1.0 - c)
    k = 0
    for i in range(1, 3):
        if N[i, i] > N[k, k]:
            k = i
    axis = np.empty(3)
    for i in range(3):
        axis[i] = N[i, k] / math.sqrt(N[k, k])
    if axis[0] * vee[0] + axis[1] * vee[1] + axis[2] * vee[2] < 0.0:
        axis = -axis
    return axis * angle


@fast.jit
def rotation_exp(v):
    """exp([v]x): the rotation by |v| (rad) about v (Rodrigues)."""
    angle = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    K = np.zeros((3, 3))
    K[0, 1], K[0, 2] = -v[2], v[1]
    K[1, 0], K[1, 2] = v[2], -v[0]
    K[2, 0], K[2, 1] = -v[1], v[0]
    K2 = kinematics.mul3(K, K)
    if angle < 1e-8:
        a, b = 1.0, 0.5
    else:
        a, b = math.sin(angle) / angle, (1.0 - math.cos(angle)) / angle**2
    R = np.eye(3)
    for i in range(3):
        for j in range(3):
            R[i, j] += a * K[i, j] + b * K2[i, j]
    return R


@fast.jit
def _norm3(x):
    return math.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2])


@fast.jit
def _dot3(x, y):
    return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]


@fast.jit
def _cross3(x, y):
    z = np.empty(3)
    z[0] = x[1] * y[2] - x[2] * y[1]
    z[1] = x[2] * y[0] - x[0] * y[2]
    z[2] = x[0] * y[1] - x[1] * y[0]
    return z


@fast.jit
def closest_approach(f, w):
    """:func:`path_closest_approach` in the law's form: (delta, psi, has_psi)."""
    size = _norm3(w)
    z = np.zeros(3)
    z[2] = 1.0
    if size == 0.0:
        return math.atan2(_norm3(_cross3(f, z)), _dot3(f, z)), 0.0, False
    u = w / size
    alpha = math.atan2(_norm3(_cross3(u, z)), _dot3(u, z))
    beta = math.atan2(_norm3(_cross3(u, f)), _dot3(u, f))
    delta = abs(alpha - beta)
    z_p = z - _dot3(u, z) * u
    f_p = f - _dot3(u, f) * u
    if _norm3(z_p) < 1e-12 or _norm3(f_p) < 1e-12:
        return delta, 0.0, False  # theta5 stays what it is along this path
    return delta, math.atan2(_dot3(u, _cross3(z_p, f_p)), _dot3(z_p, f_p)), True


def path_closest_approach(f, w):
    """How close the commanded path comes to the wrist singularity, and whether ahead.

    Joints 1-3 still, the command w (hand axes) turns the hand as R exp(t [w]x).
    With f the forearm axis (joint 4's) in hand axes, theta5 along the path is the
    angle between f and exp(t [w]x) e_z, which sweeps a cone about w: its least
    value is delta = |angle(w, e_z) - angle(w, f)|, reached when e_z has turned
    about w by psi, the angle from e_z's to f's projection across w. (At the hand's
    own pose f = (-s5 c6, s5 s6, c5): :func:`forearm_axis_in_hand`.) A thin
    wrapper of :func:`closest_approach`.

    Returns:
        (delta in rad, psi in rad in (-pi, pi]: the closest approach lies ahead for
        psi >= 0; None when theta5 stays constant along the path).
    """
    delta, psi, has_psi = closest_approach(_floats(f), _floats(w))
    return delta, (psi if has_psi else None)


@fast.jit
def forearm_axis_in_hand(theta5, theta6):
    """Joint 4's axis in hand axes, (-sin theta5 cos theta6, sin theta5 sin theta6, cos theta5)."""
    s5 = math.sin(theta5)
    f = np.empty(3)
    f[0], f[1], f[2] = -s5 * math.cos(theta6), s5 * math.sin(theta6), math.cos(theta5)
    return f


@fast.jit
def cut_ahead(theta5, theta6, w, eps):
    """The tube's trigger test on the path ahead (:func:`path_closest_approach`): the
    path passes within 0.9 eps of theta5 = 0, and that closest approach lies ahead."""
    delta, psi, has_psi = closest_approach(forearm_axis_in_hand(theta5, theta6), w)
    return has_psi and psi >= 0.0 and delta < TOLERANCE_CUT_FRACTION * eps


@fast.jit
def tube_entry(theta, w, eps, limits, room_up, room_down):
    """The tube's trigger test (with the exact step slowed, G < 1), on canonical
    angles ``theta``, the command's rotation ``w`` (hand axes), joints' rate
    ``limits`` and ``room_up``/``room_down`` to their position limits:

    - a cut: the path passes within 0.9 eps of theta5 = 0 ahead (:func:`cut_ahead`),
      less than 1 / TOLERANCE_RETURN_RATE s of commanded motion ahead, and the
      joints have the room the cut needs: joint 4 to the chord's angle
      (:func:`chord_joint4`), and joint 5 beyond zero on the other side as far as
      on this one (the other wrist branch goes on where this one would);
    - the way out: the hand within TOLERANCE_NEAR of the singularity, a command
      within the wrist's rate limits (so that only the singularity slows it), on
      a path whose closest approach lies behind by less than 1 /
      TOLERANCE_RETURN_RATE s of commanded motion: there the tube lets joints 4
      and 6 fall behind the exact path's swing away from the singularity by up to
      eps of orientation instead of slowing the hand.

    A pass ahead too far to cut, or one the limits do not let the wrist cut, runs
    exactly: following it within the tube on the same branch only delays the
    swing."""
    delta, psi, has_psi = closest_approach(forearm_axis_in_hand(theta[4], theta[5]), w)
    if not has_psi:
        return False
    size = _norm3(w)
    if abs(psi) / size >= 1.0 / TOLERANCE_RETURN_RATE:
        return False
    if psi >= 0.0:
        if delta >= TOLERANCE_CUT_FRACTION * eps:
            return False
        turn = chord_joint4(theta, _hand_rotation(theta), w, psi) - theta[3]
        room4 = room_up[3] if turn > 0.0 else room_down[3]
        # Joint 5's range beyond zero on the other side, against this side's: the
        # other branch goes on where this one would (to -theta5 and beyond).
        tilt = abs(theta[4])
        other = (room_down[4] if theta[4] > 0.0 else room_up[4]) - tilt
        same = (room_up[4] if theta[4] > 0.0 else room_down[4]) + tilt
        return abs(turn) < room4 and other > tilt and other >= same - TOLERANCE_HEADWAY
    if size > min(limits[3], min(limits[4], limits[5])):
        return False
    return abs(math.sin(theta[4])) < math.sin(TOLERANCE_NEAR)


@fast.jit
def _box_least_squares(J, e, lo, hi):
    """The d within [lo, hi] (three entries) least in |J d - e|^2 + lambda |d|^2.

    A convex problem in three unknowns: every assignment of each unknown to free,
    its lower or its upper bound is solved, and the best feasible one is the
    minimum (the minimum is among them). A fixed unknown's row of the normal
    equations is replaced by d_i = its bound, so each assignment is one
    :func:`~wristdrake.kernel.solve3`."""
    H = kinematics.tmul3(J, J)
    g = np.empty(3)
    for i in range(3):
        H[i, i] += TOLERANCE_REGULARISATION
        g[i] = J[0, i] * e[0] + J[1, i] * e[1] + J[2, i] * e[2]
    d = fast.solve3(H, g)
    if np.all(d >= lo) and np.all(d <= hi):
        return d  # the unconstrained minimum is feasible: it is the minimum
    best = np.zeros(3)
    best_cost = math.inf
    choice = np.empty(3, dtype=np.int64)
    for a in range(3):
        for b in range(3):
            for c in range(3):
                choice[0], choice[1], choice[2] = a, b, c
                M = np.zeros((3, 3))
                rhs = np.empty(3)
                free = False
                for i in range(3):
                    if choice[i] == 0:
                        free = True
                        for j in range(3):
                            M[i, j] = H[i, j]
                        rhs[i] = g[i]
                    else:
                        M[i, i] = 1.0
                        rhs[i] = lo[i] if choice[i] == 1 else hi[i]
                d = fast.solve3(M, rhs) if free else rhs
                feasible = True
                for i in range(3):
                    if choice[i] == 0 and (d[i] < lo[i] or d[i] > hi[i]):
                        feasible = False
                if not feasible:
                    continue
                cost = 0.0
                for i in range(3):
                    cost -= g[i] * d[i]
                    for j in range(3):
                        cost += 0.5 * d[i] * H[i, j] * d[j]
                if cost < best_cost:
                    best, best_cost = d.copy(), cost
    return best


@fast.jit
def least_deviation_step(theta, R_target, lo, hi):
    """Wrist displacements (rad, three) within [lo, hi] that bring the hand nearest
    ``R_target`` (Gauss-Newton on the orientation error, each step a box-bounded
    least squares on the wrist Jacobian in hand axes; joints 1-3 held)."""
    x = np.zeros(3)
    th = np.empty(6)
    for _ in range(TOLERANCE_ITERATIONS):
        for i in range(6):
            th[i] = theta[i] + (x[i - 3] if i >= 3 else 0.0)
        e = rotation_log(kinematics.tmul3(_hand_rotation(th), R_target))
        J = kinematics.wrist_angular_jacobian_of(th[4], th[5])
        dx = _box_least_squares(J, e, lo - x, hi - x)
        biggest = 0.0
        for j in range(3):
            x[j] = _clip(x[j] + dx[j], lo[j], hi[j])
            biggest = max(biggest, abs(dx[j]))
        if biggest < 1e-15:
            break
    return x


@fast.jit
def chord_joint4(theta, R_ref, w, psi):
    """Joint 4's angle (rad) for the chord through the singularity.

    In the forearm's axes (joint 4's axis along Z) the hand's Z axis tilts by
    (cos theta4 sin theta5, sin theta4 sin theta5): joint 5 moves it along the ray
    of direction theta4, through the singularity at theta5 = 0 and out on the other
    side. The chord is the ray parallel to the commanded path where the path comes
    closest to the singularity (azimuth ``psi`` about w ahead of ``R_ref``): there
    the hand on the chord lies delta (the closest approach) from the path, and
    passes through theta5 = 0 with joint 4 still, onto the other wrist branch,
    instead of joint 4 turning by pi - 2 asin(sin delta / sin theta5) around it.
    Of the two directions along the path, the one nearer joint 4's angle now."""
    size = _norm3(w)
    R_c = kinematics.mul3(R_ref, rotation_exp(w * (psi / size)))
    arm = np.zeros(6)
    arm[0], arm[1], arm[2] = theta[0], theta[1], theta[2]
    W_c = kinematics.tmul3(_hand_rotation(arm), R_c)  # the wrist's rotation there
    tx = W_c[0, 0] * w[1] - W_c[0, 1] * w[0]  # the path's tangent: W_c (w x e_z)
    ty = W_c[1, 0] * w[1] - W_c[1, 1] * w[0]
    turn = math.atan2(ty, tx) - theta[3]
    turn -= math.pi * math.floor(turn / math.pi + 0.5)  # into [-pi/2, pi/2)
    return theta[3] + turn


@fast.jit
def _tube_candidate(d, theta, R_t, history, started, room_up, room_down, P):
    """The wrist displacements ``d`` as rates of one step: (inside the position
    limits, the rates, the new angles, the deviation from ``R_t`` they reach)."""
    h, ab2 = P.period, P.ab2
    limits = P.rate_limits
    step_rates = np.zeros(6)
    moved = np.zeros(6)
    for j in range(3):
        i = j + 3
        if d[j] == 0.0:
            continue  # held: the integrator does not move it
        rate = rate_for_step(d[j], history[i], h, ab2, started)
        step_rates[i] = _clip(rate, -limits[i], limits[i])
        moved[i] = displacement(step_rates[i], history[i], h, ab2, started)
    inside = True
    for i in range(3, 6):
        if moved[i] > 0.0:
            inside = inside and (moved[i] < room_up[i] if P.limit_aware else moved[i] <= room_up[i])
        elif moved[i] < 0.0:
            inside = inside and (
                -moved[i] < room_down[i] if P.limit_aware else -moved[i] <= room_down[i]
            )
    theta_new = theta + moved
    reached = kinematics.rotation_angle_of(R_t, _hand_rotation(theta_new))
    return inside, step_rates, theta_new, reached


@fast.jit
def _closes(reached, deviation):
    """Whether a tube step standing still (s = 0) brings the hand nearer the reference,
    from ``deviation`` to ``reached`` (rad), by at least TOLERANCE_HEADWAY; one that
    does not leaves the tube blocked."""
    return reached < deviation - TOLERANCE_HEADWAY


@fast.jit
def tolerant_track(theta, w, R_ref, P, memory, room_up, room_down, hold, out):
    """The tube's step in canonical angles (:func:`solve_tolerant_step`): rates and
    the new memory into ``out`` (:class:`Outputs`); returns (mode, scale, status,
    fault, tracking, deviation)."""
    clean, pending, started = memory.clean, memory.pending, memory.started
    rates, new_clean, new_pending, new_reference = out
    eps = P.singular_tolerance
    limits = P.rate_limits
    h, ab2 = P.period, P.ab2
    history = np.empty(6)
    for i in range(6):
        at_limit = room_up[i] <= 0.0 or room_down[i] <= 0.0
        history[i] = 0.0 if at_limit else clean[i] + pending[i]
    deviation = kinematics.rotation_angle_of(R_ref, _hand_rotation(theta))
    # The held step: every joint still, the reference kept.
    for i in range(6):
        rates[i] = new_clean[i] = new_pending[i] = 0.0
    new_reference[:, :] = R_ref
    held_status = STATUS_TOLERANCE | (STATUS_HOLD if hold else 0)
    held = (MODE_RESOLVED_RATE, 1.0 if hold else 0.0, held_status, FAULT_NONE, True, deviation)
    if hold:
        return held
    # Each wrist joint's displacement this step: the rates within the limits, as the
    # integrator moves them, and the room to the position limits.
    lo, hi = np.zeros(3), np.zeros(3)
    for j in range(3):
        i = j + 3
        d_lo = displacement(-limits[i], history[i], h, ab2, started)
        d_hi = displacement(limits[i], history[i], h, ab2, started)
        if P.limit_aware:
            lo[j] = max(d_lo, -limit_step(room_down[i], limits[i], h))
            hi[j] = min(d_hi, limit_step(room_up[i], limits[i], h))
        else:
            lo[j] = max(d_lo, -max(room_down[i], 0.0))
            hi[j] = min(d_hi, max(room_up[i], 0.0))
        if lo[j] > hi[j]:
            lo[j] = hi[j] = 0.0
    # Until the reference passes the singularity the hand may use the whole tube;
    # after it the tube narrows, to the path itself 1 / TOLERANCE_RETURN_RATE s of
    # commanded motion later (the reference's azimuth about w past the closest
    # approach, over |w|). Without such a path (no rotation commanded, or one that
    # keeps theta5 constant) the hand closes on the reference at once.
    s23, c23 = math.sin(theta[1] + theta[2]), math.cos(theta[1] + theta[2])
    forearm = np.empty(3)  # joint 4's axis in the base: Rz(theta1) Ry(theta2 + theta3) e_z
    forearm[0], forearm[1], forearm[2] = math.cos(theta[0]) * s23, math.sin(theta[0]) * s23, c23
    f_ref = np.empty(3)
    for i in range(3):
        f_ref[i] = R_ref[0, i] * forearm[0] + R_ref[1, i] * forearm[1] + R_ref[2, i] * forearm[2]
    _, psi, has_psi = closest_approach(f_ref, w)
    size = _norm3(w)
    if has_psi and psi >= 0.0:
        allowed = eps
    elif has_psi:
        past = -psi / size
        allowed = max(eps * (1.0 - TOLERANCE_RETURN_RATE * past), BACK_ON_PATH)
    else:
        allowed = BACK_ON_PATH
    chord = has_psi and psi >= 0.0
    theta4_c = chord_joint4(theta, R_ref, w, psi) if chord else theta[3]
    if chord:
        # Joint 4 turned toward the chord (as far as this step allows), joints 5
        # and 6 the least deviation about it, at the fastest progress that keeps
        # within the tube.
        lo_c, hi_c = lo.copy(), hi.copy()
        lo_c[0] = hi_c[0] = _clip(theta4_c - theta[3], lo[0], hi[0])
        for k in range(TOLERANCE_CHORD_STEPS + 1):
            s = 1.0 - k / TOLERANCE_CHORD_STEPS
            R_t = kinematics.mul3(R_ref, rotation_exp(s * h * w)) if s > 0.0 else R_ref.copy()
            d = least_deviation_step(theta, R_t, lo_c, hi_c)
            inside, step_rates, theta_new, reached = _tube_candidate(
                d, theta, R_t, history, started, room_up, room_down, P
            )
            fits = reached <= min(eps, allowed) and (s > 0.0 or _closes(reached, deviation))
            if inside and fits:
                return _tube_result(step_rates, theta_new, R_t, reached, s, w, eps, deviation, out)
    for s in TOLERANCE_PROGRESS:
        R_t = kinematics.mul3(R_ref, rotation_exp(s * h * w)) if s > 0.0 else R_ref.copy()
        d = least_deviation_step(theta, R_t, lo, hi)
        inside, step_rates, theta_new, reached = _tube_candidate(
            d, theta, R_t, history, started, room_up, room_down, P
        )
        if not inside:
            continue
        # Advancing, within the tube; or standing still (s = 0, the last tried) and
        # closing on the reference, even if not yet within the narrowed tube or
        # within eps (a teleop slider may lower eps below the deviation in force).
        if (reached <= min(eps, allowed)) if s > 0.0 else _closes(reached, deviation):
            return _tube_result(step_rates, theta_new, R_t, reached, s, w, eps, deviation, out)
    # Blocked: no step of the tube advances the reference or closes on it (a joint
    # limit in the way). The tube ends where the hand is (the caller takes the exact
    # step from here), rather than holding the hand, and every command after, for
    # good.
    new_reference[:, :] = 0.0
    return (
        MODE_RESOLVED_RATE,
        0.0,
        STATUS_TOLERANCE | STATUS_BLOCKED,
        FAULT_NONE,
        False,
        deviation,
    )


@fast.jit
def _tube_result(step_rates, theta_new, R_t, reached, s, w, eps, deviation, out):
    """The tube step's result: rates, the memory with the next reference."""
    rates, new_clean, new_pending, new_reference = out
    tracking = reached > BACK_ON_PATH or cut_ahead(theta_new[4], theta_new[5], w, eps)
    for i in range(6):
        rates[i] = step_rates[i]
        new_clean[i] = step_rates[i]
        new_pending[i] = 0.0
    if tracking:
        new_reference[:, :] = R_t
    else:
        new_reference[:, :] = 0.0
    return MODE_RESOLVED_RATE, s, STATUS_TOLERANCE, FAULT_NONE, tracking, deviation


@fast.jit
def rooms_of(q, P):
    """Each joint's distance to its limits, (room up, room down) in canonical angles
    (rad), of model joint positions ``q``: :func:`canonical_rooms`."""
    room_up = np.empty(6)
    room_down = np.empty(6)
    for i in range(6):
        up = P.model_upper[i] - q[i]
        down = q[i] - P.model_lower[i]
        if P.signs[i] < 0.0:
            up, down = down, up
        room_up[i], room_down[i] = up, down
    return room_up, room_down


@fast.jit
def _model_step(q, twist, P, method, memory, out, unit):
    """:func:`step` without the overflow rescue: in canonical angles theta = sign * q -
    offset on the twist of the canonical wrist frame
    (:class:`wristdrake.arms.kinematics.ArmKinematics`); the rates go back as q_dot =
    sign * theta_dot. The memory is canonical. With ``P.singular_tolerance`` > 0,
    the tube of :func:`solve_tolerant_step`. ``unit``: what the command as sent was
    divided by (1, or its largest component for a huge one), so that the tube's
    test of a rotation about the wrist centre reads the wrist-centre velocity sent."""
    tracking, reference, rates = memory.tracking, memory.reference, out.rates
    room_up, room_down = rooms_of(q, P)
    if P.canonical_is_model:
        theta, wt = q.copy(), twist.copy()
    else:
        theta = np.empty(6)
        for i in range(6):
            theta[i] = P.signs[i] * q[i] - P.offsets[i]
        # [w_F; v_W] in F axes: w_F = R_FH w_H, v_W = R_FH v_H + p_FH x w_F.
        wt = np.empty(6)
        for r in range(3):
            wt[r] = P.R_FH[r, 0] * twist[0] + P.R_FH[r, 1] * twist[1] + P.R_FH[r, 2] * twist[2]
            wt[3 + r] = P.R_FH[r, 0] * twist[3] + P.R_FH[r, 1] * twist[4] + P.R_FH[r, 2] * twist[5]
        px, py, pz = P.p_FH[0], P.p_FH[1], P.p_FH[2]
        wt[3] += py * wt[2] - pz * wt[1]
        wt[4] += pz * wt[0] - px * wt[2]
        wt[5] += px * wt[1] - py * wt[0]
    mode, scale, status, fault = exact_step(theta, wt, P, method, memory, room_up, room_down, out)
    result = (mode, scale, status, fault, False, 0.0)
    out.reference[:, :] = 0.0
    eps = P.singular_tolerance
    if eps > 0.0 and fault == FAULT_NONE:
        pure = math.sqrt(wt[3] ** 2 + wt[4] ** 2 + wt[5] ** 2) <= PURE_ROTATION / unit
        w = wt[0:3].copy() if pure else np.zeros(3)
        R_ref = np.empty((3, 3))
        enter = tracking
        if tracking:
            R_ref[:, :] = reference
        elif (
            pure
            and mode == MODE_RESOLVED_RATE
            and not status & (STATUS_HOLD | STATUS_LIMIT_SLOWED | STATUS_AT_LIMIT)
            and scale < TOLERANCE_TRIGGER_SCALE
            and tube_entry(theta, w, eps, P.rate_limits, room_up, room_down)
        ):
            enter = True
            kinematics.hand_rotation_into(theta, R_ref)
        if enter:
            hold = True
            for i in range(6):
                hold = hold and twist[i] == 0.0
            result = tolerant_track(theta, w, R_ref, P, memory, room_up, room_down, hold, out)
            if result[2] & STATUS_BLOCKED:
                # The tube is blocked: the exact step from here, on the path parallel
                # to the exact one through the hand's pose (its distance from the
                # exact path stays the deviation in force, at most eps).
                mode, scale, status, fault = exact_step(
                    theta, wt, P, method, memory, room_up, room_down, out
                )
                out.reference[:, :] = 0.0
                result = (mode, scale, status | STATUS_BLOCKED, fault, False, result[5])
    if not P.canonical_is_model:
        for i in range(6):
            rates[i] = P.signs[i] * rates[i]
    return result


@fast.jit
def step(q, twist, P, method, memory, out):
    """One control update, the law of :func:`solve_step` on arrays.

    Args:
        q, twist: joint positions (rad) and commanded hand twist, six float each.
        P: :class:`StepParameters`.
        method: :data:`METHOD_RESOLVED_RATE` or :data:`METHOD_COORDINATED`.
        memory: :class:`Memory` (the previous step's).
        out: :class:`Outputs`, receives the rates and the new memory (the new
            ``started`` is always True).

    Returns:
        (mode, scale, status, fault, tracking, deviation).

    A finite command whose largest component exceeds :data:`HUGE_TWIST`, or so
    large that the rates overflow, is solved divided by that component (every
    equation is linear in the twist), and ``scale`` reports G relative to the
    command as sent.
    """
    peak = 0.0
    for i in range(6):
        if abs(twist[i]) > peak or math.isnan(twist[i]):
            peak = abs(twist[i])
    if not peak > HUGE_TWIST or not math.isfinite(peak):
        result = _model_step(q, twist, P, method, memory, out, 1.0)
        finite = True
        for i in range(6):
            finite = finite and math.isfinite(out.rates[i])
        if result[3] != FAULT_NONE or finite:
            return result
    mode, scale, status, fault, on, deviation = _model_step(
        q, twist / peak, P, method, memory, out, peak
    )
    for i in range(6):
        if not math.isfinite(out.rates[i]):
            out.reference[:, :] = 0.0
            held = _held(out, FAULT_RATES_NOT_FINITE, 0, 0)
            return held[0], held[1], held[2], held[3], False, 0.0
    return mode, scale / peak, status, fault, on, deviation


@fast.jit
def step_into(
    q, twist, values, method, rates, mode, scale, status, fault, clean, pending, started,
    tracking, reference, deviation,
):  # fmt: skip
    """:func:`step` on a controller's state groups, in place.

    ``values``: the :class:`StepParameters` packed in one float64 vector
    (:func:`pack_parameters`, made once per config: :func:`packed_parameters_of`),
    named again inside (:func:`unpack_parameters`): numba takes one array from
    Python in a fraction of the time it takes to unbox 23 fields per call.

    ``clean`` (6), ``pending`` (6), ``started``, ``tracking`` (1 each) and
    ``reference`` (9, row by row) hold the memory before the step and are
    overwritten with it after; ``rates`` (6), ``mode``, ``scale``, ``status``,
    ``fault`` and ``deviation`` (1 each) receive the outputs (float64 vectors).
    """
    P = unpack_parameters(values)
    # The memory is read only; the new one is written into the groups after the step.
    memory = Memory(clean, pending, started[0] != 0.0, tracking[0] != 0.0, reference.reshape(3, 3))
    out = Outputs(np.empty(6), np.empty(6), np.empty(6), np.empty((3, 3)))
    result = step(q, twist, P, method, memory, out)
    for i in range(6):
        rates[i] = out.rates[i]
        clean[i] = out.clean[i]
        pending[i] = out.pending[i]
    for r in range(3):
        for c in range(3):
            reference[3 * r + c] = out.reference[r, c]
    mode[0], scale[0], status[0], fault[0] = result[0], result[1], result[2], result[3]
    started[0] = 1.0
    tracking[0] = 1.0 if result[4] else 0.0
    deviation[0] = result[5]


# --- the thin wrappers ----------------------------------------------------------------
_PARAMETERS = {}  # id(config) -> (config, StepParameters, packed), a few configs at a time


def _parameters_entry(p):
    entry = _PARAMETERS.get(id(p))
    if entry is None or entry[0] is not p:
        if len(_PARAMETERS) >= 64:
            _PARAMETERS.clear()
        P = step_parameters(p)
        entry = _PARAMETERS[id(p)] = (p, P, pack_parameters(P))
    return entry


def parameters_of(p):
    """:func:`step_parameters` of ``p``, made once per config object."""
    return _parameters_entry(p)[1]


def packed_parameters_of(p):
    """:func:`pack_parameters` of :func:`parameters_of` ``p``, made once per config
    object (what :func:`step_into` takes; not to be written into)."""
    return _parameters_entry(p)[2]


def solve_step(q, twist, p, memory, method=None):
    """One control update: joint rates for the commanded hand twist at ``q``.

    Args:
        q: joint positions (rad, six).
        twist: commanded hand twist [wx, wy, wz, vx, vy, vz] in hand axes.
        p: :class:`~wristdrake.control.config.ControllerConfig`.
        memory: :class:`StepMemory` from the previous step.
        method: "resolved_rate" or "coordinated" for this step (default
            ``p.method``): an input of the step, so a controller can switch it.

    Returns:
        :class:`StepResult`.

    A thin wrapper of :func:`step` (compiled when numba is installed and
    ``p.compiled`` is set, else as plain Python).

    Behaviour, in order:
    1. A NaN or infinite input: zero rates, a fault code, the memory cleared (a
       joint commanded exactly zero is held by the integrator).
    2. A zero twist: zero rates (status hold).
    3. Joints 1-3 from the linear command (:func:`arm_rates_of`), w456 = w_c - w123
       (eq. 2), joints 4-6 from eqs. 3-6 (:func:`wrist_rates`).
    4. Method "coordinated" and |theta5| < delta5 with a tilt command not yet
       aligned: joints 4 and 6 at their maximum common rate, equal and opposite,
       every other joint still, the last step sized to land on the target.
    5. Otherwise all six rates scaled together to the limits (eq. 13).
    6. Position limits, whoever integrates the rates: the step predicts every
       joint's displacement exactly as the integrator named by ``p.integrator``
       will make it (:func:`displacement`). With ``p.limit_aware``,
       :func:`limit_scale_of` slows all six rates together so that no joint
       reaches a limit. Then (either way) a joint whose displacement would still
       carry it past its limit gets the rate that stops it exactly on the limit
       (zero once it is there; with ``limit_aware`` the step of :func:`limit_step`),
       the other joints keep theirs, and status ``at_limit`` says the direction
       is lost (the paper's hard stop, made by the controller). The coordinated
       movement moves joints 4 and 6 together or not at all: its target lies
       within both joints' limits (strictly inside with ``limit_aware``).
    7. With ``p.singular_tolerance`` > 0, the tube of :func:`solve_tolerant_step`.
    With integrator "ab2", a decaying term (1/3 of the previous one each step)
    cancels the predictor's memory of the rates on entering and leaving the
    coordinated move, so the joints move exactly as the step intends.

    Joint positions beyond +-:data:`MAX_ABS_POSITION` fault
    (:data:`FAULT_POSITIONS_OUT_OF_RANGE`) like non-finite ones.

    A finite command whose largest component exceeds :data:`HUGE_TWIST`, or so
    large that the rates overflow, is solved divided by that component (every
    equation is linear in the twist), and ``scale`` reports G relative to the
    command as sent: a command far beyond the limits is scaled, never passed
    through, and whether it is does not hang on where an intermediate overflows.
    """
    P = parameters_of(p)
    code = method_code(p.method if method is None else method)
    reference = memory.reference if memory.tracking else None
    out = Outputs(np.empty(6), np.empty(6), np.empty(6), np.empty((3, 3)))
    law = step if p.compiled else fast.plain(step)
    with np.errstate(over="ignore", invalid="ignore"):  # rescued or faulted in the law
        mode, scale, status, fault, tracking, deviation = law(
            _floats(q).reshape(6),
            _floats(twist).reshape(6),
            P,
            code,
            Memory(
                _floats(memory.clean_rates).reshape(6),
                _floats(memory.pending).reshape(6),
                bool(memory.started),
                bool(memory.tracking),
                np.zeros((3, 3)) if reference is None else _floats(reference).reshape(3, 3),
            ),
            out,
        )
    rates, clean, pending, new_reference = out
    new_memory = StepMemory(
        clean_rates=clean,
        pending=pending,
        started=True,
        tracking=bool(tracking),
        reference=new_reference if tracking else None,
    )
    return StepResult(
        rates, int(mode), float(scale), int(status), int(fault), new_memory, float(deviation)
    )


def solve_tolerant_step(q, twist, p, memory, method=None):
    """One step with ``p.singular_tolerance`` = eps > 0: the tube around the exact path
    (:func:`solve_step` computes it; the law is :func:`tolerant_track`).

    Off the tube the step is the exact one (:func:`solve_step` with eps 0). The
    tube is entered, with the command a rotation about the wrist centre (joints
    1-3 still), when the exact step is slowed at all (G < 1,
    :data:`TOLERANCE_TRIGGER_SCALE`) and :func:`tube_entry` holds: the commanded
    path passes within 0.9 eps of theta5 = 0 ahead (:func:`cut_ahead`), or, with
    the command within the wrist's rate limits, its closest approach lies behind
    by less than 1 s of commanded motion. From then the controller keeps in its
    memory the exact path's orientation where the hand should be (the reference,
    advanced each step by the command in force), and each step:

    1. until the reference passes the closest approach, the chord
       (:func:`chord_joint4`): joint 4 turned toward the line through the
       singularity parallel to the path there, as far as its rate and room allow,
       joints 5 and 6 the least deviation about that, at the largest progress s of
       1, 15/16, ..., 0 that ends within eps of the advanced reference;
    2. else (and when no chord step fits), the largest s of
       :data:`TOLERANCE_PROGRESS` for which the wrist move within the rate limits
       and the room to the position limits (with ``limit_aware``,
       :func:`limit_step` of it) that brings the hand nearest the advanced
       reference (:func:`least_deviation_step`) ends, as the integrator will move
       the joints, within the tube of it (eps, narrowing to the path over 1 s of
       commanded motion past the closest approach; checked on the forward
       kinematics);
    3. if no s passes, the hand closes on the reference standing still (s = 0)
       when that stays within eps (or, with eps lowered below the deviation in
       force, reduces it), else every joint is held (the deviation is what it was).

    So at every step the orientation is within eps of a point of the exact path
    (the reference), the bound this option promises; the step's ``deviation`` is
    that distance for the pose it was given. Once the hand is back on the path
    (within :data:`BACK_ON_PATH`) with no cut ahead, the exact step takes over.
    A linear command in the tube waits (joints 1-3 held, the reference still)
    until the hand is back on the path; a zero command holds the hand and keeps
    the reference; a fault leaves the tube. Status ``tolerance`` marks the tube's
    steps, ``scale`` is s.
    """
    return solve_step(q, twist, p, memory, method)


def canonical_rooms(q, p):
    """Each joint's distance to its limits, (room up, room down) in canonical angles (rad).

    Measured in the model's joints (upper - q, q - lower), where the integrator
    moves and stops them, and swapped where a joint's sign is -1: in canonical
    angles the rounding of theta = sign q - offset near a limit (one ulp of the
    offset, 2.2e-16 rad at pi/2) would hide a distance of a few ulps of q.
    (A thin wrapper of :func:`rooms_of`.)

    Args:
        q: joint positions (rad, model convention).
        p: :class:`~wristdrake.control.config.ControllerConfig` (limits in the model convention).
    """
    return rooms_of(_floats(q).reshape(6), parameters_of(p))


def predicted_displacement(rate, history, p, started):
    """:func:`displacement` with the period and integrator of ControllerConfig ``p``."""
    return displacement(float(rate), float(history), p.period, p.integrator == "ab2", started)


def limit_scale(q, u, tail, memory, p, rooms=None):
    """:func:`limit_scale_of` for rates ``u`` + ``tail`` at ``q`` with a
    :class:`StepMemory` and ControllerConfig ``p`` (``rooms``: :func:`canonical_rooms`,
    default the limits of ``p`` less ``q``)."""
    q = _floats(q)
    if rooms is None:
        rooms = (_floats(p.position_upper) - q, q - _floats(p.position_lower))
    history = _floats(memory.clean_rates) + _floats(memory.pending)
    return limit_scale_of(
        _floats(u),
        _floats(tail),
        history,
        bool(memory.started),
        _floats(rooms[0]),
        _floats(rooms[1]),
        parameters_of(p),
    )
