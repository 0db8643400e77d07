"""What the library made of a model: joints, frames, OPW parameters, limits, a singular crossing.

:func:`report_arm` takes a finalized plant whose arm was found
(:func:`wristdrake.arms.model.add_arm` / :func:`~wristdrake.arms.model.find_arm`) and fitted
(:func:`wristdrake.arms.fit.fit_arm_kinematics`) and returns an :class:`ArmReport`:

- the six joints (base to hand) and the base and hand frames;
- the OPW parameters in the convention of ROS-Industrial's ``opw_kinematics``
  parameter files (:class:`OpwParameters`): lengths a1, a2, b, c1, c2, c3, c4 (m),
  joint offsets and sign corrections with theta_opw = sign_correction * q - offset,
  where theta_opw are the angles of opw_kinematics' forward kinematics (the arm
  straight up at zero, in the model's base frame, the flange frame c4 along axis 6
  from the wrist centre);
- the two fixed transforms that opw_kinematics does not carry (identity on a model
  whose base frame has Z along axis 1 and its origin on it, and whose hand frame is
  the flange frame): the opw base frame in the model's base frame, and the hand
  frame in opw's flange frame;
- the residual: the largest hand position and orientation difference between the
  kinematics of the reported numbers and Drake's, over the fit's check poses;
- the joint limits (deg) and rate limits (deg/s) in force;
- a pose at the wrist singularity (canonical theta5 = 0) away from the other limits,
  and a hand-frame twist that carries the hand through the singularity from there:
  a rotation about the wrist's lost axis (perpendicular to axes 4 and 5), which no
  joint rates produce at that pose (the paper's basic maneuver on this arm).
  :func:`starter_scenario` writes both as a scenario that ``wristdrake simulate``
  runs as it is.

The opw angles differ from the library's canonical angles
(:class:`wristdrake.arms.kinematics.ArmKinematics`) by at most three exact
equivalences of the OPW forward kinematics, applied here so that the numbers read
as published ones do: the base rotation about axis 1 goes into offset 1; a
negative a1 (the arm reaching along -X at theta1 = 0) is turned by 180 deg about
axis 1 (a1, a2, b and the signs of joints 2 and 3 change sign, offsets 1 and 4
move by 180 deg); of the two equal Z-Y-Z wrists the one with offset 4 nearest 0
is taken (sign 5 and offsets 5 and 6 follow); a hand frame whose Z axis is axis 6
has its turn about it in offset 6.
"""

import dataclasses
import math

import numpy as np

from wristdrake.arms import fit
from wristdrake.arms import kinematics as kin
from wristdrake.arms import model as arm
from wristdrake.control import config as params
from wristdrake.scenarios import catalog as examples_index
from wristdrake.scenarios import scenario as scen
from wristdrake.station import station

# Angles and lengths closer than this to an exact value are that value (the fit snaps
# at 1e-12; the report prints what a parameter file would hold).
_SNAP = 1e-9
# Command of the singular crossing: at most this hand rotation rate (rad/s) ...
CROSSING_RATE = 0.5
# ... and at most this fraction of the slowest joint's rate limit.
CROSSING_RATE_FRACTION = 0.5
# The crossing twist's axis turns this far (rad) from the lost axis, about axis 4, when
# joint 5's farther limit is the negative one: the coordinated movement's two quarter
# turns tie, and a tie goes to joint 5 moving positive (resolved_rate.
# coordination_target); with it the negative one is the shorter turn.
TILT_TIE_BREAK = math.radians(10.0)
# The singular pose keeps joints 1-3 this far inside their limits (rad) ...
ARM_MARGIN = math.radians(10.0)
# ... and joints 4 and 6 this far beyond the coordinated movement's quarter turn.
WRIST_ROOM = math.radians(90.0 + 15.0)
# The crossing's motion keeps the wrist-centre Jacobian's smallest singular value this
# many times the elbow filter's threshold (the filter leaves the path below it) ...
CROSSING_ARM_CLEARANCE = 2.0
# ... and, where the arm would stop before joint 5's limit, ends this far before that
# turn of the hand (rad) ...
CROSSING_ARM_MARGIN = math.radians(5.0)
# ... which must leave at least this much tilt out of the singularity (rad).
CROSSING_MIN_TILT = math.radians(10.0)
# The walk along the crossing checks the arm every this much turn of the hand (rad).
CROSSING_STEP = math.radians(1.0)


