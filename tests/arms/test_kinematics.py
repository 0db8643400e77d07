"""The closed-form kinematics against the MultibodyPlant of models/arm.sdf."""

import math

import numpy as np
import pytest

import wristdrake.arms.kinematics as mut
from wristdrake.arms import model as arm


@pytest.fixture(scope="module")
def plant_kinematics():
    plant, handles = arm.make_arm_plant()
    return arm.PlantKinematics(plant, handles)


def random_configurations(n, seed=0):
    lower, upper = (
        np.radians([-160, -135, -150, -270, -95, -270]),
        np.radians([160, 135, 150, 270, 95, 270]),
    )
    rng = np.random.default_rng(seed)
    return lower + (upper - lower) * rng.random((n, 6))


def test_zero_pose_matches_paper():
    # PAPER.md conventions: wrist centre (0, 0.152, 1.524) m, probe tip (0, 0.152, 1.712) m,
    # hand frame aligned with the base frame.
    q = np.zeros(6)
    np.testing.assert_allclose(mut.wrist_centre_position(q), [0, 0.152, 1.524], atol=1e-12)
    np.testing.assert_allclose(mut.probe_tip_position(q), [0, 0.152, 1.712], atol=1e-12)
    np.testing.assert_allclose(mut.hand_rotation(q), np.eye(3), atol=1e-12)


def test_probe_tip_closed_form_matches_plant(plant_kinematics):
    # Appendix eq. A1, q0 = P06 + L q6, against Drake's CalcPointsPositions at 200 poses.
    for q in random_configurations(200):
        np.testing.assert_allclose(
            plant_kinematics.probe_tip_position(q), mut.probe_tip_position(q), atol=1e-12
        )


def test_hand_pose_matches_plant(plant_kinematics):
    for q in random_configurations(100, seed=1):
        X = plant_kinematics.hand_pose(q)
        np.testing.assert_allclose(X.rotation().matrix(), mut.hand_rotation(q), atol=1e-12)
        np.testing.assert_allclose(X.translation(), mut.wrist_centre_position(q), atol=1e-12)


def test_hand_jacobian_matches_plant(plant_kinematics):
    # The closed-form 6x6 hand Jacobian (hand axes) against CalcJacobianSpatialVelocity.
    for q in random_configurations(100, seed=2):
        np.testing.assert_allclose(
            plant_kinematics.hand_jacobian(q), mut.hand_jacobian(q), atol=1e-12
        )


def test_wrist_jacobian_by_finite_differences():
    # Independent check of J_BW: central differences of the wrist-centre position.
    q = np.radians([20, 35, -50, 10, 40, -30])
    J = mut.wrist_centre_jacobian(q)
    eps = 1e-6
    for i in range(3):
        dq = np.zeros(6)
        dq[i] = eps
        column = (mut.wrist_centre_position(q + dq) - mut.wrist_centre_position(q - dq)) / (2 * eps)
        np.testing.assert_allclose(J[:, i], column, atol=1e-8)


def test_elbow_singularity_loses_the_radial_direction():
    # theta3 = 0: the arm is straight, the wrist cannot move along it (ref. 3 of the paper).
    q = np.radians([0, 30, 0, 0, 20, 0])
    J = mut.wrist_centre_jacobian(q)
    along_arm = mut.wrist_centre_position(q) - np.array([0, 0.152, 0.66])
    along_arm /= np.linalg.norm(along_arm)
    # Shoulder and elbow both move the wrist across the arm, never along it ...
    np.testing.assert_allclose(along_arm @ J[:, 1:3], np.zeros(2), atol=1e-12)
    # ... so the 3x3 wrist-centre Jacobian is rank 2 there.
    assert np.linalg.svd(J, compute_uv=False)[-1] < 1e-12


def test_inverse_kinematics_recovers_every_pose():
    # Independent check of the closed-form IK: FK of a random pose, then IK must return that
    # pose among its solutions, and every solution must reproduce the hand pose.
    lower = np.radians([-160, -135, -150, -270, -95, -270])
    upper = -lower
    for q in random_configurations(200, seed=7):
        R, p = mut.hand_rotation(q), mut.wrist_centre_position(q)
        solutions = mut.inverse_kinematics(R, p, lower, upper)
        assert min(np.max(np.abs(s - q)) for s in solutions) < 1e-9
        for s in solutions:
            assert np.all(s >= lower - 1e-9) and np.all(s <= upper + 1e-9)
            np.testing.assert_allclose(mut.hand_rotation(s), R, atol=1e-9)
            np.testing.assert_allclose(mut.wrist_centre_position(s), p, atol=1e-9)


def test_inverse_kinematics_respects_the_joint_5_limit():
    # From the zero pose a rotation about X6 is a pure theta5 (Rz(-90) Ry(a) Rz(90) = Rx(a)):
    # 94 deg is within the paper's 95 deg limit, 96 deg is not.
    lower = np.radians([-160, -135, -150, -270, -95, -270])
    p = mut.wrist_centre_position(np.zeros(6))

    def rot_x(a):
        c, s = np.cos(a), np.sin(a)
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])

    assert mut.inverse_kinematics(rot_x(np.radians(94)), p, lower, -lower)
    assert mut.inverse_kinematics(rot_x(np.radians(96)), p, lower, -lower) == []


def _axis_angle(axis, angle):
    """Rodrigues' formula, written out (independent of rotation_angle)."""
    k = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


@pytest.mark.parametrize("angle", [1e-12, 3e-9, 1e-6, 1e-3, 0.5, 2.0, math.pi - 1e-6, math.pi])
def test_rotation_angle_keeps_its_digits_near_zero_and_near_pi(angle):
    """One rotation_angle for the package, within 1e-15 rad (a few rounding units of the
    matrices' entries) from 1e-12 rad to pi. Source: Rodrigues' formula for a rotation of ``angle``
    about a fixed axis, composed with a random base rotation. (The arccos of the trace
    analysis used gave 0 below about 1e-8 rad; the arcsin of the chord soak used
    loses digits near pi.)"""
    R0 = _axis_angle([0.3, -0.5, 0.8], 1.1)
    R = R0 @ _axis_angle([-0.2, 0.9, 0.4], angle)
    got = mut.rotation_angle(R0, R)
    assert isinstance(got, float)
    assert got == pytest.approx(angle, rel=1e-12, abs=1e-15)
    stack = mut.rotation_angle(np.stack([R0, R0]), np.stack([R0, R]))
    assert stack.shape == (2,) and stack[0] == 0.0 and stack[1] == got


def test_one_rotation_angle_for_the_package():
    """analysis and soak measure angles with mut.rotation_angle (no copy of their own)."""
    from wristdrake.analysis import metrics as analysis
    from wristdrake.apps import soak

    assert not hasattr(analysis, "rotation_angle") and not hasattr(soak, "rotation_angle")
