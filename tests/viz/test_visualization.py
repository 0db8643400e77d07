"""Meshcat views of a run: same log as the plain simulation, trail, ideal path, hand axes, replay page."""  # noqa: E501

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pydrake.geometry import Role

import wristdrake.viz.visualization as mut
from wristdrake.analysis import metrics as analysis
from wristdrake.apps import cli
from wristdrake.arms import kinematics
from wristdrake.scenarios import scenario as scen
from wristdrake.simulation import runner as simulation

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.fixture(scope="module")
def meshcat():
    return mut.start_meshcat()


def _basic():
    return scen.load_scenario(EXAMPLES / "basic_coordinated.yaml")


def test_simulate_with_meshcat_returns_the_plain_simulation_log(meshcat, tmp_path):
    # The viewer only watches: the RunLog must be the one simulation.simulate
    # computes without Meshcat, sample for sample (basic maneuver, paper fig. 7).
    html = tmp_path / "run.html"
    log = mut.simulate_with_meshcat(_basic(), meshcat, html=html)
    ref = simulation.simulate(_basic())
    for name in ("t", "q", "v", "tip", "mode", "scale", "status", "fault"):
        np.testing.assert_array_equal(getattr(log, name), getattr(ref, name), err_msg=name)
    # The replay page: standalone (the meshcat viewer inlined), with the run in it.
    text = html.read_text()
    assert text.lstrip().lower().startswith("<!doctype html") or "<html" in text[:200].lower()
    assert 'src="http' not in text and "src='http" not in text
    assert len(text) > 500_000  # meshcat.js and the recorded frames are inlined


def test_trail_has_a_dot_per_sample_and_the_ideal_path_its_dots(meshcat):
    scenario = _basic()
    log = mut.simulate_with_meshcat(scenario, meshcat)
    n = len(log.t)  # 257 rows: t = 0 ... 8 s at 1/32 s
    assert n == 257
    assert meshcat.HasPath(f"{mut.TIP_TRAIL}/{n - 1:06d}")
    assert not meshcat.HasPath(f"{mut.TIP_TRAIL}/{n:06d}")
    dots = int(math.floor(scenario.duration / mut.IDEAL_DOT_SPACING + 1e-9)) + 1  # 33
    assert meshcat.HasPath(f"{mut.IDEAL_PATH}/dots/{dots - 1:04d}")
    assert not meshcat.HasPath(f"{mut.IDEAL_PATH}/dots/{dots:04d}")
    for path in (mut.IDEAL_TIP, mut.TIP, f"{mut.IDEAL_PATH}/line"):
        assert meshcat.HasPath(path), path


def test_draw_ideal_path_starts_at_the_probe_tip_and_sweeps_the_yz_circle(meshcat):
    # Paper, basic maneuver: ideally the probe tip's x stays 0 and the tip sweeps a
    # circle of radius 188 mm (the probe) about the wrist centre in the Y-Z plane.
    scenario = _basic()
    ideal = mut.draw_ideal_path(meshcat, scenario)
    q0 = np.array(scenario.initial_positions)
    np.testing.assert_allclose(ideal.tip([0.0])[0], kinematics.probe_tip_position(q0), atol=1e-12)
    tips = ideal.tip(np.linspace(0, 8, 65))
    np.testing.assert_allclose(tips[:, 0], 0.0, atol=1e-12)
    radius = np.linalg.norm(tips - kinematics.wrist_centre_position(q0), axis=1)
    np.testing.assert_allclose(radius, kinematics.PROBE_LENGTH, atol=1e-12)


def test_tip_overlay_throttles_to_its_period_and_keeps_the_latest_points(meshcat):
    overlay = mut.TipOverlay(meshcat, period=0.1, max_points=3)
    for k in range(20):  # every 0.05 s: only every other one is drawn
        overlay.update(0.05 * k, [0.01 * k, 0.0, 1.0])
    pts = overlay.points
    assert pts.shape == (3, 3)
    np.testing.assert_allclose(pts[:, 0], [0.14, 0.16, 0.18])  # k = 14, 16, 18
    overlay.clear()
    assert overlay.points.shape == (0, 3)
    with pytest.raises(ValueError, match="max_points"):
        mut.TipOverlay(meshcat, max_points=0)
    with pytest.raises(ValueError, match="period"):
        mut.TipOverlay(meshcat, period=0.0)


def test_hand_axes_are_illustration_geometry_of_the_hand_body():
    sim = simulation.make_simulation(_basic())
    ids = mut.add_hand_axes(sim)
    inspector = sim.scene_graph.model_inspector()
    hand_frame = sim.plant.GetBodyFrameIdOrThrow(sim.arm.hand_frame.body().index())
    assert len(ids) == 3
    for gid in ids:
        assert inspector.GetFrameId(gid) == hand_frame
        assert inspector.GetProperties(gid, Role.kIllustration) is not None
    # X6 red, Y6 green, Z6 blue, each HAND_AXES_LENGTH long along its axis.
    for axis, gid in enumerate(ids):
        p = inspector.GetPoseInFrame(gid).translation()
        expected = np.zeros(3)
        expected[axis] = mut.HAND_AXES_LENGTH / 2
        np.testing.assert_allclose(p, expected, atol=1e-12)


