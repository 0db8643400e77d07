"""Arms as support packages publish them: rounded pi/2, a pedestal or cell link below
the base, joints off the arm's chain (a balancer, mimic joints, a gripper), no
transmissions, effort 0 and no inertials.

Fixtures: ``tests/data/arms/`` (written for these tests; each file says what it is in
its first comment): one PUMA-like arm (b = 0.15, c1 = 0.66, c2 = c3 = 0.432 m, tool0
0.1 m beyond the wrist centre, wrist singular at q5 = 0) in several spellings.

Sources: Drake's own kinematics and dynamics of each file (MultibodyPlant, an
independent computation); the rounding of the file's numbers (1.5708 is 3.67e-6 rad
from pi/2, 1.570796325 1.80e-9 rad, 1.57 7.96e-4 rad = 0.0456 deg); the analytic mass
properties of a solid box and cylinder.
"""

import math
import re
from pathlib import Path

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import SpatialInertia

import wristdrake.arms.model as mut
from wristdrake.analysis import metrics as analysis
from wristdrake.apps import cli
from wristdrake.scenarios import scenario
from wristdrake.simulation import runner as simulation
from wristdrake.station import station

DATA = Path(__file__).resolve().parents[1] / "data" / "arms"
TOOL0 = mut.ArmSpec(hand_frame="tool0")
EFFORTS = [97.6, 186.4, 89.4, 24.2, 20.1, 21.3]  # arm_exact's <limit effort>, N m
# A tilt through the wrist singularity: q5 = 0, the command about the lost axis.
# limit_aware: the tilt stops on the path at joint 5's 1.7 rad limit (completed).
SINGULAR = (
    "initial_positions_deg: [0, 20, 10, 0, 0, 0]\nduration: 8\ncontroller: {limit_aware: true}\n"
)


def _fit(name, spec=TOOL0, **kwargs):
    plant, handles = mut.make_arm_plant(url=str(DATA / f"{name}.urdf"), spec=spec, **kwargs)
    return plant, handles, mut.fit_arm_kinematics(plant, handles)


def _run(tmp_path, capsys, text, name="s"):
    path = tmp_path / f"{name}.yaml"
    path.write_text(text)
    code = cli.main(["simulate", str(path), "--out", str(tmp_path / name)])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _refusal(tmp_path, capsys, text):
    code, _, err = _run(tmp_path, capsys, text)
    assert code == 2 and err.count("\n") == 1 and err.startswith("wristdrake: error: "), err
    return err


def _max_difference(plant, handles, kin, n, seed):
    """The largest hand-position difference (m) of ``kin`` from Drake's, at n poses."""
    drake = mut.PlantKinematics(plant, handles)
    lower, upper, _ = mut.joint_limits(plant, handles)
    rng = np.random.default_rng(seed)
    worst = 0.0
    for _ in range(n):
        q = rng.uniform(lower, upper)
        worst = max(worst, np.linalg.norm(kin.hand_pose(q)[1] - drake.hand_pose(q).translation()))
    return worst


# --- Tolerance: rounded pi/2 ------------------------------------------------------


@pytest.mark.parametrize(
    "name, angle_error",
    [("arm_exact", 0.0), ("arm_pi2_rtb", 1.80e-9), ("arm_pi2_4dp", 3.67e-6)],
)
def test_rounded_pi_half_fits_and_reports_its_residual(name, angle_error):
    """Each file fits; the residual it reports is the distance of the fitted
    kinematics from Drake's (checked at 200 other poses: within 2x, the same order),
    of the order of the rounding times the arm's size (about 1.1 m here)."""
    plant, handles, kin = _fit(name)
    r = kin.residual
    # L: joint origins 1 -> 2 (b = 0.15), 2 -> 3 (0.432), 3 -> 4 (0.432), wrist -> tool0 (0.1)
    assert r.arm_size_m == pytest.approx(1.114, abs=1e-5)
    independent = _max_difference(plant, handles, kin, 200, seed=11)
    assert independent <= 2 * r.position_m + 1e-15
    if angle_error == 0.0:
        assert r.position_m < 1e-12 and r.rotation_rad < 1e-12
    else:
        assert independent >= 0.1 * r.position_m
        # at most a few times the rounding times the arm's size
        assert angle_error * 0.1 < r.position_m < 5 * angle_error * r.arm_size_m
        assert r.rotation_rad < 5 * angle_error
    # The lengths are the file's (b = 0.15 m, c2 = c3 = 0.432 m) to the rounding.
    np.testing.assert_allclose(
        [abs(kin.lengths.b), kin.lengths.c2, kin.lengths.c3], [0.15, 0.432, 0.432], atol=1e-5
    )


