"""The paper's rate equations (eqs. 2-6, 13, 14) as plain functions."""

import math

import numpy as np
import pytest

import wristdrake.control.resolved_rate as mut
from wristdrake.arms import kinematics
from wristdrake.arms import model as arm
from wristdrake.control.config import ControllerConfig

DEG = math.pi / 180


def params(**kw):
    """The paper's parameters (ControllerConfig's defaults), resolved rate, with ``kw``."""
    return ControllerConfig(**{"method": "resolved_rate", **kw})


def test_wrist_equations_invert_the_plant_jacobian():
    # Eqs. 3-5, away from the singularity, against the wrist block of Drake's hand Jacobian:
    # J_wrist @ (theta4_dot, theta5_dot, theta6_dot) must give back the commanded w.
    plant, handles = arm.make_arm_plant()
    kin = arm.PlantKinematics(plant, handles)
    rng = np.random.default_rng(3)
    for _ in range(100):
        q = np.radians(rng.uniform(-170, 170, 6))
        q[4] = np.radians(rng.uniform(5, 90)) * rng.choice([-1, 1])
        w = rng.normal(size=3)
        rates, banded = mut.wrist_rates(w, q[4], q[5], dead_band=1e-5)
        assert not banded
        np.testing.assert_allclose(kin.hand_jacobian(q)[0:3, 3:6] @ rates, w, atol=1e-10)


def test_dead_band_replaces_sin_theta5():
    # Eq. 6: |sin theta5| < eta -> sin theta5 = eta sgn(sin theta5), sgn(0) = +1.
    rates, banded = mut.wrist_rates([0.5, 0, 0], 0.0, 0.0, dead_band=1e-3)
    assert banded
    # Eq. 4 at theta6 = 0: theta4_dot = -wx / eta; eq. 5: theta6_dot = -theta4_dot.
    np.testing.assert_allclose(rates, [-500.0, 0.0, 500.0])
    rates, _ = mut.wrist_rates([0.5, 0, 0], -1e-6, 0.0, dead_band=1e-3)
    np.testing.assert_allclose(rates[0], 500.0)  # sgn(sin theta5) = -1


def test_scaling_keeps_direction_and_hits_the_limit():
    # Steps 1-3, eq. 13: G = M_k / |theta_k_dot| for the joint that most exceeds its limit.
    rates = np.array([0.1, -0.2, 0.3, 2.0, -0.4, 1.0])
    scaled, G = mut.scale_to_limits(rates, [0.5] * 6)
    assert G == pytest.approx(0.25)
    np.testing.assert_allclose(scaled, rates * 0.25)
    scaled, G = mut.scale_to_limits([0.1, 0.2, 0, 0, 0, 0], [0.5] * 6)
    assert G == 1.0


@pytest.mark.parametrize(
    "theta6_deg, theta5_deg, axis, fraction, limited_joint",
    [
        # Fig. 3a / eq. 9: theta6 = 0, theta5 = 10 deg: joint 4 limits at |wx| = sin(10 deg) M4,
        # "about 17 percent".
        (0.0, 10.0, 0, math.sin(10 * DEG), 3),
        # Fig. 3d / eq. 12: theta6 = 90, theta5 = 12 deg, M6 = 0.5: |wy| < tan(12 deg) M6
        # = 0.106 rad/s, "approximately 5.7 deg/sec (0.1 rad/sec)".
        (90.0, 12.0, 1, math.tan(12 * DEG), 5),
    ],
)
def test_rate_limiting_borderlines_of_fig_3(theta6_deg, theta5_deg, axis, fraction, limited_joint):
    q = np.radians([0, 30, 60, 0, theta5_deg, theta6_deg])
    limit = 0.5
    # Only the joint under test is limited (eq. 11 puts joint 4's own line for fig. 3d at
    # sin(12 deg) M4 = 0.104 rad/s, just below joint 6's).
    limits = [10.0] * 6
    limits[limited_joint] = limit
    p = params(rate_limits=tuple(limits))
    border = fraction * limit
    assert border == pytest.approx(0.0868 if axis == 0 else 0.1063, abs=1e-3)
    for factor, scaled in ((0.99, False), (1.01, True)):
        twist = np.zeros(6)
        twist[axis] = factor * border
        out = mut.solve_step(q, twist, p, mut.StepMemory())
        if scaled:
            assert out.scale < 1.0
            assert abs(out.rates[limited_joint]) == pytest.approx(limit)
        else:
            assert out.scale == 1.0
            assert abs(out.rates[limited_joint]) < limit


