"""The paper's rate equations as plain functions of numbers (no Drake Context).

Units: radians, rad/s, metres, m/s. Twists are [wx, wy, wz, vx, vy, vz] in hand
axes (angular first, as Drake orders a SpatialVelocity).

- :func:`wrist_rates`: eqs. 3-5 with the dead band of eq. 6.
- :func:`arm_rates`: joints 1-3 from the commanded linear velocity, with a
  singular-value filter at the elbow singularity (documented there).
- :func:`scale_to_limits`: steps 1-3 of the paper (eq. 13), uniform scaling.
- :func:`coordination_target`: the least rotation of joints 4 and 6 (equal and
  opposite) that lays joint 5's axis along the commanded rotation, within limits.
- :func:`limit_scale`, :func:`limit_step`, :func:`predicted_displacement`: the position
  limits, with each joint's next displacement predicted as the integrator will make it.
- :func:`solve_step`: one control update combining them (what the LeafSystem calls).

Worked example (paper, basic maneuver, first step): at the singular zero pose a
command wx = 0.5 rad/s makes joints 4 and 6 counter-rotate at the rate limit:

>>> import numpy as np
>>> from wristdrake.params import ControllerConfig
>>> p = ControllerConfig(integrator="ab2", limit_aware=False)  # the paper's
>>> out = solve_step(np.zeros(6), np.array([0.5, 0, 0, 0, 0, 0]), p, StepMemory())
>>> np.round(out.rates, 6).tolist()
[0.0, 0.0, 0.0, -0.5, 0.0, 0.5]
"""

import dataclasses
import math

import numpy as np

from wristdrake import kinematics, status
from wristdrake.status import Status

MODE_RESOLVED_RATE = 0
MODE_COORDINATED = 1
MODE_NAMES = {MODE_RESOLVED_RATE: "resolved_rate", MODE_COORDINATED: "coordinated"}