def test_pi_half_to_two_decimals_is_refused_with_the_measured_angle(tmp_path, capsys):
    """1.57 is 7.96e-4 rad = 0.0456 deg short of pi/2, beyond the 1e-4 rad (0.00573 deg)
    tolerance: the refusal names the measured angle and the tolerance."""
    err = _refusal(
        tmp_path, capsys, f"model: {DATA / 'arm_pi2_2dp.urdf'}\narm: {{hand_frame: tool0}}\n"
    )
    assert (
        "axes of joints 1 and 2 are 89.9544 deg apart, 0.0456 deg from perpendicular "
        "(at most 0.00573 deg)" in err
    ), err
    with pytest.raises(ValueError, match=r"89\.9544 deg apart"):
        _fit("arm_pi2_2dp")
    # A looser class tolerance, given in Python, passes the axes; the fitted model is
    # then 1.14 mm from the file (1.57 rad rotations on four joints), beyond the
    # residual bound of 1e-3 L = 1.11 mm: refused with the measured difference.
    plant, handles = mut.make_arm_plant(url=str(DATA / "arm_pi2_2dp.urdf"), spec=TOOL0)
    with pytest.raises(ValueError, match=r"differ from the plant's by 1\.14 mm / 0\.0032 rad"):
        mut.fit_arm_kinematics(plant, handles, angle_tolerance=1e-3)


@pytest.mark.parametrize("plant_type", ["kinematic", "dynamic"])
def test_the_hand_follows_the_command_on_the_rounded_files_own_plant(plant_type):
    """Through the wrist singularity on the 1.5708 file: the run completes on the
    path, and the tip Drake computes for the file itself at every logged pose is
    within the fit's residual of the logged (fitted) tip: the hand follows the
    commanded twist on the file's own plant, not only on the fitted model."""
    extra = "plant: {type: dynamic}\n" if plant_type == "dynamic" else ""
    s = scenario.load_scenario(
        text=f"model: {DATA / 'arm_pi2_4dp.urdf'}\narm: {{hand_frame: tool0}}\n{SINGULAR}{extra}"
    )
    log = simulation.simulate(s)
    m = analysis.analyze(log)
    assert m.completed, m
    assert m.path_deviation_m < (1e-4 if plant_type == "kinematic" else 1e-3)
    plant, handles, kin = _fit("arm_pi2_4dp")
    drake = mut.PlantKinematics(plant, handles)
    gap = max(np.linalg.norm(drake.probe_tip_position(q) - t) for q, t in zip(log.q, log.tip))
    bound = kin.residual.position_m + kin.residual.rotation_rad * 0.0  # tip = hand origin
    assert gap <= 2 * bound + 1e-12, (gap, kin.residual)
    assert np.ptp(log.q[:, 3]) > 1.0  # the counter-rotation ran (joint 4 turned)


# --- The arm's chain only ---------------------------------------------------------


@pytest.mark.parametrize(
    "name, p_WB", [("arm_pedestal", [0, 0, 0.5]), ("arm_world_pedestal", [1, 0, 0.5])]
)
def test_a_pedestal_below_the_base_is_part_of_the_base(name, p_WB):
    """The file's root (a pedestal, or world -> pedestal) is welded, never floating:
    six positions, base_link where the file puts it, the fit equals arm_exact's."""
    plant, handles, kin = _fit(name)
    assert plant.num_positions() == 6
    context = plant.CreateDefaultContext()
    X_WB = plant.CalcRelativeTransform(context, plant.world_frame(), handles.base_frame)
    np.testing.assert_allclose(X_WB.translation(), p_WB, atol=1e-15)
    _, _, exact = _fit("arm_exact")
    assert kin.lengths == exact.lengths
    # The kinematic run (today's IndexError: the floating pedestal's 7 positions).
    s = scenario.load_scenario(
        text=f"model: {DATA / f'{name}.urdf'}\narm: {{hand_frame: tool0}}\nduration: 0.5\n"
    )
    log = simulation.simulate(s)
    assert len(log.t) == 17 and analysis.analyze(log).path_deviation_m < 1e-4
    # X_WB places the pedestal (the root) when add_arm welds it.
    if name == "arm_pedestal":
        plant = MultibodyPlant(0.0)
        handles = mut.add_arm(
            plant, url=str(DATA / f"{name}.urdf"), spec=TOOL0, X_WB=RigidTransform([2, 0, 0])
        )
        plant.Finalize()
        context = plant.CreateDefaultContext()
        X = plant.CalcRelativeTransform(context, plant.world_frame(), handles.base_frame)
        np.testing.assert_allclose(X.translation(), [2, 0, 0.5], atol=1e-15)


