"""Any ortho-parallel arm with a spherical wrist: the fit from a plant, its checks and
the method on shipped and generated arms.

Sources: Drake's own kinematics of each model (MultibodyPlant, an independent
computation); the published OPW parameters of the ROS-Industrial arms (ARMS.md /
the support packages' xacro files); the paper's method (eq. 14, the coordinated
movement: hand still, lag = counter-rotation angle / rate limit).
"""

import math
from pathlib import Path

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from random_arms import random_arm_urdf

from wristdrake.analysis import metrics as analysis
from wristdrake.apps import cli
from wristdrake.arms import kinematics
from wristdrake.arms import model as arm
from wristdrake.control import resolved_rate as rr
from wristdrake.scenarios import scenario
from wristdrake.simulation import loop
from wristdrake.simulation import runner as simulation

SHIPPED = {
    "paper": ("package://wristdrake/arm.sdf", arm.ArmSpec()),
    "abb_irb2400": ("package://wristdrake/abb_irb2400.urdf", arm.ArmSpec(hand_frame="tool0")),
    "kuka_kr6r900sixx": (
        "package://wristdrake/kuka_kr6r900sixx.urdf",
        arm.ArmSpec(hand_frame="tool0"),
    ),
}
EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "arms"


def _fitted(url, spec):
    plant, handles = arm.make_arm_plant(url=url, spec=spec)
    return plant, handles, arm.fit_arm_kinematics(plant, handles)


def _random_poses(plant, handles, n, seed):
    lower, upper, _ = arm.joint_limits(plant, handles)
    rng = np.random.default_rng(seed)
    return [rng.uniform(lower, upper) for _ in range(n)]


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_generic_kinematics_equal_the_plants(name):
    """Hand pose, tip and hand Jacobian of the fitted kinematics equal Drake's (1e-9)."""
    url, spec = SHIPPED[name]
    plant, handles, kin = _fitted(url, spec)
    drake = arm.PlantKinematics(plant, handles)
    for q in _random_poses(plant, handles, 60, seed=7):
        X = drake.hand_pose(q)
        R, p = kin.hand_pose(q)
        np.testing.assert_allclose(p, X.translation(), atol=1e-9)
        np.testing.assert_allclose(R, X.rotation().matrix(), atol=1e-9)
        np.testing.assert_allclose(kin.tip_position(q), drake.probe_tip_position(q), atol=1e-9)
        np.testing.assert_allclose(kin.hand_jacobian(q), drake.hand_jacobian(q), atol=1e-9)


def test_published_opw_parameters_are_recovered():
    """ARMS.md: ABB (0.100, -0.135, 0, 0.615, 0.705, 0.755, c4 0.085), joint 3 offset -90 deg;
    KUKA (0.025, -0.035, 0, 0.400, 0.455, 0.420, c4 0.080), joint 2 offset -90 deg,
    signs -1, 1, 1, -1, 1, -1."""
    _, _, abb = _fitted(*SHIPPED["abb_irb2400"])
    L = abb.lengths
    assert (L.a1, L.a2, L.b, L.c1, L.c2, L.c3) == (0.1, -0.135, 0.0, 0.615, 0.705, 0.755)
    assert np.linalg.norm(abb.p_FH) == pytest.approx(0.085, abs=1e-12)
    assert abb.signs == (1.0,) * 6
    np.testing.assert_allclose(np.degrees(abb.offsets), [0, 0, -90, 0, 0, 0], atol=1e-9)
    _, _, kuka = _fitted(*SHIPPED["kuka_kr6r900sixx"])
    L = kuka.lengths
    assert (L.a1, L.a2, L.b, L.c1, L.c2, L.c3) == (0.025, -0.035, 0.0, 0.4, 0.455, 0.42)
    np.testing.assert_allclose(kuka.p_FH, [0, 0, 0.08], atol=1e-12)
    assert kuka.signs == (-1.0, 1.0, 1.0, -1.0, 1.0, -1.0)
    np.testing.assert_allclose(np.degrees(kuka.offsets), [0, -90, 0, 0, 0, 0], atol=1e-9)