@dataclasses.dataclass(frozen=True)
class OpwParameters:
    """One ``opw_kinematics`` parameter set (lengths in m, offsets in rad).

    opw_kinematics' forward kinematics (``opw_kinematics_impl.h``) takes
    theta = q * sign_corrections - offsets and puts the flange frame at
    p = c + c4 R_0e z, R_0e = Rz(theta1) Ry(theta2 + theta3) Rz(theta4) Ry(theta5)
    Rz(theta6), c the wrist centre of :func:`wristdrake.arms.kinematics.wrist_centre_position`.
    """

    a1: float
    a2: float
    b: float
    c1: float
    c2: float
    c3: float
    c4: float
    offsets: tuple
    sign_corrections: tuple

    @property
    def lengths(self):
        """The six lengths as :class:`wristdrake.arms.kinematics.OpwLengths` (c4 aside)."""
        return kin.OpwLengths(self.a1, self.a2, self.b, self.c1, self.c2, self.c3)

    def theta(self, q):
        """theta_opw = sign_correction * q - offset (rad)."""
        return np.asarray(self.sign_corrections, float) * np.asarray(q, float) - np.asarray(
            self.offsets, float
        )

    def flange_pose(self, q):
        """(R, p): opw_kinematics' flange frame in its base frame at joint angles ``q``."""
        theta = self.theta(q)
        R = kin.hand_rotation(theta)
        return R, kin.wrist_centre_position(theta, self.lengths) + self.c4 * R[:, 2]


@dataclasses.dataclass(frozen=True)
class ArmReport:
    """What the library made of a model (:func:`report_arm`); SI units, radians.

    Attributes:
        joints: the six joint names, base to hand.
        base_frame, hand_frame: the frames' names.
        opw: :class:`OpwParameters`.
        X_B_opw: (R, p) opw's base frame in the model's base frame.
        X_flange_H: (R, p) the hand frame in opw's flange frame.
        residual_position: largest hand position difference, reported numbers vs
            Drake (m), over ``residual_poses`` poses.
        residual_orientation: largest hand orientation difference (rad, the angle of
            R_drake^T R_opw).
        residual_poses: how many poses were compared (q = 0 and the fit's random ones).
        lower, upper: joint position limits in force (rad; inf where the model has none).
        rate_limits: joint rate limits in force (rad/s).
        singular_pose: joint angles at the wrist singularity (rad, model convention).
        crossing_twist: hand twist [w; v] in hand axes (rad/s, m/s).
        crossing_duration: how long the starter scenario runs (s): the coordinated
            movement's quarter turn and a tilt to joint 5's limit.
        crossing_joint5_limits: ``None``, or (lower, upper) of joint 5 (rad) narrowed
            to where the arm's workspace ends the tilt before joint 5's own limit
            (:func:`crossing_twist`); the starter scenario sets them.
    """

    joints: tuple
    base_frame: str
    hand_frame: str
    opw: OpwParameters
    X_B_opw: tuple
    X_flange_H: tuple
    residual_position: float
    residual_orientation: float
    residual_poses: int
    lower: np.ndarray
    upper: np.ndarray
    rate_limits: np.ndarray
    singular_pose: np.ndarray
    crossing_twist: np.ndarray
    crossing_duration: float
    crossing_joint5_limits: tuple = None

    @property
    def opw_exact(self):
        """True when the opw parameters alone give the hand pose in the model's base
        frame (both fixed transforms are the identity)."""
        return _is_identity(self.X_B_opw) and _is_identity(self.X_flange_H)

    def to_dict(self):
        """The JSON interface of ``wristdrake arm --json`` (keys in docs/arms.md)."""
        o = self.opw
        return {
            "joints": list(self.joints),
            "base_frame": self.base_frame,
            "hand_frame": self.hand_frame,
            "opw": {k: _num(getattr(o, k)) for k in ("a1", "a2", "b", "c1", "c2", "c3", "c4")},
            "offsets_deg": [_num(math.degrees(x)) for x in o.offsets],
            "sign_corrections": [int(s) for s in o.sign_corrections],
            "opw_exact": self.opw_exact,
            "opw_base_in_base": _pose_dict(self.X_B_opw),
            "hand_in_opw_flange": _pose_dict(self.X_flange_H),
            "residual": {
                "position_m": float(self.residual_position),
                "orientation_rad": float(self.residual_orientation),
                "poses": int(self.residual_poses),
            },
            "limits": {
                "lower_deg": [_deg_or_none(x) for x in self.lower],
                "upper_deg": [_deg_or_none(x) for x in self.upper],
                "rate_deg_s": [_deg_or_none(x) for x in self.rate_limits],
            },
            "singular_pose_deg": [_num(math.degrees(x), 12) for x in self.singular_pose],
            "crossing_twist": [_num(x, 9) for x in self.crossing_twist],
            "crossing_duration_s": float(self.crossing_duration),
            "crossing_joint5_limits_deg": (
                None
                if self.crossing_joint5_limits is None
                else [_num(math.degrees(x), 6) for x in self.crossing_joint5_limits]
            ),
        }


def _num(x, digits=9):
    return round(float(x), digits) + 0.0


def _deg_or_none(x):
    return _num(math.degrees(x), 6) if math.isfinite(x) else None


def _is_identity(X, tol=1e-9):
    R, p = X
    return bool(np.max(np.abs(R - np.eye(3))) < tol and np.max(np.abs(p)) < tol)


