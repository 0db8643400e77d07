"""limit_aware's approach to a joint limit: finite time, bounded deceleration, the exact path.

The rule (resolved_rate.limit_step): one step toward a limit moves a joint at most
min(h sqrt(2 a r), r - LIMIT_MARGIN), a = M / LIMIT_BRAKE_TIME, r the room left. The
numbers below are computed by hand from that rule and from the continuous motion it
discretises (cruise at the commanded rate v, then brake at a: the joint arrives
(r0 - v^2 / (2 a)) / v + v / a after the start).
"""

import dataclasses
import math

import numpy as np
import pytest

from wristdrake.apps import soak
from wristdrake.control import resolved_rate as rr
from wristdrake.control.config import ControllerConfig

H = 1.0 / 32.0


def _config(**kw):
    base = dict(
        method="resolved_rate",
        integrator="euler",
        limit_aware=True,
        rate_limits=(2.0,) * 6,
        dead_band=0.1,
        period=H,
        position_lower=(-3.0,) * 6,
        position_upper=(3.0,) * 6,
    )
    base.update(kw)
    return ControllerConfig(**base)


def test_limit_step_by_hand():
    # M = 1 rad/s, h = 1/32 s: a = 1 / 0.125 = 8 rad/s^2.
    assert rr.limit_step(0.05, 1.0, H) == pytest.approx(math.sqrt(0.8) / 32.0, rel=1e-15)
    # The room from which a joint at M just brakes to rest: M^2 / (2 a) = 1/16 rad, where
    # the allowed step is the rate limit's own, M h (so farther away nothing changes).
    assert rr.limit_step(0.0625, 1.0, H) == pytest.approx(H, rel=1e-15)
    # Close in, the step covers the room to LIMIT_MARGIN exactly (sqrt(1.6e-3) / 32 =
    # 1.25e-3 would pass it) ...
    assert rr.limit_step(1e-4, 1.0, H) == 1e-4 - rr.LIMIT_MARGIN
    # ... and within LIMIT_MARGIN (or past the limit) the joint may not move toward it.
    assert rr.limit_step(0.5 * rr.LIMIT_MARGIN, 1.0, H) == 0.0
    assert rr.limit_step(-1.0, 1.0, H) == 0.0


def test_the_approach_from_the_braking_room_takes_the_steps_computed_by_hand():
    # From r0 = 1/16 rad (M = 1 rad/s, h = 1/32 s, a = 8 rad/s^2) the steps
    # sqrt(16 r) / 32 are, by hand: 0.03125, 0.02210, then the last 0.00915 rad (the room
    # left, less LIMIT_MARGIN; sqrt(16 x 0.00915) / 32 = 0.01196 would pass it): 3 steps,
    # within the proof's bound of sqrt(2 r0 / a) / h = 4 steps and the last one. The
    # former rule (a quarter of the room a step) was still 0.0625 * 0.75^3 = 0.026 rad
    # short then.
    r, steps, made = 0.0625, 0, []
    while r > rr.LIMIT_MARGIN:
        made.append(rr.limit_step(r, 1.0, H))
        r -= made[-1]
        steps += 1
    assert r == pytest.approx(rr.LIMIT_MARGIN, rel=1e-6)
    assert steps == 3
    np.testing.assert_allclose(made, [0.03125, 0.02210, 0.00915], atol=1e-5)


@pytest.mark.parametrize("integrator", ["euler", "ab2"])
def test_a_joint_driven_into_its_limit_arrives_when_computed_by_hand(integrator):
    # A pure wz command turns joint 6 alone (eqs. 3-5 with w456 = (0, 0, wz) and
    # theta5 != 0: theta4_dot = theta5_dot = 0, theta6_dot = wz). v = 1 rad/s,
    # M = 2 rad/s so a = 16 rad/s^2, room r0 = 0.5 rad: cruise (0.5 - 1/32) / 1 =
    # 0.46875 s, brake 1 / 16 = 0.0625 s: at the limit (less LIMIT_MARGIN) at 0.53125 s.
    q0 = np.array([0.1, -0.2, 0.3, 0.4, 0.5, 0.2])
    upper = (3.0, 3.0, 3.0, 3.0, 3.0, 0.7)
    config = _config(integrator=integrator, position_upper=upper)
    trace = soak.run_loop(q0, [(0.0, np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0]))], config, 64)
    room = 0.7 - trace.q[:, 5]
    assert np.all(room > 0.0)  # strictly inside, every sample
    arrived = np.flatnonzero(room <= rr.LIMIT_MARGIN * (1 + 1e-6))
    assert arrived.size and trace.t[arrived[0]] == pytest.approx(0.53125, abs=2 * H)
    assert room[-1] == pytest.approx(rr.LIMIT_MARGIN, rel=1e-6)  # and stays there
    np.testing.assert_allclose(trace.q[:, :5], np.tile(q0[:5], (len(trace.t), 1)), atol=1e-15)
    # Bounded deceleration: the rate the steps make falls by at most 2 a h = 1 rad/s
    # a step (plus LIMIT_MARGIN / h on the last).
    made = np.diff(trace.q[:, 5]) / H
    assert np.min(np.diff(made)) >= -(1.0 + rr.LIMIT_MARGIN / H) - 1e-12
    assert np.max(made) == pytest.approx(1.0, rel=1e-12)  # the cruise is untouched


