"""An independent pass over the arm and station promises: limits come from the model
in a user's own diagram, and the plant block and scenario edges fail in one line.

Sources: the KUKA model's published joint limits (models/kuka_kr6r900sixx.urdf), the
one-line error contract of the command line.
"""

import math
import re

import numpy as np
import pytest
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Integrator

from wristdrake.apps import cli
from wristdrake.arms import model as arm
from wristdrake.control.controller import ControllerConfig
from wristdrake.simulation.runner import add_wrist_controller, model_limits_config

KUKA = "package://wristdrake/kuka_kr6r900sixx.urdf"


def _kuka_diagram(config, q0_deg, twist):
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    handles = arm.add_arm(plant, url=KUKA, spec=arm.ArmSpec(hand_frame="tool0"))
    plant.Finalize()
    src = builder.AddSystem(ConstantVectorSource(np.asarray(twist, dtype=float)))
    q = builder.AddSystem(Integrator(np.radians(q0_deg)))
    controller = add_wrist_controller(
        builder,
        plant,
        handles,
        config=config,
        twist_source=src.get_output_port(),
        positions_source=q.get_output_port(),
    )
    builder.Connect(controller.GetOutputPort("joint_rates"), q.get_input_port())
    return builder.Build(), q, controller, plant, handles


def test_user_diagram_takes_the_models_limits():
    """A default ControllerConfig on the KUKA in one's own diagram: the KUKA's own limits
    (A4 +-185 deg, velocities 5-10 rad/s), not the paper arm's. A rotation that drives
    A4 outward stops it on 185 deg (it went to 270 deg, the paper's joint-4 limit)."""
    diagram, q, controller, plant, handles = _kuka_diagram(
        ControllerConfig(method="coordinated", integrator="euler"),
        [0, -70, 100, 180, 30, 0],
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    )
    lower, upper, rates = arm.joint_limits(plant, handles)
    config = controller.config
    np.testing.assert_array_equal(config.position_upper, upper)
    np.testing.assert_array_equal(config.rate_limits, rates)
    # The hand twist that joint 4 alone makes at the start (its Jacobian column, Drake's):
    # the controller drives A4 outward, toward +185 deg.
    J = arm.PlantKinematics(plant, handles).hand_jacobian(np.radians([0, -70, 100, 180, 30, 0]))
    diagram, q, controller, plant, handles = _kuka_diagram(
        ControllerConfig(method="coordinated", integrator="euler"),
        [0, -70, 100, 180, 30, 0],
        list(0.5 * J[:, 3]),
    )
    simulator = Simulator(diagram)
    qs = []
    for t in np.arange(0.5, 8.01, 0.5):
        simulator.AdvanceTo(t)
        qs.append(q.get_output_port().Eval(q.GetMyContextFromRoot(simulator.get_context())))
    qs = np.array(qs)
    assert np.all(qs <= upper + 1e-9) and np.all(qs >= lower - 1e-9), np.degrees(qs).max(0)
    assert np.max(np.abs(qs[:, 3])) > upper[3] - 1e-6  # A4 was driven onto its limit


def test_config_limits_beyond_the_models_are_refused():
    plant_builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(plant_builder, time_step=0.0)
    handles = arm.add_arm(plant, url=KUKA, spec=arm.ArmSpec(hand_frame="tool0"))
    plant.Finalize()
    lower, upper, _ = arm.joint_limits(plant, handles)
    wide = upper.copy()
    wide[3] = math.radians(270)
    with pytest.raises(
        ValueError,
        match=r"position_upper\[3\] = 4\.71.* is beyond the "
        r"model's 3\.22.* for joint 4 \(joint_a4\)",
    ):
        model_limits_config(
            ControllerConfig(position_upper=tuple(wide), position_lower=tuple(lower)),
            plant,
            handles,
        )
    tighter = model_limits_config(ControllerConfig(rate_limits=(0.5,) * 6), plant, handles)
    assert tighter.rate_limits == (0.5,) * 6  # a tighter rate limit stays


CASES = [
    (
        "plant_time_step_tiny",
        "plant: {type: dynamic, time_step: 1.0e-300}\n",
        r"plant\.time_step must be in \[1e-05, controller\.period = 0\.03125\] s",
    ),
    ("plant_null", "plant: null\n", r"plant is empty \(null\)"),
    ("arm_null", "arm: null\n", r"arm is empty \(null\)"),
    ("controller_null", "controller: null\n", r"controller is empty \(null\)"),
    ("command_null", "command: null\n", r"command is empty \(null\)"),
    ("limits_null", "position_limits_deg: null\n", r"position_limits_deg is empty \(null\)"),
    (
        "kinematic_with_gains",
        "plant: {type: kinematic, kp: [1, 1, 1, 1, 1, 1]}\n",
        r"plant\.kp applies only to plant type dynamic",
    ),
    (
        "kinematic_with_feedback",
        "plant: {feedback: measured}\n",
        r"plant\.feedback applies only to plant type dynamic",
    ),
]


@pytest.mark.parametrize("text, pattern", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_scenario_edges_are_one_line(tmp_path, capsys, text, pattern):
    (tmp_path / "s.yaml").write_text("duration: 0.5\n" + text)
    assert cli.main(["simulate", str(tmp_path / "s.yaml"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and re.search(pattern, err), err


def test_empty_scenario_name_is_named(tmp_path, capsys):
    assert cli.main(["simulate", "", "--out", str(tmp_path / "o")]) == 2
    assert "scenario file name is empty" in capsys.readouterr().err


def test_soak_of_a_dynamic_scenario_runs_the_kinematic_arm(tmp_path, capsys):
    """soak --scenario takes the model, arm block and limits; the soak's invariants are
    the kinematic arm's, so a dynamic scenario is soaked on the kinematic arm."""
    (tmp_path / "d.yaml").write_text("plant: {type: dynamic}\n")
    code = cli.main(
        [
            "soak",
            "--scenario",
            str(tmp_path / "d.yaml"),
            "--hours",
            "0.002",
            "--method",
            "coordinated",
            "--integrator",
            "ab2",
        ]
    )
    out = capsys.readouterr().out
    assert code == 0 and "all invariants held" in out, out


def test_a_mid_chain_link_welded_to_the_world_is_refused(tmp_path, capsys):
    sdf = (
        (arm.models_dir() / "arm.sdf")
        .read_text()
        .replace(
            "</model>",
            '<joint name="bad" type="fixed"><parent>world</parent><child>link3</child>'
            "</joint></model>",
        )
    )
    (tmp_path / "m.sdf").write_text(sdf)
    (tmp_path / "s.yaml").write_text("model: m.sdf\n")
    assert cli.main(["simulate", str(tmp_path / "s.yaml"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "joint 'bad' attaches 'link3' to the world; only the arm's base ('base') may be" in err


def test_compare_refuses_a_repeated_controller_and_names_the_bad_scenario(tmp_path, capsys):
    assert (
        cli.main(
            ["compare", "--out", str(tmp_path / "o"), "--controllers", "coordinated,coordinated"]
        )
        == 2
    )
    assert "--controllers names 'coordinated' twice" in capsys.readouterr().err
    (tmp_path / "bad.yaml").write_text("model: nowhere.urdf\n")
    assert (
        cli.main(
            [
                "compare",
                "--out",
                str(tmp_path / "o"),
                "--scenario",
                "basic_coordinated",
                "--scenario",
                str(tmp_path / "bad.yaml"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert f"--scenario '{tmp_path / 'bad.yaml'}': model" in err, err