def test_paper_arm_fits_to_the_closed_form_exactly():
    """The paper's model fits to theta = q and the identity frames: today's numbers."""
    _, _, kin = _fitted(*SHIPPED["paper"])
    assert kin.canonical_is_model
    assert kin.lengths == kinematics.PAPER_LENGTHS
    np.testing.assert_array_equal(kin.p_HT, [0.0, 0.0, kinematics.PROBE_LENGTH])


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_inverse_kinematics_returns_the_pose(name):
    """Closed-form IK of the class: every solution reproduces the pose (Drake FK), and the
    configuration the pose came from is among them."""
    url, spec = SHIPPED[name]
    plant, handles, kin = _fitted(url, spec)
    lower, upper, _ = arm.joint_limits(plant, handles)
    drake = arm.PlantKinematics(plant, handles)
    for q in _random_poses(plant, handles, 20, seed=3):
        X = drake.hand_pose(q)
        sols = kin.inverse_kinematics(X.rotation().matrix(), X.translation(), lower, upper)
        assert sols, q
        for s in sols:
            Y = drake.hand_pose(s)
            np.testing.assert_allclose(Y.translation(), X.translation(), atol=1e-8)
            np.testing.assert_allclose(Y.rotation().matrix(), X.rotation().matrix(), atol=1e-8)
        assert min(np.max(np.abs(s - q)) for s in sols) < 1e-7


# --- arms generated at random within the class ---------------------------------------


@pytest.mark.parametrize("seed", range(8))
def test_random_arms_fit_and_match_the_plant(tmp_path, seed):
    """Arms never seen: random lengths, signs, zero offsets, frames and names."""
    text, names, signs, offsets = random_arm_urdf(seed)
    path = tmp_path / "arm.urdf"
    path.write_text(text)
    plant, handles = arm.make_arm_plant(url=str(path), spec=arm.ArmSpec(hand_frame="flange"))
    assert [j.name() for j in handles.joints] == names
    kin = arm.fit_arm_kinematics(plant, handles)
    drake = arm.PlantKinematics(plant, handles)
    for q in _random_poses(plant, handles, 20, seed=seed + 100):
        np.testing.assert_allclose(kin.hand_jacobian(q), drake.hand_jacobian(q), atol=1e-9)
    # The singular configuration (canonical theta5 = 0) is found at the generator's q5.
    q5_singular = (0.0 + kin.offsets[4]) * kin.signs[4]
    assert abs(math.sin(q5_singular - offsets[4] * signs[4])) < 1e-9


def _singular_tilt_scenario(path, kin, q0, *, duration=4.0):
    """A tilt command about the canonical wrist X axis, in hand axes (rad/s)."""
    w_H = [float(x) for x in kin.R_FH.T @ np.array([0.4, 0.0, 0.0])]
    return scenario.load_scenario(
        text=f"""
model: {path}
arm: {{hand_frame: flange}}
duration: {duration}
initial_positions_deg: {[float(x) for x in np.degrees(q0)]}
command:
  - {{start: 0.0, twist: [{w_H[0]!r}, {w_H[1]!r}, {w_H[2]!r}, 0.0, 0.0, 0.0]}}
controller: {{limit_aware: true}}
"""
    )


def test_random_arms_singular_tilt_is_carried_through(tmp_path):
    """Eq. 14 on arms never seen: hand still during the counter-rotation (tip and
    orientation), lag = counter-rotation angle / rate limit within a step, and, on every
    arm whose path stays clear of the elbow and shoulder singularities (the arm filter,
    status bit 2, is documented to leave the path there), completed on the path."""
    clean = 0
    for seed in range(6):
        clean += _random_arm_singular_tilt(tmp_path, seed)
    assert clean >= 4


