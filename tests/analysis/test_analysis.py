"""Error analysis on synthetic logs whose answers are known, and on the paper's runs."""

import dataclasses
import json
import math

import numpy as np
import pytest

import wristdrake.analysis.metrics as mut
from wristdrake.arms import kinematics
from wristdrake.scenarios import scenario as scen
from wristdrake.simulation import runner as simulation

DEG = math.pi / 180.0
H = 1.0 / 32.0
WX = 0.5  # rad/s, the paper's basic command
LIMITS = [0.5] * 6
LOWER = [x * DEG for x in (-160, -135, -150, -270, -95, -270)]
UPPER = [x * DEG for x in (160, 135, 150, 270, 95, 270)]
SEGMENTS = [(0.0, [WX, 0, 0, 0, 0, 0])]
R = kinematics.PROBE_LENGTH  # the tip circles the fixed wrist centre at this radius


def shifted_rotation(delay, duration, theta5_max=95 * DEG):
    """A run that rotates the hand about X6 exactly as commanded, ``delay`` s late.

    With theta4 = -90 deg and theta6 = +90 deg, Rz(theta4) Ry(theta5) Rz(theta6) =
    Rx(theta5), so theta5 = WX (t - delay) is the ideal motion delayed; at theta5 = 0
    that pose is the initial (zero) pose's hand, so the delay is a pure time shift.
    """
    t = np.arange(int(round(duration / H)) + 1) * H
    theta5 = np.clip(WX * (t - delay), 0.0, theta5_max)
    q = np.zeros((len(t), 6))
    q[:, 3], q[:, 4], q[:, 5] = -90 * DEG, theta5, 90 * DEG
    v = np.zeros_like(q)
    v[:, 4] = np.gradient(theta5, H)
    return t, q, v


def analyze(t, q, v, **kwargs):
    kwargs.setdefault("segments", SEGMENTS)
    return mut.analyze_run(
        t=t, q=q, v=v, rate_limits=LIMITS, lower=LOWER, upper=UPPER, period=H, **kwargs
    )


def test_pure_time_shift_gives_that_lag_and_no_deviation():
    t, q, v = shifted_rotation(delay=1.0, duration=4.0)
    m = analyze(t, q, v)
    # The shift is 1 s exactly; the path and the orientation are the ideal ones.
    np.testing.assert_allclose(m.lag_s, 1.0, atol=1e-3)
    assert m.path_deviation_m < 1e-6
    assert m.orientation_error_deg < 1e-4
    # At the same time the tip is 0.5 rad behind on a 188 mm circle: chord 2 R sin(0.25).
    np.testing.assert_allclose(m.max_error_m, 2 * R * math.sin(0.25), rtol=1e-6)
    # The run ends (t = 4 s) at 3 s of the ideal motion, with no limit in the way: stalled.
    assert m.completed is False and m.stopped_by_joint_limit is False
    np.testing.assert_allclose(m.progress, 3.0 / 4.0, atol=H / 8)
    assert m.rate_reversals == (0,) * 6 and m.oscillation is None
    # Joint 5 moves 0.5 rad/s x h per step: exactly its limit.
    np.testing.assert_allclose(m.max_motion_ratio, 1.0, rtol=1e-9)


def test_another_shift():
    t, q, v = shifted_rotation(delay=2.5, duration=5.0)
    np.testing.assert_allclose(analyze(t, q, v).lag_s, 2.5, atol=1e-3)


def test_ending_at_a_joint_limit_on_the_path_completes():
    # theta5 stops at its 95 deg limit at t = 1 + 95 deg / WX = 4.32 s: the hand is on
    # the ideal path and could only go on by pushing joint 5 past its limit.
    t, q, v = shifted_rotation(delay=1.0, duration=6.0)
    m = analyze(t, q, v)
    assert m.completed is True and m.stopped_by_joint_limit is True
    np.testing.assert_allclose(m.final_positions_deg[4], 95.0)


def test_ending_at_the_commanded_end_completes():
    # The command stops at 2 s; the run is 1 s late and has 2 s to spare.
    t, q, v = shifted_rotation(delay=1.0, duration=5.0, theta5_max=WX * 2.0)
    m = analyze(t, q, v, segments=[(0.0, [WX, 0, 0, 0, 0, 0]), (2.0, [0.0] * 6)])
    assert m.completed is True and m.stopped_by_joint_limit is False
    np.testing.assert_allclose(m.progress, 1.0)


