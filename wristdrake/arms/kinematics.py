"""Closed-form kinematics of the paper's arm (PAPER.md, appendix eq. A1).

Plain functions of numbers, in SI units (metres, radians). The MultibodyPlant of
``models/arm.sdf`` is checked against these in the tests; the controller uses them
because they are exact and cheap.

Frames (monogram notation): B is the arm's base frame (Z up), H the hand frame
(X6, Y6, Z6, origin at the wrist centre W), T the probe tip, 188 mm along Z6.

Example (zero pose: arm straight up, hand aligned with the base):

>>> import numpy as np
>>> p_BT = probe_tip_position(np.zeros(6))
>>> np.round(p_BT, 3).tolist()
[0.0, 0.152, 1.712]
"""

import dataclasses
import math

import numpy as np

from wristdrake import kernel as fast

L_NO = 0.660  # base to shoulder height (m)
L_SN = 0.152  # shoulder offset along Y1 (m)
L_ES = 0.432  # shoulder to elbow (m)
L_WE = 0.432  # elbow to wrist centre (m)
PROBE_LENGTH = 0.188  # probe along Z6 (m)

NUM_JOINTS = 6


@dataclasses.dataclass(frozen=True)
class OpwLengths:
    """The six lengths of an ortho-parallel arm with a spherical wrist (m).

    Brandstoetter, Angerer and Hofbaur (2014), in their canonical frames: at zero
    angles the arm points up along Z of the canonical base frame O, joints 2 and 3
    turn about Y of the frame turned by theta1, and the wrist is Z-Y-Z at the wrist
    centre W. The flange offset c4 of that paper is not needed here: the hand frame
    is any frame fixed to link 6 (:class:`ArmKinematics`).

    Attributes:
        a1: offset of axis 2 from axis 1, along X.
        a2: offset of the wrist centre from the forearm line through axis 3,
            perpendicular to the forearm.
        b: lateral offset along Y (axis 2 direction).
        c1: height of axis 2 above O.
        c2: upper-arm length (axis 2 to axis 3).
        c3: forearm length (axis 3 to the wrist centre, along the forearm).
    """

    a1: float = 0.0
    a2: float = 0.0
    b: float = L_SN
    c1: float = L_NO
    c2: float = L_ES
    c3: float = L_WE

    @property
    def forearm(self):
        """(k, psi3): the distance from axis 3 to W and its angle from the forearm."""
        return math.hypot(self.a2, self.c3), math.atan2(self.a2, self.c3)

    @property
    def reach(self):
        """c2 + k: axis 2 to the wrist centre with the arm straight (m), the arm's size."""
        return self.c2 + math.hypot(self.a2, self.c3)

    @property
    def length_scale(self):
        """:attr:`reach` / :data:`PAPER_REACH`: this arm's size against the paper's (1.0
        exactly for the paper's arm). The method's lengths are scaled by it."""
        return self.reach / PAPER_REACH


PAPER_LENGTHS = OpwLengths()
PAPER_REACH = 0.864  # the paper arm's reach c2 + c3 (m), PAPER_LENGTHS.reach


def rot_z(angle):
    """Rotation matrix about Z by ``angle`` (rad)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_y(angle):
    """Rotation matrix about Y by ``angle`` (rad)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def hand_rotation(q):
    """R_BH, the hand-to-base rotation L of eq. A1: Rz(q1) Ry(q2+q3) Rz(q4) Ry(q5) Rz(q6).

    A thin wrapper of :func:`hand_rotation_into` (the law's form, compiled with
    numba when installed).
    """
    R = np.empty((3, 3))
    hand_rotation_into(np.asarray(q, dtype=float), R)
    return R


