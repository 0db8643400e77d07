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
    M = np.asarray(rate_limits, dtype=float)
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    violations = []
    n_viol = 0

    def fail(msg):
        nonlocal n_viol
        n_viol += 1
        if len(violations) < 20:
            violations.append(msg)

    q, v = trace.q, trace.v
    for name in ("q", "v", "tip", "scale", "mode", "status", "fault"):
        a = getattr(trace, name)
        if not np.all(np.isfinite(a)):
            k = int(np.argmax(~np.isfinite(np.reshape(a, (len(a), -1))).any(axis=1)))
            fail(f"{name} is not finite at step {k}")
    ratio = np.abs(v) / M
    max_ratio = float(np.max(ratio)) if ratio.size else 0.0
    for k in np.flatnonzero(np.any(ratio > 1.0 + RATE_TOLERANCE, axis=1)):
        fail(f"step {k}: rate ratio {np.max(ratio[k])!r} exceeds 1")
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

    max_dir, n_dir = 0.0, 0
    max_tip, n_coord = 0.0, 0
    # The tip's distance from the wrist centre (the paper's probe length on its arm).
    L = float(np.linalg.norm(arm.p_FH + arm.R_FH @ arm.p_HT))
    theta5 = np.array([arm.canonical(x)[4] for x in q]) if len(q) else np.zeros(0)
    tip_bound = L * math.sin(coordination_band) * 2.0 * M[3] * period + TIP_SLACK_M
    turn_bound = 2.0 * math.sin(coordination_band / 2.0) * 2.0 * M[3] * period + TURN_SLACK_RAD
    max_turn, n_landing, max_excess = 0.0, 0, -math.inf
    fault_steps = 0
    last = len(trace.t) - 1
    R = [None] * len(trace.t)

    def hand(k):
        if R[k] is None:
            R[k] = arm.hand_pose(q[k])[0]
        return R[k]

    for k in range(len(trace.t)):
        twist = trace.twist[k]
        fault, mode, status = int(trace.fault[k]), int(trace.mode[k]), int(trace.status[k])
        if not np.all(np.isfinite(twist)):
            fault_steps += 1
            if fault != rr.FAULT_TWIST_NOT_FINITE or np.any(v[k] != 0.0):
                fail(f"step {k}: non-finite command gave fault {fault}, rates {v[k].tolist()}")
            if k < last and np.any(q[k + 1] != q[k]):
                fail(f"step {k}: the arm moved on a faulted step")
            continue
        if fault != rr.FAULT_NONE:
            fail(f"step {k}: fault {fault} with a finite command (no recovery)")
            continue
        if mode == rr.MODE_RESOLVED_RATE and not status & DIRECTION_EXEMPT:
            n_dir += 1
            angle = direction_angle(arm.hand_jacobian(q[k]), v[k], twist)
            max_dir = max(max_dir, angle)
            if angle > DIRECTION_TOLERANCE_RAD:
                fail(
                    f"step {k}: achieved twist {angle!r} rad off the command "
                    f"(status {status}, scale {trace.scale[k]!r})"
                )
        if mode == rr.MODE_COORDINATED and k < last:
            n_coord += 1
            dq = q[k + 1] - q[k]
            if np.any(dq[[0, 1, 2, 4]] != 0.0):
                fail(f"step {k}: joints 1-3 or 5 moved in the coordinated movement")
            step = float(np.linalg.norm(trace.tip[k + 1] - trace.tip[k]))
            max_tip = max(max_tip, step)
            bound = L * abs(math.sin(theta5[k])) * abs(dq[3]) + TIP_SLACK_M
            if step > min(bound, tip_bound) + 1e-15:
                fail(
                    f"step {k}: probe tip moved {step!r} m in the coordinated movement "
                    f"(bound {float(min(bound, tip_bound))!r})"
                )
            turn = kinematics.rotation_angle(hand(k), hand(k + 1))
            max_turn = max(max_turn, turn)
            bound = 2.0 * abs(math.sin(theta5[k] / 2.0)) * abs(dq[3]) + TURN_SLACK_RAD
            if turn > min(bound, turn_bound):
                fail(
                    f"step {k}: the hand turned {turn!r} rad in the coordinated movement "
                    f"(bound {float(min(bound, turn_bound))!r})"
                )
        if (
            mode == rr.MODE_RESOLVED_RATE
            and 0 < k < last
            and not status & TURN_EXEMPT
            and int(trace.mode[k - 1]) == rr.MODE_COORDINATED
        ):
            n_landing += 1
            dq = q[k + 1] - q[k]
            w = twist[:3] * trace.scale[k]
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
            turn = kinematics.rotation_angle(hand(k), hand(k + 1))
            max_excess = max(max_excess, turn - bound)
            if turn > bound:
                fail(
                    f"step {k}: the hand turned {turn!r} rad on the step after the "
                    f"coordinated movement (bound {bound!r})"
                )
    tube_steps, max_tube = _check_tube(trace, arm, period, singular_tolerance, hand, fail)
    return {
        "steps": int(len(trace.t)),
        "violations": violations,
        "violation_count": n_viol,
        "max_rate_ratio": max_ratio,
        "min_limit_margin_rad": float(np.min(margin)),
        "steps_at_limit": int(np.sum(np.any(margin == 0.0, axis=1))),
        "direction_steps": n_dir,
        "max_direction_error_rad": max_dir,
        "coordinated_steps": n_coord,
        "max_coordinated_tip_step_m": max_tip,
        "tip_step_bound_m": tip_bound,
        "max_coordinated_turn_rad": max_turn,
        "turn_bound_rad": turn_bound,
        "landing_steps": n_landing,
        "max_landing_turn_excess_rad": max_excess if n_landing else 0.0,
        "fault_steps": fault_steps,
        "limit_slowed_steps": int(np.sum(trace.status.astype(int) & rr.STATUS_LIMIT_SLOWED != 0)),
        "at_limit_steps": int(np.sum(trace.status.astype(int) & rr.STATUS_AT_LIMIT != 0)),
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
                if off > TUBE_SLACK_RAD:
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
        peak = float(np.max(np.abs(twist)))
        if peak > rr.HUGE_TWIST:  # solved divided by its largest component
            twist = twist / peak
            scale = float(trace.scale[k]) * peak
        else:
            scale = float(trace.scale[k])
        w_F, v_W = arm.wrist_twist(twist)[:3], arm.wrist_twist(twist)[3:]
        if float(np.linalg.norm(v_W)) <= rr.PURE_ROTATION:
            w_H = arm.R_FH.T @ w_F
            ref = ref @ rr.rotation_exp(period * scale * w_H)
    return count, worst