def test_known_offset_gives_that_deviation():
    # The ideal tip path lies in the plane x = 0 (a circle about X through the wrist
    # centre): a tip displaced 3 mm along x is 3 mm from the path wherever it is.
    t, q, v = shifted_rotation(delay=1.0, duration=4.0)
    tip = np.array([kinematics.probe_tip_position(x) for x in q]) + [0.003, 0.0, 0.0]
    m = analyze(t, q, v, tip=tip)
    np.testing.assert_allclose(m.path_deviation_m, 0.003, rtol=1e-6)
    np.testing.assert_allclose(m.final_deviation_m, 0.003, rtol=1e-6)
    # 3 mm off the path at the end is within the 5 mm completion tolerance only if
    # the run had reached the end; it has not (stalled at 3 s of 4).
    assert m.completed is False


def test_offset_beyond_tolerance_does_not_complete():
    t, q, v = shifted_rotation(delay=1.0, duration=6.0)
    tip = np.array([kinematics.probe_tip_position(x) for x in q])
    tip[-1] += [0.006, 0.0, 0.0]  # 6 mm off at the end > 5 mm
    m = analyze(t, q, v, tip=tip)
    np.testing.assert_allclose(m.final_deviation_m, 0.006, rtol=1e-6)
    assert m.completed is False


def test_reversals_and_oscillation_of_a_flip_flop():
    # Joint 4 at -M, then +-M flips every step from t = 3 s (9 reversals, at the
    # Nyquist frequency 1 / (2 h) = 16 Hz), then zero.
    t = np.arange(257) * H
    v = np.zeros((257, 6))
    v[:96, 3] = -0.5
    v[96:105, 3] = 0.5 * (-1.0) ** np.arange(9)  # +0.5, -0.5, ... from t = 3 s
    v[:, 5] = 1e-6 * (-1.0) ** np.arange(257)  # noise far below 1e-3 M: no sign
    m = mut.oscillation_episodes(t, v, LIMITS)
    assert mut.rate_reversals(v, LIMITS) == [0, 0, 0, 9, 0, 0]
    assert len(m) == 1
    episode = m[0]
    assert episode.joint == 4 and episode.reversals == 9
    np.testing.assert_allclose([episode.start_s, episode.end_s], [3.0, 3.25])
    np.testing.assert_allclose(episode.frequency_hz, 16.0)
    np.testing.assert_allclose(episode.peak_to_peak_rad_s, 1.0)
    # Every step's swing of 2 M is undone by the next: the high-frequency measure is 1.
    np.testing.assert_allclose(mut.rate_high_frequency(v, LIMITS)[3], 1.0)
    assert mut.rate_high_frequency(v, LIMITS)[5] < 1e-5


def test_slow_reversals_and_steps_are_not_oscillation():
    # A 0.5 Hz sine crosses zero at 1, 2 and 3 s: 3 reversals, 1 s apart, no episode;
    # a step from -M to +M is one reversal with nothing undone.
    t = np.arange(129) * H
    v = np.zeros((129, 6))
    v[:, 3] = 0.5 * np.sin(math.pi * t)
    v[:, 5] = np.where(t < 2.0, -0.5, 0.5)
    assert mut.rate_reversals(v, LIMITS) == [0, 0, 0, 3, 0, 1]
    assert mut.oscillation_episodes(t, v, LIMITS) == []
    hf = mut.rate_high_frequency(v, LIMITS)
    assert hf[5] == 0.0
    # The largest swing undone is at a peak sampled exactly: A (1 - cos(pi h)) over 2 M.
    np.testing.assert_allclose(hf[3], (1 - math.cos(math.pi * H)) / 2, rtol=1e-9)


def test_bad_arrays_name_the_argument():
    t, q, v = shifted_rotation(delay=1.0, duration=2.0)
    with pytest.raises(ValueError, match="q must have shape"):
        analyze(t, q[:, :5], v)
    with pytest.raises(ValueError, match="rate_limits"):
        mut.analyze_run(
            t=t, q=q, v=v, segments=SEGMENTS, rate_limits=[0.5] * 5, lower=LOWER, upper=UPPER
        )
    with pytest.raises(ValueError, match="increasing"):
        analyze(t[::-1], q, v)
    q_bad = q.copy()
    q_bad[3, 2] = math.nan
    with pytest.raises(ValueError, match="q has a NaN"):
        analyze(t, q_bad, v)


def test_ideal_motion_is_the_se3_exponential():
    # A constant twist about X6 plus a velocity along Y6, from the zero pose, for 1 s:
    # the hand turns 0.5 rad about X and the wrist centre moves on a circle arc.
    ideal = mut.IdealMotion([(0.0, [0.5, 0, 0, 0, 0.1, 0])], np.zeros(6))
    Rt, pt = ideal.pose(1.0)
    c, s = math.cos(0.5), math.sin(0.5)
    np.testing.assert_allclose(Rt, [[1, 0, 0], [0, c, -s], [0, s, c]], atol=1e-12)
    # v = 0.1 m/s along the turning Y6 axis: radius 0.1 / 0.5 = 0.2 m, so
    # p - p0 = 0.2 (0, sin 0.5, 1 - cos 0.5).
    p0 = kinematics.wrist_centre_position(np.zeros(6))
    np.testing.assert_allclose(pt - p0, [0.0, 0.2 * s, 0.2 * (1 - c)], atol=1e-12)
    np.testing.assert_allclose(ideal.twist_at(0.5), [0.5, 0, 0, 0, 0.1, 0])