def test_full_arm_step_gives_the_commanded_twist():
    # Eqs. 1-2: joints 1-3 move the wrist centre and their hand rotation w123 is subtracted,
    # so J(q) q_dot = G * commanded twist for a general command at a regular pose.
    rng = np.random.default_rng(5)
    p = params()
    for _ in range(50):
        q = np.radians(
            [
                rng.uniform(-90, 90),
                rng.uniform(10, 60),
                rng.uniform(30, 120),
                rng.uniform(-90, 90),
                rng.uniform(20, 80),
                rng.uniform(-90, 90),
            ]
        )
        twist = rng.normal(size=6) * [0.3, 0.3, 0.3, 0.05, 0.05, 0.05]
        out = mut.solve_step(q, twist, p, mut.StepMemory())
        assert out.status == 0
        assert np.max(np.abs(out.rates)) <= 0.5 + 1e-12
        np.testing.assert_allclose(
            kinematics.hand_twist(q, out.rates), out.scale * twist, atol=1e-12
        )


def test_linear_command_at_the_elbow_singularity_is_bounded():
    # theta3 = 0 (the arm starts straight, as in the paper): a command along the lost
    # direction gives no motion along it and no blow-up; the reachable part is executed.
    q = np.radians([0, 30, 0, 0, 40, 0])
    p = params()
    J = kinematics.wrist_centre_jacobian(q)
    U, S, _ = np.linalg.svd(J)
    lost = U[:, 2]
    R = kinematics.hand_rotation(q)
    twist = np.concatenate([np.zeros(3), R.T @ (0.05 * lost)])
    out = mut.solve_step(q, twist, p, mut.StepMemory())
    assert out.status & mut.STATUS_ARM_DAMPED
    assert np.all(np.isfinite(out.rates))
    np.testing.assert_allclose(out.rates, np.zeros(6), atol=1e-12)
    # A reachable command (across the arm) is executed exactly.
    across = U[:, 0]
    twist = np.concatenate([np.zeros(3), R.T @ (0.05 * across)])
    out = mut.solve_step(q, twist, p, mut.StepMemory())
    np.testing.assert_allclose(kinematics.hand_twist(q, out.rates), out.scale * twist, atol=1e-9)


def test_coordination_target_least_rotation():
    lower = np.radians([-160, -135, -150, -270, -95, -270])
    upper = -lower
    # Basic maneuver from theta4 = theta6 = 0: theta6* = +90 or -90 deg, a tie; the tie goes
    # to joint 5 moving positive (theta6 = +90, as the resolved-rate equations go).
    target, direction = mut.coordination_target(0.0, 0.0, 0.0, (0.5, 0.0), lower, upper)
    assert target == pytest.approx(math.pi / 2) and direction == 1
    # Fig. 9: |theta4| <= 135, theta4 = -130: +90 would need theta4 = -220, so -90 is chosen
    # (theta4 turns positive to -40, theta6 negative, joint 5 moves negative).
    lower4 = lower.copy()
    upper4 = upper.copy()
    lower4[3], upper4[3] = -135 * DEG, 135 * DEG
    target, direction = mut.coordination_target(-130 * DEG, 0.0, 0.0, (0.5, 0.0), lower4, upper4)
    assert target == pytest.approx(-math.pi / 2) and direction == -1
    # An oblique tilt (wx, wy) = (1, 1): theta6* = atan2(1, 1) = 45 deg from theta6 = 30 deg.
    target, direction = mut.coordination_target(0.0, 0.0, 30 * DEG, (1.0, 1.0), lower, upper)
    assert target == pytest.approx(45 * DEG) and direction == 1
    # No candidate fits: every target needs theta4 outside a tiny range.
    lower4[3], upper4[3] = -1 * DEG, 1 * DEG
    assert mut.coordination_target(0.0, 0.0, 0.0, (0.5, 0.0), lower4, upper4) is None


def run_steps(q, twist, p, n, scheme=None):
    """Controller + integrator loop of the paper (plain functions); the integrator's
    ``scheme`` is the config's unless given."""
    from wristdrake.station.integrator import integrate_step

    memory = mut.StepMemory()
    history = np.zeros(6)
    started = False
    qs, outs = [np.array(q, float)], []
    for _ in range(n):
        out = mut.solve_step(qs[-1], twist, p, memory)
        memory = out.memory
        q_new, history = integrate_step(
            qs[-1],
            out.rates,
            history,
            started,
            p.period,
            p.integrator if scheme is None else scheme,
            np.array(p.position_lower),
            np.array(p.position_upper),
        )
        started = True
        qs.append(q_new)
        outs.append(out)
    return np.array(qs), outs


