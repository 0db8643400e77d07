"""Reliability item 11: models the controller does not fit are refused in one line,
models it fits run on their own kinematics (not the paper's).

Source: Drake's own kinematics of each model (PlantKinematics), the one-line error
contract of the command line.
"""

import re

import numpy as np
import pytest

from wristdrake.analysis import metrics as analysis
from wristdrake.apps import cli
from wristdrake.arms import model as arm
from wristdrake.scenarios import scenario
from wristdrake.simulation import runner as simulation

ARM_SDF = (arm.models_dir() / "arm.sdf").read_text()


def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def _refused(tmp_path, capsys, model_text, pattern, suffix="sdf"):
    model = _write(tmp_path, f"model.{suffix}", model_text)
    s = _write(tmp_path, "s.yaml", f"model: {model}\nduration: 1\n")
    code = cli.main(["simulate", str(s), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith("wristdrake: error: model: "), err
    assert re.search(pattern, err), err
    assert not (tmp_path / "out" / "log.csv").exists()


def test_item11_seventh_joint_is_held(tmp_path, capsys):
    """A seventh joint beyond the hand is off the arm's chain: held at its default
    position, named in one note, and the paper's maneuver runs as without it."""
    extra = (
        '<link name="link7"><pose relative_to="joint7"/><inertial><mass>0.1</mass>'
        '</inertial></link><joint name="joint7" type="revolute"><parent>link6</parent>'
        '<child>link7</child><pose relative_to="link6">0 0 0.1 0 0 0</pose><axis>'
        "<xyz>0 0 1</xyz><limit><lower>-1</lower><upper>1</upper><velocity>0.5</velocity>"
        "</limit></axis></joint></model>"
    )
    model = _write(tmp_path, "model.sdf", ARM_SDF.replace("</model>", extra))
    s = _write(tmp_path, "s.yaml", f"model: {model}\nduration: 1\n")
    assert cli.main(["simulate", str(s), "--out", str(tmp_path / "out")]) == 0
    err = capsys.readouterr().err
    assert err == (
        "wristdrake: note: joints off the arm's chain held at their default positions: joint7\n"
    )


def test_item11_extra_free_body_is_refused(tmp_path, capsys):
    free = '<link name="loose"><inertial><mass>1</mass></inertial></link></model>'
    _refused(
        tmp_path,
        capsys,
        ARM_SDF.replace("</model>", free),
        r"body 'loose' is not attached to the arm \(it would be a free body\)",
    )


def test_item11_prismatic_joint_is_refused(tmp_path, capsys):
    text = ARM_SDF.replace(
        '<joint name="joint3" type="revolute">', '<joint name="joint3" type="prismatic">'
    )
    _refused(tmp_path, capsys, text, r"joint 'joint3' is prismatic")


def test_item11_other_joint_axes_are_refused(tmp_path, capsys):
    """Joint 3 about X while joint 2 turns about Y: not ortho-parallel."""
    start = ARM_SDF.index('<joint name="joint3"')
    head, tail = ARM_SDF[:start], ARM_SDF[start:]
    tail = tail.replace("<xyz>0 1 0</xyz>", "<xyz>1 0 0</xyz>", 1)
    _refused(
        tmp_path,
        capsys,
        head + tail,
        r"axes of joints 2 and 3 are 90 deg from parallel \(at most 0\.00573 deg\); the arm "
        r"is not ortho-parallel",
    )


def test_item11_base_already_welded_runs(tmp_path):
    welded = ARM_SDF.replace(
        "</model>",
        '<joint name="fix" type="fixed"><parent>world</parent><child>base</child></joint></model>',
    )
    model = _write(tmp_path, "welded.sdf", welded)
    log = simulation.simulate(scenario.load_scenario(text=f"model: {model}\n"))
    m = analysis.analyze(log)
    assert m.completed and m.path_deviation_m < 1e-6  # the paper's basic maneuver


def test_item11_longer_forearm_runs_on_its_own_kinematics(tmp_path):
    """The forearm 0.6 m instead of 0.432 m: the controller reads it from the plant (the
    paper's closed form left the path by 380-770 mm): the logged tip is Drake's, the
    hand follows the commanded twist on the plant's Jacobian, the basic maneuver
    completes on the path."""
    text = ARM_SDF.replace(
        '<pose relative_to="link3">0 0 0.432 0 0 0</pose>',
        '<pose relative_to="link3">0 0 0.6 0 0 0</pose>',
    )
    assert text != ARM_SDF
    model = _write(tmp_path, "long.sdf", text)
    s = scenario.load_scenario(
        text=f"model: {model}\ninitial_positions_deg: [0, 20, 40, 0, 0, 0]\n"
        f"command:\n  - {{start: 0, twist: [0.2, 0.1, 0, 0.05, 0, 0.02]}}\nduration: 3\n"
    )
    log = simulation.simulate(s)
    assert log.kinematics.lengths.c3 == pytest.approx(0.6)
    plant, handles = arm.make_arm_plant(url=str(model))
    drake = arm.PlantKinematics(plant, handles)
    for k in range(0, len(log.t), 16):
        np.testing.assert_allclose(log.tip[k], drake.probe_tip_position(log.q[k]), atol=1e-9)
    m = analysis.analyze(log)
    assert m.path_deviation_m < 1e-3, m.path_deviation_m
