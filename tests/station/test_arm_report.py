"""``wristdrake arm`` and wristdrake.station.arm_report: the OPW parameters in opw_kinematics'
convention, the residual, the singular pose and the twist that crosses the singularity.

Sources of the numbers:
- published OPW parameters: ``shared/real_arms/README.md`` (IRB 2400/10 from
  opw_kinematics' examples; LR Mate 200iC from fanuc_lrmate200ic_support/config; the
  KR 6 R900 sixx values as in models/kuka_kr6r900sixx.urdf's header, the R900-2 row of
  that table having a2 -0.025 and c4 0.090);
- opw_kinematics' forward kinematics (``opw_kinematics_impl.h``: theta = q *
  sign_corrections - offsets, c = Rz(theta1) [a1 + c2 s2 + k s(23+psi3), b,
  c2 c2 + k c(23+psi3)] + [0, 0, c1], R = Rz Ry(theta2 + theta3) Rz Ry Rz, flange at
  c + c4 R z), written again below from those equations, independent of the library;
- Drake's kinematics of each file (MultibodyPlant.CalcRelativeTransform and the hand
  Jacobian).
"""

import json
import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

import wristdrake.station.arm_report as mut
from wristdrake.analysis import metrics as analysis
from wristdrake.apps import cli
from wristdrake.arms import model as arm
from wristdrake.control import resolved_rate as rr
from wristdrake.scenarios import scenario as scen
from wristdrake.simulation import runner as simulation

DEG = math.pi / 180.0


# --- opw_kinematics' forward kinematics, from its published equations -----------------


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def opw_fk(p, q):
    """opw_kinematics::forward: (R, x) of the flange frame for joint angles q (rad).

    ``p``: dict with a1, a2, b, c1, c2, c3, c4 (m), offsets (rad), signs."""
    t = [q[i] * p["signs"][i] - p["offsets"][i] for i in range(6)]
    psi3 = math.atan2(p["a2"], p["c3"])
    k = math.hypot(p["a2"], p["c3"])
    cx1 = p["c2"] * math.sin(t[1]) + k * math.sin(t[1] + t[2] + psi3) + p["a1"]
    cy1 = p["b"]
    cz1 = p["c2"] * math.cos(t[1]) + k * math.cos(t[1] + t[2] + psi3)
    c = np.array(
        [
            cx1 * math.cos(t[0]) - cy1 * math.sin(t[0]),
            cx1 * math.sin(t[0]) + cy1 * math.cos(t[0]),
            cz1 + p["c1"],
        ]
    )
    R = _rz(t[0]) @ _ry(t[1] + t[2]) @ _rz(t[3]) @ _ry(t[4]) @ _rz(t[5])
    return R, c + p["c4"] * R[:, 2]


def _params(a1, a2, b, c1, c2, c3, c4, offsets_deg=(0,) * 6, signs=(1,) * 6):
    return dict(
        a1=a1,
        a2=a2,
        b=b,
        c1=c1,
        c2=c2,
        c3=c3,
        c4=c4,
        offsets=[x * DEG for x in offsets_deg],
        offsets_deg=list(offsets_deg),
        signs=list(signs),
    )


IRB2400 = _params(0.100, -0.135, 0.0, 0.615, 0.705, 0.755, 0.085, (0, 0, -90, 0, 0, 0))
LRMATE200IC = _params(
    0.075, -0.075, 0.0, 0.330, 0.300, 0.320, 0.080, (0, 0, -90, 0, 0, 180), (1, 1, -1, -1, -1, -1)
)
KR6R900SIXX = _params(
    0.025, -0.035, 0.0, 0.400, 0.455, 0.420, 0.080, (0, -90, 0, 0, 0, 0), (-1, 1, 1, -1, 1, -1)
)
PAPER = _params(0.0, 0.0, 0.152, 0.660, 0.432, 0.432, 0.0)


def _origin(xyz, R):
    rpy = RollPitchYaw(RotationMatrix(np.asarray(R))).vector()
    return (
        f'<origin xyz="{" ".join(f"{v:.17g}" for v in xyz)}" '
        f'rpy="{" ".join(f"{v:.17g}" for v in rpy)}"/>'
    )


def opw_urdf(p, *, X_BO=None, X_EH=None, joint5_limits=(-2.0, 2.0), limits=None, continuous=()):
    """A URDF whose hand frame ``tool0`` follows ``opw_fk(p, q)``, built as a chain of
    joints at the zero pose (every link frame parallel to the opw base there, each axis
    sign * the opw axis): Drake's X_B,tool0(q) = X_BO opw_fk(p, q) X_EH."""
    t = [-o for o in p["offsets"]]  # opw angles at q = 0
    R1 = _rz(t[0])
    shoulder = R1 @ np.array([p["a1"], 0.0, p["c1"]])
    elbow = R1 @ (np.array([p["a1"], p["b"], p["c1"]]) + _ry(t[1]) @ [0.0, 0.0, p["c2"]])
    R_0c = R1 @ _ry(t[1] + t[2])
    wrist = elbow + R_0c @ np.array([p["a2"], 0.0, p["c3"]])
    forearm = elbow + R_0c @ np.array([p["a2"], 0.0, 0.0])
    R4 = R_0c @ _rz(t[3])
    R5 = R4 @ _ry(t[4])
    R_0e = R5 @ _rz(t[5])
    flange = wrist + p["c4"] * R_0e[:, 2]
    points = [np.zeros(3), shoulder, elbow, forearm, wrist, wrist]
    axes = [
        np.array([0, 0, 1.0]),
        R1[:, 1],
        R1[:, 1],
        R_0c[:, 2],
        R4[:, 1],
        R5[:, 2],
    ]
    X_BO = X_BO or RigidTransform()
    X_EH = X_EH or RigidTransform()
    links = ["base_link"] + [f"link_{i}" for i in range(1, 7)] + ["tool0"]
    out = ['<?xml version="1.0"?>', '<robot name="opw_arm">']
    out += [f'<link name="{n}"/>' for n in links]
    for i in range(6):
        if i == 0:
            origin = _origin(X_BO.translation(), X_BO.rotation().matrix())
        else:
            origin = _origin(points[i] - points[i - 1], np.eye(3))
        axis = p["signs"][i] * axes[i]
        lo, hi = joint5_limits if i == 4 else (-3.0, 3.0)
        if limits and i in limits:
            lo, hi = limits[i]
        kind = "continuous" if i in continuous else "revolute"
        out.append(
            f'<joint name="joint_{i + 1}" type="{kind}"><parent link="{links[i]}"/>'
            f'<child link="{links[i + 1]}"/>{origin}'
            f'<axis xyz="{" ".join(f"{v:.17g}" for v in axis)}"/>'
            + (
                '<limit effort="0" velocity="3.0"/>'
                if kind == "continuous"
                else f'<limit lower="{lo}" upper="{hi}" effort="0" velocity="3.0"/>'
            )
            + "</joint>"
        )
    R_tool = R_0e @ X_EH.rotation().matrix()
    p_tool = flange + R_0e @ X_EH.translation() - points[5]
    out.append(
        f'<joint name="link_6-tool0" type="fixed"><parent link="link_6"/>'
        f'<child link="tool0"/>{_origin(p_tool, R_tool)}</joint>'
    )
    out.append("</robot>")
    return "\n".join(out)