def test_a_base_frame_on_the_pedestal_is_accepted():
    """base_frame: pedestal (welded 0.5 m below base_link): the tip in the pedestal's
    frame is 0.5 m higher; the shoulder height c1 grows by 0.5 m."""
    _, _, on_base = _fit("arm_pedestal")
    _, _, on_pedestal = _fit(
        "arm_pedestal", spec=mut.ArmSpec(hand_frame="tool0", base_frame="pedestal")
    )
    q = np.radians([10, 20, 30, 40, 50, 60])
    np.testing.assert_allclose(
        on_pedestal.tip_position(q) - on_base.tip_position(q), [0, 0, 0.5], atol=1e-12
    )
    assert on_pedestal.lengths.c1 == pytest.approx(on_base.lengths.c1 + 0.5, abs=1e-12)


@pytest.mark.parametrize("name", ["arm_pedestal", "arm_world_pedestal", "arm_balancer"])
def test_the_dynamic_arm_on_a_pedestal_stands(tmp_path, name):
    """Dynamic closed loop through the singularity: the base does not move (today's
    floating pedestal fell 4.9 m in 1 s) and the run completes on the path."""
    s = scenario.load_scenario(
        text=f"model: {DATA / f'{name}.urdf'}\narm: {{hand_frame: tool0}}\n{SINGULAR}"
        "plant: {type: dynamic}\n"
    )
    from pydrake.systems.analysis import Simulator

    sim = simulation.make_simulation(s)
    plant, base = sim.station.plant, sim.station.arm.base_frame
    simulator = Simulator(sim.diagram, sim.create_context())
    context = plant.GetMyContextFromRoot(simulator.get_context())
    X0 = plant.CalcRelativeTransform(context, plant.world_frame(), base).GetAsMatrix4()
    simulator.Initialize()
    n = simulation.num_steps(s)
    simulator.AdvanceTo((n + 1) * s.controller.period)
    X1 = plant.CalcRelativeTransform(context, plant.world_frame(), base).GetAsMatrix4()
    np.testing.assert_allclose(X1, X0, atol=1e-12)
    log = simulation.read_logs(sim, simulator.get_context(), n)
    m = analysis.analyze(log)
    assert m.completed and m.path_deviation_m < 1e-3, m
    assert plant.num_positions() == 6


def test_joints_off_the_chain_are_held_and_named_once(tmp_path, capsys):
    """The balancer (cylinder, piston: mimic joints of joint2) and the gripper's
    fingers: held at their default positions, named in one note line, and the
    arm's kinematics are arm_exact's on a pedestal; their links stay where the
    defaults put them relative to their parents."""
    code, out, err = _run(
        tmp_path,
        capsys,
        f"model: {DATA / 'arm_balancer.urdf'}\narm: {{hand_frame: tool0}}\nduration: 1\n",
    )
    assert code == 0, err
    assert err == (
        "wristdrake: note: joints off the arm's chain held at their default positions: "
        "joint_cylinder, joint_piston, finger_left_joint, finger_right_joint "
        "(and the model's 3 mimic couplings)\n"
    )
    with pytest.warns(mut.ModelNote, match="joint_cylinder, joint_piston"):
        plant, handles, kin = _fit("arm_balancer")
    assert handles.held == (
        "joint_cylinder",
        "joint_piston",
        "finger_left_joint",
        "finger_right_joint",
    )
    assert plant.num_positions() == 6 and plant.num_constraints() == 0
    _, _, exact = _fit("arm_exact")
    assert kin.lengths == exact.lengths
    context = plant.CreateDefaultContext()
    q = np.radians([10, 20, 30, 40, 50, 60])
    plant.SetPositions(context, mut.arm_positions_to_plant(plant, handles, q))
    link1 = plant.GetFrameByName("link1")
    X = plant.CalcRelativeTransform(context, link1, plant.GetFrameByName("link_cylinder"))
    np.testing.assert_allclose(X.translation(), [-0.1, 0.15, 0.1], atol=1e-15)
    # Kept moving when the caller asks (hold=False): the plant has the extra joints.
    plant = MultibodyPlant(0.0)
    handles = mut.add_arm(plant, url=str(DATA / "arm_balancer.urdf"), spec=TOOL0, hold=False)
    plant.Finalize()
    assert plant.num_positions() == 10 and len(handles.held) == 4


