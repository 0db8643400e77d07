"""The baseline controllers, each checked for what it is.

Independent references: the closed-form hand Jacobian of wristdrake.arms.kinematics
(the baselines use the MultibodyPlant's), numpy's linear algebra, the
definition of a pseudo-inverse, and MoveIt Servo's documented ramp.
"""

import math

import numpy as np
import pytest

import wristdrake.control.baselines as mut
from wristdrake.arms import kinematics
from wristdrake.control import resolved_rate as rr

DEG = math.pi / 180.0
LIMITS = (0.5,) * 6
WIDE = (100.0,) * 6  # rate limits that never bind: isolates the baseline's own rule
PERIOD = 1.0 / 32.0
LOWER = tuple(x * DEG for x in (-160, -135, -150, -270, -95, -270))
UPPER = tuple(x * DEG for x in (160, 135, 150, 270, 95, 270))
FAR = np.array([10, 30, 60, 20, 40, 30]) * DEG  # theta5 = 40 deg, arm bent
BENT_SINGULAR = np.array([0, 30, 60, 0, 0, 0]) * DEG  # theta5 = 0, arm bent


def update(system, twist, q):
    context = system.CreateDefaultContext()
    system.GetInputPort("commanded_twist").FixValue(context, np.asarray(twist, dtype=float))
    system.GetInputPort("joint_positions").FixValue(context, np.asarray(q, dtype=float))
    context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))

    def out(name):
        v = system.GetOutputPort(name).Eval(context)
        return np.array(v) if name == "joint_rates" else float(v[0])

    return out


ALL = [
    lambda rates: mut.DrakeDiffIkController(
        rate_limits=rates, lower=LOWER, upper=UPPER, period=PERIOD
    ),
    lambda rates: mut.DlsController(rate_limits=rates, period=PERIOD),
    lambda rates: mut.PinvController(rate_limits=rates, period=PERIOD),
    lambda rates: mut.ServoController(rate_limits=rates, period=PERIOD),
]


@pytest.mark.parametrize("make", ALL, ids=["drake_diffik", "dls", "pinv", "servo"])
def test_same_ports_as_the_paper_controller_and_exact_far_from_singularities(make):
    system = make(WIDE)
    assert [system.get_input_port(i).get_name() for i in range(2)] == [
        "commanded_twist",
        "joint_positions",
    ]
    assert [system.get_output_port(i).get_name() for i in range(5)] == [
        "joint_rates",
        "mode",
        "scale",
        "status",
        "fault",
    ]
    twist = np.array([0.1, -0.2, 0.15, 0.02, 0.01, -0.03])
    out = update(system, twist, FAR)
    # Far from every singularity each baseline is the exact inverse of the closed-form
    # Jacobian (kinematics.hand_jacobian; the baselines use the plant's).
    expected = np.linalg.solve(kinematics.hand_jacobian(FAR), twist)
    np.testing.assert_allclose(out("joint_rates"), expected, atol=1e-6)
    assert out("scale") == pytest.approx(1.0, abs=1e-5)
    assert out("mode") == rr.MODE_RESOLVED_RATE
    assert out("fault") == 0


@pytest.mark.parametrize("make", ALL, ids=["drake_diffik", "dls", "pinv", "servo"])
def test_rate_limits_scale_the_command_uniformly(make):
    system = make(LIMITS)
    twist = np.array([0.6, -0.4, 0.3, 0.0, 0.0, 0.0])
    out = update(system, twist, FAR)
    exact = np.linalg.solve(kinematics.hand_jacobian(FAR), twist)
    # Eq. 13: all rates times G = M_k / |rate_k|, the hand keeps the command's direction.
    G = min(0.5 / abs(r) for r in exact)
    assert G < 1.0
    # Drake's QP solves to OSQP's tolerance; the others are exact.
    np.testing.assert_allclose(out("joint_rates"), G * exact, atol=2e-3)
    assert out("scale") == pytest.approx(G, abs=2e-3)


@pytest.mark.parametrize("make", ALL, ids=["drake_diffik", "dls", "pinv", "servo"])
def test_zero_and_non_finite_commands(make):
    system = make(LIMITS)
    out = update(system, np.zeros(6), FAR)
    np.testing.assert_array_equal(out("joint_rates"), np.zeros(6))
    assert out("status") == rr.STATUS_HOLD
    out = update(system, [math.nan, 0, 0, 0, 0, 0], FAR)
    np.testing.assert_array_equal(out("joint_rates"), np.zeros(6))
    assert out("fault") == rr.FAULT_TWIST_NOT_FINITE
    out = update(system, [0.1, 0, 0, 0, 0, 0], [0, 0, math.inf, 0, 0, 0])
    assert out("fault") == rr.FAULT_POSITIONS_NOT_FINITE


