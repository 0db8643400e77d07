"""controller.singular_tolerance: the tube around the exact path near the wrist singularity.

Sources of truth: the forward kinematics of each arm (``ArmKinematics.hand_pose``,
the model's frames, independent of the canonical frames the step works in) and
the exact commanded path R(t) = R0 exp(t [w]x) in hand axes from the pose where
the tube begins, whose distance to each pose is found here by a dense search.
The promise tried: at every step the hand's orientation lies within eps (plus
:data:`MARGIN_RAD` of rounding) of that path, the rates within their limits, the
joints within theirs; once the tube ends the hand is back on the path.
"""

import dataclasses
import math
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from wristdrake.analysis import invariants, tube_bound
from wristdrake.analysis import metrics as analysis
from wristdrake.arms import kinematics
from wristdrake.arms import model as arm
from wristdrake.control import config as params
from wristdrake.control import resolved_rate as rr
from wristdrake.scenarios import scenario as scen
from wristdrake.simulation import loop
from wristdrake.simulation import runner as simulation
from wristdrake.station.integrator import integrate_step

DEG = math.pi / 180
# Rounding allowance of the bound (rad): the step checks its end pose on the same
# forward kinematics to ~1e-15; the independent search below finds the nearest
# path point to ~1e-10 rad.
MARGIN_RAD = 1e-8
# "Back on the path" (rad): the step leaves the tube within rr.BACK_ON_PATH = 1e-9.
ON_PATH_RAD = 1e-7

ARM_MODELS = {
    "abb_irb2400": ("package://wristdrake/abb_irb2400.urdf", "tool0"),
    "kuka_kr6r900sixx": ("package://wristdrake/kuka_kr6r900sixx.urdf", "tool0"),
}
_FITTED = {}


def arm_setup(name):
    """(ArmKinematics, lower, upper) of arm ``name`` (rad, the model's joints)."""
    if name == "paper":
        return kinematics.PAPER_ARM, np.array(params.DEFAULT_LOWER), np.array(params.DEFAULT_UPPER)
    if name not in _FITTED:
        url, hand = ARM_MODELS[name]
        plant, handles = arm.make_arm_plant(url=url, spec=arm.ArmSpec(hand_frame=hand))
        kin = arm.fit_arm_kinematics(plant, handles)
        lower, upper, _ = arm.joint_limits(plant, handles)
        _FITTED[name] = (kin, np.asarray(lower, dtype=float), np.asarray(upper, dtype=float))
    return _FITTED[name]


def random_opw_arm(rng):
    """A random OPW arm: random lengths, joint signs and offsets, hand frame and tip."""
    lengths = kinematics.OpwLengths(
        a1=float(rng.uniform(0, 0.3)),
        a2=float(rng.uniform(-0.2, 0.2)),
        b=float(rng.uniform(-0.2, 0.2)),
        c1=float(rng.uniform(0.3, 0.8)),
        c2=float(rng.uniform(0.3, 0.9)),
        c3=float(rng.uniform(0.3, 0.9)),
    )
    R_FH = rr.rotation_exp(rng.normal(size=3))
    kin = kinematics.ArmKinematics(
        lengths=lengths,
        signs=tuple(float(x) for x in rng.choice([-1.0, 1.0], 6)),
        offsets=tuple(float(x) for x in rng.uniform(-1.0, 1.0, 6)),
        R_FH=R_FH,
        p_FH=np.zeros(3),
    )
    lower = -np.array([3.0, 2.5, 2.5, 4.7, 2.0, 4.7])
    return kin, lower, -lower


def path_distance(R, R0, w, t_max):
    """The angle (rad) from orientation R to the path R0 exp(t [w]x), t in [0, t_max]:
    a grid of 400 points, then golden-section search around the best one."""

    def angle(t):
        return kinematics.rotation_angle(R0 @ rr.rotation_exp(t * w), R)

    ts = np.linspace(0.0, t_max, 401)
    values = [angle(t) for t in ts]
    k = int(np.argmin(values))
    lo, hi = ts[max(k - 1, 0)], ts[min(k + 1, len(ts) - 1)]
    g = (math.sqrt(5) - 1) / 2
    for _ in range(60):
        a, b = hi - g * (hi - lo), lo + g * (hi - lo)
        if angle(a) < angle(b):
            hi = b
        else:
            lo = a
    return min(values[k], angle(0.5 * (lo + hi)))


def wrist_centre_still(kin, w_H):
    """The hand's linear velocity (hand axes) of a rotation w_H about the wrist centre:
    v_H = -w x p_HW, with p_HW = -R_FH^T p_FH the wrist centre from the hand origin."""
    return np.cross(w_H, kin.R_FH.T @ kin.p_FH)


def run_steps(kin, lower, upper, q0, w, eps, *, limit_aware, integrator, rate, duration):
    """Step the controller and the integrator (no Drake): the poses, results and rates."""
    p = params.ControllerConfig(
        rate_limits=(rate,) * 6,
        position_lower=tuple(lower),
        position_upper=tuple(upper),
        limit_aware=limit_aware,
        singular_tolerance=eps,
        integrator=integrator,
        arm=kin,
        compiled=False,
    )
    twist = np.concatenate([w, wrist_centre_still(kin, w)])
    q = np.array(q0, dtype=float)
    memory, history, started = rr.StepMemory(), np.zeros(6), False
    poses, results = [q.copy()], []
    for _ in range(int(round(duration / p.period))):
        out = rr.solve_step(q, twist, p, memory)
        results.append(out)
        memory = out.memory
        q, history = integrate_step(
            q, out.rates, history, started, p.period, integrator, lower, upper
        )
        started = True
        poses.append(q.copy())
    return p, poses, results