def test_record_trail_rejects_mismatched_samples(meshcat):
    with pytest.raises(ValueError, match="tips has 2"):
        mut.record_trail(meshcat, [0.0, 0.1, 0.2], np.zeros((2, 3)))


def test_bad_port_and_realtime_are_named(meshcat):
    with pytest.raises(ValueError, match="port"):
        mut.start_meshcat(port=0)
    with pytest.raises(ValueError, match="realtime"):
        mut.simulate_with_meshcat(_basic(), meshcat, realtime=-1.0)


def test_cli_simulate_html_writes_the_page_and_the_usual_outputs(tmp_path, capsys):
    out = tmp_path / "out"
    rc = cli.main(
        [
            "simulate",
            str(EXAMPLES / "basic_resolved_rate.yaml"),
            "--out",
            str(out),
            "--html",
            str(out / "run.html"),
        ]
    )
    assert rc == 0
    assert "Meshcat: http://" in capsys.readouterr().out
    assert (out / "run.html").stat().st_size > 500_000
    metrics = json.loads((out / "metrics.json").read_text())
    # The same metrics as the run without Meshcat (independent computation).
    ref = analysis.analyze(
        simulation.simulate(scen.load_scenario(EXAMPLES / "basic_resolved_rate.yaml"))
    )
    assert metrics["path_deviation_m"] == pytest.approx(ref.path_deviation_m, abs=0)
    assert metrics["lag_s"] == pytest.approx(ref.lag_s, abs=0)


