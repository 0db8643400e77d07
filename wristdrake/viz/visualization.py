"""Meshcat views of a run: the arm, the probe tip's trail, the ideal path, the hand axes.

Everything here is optional: the simulation itself (:mod:`wristdrake.simulation.runner`)
never needs Meshcat. What is drawn (paths in the Meshcat scene tree):

- ``/wristdrake/ideal_path``: the probe tip of the ideal motion (the commanded
  twist integrated exactly with the run's own arm kinematics,
  :class:`wristdrake.analysis.metrics.IdealMotion`), a green line with a dot every
  :data:`IDEAL_DOT_SPACING` seconds;
- ``/wristdrake/ideal_tip``: a green ball where the ideal tip is at the current
  time, so the lag shows as the distance between the two balls;
- ``/wristdrake/tip_trail``: the actual probe tip's trail, a dot per control
  step, orange in resolved-rate mode, blue while the coordinated wrist movement
  holds the hand still;
- ``/wristdrake/tip``: an orange ball on the actual tip;
- the hand frame H as an RGB triad (X6 red, Y6 green, Z6 blue, along the probe),
  geometry of the hand body, drawn by the MeshcatVisualizer.

:func:`simulate_with_meshcat` runs a scenario with all of this and returns the
same :class:`wristdrake.simulation.runner.RunLog` as :func:`wristdrake.simulation.runner.simulate`;
the log holds the tip in the arm's base frame B, the scene is drawn in the world
frame W, so every point drawn is X_WB p_B (:func:`base_pose_in_world`: a base mounted
on a ceiling, or anywhere but at the world origin, is drawn where the arm is);
it records the run into a Meshcat animation (the replay slider under
"Animations" in the controls) and can write it as a standalone HTML page.
"""

import math

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams, Rgba, Sphere
from pydrake.math import RigidTransform
from pydrake.systems.framework import EventStatus

from wristdrake import outputs
from wristdrake.analysis import metrics as analysis
from wristdrake.control.resolved_rate import MODE_COORDINATED
from wristdrake.simulation import runner as simulation

ROOT = "/wristdrake"
IDEAL_PATH = f"{ROOT}/ideal_path"
IDEAL_TIP = f"{ROOT}/ideal_tip"
TIP_TRAIL = f"{ROOT}/tip_trail"
TIP = f"{ROOT}/tip"

IDEAL_COLOR = Rgba(0.10, 0.65, 0.20, 1.0)
TRAIL_COLOR = Rgba(0.95, 0.45, 0.05, 1.0)
TIP_COLOR = Rgba(0.95, 0.45, 0.05, 1.0)  # resolved rate
HELD_COLOR = Rgba(0.15, 0.35, 0.95, 1.0)  # coordinated wrist movement, hand held
IDEAL_DOT_SPACING = 0.25  # s between the dots on the ideal path
MARKER_RADIUS = 0.014  # m
DOT_RADIUS = 0.005  # m
HAND_AXES_LENGTH = 0.12  # m
HAND_AXES_RADIUS = 0.004  # m
TRAIL_RADIUS = 0.004  # m

# Camera for the paper's maneuvers: looking at the wrist from the +X side, so
# the Y-Z circle of the basic maneuver is seen face on.
CAMERA_IN_WORLD = (1.05, 0.45, 1.75)
CAMERA_TARGET = (0.0, 0.152, 1.45)


def start_meshcat(*, port=None):
    """A Meshcat server (its page is served from the drake package; nothing is fetched).

    Args:
        port: the TCP port; ``None`` takes the first free one from 7000 up.

    Returns:
        A pydrake ``Meshcat``; its address is ``meshcat.web_url()``.
    """
    params = MeshcatParams()
    if port is not None:
        if not (isinstance(port, int) and 1 <= port <= 65535):
            raise ValueError(f"port must be an integer in 1..65535, got {port!r}")
        params.port = port
    return Meshcat(params)