@fast.jit
def hand_rotation_into(q, R):
    """:func:`hand_rotation` into ``R`` (3x3), multiplied out in scalars."""
    c1, s1 = math.cos(q[0]), math.sin(q[0])
    c23, s23 = math.cos(q[1] + q[2]), math.sin(q[1] + q[2])
    c4, s4 = math.cos(q[3]), math.sin(q[3])
    c5, s5 = math.cos(q[4]), math.sin(q[4])
    c6, s6 = math.cos(q[5]), math.sin(q[5])
    # W = Rz(q4) Ry(q5) Rz(q6), the wrist.
    w00 = c4 * c5 * c6 - s4 * s6
    w01 = -c4 * c5 * s6 - s4 * c6
    w02 = c4 * s5
    w10 = s4 * c5 * c6 + c4 * s6
    w11 = -s4 * c5 * s6 + c4 * c6
    w12 = s4 * s5
    w20 = -s5 * c6
    w21 = s5 * s6
    w22 = c5
    # A = Rz(q1) Ry(q2 + q3), the forearm; R = A W.
    a00, a01, a02 = c1 * c23, -s1, c1 * s23
    a10, a11, a12 = s1 * c23, c1, s1 * s23
    a20, a22 = -s23, c23
    R[0, 0] = a00 * w00 + a01 * w10 + a02 * w20
    R[0, 1] = a00 * w01 + a01 * w11 + a02 * w21
    R[0, 2] = a00 * w02 + a01 * w12 + a02 * w22
    R[1, 0] = a10 * w00 + a11 * w10 + a12 * w20
    R[1, 1] = a10 * w01 + a11 * w11 + a12 * w21
    R[1, 2] = a10 * w02 + a11 * w12 + a12 * w22
    R[2, 0] = a20 * w00 + a22 * w20
    R[2, 1] = a20 * w01 + a22 * w21
    R[2, 2] = a20 * w02 + a22 * w22


def wrist_centre_position(q, lengths=PAPER_LENGTHS):
    """p_OW, the wrist centre in canonical base coordinates (m).

    For the paper's arm (the default ``lengths``) O is the base frame and W the hand
    origin (P06 of eq. A1). ``q`` are canonical angles (the paper's joint angles).
    """
    k, psi3 = lengths.forearm
    s2, c2 = math.sin(q[1]), math.cos(q[1])
    s23, c23 = math.sin(q[1] + q[2] + psi3), math.cos(q[1] + q[2] + psi3)
    reach = lengths.a1 + lengths.c2 * s2 + k * s23  # along X1
    height = lengths.c1 + lengths.c2 * c2 + k * c23
    c1, s1 = math.cos(q[0]), math.sin(q[0])
    b = lengths.b
    return np.array([c1 * reach - s1 * b, s1 * reach + c1 * b, height])


def probe_tip_position(q, probe_length=PROBE_LENGTH):
    """p_BT = P06 + L q6 (eq. A1), the paper's probe tip in base coordinates (m)."""
    return wrist_centre_position(q) + hand_rotation(q) @ np.array([0.0, 0.0, probe_length])


def wrist_centre_jacobian(q, lengths=PAPER_LENGTHS):
    """J_OW (3x3): d p_OW / d(q1, q2, q3), canonical base coordinates (m/rad).

    Joints 4-6 do not move the wrist centre. A thin wrapper of
    :func:`wrist_centre_jacobian_of`.
    """
    k, psi3 = lengths.forearm
    q = np.asarray(q, dtype=float)
    return wrist_centre_jacobian_of(q, lengths.a1, lengths.b, lengths.c2, k, psi3)


@fast.jit
def wrist_centre_jacobian_of(q, a1, b, c2, k, psi3):
    """:func:`wrist_centre_jacobian` of the OPW numbers a1, b, c2 and the forearm's
    (k, psi3) = :attr:`OpwLengths.forearm` (m, rad)."""
    s2, co2 = math.sin(q[1]), math.cos(q[1])
    s23, c23 = math.sin(q[1] + q[2] + psi3), math.cos(q[1] + q[2] + psi3)
    c1, s1 = math.cos(q[0]), math.sin(q[0])
    reach = a1 + c2 * s2 + k * s23
    d2 = c2 * co2 + k * c23
    d3 = k * c23
    h2 = -c2 * s2 - k * s23
    h3 = -k * s23
    J = np.empty((3, 3))
    J[0, 0], J[0, 1], J[0, 2] = -s1 * reach - c1 * b, c1 * d2, c1 * d3
    J[1, 0], J[1, 1], J[1, 2] = c1 * reach - s1 * b, s1 * d2, s1 * d3
    J[2, 0], J[2, 1], J[2, 2] = 0.0, h2, h3
    return J


