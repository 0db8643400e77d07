"""analysis.tube_bound: which starts any controller can pass without lag in the tube.

Sources of truth: the Z-Y-Z wrist's geometry (the hand's Z6 lies on the great circle
through joint 4's axis at azimuth theta4) and runs of the controller itself: the
bound is optimistic, so it must allow every start the controller passes without lag,
and refuse starts where joint 4's rate limit alone rules it out.
"""

import math

import numpy as np
import pytest

from wristdrake.analysis import tube_bound
from wristdrake.control import resolved_rate as rr

DEG = math.pi / 180
TWO_STEPS = 2 / 32


def _start(theta5_deg, phi_deg):
    q0 = np.radians([0, 30, 60, 0, theta5_deg, 0])
    phi = phi_deg * DEG
    return q0, np.array([0.5 * math.cos(phi), 0.5 * math.sin(phi), 0.0])


@pytest.mark.parametrize("theta5_deg, phi_deg, eps_deg", [(9, -82, 2), (6, -85, 1), (9, -87, 1)])
def test_the_bound_allows_what_the_chord_achieves(theta5_deg, phi_deg, eps_deg):
    # test_tolerance's chord cases: the controller passes these without lag.
    q0, w = _start(theta5_deg, phi_deg)
    assert tube_bound.tube_no_lag_possible(q0, w, eps_deg * DEG, 0.5, 2.5, lag_s=TWO_STEPS)


@pytest.mark.parametrize("theta5_deg, phi_deg", [(9, -82), (6, -85), (3, -89)])
def test_without_a_tube_the_swing_rules_out_no_lag(theta5_deg, phi_deg):
    """eps = 0: joint 4 must follow the exact path's azimuth of Z6, which swings by
    nearly pi within a few tenths of a second at these passes (0.05-1.25 deg): its
    rate, |w| sin(...) / sin(theta5) ~ |w| / sin(delta) at the closest approach, is
    many times 0.5 rad/s."""
    q0, w = _start(theta5_deg, phi_deg)
    delta, _ = rr.path_closest_approach(rr.forearm_axis_in_hand(q0[4], q0[5]), w)
    assert 0.5 / math.sin(delta) > 20
    assert not tube_bound.tube_no_lag_possible(q0, w, 0.0, 0.5, 2.5, lag_s=TWO_STEPS)


def test_a_start_at_the_closest_approach_cannot_cut_in_time():
    """At the closest approach the chord lies across joint 4's line: reaching it
    turns joint 4 by about asin(sin delta / sin theta5) = 80 deg, 2.8 s at
    0.5 rad/s, while the reference leaves the tube within 0.1 s."""
    q0, w = _start(1.0, -10.0)  # theta5 = 1 deg, the path about 80 deg off joint 5's
    delta, psi = rr.path_closest_approach(rr.forearm_axis_in_hand(q0[4], q0[5]), w)
    assert abs(psi) < 0.2 and math.asin(math.sin(delta) / math.sin(1.0 * DEG)) > 70 * DEG
    assert not tube_bound.tube_no_lag_possible(q0, w, 1.05 * delta, 0.5, 2.5, lag_s=TWO_STEPS)


def test_the_bound_grows_with_eps_and_with_the_rate():
    rng = np.random.default_rng(7)
    for _ in range(6):
        q0 = np.radians([0, 30, 60, 0, rng.uniform(-10, 10), rng.uniform(-180, 180)])
        phi = rng.uniform(-math.pi, math.pi)
        w = np.array([0.5 * math.cos(phi), 0.5 * math.sin(phi), 0.0])
        seen = [tube_bound.tube_no_lag_possible(q0, w, e * DEG, 0.5, 1.0) for e in (0.5, 1, 2, 5)]
        assert seen == sorted(seen)  # once possible, possible for every wider tube
        if not seen[1]:
            continue
        assert tube_bound.tube_no_lag_possible(q0, w, 1 * DEG, 5.0, 1.0)
    # A huge tube (beyond the path's whole tilt) is always possible.
    assert tube_bound.tube_no_lag_possible(*_start(3, -89), 20 * DEG, 0.5, 1.0)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"eps": math.nan}, "eps must be a finite number >= 0, got nan"),
        ({"eps": -0.1}, "eps must be a finite number >= 0"),
        ({"rate_limit4": -0.5}, "rate_limit4 must be a finite number > 0, got -0.5"),
        ({"rate_limit4": math.inf}, "rate_limit4 must be a finite number > 0, got inf"),
        ({"until_s": -1.0}, "until_s must be a finite number >= 0, got -1.0"),
        ({"until_s": math.nan}, "until_s must be a finite number >= 0, got nan"),
        ({"w": [math.nan, 0.0, 0.0]}, "w must be three finite rates"),
        ({"q0": [0.0] * 5}, "q0 must be six finite angles"),
        ({"lower4": 1.0}, "must lie within [lower4, upper4]"),
    ],
)
def test_bad_inputs_are_named(kwargs, message):
    q0, w = _start(6, -85)
    args = {"q0": q0, "w": w, "eps": 1 * DEG, "rate_limit4": 0.5, "until_s": 1.0}
    args.update(kwargs)
    with pytest.raises(ValueError) as err:
        tube_bound.tube_no_lag_possible(**args)
    assert message in str(err.value)


def test_a_tube_of_a_right_angle_or_more_holds_every_path():
    # Every Z6 lies within pi/2 of every great circle through joint 4's axis.
    q0, w = _start(1.0, -10.0)
    for eps in (math.pi / 2, math.pi, 10.0):
        assert tube_bound.tube_no_lag_possible(q0, w, eps, 0.5, 2.5)


def test_a_fast_joint_4_costs_no_more_than_a_slow_one():
    """With joint 4 at 100 rad/s the bound's grid stops at 2 pi from the start (every
    circle reached twice): the answer is possible (joint 4 can follow the swing)."""
    q0, w = _start(6, -85)
    assert tube_bound.tube_no_lag_possible(q0, w, 0.0, 100.0, 2.5, lag_s=TWO_STEPS)