def test_core_simulation_does_not_load_meshcat_views():
    # Visualization is optional: simulating must not import this module.
    code = (
        "import sys; from pathlib import Path; "
        "from wristdrake import scenarios, simulation; "
        f"simulation.simulate(scenarios.load_scenario({str(EXAMPLES / 'basic_coordinated.yaml')!r})); "  # noqa: E501
        "print('wristdrake.viz.visualization' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.strip()
    assert out == "False"


class _SpyMeshcat(mut.Meshcat):
    """A Meshcat that remembers the last pose set on each path (the points drawn)."""

    def __init__(self):
        super().__init__()
        self.poses = {}

    def SetTransform(self, path, X, time_in_recording=None):
        self.poses[path] = X
        if time_in_recording is None:
            super().SetTransform(path, X)
        else:
            super().SetTransform(path, X, time_in_recording)

    def drawn(self, path):
        return np.asarray(self.poses[path].translation())


@pytest.fixture(scope="module")
def spy():
    return _SpyMeshcat()


CEILING = '<link name="world"/>\n  <joint name="ceiling_mount" type="fixed">\n    <parent link="world"/>\n    <child link="base_link"/>\n    <origin xyz="0.4 -0.3 2.5" rpy="3.141592653589793 0 0.7"/>\n  </joint>\n  <link name="base_link">'  # noqa: E501


def _abb_singular_tilt(tmp_path, ceiling):
    """The shipped ABB singular tilt; on a ceiling, its URDF with the base welded upside
    down 2.5 m up (and turned 0.7 rad, moved off the origin)."""
    scenario = scen.load_scenario(EXAMPLES / "arms" / "abb_irb2400_singular_tilt.yaml")
    if not ceiling:
        return scenario
    assert scenario.model == "package://wristdrake/abb_irb2400.urdf"
    text = (EXAMPLES.parent / "models" / "abb_irb2400.urdf").read_text()
    model = tmp_path / "abb_on_the_ceiling.urdf"
    model.write_text(text.replace('<link name="base_link">', CEILING, 1))
    scenario.model = str(model)
    scenario.duration = 1.0
    return scenario


def _tips_in_world_by_drake(scenario, qs):
    """The tracked tip in the world at each q, from Drake's own kinematics of the model."""
    from pydrake.multibody.plant import MultibodyPlant

    from wristdrake.arms import model as arm

    plant = MultibodyPlant(0.0)
    handles = arm.add_arm(plant, url=scenario.model, spec=scenario.arm.spec())
    plant.Finalize()
    context = plant.CreateDefaultContext()
    out = []
    for q in qs:
        for joint, angle in zip(handles.joints, q):
            joint.set_angle(context, float(angle))
        p = plant.CalcPointsPositions(
            context,
            handles.hand_frame,
            np.array(scenario.arm.tip_offset, dtype=float).reshape(3, 1),
            plant.world_frame(),
        )
        out.append(p[:, 0])
    return np.array(out)


@pytest.mark.parametrize("ceiling", [False, True], ids=["on_the_floor", "on_the_ceiling"])
def test_meshcat_draws_the_ideal_path_and_the_trail_of_the_runs_own_arm_in_the_world(
    spy, tmp_path, ceiling
):
    """The ideal path, the ideal ball and the trail start at the hand's tip, in world
    coordinates, for an arm that is not the paper's, and on a base that is not at the
    world origin. Source: Drake's kinematics of the model (CalcPointsPositions of the
    tip in the world frame). Before, the green path started 1,034 mm from the ABB's tip
    (the paper's arm), and on the ceiling the trail was drawn in base coordinates
    (mirrored, metres away)."""
    scenario = _abb_singular_tilt(tmp_path, ceiling)
    log = mut.simulate_with_meshcat(scenario, spy)
    ks = [0, len(log.t) // 2, len(log.t) - 1]
    world = _tips_in_world_by_drake(scenario, log.q[ks])
    for k, p in zip(ks, world):
        np.testing.assert_allclose(spy.drawn(f"{mut.TIP_TRAIL}/{k:06d}"), p, atol=1e-9)
    np.testing.assert_allclose(spy.drawn(f"{mut.IDEAL_PATH}/dots/0000"), world[0], atol=1e-9)
    # The ideal ball's last pose is the ideal tip at the last drawn time, on the path.
    ideal = analysis.IdealMotion(scenario.command_segments(), log.q[0], arm=log.kinematics).tip(
        log.t
    )
    assert np.linalg.norm(ideal[0] - log.tip[0]) < 1e-9  # the ideal starts at the tip (B)
    np.testing.assert_allclose(spy.drawn(mut.TIP), world[-1], atol=1e-9)
    if ceiling:
        # The base is upside down 2.5 m up: the hand hangs below the mount.
        assert world[0][2] < 2.5 - 0.5
        assert np.linalg.norm(world[0] - log.tip[0]) > 0.5  # B and W differ here


def test_analyze_my_run_plots_the_ideal_motion_of_the_runs_own_arm(tmp_path):
    """examples/analyze_my_run.py --plot: the ideal tip it draws starts at the run's tip
    on the ABB (before: the paper arm's ideal, 1,034 mm away)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("analyze_my_run", EXAMPLES / "analyze_my_run.py")
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    scenario = _abb_singular_tilt(tmp_path, False)
    scenario.duration = 1.0
    log = simulation.simulate(scenario)
    ideal = example.plot_tip(log, tmp_path / "tip.png")
    assert (tmp_path / "tip.png").stat().st_size > 0
    assert np.linalg.norm(ideal[0] - log.tip[0]) < 1e-9


def test_the_replay_camera_looks_at_the_runs_own_arm(meshcat, monkeypatch):
    """The camera was aimed at the paper arm's wrist (0, 0.152, 1.45) m whatever the arm:
    a KR 6 (tip near 0.5 m high) was at the bottom edge of the page, cut off. It looks at
    the run's tip at its start (world, from Drake's kinematics of the file here), from the
    paper view's direction at a distance scaled by the arm's size."""
    from pydrake.math import RigidTransform

    from wristdrake.arms import model as arm

    data = {
        "model": "package://wristdrake/kuka_kr6r900sixx.urdf",
        "arm": {"hand_frame": "tool0"},
        "duration": 0.25,
        "initial_positions_deg": [0, -70, 75, 0, 0, 0],
        "command": [{"start": 0.0, "twist": [0.5, 0, 0, 0, 0, 0]}],
    }
    poses = []
    original = type(meshcat).SetCameraPose
    monkeypatch.setattr(
        type(meshcat),
        "SetCameraPose",
        lambda self, camera_in_world, target_in_world: (
            poses.append((np.array(camera_in_world), np.array(target_in_world))),
            original(self, camera_in_world=camera_in_world, target_in_world=target_in_world),
        )[1],
    )
    mut.simulate_with_meshcat(scen.load_scenario(data=data), meshcat)
    camera, target = poses[-1]
    plant, handles = arm.make_arm_plant(url=data["model"], spec=arm.ArmSpec(hand_frame="tool0"))
    context = plant.CreateDefaultContext()
    plant.SetPositions(
        context,
        arm.arm_positions_to_plant(plant, handles, np.radians(data["initial_positions_deg"])),
    )
    X_WH = plant.CalcRelativeTransform(context, plant.world_frame(), handles.hand_frame)
    assert isinstance(X_WH, RigidTransform)
    np.testing.assert_allclose(target, X_WH.translation(), atol=1e-9)
    scale = (0.455 + math.hypot(0.035, 0.420)) / 0.864  # the KR 6's reach over the paper's
    offset = np.array(mut.CAMERA_IN_WORLD) - np.array(mut.CAMERA_TARGET)
    np.testing.assert_allclose(camera - target, scale * offset, atol=1e-9)