def check_tube(kin, lower, upper, p, poses, results, w, eps):
    """Every promise of the tube on one run; returns the number of tube steps."""
    limits = np.asarray(p.rate_limits)
    h = p.period
    entry = None  # (step, R at entry) of the tube episode in force
    tube_steps = 0
    for k, out in enumerate(results):
        assert np.all(np.abs(out.rates) <= limits), f"step {k}: a rate beyond its limit"
        q = poses[k]
        assert np.all(q >= lower) and np.all(q <= upper), f"step {k}: a joint past its limit"
        if p.limit_aware:
            inside = (q > lower) & (q < upper)
            nxt = poses[k + 1]
            assert not np.any(inside & ((nxt <= lower) | (nxt >= upper))), (
                f"step {k}: limit_aware let a joint reach its limit"
            )
        R = kin.hand_pose(q)[0]
        in_tube = bool(out.status & rr.STATUS_TOLERANCE)
        assert out.deviation <= eps + MARGIN_RAD, f"step {k}: reported {out.deviation} > eps {eps}"
        if in_tube:
            tube_steps += 1
            if entry is None:
                entry = (k, R)
                assert out.deviation == 0.0  # the tube starts on the path
            k0, R0 = entry
            d = path_distance(R, R0, w, (k - k0 + 1) * h)
            assert d <= eps + MARGIN_RAD, f"step {k}: {d / DEG} deg off the path (eps {eps / DEG})"
            assert d <= out.deviation + MARGIN_RAD  # the reported value bounds the distance
        else:
            assert out.deviation == 0.0
            if entry is not None:
                # The tube ended: the hand is back on the exact path it began on.
                k0, R0 = entry
                d = path_distance(R, R0, w, (k - k0 + 1) * h)
                assert d <= ON_PATH_RAD, f"step {k}: left the tube {d} rad off the path"
                entry = None
        # The pose after the last step, too.
    if entry is not None:
        k0, R0 = entry
        R = kin.hand_pose(poses[-1])[0]
        d = path_distance(R, R0, w, (len(results) - k0 + 1) * h)
        assert d <= eps + MARGIN_RAD
    return tube_steps


def near_singular_start(kin, lower, upper, theta5, theta6, rng):
    """Random joints 1-4 inside the limits, canonical theta5 and theta6 as given."""
    theta = kin.canonical(rng.uniform(0.6 * lower, 0.6 * upper))
    theta[4], theta[5] = theta5, theta6
    q = kin.joints(theta)
    lo, hi = np.minimum(lower, upper), np.maximum(lower, upper)
    return np.clip(q, lo + 1e-6, hi - 1e-6)


def aimed_command(kin, theta5, theta6, phi, aim, eps, spin):
    """A unit rotation (hand axes) at angle phi in the canonical wrist frame's X-Y plane,
    or, with ``aim``, toward theta5 = 0 with the path passing aim * eps from it
    (delta = asin(|sin theta5| sin gamma), gamma the angle off joint 5's axis), plus
    ``spin`` about the canonical Z."""
    if aim is None:
        w_F = np.array([math.cos(phi), math.sin(phi), spin])
    else:
        axis5 = np.array([math.sin(theta6), math.cos(theta6)])  # joint 5's axis, F axes
        toward = -math.copysign(1.0, theta5) * axis5  # theta5_dot = w . axis5
        across = np.array([axis5[1], -axis5[0]]) * math.copysign(1.0, phi)
        ratio = math.sin(aim * eps) / max(abs(math.sin(theta5)), 1e-300)
        gamma = math.asin(min(ratio, 1.0))
        tilt = math.cos(gamma) * toward + math.sin(gamma) * across
        w_F = np.array([tilt[0], tilt[1], spin])
    return kin.R_FH.T @ w_F


ARMS = ["paper", "abb_irb2400", "kuka_kr6r900sixx", "random"]


@pytest.mark.parametrize("arm_name", ARMS)
@settings(
    max_examples=25,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
    derandomize=True,
)
@given(
    seed=st.integers(0, 2**32 - 1),
    eps_deg=st.sampled_from([0.1, 0.5, 1.0, 2.0, 5.0]),
    theta5_deg=st.floats(-10.0, 10.0),
    theta6_deg=st.floats(-180.0, 180.0),
    phi_deg=st.floats(-180.0, 180.0),
    aim=st.one_of(st.none(), st.floats(0.0, 1.5)),
    spin=st.sampled_from([0.0, 0.0, 0.2]),
    limit_aware=st.booleans(),
    integrator=st.sampled_from(["euler", "ab2"]),
)
def test_the_tube_holds_on_every_arm(
    arm_name, seed, eps_deg, theta5_deg, theta6_deg, phi_deg, aim, spin, limit_aware, integrator
):
    """A hostile user's near-singular runs (rotations about the wrist centre in a random
    direction, or aimed to pass ``aim`` eps from theta5 = 0, a spin too, both
    integrators, limit_aware or not) on every shipped arm and random OPW arms: the
    bound, the rates, the limits, the return."""
    rng = np.random.default_rng(seed)
    if arm_name == "random":
        kin, lower, upper = random_opw_arm(rng)
    else:
        kin, lower, upper = arm_setup(arm_name)
    q0 = near_singular_start(kin, lower, upper, theta5_deg * DEG, theta6_deg * DEG, rng)
    eps = eps_deg * DEG
    rate = 0.5
    w = rate * aimed_command(kin, theta5_deg * DEG, theta6_deg * DEG, phi_deg * DEG, aim, eps, spin)
    p, poses, results = run_steps(
        kin,
        lower,
        upper,
        q0,
        w,
        eps,
        limit_aware=limit_aware,
        integrator=integrator,
        rate=rate,
        duration=3.0,
    )
    check_tube(kin, lower, upper, p, poses, results, w, eps)


