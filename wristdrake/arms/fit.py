"""The fit: the closed-form kinematics of the arm in a plant, read from its joint axes.

:func:`fit_arm_kinematics` checks that the arm of a finalized plant (its
:class:`~wristdrake.arms.model.ArmHandles`) is in the class (ortho-parallel, a spherical
wrist) within tolerances scaled to the arm's size, fits the
:class:`~wristdrake.arms.kinematics.ArmKinematics` and checks them against the plant's own
forward kinematics.
"""

import dataclasses
import math

import numpy as np

from wristdrake.arms import kinematics as kin
from wristdrake.arms.model import (
    PROBE_FRAME,
    arm_positions_to_plant,
    joint_limits,
    note,
    tip_offset,
)

# The class check, scaled to the arm and to the precision model files are written in.
# Angles between joint axes (rad): perpendicular or parallel within this. A file that
# writes pi/2 to 4 decimals (1.5708) is 3.7e-6 rad off, 1.570796325 1.8e-9 rad; any
# 4-decimal rounding is at most 5e-5 rad, and two such rotations can stand between two
# axes, so 1e-4 rad (0.0057 deg) accepts every file written to 4 decimals or more.
FIT_ANGLE_TOLERANCE = 1e-4
# Distances between joint axes (the spherical wrist), as a fraction of the arm's size
# L (:func:`arm_size`): 0.1 mm on a 1 m arm, twice the rounding of lengths written to
# 4 decimals in metres.
FIT_LENGTH_TOLERANCE = 1e-4
# The fitted kinematics must reproduce the plant's hand pose to this, as a fraction of
# L (m) and in rad: six joints each within the tolerances above move the hand by at most
# about their angle times L each.
FIT_RESIDUAL_TOLERANCE = 1e-3
# A residual below this (fraction of L, and rad) is round-off: the model is exactly in
# the class, and nothing is said; above it a note gives the residual.
EXACT_FIT = 1e-9
# The tracked tip may lie at most this many times the arm's size from the hand origin.
MAX_TIP_OFFSET = 10.0
# Random configurations at which the fitted kinematics must equal the plant's.
FIT_CHECK_POSES = 24


@dataclasses.dataclass(frozen=True)
class FitResidual:
    """How far the fitted kinematics are from the plant's (``ArmKinematics.residual``).

    Attributes:
        position_m: the largest hand-position difference over the check poses (m).
        rotation_rad: the largest hand-orientation difference (rad, Frobenius norm
            of the rotation matrices' difference).
        arm_size_m: L, the arm's size the tolerances scale with (:func:`arm_size`).
    """

    position_m: float
    rotation_rad: float
    arm_size_m: float


def arm_size(points):
    """L (m): the length of the chain through the joint origins ``points`` at q = 0
    and the hand origin (sum of the distances from each to the next)."""
    points = np.asarray(points, dtype=float)
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))


