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

import math

import numpy as np

L_NO = 0.660  # base to shoulder height (m)
L_SN = 0.152  # shoulder offset along Y1 (m)
L_ES = 0.432  # shoulder to elbow (m)
L_WE = 0.432  # elbow to wrist centre (m)
PROBE_LENGTH = 0.188  # probe along Z6 (m)

NUM_JOINTS = 6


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

    Multiplied out in scalars (the controller calls it every step).
    """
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
    return np.array([
        [a00 * w00 + a01 * w10 + a02 * w20, a00 * w01 + a01 * w11 + a02 * w21,
         a00 * w02 + a01 * w12 + a02 * w22],
        [a10 * w00 + a11 * w10 + a12 * w20, a10 * w01 + a11 * w11 + a12 * w21,
         a10 * w02 + a11 * w12 + a12 * w22],
        [a20 * w00 + a22 * w20, a20 * w01 + a22 * w21, a20 * w02 + a22 * w22],
    ])


def wrist_centre_position(q):
    """p_BW, the wrist centre (hand origin, P06 of eq. A1) in base coordinates (m)."""
    q = np.asarray(q, dtype=float)
    s2, c2 = np.sin(q[1]), np.cos(q[1])
    s23, c23 = np.sin(q[1] + q[2]), np.cos(q[1] + q[2])
    reach = L_ES * s2 + L_WE * s23  # along X1
    height = L_NO + L_ES * c2 + L_WE * c23
    c1, s1 = np.cos(q[0]), np.sin(q[0])
    return np.array([c1 * reach - s1 * L_SN, s1 * reach + c1 * L_SN, height])


def probe_tip_position(q, probe_length=PROBE_LENGTH):
    """p_BT = P06 + L q6 (eq. A1), the probe tip in base coordinates (m)."""
    return (wrist_centre_position(q)
            + hand_rotation(q) @ np.array([0.0, 0.0, probe_length]))


def wrist_centre_jacobian(q):
    """J_BW (3x3): d p_BW / d(q1, q2, q3), base coordinates (m/rad).

    Joints 4-6 do not move the wrist centre (l_HW = 0).
    """
    q = np.asarray(q, dtype=float)
    s2, c2 = np.sin(q[1]), np.cos(q[1])
    s23, c23 = np.sin(q[1] + q[2]), np.cos(q[1] + q[2])
    c1, s1 = np.cos(q[0]), np.sin(q[0])
    reach = L_ES * s2 + L_WE * s23
    d_reach = np.array([0.0, L_ES * c2 + L_WE * c23, L_WE * c23])
    d_height = np.array([0.0, -L_ES * s2 - L_WE * s23, -L_WE * s23])
    J = np.empty((3, 3))
    J[0] = c1 * d_reach
    J[1] = s1 * d_reach
    J[2] = d_height
    J[0, 0] = -s1 * reach - c1 * L_SN
    J[1, 0] = c1 * reach - s1 * L_SN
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
    """(3x3) w456 = J q_dot[3:6] in hand axes: the inverse of eqs. 3-5 (Z-Y-Z wrist)."""
    s5, c5 = np.sin(q[4]), np.cos(q[4])
    s6, c6 = np.sin(q[5]), np.cos(q[5])
    return np.array([
        [-s5 * c6, s6, 0.0],
        [s5 * s6, c6, 0.0],
        [c5, 0.0, 1.0],
    ])


def hand_jacobian(q):
    """(6x6) hand twist [w_H; v_H] in hand axes from the six joint rates.

    Rows 0-2 are the angular velocity of H in H, rows 3-5 the velocity of the
    hand origin (wrist centre) expressed in H, Drake's SpatialVelocity order.
    """
    q = np.asarray(q, dtype=float)
    R_BH = hand_rotation(q)
    J = np.zeros((6, 6))
    J[0:3, 0:3] = arm_angular_jacobian_hand(q)
    J[0:3, 3:6] = wrist_angular_jacobian_hand(q)
    J[3:6, 0:3] = R_BH.T @ wrist_centre_jacobian(q)
    return J


def hand_twist(q, q_dot):
    """The hand twist [w_H; v_H] (hand axes) produced by joint rates ``q_dot``."""
    return hand_jacobian(q) @ np.asarray(q_dot, dtype=float)


def _angle_variants(angle, lo, hi, tolerance):
    """``angle`` + 2 pi k for every k that lies in [lo, hi] (within ``tolerance``)."""
    two_pi = 2.0 * np.pi
    k_lo = int(np.ceil((lo - tolerance - angle) / two_pi))
    k_hi = int(np.floor((hi + tolerance - angle) / two_pi))
    return [angle + k * two_pi for k in range(k_lo, k_hi + 1)]


def inverse_kinematics(R_BH, p_BW, lower, upper, tolerance=1e-9):
    """Every joint solution (rad) that puts the hand at (R_BH, p_BW) within the limits.

    Closed form: joint 1 from the wrist centre's azimuth (two branches, the reach
    in front of or behind the waist axis), joints 2 and 3 from the planar two-link
    triangle (elbow either way), joints 4-6 as Z-Y-Z angles of the forearm-to-hand
    rotation (theta5 positive or negative), each with its 2 pi variants inside the
    limits. At theta5 = 0 only theta4 + theta6 is fixed; one split is returned.

    Args:
        R_BH: hand orientation (3x3).
        p_BW: wrist-centre position (m).
        lower, upper: joint limits (rad).
        tolerance: slack on the limits and on the reach (rad, m).

    Returns:
        A list of six-vectors (empty when the pose is out of reach within the limits).
    """
    R_BH = np.asarray(R_BH, dtype=float)
    px, py, pz = np.asarray(p_BW, dtype=float)
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    solutions = []
    d2 = px * px + py * py - L_SN * L_SN
    if d2 < -tolerance:
        return solutions
    for reach in {np.sqrt(max(d2, 0.0)), -np.sqrt(max(d2, 0.0))}:
        theta1 = np.arctan2(py, px) - np.arctan2(L_SN, reach)
        theta1 = (theta1 + np.pi) % (2.0 * np.pi) - np.pi
        z = pz - L_NO
        c3 = (reach * reach + z * z - L_ES ** 2 - L_WE ** 2) / (2.0 * L_ES * L_WE)
        if abs(c3) > 1.0 + tolerance:
            continue
        c3 = min(1.0, max(-1.0, c3))
        for theta3 in {np.arccos(c3), -np.arccos(c3)}:
            theta2 = np.arctan2(reach, z) - np.arctan2(L_WE * np.sin(theta3),
                                                       L_ES + L_WE * np.cos(theta3))
            theta2 = (theta2 + np.pi) % (2.0 * np.pi) - np.pi
            R_w = (rot_z(theta1) @ rot_y(theta2 + theta3)).T @ R_BH
            for arm_q in ((a, b, theta3) for a in _angle_variants(
                    theta1, lower[0], upper[0], tolerance) for b in _angle_variants(
                    theta2, lower[1], upper[1], tolerance)):
                if not lower[2] - tolerance <= theta3 <= upper[2] + tolerance:
                    continue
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
            for total in _angle_variants(phi, lower[3] + lower[5], upper[3] + upper[5],
                                         tolerance):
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