def _cut_case(eps_deg):
    """The paper's arm near the singularity (theta5 = 6 deg, theta6 = 0), commanded
    to turn at 0.5 rad/s 5 deg off -Y6: the path passes asin(sin 6 cos 85) = 0.52
    deg from theta5 = 0 (issue 19's delta), so the exact path swings joints 4 and 6
    by about 180 deg there."""
    kin, lower, upper = arm_setup("paper")
    phi = -85 * DEG
    w = 0.5 * np.array([math.cos(phi), math.sin(phi), 0.0])
    q0 = np.array([0, 30, 60, 0, 6, 0]) * DEG
    return kin, lower, upper, q0, w


def test_the_tube_cuts_through_the_singularity_and_returns():
    kin, lower, upper, q0, w = _cut_case(1.0)
    eps = 1.0 * DEG
    p, poses, results = run_steps(
        kin,
        lower,
        upper,
        q0,
        w,
        eps,
        limit_aware=True,
        integrator="euler",
        rate=0.5,
        duration=6.0,
    )
    tube = check_tube(kin, lower, upper, p, poses, results, w, eps)
    assert tube > 0
    q = np.array(poses)
    # Joint 5 passed through zero (cut) while joint 4 moved less than 20 deg:
    # the exact path turns it by about 170 deg (below).
    assert q[:, 4].min() < -10 * DEG
    assert np.ptp(q[:, 3]) < 20 * DEG
    # The tube ended, with the hand back on the path, before the run did.
    flags = [bool(r.status & rr.STATUS_TOLERANCE) for r in results]
    assert not flags[-1]
    _, poses0, results0 = run_steps(
        kin,
        lower,
        upper,
        q0,
        w,
        0.0,
        limit_aware=True,
        integrator="euler",
        rate=0.5,
        duration=6.0,
    )
    assert np.ptp(np.array(poses0)[:, 3]) > 150 * DEG  # the exact path's swing
    assert not any(r.status & rr.STATUS_TOLERANCE for r in results0)


def _scenario(eps_deg, q0_deg, phi_deg):
    s = scen.Scenario()
    s.duration = 6.0
    s.initial_positions_deg = list(q0_deg)
    phi = phi_deg * DEG
    s.command = [scen.CommandSegment(0.0, [0.5 * math.cos(phi), 0.5 * math.sin(phi), 0, 0, 0, 0])]
    s.controller.rate_limits = [0.5] * 6
    s.controller.limit_aware = True
    s.controller.singular_tolerance_deg = eps_deg
    return s


def test_the_cut_removes_the_lag_and_the_log_says_the_deviation(tmp_path):
    """The Drake simulation of the cut case: the exact path lags by the swing (over
    5 s, issue 19: 5.4 s for delta < 0.5 deg); with eps = 1 deg the hand completes
    with under 1 s of lag, its orientation within 1 deg of the ideal motion
    (analysis's orientation_error_deg, an independent measure from the run's start)
    and the log's orientation_deviation_deg within eps."""
    exact = simulation.simulate(_scenario(0.0, [0, 30, 60, 0, 6, 0], -85))
    cut = simulation.simulate(_scenario(1.0, [0, 30, 60, 0, 6, 0], -85))
    m0, m1 = analysis.analyze(exact), analysis.analyze(cut)
    assert m0.lag_s > 5.0 and not m0.completed
    assert m1.completed and m1.lag_s < 1.0
    assert m1.orientation_error_deg < 1.0
    assert exact.orientation_deviation is None
    dev = np.degrees(cut.orientation_deviation)
    assert dev.max() <= 1.0 + 1e-6 and dev.max() > 0.1 and dev[-1] == 0.0
    cut.write_csv(tmp_path / "log.csv")
    back = simulation.read_csv(tmp_path / "log.csv")
    np.testing.assert_allclose(back["orientation_deviation_deg"], dev, rtol=1e-15, atol=0)
    header = (tmp_path / "log.csv").read_text().splitlines()[0].split(",")
    assert header[-2:] == [simulation.STATUS_NAMES_COLUMN, "orientation_deviation_deg"]
    exact.write_csv(tmp_path / "exact.csv")
    header = (tmp_path / "exact.csv").read_text().splitlines()[0].split(",")
    assert header == [*simulation.LOG_COLUMNS, simulation.STATUS_NAMES_COLUMN]