def fit_arm_kinematics(
    plant,
    handles,
    *,
    angle_tolerance=FIT_ANGLE_TOLERANCE,
    length_tolerance=FIT_LENGTH_TOLERANCE,
    seed=0,
):
    """The :class:`wristdrake.arms.kinematics.ArmKinematics` of the arm in a finalized plant.

    The joint axes are read at the reference pose q = 0 (joint frames and
    ``RevoluteJoint.revolute_axis``); the arm must be ortho-parallel with a
    spherical wrist: axis 2 perpendicular to axis 1, axes 2 and 3 parallel, axis 4
    perpendicular to axis 3, axes 4, 5 and 6 meeting in one point (the wrist
    centre) with axis 5 perpendicular to 4 and 6, angles within
    ``angle_tolerance`` (rad), distances within ``length_tolerance`` times the
    arm's size L (:func:`arm_size`). From them come the six OPW lengths, each
    joint's sign and zero offset, and the fixed transforms of the canonical base
    and of the hand, as the file has them (an offset of 1.5708 stays 1.5708). The
    result is then checked against the plant's own forward kinematics at q = 0 and
    at ``FIT_CHECK_POSES`` random configurations within the joint limits: hand
    position and orientation must agree to ``FIT_RESIDUAL_TOLERANCE`` times L (m)
    and in rad; the worst difference is the result's ``residual``
    (:class:`FitResidual`).

    Raises:
        ValueError: the arm is outside the class; the message names the failing
            check and the measured number (e.g. "axes of joints 4 and 5 are 3.2 mm
            apart; the wrist is not spherical").
    """
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, arm_positions_to_plant(plant, handles, np.zeros(6)))
    B = handles.base_frame
    points, axes = [], []
    for j in handles.joints:
        X_BJ = plant.CalcRelativeTransform(context, B, j.frame_on_parent())
        points.append(X_BJ.translation())
        u = X_BJ.rotation().matrix() @ np.asarray(j.revolute_axis(), dtype=float)
        axes.append(u / np.linalg.norm(u))
    u1, u2, u3, u4, u5, u6 = axes
    p1, p2, p3, p4, p5, p6 = points
    X_BH = plant.CalcRelativeTransform(context, B, handles.hand_frame)
    size = arm_size(points + [X_BH.translation()])
    gap_tolerance = length_tolerance * size
    tol_deg = math.degrees(angle_tolerance)

    def perpendicular(a, b, what):
        c = float(a @ b)
        if abs(c) > angle_tolerance:
            angle = math.degrees(math.acos(max(-1.0, min(c, 1.0))))
            raise ValueError(
                f"{what} are {angle:.6g} deg apart, {abs(angle - 90.0):.3g} deg from "
                f"perpendicular (at most {tol_deg:.3g} deg); the arm is not ortho-parallel "
                f"with a spherical wrist"
            )

    perpendicular(u1, u2, "axes of joints 1 and 2")
    sine = float(np.linalg.norm(np.cross(u2, u3)))
    if sine > angle_tolerance:
        angle = math.degrees(math.asin(min(1.0, sine)))
        raise ValueError(
            f"axes of joints 2 and 3 are {angle:.3g} deg from parallel (at most "
            f"{tol_deg:.3g} deg); the arm is not ortho-parallel"
        )
    perpendicular(u3, u4, "axes of joints 3 and 4")
    W, gap45 = _closest_point(p4, u4, p5, u5)
    if gap45 > gap_tolerance:
        raise ValueError(
            f"axes of joints 4 and 5 are {gap45 * 1000:.6g} mm apart (at most "
            f"{gap_tolerance * 1000:.3g} mm, {length_tolerance:g} of the arm's size "
            f"{size:.3g} m); the wrist is not spherical"
        )
    gap6 = _line_distance(W, p6, u6)
    if gap6 > gap_tolerance:
        raise ValueError(
            f"axis of joint 6 passes {gap6 * 1000:.6g} mm from the point where "
            f"axes 4 and 5 meet (at most {gap_tolerance * 1000:.3g} mm); the wrist is "
            f"not spherical"
        )
    for a, b, i in ((u4, u5, 4), (u5, u6, 6)):
        c = float(a @ b)
        if abs(c) > angle_tolerance:
            angle = math.degrees(math.acos(max(-1.0, min(c, 1.0))))
            raise ValueError(
                f"axis of joint 5 is {angle:.6g} deg from axis {i}, "
                f"{abs(angle - 90.0):.3g} deg from perpendicular (at most {tol_deg:.3g} "
                f"deg); the wrist is not spherical"
            )
    p_HT_check = np.asarray(tip_offset(plant, handles, context), dtype=float)
    reach = math.hypot(*p_HT_check)  # (no overflow to inf on 1e200)
    if not reach <= MAX_TIP_OFFSET * size:
        which = (
            f"arm.tip_offset {list(handles.tip_offset)!r}"
            if handles.tip_offset is not None
            else f"the model's frame {PROBE_FRAME!r}"
        )
        raise ValueError(
            f"{which} is {reach:.3g} m from the hand frame's origin; at most "
            f"{MAX_TIP_OFFSET:g} x the arm's size ({MAX_TIP_OFFSET * size:.3g} m)"
        )

    # Canonical base O: Z along axis 1 (pointed so that axis 2 lies above O, as in
    # the OPW paper), Y along axis 2 at q = 0, origin on axis 1 nearest B's origin.
    z_O = u1 if float(p2 @ u1) >= 0.0 else -u1
    y_O = u2 - (u2 @ z_O) * z_O
    y_O /= np.linalg.norm(y_O)
    x_O = np.cross(y_O, z_O)
    R_BO = np.column_stack([x_O, y_O, z_O])
    p_BO = p1 + float((np.zeros(3) - p1) @ z_O) * z_O

    def in_O(p):
        return R_BO.T @ (p - p_BO)

    signs = [1.0 if u1 @ z_O > 0 else -1.0, 1.0, 1.0 if u3 @ u2 > 0 else -1.0, 1.0, 1.0, 1.0]
    shoulder = in_O(p2)
    a1, _, c1 = shoulder
    elbow = in_O(p3)
    W_O = in_O(W)
    d = elbow - shoulder
    c2 = math.hypot(d[0], d[2])
    if c2 <= gap_tolerance:
        raise ValueError(
            f"axes of joints 2 and 3 are {c2 * 1000:.3g} mm apart (upper arm of zero "
            f"length); the arm is not ortho-parallel"
        )
    theta2_0 = math.atan2(d[0], d[2])
    u4_O = R_BO.T @ u4
    e = W_O - elbow
    along = e[0] * u4_O[0] + e[2] * u4_O[2]
    signs[3] = -1.0 if along < 0 else 1.0
    z_f = signs[3] * u4_O
    phi_0 = math.atan2(z_f[0], z_f[2])
    theta3_0 = phi_0 - theta2_0
    x_f = np.array([math.cos(phi_0), 0.0, -math.sin(phi_0)])
    a2 = float(e @ x_f)
    c3 = float(e[0] * z_f[0] + e[2] * z_f[2])
    b = float(W_O[1])
    R_f = kin.rot_y(phi_0)
    u5_f = R_f.T @ (R_BO.T @ u5)
    theta4_0 = math.atan2(-u5_f[0], u5_f[1])
    R_4 = R_f @ kin.rot_z(theta4_0)
    u6_4 = R_4.T @ (R_BO.T @ u6)
    signs[5] = -1.0 if u6_4[2] < 0 else 1.0
    theta5_0 = math.atan2(signs[5] * u6_4[0], signs[5] * u6_4[2])
    theta_0 = np.array([0.0, theta2_0, theta3_0, theta4_0, theta5_0, 0.0])
    # theta = sign * q - offset, so at q = 0: offset = -theta_0.
    offsets = [_snap_angle(-float(x)) for x in theta_0]
    lengths = kin.OpwLengths(*(round(float(x), 12) + 0.0 for x in (a1, a2, b, c1, c2, c3)))
    R_BO = _snap(R_BO)
    p_BO = np.round(p_BO, 12) + 0.0

    R_OF0 = kin.hand_rotation(theta_0)
    p_OW0 = kin.wrist_centre_position(theta_0, lengths)
    R_OH = R_BO.T @ X_BH.rotation().matrix()
    p_OH = in_O(X_BH.translation())
    R_FH = _snap(R_OF0.T @ R_OH)
    p_FH = np.round(R_OF0.T @ (p_OH - p_OW0), 12) + 0.0
    p_HT = np.round(tip_offset(plant, handles, context), 12) + 0.0
    arm_kin = kin.ArmKinematics(
        lengths=lengths,
        signs=tuple(signs),
        offsets=tuple(offsets),
        R_BO=R_BO,
        p_BO=p_BO,
        R_FH=R_FH,
        p_FH=p_FH,
        p_HT=p_HT,
    )
    position, rotation = _check_fit(plant, handles, arm_kin, size, seed)
    if max(position / size, rotation) > EXACT_FIT:
        note(
            f"the fitted kinematics differ from the model's by up to {position:.2g} m and "
            f"{rotation:.2g} rad (its joint axes are within the class tolerances, not "
            f"exactly in the class); the method runs on the fitted kinematics"
        )
    return dataclasses.replace(
        arm_kin, residual=FitResidual(position_m=position, rotation_rad=rotation, arm_size_m=size)
    )


