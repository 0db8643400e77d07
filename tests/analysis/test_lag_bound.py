"""The lag bound: the fastest controller within the rate limits on a run's exact path.

``analysis.exact_path`` follows the ideal motion's joint path (closed-form inverse
kinematics) and traverses it time-optimally: ds/dt = min(1, min_i M_i / |dq_i/ds|).
Checked against closed forms worked out by hand:

- a pure joint-6 rotation (regular wrist, a rotation about Z6 at w): only joint 6 moves,
  dq6/ds = w, so T(s) = s max(1, w / M6);
- the crossing of the singular neighbourhood (a rotation at |w| in the X6-Y6 plane, the
  arm still): the hand's Z6 runs along a great circle at |w| that passes delta =
  asin(|sin theta5_0 cos(phi + theta6_0)|) from the forearm axis; with sigma the arc from
  the closest point, cos theta5 = cos delta cos sigma and theta4 = atan(tan sigma /
  sin delta) + const, so d theta4 / d sigma = sin delta / (sin^2 delta cos^2 sigma +
  sin^2 sigma) (1 / sin delta at the closest point), joint 6 turns at cos theta5 times
  that, joint 5 at most at |w|. With M = |w| joint 4 binds where that derivative exceeds
  1, |sin sigma| < sqrt(sin delta / (1 + sin delta)), and there T grows by d theta4 / M.
"""

import math

import numpy as np
import pytest

import wristdrake.analysis.metrics as mut
from wristdrake.scenarios import scenario as scen
from wristdrake.simulation import runner as simulation

DEG = math.pi / 180.0
H = 1.0 / 32.0
PAPER_LOWER = np.array([-160, -135, -150, -270, -95, -270]) * DEG
PAPER_UPPER = -PAPER_LOWER


def _path(twist, q0, end_s, rate_limits=(0.5,) * 6, lower=PAPER_LOWER, upper=PAPER_UPPER):
    ideal = mut.IdealMotion([(0.0, twist)], np.asarray(q0, dtype=float))
    return mut.exact_path(ideal, q0, end_s, lower, upper, rate_limits, step_s=H)


@pytest.mark.parametrize("w", [0.3, 0.5, 1.0, 2.0])
def test_a_joint6_rotation_costs_w_over_m6(w):
    q0 = np.array([0.0, 30.0, 60.0, 20.0, 45.0, 0.0]) * DEG
    path = _path([0, 0, w, 0, 0, 0], q0, 2.0)
    # Only joint 6 moves, at w per second of ideal time.
    np.testing.assert_allclose(path.q[:, :5], np.tile(q0[:5], (len(path.s), 1)), atol=1e-9)
    np.testing.assert_allclose(path.q[:, 5], w * path.s, atol=1e-9)
    # Closed form: T(s) = s max(1, w / M6), M6 = 0.5 rad/s.
    np.testing.assert_allclose(path.t, path.s * max(1.0, w / 0.5), rtol=1e-9, atol=1e-12)
    assert not path.leaves_limits and path.end_s == pytest.approx(2.0)


def test_a_joint6_rotation_leaves_the_limit_where_theta6_reaches_it():
    # Joint 6 limited to [-270, 60] deg: at w = 1 rad/s the path leaves it at s = pi/3 s.
    upper = PAPER_UPPER.copy()
    upper[5] = 60 * DEG
    q0 = np.array([0.0, 30.0, 60.0, 20.0, 45.0, 0.0]) * DEG
    path = _path([0, 0, 1.0, 0, 0, 0], q0, 2.0, upper=upper)
    assert path.leaves_limits
    assert path.end_s == pytest.approx(math.pi / 3, abs=2 * mut.EXACT_PATH_END_RESOLUTION_S)
    assert path.t[-1] == pytest.approx(2 * math.pi / 3, abs=1e-5)  # at M6 = 0.5 rad/s


def _joint6_run(w, duration):
    s = scen.load_scenario(
        text=(
            "name: joint 6\n"
            f"duration: {duration}\n"
            "initial_positions_deg: [0, 30, 60, 20, 45, 0]\n"
            f"command: [{{start: 0.0, twist: [0, 0, {w}, 0, 0, 0]}}]\n"
            "controller: {method: resolved_rate, rate_limits: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]}\n"
        )
    )
    return mut.analyze(simulation.simulate(s))