def test_dls_equals_the_inverse_far_from_singularities_and_damps_near_them():
    V = np.array([0.3, 0.1, -0.2, 0.01, 0.0, 0.02])
    J = kinematics.hand_jacobian(FAR)
    assert np.linalg.svd(J, compute_uv=False)[-1] > 0.1  # far: s_min above the threshold
    rates, damped = mut.dls_rates(J, V, threshold=0.1, damping=0.1)
    np.testing.assert_allclose(rates, np.linalg.solve(J, V), rtol=1e-12, atol=1e-12)
    assert not damped

    q = np.array([0, 30, 60, 0, 1, 0]) * DEG  # theta5 = 1 deg
    J = kinematics.hand_jacobian(q)
    U, S, Vt = np.linalg.svd(J)
    s = S[-1]
    assert s < 0.1
    rates, damped = mut.dls_rates(J, V, threshold=0.1, damping=0.1)
    assert damped
    # KDL wdls: the smallest singular direction gets gain s / (s^2 + lambda^2) with
    # lambda^2 = (1 - (s / eps)^2) lambda_max^2; the directions above eps stay exact.
    lam2 = (1 - (s / 0.1) ** 2) * 0.1**2
    np.testing.assert_allclose(Vt[-1] @ rates, s / (s * s + lam2) * (U[:, -1] @ V), rtol=1e-9)
    for i in range(5):
        if S[i] >= 0.1:
            np.testing.assert_allclose(Vt[i] @ rates, (U[:, i] @ V) / S[i], rtol=1e-9)
    # Bounded where the exact inverse is not (s / (s^2 + lambda^2) <= 1 / (2 lambda)).
    assert np.linalg.norm(rates) < 0.1 * np.linalg.norm(np.linalg.solve(J, V))


def test_pinv_at_the_exact_singularity_is_the_least_squares_minimum_norm_solution():
    J = kinematics.hand_jacobian(BENT_SINGULAR)
    # A reachable command (rotation about Y6 and Z6 at theta6 = 0): reproduced exactly, with
    # wz shared equally by joints 4 and 6 (minimum norm; eqs. 3-5 leave the split free).
    V = np.array([0.0, 0.4, 0.1, 0.0, 0.0, 0.0])
    rates, truncated = mut.truncated_pinv_rates(J, V, tolerance=0.02)
    np.testing.assert_allclose(J @ rates, V, atol=1e-12)
    np.testing.assert_allclose(rates, [0, 0, 0, 0.05, 0.4, 0.05], atol=1e-12)
    assert not truncated
    # A command with a part on the lost axis: the residual is orthogonal to the range
    # (normal equations J^T (V - J r) = 0) and r has no part in the null space
    # (joints 4 and 6 turning opposite, which leaves the hand still at theta5 = 0).
    V = np.array([0.3, 0.4, 0.1, 0.0, 0.0, 0.0])
    rates, truncated = mut.truncated_pinv_rates(J, V, tolerance=0.02)
    assert truncated
    np.testing.assert_allclose(J.T @ (V - J @ rates), np.zeros(6), atol=1e-12)
    assert rates[3] - rates[5] == pytest.approx(0.0, abs=1e-12)
    assert np.linalg.norm(V - J @ rates) > 0.1  # the lost part is not produced


def test_pinv_truncates_a_small_singular_value_that_the_inverse_would_blow_up():
    q = np.array([0, 30, 60, 0, 0.5, 0]) * DEG  # s_min about 0.0033, below 0.02
    J = kinematics.hand_jacobian(q)
    V = np.array([0.5, 0.0, 0.0, 0.0, 0.0, 0.0])
    rates, truncated = mut.truncated_pinv_rates(J, V, tolerance=0.02)
    assert truncated
    U, S, Vt = np.linalg.svd(J)
    # What is left out is exactly the command's part along the dropped direction.
    np.testing.assert_allclose(V - J @ rates, (U[:, -1] @ V) * U[:, -1], atol=1e-12)
    assert np.max(np.abs(rates)) < np.max(np.abs(np.linalg.solve(J, V))) / 50


def test_servo_ramp_is_moveits_linear_slowdown():
    # MoveIt Servo: 1 below lower_singularity_threshold (17), 0 beyond
    # hard_stop_singularity_threshold (30), linear between.
    assert mut.servo_ramp(10.0) == 1.0
    assert mut.servo_ramp(17.0) == 1.0
    assert mut.servo_ramp(20.0) == pytest.approx(1 - 3 / 13)
    assert mut.servo_ramp(23.5) == pytest.approx(0.5)
    assert mut.servo_ramp(30.0) == 0.0
    assert mut.servo_ramp(1e9) == 0.0
    assert mut.servo_ramp(math.inf) == 0.0
    with pytest.raises(ValueError, match="hard_stop"):
        mut.servo_ramp(20.0, lower=30.0, hard_stop=17.0)