def _pose_dict(X):
    """{xyz (m), rpy_deg}: the URDF ``<origin>`` of a fixed transform."""
    from pydrake.math import RollPitchYaw, RotationMatrix

    R, p = X
    rpy = RollPitchYaw(RotationMatrix(np.asarray(R))).vector()
    return {"xyz": [_num(x) for x in p], "rpy_deg": [_num(math.degrees(a)) for a in rpy]}


def _wrap(angle):
    """``angle`` in (-pi, pi], snapped to a multiple of pi/2 within _SNAP."""
    a = math.remainder(angle, 2.0 * math.pi)
    if a <= -math.pi + _SNAP:
        a += 2.0 * math.pi
    k = round(a / (math.pi / 2))
    return k * (math.pi / 2) + 0.0 if abs(a - k * math.pi / 2) < _SNAP else a


def _snap_matrix(R):
    R = np.array(R, dtype=float)
    for v in (0.0, 1.0, -1.0):
        R[np.abs(R - v) < _SNAP] = v
    return R + 0.0


def opw_parameters(kinematics):
    """The :class:`OpwParameters` of a fitted arm and the two transforms opw does not carry.

    Args:
        kinematics: the :class:`wristdrake.arms.kinematics.ArmKinematics` of the arm
            (:func:`wristdrake.arms.fit.fit_arm_kinematics`).

    Returns:
        (:class:`OpwParameters`, X_B_opw, X_flange_H), each X an (R, p) pair.
    """
    k = kinematics
    L = k.lengths
    a1, a2, b, c1, c2, c3 = L.a1, L.a2, L.b, L.c1, L.c2, L.c3
    signs = list(k.signs)
    offsets = list(k.offsets)
    R_BO, p_BO = np.array(k.R_BO), np.array(k.p_BO)
    # Base: a canonical base turned about the model's own Z (axis 1) with its origin at
    # the model's base origin is the model's base frame, theta1 shifted by that turn.
    if abs(R_BO[2, 2] - 1.0) < _SNAP and np.max(np.abs(p_BO)) < _SNAP:
        alpha = math.atan2(R_BO[1, 0], R_BO[0, 0])
        offsets[0] -= alpha
        X_B_opw = (np.eye(3), np.zeros(3))
    else:
        X_B_opw = (R_BO, p_BO)
    # The arm reaching along -X: turn theta1 by 180 deg (a1, a2, b, theta2, theta3 flip).
    if a1 < -_SNAP or (abs(a1) <= _SNAP and (a2 > _SNAP or (abs(a2) <= _SNAP and b < -_SNAP))):
        a1, a2, b = -a1, -a2, -b
        offsets[0] -= math.pi
        for i in (1, 2):
            signs[i], offsets[i] = -signs[i], -offsets[i]
        offsets[3] += math.pi
    # The Z-Y-Z wrist's twin: Rz(t4) Ry(t5) Rz(t6) = Rz(t4 + pi) Ry(-t5) Rz(t6 - pi).
    if abs(_wrap(offsets[3] - math.pi)) < abs(_wrap(offsets[3])) - _SNAP:
        offsets[3] -= math.pi
        signs[4], offsets[4] = -signs[4], -offsets[4]
        offsets[5] += math.pi
    R_FH, p_FH = np.array(k.R_FH), np.array(k.p_FH)
    c4 = float(p_FH[2])
    # A hand frame whose Z is axis 6: its turn about Z is joint 6's zero.
    gamma = 0.0
    if abs(R_FH[2, 2] - 1.0) < _SNAP:
        gamma = math.atan2(R_FH[1, 0], R_FH[0, 0])
        offsets[5] -= gamma
    Rz_t = kin.rot_z(gamma).T
    R_EH = _snap_matrix(Rz_t @ R_FH)
    p_EH = Rz_t @ p_FH - np.array([0.0, 0.0, c4])
    p_EH = np.where(np.abs(p_EH) < _SNAP, 0.0, p_EH) + 0.0
    opw = OpwParameters(
        *(_num(x, 12) for x in (a1, a2, b, c1, c2, c3, c4)),
        offsets=tuple(_wrap(o) for o in offsets),
        sign_corrections=tuple(int(round(s)) for s in signs),
    )
    return opw, X_B_opw, (R_EH, p_EH)


def opw_arm_kinematics(opw, X_B_opw, X_flange_H, p_HT=(0.0, 0.0, 0.0)):
    """An :class:`wristdrake.arms.kinematics.ArmKinematics` built from reported numbers only."""
    R_EH, p_EH = X_flange_H
    return kin.ArmKinematics(
        lengths=opw.lengths,
        signs=tuple(float(s) for s in opw.sign_corrections),
        offsets=tuple(opw.offsets),
        R_BO=X_B_opw[0],
        p_BO=X_B_opw[1],
        R_FH=R_EH,
        p_FH=np.array([0.0, 0.0, opw.c4]) + np.asarray(p_EH),
        p_HT=np.asarray(p_HT, dtype=float),
    )