def _random_arm_singular_tilt(tmp_path, seed):
    text, _, _, _ = random_arm_urdf(seed)
    path = tmp_path / "arm.urdf"
    path.write_text(text)
    plant, handles = arm.make_arm_plant(url=str(path), spec=arm.ArmSpec(hand_frame="flange"))
    kin = arm.fit_arm_kinematics(plant, handles)
    theta0 = kin.canonical(np.array([0.3, 0.4, 0.9, 0.5, 0.0, -0.7]))
    theta0[4] = 0.0  # wrist singular
    q0 = kin.joints(theta0)
    s = _singular_tilt_scenario(path, kin, q0, duration=8.0)
    log = simulation.simulate(s)
    coordinated = np.flatnonzero(log.mode == rr.MODE_COORDINATED)
    assert len(coordinated) > 3
    for k in coordinated:
        R0, p0 = kin.hand_pose(log.q[k])
        R1, p1 = kin.hand_pose(log.q[k + 1])
        assert np.linalg.norm(p1 - p0) < 1e-12
        assert np.linalg.norm(R1 - R0) < 1e-12
    # Canonical counter-rotation: theta4 and theta6 turn by -d and +d.
    th = np.array([kin.canonical(q) for q in log.q])
    d = th[coordinated[-1] + 1, 5] - th[0, 5]
    np.testing.assert_allclose(th[coordinated[-1] + 1, 3] - th[0, 3], -d, atol=1e-12)
    m = analysis.analyze(log)
    h = s.controller.period
    expected = abs(d) / 1.0  # the generator's rate limits are 1 rad/s
    assert abs(len(coordinated) * h - expected) <= h  # the counter-rotation's duration
    # The fitted time shift also carries the tilt's own slow-down near joint 5's limit.
    assert abs(m.lag_s - expected) <= 4 * h, (m.lag_s, expected)
    if np.any(log.status.astype(int) & rr.STATUS_ARM_DAMPED):
        return 0
    assert m.completed, (seed, m)
    assert m.path_deviation_m < 1e-3
    return 1


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.yaml")), ids=lambda p: p.stem)
def test_shipped_arm_examples_complete(path):
    """Every shipped arm example: completed, the tool on its path (< 0.1 mm), the tool
    still while the coordinated movement turns the wrist, the lag that movement needs."""
    s = scenario.load_scenario(path)
    sim = simulation.make_simulation(s)
    log = simulation.simulate(s, sim=sim)
    m = analysis.analyze(log)
    assert m.completed, m
    assert m.path_deviation_m < 1e-4
    kin = log.kinematics
    coordinated = np.flatnonzero(log.mode == rr.MODE_COORDINATED)
    assert len(coordinated) > 0
    for k in coordinated:
        assert np.linalg.norm(kin.tip_position(log.q[k + 1]) - kin.tip_position(log.q[k])) < 1e-12
    th = np.array([kin.canonical(q) for q in log.q])
    turn = abs(th[coordinated[-1] + 1, 5] - th[0, 5])
    rate = min(log.rate_limits[3], log.rate_limits[5])
    assert abs(m.lag_s - turn / rate) <= s.controller.period


# --- refused models --------------------------------------------------------------

REFUSED = [
    (
        "prismatic",
        dict(prismatic=True),
        r"joint '.*' is prismatic; the arm must have six "
        r"revolute joints",
    ),
    (
        "wrist_not_spherical",
        dict(wrist_gap=0.0032),
        r"axes of joints 4 and 5 are 3\.2 mm apart \(at most 0\.\d+ mm, 0\.0001 of the "
        r"arm's size \d\.\d+ m\); the wrist is not spherical",
    ),
    (
        "joint5_not_perpendicular",
        dict(joint5_tilt=0.05),
        # the generator tilts axis 5 by 0.05 rad = 2.8648 deg
        r"axis of joint 5 is (92\.8648|87\.1352) deg from axis (4|6), 2\.86 deg from "
        r"perpendicular "
        r"\(at most 0\.00573 deg\); the wrist is not spherical",
    ),
]