@pytest.mark.parametrize("integrator", ["euler", "ab2"])
def test_the_hand_keeps_the_commanded_direction_into_the_limit(integrator):
    # A constant hand rotation w with joint 5's limit near: every step's hand twist
    # J(q) v is parallel to the command (soak's direction invariant, Drake-free
    # Jacobian), while the hand slows and stops with joint 5 LIMIT_MARGIN short.
    q0 = np.array([0.0, 0.0, 0.0, 0.3, 0.4, -0.2])
    lim = (3.0, 3.0, 3.0, 3.0, 0.6, 3.0)
    config = _config(integrator=integrator, position_upper=lim)
    twist = np.array([0.4, -0.3, 0.0, 0.0, 0.0, 0.0])
    trace = soak.run_loop(q0, [(0.0, twist)], config, 192)
    result = soak.check_invariants(
        trace,
        rate_limits=config.rate_limits,
        lower=config.position_lower,
        upper=config.position_upper,
        period=H,
        coordination_band=config.coordination_band,
        limit_aware=True,
    )
    assert result["violations"] == []
    assert result["limit_slowed_steps"] > 0 and result["direction_steps"] > 100
    assert result["max_direction_error_rad"] < 1e-9
    rooms = np.minimum(np.array(lim) - trace.q, trace.q + 3.0)
    assert np.all(rooms > 0.0)
    assert np.min(rooms[-1]) == pytest.approx(rr.LIMIT_MARGIN, rel=1e-6)
    assert np.argmin(rooms[-1]) == 4  # joint 5
    np.testing.assert_allclose(trace.q[-1], trace.q[-2], atol=1e-15)


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("method", ["resolved_rate", "coordinated"])
@pytest.mark.parametrize("integrator", ["euler", "ab2"])
def test_random_commands_keep_every_joint_strictly_inside(seed, method, integrator):
    """Random commands (soak.random_schedule: huge, non-finite, reversing) on tight
    limits (+-0.5 rad, so joints keep meeting them): every invariant of soak holds with
    limit_aware, and no joint that starts inside ever reaches a limit."""
    rng = np.random.default_rng(seed)
    limits = tuple(rng.uniform(0.5, 2.0, 6))
    config = _config(
        method=method,
        integrator=integrator,
        rate_limits=limits,
        position_lower=(-0.5,) * 6,
        position_upper=(0.5,) * 6,
    )
    q0 = rng.uniform(-0.45, 0.45, 6)
    segments = soak.random_schedule(rng, 6.0, limits, shortest=0.2, longest=1.0)
    trace = soak.run_loop(q0, segments, config, int(6.0 / H))
    result = soak.check_invariants(
        trace,
        rate_limits=limits,
        lower=config.position_lower,
        upper=config.position_upper,
        period=H,
        coordination_band=config.coordination_band,
        limit_aware=True,
    )
    assert result["violations"] == []
    assert np.all(np.abs(trace.q) < 0.5)
    # The joints really meet the limits (within what two steps can cover).
    assert np.min(0.5 - np.abs(trace.q)) < 2 * H * max(limits)


def test_far_from_every_limit_nothing_changes():
    # Rooms of at least 8 rad against the braking room M LIMIT_BRAKE_TIME / 2 = 0.125 rad
    # (M = 2 rad/s), even for AB2's largest step 2 M h: limit_aware gives the same rates.
    rng = np.random.default_rng(7)
    for _ in range(50):
        aware = _config(
            integrator=str(rng.choice(["euler", "ab2"])),
            position_lower=(-10.0,) * 6,
            position_upper=(10.0,) * 6,
        )
        plain = dataclasses.replace(aware, limit_aware=False)
        q = rng.uniform(-2.0, 2.0, 6)
        twist = rng.normal(size=6)
        memory = rr.StepMemory(clean_rates=rng.uniform(-2, 2, 6), pending=np.zeros(6), started=True)
        a = rr.solve_step(q, twist, aware, memory)
        b = rr.solve_step(q, twist, plain, memory)
        np.testing.assert_allclose(a.rates, b.rates, rtol=1e-15, atol=0.0)
        assert a.status == b.status


def test_the_compiled_rule_is_the_same():
    # The one rule compiled (numba) against its plain-Python self (fast.plain), at the
    # edges too (no room, exactly LIMIT_MARGIN, just above it).
    fast = pytest.importorskip("wristdrake.kernel")
    if not fast.AVAILABLE:
        pytest.skip("numba is not installed (or WRISTDRAKE_NO_JIT is set)")
    rng = np.random.default_rng(3)
    for room in np.concatenate([rng.uniform(-0.1, 1.0, 200), [0.0, rr.LIMIT_MARGIN, 2e-9]]):
        M = float(rng.uniform(0.1, 5.0))
        assert rr.limit_step(room, M, H) == pytest.approx(
            fast.plain(rr.limit_step)(room, M, H), rel=1e-15, abs=0.0
        )