def arm_angular_jacobian_hand(q, R_BH=None):
    """(3x3) w123 = J q_dot[0:3]: hand angular velocity due to joints 1-3, hand axes.

    Joint 1 turns about base Z, joints 2 and 3 about Y1 = Rz(q1) Y (eq. 1's w123).
    ``R_BH`` (the hand rotation at ``q``) may be passed to save computing it again.
    """
    q = np.asarray(q, dtype=float)
    if R_BH is None:
        R_BH = hand_rotation(q)
    z_B = np.array([0.0, 0.0, 1.0])
    y1_B = rot_z(q[0]) @ np.array([0.0, 1.0, 0.0])
    J_B = np.column_stack([z_B, y1_B, y1_B])
    return R_BH.T @ J_B


def wrist_angular_jacobian_hand(q):
    """(3x3) w456 = J q_dot[3:6] in hand axes: the inverse of eqs. 3-5 (Z-Y-Z wrist).

    A thin wrapper of :func:`wrist_angular_jacobian_of`."""
    return wrist_angular_jacobian_of(float(q[4]), float(q[5]))


@fast.jit
def wrist_angular_jacobian_of(theta5, theta6):
    """:func:`wrist_angular_jacobian_hand` of the wrist angles theta5, theta6 (rad)."""
    s5, c5 = math.sin(theta5), math.cos(theta5)
    s6, c6 = math.sin(theta6), math.cos(theta6)
    J = np.zeros((3, 3))
    J[0, 0], J[0, 1] = -s5 * c6, s6
    J[1, 0], J[1, 1] = s5 * s6, c6
    J[2, 0], J[2, 2] = c5, 1.0
    return J


def hand_jacobian(q, lengths=PAPER_LENGTHS):
    """(6x6) twist [w_F; v_W] of the canonical wrist frame from the six rates.

    For the paper's arm F is the hand frame H. Rows 0-2 are the angular velocity
    of F in F axes, rows 3-5 the velocity of the wrist centre expressed in F,
    Drake's SpatialVelocity order; ``q`` are canonical angles.
    """
    q = np.asarray(q, dtype=float)
    R_OF = hand_rotation(q)
    J = np.zeros((6, 6))
    J[0:3, 0:3] = arm_angular_jacobian_hand(q, R_OF)
    J[0:3, 3:6] = wrist_angular_jacobian_hand(q)
    J[3:6, 0:3] = R_OF.T @ wrist_centre_jacobian(q, lengths)
    return J


def hand_twist(q, q_dot, lengths=PAPER_LENGTHS):
    """The twist [w_F; v_W] (F axes) produced by canonical rates ``q_dot``."""
    return hand_jacobian(q, lengths) @ np.asarray(q_dot, dtype=float)


def _angle_variants(angle, lo, hi, tolerance):
    """``angle`` + 2 pi k for every k that lies in [lo, hi] (within ``tolerance``)."""
    two_pi = 2.0 * np.pi
    k_lo = int(np.ceil((lo - tolerance - angle) / two_pi))
    k_hi = int(np.floor((hi + tolerance - angle) / two_pi))
    return [angle + k * two_pi for k in range(k_lo, k_hi + 1)]