def residual(plant, handles, kinematics, *, seed=0):
    """(position m, orientation rad, poses): the largest difference between the hand
    pose of ``kinematics`` and Drake's, at q = 0 and at ``fit.FIT_CHECK_POSES`` random
    poses within the joint limits (the fit's own check poses, ``seed`` as the fit's)."""
    lower, upper, _ = arm.joint_limits(plant, handles)
    lo = np.where(np.isfinite(lower), lower, -math.pi)
    hi = np.where(np.isfinite(upper), upper, math.pi)
    rng = np.random.default_rng(seed)
    poses = [np.zeros(6)] + [rng.uniform(lo, hi) for _ in range(fit.FIT_CHECK_POSES)]
    context = plant.CreateDefaultContext()
    dp_max = dR_max = 0.0
    for q in poses:
        plant.SetPositions(context, arm.arm_positions_to_plant(plant, handles, q))
        X = plant.CalcRelativeTransform(context, handles.base_frame, handles.hand_frame)
        R, p = kinematics.hand_pose(q)
        dp_max = max(dp_max, float(np.linalg.norm(p - X.translation())))
        # |R_a - R_b| (Frobenius) = 2 sqrt(2) sin(angle / 2): exact for small angles.
        chord = float(np.linalg.norm(R - X.rotation().matrix())) / (2.0 * math.sqrt(2.0))
        dR_max = max(dR_max, 2.0 * math.asin(min(1.0, chord)))
    return dp_max, dR_max, len(poses)


def _within(angle, lo, hi):
    """(angle + 2 pi k, its margin to [lo, hi]) for the whole turn k that leaves the most
    margin: canonical limits are not wrapped (a joint 2 offset by 180 deg has canonical
    limits like [-311, -72] deg, which hold the forward lean 49-90 deg as 49-90 - 360)."""
    best = None
    for turns in range(-2, 3):
        a = angle + 2.0 * math.pi * turns
        m = min(a - lo, hi - a)
        if best is None or m > best[1]:
            best = (a, m)
    return best


def _wrist_turn_room(zero, lo, hi):
    """(theta4, theta6) of the singular pose: each at its model zero where that leaves
    ``WRIST_ROOM`` both ways, else as near as the limits allow with ``WRIST_ROOM`` (or
    all there is) on the side of one counter-rotation (joint 4 by +d, joint 6 by -d:
    at theta5 = 0 the hand turns by theta4 + theta6), the d that leaves more of it.

    Centred in a range under 2 ``WRIST_ROOM`` (joint 4 within [-116.6, 34.2] deg,
    151 deg), neither way had the quarter turn and the starter never left the
    singularity."""

    def place(i, room_up):
        r = hi[i] - lo[i]
        up = min(WRIST_ROOM, r) if room_up else min(WRIST_ROOM, r - min(WRIST_ROOM, r))
        down = min(WRIST_ROOM, r - up)
        return min(max(zero[i], lo[i] + down), hi[i] - up), up if room_up else down

    best = None
    # Of equal rooms, the counter-rotation that tilts joint 5 towards its farther limit
    # (joint 4 up, joint 6 down: joint 5 negative; see crossing_twist).
    for d in (1, -1) if -lo[4] > hi[4] else (-1, 1):
        t4, room4 = place(3, d > 0)
        t6, room6 = place(5, d < 0)
        if best is None or min(room4, room6) > best[0] + 1e-12:
            best = (min(room4, room6), t4, t6)
    return best[1], best[2]


def singular_pose(kinematics, lower, upper):
    """Joint angles (rad, model convention) at the wrist singularity, away from the limits.

    Canonical theta5 = 0; joints 1, 4 and 6 at their model zero where that leaves
    room (joints 4 and 6 a quarter turn and a margin each way, for the coordinated
    movement), else as near as the limits allow (joints 4 and 6 with the quarter turn
    and margin on the side of one counter-rotation, :func:`_wrist_turn_room`); joints
    2 and 3 with the upper arm leaning forward and the forearm near horizontal, the
    elbow bent and the wrist centre off axis 1 (clear of the elbow and shoulder
    singularities), inside their limits by ``ARM_MARGIN``.

    Raises:
        ValueError: joint 5's limits exclude the singularity.
    """
    k = kinematics
    lo, hi = k.canonical_limits(
        np.where(np.isfinite(lower), lower, -math.pi), np.where(np.isfinite(upper), upper, math.pi)
    )
    if not lo[4] < 0.0 < hi[4]:
        q5 = k.joints(np.zeros(6))[4]
        raise ValueError(
            f"joint 5's limits [{math.degrees(min(lower[4], upper[4])):g}, "
            f"{math.degrees(max(lower[4], upper[4])):g}] deg exclude the wrist singularity "
            f"(joint 5 at {math.degrees(q5):g} deg)"
        )
    zero = k.canonical(np.zeros(6))  # the model's q = 0 in canonical angles
    theta = np.zeros(6)
    m = min(ARM_MARGIN, 0.5 * (hi[0] - lo[0]))
    theta[0] = min(max(zero[0], lo[0] + m), hi[0] - m)
    theta[3], theta[5] = _wrist_turn_room(zero, lo, hi)
    L = k.lengths
    reach_scale = L.c2 + L.forearm[0]
    _, psi3 = L.forearm
    best, best_score = None, None
    for g2 in np.radians(np.arange(-90.0, 90.5, 2.5)):
        t2, m2 = _within(g2, lo[1], hi[1])
        for g3 in np.radians(np.arange(-180.0, 180.5, 2.5)):
            t3, m3 = _within(g3, lo[2], hi[2])
            margin = min(m2, m3)
            if margin < 0:
                continue
            elbow = abs(math.sin(t3 + psi3))
            reach = L.a1 + L.c2 * math.sin(t2) + L.forearm[0] * math.sin(t2 + t3 + psi3)
            clear = min(elbow / 0.5, (reach / reach_scale) / 0.3, margin / ARM_MARGIN, 1.0)
            # Among clear poses: upper arm 20 deg forward, forearm horizontal.
            like = abs(g2 - math.radians(20.0)) + abs(g2 + g3 + psi3 - math.pi / 2)
            score = (clear, -like)
            if best_score is None or score > best_score:
                best, best_score = (t2, t3), score
    if best is None:
        best = (0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2]))
    theta[1], theta[2] = best
    theta[4] = 0.0
    return np.array(k.joints(theta), dtype=float)