def test_a_rate_scaled_joint6_rotation_is_at_the_bound():
    # w = 1 rad/s against M6 = 0.5: rate scaling runs joint 6 at its limit, which is the
    # time-optimal traversal, so its lag equals the bound (T(s*) - s* = s*) within a step.
    m = _joint6_run(1.0, 4.0)
    # The fastest controller reaches ideal time 2 s by t = 4 s: s* = 2 s - 2 h.
    assert m.lag_at_ideal_s == pytest.approx(2.0 - 2 * H, abs=1e-6)
    assert m.lag_bound_s == pytest.approx(m.lag_at_ideal_s, rel=1e-6)
    assert m.lag_at_s == pytest.approx(m.lag_bound_s, abs=H)
    assert abs(m.lag_excess_s) <= H
    assert m.on_path and m.late_s == 0.0 and m.bound_completed is False
    assert m.completed is False  # the hand lags: on the path, never at the ideal end


def test_a_joint6_rotation_within_the_limit_has_no_lag():
    m = _joint6_run(0.3, 3.0)
    assert m.lag_bound_s == pytest.approx(0.0, abs=1e-12)
    assert abs(m.lag_at_s) <= H and m.bound_completed and m.completed


def _crossing_closed_form(theta5_0, theta6_0, phi, w, m, s):
    """T(s) - s by the great-circle geometry of the module docstring (M = m for the
    wrist joints, w the rotation speed), for a start approaching the closest point."""
    delta = math.asin(abs(math.sin(theta5_0) * math.cos(phi + theta6_0)))
    sigma0 = -math.acos(min(1.0, math.cos(theta5_0) / math.cos(delta)))
    sigma1 = sigma0 + w * s
    assert sigma1 < math.pi / 2
    # Where joint 4's rate w d theta4 / d sigma exceeds m: f(sigma) > m / w.
    r = m / w
    sd = math.sin(delta)
    # f > r  <=>  sin^2 sigma (1 - sd^2 ... ) : solve sd / (sd^2 cos^2 + sin^2) = r.
    x2 = (sd / r - sd**2) / (1.0 - sd**2)  # sin^2 sigma at the border
    sigma_c = math.asin(math.sqrt(max(0.0, min(1.0, x2))))
    a, b = max(sigma0, -sigma_c), min(sigma1, sigma_c)
    if b <= a:
        return 0.0

    def theta4(sig):
        return math.atan(math.tan(sig) / sd)

    # Inside [a, b] the time is d theta4 / m, outside d sigma / w.
    return (theta4(b) - theta4(a)) / m - (b - a) / w


@pytest.mark.parametrize(
    ("theta5_0_deg", "theta6_0_deg", "phi_deg"),
    [(8.0, 20.0, 40.0), (5.0, -100.0, 150.0), (9.0, 170.0, -95.0), (3.0, 45.0, 30.0)],
)
def test_the_crossing_costs_what_the_great_circle_says(theta5_0_deg, theta6_0_deg, phi_deg):
    theta5_0, theta6_0, phi = theta5_0_deg * DEG, theta6_0_deg * DEG, phi_deg * DEG
    w = 0.5
    twist = [w * math.cos(phi), w * math.sin(phi), 0, 0, 0, 0]
    # Approaching: theta5_dot = wx sin theta6 + wy cos theta6 = w sin(phi + theta6) < 0.
    if math.sin(phi + theta6_0) * math.sin(theta5_0) > 0:
        twist = [-x for x in twist]
        phi += math.pi
    q0 = np.array([0.0, 30 * DEG, 60 * DEG, 0.0, theta5_0, theta6_0])
    path = _path(twist, q0, 2.0)
    assert not path.leaves_limits
    assert path.time_at(2.0) - 2.0 > 0.5  # the pass is slowed
    for s in (0.5, 1.0, 1.5, 2.0):
        expected = _crossing_closed_form(theta5_0, theta6_0, phi, w, 0.5, s)
        # The path's polyline has chords of at most 0.02 rad: the time to 1e-3 s.
        assert path.time_at(s) - s == pytest.approx(expected, abs=2e-3), s