def inverse_kinematics(R_BH, p_BW, lower, upper, tolerance=1e-9, lengths=PAPER_LENGTHS):
    """Every canonical joint solution (rad) that puts F at (R_OF, p_OW) within the limits.

    Closed form for the OPW class: joint 1 from the wrist centre's azimuth (two
    branches, the reach in front of or behind the waist axis), joints 2 and 3 from
    the planar two-link triangle of the upper arm c2 and the forearm k =
    hypot(a2, c3) (elbow either way), joints 4-6 as Z-Y-Z angles of the
    forearm-to-hand rotation (theta5 positive or negative), each with its 2 pi
    variants inside the limits. At theta5 = 0 only theta4 + theta6 is fixed; one
    split is returned. For the paper's arm (the default ``lengths``) O is the base
    frame B and F the hand frame H.

    Args:
        R_BH: orientation of F in O (3x3).
        p_BW: wrist-centre position in O (m).
        lower, upper: canonical joint limits (rad).
        tolerance: slack on the limits and on the reach (rad, m).
        lengths: :class:`OpwLengths`.

    Returns:
        A list of six-vectors (empty when the pose is out of reach within the limits).
    """
    R_BH = np.asarray(R_BH, dtype=float)
    px, py, pz = np.asarray(p_BW, dtype=float)
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    b, a1, c1, c2 = lengths.b, lengths.a1, lengths.c1, lengths.c2
    k, psi3 = lengths.forearm
    solutions = []
    d2 = px * px + py * py - b * b
    if d2 < -tolerance:
        return solutions
    for reach in {np.sqrt(max(d2, 0.0)), -np.sqrt(max(d2, 0.0))}:
        theta1 = np.arctan2(py, px) - np.arctan2(b, reach)
        theta1 = (theta1 + np.pi) % (2.0 * np.pi) - np.pi
        x = reach - a1
        z = pz - c1
        denom = 2.0 * c2 * k
        if denom == 0.0:
            continue
        cphi = (x * x + z * z - c2**2 - k**2) / denom
        if abs(cphi) > 1.0 + tolerance:
            continue
        cphi = min(1.0, max(-1.0, cphi))
        for phi in {np.arccos(cphi), -np.arccos(cphi)}:
            theta2 = np.arctan2(x, z) - np.arctan2(k * np.sin(phi), c2 + k * np.cos(phi))
            theta2 = (theta2 + np.pi) % (2.0 * np.pi) - np.pi
            theta3 = phi - psi3
            R_w = (rot_z(theta1) @ rot_y(theta2 + theta3)).T @ R_BH
            for arm_q in (
                (a, bb, c)
                for a in _angle_variants(theta1, lower[0], upper[0], tolerance)
                for bb in _angle_variants(theta2, lower[1], upper[1], tolerance)
                for c in _angle_variants(theta3, lower[2], upper[2], tolerance)
            ):
                for wrist in _wrist_solutions(R_w, lower, upper, tolerance):
                    solutions.append(np.array([*arm_q, *wrist]))
    return solutions


def _wrist_solutions(R_w, lower, upper, tolerance):
    """Z-Y-Z angles (theta4, theta5, theta6) of R_w inside the limits."""
    out = []
    s5 = np.hypot(R_w[0, 2], R_w[1, 2])
    if s5 < 1e-9:
        # Singular wrist: Rz(theta4 + theta6) (theta5 = 0) or theta5 = pi.
        if R_w[2, 2] > 0:
            phi = np.arctan2(R_w[1, 0], R_w[0, 0])
            for total in _angle_variants(phi, lower[3] + lower[5], upper[3] + upper[5], tolerance):
                theta4 = min(upper[3], max(lower[3], total - upper[5]))
                if lower[4] - tolerance <= 0.0 <= upper[4] + tolerance:
                    out.append((theta4, 0.0, total - theta4))
                    break
        return out
    for sign in (1.0, -1.0):
        theta5 = sign * np.arctan2(s5, R_w[2, 2])
        if not lower[4] - tolerance <= theta5 <= upper[4] + tolerance:
            continue
        theta4 = np.arctan2(sign * R_w[1, 2], sign * R_w[0, 2])
        theta6 = np.arctan2(sign * R_w[2, 1], -sign * R_w[2, 0])
        for a in _angle_variants(theta4, lower[3], upper[3], tolerance):
            for c in _angle_variants(theta6, lower[5], upper[5], tolerance):
                out.append((a, theta5, c))
    return out