def test_arm_joints_named_in_the_scenario_hold_the_rest(tmp_path, capsys):
    code, _, err = _run(
        tmp_path,
        capsys,
        f"model: {DATA / 'arm_balancer.urdf'}\nduration: 0.5\n"
        "arm: {joints: [joint1, joint2, joint3, joint4, joint5, joint6], hand_frame: tool0}\n",
    )
    assert code == 0 and "held at their default positions: joint_cylinder" in err, err


@pytest.mark.parametrize(
    "name, arm_block, message",
    [
        (
            "arm_exact",
            "{hand_frame: link5}",
            "arm.hand_frame 'link5' is on link 'link5', which is not welded to 'link6', the "
            "link joint 6 (joint6) turns; the hand frame must be on 'link6' or a link "
            "welded to it",
        ),
        (
            "arm_exact",
            "{base_frame: link1}",
            "arm.base_frame 'link1' is on link 'link1', which is not welded to 'base_link', "
            "the link joint 1 (joint1) turns on; the base frame must be on 'base_link' or a "
            "link welded to it",
        ),
        (
            "arm_balancer",
            "{hand_frame: link5}",
            "arm.hand_frame 'link5' is on link 'link5', which is not welded to 'link6', the "
            "link joint 6 (joint6) turns; the hand frame must be on 'link6' or a link "
            "welded to it",
        ),
        (
            "arm_balancer",
            "{base_frame: link1, hand_frame: tool0}",
            "arm.base_frame 'link1' is on link 'link1', which is not welded to 'base_link', "
            "the link joint 1 (joint1) turns on; the base frame must be on 'base_link' or a "
            "link welded to it",
        ),
        (
            "arm_balancer",
            "{hand_frame: finger_left}",
            "arm.hand_frame 'finger_left' is on link 'finger_left', which is not welded to",
        ),
    ],
)
def test_a_frame_on_the_wrong_link_is_refused_as_a_frame_choice(
    tmp_path, capsys, name, arm_block, message
):
    """Issue 18 item 14: the arm is in the class, the frame choice is wrong: the
    refusal says so and names the right link."""
    err = _refusal(tmp_path, capsys, f"model: {DATA / f'{name}.urdf'}\narm: {arm_block}\n")
    assert message in err, err
    assert "ortho-parallel" not in err


def test_a_mid_chain_link_welded_to_the_world_is_still_refused(tmp_path, capsys):
    """Welding link3 to the world (beside the cell's pedestal) locks the arm: refused
    (link3 and the base become one welded link, so the six joints are no chain)."""
    text = (DATA / "arm_world_pedestal.urdf").read_text()
    text = text.replace(
        "</robot>",
        '<joint name="bad" type="fixed"><parent link="world"/><child link="link3"/></joint>'
        "</robot>",
    )
    (tmp_path / "m.urdf").write_text(text)
    err = _refusal(tmp_path, capsys, "model: m.urdf\narm: {hand_frame: tool0}\n")
    assert "do not form one chain from base to hand" in err, err


# --- Dynamic on real files --------------------------------------------------------


def test_transmission_less_file_gets_actuators_with_its_effort_limits():
    """arm_exact has no <transmission>: the station makes six actuators with the
    file's <limit effort> values."""
    s = scenario.load_scenario(
        text=f"model: {DATA / 'arm_exact.urdf'}\narm: {{hand_frame: tool0}}\n"
        "plant: {type: dynamic}\nduration: 0.1\n"
    )
    st = station.make_station(s)
    np.testing.assert_array_equal(st.effort_limits, EFFORTS)
    assert st.plant.num_actuators() == 6
    # plant.effort_limits overrides the file's.
    s = scenario.load_scenario(
        text=f"model: {DATA / 'arm_exact.urdf'}\narm: {{hand_frame: tool0}}\n"
        "plant: {type: dynamic, effort_limits: [1, 2, 3, 4, 5, 6]}\nduration: 0.1\n"
    )
    np.testing.assert_array_equal(station.make_station(s).effort_limits, [1, 2, 3, 4, 5, 6])


BARE = f"model: {DATA / 'arm_bare.urdf'}\narm: {{hand_frame: tool0}}\n"