def test_no_controller_run_beats_the_bound_and_limit_aware_reaches_it():
    # A crossing delta = asin(sin 8 deg |cos 330 deg|) = 6.9 deg from the singularity that
    # then leaves joint 5's limit, the default limit_aware: the hand stays on the path
    # and, rate scaled, runs at the bound within a few steps.
    s = scen.load_scenario(
        text=(
            "name: crossing\n"
            "duration: 6.0\n"
            "initial_positions_deg: [0, 30, 60, 0, 8, 30]\n"
            "command: [{start: 0.0, twist: [0.25, -0.4330127, 0, 0, 0, 0]}]\n"
            "controller: {rate_limits: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]}\n"
        )
    )
    runs = {}
    for method in ("resolved_rate", "coordinated"):
        s.controller.method = method
        runs[method] = mut.analyze(simulation.simulate(s))
    for method, m in runs.items():
        assert m.on_path, method
        assert m.lag_bound_s > 1.0, method  # the crossing is slowed
        assert m.lag_excess_s >= -H, method  # nobody beats the bound (a step of sampling)
        assert m.lag_excess_s <= 4 * H, method


def test_off_the_path_there_is_no_lateness():
    # The paper's theta4-limit maneuver with the hard stop leaves the path by 94 deg.
    from wristdrake.scenarios import catalog as examples_index

    m = mut.analyze(simulation.simulate(examples_index.load_example("theta4_limit_resolved_rate")))
    assert m.on_path is False and m.late_s is None and m.completed is False
    assert m.lag_bound_s > 3.0  # the exact path still costs the counter-rotation


def test_a_run_on_the_path_at_half_the_fastest_speed_is_late():
    # A hand turned about Z6 at 0.15 rad/s for a 0.3 rad/s command (within M6 = 0.5, so
    # the bound is no lag): on the path, at t = 2 s at ideal time 1 s; the fastest
    # controller is at 2 s, so the run is late by t_end - T(1 s) = 1 s, and the lag at
    # s* = 2 s - 2 h is unknown (never reached).
    q0 = np.array([0.0, 30.0, 60.0, 20.0, 45.0, 0.0]) * DEG
    t = np.arange(0.0, 2.0 + H / 2, H)
    q = np.tile(q0, (len(t), 1))
    q[:, 5] = 0.15 * t
    v = np.zeros_like(q)
    v[:, 5] = 0.15
    m = mut.analyze_run(
        t=t,
        q=q,
        v=v,
        segments=[(0.0, [0, 0, 0.3, 0, 0, 0])],
        rate_limits=[0.5] * 6,
        lower=PAPER_LOWER,
        upper=PAPER_UPPER,
    )
    assert m.on_path and not m.completed and m.lag_at_s is None and m.lag_excess_s is None
    assert m.lag_bound_s == pytest.approx(0.0, abs=1e-12) and m.bound_completed
    assert m.late_s == pytest.approx(1.0, abs=1e-6)
    # At a stated ideal time it reaches, its lag is the time it took, less that time.
    m = mut.analyze_run(
        t=t,
        q=q,
        v=v,
        segments=[(0.0, [0, 0, 0.3, 0, 0, 0])],
        rate_limits=[0.5] * 6,
        lower=PAPER_LOWER,
        upper=PAPER_UPPER,
        lag_at=0.5,
    )
    assert m.lag_at_ideal_s == 0.5 and m.lag_at_s == pytest.approx(0.5, abs=1e-6)
    assert m.lag_excess_s == pytest.approx(0.5, abs=1e-6) and m.late_s == 0.0