def test_basic_coordinated_run_lags_by_the_counter_rotation():
    # Paper results 4 (figs. 5, 7): the coordinated run follows the ideal path
    # exactly, late by the 90 deg counter-rotation at 0.5 rad/s: pi / 2 / 0.5 s; it
    # ends with joint 5 at its 95 deg limit (3.14 s + 95 deg / 0.5 rad/s = 6.46 s < 8 s).
    s = scen.load_scenario(
        text="""
duration: 8.0
controller: {method: coordinated}
"""
    )
    m = mut.analyze(simulation.simulate(s))
    assert m.path_deviation_m < 1e-6 and m.orientation_error_deg < 1e-4
    assert math.pi - H / 4 <= m.lag_s <= math.pi + 2 * H
    assert m.rate_reversals == (0,) * 6 and m.oscillation is None
    assert m.completed is True and m.stopped_by_joint_limit is True


def test_a_period_as_long_as_the_run_does_not_complete_without_moving():
    # Hostile input: an 8 s period in an 8 s run gives two samples and the hand never
    # moves; the two-step slack and the joint-limit rule (both for steps short against
    # the motion) must not call that completed.
    s = scen.load_scenario(
        text="""
duration: 8.0
controller: {method: coordinated, period: 8.0}
"""
    )
    log = simulation.simulate(s)
    np.testing.assert_array_equal(log.tip[0], log.tip[-1])
    m = mut.analyze(log)
    assert m.progress == 0.0 and m.completed is False


def test_example_analysis_of_a_log_csv_matches_the_run(tmp_path):
    # examples/analyze_my_run.py reads a log.csv back; the CSV holds floats exactly
    # (repr), so the metrics are those of the run itself.
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "examples" / "analyze_my_run.py"
    spec = importlib.util.spec_from_file_location("analyze_my_run", path)
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    s = scen.load_scenario(
        text="""
duration: 5.0
controller: {method: resolved_rate, dead_band: 1.0e-2}
"""
    )
    log = simulation.simulate(s)
    log.write_csv(tmp_path / "log.csv")
    from_csv = example.analyze_csv(s, tmp_path / "log.csv")
    direct = mut.analyze(log)
    for key in ("path_deviation_m", "lag_s", "orientation_error_deg", "max_error_m"):
        np.testing.assert_allclose(
            getattr(from_csv, key), getattr(direct, key), rtol=1e-12, err_msg=key
        )
    for key in ("rate_reversals", "completed", "oscillation"):
        assert getattr(from_csv, key) == getattr(direct, key), key


def _metrics_from_json(d):
    """A :class:`Metrics` holding the values of a metrics.json dict ``d``."""
    dynamic = None
    if "max_torque_ratio" in d:
        dynamic = mut.DynamicMetrics(
            **{f.name: tuple(d[f.name]) for f in dataclasses.fields(mut.DynamicMetrics)}
        )
    fields = {}
    for f in dataclasses.fields(mut.Metrics):
        if f.name == "dynamic":
            continue
        value = d[f.name]
        if isinstance(value, list):
            value = tuple(value)
        elif f.name == "oscillation" and value is not None:
            value = mut.OscillationEpisode(**value)
        fields[f.name] = value
    return mut.Metrics(**fields, dynamic=dynamic)


def test_to_dict_is_the_metrics_json_of_the_shipped_runs():
    # docs/paper/summary.json holds every reproduce run's metrics as metrics.json has them
    # (kinematic and dynamic runs, with and without an oscillation): the same values
    # back in a Metrics give the same JSON text, key order included (reproduce adds
    # tip_vs_kinematic_m to the dynamic runs' last).
    from pathlib import Path

    summary = Path(__file__).resolve().parents[2] / "docs" / "paper" / "summary.json"
    runs = json.loads(summary.read_text())["runs"]
    assert any("max_torque_ratio" in d for d in runs.values())
    assert any(d["oscillation"] is not None for d in runs.values())
    for name, d in runs.items():
        d = {k: v for k, v in d.items() if k != "tip_vs_kinematic_m"}
        m = _metrics_from_json(d)
        assert json.dumps(m.to_dict(), indent=2) == json.dumps(d, indent=2), name
        assert m.oscillation_time_s == d["oscillation_time_s"], name


def test_metrics_are_frozen():
    t, q, v = shifted_rotation(delay=1.0, duration=4.0)
    m = analyze(t, q, v)
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.lag_s = 0.0
    assert m.dynamic is None and "max_torque_ratio" not in m.to_dict()
