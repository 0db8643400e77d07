"""Rate-limiting borderlines (paper eqs. 9-12, fig. 3) against the controller itself."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydrake.systems.analysis import Simulator

import wristdrake.analysis.borderlines as mut
from wristdrake.control import resolved_rate as rr
from wristdrake.control.controller import ControllerConfig, WristRateController

DEG = math.pi / 180.0
BIG = 1e3  # rad/s: a limit that never binds


def test_paper_examples():
    # Paper p. 3, fig. 3a: theta6 = 0, theta5 = 10 deg -> about 17 % of M4 (sin 10 deg).
    np.testing.assert_allclose(mut.wx_joint4(10 * DEG, 0.0), math.sin(10 * DEG), rtol=1e-12)
    assert round(100 * mut.wx_joint4(10 * DEG, 0.0)) == 17
    # Paper p. 4, fig. 3b: the same point, joint 6: also about 17 % (tan 10 deg = 0.176).
    np.testing.assert_allclose(mut.wx_joint6(10 * DEG, 0.0), math.tan(10 * DEG), rtol=1e-12)
    assert abs(100 * mut.wx_joint6(10 * DEG, 0.0) - 17) < 1
    # Paper p. 4, fig. 3d: M6 = 0.5 rad/s, theta6 = 90, theta5 = 12 deg -> |wy| < ~0.1 rad/s.
    np.testing.assert_allclose(
        0.5 * mut.wy_joint6(12 * DEG, 90 * DEG), 0.5 * math.tan(12 * DEG), rtol=1e-12
    )
    assert abs(0.5 * mut.wy_joint6(12 * DEG, 90 * DEG) - 0.1) < 0.01


def test_formulas_and_no_coupling():
    # Eqs. 9-12 as written in the paper; inf where the command does not reach the joint.
    t5, t6 = 25 * DEG, 40 * DEG
    np.testing.assert_allclose(mut.wx_joint4(t5, t6), math.sin(t5) / math.cos(t6))
    np.testing.assert_allclose(mut.wx_joint6(t5, t6), math.tan(t5) / math.cos(t6))
    np.testing.assert_allclose(mut.wy_joint4(t5, t6), math.sin(t5) / math.sin(t6))
    np.testing.assert_allclose(mut.wy_joint6(t5, t6), math.tan(t5) / math.sin(t6))
    assert mut.wx_joint4(t5, 90 * DEG) == math.inf  # cos theta6 = 0: wx does not turn joint 4
    assert mut.wy_joint6(t5, 0.0) == math.inf  # sin theta6 = 0: wy does not turn joint 6
    # Arrays in, arrays out (fig. 3 curves); symmetric in the signs of theta5, theta6.
    curve = mut.wx_joint4(np.radians([5, 10, -10]), -30 * DEG)
    np.testing.assert_allclose(curve[1], curve[2])
    assert curve.shape == (3,)


def test_dead_band_matches_eq6():
    # Eq. 6: |sin theta5| < eta counts as eta, so theta5 = 0 gives eta / |cos theta6|.
    np.testing.assert_allclose(
        mut.wx_joint4(0.0, 30 * DEG, dead_band=1e-2), 1e-2 / math.cos(30 * DEG)
    )
    with pytest.raises(ValueError, match="dead_band"):
        mut.wx_joint4(0.1, 0.1, dead_band=1.5)
    with pytest.raises(ValueError, match="axis"):
        mut.largest_unscaled_command("wz", 0.1, 0.1, [0.5] * 6)
    with pytest.raises(ValueError, match="joint"):
        mut.borderline("wx", 5, 0.1, 0.1)
    with pytest.raises(ValueError, match="rate_limits"):
        mut.largest_unscaled_command("wx", 0.1, 0.1, [0.5] * 5)


def _limits(m4, m5, m6):
    return (0.5, 0.5, 0.5, m4, m5, m6)


# Position limits out of reach of every pose drawn here (theta6 up to 179 deg): the
# scale measured is eq. 13's alone, not limit_aware's braking near a limit (which at
# +-pi, 3 deg from theta6 = -177 deg, scaled a 1 rad/s command to 0.92).
POSITION_LOWER = (-2 * math.pi,) * 6
POSITION_UPPER = (2 * math.pi,) * 6


def _scale_from_solve_step(q, twist, limits):
    p = ControllerConfig(
        method="resolved_rate",
        rate_limits=limits,
        position_lower=POSITION_LOWER,
        position_upper=POSITION_UPPER,
    )
    return rr.solve_step(np.asarray(q), np.asarray(twist), p, rr.StepMemory()).scale


def _scale_from_controller(q, twist, limits):
    """The `scale` output of a WristRateController after its first update."""
    controller = WristRateController(
        ControllerConfig(
            method="resolved_rate",
            rate_limits=limits,
            position_lower=POSITION_LOWER,
            position_upper=POSITION_UPPER,
        )
    )
    context = controller.CreateDefaultContext()
    controller.GetInputPort("commanded_twist").FixValue(context, twist)
    controller.GetInputPort("joint_positions").FixValue(context, q)
    simulator = Simulator(controller, context)
    simulator.AdvanceTo(1e-3)  # the periodic update at t = 0 has run
    return float(controller.GetOutputPort("scale").Eval(context)[0])


# (panel, theta5 deg, theta6 deg): each paper eq. with the other joints' limits lifted.
CASES = [
    ("a", 10.0, 0.0),
    ("a", 30.0, 50.0),
    ("b", 10.0, 0.0),
    ("b", 40.0, -20.0),
    ("c", 12.0, 90.0),
    ("c", 20.0, 35.0),
    ("d", 12.0, 90.0),
    ("d", 45.0, 120.0),
]


@pytest.mark.parametrize("panel,theta5_deg,theta6_deg", CASES)
def test_controller_scales_just_over_the_line(panel, theta5_deg, theta6_deg):
    # Paper eqs. 9-12 against the LeafSystem: 0.1 % under the line the command passes
    # unscaled (scale 1); 0.1 % over it the controller scales by 1 / 1.001 (eq. 13).
    function, axis, joint, _ = mut.PANELS[panel]
    M = 0.5
    limits = _limits(M if joint == 4 else BIG, BIG, M if joint == 6 else BIG)
    t5, t6 = theta5_deg * DEG, theta6_deg * DEG
    line = M * function(t5, t6)
    q = [0.0, 0.0, 0.0, 0.3, t5, t6]
    k = 0 if axis == "wx" else 1
    for factor, expected in ((0.999, 1.0), (1.001, 1.0 / 1.001)):
        twist = np.zeros(6)
        twist[k] = -factor * line if panel in "bd" else factor * line  # either sign
        np.testing.assert_allclose(_scale_from_controller(q, twist, limits), expected, rtol=1e-9)


@settings(max_examples=60, deadline=None)
@given(
    theta5_deg=st.floats(0.5, 89.0),
    theta6_deg=st.floats(-179.0, 179.0),
    axis=st.sampled_from(["wx", "wy"]),
    m4=st.floats(0.1, 2.0),
    m5=st.floats(0.1, 2.0),
    m6=st.floats(0.1, 2.0),
)
def test_largest_unscaled_command_matches_solve_step(theta5_deg, theta6_deg, axis, m4, m5, m6):
    # With every wrist limit in play, the combined line (eqs. 3, 9-12) is where eq. 13
    # starts scaling: 0.01 % under it G = 1, 0.01 % over it G = 1 / 1.0001.
    limits = _limits(m4, m5, m6)
    t5, t6 = theta5_deg * DEG, theta6_deg * DEG
    line = mut.largest_unscaled_command(axis, t5, t6, limits)
    k = 0 if axis == "wx" else 1
    q = [0.0, 0.0, 0.0, -0.2, t5, t6]
    for factor, expected in ((0.9999, 1.0), (1.0001, 1.0 / 1.0001)):
        twist = np.zeros(6)
        twist[k] = factor * line
        np.testing.assert_allclose(_scale_from_solve_step(q, twist, limits), expected, rtol=1e-9)


def test_the_combined_line_holds_where_a_limit_once_braked_the_command():
    # The case hypothesis found with the limits at +-pi (theta5 = 1 deg, theta6 = -177
    # deg, wx, every rate limit 1 rad/s): with the limits out of reach, eq. 13 alone.
    limits = _limits(1.0, 1.0, 1.0)
    t5, t6 = 1.0 * DEG, -177.0 * DEG
    line = mut.largest_unscaled_command("wx", t5, t6, limits)
    for factor, expected in ((0.9999, 1.0), (1.0001, 1.0 / 1.0001)):
        twist = np.zeros(6)
        twist[0] = factor * line
        q = [0.0, 0.0, 0.0, -0.2, t5, t6]
        np.testing.assert_allclose(_scale_from_solve_step(q, twist, limits), expected, rtol=1e-9)
