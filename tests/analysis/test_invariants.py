"""Invariants under random input (property-based, hypothesis).

For random valid parameters, random initial configurations (exactly singular
ones included: theta5 = 0, theta3 = 0, both, and joints at their limits) and
random piecewise-constant operator twists (zero, pure wz, pure linear, one axis,
all six, far beyond the limits, NaN and infinity), whole runs of both methods
and both integrators, with and without ``limit_aware``, keep the invariants of
:mod:`wristdrake.apps.soak` (rate limits to 1e-12 relative, angle limits, direction
of the achieved twist, hand still in the coordinated movement, faults, no NaN).

Profiles: the default runs in well under a minute; set
``WRISTDRAKE_HYPOTHESIS_PROFILE=long`` for 20 times as many examples.
"""

import dataclasses
import math
import os
from unittest import mock

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, target
from hypothesis import strategies as st

from wristdrake import kernel as fast
from wristdrake.analysis import invariants
from wristdrake.arms import kinematics
from wristdrake.control import controller as ctl
from wristdrake.control import resolved_rate as rr
from wristdrake.scenarios import scenario as scen
from wristdrake.simulation import loop

DEG = math.pi / 180.0

settings.register_profile(
    "wristdrake-default",
    max_examples=500,
    deadline=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.register_profile(
    "wristdrake-long",
    max_examples=10000,
    deadline=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
_PROFILE = os.environ.get("WRISTDRAKE_HYPOTHESIS_PROFILE", "default")
if _PROFILE not in ("default", "long"):
    raise ValueError(f"WRISTDRAKE_HYPOTHESIS_PROFILE must be default or long, got {_PROFILE!r}")
LOOP = settings.get_profile(f"wristdrake-{_PROFILE}")
DIAGRAM = settings(LOOP, max_examples=max(8, LOOP.max_examples // 5))

PERIODS = (1.0 / 32.0, 1.0 / 64.0, 0.01, 0.1)


@st.composite
def parameters(draw):
    """A valid controller set-up and joint limits (rad, rad/s, s)."""
    lower = [-draw(st.floats(3.0, 270.0)) * DEG for _ in range(6)]
    upper = [draw(st.floats(3.0, 270.0)) * DEG for _ in range(6)]
    return dict(
        method=draw(st.sampled_from(ctl.METHODS)),
        integrator=draw(st.sampled_from(ctl.INTEGRATORS)),
        limit_aware=draw(st.booleans()),
        rate_limits=[draw(st.floats(0.05, 3.0)) for _ in range(6)],
        dead_band=10.0 ** draw(st.floats(-6.0, -0.5)),
        coordination_band=10.0 ** draw(st.floats(-5.0, -1.3)),
        period=draw(st.sampled_from(PERIODS)),
        lower=lower,
        upper=upper,
    )


def _angle(draw, lo, hi, special):
    special = [x for x in special if lo <= x <= hi] + [lo, hi]
    return draw(st.one_of(st.sampled_from(special), st.floats(lo, hi)))


@st.composite
def initial_positions(draw, p):
    """q_0 within the limits, often exactly singular or at a limit (rad)."""
    q = []
    for i in range(6):
        lo, hi = p["lower"][i], p["upper"][i]
        special = [0.0]
        if i in (2, 4):  # the elbow (theta3) and the wrist (theta5) singularities
            special += [1e-9, -1e-9, 0.5 * p["coordination_band"], 2 * p["dead_band"]]
        q.append(_angle(draw, lo, hi, special))
    return q


@st.composite
def twists(draw, limits):
    """One operator command (hand axes), of one of the kinds the operator sends."""
    m = min(limits)
    mag = m * 10.0 ** draw(st.floats(-2.0, 1.0))
    sign = draw(st.sampled_from([-1.0, 1.0]))
    kind = draw(st.sampled_from(["zero", "wz", "linear", "axis", "all", "huge", "not_finite"]))
    t = np.zeros(6)
    if kind == "wz":
        t[2] = sign * mag
    elif kind == "linear":
        t[3:] = [draw(st.floats(-1.0, 1.0)) for _ in range(3)]
        t[3] += 1e-3
        t[3:] *= 0.5 * mag / np.linalg.norm(t[3:])
    elif kind == "axis":
        t[draw(st.integers(0, 5))] = sign * mag
    elif kind == "all":
        t = np.array([draw(st.floats(-1.0, 1.0)) for _ in range(6)]) * mag
    elif kind == "huge":
        t = np.array([draw(st.floats(-1.0, 1.0)) for _ in range(6)])
        t[draw(st.integers(0, 5))] = sign
        t *= 10.0 ** draw(st.floats(3.0, 300.0))
    elif kind == "not_finite":
        t = np.array([draw(st.floats(-1.0, 1.0)) for _ in range(6)]) * mag
        t[draw(st.integers(0, 5))] = draw(st.sampled_from([math.nan, math.inf, -math.inf]))
    return t


# Every shipped arm (issue "any spherical-wrist arm"): its model, hand frame and the
# kinematics fitted from its plant. Limits and rates are drawn as for the paper's arm.
ARM_MODELS = {
    "paper": ("package://wristdrake/arm.sdf", None),
    "abb_irb2400": ("package://wristdrake/abb_irb2400.urdf", "tool0"),
    "kuka_kr6r900sixx": ("package://wristdrake/kuka_kr6r900sixx.urdf", "tool0"),
}
_FITTED = {}


def arm_kinematics(name):
    """The fitted :class:`wristdrake.arms.kinematics.ArmKinematics` of shipped arm ``name``."""
    if name not in _FITTED:
        from wristdrake.arms import model as arm

        url, hand = ARM_MODELS[name]
        plant, handles = arm.make_arm_plant(url=url, spec=arm.ArmSpec(hand_frame=hand))
        _FITTED[name] = arm.fit_arm_kinematics(plant, handles)
    return _FITTED[name]


@st.composite
def runs(draw, max_segments=6):
    """(parameters, q_0, segments [(start s, twist)], duration s); parameters["arm"]
    names the shipped arm."""
    p = dict(draw(parameters()))
    p["arm"] = draw(st.sampled_from(sorted(ARM_MODELS)))
    q0 = draw(initial_positions(p))
    segments, t = [], 0.0
    for _ in range(draw(st.integers(1, max_segments))):
        segments.append((t, draw(twists(p["rate_limits"]))))
        t += draw(st.floats(0.05, 2.0))
    return p, q0, segments, max(t, p["period"])  # at least one control period


def _config(p):
    return ctl.ControllerConfig(
        method=p["method"],
        dead_band=p["dead_band"],
        coordination_band=p["coordination_band"],
        rate_limits=tuple(p["rate_limits"]),
        position_lower=tuple(p["lower"]),
        position_upper=tuple(p["upper"]),
        period=p["period"],
        integrator=p["integrator"],
        limit_aware=p["limit_aware"],
        arm=arm_kinematics(p.get("arm", "paper")),
    )


def _check(trace, config):
    report = invariants.check_invariants(
        trace,
        rate_limits=config.rate_limits,
        lower=config.position_lower,
        upper=config.position_upper,
        period=config.period,
        coordination_band=config.coordination_band,
        limit_aware=config.limit_aware,
        arm=config.arm,
    )
    assert report["violations"] == []
    # Steer the search toward the worst cases seen so far.
    target(report["max_direction_error_rad"] * 1e9, label="direction error (nrad)")
    target(report["max_coordinated_tip_step_m"] * 1e9, label="coordinated tip step (nm)")
    return report


@LOOP
@given(runs())
def test_invariants_of_the_plain_functions(run):
    """solve_step + integrate_step over a whole run keep every invariant."""
    p, q0, segments, duration = run
    config = _config(p)
    n = int(math.floor(duration / config.period + 1e-9))
    trace = loop.run_loop(q0, segments, config, n)
    _check(trace, config)


def _scenario(p, q0, duration):
    url, hand = ARM_MODELS[p.get("arm", "paper")]
    s = scen.Scenario(
        duration=duration,
        integrator=p["integrator"],
        initial_positions_deg=[x / DEG for x in q0],
        model=url,
        arm=scen.ArmScenario(hand_frame=hand),
    )
    s.controller = scen.ControllerScenario(
        method=p["method"],
        dead_band=p["dead_band"],
        coordination_band_deg=p["coordination_band"] / DEG,
        rate_limits=list(p["rate_limits"]),
        period=p["period"],
        limit_aware=p["limit_aware"],
    )
    s.position_limits_deg = {i + 1: [p["lower"][i] / DEG, p["upper"][i] / DEG] for i in range(6)}
    return s


@DIAGRAM
@given(runs(max_segments=4))
def test_invariants_of_the_diagram_and_agreement_with_the_plain_functions(run):
    """The Drake diagram keeps every invariant and makes the plain functions' numbers."""
    p, q0, segments, duration = run
    s = _scenario(p, q0, duration)
    # The diagram's controller on the plain-Python law, as the loop (compiled off): the
    # compiled law's own agreement (to 1e-12 a step) is tests/control/test_kernel.py's. The two
    # forms are not compared over a whole run here: at theta5 = 0 exactly, eq. 6's
    # sgn(sin theta5) turns a theta5 rate of +-1e-19 (rounding of w123) into joint 4's
    # direction at the full band rate.
    with mock.patch.object(fast, "AVAILABLE", False):
        trace, sim = loop.run_diagram(s, segments)
    config = sim.controller.config
    _check(trace, config)
    n = len(trace.t) - 1
    plain_config = dataclasses.replace(config, compiled=False)
    plain = loop.run_loop(
        np.clip(s.initial_positions, sim.lower, sim.upper), segments, plain_config, n
    )
    # Same equations in the same order: the diagram adds no numerics of its own.
    np.testing.assert_allclose(trace.q, plain.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(trace.v, plain.v, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(trace.fault, plain.fault)


# --- the checker itself can fail (so the properties above are not vacuous) ------


def _basic_trace():
    params = ctl.ControllerConfig(method="coordinated", integrator="ab2")
    segments = [(0.0, np.array([0.5, 0.0, 0.0, 0.0, 0.0, 0.0]))]
    return loop.run_loop(np.zeros(6), segments, params, 200), params


def _report(trace, params):
    return invariants.check_invariants(
        trace,
        rate_limits=params.rate_limits,
        lower=params.position_lower,
        upper=params.position_upper,
        period=params.period,
        coordination_band=params.coordination_band,
    )


def test_checker_passes_the_paper_basic_maneuver():
    """The paper's basic coordinated maneuver (figs. 5, 7): ~100 coordinated steps, then
    resolved rate along the command; the counter-rotation at theta5 = 0 leaves the tip still."""
    trace, params = _basic_trace()
    r = _report(trace, params)
    assert r["violations"] == []
    # pi/2 rad at 0.5 rad/s = 3.14 s = 100.5 steps of 1/32 s (paper result 4).
    assert 99 <= r["coordinated_steps"] <= 102
    assert r["max_coordinated_tip_step_m"] == 0.0  # theta5 held at exactly 0
    # 201 steps - 101 coordinated - 24 settling (the AB2 term decays by 3 per step to 1e-12).
    assert r["direction_steps"] >= 70
    assert r["max_direction_error_rad"] < 1e-12
    assert r["max_rate_ratio"] == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize(
    "corrupt, expected",
    [
        (lambda tr: tr.v.__setitem__((150, 4), 0.5 * (1 + 1e-9)), "rate ratio"),
        (lambda tr: tr.q.__setitem__((150, 4), 96 * DEG), "outside the limits"),
        (lambda tr: tr.v.__setitem__((150, 3), tr.v[150, 3] + 0.01), "off the command"),
        (lambda tr: tr.q.__setitem__((50, 4), 1e-3), "moved"),
        (lambda tr: tr.tip.__setitem__((30, 1), math.nan), "not finite"),
        (lambda tr: tr.fault.__setitem__(120, 1.0), "no recovery"),
    ],
)
def test_checker_reports_each_kind_of_violation(corrupt, expected):
    """Each invariant, broken on purpose in a good trace, is reported."""
    trace, params = _basic_trace()
    corrupt(trace)
    r = _report(trace, params)
    assert any(expected in line for line in r["violations"]), r["violations"]


# --- command hygiene (issue: NaN/inf commands, commands far beyond the limits) ---


def test_non_finite_command_holds_the_arm_for_that_step_and_recovers():
    """A NaN, then +inf, then a good command: two faulted steps with zero rates and
    the arm still; the good command after them moves the arm with fault 0."""
    params = ctl.ControllerConfig(method="resolved_rate", integrator="ab2")
    h = params.period
    good = np.array([0.1, 0.0, 0.05, 0.01, 0.0, 0.0])
    segments = [
        (0.0, good),
        (10 * h, np.array([math.nan, 0, 0, 0, 0, 0])),
        (11 * h, np.array([0, 0, 0, math.inf, 0, 0])),
        (12 * h, good),
    ]
    q0 = np.array([0.1, 0.4, 0.8, 0.2, 0.6, 0.3])
    tr = loop.run_loop(q0, segments, params, 20)
    assert tr.fault[10] == rr.FAULT_TWIST_NOT_FINITE
    assert tr.fault[11] == rr.FAULT_TWIST_NOT_FINITE
    np.testing.assert_array_equal(tr.v[10:12], 0.0)
    np.testing.assert_array_equal(tr.q[12], tr.q[10])  # held for both steps
    assert tr.fault[12] == rr.FAULT_NONE and tr.fault[9] == rr.FAULT_NONE
    # After the fault the memory is cleared, so step 12 equals a fresh step at q_12.
    fresh = rr.solve_step(tr.q[12], good, params, rr.StepMemory(started=True))
    np.testing.assert_allclose(tr.v[12], fresh.rates, rtol=0, atol=1e-15)
    assert np.any(tr.q[13] != tr.q[12])


def test_controller_system_faults_on_nan_positions_and_recovers():
    """The LeafSystem: NaN joint_positions give fault 2 and zero rates; good ones clear it."""
    c = ctl.WristRateController(method="resolved_rate")
    context = c.CreateDefaultContext()
    c.GetInputPort("commanded_twist").FixValue(context, [0.2, 0, 0, 0, 0, 0])
    port = c.GetInputPort("joint_positions")
    port.FixValue(context, [0, 0, 0.5, 0, math.nan, 0])
    context.SetDiscreteState(c.EvalUniquePeriodicDiscreteUpdate(context))
    assert c.GetOutputPort("fault").Eval(context)[0] == rr.FAULT_POSITIONS_NOT_FINITE
    np.testing.assert_array_equal(c.GetOutputPort("joint_rates").Eval(context), 0.0)
    port.FixValue(context, [0, 0, 0.5, 0, 0.5, 0])
    context.SetDiscreteState(c.EvalUniquePeriodicDiscreteUpdate(context))
    assert c.GetOutputPort("fault").Eval(context)[0] == rr.FAULT_NONE
    # eq. 4 at theta6 = 0: theta4_dot = -wx / sin(theta5) = -0.2 / sin(0.5) = -0.417 rad/s.
    np.testing.assert_allclose(
        c.GetOutputPort("joint_rates").Eval(context)[3], -0.2 / math.sin(0.5), rtol=1e-12
    )


@pytest.mark.parametrize("peak", [1e6, 1e100, 1e300, 1e308])
def test_command_far_beyond_the_limits_is_scaled_not_passed(peak):
    """|twist| up to 1e308 (rates would overflow): finite rates, the most loaded joint at
    its limit exactly, J v parallel to the command and, while G is a normal float, J v = G t."""
    params = ctl.ControllerConfig(method="resolved_rate", integrator="ab2")
    q = np.array([0.1, 0.4, 0.8, 0.2, 0.6, 0.3])
    twist = peak * np.array([1.0, -0.5, 0.25, 1.0, 0.3, -0.2])
    out = rr.solve_step(q, twist, params, rr.StepMemory())
    assert out.fault == rr.FAULT_NONE and np.all(np.isfinite(out.rates))
    assert np.max(np.abs(out.rates) / params.rate_limits) == pytest.approx(1.0, rel=1e-12)
    J = kinematics.hand_jacobian(q)
    assert invariants.direction_angle(J, out.rates, twist) < 1e-12
    if out.scale > 1e-290:
        np.testing.assert_allclose(J @ out.rates, out.scale * twist, rtol=1e-10)