def crossing_twist(kinematics, q_singular, rate_limits, lower=None, upper=None):
    """(twist [w; v] in hand axes, duration s, joint5_limits): through the singularity from
    ``q_singular``.

    The hand turns about the wrist's lost axis at ``q_singular``: the canonical
    wrist frame's Rz(-theta6) X, perpendicular to axis 5 and to the common line of
    axes 4 and 6, expressed in the hand frame through the fitted R_FH; the hand
    origin stays still (v = 0). The rate is ``CROSSING_RATE``, at most
    ``CROSSING_RATE_FRACTION`` of the slowest joint's rate limit. The duration
    covers the coordinated movement's quarter turn of joints 4 and 6 at their rate
    limits and a tilt to the farther of joint 5's limits (``limit_aware`` stops the
    command on the path there).

    The motion is checked with the fitted kinematics before it is proposed
    (:func:`crossing_walk`): the hand's rotation about its still origin moves the wrist
    centre, and on an arm that is small against its hand frame's distance from the
    wrist the arm would reach its elbow or shoulder singularity (or beyond its reach,
    or a limit of joints 1-3) before joint 5 reaches its limit. The turn is taken the
    way (+ or -) that goes farther; the rate is lowered so that joints 1-3 and 5 stay
    within ``CROSSING_RATE_FRACTION`` of their rate limits; where the arm would stop
    first, the twist is commanded only up to ``CROSSING_ARM_MARGIN`` before that point
    and the returned ``joint5_limits`` (model convention, rad; ``None`` otherwise)
    bring joint 5's limit on that side to the tilt there, so that ``limit_aware`` stops
    the command on the path before the arm leaves it.
    """
    k = kinematics
    theta = k.canonical(q_singular)
    rates = np.asarray(rate_limits, dtype=float)
    w = min(CROSSING_RATE, CROSSING_RATE_FRACTION * float(np.min(rates)))
    if lower is None or upper is None:
        lower, upper = np.full(6, -math.pi), np.full(6, math.pi)
    lo, hi = k.canonical_limits(
        np.where(np.isfinite(lower), lower, -math.pi),
        np.where(np.isfinite(upper), upper, math.pi),
    )
    # The two tied quarter turns go to joint 5 positive (resolved_rate.
    # coordination_target); when its farther limit is the negative one, the axis turns
    # by TILT_TIE_BREAK about axis 4 so that the negative tilt is the shorter turn
    # (either sign of the turn: sign * Rz(-theta6 - sign * off) X).
    off = TILT_TIE_BREAK if -lo[4] > hi[4] else 0.0

    def axis(sign):
        return sign * (kin.rot_z(-theta[5] - sign * off) @ np.array([1.0, 0.0, 0.0]))

    tilt = max(abs(lo[4]), abs(hi[4]))
    turn = (math.pi / 2) / min(rates[3], rates[5])
    # Walked to twice the tilt: with the hand's origin off the wrist centre joints 1-3
    # turn the forearm too, and joint 5 may need more turn of the hand than its tilt.
    phi_max = w * (turn + 2.0 * tilt / w + 0.5) + math.radians(5.0)
    walks = [(sign,) + crossing_walk(k, theta, axis(sign), lo, hi, phi_max) for sign in (1, -1)]
    # Farther first; a way that ends at joint 5's limit (or clear to the end) before one
    # the arm stops.
    sign, phi_stop, blocked_by_arm, slopes, _ = max(walks, key=lambda x: (not x[2], x[1]))
    joint5 = None
    if not blocked_by_arm and phi_stop < phi_max:
        tilt = max(tilt, phi_stop)  # the hand's turn at which joint 5 reaches its limit
    if blocked_by_arm:
        phi_end = phi_stop - CROSSING_ARM_MARGIN
        if phi_end < CROSSING_MIN_TILT:
            raise ValueError(
                f"the hand cannot turn {math.degrees(CROSSING_MIN_TILT):g} deg about the "
                f"wrist's lost axis from the singular pose within the arm's workspace (its "
                f"elbow or shoulder singularity or a limit of joints 1-3 after "
                f"{math.degrees(phi_stop):.3g} deg either way)"
            )
        # The motion commanded: up to phi_end, where joint 5's limit is brought (both
        # ways: the coordinated movement may take the twin wrist, theta5 negated) so that
        # limit_aware stops the command on the path there.
        _, _, slopes, t5 = crossing_walk(k, theta, axis(sign), lo, hi, phi_end)
        lo5, hi5 = max(lo[4], -abs(t5)), min(hi[4], abs(t5))
        joint5 = tuple(sorted(float(k.joints(np.r_[0, 0, 0, 0, x, 0])[4]) for x in (lo5, hi5)))
        tilt = max(phi_end, abs(t5))
    for i in (0, 1, 2, 4):  # |d theta / dt| = |d q / dt|: the signs are +-1
        if slopes[i] > 0:
            w = min(w, CROSSING_RATE_FRACTION * float(rates[i]) / slopes[i])
    w_H = k.R_FH.T @ (w * axis(sign))
    twist = np.concatenate([w_H, np.zeros(3)])
    twist[np.abs(twist) < 1e-9] = 0.0  # round-off of the fit (rad/s)
    slack = 0.5 if joint5 is None else 1.0
    duration = math.ceil((turn + tilt / w + slack) * 4.0) / 4.0
    return twist + 0.0, duration, joint5