def test_the_chord_lies_along_the_path_where_it_comes_closest():
    """chord_joint4 against a dense search of the path itself: the hand's Z6 in the
    forearm's axes along R0 exp(t [w]x) (joints 1-3 still; Rodrigues' formula about w,
    analysis.tube_bound.reference_z6, not the law's rotation_exp), its nearest approach to
    joint 4's axis found on a grid of 200,001 times and refined by a parabola, and
    the path's direction there by central differences. Joint 4's chord angle is
    that direction (either way along it, to 1e-6 rad) and the nearer of the two to
    joint 4 now (within pi/2)."""
    rng = np.random.default_rng(19)
    checked = 0
    for _ in range(40):
        q = np.concatenate(
            [rng.uniform(-1.5, 1.5, 4), rng.uniform(-0.2, 0.2, 1), rng.uniform(-3, 3, 1)]
        )
        w = np.append(rng.normal(size=2), rng.normal() * 0.1)
        w *= 0.5 / np.linalg.norm(w)
        delta, psi = rr.path_closest_approach(rr.forearm_axis_in_hand(q[4], q[5]), w)
        if psi is None or psi < 0 or delta < 1e-3:
            continue
        R0 = kinematics.hand_rotation(q)

        def tilt(t, q=q, w=w):
            return tube_bound.reference_z6(q, w, np.atleast_1d(t)).squeeze()

        ts = np.linspace(0.0, 2 * math.pi / 0.5, 200_001)
        z = tilt(ts)[:, 2]
        k = int(np.argmax(z))  # the forearm axis is Z: the largest z is the least theta5
        k = min(max(k, 1), len(ts) - 2)
        a, b, c = z[k - 1], z[k], z[k + 1]
        dt = ts[1] - ts[0]
        t_c = ts[k] + 0.5 * dt * (a - c) / (a - 2 * b + c)
        tangent = (tilt(t_c + 1e-6) - tilt(t_c - 1e-6))[:2]
        theta4_c = rr.chord_joint4(q, R0, w, psi)
        across = math.sin(theta4_c - math.atan2(tangent[1], tangent[0]))
        assert abs(across) < 1e-6
        assert abs(theta4_c - q[3]) <= math.pi / 2 + 1e-12
        checked += 1
    assert checked >= 10


@pytest.mark.parametrize("theta5_deg, phi_deg, eps_deg", [(9, -82, 2), (6, -85, 1), (9, -87, 1)])
def test_the_chord_keeps_the_commands_speed_and_deviates_by_the_pass_distance(
    theta5_deg, phi_deg, eps_deg
):
    """Starts well before the closest approach (theta5 >= 6 deg, the pass
    delta = asin(sin theta5 sin(90 deg + phi)) 0.47-1.25 deg, under 0.9 eps): on the
    chord joint 4 turns by asin(sin delta / sin theta5) < 9 deg, against the exact
    path's near 180 deg (and about as much again back off it onto the other
    branch's exact path), and the hand keeps the command's speed: no lag at ideal time
    2.5 s (at most two steps, the issue's measure), where the exact path lags past it.
    The deviation peaks at the pass distance: the hand's Z6 lies on joint 4's axis
    when joint 5 crosses zero, at least about delta from the reference's (the
    closest approach), and the chord never strays farther (1 % allowed)."""
    delta = math.asin(math.sin(theta5_deg * DEG) * math.sin((90 + phi_deg) * DEG))
    runs = {}
    for eps in (0.0, eps_deg):
        s = _scenario(eps, [0, 30, 60, 0, theta5_deg, 0], phi_deg)
        log = simulation.simulate(s)
        at = analysis.analyze(log, lag_at=2.5)
        runs[eps] = (log, at)
    exact, exact_at = runs[0.0]
    cut, cut_at = runs[eps_deg]
    two_steps = 2 / 32
    assert exact_at.lag_at_s is None or exact_at.lag_at_s > 1.0
    assert cut_at.lag_at_s is not None and cut_at.lag_at_s <= two_steps
    assert np.ptp(exact.q[:, 3]) > 150 * DEG
    # Joint 4's whole travel: the turn onto the chord and back off it on the other
    # branch (twice asin(sin delta / sin theta5): 9-17 deg here), plus what the exact
    # step turned it before the trigger (G < 1).
    assert np.ptp(cut.q[:, 3]) < 20 * DEG
    dev = cut.orientation_deviation.max()
    assert 0.9 * delta <= dev <= 1.01 * delta < eps_deg * DEG
    # The chord's signature: the first step in the tube turns joint 4 against the
    # exact path's swing at the same instant.
    first = int(np.flatnonzero(cut.status.astype(int) & rr.STATUS_TOLERANCE)[0])
    assert cut.v[first + 1, 3] * exact.v[first + 1, 3] < 0


def test_the_tube_keeps_the_speed_on_the_way_out_of_a_pass_behind():
    """A start 2 deg from the singularity moving away from a pass 0.35 deg behind
    it (0.5 rad/s about an axis 10 deg off +Y6): the exact path must still turn
    joint 4 faster than its limit at first, and lags 0.11 s; with eps = 1 deg the
    tube (resolved_rate.tube_entry) lets joint 4 fall behind the swing by less than
    eps, and the hand keeps the command's speed (no lag at ideal time 2.5 s)."""
    lags, devs = {}, {}
    for eps in (0.0, 1.0):
        s = _scenario(eps, [0, 30, 60, 0, 2, 0], 80)
        q0, w = np.radians(s.initial_positions_deg), np.array(s.command_segments()[0][1][:3])
        delta, psi = rr.path_closest_approach(rr.forearm_axis_in_hand(q0[4], q0[5]), w)
        assert psi < 0 and not rr.cut_ahead(q0[4], q0[5], w, eps * DEG)
        assert rr.tube_entry(q0, w, eps * DEG, np.full(6, 0.5), np.full(6, 9.0), np.full(6, 9.0))
        log = simulation.simulate(s)
        at = analysis.analyze(log, lag_at=2.5)
        lags[eps] = at.lag_at_s
        devs[eps] = 0.0 if log.orientation_deviation is None else log.orientation_deviation.max()
    assert lags[0.0] > 2 / 32 and lags[1.0] <= 2 / 32
    assert 0.0 < devs[1.0] <= 1.0 * DEG
    # A command beyond the wrist's rate limits is slowed by them anywhere: no tube.
    assert not rr.tube_entry(
        q0, 4 * w, 1.0 * DEG, np.full(6, 0.5), np.full(6, 9.0), np.full(6, 9.0)
    )


