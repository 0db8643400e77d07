"""The soak's invariants of a run, checked step by step (see :func:`check_invariants`)."""

import math

import numpy as np

from wristdrake.arms import kinematics
from wristdrake.control import resolved_rate as rr

# Relative tolerance of the rate-limit invariant.
RATE_TOLERANCE = 1e-12


# Largest angle between the achieved and the commanded hand twist (rad).
DIRECTION_TOLERANCE_RAD = 1e-7


# Absolute slack of the coordinated-movement tip bound (m): rounding.
TIP_SLACK_M = 1e-12


# Status bits under which the paper's method deliberately changes the direction.
# (singular_tolerance's tube leaves the direction by design: its own invariant.)
DIRECTION_EXEMPT = (
    rr.STATUS_DEAD_BAND
    | rr.STATUS_ARM_DAMPED
    | rr.STATUS_SETTLING
    | rr.STATUS_AT_LIMIT
    | rr.STATUS_TOLERANCE
)


# Status bits under which the step after a coordinated landing may turn the hand
# other than as commanded.
TURN_EXEMPT = rr.STATUS_ARM_DAMPED | rr.STATUS_AT_LIMIT | rr.STATUS_TOLERANCE


# Slack of the tube invariant (rad): rounding of the path integrated here and of
# the controller's end-of-step check.
TUBE_SLACK_RAD = 1e-7


# Absolute slack of the hand-orientation bounds (rad): rounding.
TURN_SLACK_RAD = 1e-12


# Angular parts of twists are multiplied by this length (m) to compare them with
# linear parts.
DIRECTION_METRIC_LENGTH = kinematics.PROBE_LENGTH


def direction_angle(J, v, twist):
    """Angle (rad) between J v and ``twist`` in the metric of the module docstring.

    Returns 0 when J v is zero (the hand stopped); pi when the command is zero
    and the hand moves.
    """
    w = np.array([DIRECTION_METRIC_LENGTH] * 3 + [1.0] * 3)
    a = w * (J @ v)
    peak = np.max(np.abs(twist))
    if peak == 0.0:
        return 0.0 if not np.any(a) else math.pi
    b = w * (twist / peak)  # normalized first: a command of 1e300 has a norm too
    peak_a = np.max(np.abs(a))
    if peak_a == 0.0:
        return 0.0
    a = a / peak_a  # and so is J v: a twist of 1e-160 has a norm (no underflow)
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    return 2.0 * math.atan2(np.linalg.norm(a - b), np.linalg.norm(a + b))


class _Violations:
    """The violations found: every one counted, the first 20 kept (:meth:`fail`)."""

    KEPT = 20

    def __init__(self):
        self.kept = []
        self.count = 0

    def fail(self, msg):
        self.count += 1
        if len(self.kept) < self.KEPT:
            self.kept.append(msg)


class _Run:
    """What every step's checks read: the trace, the arm, the limits and the bounds."""

    def __init__(self, trace, *, rate_limits, period, coordination_band, arm):
        self.trace, self.arm, self.period = trace, arm, period
        self.q, self.v = trace.q, trace.v
        self.M = np.asarray(rate_limits, dtype=float)
        self.last = len(trace.t) - 1
        # The tip's distance from the wrist centre (the paper's probe length on its arm).
        self.L = float(np.linalg.norm(arm.p_FH + arm.R_FH @ arm.p_HT))
        q = self.q
        self.theta5 = np.array([arm.canonical(x)[4] for x in q]) if len(q) else np.zeros(0)
        M = self.M
        self.tip_bound = self.L * math.sin(coordination_band) * 2.0 * M[3] * period + TIP_SLACK_M
        self.turn_bound = (
            2.0 * math.sin(coordination_band / 2.0) * 2.0 * M[3] * period + TURN_SLACK_RAD
        )
        self._R = [None] * len(trace.t)

    def hand(self, k):
        """The hand's rotation at step ``k`` (computed once)."""
        if self._R[k] is None:
            self._R[k] = self.arm.hand_pose(self.q[k])[0]
        return self._R[k]


def _check_finite(trace, fail):
    """Every logged quantity is finite."""
    for name in ("q", "v", "tip", "scale", "mode", "status", "fault"):
        a = getattr(trace, name)
        if not np.all(np.isfinite(a)):
            k = int(np.argmax(~np.isfinite(np.reshape(a, (len(a), -1))).any(axis=1)))
            fail(f"{name} is not finite at step {k}")


