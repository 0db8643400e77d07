"""The limit_aware option: slow the whole command near a joint-angle limit.

Source of the maneuver: the paper's figs. 8-9 (|theta4| <= 135 deg, start theta4 =
-130 deg, theta5 = theta6 = 0, command wx = 0.5 rad/s). With resolved rate the
equations drive theta4 to -135 deg, where the hard stop holds it while theta6 keeps
turning: the hand rotates about Z6, which nobody commanded. With limit_aware the
whole command slows as theta4 nears its limit, so the hand keeps the commanded
direction and stops.
"""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from wristdrake.analysis import metrics as analysis
from wristdrake.analysis.invariants import direction_angle
from wristdrake.apps import reproduce
from wristdrake.arms import kinematics
from wristdrake.control import resolved_rate as mut
from wristdrake.control.config import ControllerConfig
from wristdrake.scenarios import catalog as examples_index
from wristdrake.scenarios import scenario as scen
from wristdrake.simulation import runner as simulation

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

DEG = math.pi / 180.0
EXAMPLE = str(EXAMPLES / "theta4_limit_resolved_rate.yaml")


def _rotation_vector(R):
    """The rotation vector (rad) of a rotation matrix (angles below pi)."""
    angle = math.acos(max(-1.0, min(1.0, (np.trace(R) - 1.0) / 2.0)))
    if angle < 1e-15:
        return np.zeros(3)
    axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return angle * axis / (2.0 * math.sin(angle))


def _uncommanded_rotation_deg(log):
    """Largest rotation of the hand, from its start, about any axis but X_H (deg).

    The command is a constant wx in hand axes, so the ideal hand turns about its
    initial X axis only: R_0^T R(t) = Rx(angle). Components 2 and 3 of the
    rotation vector of R_0^T R(t) are rotation nobody commanded.
    """
    R0 = kinematics.hand_rotation(log.q[0])
    off_axis = [
        np.linalg.norm(_rotation_vector(R0.T @ kinematics.hand_rotation(q))[1:]) for q in log.q
    ]
    return math.degrees(max(off_axis))


@pytest.fixture(scope="module")
def theta4_runs():
    logs = {}
    for aware in (False, True):
        s = scen.load_scenario(EXAMPLE)
        s.controller.limit_aware = aware
        logs[aware] = simulation.simulate(s)
    return logs


def test_paper_resolved_rate_rotates_the_hand_about_an_uncommanded_axis(theta4_runs):
    """Without the option (the paper, fig. 9): theta4 stops at -135 deg and the hand
    turns about Z6 as theta6 goes on: tens of degrees of uncommanded rotation."""
    log = theta4_runs[False]
    assert np.min(log.q[:, 3]) == pytest.approx(-135 * DEG, abs=1e-12)  # the hard stop
    assert _uncommanded_rotation_deg(log) > 45.0
    assert analysis.analyze(log).orientation_error_deg > 45.0


def test_limit_aware_hand_keeps_the_commanded_axis_and_stops(theta4_runs):
    """With the option: theta4 approaches -135 deg without reaching it, the hand
    turns about no uncommanded axis (below 1e-3 deg, against > 45 deg without), and
    it stops: the last second moves the probe tip by less than a micrometre."""
    log = theta4_runs[True]
    q4 = log.q[:, 3]
    assert np.all(q4 > -135 * DEG)
    assert np.min(q4) < -134.9 * DEG  # it did go to the limit, slowing down
    assert _uncommanded_rotation_deg(log) < 1e-3
    assert analysis.analyze(log).orientation_error_deg < 1e-3
    last_second = int(round(1.0 / log.scenario.controller.period))
    assert np.linalg.norm(log.tip[-1] - log.tip[-last_second]) < 1e-6
    slowed = (log.status.astype(int) & mut.STATUS_LIMIT_SLOWED) != 0
    assert slowed[-1] and log.scale[-1] < 1e-6


def test_limit_aware_slowed_steps_keep_the_commanded_direction(theta4_runs):
    """Every slowed step moves the hand along the command (J v parallel to the twist):
    the option scales all six rates by one factor."""
    log = theta4_runs[True]
    twist = np.array(log.scenario.command[0].twist)
    slowed = np.flatnonzero((log.status.astype(int) & mut.STATUS_LIMIT_SLOWED) != 0)
    assert len(slowed) > 100
    for k in slowed:
        if int(log.status[k]) & mut.STATUS_DEAD_BAND:
            # eq. 6 changes the direction itself; the option only scales what it gets.
            continue
        assert direction_angle(kinematics.hand_jacobian(log.q[k]), log.v[k], twist) < 1e-9