def test_the_exact_path_is_the_ideal_hand_and_continuous():
    # Independent of the inverse kinematics: the forward kinematics of every point of
    # the path is the ideal hand pose at its ideal time, the points are within the
    # joint limits and at most EXACT_PATH_MAX_JUMP apart, and T grows at least as s.
    rng = np.random.default_rng(7)
    arm_kin = mut.kinematics.PAPER_ARM
    for _ in range(6):
        q0 = np.array(
            [
                rng.uniform(-1, 1),
                0.5,
                1.0,
                rng.uniform(-2, 2),
                rng.uniform(-0.3, 0.3),
                rng.uniform(-3, 3),
            ]
        )
        twist = np.concatenate([rng.uniform(-0.5, 0.5, 3), rng.uniform(-0.05, 0.05, 3)])
        ideal = mut.IdealMotion([(0.0, twist)], q0)
        path = mut.exact_path(ideal, q0, 3.0, PAPER_LOWER, PAPER_UPPER, (0.5,) * 6, step_s=H)
        for s, q in zip(path.s[::7], path.q[::7], strict=True):
            R, p = arm_kin.hand_pose(q)
            R_i, p_i = ideal.pose(s)
            np.testing.assert_allclose(R, R_i, atol=1e-8)
            np.testing.assert_allclose(p, p_i, atol=1e-8)
        assert np.all(path.q >= PAPER_LOWER - 1e-9) and np.all(path.q <= PAPER_UPPER + 1e-9)
        jumps = np.max(np.abs(np.diff(path.q, axis=0)), axis=1)
        short = np.diff(path.s) <= mut.EXACT_PATH_MIN_STEP_S
        assert np.all((jumps <= mut.EXACT_PATH_MAX_JUMP) | short)
        assert np.all(np.diff(path.t) >= np.diff(path.s) - 1e-15)


def test_the_printed_note_names_a_late_run_and_no_other():
    q0 = np.array([0.0, 30.0, 60.0, 20.0, 45.0, 0.0]) * DEG
    t = np.arange(0.0, 2.0 + H / 2, H)
    q = np.tile(q0, (len(t), 1))
    q[:, 5] = 0.15 * t
    v = np.zeros_like(q)
    v[:, 5] = 0.15
    late = mut.analyze_run(
        t=t,
        q=q,
        v=v,
        segments=[(0.0, [0, 0, 0.3, 0, 0, 0])],
        rate_limits=[0.5] * 6,
        lower=PAPER_LOWER,
        upper=PAPER_UPPER,
    )
    assert mut.not_completed_note(late) == " (on the path, late by 1.000 s)"
    # At the bound but not complete (the bound does not complete either).
    assert mut.not_completed_note(_joint6_run(2.0, 2.0)) == (
        " (on the path, as far as the fastest controller)"
    )
    assert mut.not_completed_note(_joint6_run(0.3, 3.0)) == ""  # completed


def test_simulate_prints_that_a_run_is_on_the_path_as_far_as_the_bound(tmp_path, capsys):
    from wristdrake.apps import cli

    path = tmp_path / "j6.yaml"
    path.write_text(
        "name: joint 6 fast\n"
        "duration: 2.0\n"
        "initial_positions_deg: [0, 30, 60, 20, 45, 0]\n"
        "command: [{start: 0.0, twist: [0, 0, 2.0, 0, 0, 0]}]\n"
        "controller: {rate_limits: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]}\n"
    )
    assert cli.main(["simulate", str(path), "--out", str(tmp_path / "out")]) == 0
    line = capsys.readouterr().out.splitlines()[-1]
    assert "completed False (on the path, as far as the fastest controller); wrote" in line


def test_the_sweep_summary_counts_late_and_off_path_runs_and_the_bound():
    import pyarrow as pa

    from wristdrake.sweeps import engine as sweep

    # Four runs of one controller, counted by hand: completed / late on the path / off
    # the path / late; the bound completes on two of the four samples.
    cols = {name: [None] * 4 for name, _ in sweep.METRIC_COLUMNS}
    cols["completed"] = [True, False, False, False]
    cols["on_path"] = [True, True, False, True]
    cols["bound_completed"] = [True, True, False, False]
    cols["lag_excess_s"] = [0.01, 0.03, None, None]
    cols["lag_s"] = [1.0, 2.0, 0.5, 3.0]
    cols["path_deviation_m"] = [1e-5, 2e-5, 0.02, 1e-5]
    table = pa.table({"run": [0, 1, 2, 3], "controller": ["c"] * 4, **cols, "error": [""] * 4})
    s = sweep.controller_summary(table, "c")
    assert s["completion"] == 0.25 and s["bound_completion"] == 0.5
    assert s["late_on_path_share"] == 0.5 and s["off_path_share"] == 0.25
    assert s["lag_excess_median_s"] == pytest.approx(0.02)
    assert s["lag_excess_worst_s"] == pytest.approx(0.03)


