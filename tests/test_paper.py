"""End-to-end runs of the paper's maneuvers (examples/*.yaml), asserting its results."""

import math

import numpy as np
import pytest

from wristdrake.analysis import metrics as analysis
from wristdrake.arms import kinematics
from wristdrake.control.resolved_rate import MODE_COORDINATED, MODE_RESOLVED_RATE
from wristdrake.scenarios import catalog as examples_index

H = 1 / 32
M = 0.5  # rad/s, the paper's wrist rate limit


def reversal_times(log, joint):
    v = log.v[:, joint]
    nz = np.abs(v) > 1e-9
    t, v = log.t[nz], v[nz]
    return t[1:][np.sign(v[1:]) != np.sign(v[:-1])]


def test_basic_maneuver_resolved_rate_fig_4(run_example):
    log = run_example("basic_resolved_rate")
    deg = np.degrees(log.q)
    # Fig. 4a: "joints 4 and 6 counterrotate until slightly beyond 3 sec": until 3 s joint 4
    # runs at -M and joint 6 at +M.
    before = log.t < 3.0
    np.testing.assert_allclose(log.v[before, 3], -M, atol=1e-9)
    np.testing.assert_allclose(log.v[before, 5], M, atol=1e-9)
    # "... at which time an undesirable oscillation occurs": joint 4's rate reverses several
    # times, all within 3.0-3.5 s.
    rev = reversal_times(log, 3)
    assert len(rev) >= 4
    assert 3.0 < rev.min() and rev.max() < 3.5
    # Fig. 4b: theta4 moves to -90 deg, theta6 to +90 deg; theta5 tilts to its 95 deg limit.
    assert deg[-1, 3] == pytest.approx(-90, abs=0.5)
    assert deg[-1, 5] == pytest.approx(90, abs=0.5)
    assert deg[-1, 4] == pytest.approx(95, abs=1e-9)
    # Fig. 5: the tip follows the ideal Y-Z path (small x oscillation) about 3 s late.
    m = analysis.analyze(log)
    assert m.path_deviation_m < 1e-3
    assert 3.0 < m.lag_s < 3.4
    assert 0 < np.max(np.abs(log.tip[:, 0])) < 1e-3


def test_basic_maneuver_coordinated_fig_7(run_example):
    log = run_example("basic_coordinated")
    # Fig. 7: no oscillation at all.
    assert analysis.rate_reversals(log.v, [M] * 6) == [0] * 6
    # The coordinated movement lasts pi/2 / M = 3.14 s (rounded up to whole steps), then the
    # resolved-rate equations take over.
    coordinated = log.t[log.mode == MODE_COORDINATED]
    assert coordinated.max() == pytest.approx(math.ceil((math.pi / 2) / (M * H)) * H - H)
    assert np.all(log.mode[log.t > coordinated.max()] == MODE_RESOLVED_RATE)
    # During it the hand is still: the tip does not move (to rounding).
    still = log.tip[log.t <= coordinated.max() + H]
    assert np.max(np.linalg.norm(still - log.tip[0], axis=1)) < 1e-12
    # Fig. 5: the probe tip moves exactly as in the ideal maneuver (sub-millimetre; in fact
    # to rounding), delayed by pi/2 / 0.5 s plus at most two steps.
    m = analysis.analyze(log)
    assert m.path_deviation_m < 1e-6
    assert math.pi - 0.01 < m.lag_s < math.pi + 2 * H
    assert np.max(np.abs(log.tip[:, 0])) < 1e-12  # x_tip stays 0 (ideal)
    assert np.degrees(log.q[-1, 4]) == pytest.approx(95, abs=1e-9)
    assert m.completed


def test_dead_band_trade_off_fig_6(run_example):
    # Fig. 6: a small eta oscillates, a larger one removes the oscillation but moves the
    # probe tip (x, ideally 0) more and more.
    x_max, reversals = {}, {}
    for eta in ("1e-5", "1e-4", "1e-3", "1e-2", "1e-1"):
        log = run_example(f"dead_band_{eta}")
        x_max[eta] = np.max(np.abs(log.tip[:, 0]))
        reversals[eta] = len(reversal_times(log, 3))
    assert reversals["1e-5"] >= 4 and reversals["1e-4"] >= 2
    assert reversals["1e-3"] == reversals["1e-2"] == reversals["1e-1"] == 0
    assert x_max["1e-3"] < x_max["1e-2"] < x_max["1e-1"]
    assert x_max["1e-1"] > 5e-3  # several millimetres of uncommanded motion at eta = 0.1


def test_theta4_limit_resolved_rate_fails_fig_8(run_example):
    log = run_example("theta4_limit_resolved_rate")
    deg = np.degrees(log.q)
    # "theta4 varies from -130 deg to -135 deg and stops."
    assert deg[:, 3].min() == pytest.approx(-135, abs=1e-9)
    # 5 deg at 28.6 deg/s: at the limit after 0.175 s (to the step), and held there
    # (within the oscillation near 3 s, which knocks it off by about a step).
    reached = log.t[np.argmax(deg[:, 3] <= -135 + 1e-9)]
    assert reached == pytest.approx(math.radians(5) / M, abs=H)
    assert np.all(deg[log.t >= reached, 3] < -133)
    assert deg[-1, 3] == pytest.approx(-135, abs=1e-9)
    m = analysis.analyze(log)
    assert not m.completed
    assert m.orientation_error_deg > 30  # the hand turned about an axis nobody commanded


def test_theta4_limit_coordinated_completes_fig_9(run_example):
    log = run_example("theta4_limit_coordinated")
    deg = np.degrees(log.q)
    # "theta4 varies positively and theta6 negatively to accomplish the commanded movement."
    assert np.all(np.diff(deg[:, 3]) >= -1e-9) and deg[-1, 3] == pytest.approx(-40, abs=1e-6)
    assert np.all(np.diff(deg[:, 5]) <= 1e-9) and deg[-1, 5] == pytest.approx(-90, abs=1e-6)
    assert deg[-1, 4] == pytest.approx(-95, abs=1e-9)  # joint 5 at its limit, moving negative
    # The hand ends rotated 95 deg about X6 from where it started, as commanded.
    R0 = kinematics.hand_rotation(log.q[0])
    c, s = math.cos(math.radians(95)), math.sin(math.radians(95))
    Rx = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    np.testing.assert_allclose(kinematics.hand_rotation(log.q[-1]), R0 @ Rx, atol=1e-9)
    m = analysis.analyze(log)
    assert m.completed and m.path_deviation_m < 1e-6


# Every paper maneuver shipped in examples/ (the top folder; dead_band.yaml by its names).
@pytest.mark.parametrize("name", [n for n in examples_index.scenario_names() if "/" not in n])
def test_limits_hold_in_every_run(run_example, name):
    log = run_example(name)
    limits = log.rate_limits
    assert np.all(np.abs(log.v) <= limits * (1 + 1e-12))
    assert np.all(log.q >= log.lower - 1e-12) and np.all(log.q <= log.upper + 1e-12)
    assert np.all(np.isfinite(log.q)) and np.all(np.isfinite(log.v))
    # The tip logged from the plant equals the closed form of eq. A1.
    np.testing.assert_allclose(
        log.tip, [kinematics.probe_tip_position(q) for q in log.q], atol=1e-12
    )