@pytest.mark.parametrize(
    "plant_block, message",
    [
        (
            "{type: dynamic}",
            "model: joint 'joint1' has no effort limit (no actuator and no positive "
            "<limit effort> in the model); give plant.effort_limits (N m, six)",
        ),
        (
            f"{{type: dynamic, effort_limits: {EFFORTS}}}",
            "model: link 'link1' has no mass; plant: dynamic needs the model's inertias, or "
            "plant: {inertia: from_geometry, density: KG_PER_M3} to compute them from its "
            "meshes",
        ),
        ("{type: dynamic, effort_limits: [1, 2, 3, 4, 5]}", "plant.effort_limits must have 6"),
        (
            "{type: dynamic, effort_limits: [1, 2, 3, 4, 5, -6]}",
            "plant.effort_limits[5] must be positive, got -6",
        ),
        ("{type: dynamic, inertia: guess}", "plant.inertia must be one of model, from_geometry"),
        (
            "{type: dynamic, inertia: from_geometry}",
            "plant.inertia: from_geometry needs plant.density",
        ),
        ("{type: dynamic, density: 100}", "plant.density applies only with inertia"),
        (
            "{type: dynamic, inertia: from_geometry, density: -1}",
            "plant.density must be a number in [1, 100000] (kg/m^3), got -1",
        ),
        (  # 1e308 kg/m^3 ended the interpreter in Drake's gain check (inf kp)
            "{type: dynamic, inertia: from_geometry, density: 1e308}",
            "plant.density must be a number in [1, 100000] (kg/m^3), got 1e+308",
        ),
        (
            "{type: dynamic, inertia: from_geometry, density: 1e-300}",
            "plant.density must be a number in [1, 100000] (kg/m^3), got 1e-300",
        ),
        (
            f"{{effort_limits: {EFFORTS}}}",
            "plant.effort_limits applies only to plant type dynamic",
        ),
    ],
)
def test_a_bare_file_is_refused_in_one_line_naming_the_field(
    tmp_path, capsys, plant_block, message
):
    err = _refusal(tmp_path, capsys, f"{BARE}plant: {plant_block}\n")
    assert message in err, err


def test_inertia_from_geometry_runs_the_bare_file_and_says_so(tmp_path, capsys):
    """Effort limits from the scenario, masses from the collision boxes, cylinders
    and OBJ meshes at 300 kg/m^3: the note names each link's mass (link1's 0.2 x 0.3 x
    0.2 m box: 3.6 kg), the run completes on the path (the wrist links' collision
    shapes overlap at the wrist centre: the station filters the arm's self-contact)."""
    code, out, err = _run(
        tmp_path,
        capsys,
        f"{BARE}{SINGULAR}plant: {{type: dynamic, effort_limits: {EFFORTS}, "
        "inertia: from_geometry, density: 300}\n",
    )
    assert code == 0, err
    assert err.startswith("wristdrake: note: plant.inertia from_geometry at 300 kg/m^3: ")
    assert err.count("\n") == 1
    assert "link1 3.6 kg (collision)" in err and "link2 1.94 kg (collision)" in err
    assert "completed True" in out, out


def test_inertia_from_geometry_equals_the_analytic_solid():
    """Mass properties (link2: 500 kg/m^3 x 0.45 x 0.12 x 0.12 m = 3.24 kg) against the
    analytic solid box and cylinder (Drake's
    SpatialInertia.SolidBoxWithDensity / SolidCylinderWithDensity, closed forms):
    link2's OBJ box (0.45 x 0.12 x 0.12 m at 0.216 m along x), link4's cylinder
    (r 0.04 m, 0.1 m long, at the origin), link2 visual only in arm_bare_visual."""
    rho = 500.0
    for name, source in (("arm_bare", "collision"), ("arm_bare_visual", "visual")):
        s = scenario.load_scenario(
            text=f"model: {DATA / f'{name}.urdf'}\narm: {{hand_frame: tool0}}\nduration: 0.1\n"
            f"plant: {{type: dynamic, effort_limits: {EFFORTS}, inertia: from_geometry, "
            f"density: {rho}}}\n"
        )
        with pytest.warns(mut.ModelNote, match=rf"link2 3\.24 kg \({source}\)"):
            st = station.make_station(s)
        plant = st.plant
        context = plant.CreateDefaultContext()
        for link, expected in (
            (
                "link2",
                SpatialInertia.SolidBoxWithDensity(rho, 0.45, 0.12, 0.12).Shift([-0.216, 0, 0]),
            ),
            ("link4", SpatialInertia.SolidCylinderWithDensity(rho, 0.04, 0.1, [0, 0, 1])),
        ):
            bodies = [plant.GetBodyByName(link).index()]
            bodies.append(plant.GetBodyByName(f"{link}_inertia_from_geometry").index())
            M = plant.CalcSpatialInertia(context, plant.GetFrameByName(link), bodies)
            np.testing.assert_allclose(
                M.CopyToFullMatrix6(), expected.CopyToFullMatrix6(), atol=1e-12, rtol=1e-12
            )