def _check_rate_limits(v, M, fail):
    """No joint rate above its limit (relative :data:`RATE_TOLERANCE`); returns the
    largest rate ratio."""
    ratio = np.abs(v) / M
    max_ratio = float(np.max(ratio)) if ratio.size else 0.0
    for k in np.flatnonzero(np.any(ratio > 1.0 + RATE_TOLERANCE, axis=1)):
        fail(f"step {k}: rate ratio {np.max(ratio[k])!r} exceeds 1")
    return max_ratio


def _check_position_limits(q, lower, upper, limit_aware, fail):
    """Every joint within its limits, and with ``limit_aware`` none reaching one it was
    off; returns the margins to the limits (rad, per step and joint)."""
    margin = np.minimum(q - lower, upper - q)
    for k in np.flatnonzero(np.any(margin < 0.0, axis=1)):
        fail(f"step {k}: q = {q[k].tolist()!r} outside the limits")
    if limit_aware and len(q) > 1:
        reached = (margin[1:] <= 0.0) & (margin[:-1] > 0.0)
        for k in np.flatnonzero(np.any(reached, axis=1)):
            fail(
                f"step {k + 1}: joint {int(np.argmax(reached[k])) + 1} reached its limit "
                f"with limit_aware"
            )
    return margin


def _check_faulted_step(run, k, fault, fail):
    """A non-finite command gives its fault, zero rates and no motion."""
    v, q = run.v, run.q
    if fault != rr.FAULT_TWIST_NOT_FINITE or np.any(v[k] != 0.0):
        fail(f"step {k}: non-finite command gave fault {fault}, rates {v[k].tolist()}")
    if k < run.last and np.any(q[k + 1] != q[k]):
        fail(f"step {k}: the arm moved on a faulted step")


def _check_direction(run, k, twist, status, fail):
    """Resolved rate moves the hand along the command; returns the angle off it (rad)."""
    angle = direction_angle(run.arm.hand_jacobian(run.q[k]), run.v[k], twist)
    if angle > DIRECTION_TOLERANCE_RAD:
        fail(
            f"step {k}: achieved twist {angle!r} rad off the command "
            f"(status {status}, scale {run.trace.scale[k]!r})"
        )
    return angle


def _check_coordinated_step(run, k, fail):
    """The coordinated movement turns joints 4 and 6 only, and moves the tip and turns
    the hand within their bounds; returns (the tip's step in m, the hand's turn in rad)."""
    q, theta5, L = run.q, run.theta5, run.L
    dq = q[k + 1] - q[k]
    if np.any(dq[[0, 1, 2, 4]] != 0.0):
        fail(f"step {k}: joints 1-3 or 5 moved in the coordinated movement")
    step = float(np.linalg.norm(run.trace.tip[k + 1] - run.trace.tip[k]))
    bound = L * abs(math.sin(theta5[k])) * abs(dq[3]) + TIP_SLACK_M
    if step > min(bound, run.tip_bound) + 1e-15:
        fail(
            f"step {k}: probe tip moved {step!r} m in the coordinated movement "
            f"(bound {float(min(bound, run.tip_bound))!r})"
        )
    turn = kinematics.rotation_angle(run.hand(k), run.hand(k + 1))
    bound = 2.0 * abs(math.sin(theta5[k] / 2.0)) * abs(dq[3]) + TURN_SLACK_RAD
    if turn > min(bound, run.turn_bound):
        fail(
            f"step {k}: the hand turned {turn!r} rad in the coordinated movement "
            f"(bound {float(min(bound, run.turn_bound))!r})"
        )
    return step, turn


def _is_landing(run, k, mode, status):
    """Step ``k`` is the first resolved-rate step after a coordinated one (checked)."""
    return (
        mode == rr.MODE_RESOLVED_RATE
        and 0 < k < run.last
        and not status & TURN_EXEMPT
        and int(run.trace.mode[k - 1]) == rr.MODE_COORDINATED
    )