def set_default_camera(meshcat, target=None, scale=1.0):
    """Point the camera at the wrist from the +X side (the paper's Y-Z view).

    Args:
        meshcat: a pydrake Meshcat.
        target: the point looked at (world, m; default ``CAMERA_TARGET``, the paper
            arm's wrist): a run's tip at its start, so that any arm is in view.
        scale: the camera's distance from the target over the paper view's (an arm's
            :attr:`~wristdrake.arms.kinematics.OpwLengths.length_scale`).
    """
    target = np.array(CAMERA_TARGET if target is None else target, dtype=float)
    offset = np.array(CAMERA_IN_WORLD) - np.array(CAMERA_TARGET)
    meshcat.SetCameraPose(camera_in_world=target + scale * offset, target_in_world=target)


def add_hand_axes(sim, *, length=HAND_AXES_LENGTH, radius=HAND_AXES_RADIUS):
    """Draw the hand frame H (X6 red, Y6 green, Z6 blue) as geometry of the hand body.

    Call before the simulation's context is created (the MeshcatVisualizer loads
    the geometry when it initializes).

    Args:
        sim: a :class:`wristdrake.simulation.runner.Simulation` (or any handles with its
            ``scene_graph`` and ``arm``, as :class:`wristdrake.apps.teleop.Teleop`).
        length, radius: of each axis (in metres).

    Returns:
        The three GeometryIds.
    """
    from pydrake.visualization import AddFrameTriadIllustration

    return AddFrameTriadIllustration(
        scene_graph=sim.scene_graph,
        body=sim.arm.hand_frame.body(),
        name="hand_axes",
        length=length,
        radius=radius,
        opacity=1.0,
    )


def _translation(p):
    return RigidTransform(np.asarray(p, dtype=float))


def base_pose_in_world(station):
    """X_WB, the arm's base frame B in the world (a RigidTransform).

    The base is welded to the world (by the model, or by :func:`wristdrake.arms.model.add_arm`),
    so the pose is the same in every context.

    Args:
        station: a :class:`wristdrake.station.station.Station` (or any handles with its
            ``plant`` and ``arm``, as :class:`wristdrake.simulation.runner.Simulation`).
    """
    plant = station.plant
    return plant.CalcRelativeTransform(
        plant.CreateDefaultContext(), plant.world_frame(), station.arm.base_frame
    )


def _in_world(X_WB, points_B):
    """Points (N, 3) in B as points in W (``X_WB`` None: B is W)."""
    points_B = np.asarray(points_B, dtype=float).reshape(-1, 3)
    if X_WB is None:
        return points_B
    return (X_WB.rotation().matrix() @ points_B.T).T + X_WB.translation()


def draw_ideal_path(meshcat, scenario, *, duration=None, station=None):
    """Draw the ideal probe-tip path of ``scenario`` and place the ideal marker at t = 0.

    The ideal motion starts from the hand pose of the scenario's initial positions
    on the scenario's own arm (its kinematics, tip and base pose in the world are
    those of ``station``), and is drawn in world coordinates.

    Args:
        meshcat: a pydrake Meshcat.
        scenario: a :class:`wristdrake.scenarios.scenario.Scenario`.
        duration: how far to draw (in seconds); the scenario's by default.
        station: the :class:`wristdrake.station.station.Station` of ``scenario`` (built
            from it when None).

    Returns:
        The :class:`wristdrake.analysis.metrics.IdealMotion` drawn (in base coordinates,
        as the run's log).
    """
    if station is None:
        from wristdrake.station import station as stations

        station = stations.make_station(scenario)
    X_WB = base_pose_in_world(station)
    duration = scenario.duration if duration is None else float(duration)
    ideal = analysis.IdealMotion(
        scenario.command_segments(),
        np.array(scenario.initial_positions),
        arm=station.setup.kinematics,
    )
    times = np.linspace(0.0, duration, max(2, int(math.ceil(duration * 64)) + 1))
    tips = _in_world(X_WB, ideal.tip(times))
    meshcat.Delete(IDEAL_PATH)
    meshcat.SetLine(f"{IDEAL_PATH}/line", tips.T.copy(), 2.0, IDEAL_COLOR)
    dot_times = np.arange(0.0, duration + 1e-9, IDEAL_DOT_SPACING)
    for k, p in enumerate(_in_world(X_WB, ideal.tip(dot_times))):
        path = f"{IDEAL_PATH}/dots/{k:04d}"
        meshcat.SetObject(path, Sphere(DOT_RADIUS), IDEAL_COLOR)
        meshcat.SetTransform(path, _translation(p))
    meshcat.SetObject(IDEAL_TIP, Sphere(MARKER_RADIUS), IDEAL_COLOR)
    meshcat.SetTransform(IDEAL_TIP, _translation(tips[0]))
    return ideal