@dataclasses.dataclass(frozen=True, eq=False)
class ArmKinematics:
    """The kinematics of an OPW arm in the model's own joints and frames.

    Canonical angles theta = sign * q - offset (per joint) put the model's joints
    into the canonical frames of :class:`OpwLengths`; two fixed transforms place
    the canonical base O in the model's base frame B (``R_BO``, ``p_BO``) and the
    hand frame H in the canonical wrist frame F at the wrist centre (``R_FH``,
    ``p_FH``); ``p_HT`` is the tracked tip in hand coordinates. Everything is
    found from a plant by :func:`wristdrake.arms.fit.fit_arm_kinematics`; the default
    is the paper's arm, where every sign is +1, every offset 0 and every transform
    the identity, so theta = q and H = F.

    Attributes:
        lengths: :class:`OpwLengths` (m).
        signs: six +-1.
        offsets: six (rad).
        R_BO, p_BO: the canonical base frame in B (3x3, m).
        R_FH, p_FH: the hand frame in the canonical wrist frame (3x3, m).
        p_HT: the tip in hand coordinates (m).
        residual: how far this model is from the plant it was fitted to
            (:class:`wristdrake.arms.fit.FitResidual`; None when not fitted).

    Example (the paper's arm at the zero pose):

    >>> import numpy as np
    >>> np.round(PAPER_ARM.tip_position(np.zeros(6)), 3).tolist()
    [0.0, 0.152, 1.712]
    """

    lengths: OpwLengths = PAPER_LENGTHS
    signs: tuple = (1.0,) * 6
    offsets: tuple = (0.0,) * 6
    R_BO: np.ndarray = dataclasses.field(default_factory=lambda: np.eye(3))
    p_BO: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    R_FH: np.ndarray = dataclasses.field(default_factory=lambda: np.eye(3))
    p_FH: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    p_HT: np.ndarray = dataclasses.field(default_factory=lambda: np.array([0.0, 0.0, PROBE_LENGTH]))
    residual: object = None

    def __post_init__(self):
        for name in ("R_BO", "R_FH"):
            object.__setattr__(self, name, np.array(getattr(self, name), dtype=float))
        for name in ("p_BO", "p_FH", "p_HT"):
            object.__setattr__(self, name, np.array(getattr(self, name), dtype=float))
        object.__setattr__(self, "signs", tuple(float(s) for s in self.signs))
        object.__setattr__(self, "offsets", tuple(float(o) for o in self.offsets))
        object.__setattr__(self, "_sign_array", np.array(self.signs))
        object.__setattr__(self, "_offset_array", np.array(self.offsets))
        identity = (
            self.signs == (1.0,) * 6
            and self.offsets == (0.0,) * 6
            and np.array_equal(self.R_BO, np.eye(3))
            and not self.p_BO.any()
            and np.array_equal(self.R_FH, np.eye(3))
            and not self.p_FH.any()
        )
        object.__setattr__(self, "canonical_is_model", bool(identity))

    # --- joint angles ---------------------------------------------------------
    def canonical(self, q):
        """theta = sign * q - offset (rad)."""
        if self.canonical_is_model:
            return np.asarray(q, dtype=float)
        return self._sign_array * np.asarray(q, dtype=float) - self._offset_array

    def joints(self, theta):
        """q from canonical angles: q = sign * (theta + offset) (rad)."""
        if self.canonical_is_model:
            return np.asarray(theta, dtype=float)
        return self._sign_array * (np.asarray(theta, dtype=float) + self._offset_array)

    def joint_rates(self, theta_dot):
        """q_dot = sign * theta_dot."""
        if self.canonical_is_model:
            return theta_dot
        return self._sign_array * theta_dot

    def canonical_limits(self, lower, upper):
        """The joint limits (rad) as canonical (lower, upper), six each."""
        lo = self.canonical(lower)
        hi = self.canonical(upper)
        return np.minimum(lo, hi), np.maximum(lo, hi)

    # --- frames and twists ----------------------------------------------------
    def wrist_twist(self, twist_H):
        """[w_F; v_W] in F axes from a hand twist [w_H; v_H] in hand axes.

        v_W = v_H + w x (p_W - p_H): the velocity of the wrist centre.
        """
        if self.canonical_is_model:
            return twist_H
        w_F = self.R_FH @ twist_H[:3]
        v_F = self.R_FH @ twist_H[3:] + np.cross(self.p_FH, w_F)
        return np.concatenate([w_F, v_F])

    def hand_pose(self, q):
        """(R_BH, p_BH): the hand frame in the model's base frame."""
        theta = self.canonical(q)
        R_OF = hand_rotation(theta)
        p_OW = wrist_centre_position(theta, self.lengths)
        if self.canonical_is_model:
            return R_OF, p_OW
        R_BF = self.R_BO @ R_OF
        return R_BF @ self.R_FH, self.p_BO + self.R_BO @ p_OW + R_BF @ self.p_FH

    def tip_position(self, q):
        """p_BT, the tracked tip in the model's base frame (m)."""
        R_BH, p_BH = self.hand_pose(q)
        return p_BH + R_BH @ self.p_HT

    def hand_jacobian(self, q):
        """(6x6) [w_H; v_H] in hand axes from the six joint rates of the model."""
        theta = self.canonical(q)
        J = hand_jacobian(theta, self.lengths)  # [w_F; v_W] from theta_dot
        if self.canonical_is_model:
            return J
        R_HF = self.R_FH.T
        out = np.empty((6, 6))
        out[:3] = R_HF @ J[:3]
        # v_H = v_W + w x p_WH (F axes), p_WH = p_FH.
        out[3:] = R_HF @ (J[3:] - _skew(self.p_FH) @ J[:3])
        return out * self._sign_array

    def inverse_kinematics(self, R_BH, p_BH, lower, upper, tolerance=1e-9):
        """Every joint solution q (rad, model convention) for the hand pose, within limits."""
        R_BH = np.asarray(R_BH, dtype=float)
        p_BH = np.asarray(p_BH, dtype=float)
        R_OF = self.R_BO.T @ R_BH @ self.R_FH.T
        p_OW = self.R_BO.T @ (p_BH - self.p_BO) - R_OF @ self.p_FH
        lo, hi = self.canonical_limits(lower, upper)
        return [
            self.joints(theta)
            for theta in inverse_kinematics(R_OF, p_OW, lo, hi, tolerance, self.lengths)
        ]


