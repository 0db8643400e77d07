"""The method and its analysis have no absolute length: an arm built k times larger, commanded
k times faster along its hand, moves its joints the same way and is judged the same.

Source of every expected number: the same scenario on the arm as shipped (k = 1), in
normalized units (lengths / k; angles, rates and times as they are). The scaled arms are
made by scaling every length of the shipped ABB IRB 2400's URDF (link origins, geometry),
and fitted by wristdrake as any model is.
"""

import dataclasses
import math
import re
from pathlib import Path

import numpy as np
import pytest

from wristdrake.analysis import metrics as analysis
from wristdrake.arms import kinematics
from wristdrake.control import resolved_rate as rr
from wristdrake.control.config import ControllerConfig
from wristdrake.scenarios import scenario as scen
from wristdrake.simulation import runner as simulation
from wristdrake.station import station

ROOT = Path(__file__).resolve().parents[2]
COMBINED = ROOT / "examples" / "arms" / "abb_irb2400_combined.yaml"
# 0.035: the ABB at 5 cm of reach (a desktop arm); 10: a 15 m arm.
SCALES = (0.035, 0.1, 10.0)


def _scaled(match, k):
    values = " ".join(repr(float(x) * k) for x in match.group(2).split())
    return f'{match.group(1)}="{values}"'


def scaled_urdf(text, k):
    """The URDF with every length times k: origins' xyz, cylinders, boxes, spheres
    (joint axes, limits, masses as they are)."""
    text = re.sub(
        r"<origin[^>]*>",
        lambda m: re.sub(r'(xyz)="([^"]*)"', lambda n: _scaled(n, k), m.group(0)),
        text,
    )
    return re.sub(r'(radius|length|size)="([^"]*)"', lambda m: _scaled(m, k), text)


def scaled_scenario(tmp_path, k, path=COMBINED):
    """The shipped scenario on the ABB scaled by k: the tip offset and the commanded
    linear velocities times k too."""
    s = scen.load_scenario(path)
    if k != 1.0:
        assert s.model == "package://wristdrake/abb_irb2400.urdf"
        model = tmp_path / f"abb_irb2400_x{k!r}.urdf"
        model.write_text(scaled_urdf((ROOT / "models" / "abb_irb2400.urdf").read_text(), k))
        s.model = str(model)
        s.arm.tip_offset = tuple(k * x for x in s.arm.tip_offset)
        for c in s.command:
            c.twist = [*c.twist[:3], *(k * x for x in c.twist[3:])]
    return s


def scaled_kinematics(kin, k):
    """ArmKinematics with every length times k (the model's fit of a scaled URDF)."""
    lengths = kinematics.OpwLengths(
        **{f: k * v for f, v in dataclasses.asdict(kin.lengths).items()}
    )
    return dataclasses.replace(
        kin, lengths=lengths, p_BO=k * kin.p_BO, p_FH=k * kin.p_FH, p_HT=k * kin.p_HT
    )


def test_the_paper_arms_numbers_are_the_paper_arms():
    """On the paper's arm the scaled lengths are the parameters themselves, to the bit."""
    assert kinematics.PAPER_LENGTHS.reach == kinematics.PAPER_REACH == 0.864
    assert kinematics.PAPER_LENGTHS.length_scale == 1.0
    assert ControllerConfig().arm_filter == (0.02, 0.02)


@pytest.fixture(scope="module")
def abb():
    return station.resolve_arm(scen.load_scenario(COMBINED))


@pytest.mark.parametrize("k", SCALES)
def test_the_elbow_filter_acts_the_same_on_an_arm_of_any_size(abb, k):
    """One step (the law compiled and as plain Python) at 400 poses, half of them
    within 6 deg of the ABB's straight elbow: the same joint rates (1e-9 relative) and the
    same status on the arm scaled by k. Before, the 0.02 m/rad threshold filtered the
    5 cm arm's elbow at every pose (status arm_damped, the twist off its command)."""
    rng = np.random.default_rng(18)
    base = dataclasses.replace(abb.config, method="resolved_rate")
    big = dataclasses.replace(base, arm=scaled_kinematics(base.arm, k))
    plain = {
        True: (base, big),
        False: tuple(dataclasses.replace(c, compiled=False) for c in (base, big)),
    }
    _, psi3 = base.arm.lengths.forearm
    lower, upper = abb.lower, abb.upper
    damped = 0
    for i in range(400):
        q = lower + (upper - lower) * rng.uniform(0.05, 0.95, 6)
        if i % 2:  # near the elbow singularity: canonical theta3 + psi3 within 6 deg of 0
            theta = base.arm.canonical(q)
            theta[2] = -psi3 + math.radians(rng.uniform(-6.0, 6.0))
            q = base.arm.joints(theta)
            if not np.all((lower <= q) & (q <= upper)):
                continue
        twist = rng.normal(size=6) * np.array([0.3, 0.3, 0.3, 0.1, 0.1, 0.1])
        twist_k = np.concatenate([twist[:3], k * twist[3:]])
        for compiled in (True, False):  # the law compiled and as plain Python
            ref = rr.solve_step(q, twist, plain[compiled][0], rr.StepMemory())
            got = rr.solve_step(q, twist_k, plain[compiled][1], rr.StepMemory())
            assert got.status == ref.status, (i, q, got.status, ref.status)
            np.testing.assert_allclose(got.rates, ref.rates, rtol=1e-9, atol=1e-12)
            assert got.scale == pytest.approx(ref.scale, rel=1e-9, abs=1e-15)
        damped += bool(ref.status & rr.STATUS_ARM_DAMPED)
    assert 0 < damped < 200  # the filter acts near the elbow, not everywhere