def test_an_open_mesh_counts_by_its_convex_hull():
    """The unit cube with its top left open: trimesh's volume of it is wrong (0.5 m^3),
    its convex hull is the cube (1/6 kg m^2 about the centre per kg)."""
    from pydrake.geometry import Mesh

    M, hull = station.shape_spatial_inertia(Mesh(str(DATA / "open_box.obj")), 2.0)
    assert hull
    np.testing.assert_allclose(
        M.CopyToFullMatrix6(),
        SpatialInertia.SolidCubeWithDensity(2.0, 1.0).CopyToFullMatrix6(),
        atol=1e-12,
    )
    M, hull = station.shape_spatial_inertia(Mesh(str(DATA / "box.obj"), 0.5), 2.0)
    assert not hull and M.get_mass() == pytest.approx(2.0 * 0.125, rel=1e-12)


def test_inertia_from_geometry_without_trimesh_names_the_extra(monkeypatch):
    import sys

    from pydrake.geometry import Mesh

    monkeypatch.setitem(sys.modules, "trimesh", None)
    with pytest.raises(ValueError, match=r"install the extra 'meshes'"):
        station.shape_spatial_inertia(Mesh(str(DATA / "box.obj")), 2.0)


# --- arm.tip_offset range ---------------------------------------------------------


@pytest.mark.parametrize("x", ["1e200", "1e308", "1e160", "-12.0"])
def test_a_tip_offset_beyond_ten_arm_sizes_is_refused(tmp_path, capsys, x):
    """The arm's size here is 1.114 m (the joint origins' chain and tool0): the tip may
    lie at most 11.14 m from the hand."""
    err = _refusal(
        tmp_path,
        capsys,
        f"model: {DATA / 'arm_exact.urdf'}\narm: {{hand_frame: tool0, tip_offset: [{x}, 0, 0]}}\n",
    )
    assert re.search(
        r"model: arm.tip_offset \[.*\] is .* m from the hand frame's origin; at most 10 x "
        r"the arm's size \(11\.1 m\)",
        err,
    ), err


def test_a_tip_offset_within_the_bound_runs_with_a_finite_tip(tmp_path, capsys):
    code, _, err = _run(
        tmp_path,
        capsys,
        f"model: {DATA / 'arm_exact.urdf'}\narm: {{hand_frame: tool0, tip_offset: [11.0, 0, 0]}}"
        "\nduration: 0.5\n",
    )
    assert code == 0, err
    data = simulation.read_csv(tmp_path / "s" / "log.csv")
    assert np.all(np.isfinite(data["tip_x"])) and math.isfinite(float(data["tip_z"][-1]))


@pytest.mark.parametrize("seed", [0, 1])
def test_deviations_at_the_edge_of_the_tolerances(tmp_path, seed):
    """Arms of the class generated at random (tests/random_arms.py), broken on purpose
    by 0.9 and 1.1 times each tolerance: axis 5 tilted by 0.9e-4 rad is accepted with a
    residual below the bound, by 1.1e-4 rad (0.0063 deg) refused with that number; the
    wrist axes 0.9e-4 L apart accepted, 1.1e-4 L apart refused."""
    from random_arms import random_arm_urdf

    def fit(**kwargs):
        text, *_ = random_arm_urdf(seed, **kwargs)
        (tmp_path / "arm.urdf").write_text(text)
        plant, handles = mut.make_arm_plant(
            url=str(tmp_path / "arm.urdf"), spec=mut.ArmSpec(hand_frame="flange")
        )
        return mut.fit_arm_kinematics(plant, handles)

    size = fit().residual.arm_size_m
    r = fit(joint5_tilt=0.9e-4).residual
    assert r.rotation_rad < mut.FIT_RESIDUAL_TOLERANCE and r.position_m < 1e-3 * size
    assert r.rotation_rad > 0.9e-4  # the tilt shows in the residual
    with pytest.raises(ValueError, match=r"0\.0063 deg from perpendicular \(at most 0\.00573"):
        fit(joint5_tilt=1.1e-4)
    r = fit(wrist_gap=0.9e-4 * size).residual
    assert 0.9e-4 * size < r.position_m < 1e-3 * size
    with pytest.raises(ValueError, match=r"axes of joints 4 and 5 are 0\.\d+ mm apart"):
        fit(wrist_gap=1.1e-4 * size)