def test_a_tolerance_changes_nothing_away_from_the_singularity():
    """theta5 = 60 deg: the tube never engages, the rates are those of eps = 0 bit for bit."""
    kin, lower, upper = arm_setup("paper")
    q0 = np.array([0, 30, 60, 20, 60, 10]) * DEG
    w = np.array([0.3, -0.2, 0.1])
    runs = [
        run_steps(
            kin,
            lower,
            upper,
            q0,
            w,
            eps,
            limit_aware=False,
            integrator="ab2",
            rate=0.5,
            duration=3.0,
        )
        for eps in (0.0, 2 * DEG)
    ]
    for a, b in zip(runs[0][2], runs[1][2]):
        assert np.array_equal(a.rates, b.rates) and a.status == b.status


def test_the_tube_runs_compiled_as_it_runs_as_plain_python():
    # One law (wristdrake.control.resolved_rate), compiled or run as plain Python: through a
    # cut of the singularity the two agree in every step's status, tracking and
    # rates (to 1e-12 rad/s: numpy's SVD and solve against the compiled Jacobi and
    # pivoting ones), and the controller runs the tube compiled.
    from wristdrake import kernel as fast
    from wristdrake.control import controller as ctl

    p = params.ControllerConfig(singular_tolerance=1 * DEG, rate_limits=(0.5,) * 6)
    q = np.array([0, 30, 60, 0, 3, 0]) * DEG
    twist = np.array([0.02, -0.5, 0, 0, 0, 0])
    memory = rr.StepMemory()
    tube = 0
    for _ in range(40):
        a = rr.solve_step(q, twist, p, memory)
        b = rr.solve_step(q, twist, dataclasses.replace(p, compiled=False), memory)
        assert a.status == b.status and a.memory.tracking == b.memory.tracking
        np.testing.assert_allclose(a.rates, b.rates, rtol=0, atol=1e-12)
        np.testing.assert_allclose(a.deviation, b.deviation, rtol=0, atol=1e-12)
        tube += bool(a.status & rr.STATUS_TOLERANCE)
        memory = a.memory
        q = q + p.period * a.rates
    assert tube >= 5  # the run reaches the tube (not a test that cannot fail on it)
    assert ctl.WristRateController(p).compiled == fast.AVAILABLE


@pytest.mark.parametrize(
    "value, message",
    [
        (-0.1, "non-negative"),
        (float("nan"), "non-negative"),
        (float("inf"), "non-negative"),
        (math.pi / 4, "below"),
        (True, "non-negative"),
    ],
)
def test_bad_tolerances_are_named(value, message):
    with pytest.raises(params.ParameterError, match=f"singular_tolerance.*{message}"):
        params.ControllerConfig(singular_tolerance=value)


def test_the_scenario_names_the_field_in_degrees():
    s = _scenario(50.0, [0, 30, 60, 0, 6, 0], -85)
    with pytest.raises(scen.ScenarioError, match=r"singular_tolerance_deg .* 45 \(deg\), got 50"):
        scen.controller_config(s, lower=[-3] * 6, upper=[3] * 6, rate_limits=[0.5] * 6)


SWEEP_SPEC = """\
base:
  duration: 1.0
  initial_positions_deg: [0, 30, 60, 0, 6, 0]
  command:
    - {start: 0.0, twist: [0.5, 0, 0, 0, 0, 0]}
  controller: {rate_limits: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5], limit_aware: true}
controllers: [coordinated]
axes:
  controller.singular_tolerance_deg: {values: [0, 1, 0.5]}
  command.0.direction_deg: {values: [-85]}
"""


def test_a_sweep_axis_over_the_tolerance_runs_as_fresh_builds():
    """The axis lands in the controller block; one process cache runs eps 0, 1, 0.5 in
    turn and each log is a fresh build's bit for bit (deviation column included)."""
    sweep = pytest.importorskip("wristdrake.sweeps.engine")
    spec = sweep.load_spec(text=SWEEP_SPEC)
    cache = sweep.SimulationCache()
    for values in spec.sample_values():
        s = scen.load_scenario(data=sweep.scenario_mapping(spec.base, values))
        assert s.controller.singular_tolerance_deg == values["controller.singular_tolerance_deg"]
        cached = cache.run("coordinated", s)
        fresh = simulation.simulate(s)
        np.testing.assert_array_equal(cached.q, fresh.q)
        np.testing.assert_array_equal(cached.status, fresh.status)
        if s.controller.singular_tolerance_deg > 0:
            np.testing.assert_array_equal(cached.orientation_deviation, fresh.orientation_deviation)
        else:
            assert cached.orientation_deviation is None
    assert cache.builds == 2  # eps 0, and eps > 0 (which logs the deviation)


def test_a_bad_tolerance_axis_is_refused_naming_it():
    sweep = pytest.importorskip("wristdrake.sweeps.engine")
    with pytest.raises(ValueError, match="singular_tolerance_deg"):
        sweep.load_spec(text=SWEEP_SPEC.replace("[0, 1, 0.5]", "[0, -1]"))