def _check_landing_step(run, k, twist, status, fail):
    """The step after a coordinated landing turns the hand within its bound; returns
    the turn minus the bound (rad)."""
    q, theta5, M, period = run.q, run.theta5, run.M, run.period
    dq = q[k + 1] - q[k]
    w = twist[:3] * run.trace.scale[k]
    # Eq. 6 changes only the tilt part of the hand's rotation, by at most
    # |w_tilt| <= |w|: the hand then turns at most twice as fast.
    banded = 2.0 if status & rr.STATUS_DEAD_BAND else 1.0
    s5 = max(abs(math.sin(theta5[k] / 2.0)), abs(math.sin(theta5[k + 1] / 2.0)))
    bound = (
        1.5 * period * banded * float(np.linalg.norm(w))
        + 2.0 * s5 * 2.0 * M[5] * period
        + 0.5 * float(np.sum(np.abs(dq))) ** 2
        + TURN_SLACK_RAD
    )
    turn = kinematics.rotation_angle(run.hand(k), run.hand(k + 1))
    if turn > bound:
        fail(
            f"step {k}: the hand turned {turn!r} rad on the step after the "
            f"coordinated movement (bound {bound!r})"
        )
    return turn - bound


def _check_steps(run, fail):
    """The per-step invariants (faults, direction, coordinated movement, landing), in
    step order; returns their counts and extremes."""
    trace = run.trace
    out = {
        "direction_steps": 0,
        "max_direction_error_rad": 0.0,
        "coordinated_steps": 0,
        "max_coordinated_tip_step_m": 0.0,
        "max_coordinated_turn_rad": 0.0,
        "landing_steps": 0,
        "max_landing_turn_excess_rad": -math.inf,
        "fault_steps": 0,
    }
    for k in range(len(trace.t)):
        twist = trace.twist[k]
        fault, mode, status = int(trace.fault[k]), int(trace.mode[k]), int(trace.status[k])
        if not np.all(np.isfinite(twist)):
            out["fault_steps"] += 1
            _check_faulted_step(run, k, fault, fail)
            continue
        if fault != rr.FAULT_NONE:
            fail(f"step {k}: fault {fault} with a finite command (no recovery)")
            continue
        if mode == rr.MODE_RESOLVED_RATE and not status & DIRECTION_EXEMPT:
            out["direction_steps"] += 1
            angle = _check_direction(run, k, twist, status, fail)
            out["max_direction_error_rad"] = max(out["max_direction_error_rad"], angle)
        if mode == rr.MODE_COORDINATED and k < run.last:
            out["coordinated_steps"] += 1
            step, turn = _check_coordinated_step(run, k, fail)
            out["max_coordinated_tip_step_m"] = max(out["max_coordinated_tip_step_m"], step)
            out["max_coordinated_turn_rad"] = max(out["max_coordinated_turn_rad"], turn)
        if _is_landing(run, k, mode, status):
            out["landing_steps"] += 1
            excess = _check_landing_step(run, k, twist, status, fail)
            out["max_landing_turn_excess_rad"] = max(out["max_landing_turn_excess_rad"], excess)
    if not out["landing_steps"]:
        out["max_landing_turn_excess_rad"] = 0.0
    return out