# Status bits: conditions in force during a step (several may be set), as integers
# (the compiled kernel's constants); their one enumeration is wristdrake.status.Status.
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
FAULT_NONE = 0
FAULT_TWIST_NOT_FINITE = 1
FAULT_POSITIONS_NOT_FINITE = 2
FAULT_RATES_NOT_FINITE = 3
FAULT_POSITIONS_OUT_OF_RANGE = 4
FAULT_NAMES = {
    FAULT_NONE: "none",
    FAULT_TWIST_NOT_FINITE: "commanded_twist has a NaN or infinite component",
    FAULT_POSITIONS_NOT_FINITE: "joint_positions has a NaN or infinite component",
    FAULT_RATES_NOT_FINITE: "the rates could not be computed as finite numbers",
    FAULT_POSITIONS_OUT_OF_RANGE: "joint_positions has a component beyond +-1000 rad",
}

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
# numpy and the compiled kernel compute in different orders (and the arm filter with
# different SVDs): an eq. 4 numerator within ALIGNED_TOLERANCE |w123| + 16 eps |w456| of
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
    farther from a limit nothing changes; at the paper's h = 1/32 s, M^2 / (2 a) =
    M LIMIT_BRAKE_TIME / 2 is
    2 M h, the two steps of motion within which :func:`wristdrake.analysis.analyze`
    counts a joint as stopped at its limit, and braking costs at most
    LIMIT_BRAKE_TIME / 2 = 2 h against running into the limit at the rate limit (the
    former rule, a quarter of the room a step, began at 4 M h and never arrived:
    the room shrank about tenfold every 0.25 s). The joint rests LIMIT_MARGIN inside
    its limit: strictly within, as every step's rounding stays far below it.

    Args:
        room: distance to the limit (rad; negative counts as 0).
        rate_limit: M of the joint (rad/s).
        period: h (s).
    """
    r = room - LIMIT_MARGIN
    if not r > 0.0:
        return 0.0
    brake = period * math.sqrt(2.0 * (rate_limit / LIMIT_BRAKE_TIME) * room)
    return brake if brake < r else r


def wrist_rates(w456, theta5, theta6, dead_band):
    """Eqs. 3-5 with the dead band of eq. 6.

    Args:
        w456: the wrist's share of the hand angular velocity, hand axes (rad/s).
        theta5, theta6: wrist angles (rad).
        dead_band: eta of eq. 6, in (0, 1).

    Returns:
        (rates of joints 4, 5, 6 in rad/s, True when eq. 6 changed theta4_dot).

    The band is relative as well as absolute: eq. 6 uses
    eta' = max(eta, :data:`WRIST_RELATIVE_FLOOR` |numerator| / |w456|), so a tiny
    eta (say 1e-12) never lets the cancellation in eq. 5 spoil the direction
    unreported (eta' <= max(eta, 1e-6)).
    """
    wx, wy, wz = w456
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
    return np.array([theta4_dot, theta5_dot, theta6_dot]), bool(banded and numerator != 0.0)


def arm_rates(v_B, q, threshold, max_damping, lengths=kinematics.PAPER_LENGTHS):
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
    (:class:`wristdrake.kinematics.ArmKinematics`; for the paper's arm, the base).
    The filter counts as changing the command when it changes the wrist-centre
    velocity J u by more than :data:`ARM_DAMPED_TOLERANCE` of |v_B| (relative, so
    a command of 1e-16 m/s is judged as one of 1 m/s).

    Returns:
        (rates of joints 1-3 in rad/s, True when the filter changed anything).
    """
    if not v_B.any():
        return np.zeros(3), False
    J = kinematics.wrist_centre_jacobian(q, lengths)
    # Fast path: s_min >= |det J| / (s_1 s_2) >= 2 |det J| / |J|_F^2; when that bound
    # clears the threshold no singular value is filtered and the inverse is exact.
    det = (
        J[0, 0] * (J[1, 1] * J[2, 2] - J[1, 2] * J[2, 1])
        - J[0, 1] * (J[1, 0] * J[2, 2] - J[1, 2] * J[2, 0])
        + J[0, 2] * (J[1, 0] * J[2, 1] - J[1, 1] * J[2, 0])
    )
    if 2.0 * abs(det) >= threshold * float(np.sum(J * J)):
        return np.linalg.solve(J, v_B), False
    U, S, Vt = np.linalg.svd(J)
    coeff = U.T @ v_B
    size = float(np.max(np.abs(coeff)))  # |v_B| to a factor sqrt(3), never underflows
    gains = np.empty(3)
    damped = False
    # A singular value at rounding level of the largest is a lost direction (numpy's
    # rank tolerance): no motion along it, whatever the damping (with none, 1/s of
    # rounding noise would otherwise pick the motion).
    lost_below = S[0] * 3.0 * np.finfo(float).eps
    for i, s in enumerate(S):
        if s <= lost_below:
            gains[i] = 0.0
            damped = damped or (abs(coeff[i]) / size if size > 0.0 else 0.0) > (
                ARM_DAMPED_TOLERANCE
            )
        elif s < threshold:
            lam2 = (1.0 - (s / threshold) ** 2) * max_damping**2
            gains[i] = s / (s * s + lam2) if s * s + lam2 > 0.0 else 0.0
            # J u differs from v_B along U_i by (1 - s_i g_i) coeff_i.
            lost = (1.0 - s * gains[i]) * (abs(coeff[i]) / size) if size > 0.0 else 0.0
            damped = damped or lost > ARM_DAMPED_TOLERANCE
        else:
            gains[i] = 1.0 / s
    return Vt.T @ (gains * coeff), bool(damped)


def scale_to_limits(rates, limits):
    """Steps 1-3 (eq. 13): the scale G <= 1 that brings every |rate_i| within limits_i.

    G = limit_k / |rate_k| for the joint k that most exceeds its limit, so every
    rate is scaled by the same factor and the hand keeps the commanded direction.
    A limit of zero (no head room) stops the motion (G = 0).

    The rates are divided by |rate_k| before they are multiplied by limit_k, so
    that a G below the normal floats (a command of 1e303 against limits of 1e-6)
    loses no precision, and the result is clipped to the limits: max |rate_i| /
    limit_i <= 1 holds exactly, not to a rounding.

    Returns:
        (scaled rates, G).
    """
    rates = np.asarray(rates, dtype=float)
    limits = np.asarray(limits, dtype=float)
    G, k = 1.0, None
    for i, (r, m) in enumerate(zip(rates, limits)):
        if abs(r) > m and m / abs(r) < G:
            G, k = m / abs(r), i
    if k is None:
        return rates.copy(), G
    if limits[k] == 0.0:
        return np.zeros_like(rates), 0.0
    scaled = (rates / abs(rates[k])) * limits[k]
    return np.clip(scaled, -limits, limits), G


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

    Args:
        theta4, theta5, theta6: wrist angles (rad).
        w_tilt: (wx, wy) of the wrist's share of the command, hand axes (rad/s).
        lower, upper: joint position limits, six each (rad).
        margin: how far inside the limits the target must stay (rad); 0 allows
            a target on a limit (the paper's hard stop).

    Returns:
        (theta6 target in rad, +1 or -1 for joint 5's direction) or None.
    """
    phi = math.atan2(w_tilt[0], w_tilt[1])
    k_lo = math.ceil((lower[5] - phi) / math.pi - 1e-12)
    k_hi = math.floor((upper[5] - phi) / math.pi + 1e-12)
    slack = -margin if margin > 0.0 else 1e-12
    best = None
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
        key = (round(abs(d), 9), -direction)
        if best is None or key < best[0]:
            best = (key, target, direction)
    if best is None:
        return None
    return best[1], best[2]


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


def _predicted_step(rate, clean_prev, h, ab2, started):
    """Displacement (rad) the integrator will make with ``rate`` this step."""
    if ab2 and started:
        return h * (1.5 * rate - 0.5 * clean_prev)
    return h * rate


def _rate_for_step(displacement, clean_prev, h, ab2, started):
    """The rate that makes the integrator move exactly ``displacement`` this step."""
    if ab2 and started:
        return (displacement / h + 0.5 * clean_prev) / 1.5
    return displacement / h


def solve_step(q, twist, p, memory):
    """One control update: joint rates for the commanded hand twist at ``q``.

    Args:
        q: joint positions (rad, six).
        twist: commanded hand twist [wx, wy, wz, vx, vy, vz] in hand axes.
        p: :class:`~wristdrake.params.ControllerConfig`.
        memory: :class:`StepMemory` from the previous step.

    Returns:
        :class:`StepResult`.

    Behaviour, in order:
    1. A NaN or infinite input: zero rates, a fault code, the memory cleared (a
       joint commanded exactly zero is held by the integrator).
    2. A zero twist: zero rates (status hold).
    3. Joints 1-3 from the linear command (:func:`arm_rates`), w456 = w_c - w123
       (eq. 2), joints 4-6 from eqs. 3-6.
    4. Method "coordinated" and |theta5| < delta5 with a tilt command not yet
       aligned: joints 4 and 6 at their maximum common rate, equal and opposite,
       every other joint still, the last step sized to land on the target.
    5. Otherwise all six rates scaled together to the limits (eq. 13).
    6. Position limits, whoever integrates the rates: the step predicts every
       joint's displacement exactly as the integrator named by ``p.integrator``
       will make it (:func:`predicted_displacement`). With ``p.limit_aware``,
       :func:`limit_scale` slows all six rates together so that no joint reaches
       a limit. Then (either way) a joint whose displacement would still carry
       it past its limit gets the rate that stops it exactly on the limit (zero
       once it is there; with ``limit_aware`` the step of :func:`limit_step`), the
       other joints keep theirs, and status ``at_limit`` says the direction is
       lost (the paper's hard stop, made by the controller). The coordinated
       movement moves joints 4 and 6 together or not at all: its target lies
       within both joints' limits (strictly inside with ``limit_aware``).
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
    q = np.asarray(q, dtype=float)
    twist = np.asarray(twist, dtype=float)
    peak = float(np.max(np.abs(twist)))
    if not peak > HUGE_TWIST or not math.isfinite(peak):
        with np.errstate(over="ignore", invalid="ignore"):  # rescued below
            out = _solve_model(q, twist, p, memory)
        if out.fault != FAULT_NONE or np.isfinite(out.rates).all():
            return out
    out = _solve_model(q, twist / peak, p, memory)
    if not np.all(np.isfinite(out.rates)):
        return _held(FAULT_RATES_NOT_FINITE, memory, 0)
    out.scale = out.scale / peak
    return out


def _solve_model(q, twist, p, memory):
    """:func:`_solve_step` in the model's joints and hand frame.

    The equations run in canonical angles theta = sign * q - offset on the
    twist of the canonical wrist frame (:class:`wristdrake.kinematics.ArmKinematics`);
    the rates go back as q_dot = sign * theta_dot. The memory is canonical.
    With ``p.singular_tolerance`` > 0, :func:`solve_tolerant_step`.
    """
    if p.singular_tolerance > 0.0:
        return solve_tolerant_step(q, twist, p, memory)
    return _solve_exact(q, twist, p, memory)


def _solve_exact(q, twist, p, memory):
    """:func:`_solve_model` on the exact path (``singular_tolerance`` 0)."""
    arm = p.arm
    if arm.canonical_is_model:
        return _solve_step(q, twist, p, memory)
    out = _solve_step(
        arm.canonical(q), arm.wrist_twist(twist), p.canonical, memory, rooms=canonical_rooms(q, p)
    )
    out.rates = arm.joint_rates(out.rates)
    return out


def canonical_rooms(q, p):
    """Each joint's distance to its limits, (room up, room down) in canonical angles (rad).

    Measured in the model's joints (upper - q, q - lower), where the integrator
    moves and stops them, and swapped where a joint's sign is -1: in canonical
    angles the rounding of theta = sign q - offset near a limit (one ulp of the
    offset, 2.2e-16 rad at pi/2) would hide a distance of a few ulps of q.

    Args:
        q: joint positions (rad, model convention).
        p: :class:`~wristdrake.params.ControllerConfig` (limits in the model convention).
    """
    q = np.asarray(q, dtype=float)
    up = np.asarray(p.position_upper, dtype=float) - q
    down = q - np.asarray(p.position_lower, dtype=float)
    flip = np.asarray(p.arm.signs) < 0.0
    return np.where(flip, down, up), np.where(flip, up, down)


def _solve_step(q, twist, p, memory, rooms=None):
    """:func:`solve_step` for one twist in canonical angles, without the overflow rescue.

    ``rooms``: :func:`canonical_rooms` (default: from ``q`` and ``p``'s limits, for
    an arm whose canonical angles are its joints)."""
    limits = np.asarray(p.rate_limits, dtype=float)
    h = p.period
    ab2 = p.integrator == "ab2"
    if not np.isfinite(twist).all():
        return _held(FAULT_TWIST_NOT_FINITE, memory, 0)
    if not np.isfinite(q).all():
        return _held(FAULT_POSITIONS_NOT_FINITE, memory, 0)
    if np.any(np.abs(q) > MAX_ABS_POSITION):
        return _held(FAULT_POSITIONS_OUT_OF_RANGE, memory, 0)
    if not twist.any():
        return _held(FAULT_NONE, memory, STATUS_HOLD)
    lower = np.asarray(p.position_lower, dtype=float)
    upper = np.asarray(p.position_upper, dtype=float)
    if rooms is None:
        rooms = (upper - q, q - lower)
    room_up, room_down = rooms
    at_limit = (room_up <= 0.0) | (room_down <= 0.0)
    if at_limit.any():
        # The integrator cleared the history of every joint it left on a limit.
        memory = StepMemory(
            clean_rates=np.where(at_limit, 0.0, memory.clean_rates),
            pending=np.where(at_limit, 0.0, memory.pending),
            started=memory.started,
        )

    status = 0
    w_c, v_H = twist[:3], twist[3:]
    u = np.zeros(6)
    if v_H.any():
        R_BH = kinematics.hand_rotation(q)
        u[:3], damped = arm_rates(R_BH @ v_H, q, *p.arm_filter, p.arm.lengths)
        if damped:
            status |= STATUS_ARM_DAMPED
    if u[:3].any():
        w123 = kinematics.arm_angular_jacobian_hand(q, R_BH) @ u[:3]
        w456 = w_c - w123  # eq. 2
    else:
        w456 = w_c  # eq. 2 with w123 = 0 (the paper's maneuvers)

    tail = memory.pending / 3.0 if ab2 else np.zeros(6)
    tail[np.abs(tail) < TAIL_CUTOFF] = 0.0

    theta4, theta5, theta6 = q[3], q[4], q[5]
    tilt = math.hypot(w456[0], w456[1])
    if p.method == "coordinated" and abs(theta5) < p.coordination_band and tilt > TILT_TOLERANCE:
        margin = ALIGN_TOLERANCE if p.limit_aware else 0.0
        found = coordination_target(
            theta4, theta5, theta6, w456[:2], p.position_lower, p.position_upper, margin=margin
        )
        if found is None:
            return _held(FAULT_NONE, memory, STATUS_BLOCKED, mode=MODE_COORDINATED)
        target, _ = found
        d = target - theta6
        if abs(d) > ALIGN_TOLERANCE:
            # Joints 4 and 6 move together or not at all: neither may pass a limit.
            d_max = min(room_up[5], room_down[3])
            d_min = max(-room_down[5], -room_up[3])
            d = min(max(d, d_min), d_max) if d_min <= d_max else 0.0
            if d == 0.0:
                return _held(FAULT_NONE, memory, STATUS_BLOCKED, mode=MODE_COORDINATED)
            return _coordinated(d, memory, tail, limits, h, ab2, status)

    u[3:], banded = wrist_rates(w456, theta5, theta6, p.dead_band)
    if banded and u[:3].any() and _aligned_to_rounding(w456, w123, theta6):
        banded = False
    if banded:
        status |= STATUS_DEAD_BAND
    headroom = np.maximum(limits - np.abs(tail), 0.0)
    u, G = scale_to_limits(u, headroom)
    if p.limit_aware:
        G_limit = limit_scale(q, u, tail, memory, p, rooms=rooms)
        if G_limit < 1.0:
            u = u * G_limit
            G *= G_limit
            status |= STATUS_LIMIT_SLOWED
    u, stopped = _stop_at_limits(q, u, tail, memory, p, rooms)
    if stopped:
        status |= STATUS_AT_LIMIT
    rates = np.clip(u + tail, -limits, limits)
    if tail.any():
        status |= STATUS_SETTLING
    new_memory = StepMemory(clean_rates=u, pending=tail, started=True)
    return StepResult(rates, MODE_RESOLVED_RATE, G, status, FAULT_NONE, new_memory)


def _aligned_to_rounding(w456, w123, theta6):
    """True when eq. 4's numerator is zero to the rounding of w456 = w_c - w123
    (:data:`ALIGNED_TOLERANCE`); the infinity norms bound each share's size."""
    numerator = -w456[0] * math.cos(theta6) + w456[1] * math.sin(theta6)
    w123_size = max(abs(w123[0]), abs(w123[1]), abs(w123[2]))
    w456_size = max(abs(w456[0]), abs(w456[1]), abs(w456[2]))
    return abs(numerator) <= ALIGNED_TOLERANCE * w123_size + 16.0 * EPS * w456_size


EPS = 2.220446049250313e-16  # numpy's float64 eps


def predicted_displacement(rate, history, p, started):
    """The displacement (rad) the integrator makes with ``rate`` over one period.

    The rule of :func:`wristdrake.integrator.integrate_step` before its hard stop:
    a rate of exactly zero holds the joint; otherwise AB2, h (1.5 rate - 0.5
    history), once started with ``p.integrator`` "ab2", else Euler, h rate (also
    what any integrator that holds the rate over the period makes).

    Args:
        rate: the rate sent (rad/s).
        history: the rate the integrator remembers from the previous step (rad/s).
        p: :class:`~wristdrake.params.ControllerConfig`.
        started: whether the integrator has made a step already.
    """
    if rate == 0.0:
        return 0.0
    if p.integrator == "ab2" and started:
        return p.period * (1.5 * rate - 0.5 * history)
    return p.period * rate


def _stop_at_limits(q, u, tail, memory, p, rooms):
    """Cut the rate of every joint that this step would carry past a position limit.

    Such a joint gets the rate whose displacement ends exactly on its limit
    (nothing further once it is there); with ``p.limit_aware`` the step of
    :func:`limit_step` instead, so it never reaches it. The
    other joints keep their rates.

    Returns:
        (rates ``u`` with those joints' rates replaced, True when one was cut).
    """
    limits = np.asarray(p.rate_limits, dtype=float)
    history = memory.clean_rates + memory.pending
    u = u.copy()
    stopped = False
    for i in range(6):
        rate = u[i] + tail[i]
        step = predicted_displacement(rate, history[i], p, memory.started)
        room_up = max(rooms[0][i], 0.0)
        room_down = max(rooms[1][i], 0.0)
        if p.limit_aware:
            # limit_scale keeps every step within limit_step of the room; only a
            # step that would reach the limit (a rate limit_scale cannot scale,
            # e.g. an AB2 cancellation term alone) is cut, to that step.
            if step >= room_up and step > 0.0:
                allowed = limit_step(room_up, limits[i], p.period)
            elif step <= -room_down and step < 0.0:
                allowed = -limit_step(room_down, limits[i], p.period)
            else:
                continue
        elif step > room_up:
            allowed = room_up
        elif step < -room_down:
            allowed = -room_down
        else:
            continue
        stopped = True
        if allowed == 0.0 and (history[i] == 0.0 or not memory.started or p.integrator != "ab2"):
            new_rate = 0.0  # held: the integrator does not move it at all
        else:
            new_rate = _rate_for_step(
                allowed, history[i], p.period, p.integrator == "ab2", memory.started
            )
        u[i] = float(np.clip(new_rate, -limits[i], limits[i])) - tail[i]
    return u, stopped


def limit_scale(q, u, tail, memory, p, rooms=None):
    """The joint-limit factor G_L in [0, 1] of ``limit_aware`` for rates ``u``.

    Every joint's next displacement, as the integrator will make it with rates
    ``G_L u + tail`` (AB2 with the previous rates from ``memory``, which
    :func:`solve_step` has cleared for a joint the integrator stopped on a limit),
    must stay within :func:`limit_step` of the joint's distance to the limit it
    moves toward. The largest G_L that satisfies every joint scales all
    six rates together, so the hand keeps the commanded direction and slows down;
    a joint at its limit with an outward rate gives G_L = 0: the hand stops.

    Args:
        q: joint positions (rad).
        u: the scaled rates of step 5 (rad/s).
        tail: the AB2 cancellation term added to them (rad/s).
        memory: :class:`StepMemory` of the previous step.
        p: :class:`~wristdrake.params.ControllerConfig`.
        rooms: (room up, room down) of :func:`canonical_rooms` (default: the
            limits of ``p`` less ``q``).

    Returns:
        G_L (1.0 when no joint is near a limit in the direction it moves).
    """
    h = p.period
    if rooms is None:
        rooms = (
            np.asarray(p.position_upper, dtype=float) - q,
            q - np.asarray(p.position_lower, dtype=float),
        )
    limits = np.asarray(p.rate_limits, dtype=float)
    G = 1.0
    for i in range(6):
        if u[i] == 0.0:
            continue
        if (u[i] > 0.0 and rooms[0][i] <= 0.0) or (u[i] < 0.0 and rooms[1][i] <= 0.0):
            return 0.0
        prev = memory.clean_rates[i] + memory.pending[i]
        if p.integrator == "ab2" and memory.started:
            a, b = 1.5 * h * u[i], h * (1.5 * tail[i] - 0.5 * prev)
        else:
            a, b = h * u[i], h * tail[i]
        # displacement a G + b within [-room_down, room_up]
        if a == 0.0:
            continue  # u underflowed in h u: the step cannot carry it anywhere
        if a > 0.0:
            G = min(G, (limit_step(rooms[0][i], limits[i], h) - b) / a)
        else:
            G = min(G, (limit_step(rooms[1][i], limits[i], h) + b) / -a)
    return float(min(max(G, 0.0), 1.0))


def _held(fault, memory, status, mode=MODE_RESOLVED_RATE):
    """Zero rates: every joint held (the integrator clears a held joint's history).

    The integrator still makes its step (holding every joint), so its started
    flag is set afterwards, and so is the memory's.
    """
    new_memory = StepMemory(started=True)
    return StepResult(
        np.zeros(6), mode, 0.0 if status != STATUS_HOLD else 1.0, status, fault, new_memory
    )


def _coordinated(d, memory, tail, limits, h, ab2, status):
    """Joints 4 and 6 equal and opposite toward joint 6's target, others held."""
    started = memory.started
    entering = (
        ab2
        and started
        and (
            np.any(memory.clean_rates[[0, 1, 2, 4]])
            or memory.clean_rates[3] != -memory.clean_rates[5]
        )
    )
    clean_prev6 = memory.clean_rates[5]
    if entering:
        # Start the counter-rotation from a clean history: cancel what came before.
        tail = memory.pending / 3.0 + memory.clean_rates / 3.0
        clean_prev6 = 0.0
    tail[[0, 1, 2, 4]] = 0.0  # those joints output exactly zero: held
    r_max = max(0.0, min(limits[3] - abs(tail[3]), limits[5] - abs(tail[5])))
    direction = 1.0 if d > 0 else -1.0
    full = _predicted_step(direction * r_max, clean_prev6, h, ab2, started)
    landing = abs(full) >= abs(d)
    if landing:
        u6 = _rate_for_step(d, clean_prev6, h, ab2, started)
        u6 = float(np.clip(u6, -r_max, r_max))
    else:
        u6 = direction * r_max
    u = np.zeros(6)
    u[3], u[5] = -u6, u6
    rates = u + tail
    if entering and np.any(tail):
        status |= STATUS_SETTLING
    if ab2:
        # The next step starts from a clean history, whether it lands, goes on or
        # leaves the movement: this one's rates are cancelled (a third each step).
        # In the movement that changes nothing (rates M with the last third
        # cancelled move h M, as M with AB2's memory does); leaving it without a
        # landing, the counter-rotation's memory can no longer turn the hand
        # (it would when the next step holds joint 4 and not joint 6).
        new_memory = StepMemory(clean_rates=np.zeros(6), pending=rates.copy(), started=True)
    else:
        new_memory = StepMemory(clean_rates=u, pending=tail, started=True)
    return StepResult(rates, MODE_COORDINATED, 0.0, status, FAULT_NONE, new_memory)


# --- singular_tolerance: a bounded tube around the exact path -----------------------
# The exact step's G below this starts the look-ahead for a cut through theta5 = 0.
TOLERANCE_TRIGGER_SCALE = 0.5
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
# Gauss-Newton iterations of the least-deviation step, and its regularisation
# (rad^2): at theta5 = 0 it picks the least counter-rotation of joints 4 and 6.
TOLERANCE_ITERATIONS = 4
TOLERANCE_REGULARISATION = 1e-10
# After the reference passes the closest approach the tube narrows by this many eps
# per second of commanded motion (1: back on the path 1 s after the crossing); a step
# that cannot keep within it at any progress closes on the reference standing still.
TOLERANCE_RETURN_RATE = 1.0


def rotation_log(R):
    """The rotation vector v (rad) with R = exp([v]x), |v| in [0, pi]."""
    vee = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    angle = kinematics.rotation_angle(np.eye(3), R)
    s = math.sin(angle)
    if angle < 1e-6:
        return vee * (1.0 + angle * angle / 6.0)  # angle / sin(angle)
    if angle < math.pi - 1e-6:
        return vee * (angle / s)
    # Near a half turn: R + R^T = 2 cos(a) I + 2 (1 - cos(a)) n n^T gives the axis,
    # the skew part its sign.
    c = math.cos(angle)
    N = (0.5 * (R + R.T) - c * np.eye(3)) / (1.0 - c)
    k = int(np.argmax(np.diag(N)))
    axis = N[:, k] / math.sqrt(N[k, k])
    if axis @ vee < 0.0:
        axis = -axis
    return axis * angle


def rotation_exp(v):
    """exp([v]x): the rotation by |v| (rad) about v (Rodrigues)."""
    angle = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    K = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    if angle < 1e-8:
        return np.eye(3) + K + 0.5 * (K @ K)
    return (
        np.eye(3) + (math.sin(angle) / angle) * K + ((1.0 - math.cos(angle)) / angle**2) * (K @ K)
    )


def path_closest_approach(f, w):
    """How close the commanded path comes to the wrist singularity, and whether ahead.

    Joints 1-3 still, the command w (hand axes) turns the hand as R exp(t [w]x).
    With f the forearm axis (joint 4's) in hand axes, theta5 along the path is the
    angle between f and exp(t [w]x) e_z, which sweeps a cone about w: its least
    value is delta = |angle(w, e_z) - angle(w, f)|, reached when e_z has turned
    about w by psi, the angle from e_z's to f's projection across w. (At the hand's
    own pose f = (-s5 c6, s5 s6, c5): :func:`forearm_axis_in_hand`.)

    Returns:
        (delta in rad, psi in rad in (-pi, pi]: the closest approach lies ahead for
        psi >= 0; None when theta5 stays constant along the path).
    """
    size = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    f = np.asarray(f, dtype=float)
    z = np.array([0.0, 0.0, 1.0])
    if size == 0.0:
        return math.atan2(np.linalg.norm(np.cross(f, z)), f @ z), None
    u = np.asarray(w, dtype=float) / size
    alpha = math.atan2(np.linalg.norm(np.cross(u, z)), u @ z)
    beta = math.atan2(np.linalg.norm(np.cross(u, f)), u @ f)
    delta = abs(alpha - beta)
    z_p = z - (u @ z) * u
    f_p = f - (u @ f) * u
    if np.linalg.norm(z_p) < 1e-12 or np.linalg.norm(f_p) < 1e-12:
        return delta, None  # theta5 stays what it is along this path
    return delta, math.atan2(u @ np.cross(z_p, f_p), z_p @ f_p)


def forearm_axis_in_hand(theta5, theta6):
    """Joint 4's axis in hand axes, (-sin theta5 cos theta6, sin theta5 sin theta6, cos theta5)."""
    s5 = math.sin(theta5)
    return np.array([-s5 * math.cos(theta6), s5 * math.sin(theta6), math.cos(theta5)])


def cut_ahead(theta5, theta6, w, eps):
    """The tube's trigger test on the path ahead (:func:`path_closest_approach`): the
    path passes within 0.9 eps of theta5 = 0 ahead, and the hand now lies at least
    twice that distance from it (the wrist already tilts toward the singularity, so
    joint 5 alone can carry the hand through it)."""
    delta, psi = path_closest_approach(forearm_axis_in_hand(theta5, theta6), w)
    return (
        psi is not None
        and psi >= 0.0
        and delta < TOLERANCE_CUT_FRACTION * eps
        and abs(math.sin(theta5)) >= 2.0 * math.sin(delta)
    )


def _box_least_squares(J, e, lo, hi):
    """The d within [lo, hi] (three entries) least in |J d - e|^2 + lambda |d|^2.

    A convex problem in three unknowns: every assignment of each unknown to free,
    its lower or its upper bound is solved, and the best feasible one is the
    minimum (the minimum is among them)."""
    H = J.T @ J + TOLERANCE_REGULARISATION * np.eye(3)
    g = J.T @ e
    d = np.linalg.solve(H, g)
    if np.all(d >= lo) and np.all(d <= hi):
        return d  # the unconstrained minimum is feasible: it is the minimum
    best, best_cost = None, math.inf
    for a in range(3):
        for b in range(3):
            for c in range(3):
                choice = (a, b, c)
                d = np.zeros(3)
                free = [i for i in range(3) if choice[i] == 0]
                for i in range(3):
                    if choice[i] == 1:
                        d[i] = lo[i]
                    elif choice[i] == 2:
                        d[i] = hi[i]
                if free:
                    fixed = [i for i in range(3) if choice[i] != 0]
                    rhs = g[free] - H[np.ix_(free, fixed)] @ d[fixed]
                    d[free] = np.linalg.solve(H[np.ix_(free, free)], rhs)
                    if np.any(d[free] < lo[free]) or np.any(d[free] > hi[free]):
                        continue
                cost = 0.5 * d @ H @ d - g @ d
                if cost < best_cost:
                    best, best_cost = d, cost
    return best


def least_deviation_step(theta, R_target, lo, hi):
    """Wrist displacements (rad, three) within [lo, hi] that bring the hand nearest
    ``R_target`` (Gauss-Newton on the orientation error, each step a box-bounded
    least squares on the wrist Jacobian in hand axes; joints 1-3 held)."""
    x = np.zeros(3)
    for _ in range(TOLERANCE_ITERATIONS):
        th = np.array(theta, dtype=float)
        th[3:] += x
        e = rotation_log(kinematics.hand_rotation(th).T @ R_target)
        J = kinematics.wrist_angular_jacobian_hand(th)
        dx = _box_least_squares(J, e, lo - x, hi - x)
        x = np.clip(x + dx, lo, hi)
        if np.max(np.abs(dx)) < 1e-15:
            break
    return x


def solve_tolerant_step(q, twist, p, memory):
    """One step with ``p.singular_tolerance`` = eps > 0: the tube around the exact path.

    Off the tube the step is the exact one (:func:`solve_step` with eps 0). The
    tube is entered, with the command a rotation about the wrist centre (joints
    1-3 still), when the exact step is slowed below G = 0.5
    (:data:`TOLERANCE_TRIGGER_SCALE`) and the commanded path passes
    within 0.9 eps of theta5 = 0 ahead (:func:`path_closest_approach`). From then
    the controller keeps in its memory the exact path's orientation where the hand
    should be (the reference, advanced each step by the command in force), and
    each step:

    1. advances the reference by s h w for the largest s of
       :data:`TOLERANCE_PROGRESS` (1 = the command's speed) for which
    2. the wrist move within the rate limits and the room to the position limits
       (with ``limit_aware``, :func:`limit_step` of it) that brings the hand
       nearest the advanced reference (:func:`least_deviation_step`: near the
       singularity joint 5 cuts through zero, joints 4 and 6 move by the least
       rotation) ends, as the integrator will move the joints, within eps of it
       (checked on the forward kinematics);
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
    eps = p.singular_tolerance
    arm = p.arm
    exact = _solve_exact(q, twist, p, memory)
    if exact.fault != FAULT_NONE:
        return exact
    q = np.asarray(q, dtype=float)
    c = p.canonical
    theta = arm.canonical(q)
    tw = arm.wrist_twist(np.asarray(twist, dtype=float))
    pure = math.sqrt(tw[3] ** 2 + tw[4] ** 2 + tw[5] ** 2) <= PURE_ROTATION
    w = np.array(tw[:3], dtype=float) if pure else np.zeros(3)
    if not memory.tracking:
        if (
            not pure
            or exact.mode != MODE_RESOLVED_RATE
            or exact.status & STATUS_HOLD
            or not exact.scale < TOLERANCE_TRIGGER_SCALE
        ):
            return exact
        if not cut_ahead(theta[4], theta[5], w, eps):
            return exact
        R_ref = kinematics.hand_rotation(theta)
    else:
        R_ref = np.asarray(memory.reference, dtype=float).reshape(3, 3)
    rooms = (
        canonical_rooms(q, p)
        if not arm.canonical_is_model
        else (np.asarray(p.position_upper) - q, q - np.asarray(p.position_lower))
    )
    out = _tolerant_track(theta, w, R_ref, c, memory, rooms, hold=not twist.any())
    out.rates = arm.joint_rates(out.rates)
    return out


def _tolerant_track(theta, w, R_ref, p, memory, rooms, hold=False):
    """The tube's step in canonical angles (:func:`solve_tolerant_step`)."""
    eps = p.singular_tolerance
    limits = np.asarray(p.rate_limits, dtype=float)
    h = p.period
    ab2 = p.integrator == "ab2"
    started = memory.started
    room_up, room_down = rooms
    at_limit = (room_up <= 0.0) | (room_down <= 0.0)
    history = np.where(at_limit, 0.0, memory.clean_rates + memory.pending)
    R_now = kinematics.hand_rotation(theta)
    deviation = kinematics.rotation_angle(R_ref, R_now)
    held = StepResult(
        np.zeros(6),
        MODE_RESOLVED_RATE,
        0.0 if not hold else 1.0,
        STATUS_TOLERANCE | (STATUS_HOLD if hold else 0),
        FAULT_NONE,
        StepMemory(started=True, tracking=True, reference=R_ref.copy()),
        deviation,
    )
    if hold:
        return held
    # Each wrist joint's displacement this step: the rates within the limits, as the
    # integrator moves them, and the room to the position limits.
    lo, hi = np.zeros(3), np.zeros(3)
    for j, i in enumerate(range(3, 6)):
        d_lo = predicted_displacement(-limits[i], history[i], p, started)
        d_hi = predicted_displacement(limits[i], history[i], p, started)
        if p.limit_aware:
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
    forearm = kinematics.hand_rotation(np.concatenate([theta[:3], np.zeros(3)]))[:, 2]
    _, psi = path_closest_approach(R_ref.T @ forearm, w)
    size = math.sqrt(float(w @ w))
    if psi is not None and psi >= 0.0:
        allowed = eps
    elif psi is not None:
        past = -psi / size
        allowed = max(eps * (1.0 - TOLERANCE_RETURN_RATE * past), BACK_ON_PATH)
    else:
        allowed = BACK_ON_PATH
    fallback = None
    for s in TOLERANCE_PROGRESS:
        R_t = R_ref @ rotation_exp(s * h * w) if s > 0.0 else R_ref
        d = least_deviation_step(theta, R_t, lo, hi)
        rates = np.zeros(6)
        moved = np.zeros(6)
        for j, i in enumerate(range(3, 6)):
            if d[j] == 0.0:
                continue  # held: the integrator does not move it
            rate = _rate_for_step(d[j], history[i], h, ab2, started)
            rates[i] = min(max(rate, -limits[i]), limits[i])
            moved[i] = predicted_displacement(rates[i], history[i], p, started)
        inside = True
        for i in range(3, 6):
            if moved[i] > 0.0:
                inside = inside and (
                    moved[i] < room_up[i] if p.limit_aware else moved[i] <= room_up[i]
                )
            elif moved[i] < 0.0:
                inside = inside and (
                    -moved[i] < room_down[i] if p.limit_aware else -moved[i] <= room_down[i]
                )
        if not inside:
            continue
        theta_new = theta + moved
        reached = kinematics.rotation_angle(R_t, kinematics.hand_rotation(theta_new))
        if s == 0.0 and (reached <= eps or reached < deviation):
            # Standing still, closing on the reference (also when eps was lowered
            # below the deviation in force, as a teleop slider may).
            fallback = (rates, theta_new, R_t, reached, s)
        if reached > min(eps, allowed):
            continue
        return _tube_result(rates, theta_new, R_t, reached, s, w, eps, deviation)
    if fallback is not None:  # not closing as fast as asked, but closing within the tube
        return _tube_result(*fallback, w, eps, deviation)
    return held


def _tube_result(rates, theta_new, R_t, reached, s, w, eps, deviation):
    """The tube step's result: rates, the memory with the next reference."""
    tracking = reached > BACK_ON_PATH or cut_ahead(theta_new[4], theta_new[5], w, eps)
    memory_out = StepMemory(
        clean_rates=rates,
        pending=np.zeros(6),
        started=True,
        tracking=tracking,
        reference=R_t.copy() if tracking else None,
    )
    return StepResult(
        rates, MODE_RESOLVED_RATE, s, STATUS_TOLERANCE, FAULT_NONE, memory_out, deviation
    )