def crossing_walk(kinematics, theta, axis_F, lo, hi, phi_max, step=CROSSING_STEP):
    """Walk the crossing's ideal motion with the fitted kinematics (closed-form IK).

    The hand frame turns by phi about ``axis_F`` (a unit vector, canonical wrist
    frame axes at the start) with its origin still, from canonical angles ``theta``;
    joints 1-3 follow the solution that continues the previous one.

    Args:
        kinematics: :class:`wristdrake.arms.kinematics.ArmKinematics`.
        theta: canonical start angles (rad).
        axis_F: the turn's unit axis in the start's wrist frame.
        lo, hi: canonical limits (rad).
        phi_max: how far to walk (rad).

    Returns:
        (phi, blocked_by_arm, slopes, theta5): how far the walk went (rad); True when it
        stopped because joints 1-3 had no continuing solution within their limits or
        the wrist-centre Jacobian's smallest singular value fell below
        ``CROSSING_ARM_CLEARANCE`` times the elbow filter's threshold (False: it
        reached ``phi_max`` or joint 5's limit); the largest |d theta_i / d phi| of
        each joint seen on the way (joints 4 and 6: 0, the coordinated movement
        turns them); canonical theta5 there (rad).
    """
    k = kinematics
    L = k.lengths
    threshold = CROSSING_ARM_CLEARANCE * params.ControllerConfig.arm_singular_threshold
    threshold *= L.length_scale
    R0 = kin.hand_rotation(theta)
    p_OH = kin.wrist_centre_position(theta, L) + R0 @ np.asarray(k.p_FH, float)
    wide = np.array([lo[0], lo[1], lo[2], -4 * math.pi, -math.pi, -4 * math.pi])
    wide_hi = np.array([hi[0], hi[1], hi[2], 4 * math.pi, math.pi, 4 * math.pi])
    prev = np.asarray(theta, dtype=float)
    slopes = np.zeros(6)
    phi = 0.0
    n = int(math.ceil(phi_max / step - 1e-6))  # no sliver of a last step (its slope)
    for i in range(1, n + 1):
        a = min(i * step, phi_max)
        R = R0 @ _axis_rotation(axis_F, a)
        p_OW = p_OH - R @ np.asarray(k.p_FH, float)
        sols = kin.inverse_kinematics(R, p_OW, wide, wide_hi, 1e-9, L)
        near = [s for s in sols if np.max(np.abs(s[:3] - prev[:3])) < 10.0 * step + 1e-9]
        if not near:
            return phi, True, slopes, prev[4]
        best = min(near, key=lambda s: float(np.sum(np.abs(s[:3] - prev[:3]))))
        if np.linalg.svd(kin.wrist_centre_jacobian(best, L), compute_uv=False)[-1] < threshold:
            return phi, True, slopes, prev[4]
        t5 = [s[4] for s in near if np.max(np.abs(s[:3] - best[:3])) < 1e-9]
        t5 = min(t5, key=lambda x: abs(x - prev[4]))
        if not lo[4] - 1e-9 <= t5 <= hi[4] + 1e-9:
            return phi, False, slopes, prev[4]
        d = np.abs(np.r_[best[:3] - prev[:3], 0.0, t5 - prev[4], 0.0]) / (a - phi)
        slopes = np.maximum(slopes, d)
        prev = np.r_[best[:3], 0.0, t5, 0.0]
        phi = a
    return phi, False, slopes, prev[4]