def test_soak_checks_the_tube_and_catches_a_hand_outside_it():
    """invariants.check_invariants integrates the exact path from the commands and the
    steps' progress: a run with aimed commands, a command change in the tube, a
    pause and a linear command passes; the same trace with one tube pose turned by
    2 eps (theta5 + 2 eps) fails, named."""
    import dataclasses

    kin, lower, upper, q0, w = _cut_case(1.0)
    eps = 1.0 * DEG
    config = params.ControllerConfig(
        rate_limits=(0.5,) * 6, singular_tolerance=eps, limit_aware=True, compiled=False
    )
    w2 = 0.5 * np.array([math.cos(-80 * DEG), math.sin(-80 * DEG), 0.1])
    segments = [
        (0.0, np.concatenate([w, np.zeros(3)])),
        (0.6, np.concatenate([w2, np.zeros(3)])),
        (0.9, np.zeros(6)),
        (1.1, np.concatenate([w2, np.zeros(3)])),
        (1.4, np.array([0, 0, 0, 0.05, 0, 0])),
        (1.8, np.concatenate([-w, np.zeros(3)])),
    ]
    n = 96
    trace = loop.run_loop(q0, segments, config, n)

    def check(t):
        return invariants.check_invariants(
            t,
            rate_limits=config.rate_limits,
            lower=lower,
            upper=upper,
            period=config.period,
            coordination_band=config.coordination_band,
            limit_aware=True,
            singular_tolerance=eps,
        )

    report = check(trace)
    assert report["violations"] == []
    assert report["tube_steps"] > 10
    assert 0.1 * eps < report["max_tube_deviation_rad"] <= eps + invariants.TUBE_SLACK_RAD
    k = int(np.flatnonzero(trace.status.astype(int) & rr.STATUS_TOLERANCE)[5])
    q = trace.q.copy()
    q[k, 4] += 2 * eps
    bad = check(dataclasses.replace(trace, q=q))
    assert any(f"step {k}: the hand is" in v for v in bad["violations"]), bad["violations"]


def test_the_teleop_slider_sets_the_tolerance_and_the_wrist_cuts_through():
    """The cut case in teleop (wx = 0.05, wy = -0.5 rad/s: the path passes 0.6 deg from
    theta5 = 0): with the slider at 0 joint 5 stays positive (the swing); at 1 deg it
    goes through zero. A tolerance the config refuses is refused by set_tolerance."""
    from wristdrake.apps import teleop
    from wristdrake.viz import visualization

    meshcat = visualization.start_meshcat()
    try:
        s = scen.load_scenario(
            text="initial_positions_deg: [0, 30, 60, 0, 6, 0]\n"
            "controller: {rate_limits: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5], limit_aware: true}\n"
        )
        q5 = {}
        for eps_deg in (0.0, 1.0):
            session = teleop.TeleopSession(meshcat, s, realtime=0.0)
            assert meshcat.GetSliderValue(teleop.TOLERANCE_SLIDER[0]) == 0.0
            meshcat.SetSliderValue(teleop.TOLERANCE_SLIDER[0], eps_deg)
            session.operator.set_twist([0.05, -0.5, 0, 0, 0, 0])
            snap = session.run(duration=1.5)
            context = session.controller.GetMyContextFromRoot(session.simulator.get_context())
            assert session.controller.get_tolerance(context) == pytest.approx(eps_deg * DEG)
            q5[eps_deg] = snap.q[4]
            session.close()
        assert q5[0.0] > 0.0 and q5[1.0] < -5 * DEG
        with pytest.raises(params.ParameterError, match="singular_tolerance"):
            session.controller.set_tolerance(context, -1.0)
    finally:
        meshcat.DeleteAddedControls()


@pytest.mark.parametrize(
    "value, pattern",
    [
        ("-1", r"controller.singular_tolerance_deg must be a non-negative number below 45"),
        ("90", r"controller.singular_tolerance_deg must be a non-negative number below 45"),
        ("'1'", r"controller.singular_tolerance_deg"),
        ("true", r"controller.singular_tolerance_deg"),
        (".nan", r"controller.singular_tolerance_deg"),
    ],
)
def test_the_cli_names_a_bad_tolerance_in_one_line_exit_2(tmp_path, capfd, value, pattern):
    from wristdrake.apps import cli

    path = tmp_path / "bad.yaml"
    path.write_text(f"controller: {{singular_tolerance_deg: {value}}}\n")
    status = cli.main(["simulate", str(path), "--out", str(tmp_path / "out")])
    captured = capfd.readouterr()
    assert status == 2
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("wristdrake: error: "), captured.err
    assert re.search(pattern, lines[0]), lines[0]
    assert not (tmp_path / "out" / "log.csv").exists()