@pytest.mark.parametrize("k", (0.035, 10.0))
def test_a_scaled_copy_of_the_abb_runs_and_is_judged_the_same(tmp_path, k):
    """The shipped ABB combined twist (rotation and translation at once) on the URDF
    scaled by k: the same joint motion and status at every step, the tip and the path
    deviation k times the shipped run's, the same lag, orientation error, progress and
    completion."""
    ref = simulation.simulate(scaled_scenario(tmp_path, 1.0))
    log = simulation.simulate(scaled_scenario(tmp_path, k))
    np.testing.assert_allclose(log.q, ref.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(log.v, ref.v, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(log.status, ref.status)
    np.testing.assert_array_equal(log.mode, ref.mode)
    np.testing.assert_allclose(log.tip / k, ref.tip, rtol=0, atol=1e-9)
    m, m_ref = analysis.analyze(log), analysis.analyze(ref)
    assert m.completed == m_ref.completed is True
    assert m.path_deviation_m / k == pytest.approx(m_ref.path_deviation_m, rel=1e-6, abs=1e-12)
    assert m.final_deviation_m / k == pytest.approx(m_ref.final_deviation_m, rel=1e-6, abs=1e-12)
    assert m.lag_s == pytest.approx(m_ref.lag_s, abs=1e-7)
    assert m.orientation_error_deg == pytest.approx(m_ref.orientation_error_deg, abs=1e-7)
    assert m.progress == pytest.approx(m_ref.progress, abs=1e-9)


@pytest.mark.parametrize("k", (0.1, 10.0))
def test_the_completion_tolerance_scales_with_the_arm(k):
    """A run that ends 3-5 mm off the paper arm's ideal path completes (5 mm tolerance);
    the same run on the paper's arm scaled by k ends 3k-5k mm off and completes too (the
    tolerance is 5 mm times the arm's reach / 0.864 m). Before, 30-50 mm on the 8.6 m arm
    was 'not completed'. The orientation tolerance (2 deg) is an angle: no scaling."""
    s = scen.load_scenario(ROOT / "examples" / "basic_coordinated.yaml")
    log = simulation.simulate(s)
    q = log.q.copy()
    q[-1, 1] += 0.0045  # joint 2 a little further at the end: the tip off the path
    args = dict(
        t=log.t,
        q=q,
        v=log.v,
        segments=s.command_segments(),
        rate_limits=log.rate_limits,
        lower=log.lower,
        upper=log.upper,
        period=s.controller.period,
        duration=s.duration,
    )
    m1 = analysis.analyze_run(**args, arm=kinematics.PAPER_ARM)
    assert 0.003 < m1.final_deviation_m < analysis.COMPLETION_TOLERANCE_M
    assert m1.completed
    mk = analysis.analyze_run(**args, arm=scaled_kinematics(kinematics.PAPER_ARM, k))
    assert mk.final_deviation_m / k == pytest.approx(m1.final_deviation_m, rel=1e-6)
    assert mk.completed
    assert mk.orientation_error_deg == pytest.approx(m1.orientation_error_deg, abs=1e-9)


@pytest.mark.parametrize("k, dq", ((0.1, 0.02), (10.0, 0.0045)))
def test_on_path_scales_with_the_arm_as_completion_does(k, dq):
    """Hostile: ``on_path`` (every sample within the completion tolerance) once used the
    unscaled 5 mm while ``completed`` used 5 mm times the arm's scale. Joint 2 0.02 rad
    further at the end puts the paper arm's tip about 17 mm off (off the path); on the
    arm scaled by 0.1 that is 1.7 mm, off its 0.5 mm tolerance, yet it was reported
    on_path. 0.0045 rad (about 4 mm, on the path) on the arm scaled by 10 is about 40 mm,
    within its 50 mm, yet it was reported off the path. Source: the same run on the
    unscaled arm (k = 1), as the test above."""
    s = scen.load_scenario(ROOT / "examples" / "basic_coordinated.yaml")
    log = simulation.simulate(s)
    q = log.q.copy()
    q[-1, 1] += dq
    args = dict(
        t=log.t,
        q=q,
        v=log.v,
        segments=s.command_segments(),
        rate_limits=log.rate_limits,
        lower=log.lower,
        upper=log.upper,
        period=s.controller.period,
        duration=s.duration,
    )
    m1 = analysis.analyze_run(**args, arm=kinematics.PAPER_ARM)
    mk = analysis.analyze_run(**args, arm=scaled_kinematics(kinematics.PAPER_ARM, k))
    assert mk.final_deviation_m / k == pytest.approx(m1.final_deviation_m, rel=1e-6)
    assert m1.on_path is (m1.final_deviation_m < analysis.COMPLETION_TOLERANCE_M)
    assert mk.on_path is m1.on_path
    assert mk.completed is m1.completed