def _axis_rotation(axis, angle):
    """The rotation by ``angle`` (rad) about the unit ``axis`` (Rodrigues)."""
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


def report_arm(plant, handles, kinematics=None, *, lower=None, upper=None, rate_limits=None):
    """The :class:`ArmReport` of the arm ``handles`` in the finalized ``plant``.

    Args:
        plant: a finalized MultibodyPlant holding the arm.
        handles: :class:`wristdrake.arms.model.ArmHandles`.
        kinematics: the arm's fitted kinematics (default: fitted here).
        lower, upper, rate_limits: the limits in force (rad, rad/s; default: the model's).

    Raises:
        ValueError: the arm is outside the class, or joint 5's limits exclude its
            singularity, or a rate limit is not positive (named in the message).
    """
    k = kinematics if kinematics is not None else fit.fit_arm_kinematics(plant, handles)
    m_lower, m_upper, m_rates = arm.joint_limits(plant, handles)
    lower = np.array(m_lower if lower is None else lower, dtype=float)
    upper = np.array(m_upper if upper is None else upper, dtype=float)
    rates = np.array(m_rates if rate_limits is None else rate_limits, dtype=float)
    for i, j in enumerate(handles.joints):
        if not (math.isfinite(rates[i]) and rates[i] > 0):
            raise ValueError(
                f"joint {i + 1} ({j.name()}) has no velocity limit ({float(rates[i])!r} rad/s); "
                f"give controller.rate_limits"
            )
    opw, X_B_opw, X_flange_H = opw_parameters(k)
    dp, dR, n = residual(plant, handles, opw_arm_kinematics(opw, X_B_opw, X_flange_H))
    q_s = singular_pose(k, lower, upper)
    twist, duration, joint5 = crossing_twist(k, q_s, rates, lower, upper)
    return ArmReport(
        joints=tuple(j.name() for j in handles.joints),
        base_frame=handles.base_frame.name(),
        hand_frame=handles.hand_frame.name(),
        opw=opw,
        X_B_opw=X_B_opw,
        X_flange_H=X_flange_H,
        residual_position=dp,
        residual_orientation=dR,
        residual_poses=n,
        lower=lower,
        upper=upper,
        rate_limits=rates,
        singular_pose=q_s,
        crossing_twist=twist,
        crossing_duration=duration,
        crossing_joint5_limits=joint5,
    )


def report_scenario(scenario):
    """The :class:`ArmReport` of a scenario's arm, with the scenario's limit overrides.

    The model goes through the same loading as every run
    (:func:`wristdrake.station.station.load_arm`).

    Raises:
        ScenarioError: the model does not load or fit (named in the message).
    """
    plant, handles, k = station.load_arm(scenario)
    m_lower, m_upper, m_rates = arm.joint_limits(plant, handles)
    lower, upper = scen.apply_limit_overrides(scenario, m_lower, m_upper)
    rates = scenario.controller.rate_limits or m_rates
    try:
        return report_arm(plant, handles, k, lower=lower, upper=upper, rate_limits=rates)
    except ValueError as e:
        raise scen.ScenarioError(f"model: {e}") from None


def starter_scenario(report, scenario, *, folder=None):
    """The YAML text of a scenario that crosses the singularity of ``report``'s arm.

    Args:
        report: the :class:`ArmReport` of ``scenario``'s arm.
        scenario: the :class:`wristdrake.scenarios.scenario.Scenario` the report came from (its
            model, arm block, limit overrides and controller rate limits are kept).
        folder: the folder the file will be written to (a model file path is written
            relative to it; default: absolute).
    """
    import os

    import yaml

    model = scenario.model
    if "://" not in model and folder is not None:
        model = os.path.relpath(os.path.abspath(model), os.path.abspath(folder))
    arm_block = {"hand_frame": report.hand_frame, "base_frame": report.base_frame}
    if scenario.arm.joints is not None:
        arm_block["joints"] = list(scenario.arm.joints)
    if scenario.arm.tip_offset is not None:
        arm_block["tip_offset"] = [float(x) for x in scenario.arm.tip_offset]
    controller = {"method": "coordinated", "limit_aware": True}
    if scenario.controller.rate_limits is not None:
        controller["rate_limits"] = [float(x) for x in scenario.controller.rate_limits]
    data = {
        "name": f"{_model_name(scenario.model)} singular crossing, coordinated",
        "model": model,
    }
    if scenario.packages:  # written as the model is: relative to the file's folder
        data["packages"] = [
            os.path.relpath(os.path.abspath(p), os.path.abspath(folder)) if folder else p
            for p in scenario.packages
        ]
    if scenario.model_args:
        data["model_args"] = dict(scenario.model_args)
    data |= {
        "arm": arm_block,
        "duration": report.crossing_duration,
        "initial_positions_deg": [_num(math.degrees(x), 12) for x in report.singular_pose],
        "controller": controller,
        "command": [{"start": 0.0, "twist": [_num(x, 9) for x in report.crossing_twist]}],
    }

    limits = {int(k): [float(v) for v in lim] for k, lim in scenario.position_limits_deg.items()}
    if report.crossing_joint5_limits is not None:
        limits[5] = [_num(math.degrees(x), 6) for x in report.crossing_joint5_limits]
    if limits:
        data["position_limits_deg"] = dict(sorted(limits.items()))
    header = (
        "# Starter scenario written by `wristdrake arm`: the arm at its wrist singularity\n"
        "# (joint 5 at canonical theta5 = 0), commanded to turn the hand about the wrist's\n"
        "# lost axis (no joint rates give that rotation at this pose). The coordinated\n"
        "# movement turns joints 4 and 6 a quarter turn with the hand held still, then\n"
        "# joint 5 tilts it until limit_aware stops the command on the path at a limit.\n"
    )
    return header + yaml.safe_dump(
        data, default_flow_style=None, sort_keys=False, allow_unicode=True, width=100
    )