@pytest.mark.parametrize("kwargs, pattern", [c[1:] for c in REFUSED], ids=[c[0] for c in REFUSED])
def test_models_outside_the_class_are_refused_in_one_line(tmp_path, capsys, kwargs, pattern):
    text, _, _, _ = random_arm_urdf(1, **kwargs)
    path = tmp_path / "arm.urdf"
    path.write_text(text)
    s = tmp_path / "s.yaml"
    s.write_text(f"model: {path}\narm: {{hand_frame: flange}}\n")
    code = cli.main(["simulate", str(s), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("wristdrake: error: model: "), err
    import re

    assert re.search(pattern, err), err


def test_a_joint_name_not_in_the_model_is_refused(tmp_path, capsys):
    s = tmp_path / "s.yaml"
    s.write_text(
        "model: package://wristdrake/abb_irb2400.urdf\n"
        "arm: {joints: [joint_1, joint_2, joint_3, joint_4, joint_5, joint_7]}\n"
    )
    code = cli.main(["simulate", str(s), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2
    assert "arm.joints names 'joint_7', which is not a joint of the model" in err


def test_a_free_body_is_refused_and_a_welded_base_accepted(tmp_path):
    sdf = (Path(arm.models_dir()) / "arm.sdf").read_text()
    free = sdf.replace(
        "</model>", '<link name="loose"><inertial><mass>1</mass></inertial></link></model>'
    )
    (tmp_path / "free.sdf").write_text(free)
    with pytest.raises(ValueError, match="body 'loose' is not attached to the arm"):
        arm.make_arm_plant(url=str(tmp_path / "free.sdf"))
    welded = sdf.replace(
        "</model>",
        '<joint name="fix" type="fixed"><parent>world</parent><child>base</child></joint></model>',
    )
    (tmp_path / "welded.sdf").write_text(welded)
    plant, handles = arm.make_arm_plant(url=str(tmp_path / "welded.sdf"))
    assert plant.num_positions() == 6
    kin = arm.fit_arm_kinematics(plant, handles)
    assert kin.canonical_is_model


def test_user_plant_with_more_than_the_arm(tmp_path):
    """add_wrist_controller reads the arm's kinematics from a plant that also holds a
    second arm: the controller's first rates match the ABB model's own Jacobian."""
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    from wristdrake.control.controller import ControllerConfig

    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(0.0))
    arm.add_arm(plant, model_name="other")  # the paper's arm, at the origin
    handles = arm.add_arm(
        plant,
        url="package://wristdrake/abb_irb2400.urdf",
        spec=arm.ArmSpec(hand_frame="tool0"),
        X_WB=RigidTransform([2.0, 0.0, 0.0]),
    )
    plant.Finalize()
    lower, upper, rates = arm.joint_limits(plant, handles)
    twist = np.array([0.0, 0.1, 0.0, 0.05, 0.0, 0.02])
    src = builder.AddSystem(ConstantVectorSource(twist))
    controller = simulation.add_wrist_controller(
        builder,
        plant,
        handles,
        twist_source=src.get_output_port(),
        config=ControllerConfig(
            rate_limits=tuple(rates), position_lower=tuple(lower), position_upper=tuple(upper)
        ),
    )
    plant.mutable_gravity_field().set_gravity_vector(np.zeros(3))
    diagram = builder.Build()
    from pydrake.systems.analysis import Simulator

    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    q = np.radians([10, 20, 10, 30, 40, 50])
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(
        plant_context,
        arm.arm_positions_to_plant(plant, handles, q, plant.GetPositions(plant_context)),
    )
    simulator.AdvanceTo(1e-9)  # the update at t = 0 has run; the arm has not moved
    rates_out = controller.GetOutputPort("joint_rates").Eval(
        controller.GetMyContextFromRoot(context)
    )
    # The rates produce the commanded twist on the model's own (Drake's) Jacobian.
    J = arm.PlantKinematics(plant, handles).hand_jacobian(q)
    np.testing.assert_allclose(J @ rates_out, twist, atol=1e-12)


def test_limit_aware_never_reaches_a_limit_on_an_arm_with_zero_offsets():
    """Found by the property tests: on the ABB (joint 3 zero offset -90 deg) a pure vx
    command with limit_aware and +-3 deg limits crept onto joint 3's limit by round-off
    (canonical angles near 90 deg round 20 x coarser than the model's near 0). The
    limit logic now leaves the last ulps alone: every joint stays strictly inside."""
    from wristdrake.control.controller import ControllerConfig

    _, _, kin = _fitted(*SHIPPED["abb_irb2400"])
    lim = math.radians(3.0)
    for method in ("resolved_rate", "coordinated"):
        config = ControllerConfig(
            method=method,
            dead_band=0.1,
            rate_limits=(1.0,) * 6,
            position_lower=(-lim,) * 6,
            position_upper=(lim,) * 6,
            period=1 / 64,
            integrator="ab2",
            limit_aware=True,
            arm=kin,
        )
        segments = [(0.0, np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0]))]
        trace = loop.run_loop(np.zeros(6), segments, config, 128)
        margin = np.minimum(trace.q - (-lim), lim - trace.q)
        assert np.all(margin > 0.0), np.min(margin)
        assert np.min(margin[:, 2]) < 1e-3  # it did close in on joint 3's limit


def test_compare_on_a_shipped_arm_and_on_a_scenario_of_ones_own(tmp_path, capsys):
    """compare --arm runs the arm's maneuvers; --scenario any scenario (here an arm never
    seen): at the singular tilt ours completes on the path, the servo ramp halts, and
    Drake's differential IK does not complete (ARMS.md: kStuck at the singularity)."""
    import json

    out = tmp_path / "kuka"
    assert (
        cli.main(
            [
                "compare",
                "--out",
                str(out),
                "--arm",
                "kuka_kr6r900sixx",
                "--quiet",
                "--maneuvers",
                "singular_tilt",
                "--controllers",
                "coordinated,drake_diffik,servo",
            ]
        )
        == 0
    )
    rows = {r["controller"]: r for r in json.loads((out / "compare.json").read_text())["rows"]}
    assert rows["coordinated"]["completed"] and rows["coordinated"]["path_deviation_mm"] < 0.1
    assert not rows["servo"]["completed"] and rows["servo"]["lag_s"] is None  # never moves
    assert not rows["drake_diffik"]["completed"]
    text, _, _, _ = random_arm_urdf(3)
    (tmp_path / "arm.urdf").write_text(text)
    plant, handles = arm.make_arm_plant(
        url=str(tmp_path / "arm.urdf"), spec=arm.ArmSpec(hand_frame="flange")
    )
    kin = arm.fit_arm_kinematics(plant, handles)
    theta0 = kin.canonical(np.array([0.3, 0.4, 0.9, 0.5, 0.0, -0.7]))
    theta0[4] = 0.0
    s = _singular_tilt_scenario(tmp_path / "arm.urdf", kin, kin.joints(theta0), duration=2.0)
    import yaml

    (tmp_path / "mine.yaml").write_text(
        yaml.safe_dump(
            {
                "model": str(tmp_path / "arm.urdf"),
                "arm": {"hand_frame": "flange"},
                "duration": 2.0,
                "initial_positions_deg": s.initial_positions_deg,
                "command": [{"start": 0.0, "twist": list(s.command[0].twist)}],
            }
        )
    )
    out2 = tmp_path / "mine"
    assert (
        cli.main(
            [
                "compare",
                "--out",
                str(out2),
                "--scenario",
                str(tmp_path / "mine.yaml"),
                "--controllers",
                "coordinated,dls",
                "--quiet",
            ]
        )
        == 0
    )
    rows = json.loads((out2 / "compare.json").read_text())["rows"]
    assert [r["maneuver"] for r in rows] == ["mine", "mine"]
    assert rows[0]["controller"] == "coordinated" and rows[0]["path_deviation_mm"] < 1.0
    capsys.readouterr()