def test_servo_slows_a_command_toward_the_singularity_by_the_ramp():
    q = np.array([0, 30, 60, 0, 10, 0]) * DEG  # theta5 = 10 deg
    J = kinematics.hand_jacobian(q)
    U, S, _ = np.linalg.svd(J)
    c = S[0] / S[-1]
    assert 17 < c < 30  # about 27.9: on the ramp
    expected = 1 - (c - 17) / 13
    system = mut.ServoController(rate_limits=WIDE, period=PERIOD)
    scales = {}
    for sign in (1.0, -1.0):
        V = sign * 0.05 * U[:, -1]
        out = update(system, V, q)
        scales[sign] = out("scale")
        # Which way is toward: a small step along the rates lowers s_min.
        r = out("joint_rates")
        step = r / max(np.linalg.norm(r), 1e-12) * 1e-3
        s_after = np.linalg.svd(kinematics.hand_jacobian(q + step), compute_uv=False)[-1]
        toward = s_after < S[-1]
        if toward:
            assert out("scale") == pytest.approx(expected, rel=1e-6)
            assert int(out("status")) & mut.STATUS_SLOWED
        else:
            assert out("scale") == pytest.approx(1.0, rel=1e-9)
    assert sorted(scales.values()) == pytest.approx([expected, 1.0], rel=1e-6)


def test_servo_halts_at_the_exact_singularity():
    system = mut.ServoController(rate_limits=LIMITS, period=PERIOD)
    out = update(system, [0.5, 0, 0, 0, 0, 0], np.zeros(6))
    np.testing.assert_array_equal(out("joint_rates"), np.zeros(6))
    assert out("scale") == 0.0
    assert int(out("status")) & mut.STATUS_STALLED


def test_the_servo_halt_at_the_exact_singularity_does_not_depend_on_rounding():
    # Another CPU's LAPACK rounds the Jacobian and its SVD differently in the last bits.
    # At theta5 = 0 (the KUKA's singular tilt: ours completes, the servo halts) the
    # look-ahead must see the dropped direction as dropped whatever those bits are: the
    # ramp factor stays 0 (a halt). Before, U^T u's rounding noise (1e-17) made a
    # look-ahead of size 1e-17 / s6 whose sign decided between a halt and a full-speed
    # step (0.377 rad/s of joint 1 on one CPU).
    system = mut.ServoController(rate_limits=LIMITS, period=PERIOD)
    q = np.zeros(6)
    J = system.hand_jacobian(q)
    twist = np.array([0.5, 0, 0, 0, 0, 0])
    rng = np.random.default_rng(18)
    scales = set()
    for _ in range(200):
        noisy = J + rng.normal(size=J.shape) * np.finfo(float).eps * np.abs(J).max()
        scales.add(system.singularity_scale(q, noisy, twist))
    assert scales == {0.0}


def test_drake_diffik_reports_a_stall_at_the_exact_wrist_singularity():
    system = mut.DrakeDiffIkController(rate_limits=LIMITS, lower=LOWER, upper=UPPER, period=PERIOD)
    # The paper's basic maneuver, first step: at theta = 0 no joint rotates the hand about
    # X6, so J qdot = alpha V admits only alpha = 0 (Drake reports kStuck).
    out = update(system, [0.5, 0, 0, 0, 0, 0], np.zeros(6))
    np.testing.assert_allclose(out("joint_rates"), np.zeros(6), atol=1e-9)
    assert out("scale") == pytest.approx(0.0, abs=1e-9)
    assert int(out("status")) & mut.STATUS_STALLED
    # A command it can follow there (about Y6, joint 5's axis) is not a stall.
    out = update(system, [0, 0.2, 0, 0, 0, 0], np.zeros(6))
    assert out("scale") == pytest.approx(1.0, abs=1e-4)
    assert not int(out("status")) & mut.STATUS_STALLED


def test_drake_diffik_keeps_the_next_step_within_the_position_limits():
    q = np.array(FAR)
    q[4] = UPPER[4] - 0.005  # joint 5 5 mrad below its 95 deg limit
    system = mut.DrakeDiffIkController(rate_limits=LIMITS, lower=LOWER, upper=UPPER, period=PERIOD)
    V = kinematics.hand_jacobian(q) @ np.array([0, 0, 0, 0, 0.4, 0])  # joint 5 outward
    out = update(system, V, q)
    # q5 + h qdot5 <= upper: qdot5 <= 0.005 / (1/32) = 0.16 rad/s; direction kept.
    assert out("joint_rates")[4] == pytest.approx(0.16, abs=2e-3)
    assert out("scale") == pytest.approx(0.4, abs=5e-3)


def test_bad_parameters_are_named():
    with pytest.raises(ValueError, match="rate_limits"):
        mut.DlsController(rate_limits=(0.5,) * 5, period=PERIOD)
    with pytest.raises(ValueError, match="threshold"):
        mut.DlsController(rate_limits=LIMITS, period=PERIOD, threshold=-1.0)
    with pytest.raises(ValueError, match="tolerance"):
        mut.PinvController(rate_limits=LIMITS, period=PERIOD, tolerance=0.0)
    with pytest.raises(ValueError, match="period"):
        mut.ServoController(rate_limits=LIMITS, period=0.0)
    with pytest.raises(ValueError, match="hard_stop_threshold"):
        mut.ServoController(
            rate_limits=LIMITS, period=PERIOD, lower_threshold=30, hard_stop_threshold=17
        )
    with pytest.raises(ValueError, match="lower"):
        mut.DrakeDiffIkController(rate_limits=LIMITS, lower=UPPER, upper=LOWER, period=PERIOD)