def test_the_compare_table_says_late_on_the_path():
    from wristdrake.apps import compare

    # A run on the path, 1 s behind the fastest controller (the half-speed run above),
    # and a completed one: the table marks the first "no (on the path, late by 1.000 s)".
    q0 = np.array([0.0, 30.0, 60.0, 20.0, 45.0, 0.0]) * DEG
    t = np.arange(0.0, 2.0 + H / 2, H)
    q = np.tile(q0, (len(t), 1))
    q[:, 5] = 0.15 * t
    v = np.zeros_like(q)
    v[:, 5] = 0.15
    late = mut.analyze_run(
        t=t,
        q=q,
        v=v,
        segments=[(0.0, [0, 0, 0.3, 0, 0, 0])],
        rate_limits=[0.5] * 6,
        lower=PAPER_LOWER,
        upper=PAPER_UPPER,
    )
    done = _joint6_run(0.3, 3.0)
    rows = [compare.row_of(c, "j6", m, [1e-6]) for c, m in (("slow", late), ("ours", done))]
    extras = {
        (c, "j6"): {
            "progress": m.progress,
            "stopped_by_joint_limit": m.stopped_by_joint_limit,
            "note": mut.not_completed_note(m),
        }
        for c, m in (("slow", late), ("ours", done))
    }
    md = compare.markdown(rows, extras)
    assert "| j6 | no (on the path, late by 1.000 s) (0.50) | yes (1.00) |" in md


def _there_back_there(q6):
    """A joint-6 rotation at 0.3 rad/s about Z6, undone by the next second's segment,
    then done again (closed form: q6 = 0.3 t, 0.3 (2 - t), 0.3 (t - 2)); the run's
    joint 6 is ``q6(t)``, the rest still at a regular pose."""
    q0 = np.array([0.0, 30.0, 60.0, 20.0, 45.0, 0.0]) * DEG
    t = np.arange(0.0, 3.0 + H / 2, H)
    q = np.tile(q0, (len(t), 1))
    q[:, 5] = q6(t)
    v = np.gradient(q, t, axis=0)
    w = [0, 0, 0.3, 0, 0, 0]
    back = [0, 0, -0.3, 0, 0, 0]
    return mut.analyze_run(
        t=t,
        q=q,
        v=v,
        segments=[(0.0, w), (1.0, back), (2.0, w)],
        rate_limits=[0.5] * 6,
        lower=PAPER_LOWER,
        upper=PAPER_UPPER,
    )


def test_a_command_that_reverses_is_judged_at_the_visit_that_goes_on():
    """Hostile: the ideal motion passes the same poses twice; the nearest ideal time of
    each sample there was the first visit, so a run that follows the command exactly
    was reported "on the path, late by 2.000 s", progress 1/3 (measured before the
    fix). Closed forms (only joint 6 moves, 0.3 rad/s below its 0.5 rad/s limit, so
    the fastest controller has no lag): following exactly completes, progress 1, late
    0; stopping at the start pose at t = 2 s is on the path at ideal time 2 s of 3 s,
    late by 1 s; never moving is at ideal time 0, late by 3 s."""
    exact = _there_back_there(lambda t: 0.3 * np.where(t <= 1, t, np.where(t <= 2, 2 - t, t - 2)))
    assert exact.on_path and exact.completed
    assert exact.progress == pytest.approx(1.0, abs=1e-6)
    assert exact.late_s == 0.0 and exact.lag_at_s == pytest.approx(0.0, abs=1e-6)
    stopped = _there_back_there(lambda t: 0.3 * np.where(t <= 1, t, np.maximum(2 - t, 0.0)))
    assert stopped.on_path and not stopped.completed
    assert stopped.progress == pytest.approx(2.0 / 3.0, abs=1e-6)
    assert stopped.late_s == pytest.approx(1.0, abs=1e-6)
    still = _there_back_there(lambda t: 0.0 * t)
    assert still.on_path and not still.completed
    assert still.progress == pytest.approx(0.0, abs=1e-6)
    assert still.late_s == pytest.approx(3.0, abs=1e-6)