def test_compare_plant_dynamic_keeps_the_scenarios_dynamic_settings(tmp_path, capsys):
    """compare --scenario BARE --plant dynamic: the scenario's effort limits and inertia
    from geometry stay (they were replaced by the defaults, which refuse the file)."""
    (tmp_path / "bare.yaml").write_text(
        f"{BARE}duration: 0.5\nplant: {{type: dynamic, effort_limits: {EFFORTS}, "
        "inertia: from_geometry, density: 300}\n"
    )
    code = cli.main(
        [
            "compare",
            "--scenario",
            str(tmp_path / "bare.yaml"),
            "--plant",
            "dynamic",
            "--controllers",
            "coordinated",
            "--out",
            str(tmp_path / "c"),
            "--quiet",
        ]
    )
    err = capsys.readouterr().err
    assert code == 0, err
    assert "plant.inertia from_geometry at 300 kg/m^3" in err


@pytest.mark.parametrize(
    "mesh, scale", [("box.obj", 1.0), ("box.stl", 1.0), ("box_mm.dae", 1.0), ("box.obj", 0.3)]
)
def test_mesh_formats_give_the_solid_cube(mesh, scale):
    """A 1 m cube as OBJ, ASCII STL and COLLADA in millimetres (<unit meter="0.001">,
    applied as ROS does): the analytic solid cube of that size at 700 kg/m^3."""
    from pydrake.geometry import Mesh

    M, hull = station.shape_spatial_inertia(Mesh(str(DATA / mesh), scale), 700.0)
    assert not hull
    np.testing.assert_allclose(
        M.CopyToFullMatrix6(),
        SpatialInertia.SolidCubeWithDensity(700.0, scale).CopyToFullMatrix6(),
        rtol=1e-9,
        atol=1e-12,
    )


def test_a_table_welded_to_the_world_is_scenery(tmp_path, capsys):
    text = (DATA / "arm_world_pedestal.urdf").read_text()
    text = text.replace(
        "</robot>",
        '<link name="table"><inertial><mass value="30"/><inertia ixx="1" iyy="1" izz="1" '
        'ixy="0" ixz="0" iyz="0"/></inertial></link><joint name="world_to_table" '
        'type="fixed"><parent link="world"/><child link="table"/><origin xyz="0 1 0"/>'
        "</joint></robot>",
    )
    (tmp_path / "cell.urdf").write_text(text)
    code, out, err = _run(
        tmp_path, capsys, "model: cell.urdf\narm: {hand_frame: tool0}\nduration: 0.5\n"
    )
    assert code == 0 and err == "", err


def test_revolute_gripper_joints_after_joint_6_are_not_the_arm(tmp_path):
    """A revolute finger on tool0 (with a <transmission>) and no hand frame named: the
    arm is joint1..joint6 (the chain of six nearest the root), the finger is held, its
    actuator removed; the dynamic station has the arm's six actuators."""
    text = (DATA / "arm_exact.urdf").read_text()
    text = text.replace(
        "</robot>",
        '<link name="finger"><inertial><mass value="0.1"/><inertia ixx="1e-4" iyy="1e-4" '
        'izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial></link><joint name="finger_joint" '
        'type="revolute"><parent link="tool0"/><child link="finger"/><axis xyz="1 0 0"/>'
        '<limit lower="0" upper="0.5" effort="5" velocity="1"/></joint>'
        '<transmission name="ft"><type>transmission_interface/SimpleTransmission</type>'
        '<joint name="finger_joint"><hardwareInterface>EffortJointInterface'
        '</hardwareInterface></joint><actuator name="fm"><mechanicalReduction>1'
        "</mechanicalReduction></actuator></transmission></robot>",
    )
    (tmp_path / "gripper.urdf").write_text(text)
    with pytest.warns(mut.ModelNote, match="held at their default positions: finger_joint"):
        plant, handles = mut.make_arm_plant(url=str(tmp_path / "gripper.urdf"))
    assert [j.name() for j in handles.joints] == [f"joint{i}" for i in range(1, 7)]
    assert handles.hand_frame.body().name() == "link6"
    s = scenario.load_scenario(
        text=f"model: {tmp_path / 'gripper.urdf'}\nplant: {{type: dynamic}}\nduration: 0.1\n"
    )
    with pytest.warns(mut.ModelNote):
        st = station.make_station(s)
    assert st.plant.num_actuators() == 6 and st.plant.num_positions() == 6