def _snap_angle(x):
    """``x`` (rad), or the multiple of pi / 2 within 1e-12 of it (model round-off)."""
    k = round(x / (math.pi / 2))
    return k * (math.pi / 2) + 0.0 if abs(x - k * math.pi / 2) < 1e-12 else x


def _snap(R):
    """Entries within 1e-12 of 0 or +-1 made exact (model round-off)."""
    R = np.array(R, dtype=float)
    for v in (0.0, 1.0, -1.0):
        R[np.abs(R - v) < 1e-12] = v
    return R + 0.0


def _closest_point(pa, ua, pb, ub):
    """(midpoint of the closest points of two lines, their distance)."""
    w = pa - pb
    a, b, c = ua @ ua, ua @ ub, ub @ ub
    d, e = ua @ w, ub @ w
    den = a * c - b * b
    if den < 1e-15:  # parallel lines
        return pa, _line_distance(pa, pb, ub)
    s = (b * e - c * d) / den
    t = (a * e - b * d) / den
    ca, cb = pa + s * ua, pb + t * ub
    return 0.5 * (ca + cb), float(np.linalg.norm(ca - cb))


def _line_distance(x, p, u):
    r = x - p
    return float(np.linalg.norm(r - (r @ u) * u))


def _check_fit(plant, handles, arm_kin, size, seed):
    """The worst (position m, rotation rad) difference of ``arm_kin``'s hand pose from
    the plant's at many poses; a ValueError beyond ``FIT_RESIDUAL_TOLERANCE``."""
    lower, upper, _ = joint_limits(plant, handles)
    lo = np.where(np.isfinite(lower), lower, -math.pi)
    hi = np.where(np.isfinite(upper), upper, math.pi)
    rng = np.random.default_rng(seed)
    poses = [np.zeros(6)] + [rng.uniform(lo, hi) for _ in range(FIT_CHECK_POSES)]
    context = plant.CreateDefaultContext()
    worst_p, worst_R, worst, worst_q = 0.0, 0.0, -1.0, None
    for q in poses:
        plant.SetPositions(context, arm_positions_to_plant(plant, handles, q))
        X = plant.CalcRelativeTransform(context, handles.base_frame, handles.hand_frame)
        R, p = arm_kin.hand_pose(q)
        dp = float(np.linalg.norm(p - X.translation()))
        dR = float(np.linalg.norm(R - X.rotation().matrix()))
        worst_p, worst_R = max(worst_p, dp), max(worst_R, dR)
        if not max(dp / size, dR) <= worst:  # (a NaN counts as the worst)
            worst, worst_q = max(dp / size, dR), q
    if not max(worst_p / size, worst_R) <= FIT_RESIDUAL_TOLERANCE:
        q_deg = np.round(np.degrees(worst_q), 1).tolist()
        raise ValueError(
            f"the arm's kinematics fitted from its joint axes differ from the plant's by "
            f"{worst_p * 1000:.3g} mm / {worst_R:.3g} rad at q = {q_deg} deg (at most "
            f"{FIT_RESIDUAL_TOLERANCE * size * 1000:.3g} mm / {FIT_RESIDUAL_TOLERANCE:g} "
            f"rad); the arm is not ortho-parallel with a spherical wrist"
        )
    return worst_p, worst_R