class TipOverlay:
    """Draws the actual probe tip's trail and marker (and the ideal marker) as a run goes.

    The trail is a dot per control step, orange in resolved-rate mode and blue
    while the coordinated wrist movement holds the hand (the dots then pile up
    in one place); their spacing shows the tip's speed.

    Not a system: the runner calls :meth:`update` after simulator steps (from a
    Simulator monitor, or between ``AdvanceTo`` calls). While Meshcat records,
    the markers' poses go into the animation too.

    Args:
        meshcat: a pydrake Meshcat.
        ideal: a :class:`wristdrake.analysis.metrics.IdealMotion` for the ideal marker, or None.
        period: draw at most once per this much simulated time (in seconds).
        max_points: the trail keeps this many latest dots.
        radius: of the dots (in metres).
        X_WB: the arm's base in the world (:func:`base_pose_in_world`): the tips
            given to :meth:`update` and the ideal motion are in base coordinates,
            and are drawn at X_WB p. None: the base is the world frame.
    """

    def __init__(
        self,
        meshcat,
        *,
        ideal=None,
        period=1.0 / 32.0,
        max_points=4096,
        radius=TRAIL_RADIUS,
        X_WB=None,
    ):
        if not period > 0:
            raise ValueError(f"period must be positive (s), got {period!r}")
        if not (isinstance(max_points, int) and max_points >= 1):
            raise ValueError(f"max_points must be a positive integer, got {max_points!r}")
        self._meshcat = meshcat
        self._ideal = ideal
        self._period = float(period)
        self._max_points = max_points
        self._radius = float(radius)
        self._X_WB = X_WB
        self._points = []
        self._count = 0
        self._last_t = -math.inf
        meshcat.SetObject(TIP, Sphere(MARKER_RADIUS), TIP_COLOR)

    @property
    def points(self):
        """The trail's points (N, 3) as drawn (world coordinates), oldest first (in metres)."""
        return np.array([p for _, p in self._points]).reshape(-1, 3)

    def clear(self):
        """Forget the trail (after a reset of the pose)."""
        self._points = []
        self._last_t = -math.inf
        self._meshcat.Delete(TIP_TRAIL)

    def update(self, t, p_tip, mode=None, *, force=False):
        """Add the tip ``p_tip`` (m, base coordinates) at time ``t`` (s); ``mode`` colours
        its dot."""
        if not force and t < self._last_t + self._period - 1e-9:
            return
        self._last_t = t
        p = _in_world(self._X_WB, p_tip)[0]
        path = f"{TIP_TRAIL}/{self._count:06d}"
        self._count += 1
        self._points.append((path, p.copy()))
        if len(self._points) > self._max_points:
            for old, _ in self._points[: len(self._points) - self._max_points]:
                self._meshcat.Delete(old)
            del self._points[: len(self._points) - self._max_points]
        self._meshcat.SetObject(path, Sphere(self._radius), _mode_color(mode))
        self._meshcat.SetTransform(path, _translation(p))
        self._meshcat.SetTransform(TIP, _translation(p), t)
        if self._ideal is not None:
            ideal = _in_world(self._X_WB, self._ideal.tip([t]))[0]
            self._meshcat.SetTransform(IDEAL_TIP, _translation(ideal), t)


def _mode_color(mode):
    return HELD_COLOR if mode == MODE_COORDINATED else TRAIL_COLOR