def crossing_scenario(scenario):
    """The :class:`~wristdrake.scenarios.scenario.Scenario` of :func:`starter_scenario` for the
    arm of ``scenario`` (a model file's path stays absolute)."""
    report = report_scenario(scenario)
    return scen.load_scenario(text=starter_scenario(report, scenario))


def scenario_for(arm_arg, *, folder=None):
    """The scenario a command's arm argument names: a scenario file or shipped scenario
    name (``.yaml``), else a model file (relative to ``folder``, default the working
    directory) or a ``package://`` URL, with the default arm block.

    Raises:
        ValueError: an empty argument, or a scenario that does not load (named).
    """
    import os
    from pathlib import Path

    text = str(arm_arg)
    if not text.strip():
        raise ValueError("the arm is empty; give a model file, a package:// URL or a scenario")
    if text.endswith((".yaml", ".yml")) or (
        "://" not in text and not os.path.exists(text) and text in examples_index.scenario_names()
    ):
        return scen.load_scenario(examples_index.resolve_scenario(text))
    folder = Path.cwd() if folder is None else Path(folder)
    return scen.load_scenario(data={"model": scen.model_from(folder, text)})


def _model_name(model):
    from pathlib import PurePosixPath

    name = PurePosixPath(model.split("://", 1)[-1]).name
    for suffix in (".xacro", ".urdf", ".sdf"):
        if name.endswith(suffix):
            name = name[: -len(suffix)]
    return name or "arm"


def format_text(report, *, model=None):
    """The human-readable report ``wristdrake arm`` prints."""
    o = report.opw

    def deg(x):
        return math.degrees(x) + 0.0

    lines = []
    if model is not None:
        lines.append(f"model: {model}")
    lines += [
        f"joints (base to hand): {', '.join(report.joints)}",
        f"base frame: {report.base_frame}   hand frame: {report.hand_frame}",
        "OPW parameters (opw_kinematics convention, theta = sign_correction * q - offset):",
        "  "
        + "  ".join(f"{k} {getattr(o, k):.6g}" for k in ("a1", "a2", "b", "c1", "c2", "c3", "c4"))
        + " (m)",
        "  offsets_deg: " + ", ".join(f"{deg(x):.6g}" for x in o.offsets),
        "  sign_corrections: " + ", ".join(str(int(s)) for s in o.sign_corrections),
    ]
    if report.opw_exact:
        lines.append("  the parameters alone give the hand pose in the base frame")
    else:
        d = report.to_dict()
        if not _is_identity(report.X_B_opw):
            b = d["opw_base_in_base"]
            lines.append(f"  opw base in the base frame: xyz {b['xyz']} m, rpy {b['rpy_deg']} deg")
        if not _is_identity(report.X_flange_H):
            h = d["hand_in_opw_flange"]
            lines.append(
                f"  hand frame in opw's flange frame: xyz {h['xyz']} m, rpy {h['rpy_deg']} deg"
            )
    lines.append(
        f"residual vs Drake: {report.residual_position:.3g} m, "
        f"{report.residual_orientation:.3g} rad ({report.residual_poses} poses)"
    )
    lines.append("limits (deg, deg/s):")
    for i, name in enumerate(report.joints):
        lo, hi, r = report.lower[i], report.upper[i], report.rate_limits[i]
        lines.append(f"  {i + 1} {name}: [{deg(lo):.6g}, {deg(hi):.6g}], {deg(r):.6g}")
    lines.append("singular pose (deg): " + ", ".join(f"{deg(x):.6g}" for x in report.singular_pose))
    lines.append(
        "crossing twist [w (rad/s); v (m/s)] in hand axes: "
        + ", ".join(f"{x + 0.0:.6g}" for x in report.crossing_twist)
        + f" for {report.crossing_duration:g} s"
    )
    if report.crossing_joint5_limits is not None:
        lo5, hi5 = (deg(x) for x in report.crossing_joint5_limits)
        lines.append(
            f"  the arm's workspace ends the tilt before joint 5's limit: the starter scenario "
            f"limits joint 5 to [{lo5:.6g}, {hi5:.6g}] deg"
        )
    return "\n".join(lines)