def test_links_with_an_inertial_keep_it_under_inertia_from_geometry(tmp_path):
    """arm_bare with a 5 kg <inertial> on link1: from_geometry leaves link1 at 5 kg (its
    box would weigh 3.6 kg at 300 kg/m^3) and computes the others."""
    text = (
        (DATA / "arm_bare.urdf")
        .read_text()
        .replace(
            '<link name="link1">',
            '<link name="link1"><inertial><mass value="5"/><inertia ixx="0.1" iyy="0.1" '
            'izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial>',
        )
    )
    (tmp_path / "m.urdf").write_text(text)
    (tmp_path / "box.obj").write_text((DATA / "box.obj").read_text())
    s = scenario.load_scenario(
        text=f"model: {tmp_path / 'm.urdf'}\narm: {{hand_frame: tool0}}\nduration: 0.1\n"
        f"plant: {{type: dynamic, effort_limits: {EFFORTS}, inertia: from_geometry, "
        "density: 300}\n"
    )
    with pytest.warns(mut.ModelNote) as notes:
        st = station.make_station(s)
    text = str(notes[0].message)
    assert "link1" not in text and "link2 1.94 kg (collision)" in text, text
    plant = st.plant
    assert not plant.HasBodyNamed("link1_inertia_from_geometry")
    assert plant.GetBodyByName("link1").default_mass() == 5.0


def test_a_rounded_file_says_its_residual_once(tmp_path, capsys):
    """simulate on the 1.5708 file: one note with the fit's residual (5.3e-6 m, 1.5e-5
    rad, as measured above); the exact file says nothing."""
    code, _, err = _run(
        tmp_path,
        capsys,
        f"model: {DATA / 'arm_pi2_4dp.urdf'}\narm: {{hand_frame: tool0}}\nduration: 0.5\n",
    )
    assert code == 0
    assert err == (
        "wristdrake: note: the fitted kinematics differ from the model's by up to 5.3e-06 m "
        "and 1.5e-05 rad (its joint axes are within the class tolerances, not exactly in "
        "the class); the method runs on the fitted kinematics\n"
    ), err
    code, _, err = _run(
        tmp_path,
        capsys,
        f"model: {DATA / 'arm_exact.urdf'}\narm: {{hand_frame: tool0}}\nduration: 0.5\n",
        name="exact",
    )
    assert code == 0 and err == "", err


def test_a_flat_mesh_is_refused_naming_it(tmp_path):
    """A mesh that encloses no volume (two triangles in a plane): one line naming it."""
    from pydrake.geometry import Mesh

    (tmp_path / "flat.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n")
    with pytest.raises(ValueError, match=r"mesh '.*flat\.obj' encloses no volume"):
        station.shape_spatial_inertia(Mesh(str(tmp_path / "flat.obj")), 1000.0)


def test_a_link_without_geometry_under_from_geometry_names_the_real_cause(tmp_path, capsys):
    """Hostile: arm_bare with link1's box removed, plant.inertia: from_geometry given.
    The refusal said "give plant: {inertia: from_geometry, ...}", the option already
    given; the real cause is that link1 has neither mass nor geometry (the note before
    it lists link1 under "no geometry")."""
    text = (DATA / "arm_bare.urdf").read_text()
    text = text.replace(
        '<link name="link1"><collision><origin xyz="0 0 0"/><geometry><box size="0.2 0.3 '
        '0.2"/></geometry></collision></link>',
        '<link name="link1"/>',
    )
    assert '<link name="link1"/>' in text
    model = tmp_path / "arm_bare.urdf"
    model.write_text(text)
    (tmp_path / "box.obj").write_text((DATA / "box.obj").read_text())
    code, _, err = _run(
        tmp_path,
        capsys,
        f"model: {model}\narm: {{hand_frame: tool0}}\nduration: 0.1\nplant: {{type: dynamic, "
        f"effort_limits: {EFFORTS}, inertia: from_geometry, density: 500}}\n",
    )
    lines = err.splitlines()
    assert code == 2 and len(lines) == 2, err
    assert lines[0].startswith("wristdrake: note: plant.inertia from_geometry at 500 kg/m^3")
    assert "no geometry: " in lines[0] and "link1" in lines[0].split("no geometry: ")[1]
    assert lines[1] == (
        "wristdrake: error: model: link 'link1' has no mass and no geometry for "
        "plant.inertia: from_geometry to compute it from; give it an <inertial>, or a "
        "collision or visual shape, in the model"
    ), err