def _write(tmp_path, text, name="arm.urdf"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _report(model, hand_frame="tool0"):
    data = {"model": str(model)}
    if hand_frame:
        data["arm"] = {"hand_frame": hand_frame}
    s = scen.load_scenario(data=data)
    return s, mut.report_scenario(s)


def _assert_opw(report, p):
    d = report.to_dict()
    for key in ("a1", "a2", "b", "c1", "c2", "c3", "c4"):
        assert d["opw"][key] == pytest.approx(p[key], abs=1e-12), key
    np.testing.assert_allclose(d["offsets_deg"], p["offsets_deg"], atol=1e-9)
    assert d["sign_corrections"] == list(p["signs"])


def _assert_fk_matches_drake(model, report, hand_frame="tool0", n=30, seed=5):
    """opw_fk with the REPORTED numbers (and the reported fixed transforms) gives
    Drake's hand pose: X_BH = X_B_opw opw_fk(q) X_flange_H, 1e-9 m and 1e-9."""
    d = report.to_dict()
    p = dict(d["opw"])
    p["offsets"] = [x * DEG for x in d["offsets_deg"]]
    p["signs"] = d["sign_corrections"]

    def X(pose):
        return RigidTransform(
            RotationMatrix(RollPitchYaw(np.radians(pose["rpy_deg"]))), pose["xyz"]
        )

    X_B_opw, X_E_H = X(d["opw_base_in_base"]), X(d["hand_in_opw_flange"])
    plant, handles = arm.make_arm_plant(url=str(model), spec=arm.ArmSpec(hand_frame=hand_frame))
    drake = arm.PlantKinematics(plant, handles)
    rng = np.random.default_rng(seed)
    lower, upper, _ = arm.joint_limits(plant, handles)
    for q in [np.zeros(6)] + [rng.uniform(lower, upper) for _ in range(n)]:
        R, x = opw_fk(p, q)
        mine = X_B_opw @ RigidTransform(RotationMatrix(R), x) @ X_E_H
        theirs = drake.hand_pose(q)
        np.testing.assert_allclose(mine.translation(), theirs.translation(), atol=1e-9)
        np.testing.assert_allclose(mine.rotation().matrix(), theirs.rotation().matrix(), atol=1e-9)


# --- the published parameters -----------------------------------------------------------


def test_shipped_irb2400_reports_the_published_parameters():
    """IRB 2400/10: (0.100, -0.135, 0, 0.615, 0.705, 0.755, 0.085), offsets 0, 0, -90,
    0, 0, 0, signs all 1 (opw_kinematics' makeIrb2400_10). The shipped tool0 is link_6's
    frame (X out of the flange); opw's flange frame has Z out of it, as ROS-Industrial's
    tool0 (link_6 turned rpy 0 90 0): the hand is opw's flange turned -90 deg about Y."""
    model = "package://wristdrake/abb_irb2400.urdf"
    _, report = _report(model)
    _assert_opw(report, IRB2400)
    d = report.to_dict()
    assert d["opw_exact"] is False
    np.testing.assert_allclose(d["hand_in_opw_flange"]["rpy_deg"], [0, -90, 0], atol=1e-9)
    np.testing.assert_allclose(d["hand_in_opw_flange"]["xyz"], [0, 0, 0], atol=1e-12)
    assert d["joints"] == [f"joint_{i}" for i in range(1, 7)]
    assert (d["base_frame"], d["hand_frame"]) == ("base_link", "tool0")
    _assert_fk_matches_drake(model, report)


def test_shipped_kr6r900sixx_reports_the_published_parameters():
    """KR 6 R900 sixx: (0.025, -0.035, 0, 0.400, 0.455, 0.420, 0.080), offsets 0, -90,
    0, 0, 0, 0, signs -1, 1, 1, -1, 1, -1 (kuka_kr6_support's convention); its tool0 is
    opw's flange frame, so the parameters alone give the hand pose."""
    model = "package://wristdrake/kuka_kr6r900sixx.urdf"
    _, report = _report(model)
    _assert_opw(report, KR6R900SIXX)
    assert report.opw_exact
    _assert_fk_matches_drake(model, report)


def test_paper_arm_reports_its_lengths():
    """PAPER.md: b = L_SN 0.152, c1 = L_NO 0.660, c2 = L_ES 0.432, c3 = L_WE 0.432,
    no offsets, all signs 1, the hand at the wrist centre (c4 = 0)."""
    model = "package://wristdrake/arm.sdf"
    _, report = _report(model, hand_frame=None)
    _assert_opw(report, PAPER)
    assert report.opw_exact
    _assert_fk_matches_drake(model, report, hand_frame="link6")


@pytest.mark.parametrize(
    "p",
    [LRMATE200IC, IRB2400, KR6R900SIXX, PAPER],
    ids=["lrmate200ic", "irb2400", "kr6r900sixx", "paper"],
)
def test_files_written_in_opw_convention_report_their_own_parameters(tmp_path, p):
    """A file built from opw parameters (the Fanuc LR Mate 200iC's signs 1, 1, -1, -1, -1,
    -1 and offsets 0, 0, -90, 0, 0, 180 among them) reports exactly those parameters, and
    opw_fk with them is Drake's pose of its tool0 (here opw's flange frame itself)."""
    model = _write(tmp_path, opw_urdf(p))
    _, report = _report(model)
    _assert_opw(report, p)
    assert report.opw_exact
    _assert_fk_matches_drake(model, report)
    assert report.residual_position < 1e-12
    assert report.residual_orientation < 1e-12


def test_a_base_turned_about_axis_1_goes_into_offset_1(tmp_path):
    """A base frame turned 30 deg about Z from the arm's opw base: theta1_opw = q1 + 30 deg
    in that base frame's terms ... as seen from the file's base frame, theta1_opw is the
    file's q1 minus 30 deg, so offset 1 is +30 deg and nothing else changes."""
    X_BO = RigidTransform(RotationMatrix.MakeZRotation(-30 * DEG))
    model = _write(tmp_path, opw_urdf(LRMATE200IC, X_BO=X_BO))
    _, report = _report(model)
    expected = dict(LRMATE200IC, offsets_deg=[30, 0, -90, 0, 0, 180])
    _assert_opw(report, expected)
    assert report.opw_exact
    _assert_fk_matches_drake(model, report)


def test_an_arm_reaching_along_minus_x_at_zero_keeps_a1_positive(tmp_path):
    """Offset 1 of 180 deg (the arm reaches along -X at q = 0): a1 stays 0.100 as
    published, offset 1 is 180 deg (not a1 = -0.100 with offset 0)."""
    p = dict(
        IRB2400, offsets_deg=[180, 0, -90, 0, 0, 0], offsets=[math.pi, 0, -math.pi / 2, 0, 0, 0]
    )
    model = _write(tmp_path, opw_urdf(p))
    _, report = _report(model)
    _assert_opw(report, p)
    _assert_fk_matches_drake(model, report)


def test_a_tilted_base_and_an_offset_tool_are_reported_as_fixed_transforms(tmp_path):
    """A base frame that is not the opw base (tilted, shifted) and a tool frame off the
    flange axis: the lengths stay the arm's, the two transforms are the file's (the
    tool's offset along axis 6 goes into c4, as opw_kinematics solves for the hand). The opw
    base's origin may sit anywhere on axis 1 (c1 is measured from it): the report takes
    the point of axis 1 nearest the base origin, so c1 differs from the generator's and
    the shoulder stays where it is."""
    X_BO = RigidTransform(RotationMatrix(RollPitchYaw(0.2, -0.1, 0.4)), [0.1, -0.2, 0.3])
    X_EH = RigidTransform(RotationMatrix(RollPitchYaw(0.3, 0.5, -0.2)), [0.02, -0.01, 0.15])
    model = _write(tmp_path, opw_urdf(LRMATE200IC, X_BO=X_BO, X_EH=X_EH))
    _, report = _report(model)
    assert not report.opw_exact
    d = report.to_dict()
    for key in ("a1", "a2", "b", "c2", "c3"):
        assert d["opw"][key] == pytest.approx(LRMATE200IC[key], abs=1e-9), key
    # c4 runs along axis 6 to the hand frame: the tool's 0.15 m along it adds to it.
    assert d["opw"]["c4"] == pytest.approx(LRMATE200IC["c4"] + 0.15, abs=1e-9)
    np.testing.assert_allclose(d["offsets_deg"], LRMATE200IC["offsets_deg"], atol=1e-9)
    R_BO = X_BO.rotation().matrix()
    np.testing.assert_allclose(report.X_B_opw[0], R_BO, atol=1e-9)
    z = R_BO[:, 2]
    np.testing.assert_allclose(
        report.X_B_opw[1] + report.opw.c1 * z,
        X_BO.translation() + LRMATE200IC["c1"] * z,
        atol=1e-9,
    )
    np.testing.assert_allclose(report.X_flange_H[0], X_EH.rotation().matrix(), atol=1e-9)
    np.testing.assert_allclose(report.X_flange_H[1], [0.02, -0.01, 0.0], atol=1e-9)
    _assert_fk_matches_drake(model, report)
    assert report.residual_position < 1e-9 and report.residual_orientation < 1e-9


def test_residual_measures_a_wrong_parameter():
    """The residual is that of the reported numbers against Drake: 1 mm more on c2 moves
    the hand by up to about 1 mm (less than 1 mm at no pose)."""
    plant, handles = arm.make_arm_plant(
        url="package://wristdrake/abb_irb2400.urdf", spec=arm.ArmSpec(hand_frame="tool0")
    )
    kin = arm.fit_arm_kinematics(plant, handles)
    opw, X_B, X_E = mut.opw_parameters(kin)
    good = mut.residual(plant, handles, mut.opw_arm_kinematics(opw, X_B, X_E))
    assert good[0] < 1e-12 and good[1] < 1e-12 and good[2] == arm.FIT_CHECK_POSES + 1
    import dataclasses

    bad = dataclasses.replace(opw, c2=opw.c2 + 1e-3)
    dp, dR, _ = mut.residual(plant, handles, mut.opw_arm_kinematics(bad, X_B, X_E))
    assert dp == pytest.approx(1e-3, abs=1e-9)  # a c2 error moves the elbow by its length
    assert dR < 1e-12  # and no orientation


# --- the singular pose and the crossing twist --------------------------------------------


def _ros_tool0_irb2400(tmp_path):
    """The IRB 2400 with ROS-Industrial's tool0 (opw's flange frame: Z out of the flange),
    not the shipped one (link_6's frame, X out)."""
    return _write(tmp_path, opw_urdf(IRB2400), "irb2400_ros_tool0.urdf")


CROSSING_MODELS = {
    "abb_shipped": lambda tmp: ("package://wristdrake/abb_irb2400.urdf", "tool0"),
    "kuka_shipped": lambda tmp: ("package://wristdrake/kuka_kr6r900sixx.urdf", "tool0"),
    "paper": lambda tmp: ("package://wristdrake/arm.sdf", None),
    "lrmate_like": lambda tmp: (str(_write(tmp, opw_urdf(LRMATE200IC))), "tool0"),
    "abb_ros_tool0": lambda tmp: (str(_ros_tool0_irb2400(tmp)), "tool0"),
}


@pytest.mark.parametrize("name", sorted(CROSSING_MODELS))
def test_the_crossing_twist_is_the_lost_rotation_at_the_singular_pose(tmp_path, name):
    """At the reported pose Drake's hand Jacobian is singular in the wrist (canonical
    theta5 = 0: the angular columns of joints 4 and 6 are parallel) and the twist's
    rotation is perpendicular to every wrist column: no rates of joints 4-6 give it."""
    model, hand = CROSSING_MODELS[name](tmp_path)
    _, report = _report(model, hand)
    plant, handles = arm.make_arm_plant(url=model, spec=arm.ArmSpec(hand_frame=hand))
    J = arm.PlantKinematics(plant, handles).hand_jacobian(report.singular_pose)
    w4, w5, w6 = (J[:3, i] for i in (3, 4, 5))
    assert np.linalg.norm(np.cross(w4, w6)) < 1e-12
    w = report.crossing_twist[:3]
    assert np.linalg.norm(w) > 0.1
    for col in (w4, w5, w6):
        assert abs(w @ col) < 1e-12
    np.testing.assert_array_equal(report.crossing_twist[3:], 0.0)
    # 0.5 rad/s, at most half the slowest joint's rate limit (the paper arm: 0.25 rad/s).
    assert np.linalg.norm(w) == pytest.approx(
        min(0.5, 0.5 * float(np.min(report.rate_limits))), abs=1e-12
    )
    lower, upper = report.lower, report.upper
    for i in (0, 1, 2):  # joints 1-3 at least ARM_MARGIN inside their limits
        q = report.singular_pose[i]
        assert lower[i] + mut.ARM_MARGIN - 1e-9 <= q <= upper[i] - mut.ARM_MARGIN + 1e-9


@pytest.mark.parametrize("name", sorted(CROSSING_MODELS))
def test_the_starter_scenario_crosses_the_singularity_on_the_path(tmp_path, name):
    """Simulated: the run starts at theta5 = 0, the coordinated movement turns joints 4
    and 6 a quarter turn with the hand still, then joint 5 tilts the hand to its limit;
    completed on the path (analysis: within 5 mm and 2 deg; here < 0.1 mm)."""
    model, hand = CROSSING_MODELS[name](tmp_path)
    s, report = _report(model, hand)
    path = tmp_path / "out" / "starter.yaml"
    path.parent.mkdir()
    path.write_text(mut.starter_scenario(report, s, folder=path.parent))
    starter = scen.load_scenario(path)
    log = simulation.simulate(starter)
    m = analysis.analyze(log)
    kin = log.kinematics
    theta = np.array([kin.canonical(q) for q in log.q])
    assert abs(theta[0, 4]) < 1e-12
    assert np.any(log.mode == rr.MODE_COORDINATED)
    assert abs(theta[-1, 4]) > 60 * DEG  # tilted far out of the singularity
    assert m.completed, m
    assert m.path_deviation_m < 1e-4


def test_the_shipped_irb2400_command_on_ros_tool0_only_turns_joint_6(tmp_path):
    """Why the twist is derived per file (issue: friction 7): the shipped singular tilt
    (about the shipped tool0's Z) on a file whose tool0 is ROS-Industrial's turns the
    hand about the flange axis: joint 5 never leaves 0; the reported twist tilts it."""
    model = _ros_tool0_irb2400(tmp_path)
    s = scen.load_scenario(
        data={
            "model": str(model),
            "arm": {"hand_frame": "tool0"},
            "duration": 2.0,
            "initial_positions_deg": [0, 20, 10, 0, 0, 0],
            "command": [{"start": 0.0, "twist": [0.0, 0.0, 0.5, 0.0, 0.0, 0.0]}],
        }
    )
    log = simulation.simulate(s)
    assert np.max(np.abs(log.q[:, 4])) < 1e-9
    assert abs(log.q[-1, 5]) > 0.5  # joint 6 turned
    _, report = _report(model)
    # ROS-Industrial's tool0 has Z out of the flange: the lost axis is tool0's X.
    np.testing.assert_allclose(report.crossing_twist, [0.5, 0, 0, 0, 0, 0], atol=1e-12)


def test_joint_5_limits_without_the_singularity_are_refused(tmp_path, capsys):
    model = _write(tmp_path, opw_urdf(IRB2400, joint5_limits=(0.2, 1.5)))
    rc = cli.main(["arm", str(model), "--hand-frame", "tool0"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1
    assert "joint 5's limits [11.4592, 85.9437] deg exclude the wrist singularity" in err[0]


# --- the command ------------------------------------------------------------------------


def test_arm_command_json_and_starter_scenario(tmp_path, capsys, monkeypatch):
    """`wristdrake arm MODEL --json --scenario-out`: the JSON keys of docs/arms.md, and a
    starter scenario that `wristdrake simulate` runs from another folder."""
    model = _write(tmp_path, opw_urdf(LRMATE200IC), "lrmate.urdf")
    monkeypatch.chdir(tmp_path)
    rc = cli.main(
        [
            "arm",
            "lrmate.urdf",
            "--hand-frame",
            "tool0",
            "--json",
            "report/arm.json",
            "--scenario-out",
            "scenarios/cross.yaml",
        ]
    )
    out = capsys.readouterr().out
    assert rc == 0
    assert "a1 0.075  a2 -0.075  b 0  c1 0.33  c2 0.3  c3 0.32  c4 0.08 (m)" in out
    assert "offsets_deg: 0, 0, -90, 0, 0, 180" in out
    assert "sign_corrections: 1, 1, -1, -1, -1, -1" in out
    d = json.loads((tmp_path / "report" / "arm.json").read_text())
    for key in (
        "joints",
        "base_frame",
        "hand_frame",
        "opw",
        "offsets_deg",
        "sign_corrections",
        "residual",
        "limits",
        "singular_pose_deg",
        "crossing_twist",
    ):
        assert key in d, key
    assert d["model"] == str(model)
    assert sorted(d["opw"]) == ["a1", "a2", "b", "c1", "c2", "c3", "c4"]
    assert sorted(d["residual"]) == ["orientation_rad", "poses", "position_m"]
    assert sorted(d["limits"]) == ["lower_deg", "rate_deg_s", "upper_deg"]
    np.testing.assert_allclose(d["limits"]["rate_deg_s"], [math.degrees(3.0)] * 6, atol=1e-6)
    np.testing.assert_allclose(d["limits"]["lower_deg"][4], math.degrees(-2.0), atol=1e-6)
    assert len(d["singular_pose_deg"]) == 6 and len(d["crossing_twist"]) == 6
    text = (tmp_path / "scenarios" / "cross.yaml").read_text()
    assert "model: ../lrmate.urdf" in text
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    rc = cli.main(["simulate", str(tmp_path / "scenarios" / "cross.yaml"), "--out", "run"])
    assert rc == 0
    assert "completed True" in capsys.readouterr().out


def test_arm_command_on_a_scenario_keeps_its_limits(capsys, tmp_path):
    """--scenario: the scenario's arm block and position_limits_deg are in force."""
    path = tmp_path / "s.yaml"
    path.write_text(
        "model: package://wristdrake/kuka_kr6r900sixx.urdf\n"
        "arm: {hand_frame: tool0}\n"
        "position_limits_deg: {4: [-150, 150]}\n"
    )
    assert cli.main(["arm", "--scenario", str(path), "--json", str(tmp_path / "a.json")]) == 0
    d = json.loads((tmp_path / "a.json").read_text())
    assert d["limits"]["lower_deg"][3] == -150.0 and d["limits"]["upper_deg"][3] == 150.0
    assert d["hand_frame"] == "tool0"


@pytest.mark.parametrize(
    "argv, pattern",
    [
        (["arm"], "give a MODEL or --scenario FILE"),
        (["arm", "a.urdf", "--scenario", "basic_coordinated"], "give a MODEL or --scenario"),
        (["arm", "missing.urdf"], "model file '.*missing.urdf' does not exist"),
        (["arm", ""], "MODEL is empty"),
        (
            ["arm", "--scenario", "basic_coordinated", "--hand-frame", "x"],
            "--hand-frame and --base-frame go with MODEL",
        ),
        (["arm", "--scenario", "no_such_scenario"], "does not exist, and it is not a shipped"),
        (
            ["arm", "package://wristdrake/arm.sdf", "--hand-frame", "nope"],
            "arm.hand_frame names 'nope'",
        ),
        (
            ["arm", "package://wristdrake/arm.sdf", "--json", "x.json", "--scenario-out", "x.json"],
            "--json and --scenario-out name the same file",
        ),
    ],
)
def test_arm_command_bad_input_is_one_line(tmp_path, capsys, monkeypatch, argv, pattern):
    import re

    monkeypatch.chdir(tmp_path)
    rc = cli.main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1, err
    assert err[0].startswith("wristdrake: error: ")
    assert re.search(pattern, err[0]), err[0]


def test_arm_command_json_into_a_folder_is_refused(tmp_path, capsys):
    rc = cli.main(["arm", "package://wristdrake/arm.sdf", "--json", str(tmp_path)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "is a folder" in err[0]


# --- compare on any arm -------------------------------------------------------------------


def test_compare_runs_on_a_model_file(tmp_path, capsys):
    """compare --arm FILE: the maneuver singular_crossing from the arm's report; ours
    completes it on the path, damped least squares leaves the path (> 100 mm)."""
    model = _write(tmp_path, opw_urdf(LRMATE200IC), "lrmate.urdf")
    out = tmp_path / "cmp"
    rc = cli.main(
        ["compare", "--arm", str(model), "--controllers", "coordinated,dls", "--out", str(out)]
    )
    assert rc == 0, capsys.readouterr().err
    rows = {r["controller"]: r for r in json.loads((out / "compare.json").read_text())["rows"]}
    assert {r["maneuver"] for r in rows.values()} == {"singular_crossing"}
    assert rows["coordinated"]["completed"] is True
    assert rows["coordinated"]["path_deviation_mm"] < 0.1
    assert rows["dls"]["path_deviation_mm"] > 100


def test_compare_arm_takes_a_scenario_and_refuses_a_bad_arm(tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text("model: package://wristdrake/kuka_kr6r900sixx.urdf\narm: {hand_frame: tool0}\n")
    out = tmp_path / "cmp"
    rc = cli.main(
        [
            "compare",
            "--arm",
            str(path),
            "--controllers",
            "coordinated",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert rc == 0
    rows = json.loads((out / "compare.json").read_text())["rows"]
    assert [(r["maneuver"], r["completed"]) for r in rows] == [("singular_crossing", True)]
    capsys.readouterr()
    rc = cli.main(["compare", "--arm", str(tmp_path / "nope.urdf"), "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "--arm" in err[0] and "does not exist" in err[0]
    rc = cli.main(
        ["compare", "--arm", str(path), "--maneuvers", "basic", "--out", str(out), "--quiet"]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and "known: singular_crossing" in err[0]


@pytest.mark.parametrize("seed", range(6))
def test_random_arms_report_numbers_that_reproduce_drake(tmp_path, seed):
    """Arms never seen (tests/random_arms.py's generator: random lengths, axis signs, zero
    offsets, link frames, tilted and shifted base, turned and offset hand frame): the
    reported opw numbers and fixed transforms give Drake's hand pose through opw_fk, and
    the starter scenario leaves theta5 = 0 on the path wherever the arm's path stays clear
    of the elbow and shoulder singularities."""
    from random_arms import random_arm_urdf

    text, names, _, _ = random_arm_urdf(seed)
    model = _write(tmp_path, text)
    s, report = _report(model, "flange")
    assert list(report.joints) == names
    assert report.opw.a1 >= 0.0
    assert all(abs(math.degrees(o)) <= 180.0 for o in report.opw.offsets)
    _assert_fk_matches_drake(model, report, hand_frame="flange", n=10, seed=seed)
    assert report.residual_position < 1e-9 and report.residual_orientation < 1e-9
    path = tmp_path / "starter.yaml"
    path.write_text(mut.starter_scenario(report, s, folder=tmp_path))
    log = simulation.simulate(scen.load_scenario(path))
    theta = np.array([log.kinematics.canonical(q) for q in log.q])
    assert abs(theta[0, 4]) < 1e-12
    assert np.any(log.mode == rr.MODE_COORDINATED)
    if np.any(log.status.astype(int) & rr.STATUS_ARM_DAMPED):
        return  # the arm filter is documented to leave the path near the elbow/shoulder
    m = analysis.analyze(log)
    assert m.completed, (seed, m)
    assert m.path_deviation_m < 1e-3
    assert abs(theta[-1, 4]) > 20 * DEG


def test_a_wrist_whose_zero_is_outside_its_limits_gets_room_for_the_quarter_turn(tmp_path):
    """Joint 4 limited to [30, 250] deg and joint 6 to [-250, -30] deg (the model's zero
    outside both): the singular pose puts them where a quarter turn and 15 deg fit each
    way, and the starter scenario completes on the path."""
    limits = {3: (math.radians(30), math.radians(250)), 5: (math.radians(-250), math.radians(-30))}
    model = _write(tmp_path, opw_urdf(LRMATE200IC, limits=limits))
    s, report = _report(model)
    for i in (3, 5):
        q = report.singular_pose[i]
        assert (
            report.lower[i] + mut.WRIST_ROOM - 1e-9 <= q <= report.upper[i] - mut.WRIST_ROOM + 1e-9
        )
    path = tmp_path / "starter.yaml"
    path.write_text(mut.starter_scenario(report, s, folder=tmp_path))
    m = analysis.analyze(simulation.simulate(scen.load_scenario(path)))
    assert m.completed and m.path_deviation_m < 1e-4


def test_a_continuous_joint_has_null_limits_in_the_json(tmp_path):
    """A continuous joint 1 (no position limits in the file): null in limits, the report
    still made (joint 1 taken within +-180 deg for the singular pose)."""
    model = _write(tmp_path, opw_urdf(IRB2400, continuous=(0,)))
    _, report = _report(model)
    d = report.to_dict()
    assert d["limits"]["lower_deg"][0] is None and d["limits"]["upper_deg"][0] is None
    assert d["limits"]["lower_deg"][1] == pytest.approx(math.degrees(-3.0), abs=1e-6)
    _assert_opw(report, IRB2400)


def test_a_hand_frame_turned_about_the_flange_axis_goes_into_offset_6(tmp_path):
    """A tool0 turned 37 deg about the flange's Z (axis 6): still exact, offset 6 is
    180 - 37 = 143 deg on the LR Mate (theta6_opw = -q6 - 143 deg reaches the turned frame)."""
    X_EH = RigidTransform(RotationMatrix.MakeZRotation(37 * DEG))
    model = _write(tmp_path, opw_urdf(LRMATE200IC, X_EH=X_EH))
    _, report = _report(model)
    assert report.opw_exact
    _assert_opw(report, dict(LRMATE200IC, offsets_deg=[0, 0, -90, 0, 0, 143]))
    _assert_fk_matches_drake(model, report)


def test_a_joint_2_offset_by_half_a_turn_gets_its_margin_and_tilts_out(tmp_path):
    """Hostile: IRB 2400 lengths, joint 2's zero turned 180 deg (opw offset 180) and
    limits [-131.2, 108.4] deg: its canonical limits are [-311.2, -71.6] deg, which
    hold the forward lean 48.8-90 deg only as that angle minus a turn. The pose search
    once kept to [-90, 90] unwrapped and put joint 2 0.87 deg from its limit, so the
    starter stopped at joint 2's limit with joint 5 at -1.8 deg (measured). Promised
    (singular_pose): joints 1-3 inside their limits by ARM_MARGIN; the starter tilts
    joint 5 to one of its limits (-15.8 or 63.7 deg), on the path."""
    p = dict(IRB2400)
    p["offsets_deg"] = [0, 180, -90, 0, 0, 0]
    p["offsets"] = [x * DEG for x in p["offsets_deg"]]
    model = _write(
        tmp_path, opw_urdf(p, limits={1: (-2.2901, 1.8913)}, joint5_limits=(-0.2752, 1.1124))
    )
    s, report = _report(model)
    _assert_opw(report, p)
    lower, upper = report.lower, report.upper
    for i in (0, 1, 2):
        q = report.singular_pose[i]
        assert lower[i] + mut.ARM_MARGIN - 1e-9 <= q <= upper[i] - mut.ARM_MARGIN + 1e-9, i
    path = tmp_path / "out" / "starter.yaml"
    path.parent.mkdir()
    path.write_text(mut.starter_scenario(report, s, folder=path.parent))
    log = simulation.simulate(scen.load_scenario(path))
    m = analysis.analyze(log)
    theta5 = np.array([log.kinematics.canonical(q)[4] for q in log.q])
    assert abs(theta5[0]) < 1e-12
    assert min(abs(theta5[-1] + 0.2752), abs(theta5[-1] - 1.1124)) < 1e-3  # at a limit
    assert m.completed and m.path_deviation_m < 1e-4


@pytest.mark.parametrize(
    "limits",
    [
        {3: (-2.0344, 0.5964)},  # joint 4 over 151 deg
        {5: (-2.3630, 0.6055)},  # joint 6 over 170 deg
        {3: (-1.2, 1.2), 5: (-1.0, 2.0)},  # both under 2 x 105 deg
    ],
)
def test_wrist_joints_short_of_two_quarter_turns_still_cross(tmp_path, limits):
    """Hostile: joints 4 or 6 with less than twice WRIST_ROOM (105 deg) of range. The
    singular pose once centred them, leaving less than the coordinated movement's
    quarter turn either way: the starter never left theta5 = 0 (measured: the run
    ended where it started, not completed). Promised (singular_pose, arms.md): the
    starter crosses; the pose leaves one counter-rotation (joint 4 by +d, joint 6 by
    -d, canonical) its quarter turn and margin, and the run tilts joint 5 to a limit
    on the path."""
    model = _write(tmp_path, opw_urdf(LRMATE200IC, limits=limits))
    s, report = _report(model)
    plant, handles = arm.make_arm_plant(url=str(model), spec=arm.ArmSpec(hand_frame="tool0"))
    k = arm.fit_arm_kinematics(plant, handles)
    lo, hi = k.canonical_limits(report.lower, report.upper)
    theta = k.canonical(report.singular_pose)
    room = max(
        min(hi[3] - theta[3], theta[5] - lo[5]),  # joint 4 up, joint 6 down
        min(theta[3] - lo[3], hi[5] - theta[5]),  # joint 4 down, joint 6 up
    )
    assert room >= mut.WRIST_ROOM - 1e-9
    path = tmp_path / "out" / "starter.yaml"
    path.parent.mkdir()
    path.write_text(mut.starter_scenario(report, s, folder=path.parent))
    log = simulation.simulate(scen.load_scenario(path))
    m = analysis.analyze(log)
    theta5 = np.array([log.kinematics.canonical(q)[4] for q in log.q])
    lo5, hi5 = lo[4], hi[4]
    assert abs(theta5[0]) < 1e-12
    assert min(abs(theta5[-1] - lo5), abs(theta5[-1] - hi5)) < 1e-3  # at joint 5's limit
    assert m.completed and m.path_deviation_m < 1e-4


@pytest.mark.parametrize("joint5", [(-0.001, 2.0), (-2.0, 0.001)])
@pytest.mark.parametrize("limits", [None, {3: (-1.2, 1.2)}])
def test_joint_5_limits_that_barely_include_0_tilt_to_the_farther_one(tmp_path, joint5, limits):
    """Hostile: joint 5 within [-0.057, 114.6] deg or [-114.6, 0.057] deg (LR Mate 200iC
    lengths). The coordinated movement's two quarter turns tie at the singular pose and
    a tie goes to joint 5 moving positive (resolved_rate.coordination_target), so on
    [-114.6, 0.057] the starter stopped at +0.057 deg, not completed (measured before
    the fix). Promised (arms.md): the starter crosses the singularity; here it tilts to
    the farther limit, 114.6 deg from it (2 rad, the file's number), on the path; also
    with joint 4 too short for both quarter turns (+-68.8 deg)."""
    model = _write(tmp_path, opw_urdf(LRMATE200IC, joint5_limits=joint5, limits=limits))
    s, report = _report(model)
    path = tmp_path / "out" / "starter.yaml"
    path.parent.mkdir()
    path.write_text(mut.starter_scenario(report, s, folder=path.parent))
    log = simulation.simulate(scen.load_scenario(path))
    m = analysis.analyze(log)
    theta5 = np.array([log.kinematics.canonical(q)[4] for q in log.q])
    assert abs(theta5[0]) < 1e-12
    assert abs(theta5[-1]) == pytest.approx(2.0, abs=1e-3)
    assert m.completed and m.path_deviation_m < 1e-4


def test_on_a_small_arm_the_starter_crossing_stays_clear_of_the_elbow(tmp_path):
    """An LR Mate-shaped arm at 0.3 scale with the full 80 mm flange (c4 against a 0.19 m
    reach): the hand's turn about its still origin swings the wrist centre on a 80 mm
    sphere, which stretches the arm into its elbow singularity before joint 5's limit.
    The starter must stop short of that (its joint 5 limit brought to the clear tilt) and
    complete on the path. Before: the elbow filter engaged and the hand ended about
    50 mm off the path. Checked with Drake's kinematics of the file: the hand origin stays
    where it started (the twist has v = 0) and the wrist-centre Jacobian (Drake's
    translational Jacobian of the wrist-centre point, joints 1-3) keeps its smallest
    singular value above the elbow filter's threshold."""
    small = _params(
        0.0225,
        -0.0225,
        0.0,
        0.099,
        0.09,
        0.096,
        0.080,
        (0, 0, -90, 0, 0, 180),
        (1, 1, -1, -1, -1, -1),
    )
    model = _write(tmp_path, opw_urdf(small))
    s, report = _report(model)
    assert report.crossing_joint5_limits is not None
    path = tmp_path / "starter.yaml"
    path.write_text(mut.starter_scenario(report, s, folder=tmp_path))
    log = simulation.simulate(scen.load_scenario(path))
    m = analysis.analyze(log)
    assert not np.any(log.status.astype(int) & rr.STATUS_ARM_DAMPED)
    assert m.completed, m
    assert m.path_deviation_m < 1e-4
    theta = np.array([log.kinematics.canonical(q) for q in log.q])
    assert abs(theta[0, 4]) < 1e-12 and abs(theta[-1, 4]) > 30 * DEG
    # Drake's own kinematics of the file along the log.
    from pydrake.multibody.tree import JacobianWrtVariable

    plant, handles = arm.make_arm_plant(url=str(model), spec=arm.ArmSpec(hand_frame="tool0"))
    ctx = plant.CreateDefaultContext()
    wrist_frame = plant.GetFrameByName("link_5")
    start = None
    threshold = 0.02 * (0.09 + math.hypot(0.0225, 0.096)) / 0.864
    for q in log.q[:: max(1, len(log.q) // 40)]:
        plant.SetPositions(ctx, arm.arm_positions_to_plant(plant, handles, q))
        p = plant.CalcRelativeTransform(ctx, handles.base_frame, handles.hand_frame).translation()
        start = p if start is None else start
        assert np.linalg.norm(p - start) < 1e-4
        J = plant.CalcJacobianTranslationalVelocity(
            ctx,
            JacobianWrtVariable.kV,
            wrist_frame,
            np.zeros(3),  # link_5's origin is the wrist centre in opw_urdf
            handles.base_frame,
            handles.base_frame,
        )
        cols = [handles.joints[i].velocity_start() for i in range(3)]
        assert np.linalg.svd(J[:, cols], compute_uv=False)[-1] > threshold


def test_the_starter_scenario_names_a_folder_with_non_ascii_letters_as_written(tmp_path):
    """A model under 'Roboter ü/': the starter holds the path as the user reads it, not
    YAML's escape ("Roboter \\xFC"), and runs from its own folder."""
    folder = tmp_path / "Roboter ü"
    folder.mkdir()
    model = _write(folder, opw_urdf(IRB2400))
    s, report = _report(model)
    text = mut.starter_scenario(report, s, folder=tmp_path)
    assert "model: Roboter ü/arm.urdf" in text and "\\x" not in text, text
    path = tmp_path / "starter.yaml"
    path.write_text(text)
    assert scen.load_scenario(path).model == str(model)


def test_the_crossing_rate_is_capped_only_by_the_turn_it_commands():
    """Walking the commanded turn, every step is 1 deg except a shorter last one; a last
    step of rounding size (phi_end = 106.00000000000001 deg) gave joint 2 a slope of
    8 rad/rad and dropped the rate to 0.03 rad/s (a 54 s starter). Here: the slopes of
    a walk to 30 deg plus 1e-14 rad equal those of the walk to 30 deg (to 1e-9), and
    the walk ends at the turn it was asked for."""
    k = arm.fit_arm_kinematics(*arm.make_arm_plant(url="package://wristdrake/abb_irb2400.urdf"))
    theta = k.canonical(np.radians([0, 20, -10, 0, 0, 0]))
    lo, hi = np.full(6, -3.0), np.full(6, 3.0)
    axis = np.array([1.0, 0.0, 0.0])
    a = mut.crossing_walk(k, theta, axis, lo, hi, math.radians(30.0))
    b = mut.crossing_walk(k, theta, axis, lo, hi, math.radians(30.0) + 1e-14)
    assert a[0] == pytest.approx(math.radians(30.0), abs=1e-12) and not a[1]
    np.testing.assert_allclose(b[2], a[2], rtol=0, atol=1e-9)


def test_the_starter_lasts_until_joint_5_reaches_its_limit_with_the_hand_off_the_wrist(
    tmp_path,
):
    """Hostile: a 2.6 cm OPW arm with odd offsets and signs and a tool frame 5.3 mm off
    the flange, turned (numbers from a random draw). The hand turns about its own
    origin, so joints 1-3 turn the forearm as well and joint 5 needs more of the hand's
    turn than its tilt: the starter's 3.5 s (tilt / rate) ended with joint 5 at
    -52 deg of its -63.1 deg, not completed (measured before the fix; with 12 s it
    reaches the limit at 4.56 s). The duration now takes the crossing walk's turn at
    joint 5's limit (closed-form inverse kinematics along the ideal motion)."""
    p = _params(
        -0.003963327560283006,
        -0.0003490400853246755,
        -0.004179361556151182,
        0.01775353351493278,
        0.005780279742192477,
        0.021668215605632805,
        0.0040306580355283644,
        (-118.5666711612713, 27.867680409621443, 0.0, 0.0, 180.0, 0.0),
        (1, 1, -1, 1, -1, 1),
    )
    X_EH = RigidTransform(
        RollPitchYaw(-0.6864764566196544, 0.36297866185439487, 0.7219233339296229),
        [-0.002561253930274298, -0.0010318408456494196, 0.004579921207898848],
    )
    model = _write(
        tmp_path, opw_urdf(p, X_EH=X_EH, joint5_limits=(-1.1010861851497826, 1.1152603513017292))
    )
    s, report = _report(model)
    path = tmp_path / "out" / "starter.yaml"
    path.parent.mkdir()
    path.write_text(mut.starter_scenario(report, s, folder=path.parent))
    log = simulation.simulate(scen.load_scenario(path))
    m = analysis.analyze(log)
    theta5 = np.array([log.kinematics.canonical(q)[4] for q in log.q])
    lo, hi = log.kinematics.canonical_limits(report.lower, report.upper)
    assert min(abs(theta5[-1] - lo[4]), abs(theta5[-1] - hi[4])) < 1e-3  # at a limit
    assert m.completed and m.path_deviation_m < 1e-4