def rotation_angle(R_a, R_b):
    """The angle (rad, in [0, pi]) of the rotation R_a^T R_b, for one pair or stacks.

    theta = atan2(|vee(M - M^T)| / 2, (tr M - 1) / 2) with M = R_a^T R_b: the skew
    part's norm is sin theta and the trace gives cos theta, so the angle keeps its
    digits near 0 and near pi (an arccos of a number near 1 loses half of them:
    about 1e-8 rad at best; an arcsin of the chord, near pi).

    Args:
        R_a, R_b: rotations (3x3), or stacks of them (N x 3 x 3; one side may be a
            single rotation).

    Returns:
        A float for one pair, an array of N for stacks.

    >>> round(rotation_angle(np.eye(3), rot_z(1e-12)), 24)
    1e-12
    """
    R_a = np.asarray(R_a, dtype=float)
    R_b = np.asarray(R_b, dtype=float)
    M = np.einsum("...ji,...jk->...ik", R_a, R_b)
    sx = M[..., 2, 1] - M[..., 1, 2]
    sy = M[..., 0, 2] - M[..., 2, 0]
    sz = M[..., 1, 0] - M[..., 0, 1]
    sin = 0.5 * np.sqrt(sx * sx + sy * sy + sz * sz)
    cos = 0.5 * (M[..., 0, 0] + M[..., 1, 1] + M[..., 2, 2] - 1.0)
    angle = np.arctan2(sin, cos)
    return float(angle) if angle.ndim == 0 else angle


@fast.jit
def mul3(A, B):
    """A B (3x3), in scalars."""
    C = np.empty((3, 3))
    for i in range(3):
        for k in range(3):
            C[i, k] = A[i, 0] * B[0, k] + A[i, 1] * B[1, k] + A[i, 2] * B[2, k]
    return C


@fast.jit
def tmul3(A, B):
    """A^T B (3x3), in scalars."""
    C = np.empty((3, 3))
    for i in range(3):
        for k in range(3):
            C[i, k] = A[0, i] * B[0, k] + A[1, i] * B[1, k] + A[2, i] * B[2, k]
    return C


@fast.jit
def rotation_angle_of(R_a, R_b):
    """:func:`rotation_angle` of one pair of 3x3 rotations (the law's form)."""
    M = tmul3(R_a, R_b)
    sx = M[2, 1] - M[1, 2]
    sy = M[0, 2] - M[2, 0]
    sz = M[1, 0] - M[0, 1]
    sin = 0.5 * math.sqrt(sx * sx + sy * sy + sz * sz)
    cos = 0.5 * (M[0, 0] + M[1, 1] + M[2, 2] - 1.0)
    return math.atan2(sin, cos)


def _skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


PAPER_ARM = ArmKinematics()