@pytest.mark.parametrize("integrator", ["ab2", "euler"])
@pytest.mark.parametrize(
    "theta6_deg, tilt",
    [(0, (0.5, 0.0)), (30, (0.2, -0.3)), (-100, (0.0, 0.4)), (170, (-0.3, -0.1))],
)
def test_coordinated_move_lands_without_overshoot(integrator, theta6_deg, tilt):
    # Eq. 14 region: joints 4 and 6 at the maximum rate, equal and opposite, the hand still,
    # until joint 5's axis (sin theta6, cos theta6, 0) lies along the commanded tilt.
    p = params(method="coordinated", integrator=integrator)
    q0 = np.radians([0, 20, 40, 10, 0, theta6_deg])
    twist = np.array([tilt[0], tilt[1], 0, 0, 0, 0])
    target, _ = mut.coordination_target(q0[3], 0.0, q0[5], tilt, p.position_lower, p.position_upper)
    qs, outs = run_steps(q0, twist, p, 200)
    modes = np.array([o.mode for o in outs])
    n_coord = int(np.sum(modes == mut.MODE_COORDINATED))
    # It takes |d| / M steps (rounded up), M = 0.5 rad/s, h = 1/32 s.
    d = target - q0[5]
    assert n_coord == math.ceil(abs(d) / (0.5 * p.period) - 1e-9)
    theta6 = qs[: n_coord + 1, 5]
    # Monotone approach, never past the target.
    assert np.all(np.sign(np.diff(theta6)) * np.sign(d) >= 0)
    assert np.all((target - theta6) * np.sign(d) >= -1e-12)
    np.testing.assert_allclose(qs[n_coord, 5], target, atol=1e-12)
    # Joint 6 stays on target afterwards while joint 5 moves the hand (no AB2 drift back).
    np.testing.assert_allclose(qs[n_coord : n_coord + 10, 5], target, atol=1e-9)
    # theta4 + theta6 constant: at theta5 = 0 the hand does not move.
    np.testing.assert_allclose(
        qs[: n_coord + 1, 3] + qs[: n_coord + 1, 5], q0[3] + q0[5], atol=1e-12
    )
    R0 = kinematics.hand_rotation(q0)
    np.testing.assert_allclose(kinematics.hand_rotation(qs[n_coord]), R0, atol=1e-12)
    # Then the hand rotates about the commanded tilt axis.
    assert abs(qs[-1, 4]) > 10 * DEG
    for o in outs:
        assert np.all(np.abs(o.rates) <= 0.5 * (1 + 1e-12))


@pytest.mark.parametrize("told, used", [("ab2", "euler"), ("euler", "ab2")])
def test_a_config_naming_another_scheme_than_the_integrators_overshoots(told, used):
    """Why ``integrator`` must name the scheme downstream (and why a config alone says
    "euler", which fits a rate held over the period): the coordinated move's steps are
    sized for the named scheme, so under the other one joint 6 passes its target and the
    move takes longer (or, AB2 under a config saying euler, never ends)."""
    p = params(method="coordinated", integrator=told)
    q0 = np.radians([0, 20, 40, 10, 0, 30])
    tilt = (0.2, -0.3)
    twist = np.array([*tilt, 0, 0, 0, 0])
    target, _ = mut.coordination_target(q0[3], 0.0, q0[5], tilt, p.position_lower, p.position_upper)
    # Matched: |d| / (M h) steps rounded up (M = 0.5 rad/s, h = 1/32 s), never past.
    steps = math.ceil(abs(target - q0[5]) / (0.5 * p.period) - 1e-9)
    ahead = np.sign(target - q0[5])

    def run(scheme):
        qs, outs = run_steps(q0, twist, p, 200, scheme=scheme)
        n = int(np.sum(np.array([o.mode for o in outs]) == mut.MODE_COORDINATED))
        return n, float(np.max((qs[:, 5] - target) * ahead))

    n, past = run(told)
    assert n == steps and past <= 1e-12
    n, past = run(used)
    assert n > steps and past > 1e-3  # rad: 0.26 and 0.21 deg past the target (64 deg move)


def test_wz_only_and_zero_command_at_the_singularity():
    p = params(method="coordinated")
    # wz alone at theta5 = 0: eq. 5 gives theta6_dot = wz, nothing else; no coordination.
    out = mut.solve_step(np.zeros(6), [0, 0, 0.3, 0, 0, 0], p, mut.StepMemory())
    assert out.mode == mut.MODE_RESOLVED_RATE
    np.testing.assert_allclose(out.rates, [0, 0, 0, 0, 0, 0.3], atol=1e-15)
    # A zero command holds every joint.
    out = mut.solve_step(np.zeros(6), np.zeros(6), p, mut.StepMemory())
    assert out.status == mut.STATUS_HOLD and not np.any(out.rates)


def test_non_finite_input_faults_and_recovers():
    p = params(method="coordinated")
    q = np.radians([0, 20, 40, 0, 30, 0])
    bad = mut.solve_step(q, [np.nan, 0, 0, 0, 0, 0], p, mut.StepMemory())
    assert bad.fault == mut.FAULT_TWIST_NOT_FINITE and not np.any(bad.rates)
    bad = mut.solve_step(q * np.array([1, 1, 1, 1, np.inf, 1]), [0.1, 0, 0, 0, 0, 0], p, bad.memory)
    assert bad.fault == mut.FAULT_POSITIONS_NOT_FINITE and not np.any(bad.rates)
    good = mut.solve_step(q, [0.1, 0, 0, 0, 0, 0], p, bad.memory)
    assert good.fault == mut.FAULT_NONE and np.any(good.rates)