def test_limit_aware_keeps_the_coordinated_result():
    """The coordinated method with the option makes the paper's theta4-limit maneuver
    (result 5: theta4 turns positive, theta6 negative, then joint 5 tilts the hand
    along the ideal path to its -95 deg limit). The one difference: joint 5 now slows
    into its limit instead of hitting it, so it ends a few millidegrees short, with
    the same progress along the ideal path."""
    logs, metrics = {}, {}
    for aware in (False, True):
        s = scen.load_scenario(str(EXAMPLES / "theta4_limit_coordinated.yaml"))
        s.controller.limit_aware = aware
        logs[aware] = simulation.simulate(s)
        metrics[aware] = analysis.analyze(logs[aware])
    log, m = logs[True], metrics[True]
    assert log.q[-1, 3] > -130 * DEG and log.q[-1, 5] < 0.0
    assert m.path_deviation_m < 1e-6  # on the ideal path
    assert m.orientation_error_deg < 1e-4
    assert -95 * DEG < log.q[-1, 4] < -94.99 * DEG
    assert logs[False].q[-1, 4] == pytest.approx(-95 * DEG, abs=1e-12)
    assert m.progress == pytest.approx(metrics[False].progress, abs=1e-4)


def test_scenario_field_turns_the_option_off_and_on_is_the_default():
    """``controller.limit_aware`` in a scenario reaches the controller; without it the
    controller is limit-aware (the library's default), and the paper's scenarios say
    ``false`` (the paper's hard stop)."""
    s = scen.load_scenario(text="controller: {method: resolved_rate, limit_aware: false}\n")
    sim = simulation.make_simulation(s, log=False)
    assert sim.controller.config.limit_aware is False
    default = simulation.make_simulation(scen.load_scenario(text="name: x\n"), log=False)
    assert default.controller.config.limit_aware is True
    assert ControllerConfig().limit_aware is True
    for name in reproduce.PAPER_MANEUVERS:
        assert examples_index.load_example(name).controller.limit_aware is False, name
    # The comparison's maneuvers on the paper's arm (examples/compare/) too.
    compare_files = sorted((EXAMPLES / "compare").glob("*.yaml"))
    assert len(compare_files) == 6
    for path in compare_files:
        assert scen.load_scenario(path).controller.limit_aware is False, path.name


def _params(integrator="euler"):
    return ControllerConfig(
        method="resolved_rate",
        dead_band=1e-5,
        coordination_band=1e-4,
        rate_limits=(1.0,) * 6,
        position_lower=(-1.0,) * 6,
        position_upper=(1.0,) * 6,
        period=0.1,
        integrator=integrator,
        limit_aware=True,
    )


def test_limit_scale_at_far_from_and_near_a_limit():
    """G_L by hand (Euler, h = 0.1 s, limits +-1 rad, M = 1 rad/s so a = 8 rad/s^2:
    a step toward the limit of at most min(h sqrt(2 a r), r - 1e-9), mut.limit_step)."""
    p = _params()
    memory = mut.StepMemory()
    zero = np.zeros(6)
    u = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
    # Far: 1 rad from the limit allows 0.1 sqrt(16) = 0.4 rad; the step is 0.1 rad.
    assert mut.limit_scale(np.zeros(6), u, zero, memory, p) == 1.0
    # 0.2 rad from the upper limit, beyond the braking room M^2 / (2 a) = 1/16 rad and
    # the step M h = 0.1 rad: free.
    q = np.array([0, 0, 0, 0.8, 0, 0])
    assert mut.limit_scale(q, u, zero, memory, p) == 1.0
    # 0.1 rad from it: the step may cover the room less 1e-9 rad only.
    q = np.array([0, 0, 0, 0.9, 0, 0])
    assert mut.limit_scale(q, u, zero, memory, p) == pytest.approx(1.0 - 1e-8, rel=1e-12)
    # 0.01 rad from it (within 2 a h^2 = 0.16 rad): the last step, the room less 1e-9.
    q = np.array([0, 0, 0, 0.99, 0, 0])
    G = mut.limit_scale(q, u, zero, memory, p)
    assert G == pytest.approx((0.01 - 1e-9) / 0.1, rel=1e-9)
    # At the limit, moving outward: stop; moving inward: free.
    q = np.array([0, 0, 0, 1.0, 0, 0])
    assert mut.limit_scale(q, u, zero, memory, p) == 0.0
    assert mut.limit_scale(q, -u, zero, memory, p) == 1.0