def check_invariants(
    trace,
    *,
    rate_limits,
    lower,
    upper,
    period,
    coordination_band,
    limit_aware=False,
    arm=kinematics.PAPER_ARM,
    singular_tolerance=0.0,
):
    """Check every invariant of the module docstring over ``trace``.

    Returns:
        dict: ``violations`` (a list of one-line descriptions, empty when all
        held, at most 20 kept), ``steps``, ``max_rate_ratio``,
        ``min_limit_margin_rad``, ``steps_at_limit``, ``direction_steps`` (steps
        the direction invariant applied to), ``max_direction_error_rad``,
        ``coordinated_steps``, ``max_coordinated_tip_step_m``,
        ``tip_step_bound_m``, ``max_coordinated_turn_rad``, ``turn_bound_rad``,
        ``landing_steps`` (first steps after a coordinated one, checked),
        ``max_landing_turn_excess_rad`` (turn minus its bound, at most 0),
        ``fault_steps``, ``limit_slowed_steps``, ``at_limit_steps``,
        ``tube_steps``, ``max_tube_deviation_rad``.

    Args:
        limit_aware: also check that no joint reaches a limit it was off.
        singular_tolerance: eps (rad) of the controller: with eps > 0 the tube's
            invariant is checked.
        arm: the arm's :class:`wristdrake.arms.kinematics.ArmKinematics` (default: the
            paper's): its hand Jacobian, canonical theta5 and the tip's distance L
            from the wrist centre enter the bounds.
    """
    run = _Run(
        trace, rate_limits=rate_limits, period=period, coordination_band=coordination_band, arm=arm
    )
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    violations = _Violations()
    fail = violations.fail
    _check_finite(trace, fail)
    max_ratio = _check_rate_limits(run.v, run.M, fail)
    margin = _check_position_limits(run.q, lower, upper, limit_aware, fail)
    steps = _check_steps(run, fail)
    tube_steps, max_tube = _check_tube(trace, arm, period, singular_tolerance, run.hand, fail)
    status = trace.status.astype(int)
    return {
        "steps": int(len(trace.t)),
        "violations": violations.kept,
        "violation_count": violations.count,
        "max_rate_ratio": max_ratio,
        "min_limit_margin_rad": float(np.min(margin)),
        "steps_at_limit": int(np.sum(np.any(margin == 0.0, axis=1))),
        "direction_steps": steps["direction_steps"],
        "max_direction_error_rad": steps["max_direction_error_rad"],
        "coordinated_steps": steps["coordinated_steps"],
        "max_coordinated_tip_step_m": steps["max_coordinated_tip_step_m"],
        "tip_step_bound_m": run.tip_bound,
        "max_coordinated_turn_rad": steps["max_coordinated_turn_rad"],
        "turn_bound_rad": run.turn_bound,
        "landing_steps": steps["landing_steps"],
        "max_landing_turn_excess_rad": steps["max_landing_turn_excess_rad"],
        "fault_steps": steps["fault_steps"],
        "limit_slowed_steps": int(np.sum(status & rr.STATUS_LIMIT_SLOWED != 0)),
        "at_limit_steps": int(np.sum(status & rr.STATUS_AT_LIMIT != 0)),
        "tube_steps": tube_steps,
        "max_tube_deviation_rad": max_tube,
    }


def _check_tube(trace, arm, period, eps, hand, fail):
    """The tube invariant of the module docstring; returns (tube steps, largest
    distance from the path integrated here, rad)."""
    count, worst = 0, 0.0
    if not eps > 0.0:
        return count, worst
    ref = None
    for k in range(len(trace.t)):
        status = int(trace.status[k])
        if int(trace.fault[k]) != rr.FAULT_NONE:
            ref = None
            continue
        if not status & rr.STATUS_TOLERANCE:
            if ref is not None:
                off = kinematics.rotation_angle(ref, hand(k))
                if status & rr.STATUS_BLOCKED:
                    # A limit blocked the tube: it ends where the hand is, within eps.
                    if off > eps + TUBE_SLACK_RAD:
                        fail(f"step {k}: the blocked tube ended {off!r} rad off the path")
                elif off > TUBE_SLACK_RAD:
                    fail(f"step {k}: the tube ended {off!r} rad off the exact path")
                ref = None
            continue
        count += 1
        if ref is None:
            ref = hand(k)
        off = kinematics.rotation_angle(ref, hand(k))
        worst = max(worst, off)
        if off > eps + TUBE_SLACK_RAD:
            fail(f"step {k}: the hand is {off!r} rad off the exact path (eps {eps!r})")
        if trace.deviation is not None and abs(trace.deviation[k] - off) > TUBE_SLACK_RAD:
            fail(f"step {k}: reported deviation {trace.deviation[k]!r} rad, found {off!r}")
        twist = np.asarray(trace.twist[k], dtype=float)
        sent = twist
        peak = float(np.max(np.abs(twist)))
        if peak > rr.HUGE_TWIST:  # solved divided by its largest component
            twist = twist / peak
            scale = float(trace.scale[k]) * peak
        else:
            scale = float(trace.scale[k])
        w_F = arm.wrist_twist(twist)[:3]
        v_W = arm.wrist_twist(sent)[3:]  # the wrist-centre velocity as sent, as the law reads it
        if float(np.linalg.norm(v_W)) <= rr.PURE_ROTATION:
            w_H = arm.R_FH.T @ w_F
            ref = ref @ rr.rotation_exp(period * scale * w_H)
    return count, worst