def test_a_simulated_command_that_reverses_is_judged_at_the_visit_that_goes_on(tmp_path):
    """Hostile: the shipped ABB IRB 2400 from joint 5 at 1 deg, a turn about the hand's
    X at 0.3 rad/s reversed every 3 s for 12 s (the hand back at its start pose at the
    end). The nearest ideal time tied between the visits of each pose and the search
    went to an earlier and also to a later visit (before the fix: not completed; a 60 s
    run of this kind read progress 0, late by 60 s). The hand follows it (deviation
    under 0.1 mm): completed, progress 1, late 0 (the ideal motion ends at 12 s, with
    the run)."""
    segments = "".join(
        f"- start: {3.0 * i}\n  twist: [{0.3 if i % 2 == 0 else -0.3}, 0, 0, 0, 0, 0]\n"
        for i in range(4)
    )
    s = scen.load_scenario(
        text="name: rev\nmodel: package://wristdrake/abb_irb2400.urdf\n"
        "arm: {hand_frame: tool0}\nduration: 12.0\n"
        f"initial_positions_deg: [0, 20, 10, 30, 1, 0]\ncommand:\n{segments}"
    )
    m = mut.analyze(simulation.simulate(s))
    assert m.path_deviation_m < 1e-4 and m.on_path
    assert m.completed and m.progress == pytest.approx(1.0, abs=1e-6)
    assert m.late_s == 0.0


def test_a_command_that_reverses_many_times_is_judged_at_the_visit_that_goes_on():
    """Hostile: a joint-6 turn at 0.3 rad/s reversed every 0.75 s for 12 s, followed
    exactly (closed form: a triangle wave of q6). The nearest ideal time ties between
    up to eight visits of each pose, and a tie also went to a later visit (the search
    jumped ahead, then back; before the fix: not completed, late by 12 s). Closed form:
    completed, progress 1, late 0, and lag 0 at s*."""
    q0 = np.array([0.0, 30.0, 60.0, 20.0, 45.0, 0.0]) * DEG
    t = np.arange(0.0, 12.0 + H / 2, H)
    phase = np.mod(t, 1.5)
    q = np.tile(q0, (len(t), 1))
    q[:, 5] = 0.3 * np.where(phase <= 0.75, phase, 1.5 - phase)
    v = np.gradient(q, t, axis=0)
    segments = [(0.75 * i, [0, 0, 0.3 if i % 2 == 0 else -0.3, 0, 0, 0]) for i in range(16)]
    m = mut.analyze_run(
        t=t,
        q=q,
        v=v,
        segments=segments,
        rate_limits=[0.5] * 6,
        lower=PAPER_LOWER,
        upper=PAPER_UPPER,
    )
    assert m.on_path and m.completed
    assert m.progress == pytest.approx(1.0, abs=1e-6)
    assert m.late_s == 0.0 and m.lag_at_s == pytest.approx(0.0, abs=1e-6)


_BOUND_FIELDS = (
    "completed",
    "progress",
    "late_s",
    "bound_completed",
    "lag_at_ideal_s",
    "lag_bound_s",
    "lag_at_s",
    "on_path",
    "stopped_by_joint_limit",
)


def _report(text):
    m = mut.analyze(simulation.simulate(scen.load_scenario(text=text)))
    return m, {k: getattr(m, k) for k in _BOUND_FIELDS}


def test_a_command_starting_at_the_end_is_the_all_zero_command():
    # A segment that starts at the window's end moves nothing inside it: the independent
    # expectation is the report of the all-zero command (completed, no lateness), not
    # "late by the whole duration" (it was 1.996 s, progress 0.002).
    late, late_fields = _report("duration: 2\ncommand: [{start: 2, twist: [0.5, 0, 0, 0, 0, 0]}]\n")
    _, zero_fields = _report("duration: 2\ncommand: [{start: 0, twist: [0, 0, 0, 0, 0, 0]}]\n")
    assert zero_fields["completed"] is True and zero_fields["late_s"] == 0.0
    for key, value in zero_fields.items():
        if isinstance(value, float):
            assert late_fields[key] == pytest.approx(value, abs=1e-12), key
        else:
            assert late_fields[key] == value, key
    assert mut.not_completed_note(late) == ""
    # After the end too, and after a motion: the same report as without the segment.
    moving = "duration: 2\ninitial_positions_deg: [0, 30, 60, 20, 45, 0]\n"
    base = moving + "command: [{start: 0, twist: [0, 0, 0.3, 0, 0, 0]}]\n"
    more = moving + (
        "command: [{start: 0, twist: [0, 0, 0.3, 0, 0, 0]},"
        " {start: 2, twist: [0.5, 0, 0, 0, 0, 0]}, {start: 5, twist: [0, 0.5, 0, 0, 0, 0]}]\n"
    )
    assert _report(more)[1] == _report(base)[1]


