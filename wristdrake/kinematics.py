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
    """R_BH, the hand-to-base rotation L of eq. A1: Rz(q1) Ry(q2+q3) Rz(q4) Ry(q5) Rz(q6)."""
    q = np.asarray(q, dtype=float)
    return (rot_z(q[0]) @ rot_y(q[1] + q[2]) @ rot_z(q[3]) @ rot_y(q[4])
            @ rot_z(q[5]))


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


def arm_angular_jacobian_hand(q):
    """(3x3) w123 = J q_dot[0:3]: hand angular velocity due to joints 1-3, hand axes.

    Joint 1 turns about base Z, joints 2 and 3 about Y1 = Rz(q1) Y (eq. 1's w123).
    """
    q = np.asarray(q, dtype=float)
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