def test_limit_scale_with_ab2_history():
    """AB2: the step is h (1.5 G u - 0.5 v_prev), with the history exactly as the
    integrator holds it (solve_step clears it for a joint stopped on a limit).
    0.05 rad from the limit (allowed s = 0.05 - 1e-9 rad, the last step: 0.1 sqrt(0.8)
    would pass it, mut.limit_step), u = 1, v_prev = -1 (moving away last step):
    0.1 (1.5 G + 0.5) <= s => G = 0; v_prev = +1: 0.1 (1.5 G - 0.5) <= s =>
    G = (1 - 1e-8) / 1.5."""
    p = _params("ab2")
    q = np.array([0, 0, 0, 0.95, 0, 0])
    u = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
    prev = np.array([0.0, 0.0, 0.0, -1.0, 0.0, 0.0])
    away = mut.StepMemory(clean_rates=prev, pending=np.zeros(6), started=True)
    assert mut.limit_scale(q, u, np.zeros(6), away, p) == 0.0
    toward = mut.StepMemory(clean_rates=-prev, pending=np.zeros(6), started=True)
    G_toward = (1.0 - 1e-8) / 1.5
    assert mut.limit_scale(q, u, np.zeros(6), toward, p) == pytest.approx(G_toward, rel=1e-9)


def test_solve_step_applies_the_factor_to_all_six_rates():
    """solve_step with the option: the same rates as without, times one factor G_L,
    the scale output multiplied by it and STATUS_LIMIT_SLOWED set. (Without the
    option the controller would stop joint 4 on its limit this step, so the rates
    to compare with are those of limits too far away to matter.)"""
    p = _params()
    off = dataclasses.replace(
        p, limit_aware=False, position_lower=(-10.0,) * 6, position_upper=(10.0,) * 6
    )
    q = np.array([0.2, 0.3, 0.5, -0.995, 0.4, -0.1])  # joint 4 moves toward -1 rad
    twist = np.array([0.3, -0.2, 0.1, 0.05, 0.02, -0.03])
    a = mut.solve_step(q, twist, off, mut.StepMemory())
    b = mut.solve_step(q, twist, p, mut.StepMemory())
    G_L = b.scale / a.scale
    assert 0.0 < G_L < 1.0
    np.testing.assert_allclose(b.rates, G_L * a.rates, rtol=1e-12, atol=1e-15)
    assert b.status & mut.STATUS_LIMIT_SLOWED and not a.status & mut.STATUS_LIMIT_SLOWED
    # The binding joint (4, 0.005 rad from its limit, within 2 a h^2 = 0.16 rad) covers
    # its room less 1e-9 rad exactly (Euler; mut.limit_step).
    steps = p.period * b.rates
    room = np.where(steps > 0, np.array(p.position_upper) - q, q - np.array(p.position_lower))
    assert np.argmax(np.abs(steps) / room) == 3
    assert abs(steps[3]) == pytest.approx(0.005 - mut.LIMIT_MARGIN, rel=1e-9)


def test_stopping_short_of_a_limit_is_not_completion():
    # With limit_aware the resolved-rate run of figs. 8-9 holds the hand still in front of
    # the theta4 limit: it never moves along the path (progress 0), and the coordinated
    # movement shows the arm could have done it, so the analysis must not call it completed.
    from wristdrake.analysis import metrics as analysis
    from wristdrake.scenarios import scenario as scen
    from wristdrake.simulation import runner as simulation

    s = scen.load_scenario(EXAMPLES / "theta4_limit_resolved_rate.yaml")
    s.controller.limit_aware = True
    m = analysis.analyze(simulation.simulate(s))
    assert m.progress < 1e-6
    assert m.completed is False and m.stopped_by_joint_limit is False


def test_limit_aware_completes_the_combined_twist_on_the_path():
    # examples/compare/combined_twist.yaml: with the paper's hard stop joint 5 is clamped at
    # its limit while joints 1-3 go on translating, and the tip leaves the path (by about
    # 30 mm, see the comparison); with limit_aware the whole command slows to a stop on it.
    from wristdrake.analysis import metrics as analysis
    from wristdrake.scenarios import scenario as scen
    from wristdrake.simulation import runner as simulation

    s = scen.load_scenario(EXAMPLES / "compare" / "combined_twist.yaml")
    plain = analysis.analyze(simulation.simulate(s))
    assert plain.path_deviation_m > 0.01 and not plain.completed
    s.controller.limit_aware = True
    aware = analysis.analyze(simulation.simulate(s))
    assert aware.completed
    assert aware.path_deviation_m < 1e-4 and aware.orientation_error_deg < 0.01