@pytest.mark.parametrize("arm_name", ARMS)
@settings(
    max_examples=10,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
    derandomize=True,
)
@given(
    seed=st.integers(0, 2**32 - 1),
    eps_deg=st.sampled_from([0.5, 1.0, 2.0, 5.0]),
    limit_aware=st.booleans(),
    integrator=st.sampled_from(["euler", "ab2"]),
)
def test_the_tube_holds_while_the_operator_changes_the_command(
    arm_name, seed, eps_deg, limit_aware, integrator
):
    """An operator who changes the command every 0.1-0.8 s, in the tube too: commands
    aimed through the singularity, random rotations about the wrist centre, zero,
    linear, huge, a NaN. invariants.check_invariants integrates the exact path from the
    commands and checks the tube (and every other invariant) at every step."""

    rng = np.random.default_rng(seed)
    if arm_name == "random":
        kin, lower, upper = random_opw_arm(rng)
    else:
        kin, lower, upper = arm_setup(arm_name)
    eps = eps_deg * DEG
    theta5 = float(rng.uniform(3.0, 10.0)) * DEG * float(rng.choice([-1.0, 1.0]))
    theta6 = float(rng.uniform(-math.pi, math.pi))
    q0 = near_singular_start(kin, lower, upper, theta5, theta6, rng)
    config = params.ControllerConfig(
        rate_limits=(0.5,) * 6,
        position_lower=tuple(lower),
        position_upper=tuple(upper),
        limit_aware=limit_aware,
        singular_tolerance=eps,
        integrator=integrator,
        arm=kin,
        compiled=False,
    )
    segments, t = [], 0.0
    while t < 3.0:
        kind = rng.choice(["aimed", "aimed", "rotation", "zero", "linear", "huge", "nan"])
        theta = kin.canonical(q0)
        if kind in ("aimed", "rotation", "huge"):
            aim = float(rng.uniform(0.0, 1.2)) if kind == "aimed" else None
            w = aimed_command(
                kin, theta[4], theta[5], float(rng.uniform(-math.pi, math.pi)), aim, eps, 0.0
            )
            w *= 0.5 if kind != "huge" else 1e6
            twist = np.concatenate([w, wrist_centre_still(kin, w)])
        elif kind == "linear":
            twist = np.concatenate([np.zeros(3), 0.05 * rng.normal(size=3)])
        elif kind == "nan":
            twist = np.array([np.nan, 0, 0, 0, 0, 0])
        else:
            twist = np.zeros(6)
        segments.append((t, twist))
        t += float(rng.uniform(0.1, 0.8))
    trace = loop.run_loop(q0, segments, config, int(round(3.0 / config.period)))
    report = invariants.check_invariants(
        trace,
        rate_limits=config.rate_limits,
        lower=lower,
        upper=upper,
        period=config.period,
        coordination_band=config.coordination_band,
        limit_aware=limit_aware,
        arm=kin,
        singular_tolerance=eps,
    )
    assert report["violations"] == []
    assert report["max_tube_deviation_rad"] <= eps + invariants.TUBE_SLACK_RAD


def test_set_config_to_zero_leaves_the_tube_for_good():
    """In the tube, set_config(eps = 0) (compiled or not): the next updates are the
    exact step, the deviation output is 0 and the tracking flag cleared, so raising
    eps again does not resume from the old reference."""
    from pydrake.systems.analysis import Simulator

    from wristdrake.control import controller as ctl

    kin, lower, upper, q0, w = _cut_case(1.0)
    p1 = params.ControllerConfig(rate_limits=(0.5,) * 6, singular_tolerance=1.0 * DEG)
    h = p1.period
    for compiled in (True, False):
        system = ctl.WristRateController(p1)
        simulator = Simulator(system)
        context = simulator.get_mutable_context()
        system.GetInputPort("commanded_twist").FixValue(context, np.concatenate([w, np.zeros(3)]))
        port = system.GetInputPort("joint_positions")
        q = np.array(q0)
        k = 0
        for k in range(40):
            port.FixValue(context, q)
            simulator.AdvanceTo(k * h + 0.5 * h)  # the update at k h
            q = q + h * system.GetOutputPort("joint_rates").Eval(context)
            deviation = system.GetOutputPort("orientation_deviation").Eval(context)[0]
            if system.get_memory(context).tracking and deviation > 0.1 * DEG:
                break
        assert system.get_memory(context).tracking and deviation > 0.1 * DEG
        system.set_config(params.ControllerConfig(rate_limits=(0.5,) * 6, compiled=compiled))
        assert system.compiled == (compiled and fast_available())
        port.FixValue(context, q)
        simulator.AdvanceTo((k + 1) * h + 0.5 * h)
        assert not system.get_memory(context).tracking
        assert system.GetOutputPort("orientation_deviation").Eval(context)[0] == 0.0


def fast_available():
    try:
        from wristdrake import kernel as fast
    except ImportError:
        return False
    return fast.AVAILABLE


@pytest.mark.parametrize("joint, side, limit_deg", [(3, "upper", 3.0), (4, "lower", -2.0)])
def test_a_cut_the_limits_forbid_is_not_started(joint, side, limit_deg):
    """The doc's cut case (theta5 = 6 deg, 0.5 rad/s 5 deg off -Y6, delta 0.52 deg)
    with joint 4 kept below 3 deg (the chord needs about 5 deg) or joint 5 above -2
    deg (the other branch needs -6 deg and beyond): the wrist cannot cut, so the
    tube must not start one (resolved_rate.tube_entry checks the room). An
    independent check: the hand reaches the same ideal time as with eps = 0 (the
    exact path, nearest point of R0 exp(t [w]x) on a 1 ms grid), not frozen in a
    tube it cannot leave (before the room check: ideal time 0.46 and 0.28 s, frozen
    0.8 deg off the path, for good)."""
    kin = kinematics.PAPER_ARM
    lower, upper = np.array(params.DEFAULT_LOWER), np.array(params.DEFAULT_UPPER)
    (lower if side == "lower" else upper)[joint] = limit_deg * DEG
    q0 = np.array([0, 30, 60, 0, 6, 0]) * DEG
    w = 0.5 * np.array([math.cos(-85 * DEG), math.sin(-85 * DEG), 0.0])
    reached = {}
    for eps in (0.0, 1.0 * DEG):
        p, poses, results = run_steps(
            kin,
            lower,
            upper,
            q0,
            w,
            eps,
            limit_aware=True,
            integrator="ab2",
            rate=0.5,
            duration=8.0,
        )
        R0 = kinematics.hand_rotation(q0)
        ts = np.linspace(0.0, 6.0, 6001)
        gaps = [
            kinematics.rotation_angle(
                R0 @ rr.rotation_exp(t * w), kinematics.hand_rotation(poses[-1])
            )
            for t in ts
        ]
        reached[eps] = ts[int(np.argmin(gaps))]
        assert not results[-1].memory.tracking
    assert reached[1.0 * DEG] >= reached[0.0] - 0.01
    assert reached[0.0] > 2.0