@pytest.mark.parametrize("duration", [2.0, 4.0])
def test_a_command_starting_just_before_the_end_is_not_late(duration):
    # The command starts 0.01 s before the end (less than the control step of 1/32 s):
    # the ideal stands still until then, the hand with it; the last sample is within the
    # two steps of slack of the end, so the run completes, as far as the fastest
    # controller (it was "late by 3.996 s" for 4 s: the standing pose's nearest ideal
    # time went to 0). The hand stands at the pause's end: progress (d - 0.01) / d.
    m, f = _report(
        f"duration: {duration}\ninitial_positions_deg: [0, 30, 60, 20, 45, 0]\n"
        f"command: [{{start: {duration - 0.01}, twist: [0.5, 0, 0, 0, 0, 0]}}]\n"
    )
    assert f["completed"] is True and f["on_path"] is True
    assert f["late_s"] == 0.0 and f["bound_completed"] is True
    assert f["progress"] == pytest.approx((duration - 0.01) / duration, abs=1e-9)
    # s* = d - 2 h (the bound moves at the command's speed, M = 2 rad/s): no lag there.
    assert f["lag_at_ideal_s"] == pytest.approx(duration - 2 * H, abs=1e-9)
    assert f["lag_bound_s"] == pytest.approx(0.0, abs=1e-9)
    assert f["lag_at_s"] == pytest.approx(0.0, abs=1e-9)
    assert mut.not_completed_note(m) == ""


@pytest.mark.parametrize("w", [1e-15, 1e-12, 1e-9, 1e-8, 1e-6])
def test_a_tiny_twist_followed_is_completed(w):
    # 4 s at w rad/s about X6 moves the hand points by at most 4 w 0.188 m: below the
    # analysis' resolution (1e-9 of their size, about 1 m) up to w = 1e-9, a motion
    # above. Either way the hand follows it and the run completes (1e-15 read
    # "late by 0.125 s": the nearest ideal time of a motion of rounding size is noise).
    m, f = _report(
        "duration: 4\ninitial_positions_deg: [0, 30, 60, 0, 45, 0]\n"
        f"command: [{{start: 0, twist: [{w}, 0, 0, 0, 0, 0]}}]\n"
    )
    assert f["completed"] is True and f["late_s"] == 0.0
    assert f["progress"] == pytest.approx(1.0, abs=1e-9)
    assert f["lag_at_s"] == pytest.approx(0.0, abs=H)
    assert mut.not_completed_note(m) == ""


def test_the_ideal_stands_where_it_moves_less_than_the_resolution():
    q0 = np.array([0.0, 30.0, 60.0, 20.0, 45.0, 0.0]) * DEG
    segments = [(0.0, [0, 0, 0.3, 0, 0, 0]), (1.0, [0.0] * 6), (1.5, [1e-12, 0, 0, 0, 0, 0])]
    segments += [(2.0, [0, 0, 0.3, 0, 0, 0]), (3.0, [0.0] * 6), (4.0, [0.5, 0, 0, 0, 0, 0])]
    ideal = mut.IdealMotion(segments, q0)
    # Hand points: the tip 0.188 m along Z6 and 0.188 m along X6, Y6: r = 0.188 m; the
    # segment from 4 s starts at the window's end and moves nothing.
    lengths = ideal.path_lengths(4.0)
    np.testing.assert_allclose(lengths, [0, 0.3 * 0.188, 0, 0.5e-12 * 0.188, 0.3 * 0.188, 0, 0])
    assert ideal.end_time(4.0) == 3.0
    assert ideal.pauses(4.0) == [(1.0, 2.0)]  # the zero and the 1e-12 segments, merged
    assert ideal.end_time(3.5) == 3.0 and ideal.end_time(2.5) == 2.5
    # Everything at or after the end: it stands throughout.
    assert mut.IdealMotion([(2.0, [0.5, 0, 0, 0, 0, 0])], q0).end_time(2.0) == 0.0