def record_trail(meshcat, t, tips, modes=None, *, X_WB=None):
    """Put the probe tip's trail into the recording, revealed as time goes on.

    Replaces the live trail by a dot per sample, hidden until its time (an
    animated ``visible`` property), so the replay slider shows the trail up to
    the time it is at.

    Args:
        meshcat: a pydrake Meshcat holding a recording (after ``StopRecording``).
        t: the sample times (N,) (in seconds).
        tips: the probe tip (N, 3) (in metres, base coordinates, as the log's).
        modes: the controller mode of each sample (colours the dots), or None.
        X_WB: the arm's base in the world (:func:`base_pose_in_world`); None: the
            base is the world frame.

    Returns:
        The number of dots drawn.
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    tips = _in_world(X_WB, tips)
    if len(t) != len(tips):
        raise ValueError(f"t has {len(t)} samples but tips has {len(tips)}")
    if modes is not None and len(modes) != len(t):
        raise ValueError(f"t has {len(t)} samples but modes has {len(modes)}")
    meshcat.Delete(TIP_TRAIL)
    animation = meshcat.get_mutable_recording()
    for k in range(len(t)):
        path = f"{TIP_TRAIL}/{k:06d}"
        mode = None if modes is None else int(modes[k])
        meshcat.SetObject(path, Sphere(TRAIL_RADIUS), _mode_color(mode))
        meshcat.SetTransform(path, _translation(tips[k]))
        if k > 0:
            animation.SetProperty(animation.frame(0.0), path, "visible", False)
        animation.SetProperty(animation.frame(t[k]), path, "visible", True)
    return len(t)


def write_html(meshcat, path):
    """Write ``meshcat.StaticHtml()`` (scene and recording, offline) to ``path``.

    The page is written under a temporary name and renamed when complete.

    Raises:
        ValueError (:class:`wristdrake.outputs.OutputError`): ``path`` is a folder,
            is under a regular file, or cannot be written (named in the message).
    """
    path = outputs.check_output_file(path, option="html")
    return outputs.write_text(path, meshcat.StaticHtml())


def simulate_with_meshcat(scenario, meshcat, *, html=None, realtime=None):
    """Run ``scenario`` shown in ``meshcat``; return its :class:`~wristdrake.simulation.RunLog`.

    The run is the one :func:`wristdrake.simulation.runner.simulate` does (same diagram
    plus a MeshcatVisualizer; the log is identical). It is recorded and the
    recording published, so a connected browser can replay it (controls,
    "Animations"); with ``html`` the replay is also written as a standalone page.

    Args:
        scenario: a :class:`wristdrake.scenarios.scenario.Scenario`.
        meshcat: a pydrake Meshcat.
        html: a file to write the replay page to, or None.
        realtime: target real-time rate (1.0 = wall-clock speed); None or 0 runs
            as fast as possible.

    Returns:
        The :class:`~wristdrake.simulation.runner.RunLog`.
    """
    if realtime is not None and not (math.isfinite(realtime) and realtime >= 0):
        raise ValueError(f"realtime must be a non-negative rate, got {realtime!r}")
    sim = simulation.make_simulation(scenario, meshcat)
    add_hand_axes(sim)
    meshcat.Delete(ROOT)
    meshcat.DeleteRecording()
    set_default_camera(meshcat)
    ideal = draw_ideal_path(meshcat, scenario, station=sim.station)
    X_WB = base_pose_in_world(sim.station)
    h = scenario.controller.period
    n = simulation.num_steps(scenario)
    overlay = TipOverlay(meshcat, ideal=ideal, period=h, X_WB=X_WB)
    tip_port = sim.diagram.GetSubsystemByName("station").GetOutputPort("tip_position")
    mode_port = sim.controller.GetOutputPort("mode")

    def monitor(root_context):
        t = root_context.get_time()
        if t <= n * h + 1e-9:
            tip = tip_port.Eval(tip_port.get_system().GetMyContextFromRoot(root_context))
            mode = mode_port.Eval(sim.controller.GetMyContextFromRoot(root_context))[0]
            overlay.update(t, tip, int(mode))
        return EventStatus.Succeeded()

    meshcat.StartRecording(frames_per_second=64.0, set_visualizations_while_recording=True)
    log = simulation.simulate(scenario, sim=sim, monitor=monitor, realtime=realtime)
    meshcat.StopRecording()
    record_trail(meshcat, log.t, log.tip, log.mode, X_WB=X_WB)
    # Aimed at this run's arm (a user's model is anywhere, of any size), not the paper's.
    set_default_camera(
        meshcat, target=X_WB @ np.asarray(log.tip[0]), scale=log.kinematics.lengths.length_scale
    )
    meshcat.PublishRecording()
    if html is not None:
        write_html(meshcat, html)
    return log