def test_the_tube_does_not_serve_a_hand_far_from_the_singularity():
    """theta5 = 60 deg, |w| just within the rate limits: the exact step is slowed by
    1 / sin(theta5) = 1.15 (G < 1) with the closest approach just behind, but the
    hand is outside the singular neighbourhood (TOLERANCE_NEAR = 10 deg): no tube."""
    kin = kinematics.PAPER_ARM
    lower, upper = np.array(params.DEFAULT_LOWER), np.array(params.DEFAULT_UPPER)
    q0 = np.array([0, 30, 60, 0, 60, 0]) * DEG
    w = 0.499 * np.array([1.0, 0.0, 0.0])
    p, poses, results = run_steps(
        kin,
        lower,
        upper,
        q0,
        w,
        2 * DEG,
        limit_aware=True,
        integrator="ab2",
        rate=0.5,
        duration=2.0,
    )
    assert min(r.scale for r in results) < 1.0  # slowed: the trigger's first condition
    assert not any(r.status & rr.STATUS_TOLERANCE for r in results)


def test_a_huge_twist_with_a_linear_part_is_not_taken_for_a_rotation():
    """5e100 rad/s with 1e91 m/s at the wrist centre is not a rotation about it, though
    divided by its largest component (the step's overflow rescue) the linear part is
    2e-10 m/s, below PURE_ROTATION: the test reads the twist as sent."""
    q = np.array([0, 30, 60, 0, 6, 0]) * DEG
    p = params.ControllerConfig(
        rate_limits=(0.5,) * 6, singular_tolerance=1 * DEG, limit_aware=True
    )
    w = 1e101 * 0.5 * np.array([math.cos(-85 * DEG), math.sin(-85 * DEG), 0.0])
    out = rr.solve_step(q, np.r_[w, 1e91, 0, 0], p, rr.StepMemory())
    assert not out.status & rr.STATUS_TOLERANCE


def test_a_blocked_tube_ends_and_the_command_moves_the_hand():
    """A tube whose reference lies beyond a joint limit (joint 4 at its upper limit,
    the reference 0.5 deg further, theta5 = 30 deg so joints 5 and 6 make up only part
    of it) and a linear command (the tube waits for the hand to close on the
    reference first): the hand closes as far as the limit lets it, then no step
    closes further, so the tube ends where the hand is (status blocked, within eps of
    the reference) and the step is the exact one from there: the same rates as a
    step with no tube at all (here limit_aware's: the command needs joint 4 past its
    limit, so the whole command is scaled to a stop, as without the tolerance)."""
    q = np.array([0, 30, 60, 10, 30, 0]) * DEG
    lower, upper = np.array(params.DEFAULT_LOWER), np.array(params.DEFAULT_UPPER)
    upper[3] = q[3]
    p = params.ControllerConfig(
        rate_limits=(0.5,) * 6,
        position_upper=tuple(upper),
        limit_aware=True,
        singular_tolerance=1 * DEG,
        integrator="ab2",
    )
    R_ref = kinematics.hand_rotation(q + np.array([0, 0, 0, 0.5 * DEG, 0, 0]))
    twist = np.array([0, 0, 0, 0.05, 0, 0])
    memory, history = rr.StepMemory(started=True, tracking=True, reference=R_ref), np.zeros(6)
    for _ in range(200):
        out = rr.solve_step(q, twist, p, memory)
        if not out.status & rr.STATUS_TOLERANCE:
            break
        assert out.memory.tracking and np.abs(out.rates[:3]).max() == 0.0  # waits
        memory = out.memory
        q, history = integrate_step(q, out.rates, history, True, p.period, "ab2", lower, upper)
    else:
        raise AssertionError("the tube never ended")
    assert out.status & rr.STATUS_BLOCKED and not out.memory.tracking
    assert 0.0 < out.deviation <= 0.5 * DEG
    free = rr.solve_step(q, twist, p, dataclasses.replace(memory, tracking=False, reference=None))
    np.testing.assert_allclose(out.rates, free.rates, rtol=0, atol=1e-15)


def test_a_tube_a_limit_blocks_does_not_start_again_and_drift():
    """Sample 93 of singular_neighbourhood.yaml with eps = 0.5 deg: in the tube joint 6
    reaches its -270 deg limit, the tube can neither advance nor close and ends
    (blocked). A limit-slowed step must not start a new tube from where the hand
    is: each new start took a new reference, and over the steps the hand drifted
    5.6 deg from the commanded path. The analysis' orientation error, against the
    ideal motion from the run's start (independent of the controller's reference),
    stays within eps (plus the exact step's own 0.03 deg)."""
    s = _scenario(0.5, [0, 30, 60, 0, 4.61066874434265, -177.90314576112686], 63.65886679331285)
    log = simulation.simulate(s)
    status = log.status.astype(int)
    blocked = np.flatnonzero(status & rr.STATUS_BLOCKED)
    assert len(blocked) > 0
    assert not np.any(status[blocked[0] + 1 :] & rr.STATUS_TOLERANCE)
    assert analysis.analyze(log).orientation_error_deg <= 0.5 + 0.03
