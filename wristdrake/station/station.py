"""The arm's side of the diagram: a station, as Drake users know it from MakeHardwareStation.

:func:`make_station` builds, from a scenario, a Diagram with exported, named ports:

- input ``joint_rates`` (6, rad/s): from any rate controller;
- output ``joint_positions`` (6, rad): the arm's actual angles;
- output ``desired_positions`` (6, rad): the integrated rates (for the kinematic
  station the same as ``joint_positions``);
- output ``tip_position`` (3, m): the tracked tip in the arm's base frame;
- output ``hand_pose`` (RigidTransform): the hand frame in the arm's base frame;
- output ``joint_torques`` (6, N m; dynamic station only): the actuation applied.

The controller, the command source, the loggers and Meshcat (besides the visualizer,
added when a Meshcat is passed) are the caller's: :func:`wristdrake.simulation.make_simulation`
is a thin layer on top. :func:`resolve_arm` resolves a scenario's arm, limits and
controller configuration as a pure function, outside any diagram.

``plant: {type: kinematic}`` (default): the paper's kinematic simulation. The
:class:`~wristdrake.station.integrator.JointRateIntegrator` (AB2 or Euler, hard stops)
holds the arm's angles; the MultibodyPlant only supplies the geometry (it is not a
system of the diagram, so nothing in the diagram holds a stale pose); the tip and the
hand pose come from the arm's closed-form kinematics, checked against the plant.

``plant: {type: dynamic}``: a discrete MultibodyPlant (``time_step``, default 1 ms)
with the model's inertias (or, with ``plant.inertia: from_geometry``, masses computed
from the massless links' geometry) and gravity, each of the six joints driven by a
PD-controlled actuator (the model's own or one added here; Drake's ``JointActuator``
gains and the plant's desired-state input) within its effort limit
(``plant.effort_limits``, else the model's, else the URDF's ``<limit effort>``), and a
feed-forward of the plant's gravity torques; the arm's links do not collide with each
other. The servo follows the integrated rates: desired position
q_d(t) = q_int + v (t - t_k) (q_int the integrator's angles for the nearest control
time t_k, so q_d is continuous between updates) and desired velocity v. The
plant's own joint limits act too.
"""

import dataclasses
import math
from pathlib import Path

import numpy as np
from pydrake.geometry import SceneGraph
from pydrake.math import RigidTransform
from pydrake.multibody.plant import (
    AddMultibodyPlantSceneGraph,
    DiscreteContactApproximation,
    MultibodyPlant,
)
from pydrake.multibody.tree import PdControllerGains
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import PassThrough
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from wristdrake.arms import fit
from wristdrake.arms import model as arm
from wristdrake.scenarios import scenario as scen
from wristdrake.station.integrator import JointRateIntegrator

# Default servo: natural frequency (rad/s) and damping ratio of each joint's PD loop
# on the arm's own inertia at the initial pose (the mass matrix diagonal).
SERVO_FREQUENCY = 60.0
SERVO_DAMPING = 1.0
# Smallest joint inertia (kg m^2) the default gains assume.
MIN_JOINT_INERTIA = 1e-3


@dataclasses.dataclass(frozen=True)
class ArmSetup:
    """What a scenario's arm resolves to, outside any diagram (:func:`resolve_arm`).

    Attributes:
        kinematics: the :class:`wristdrake.arms.kinematics.ArmKinematics` fitted from the model.
        joint_names: the six joints, base to hand.
        config: the :class:`wristdrake.control.controller.ControllerConfig` of the scenario,
            with the limits in force (the model's with the scenario's overrides).
        lower, upper: those joint position limits (rad), read from ``config``.
        rate_limits: those joint rate limits (rad/s), read from ``config``.
    """

    kinematics: object
    joint_names: tuple
    config: object

    @property
    def lower(self):
        return np.array(self.config.position_lower)

    @property
    def upper(self):
        return np.array(self.config.position_upper)

    @property
    def rate_limits(self):
        return np.array(self.config.rate_limits)


def model_key(scenario):
    """What of ``scenario`` its parsed model depends on (model, packages, model_args, arm):
    two scenarios with equal keys share one :class:`ArmModel`."""
    return repr((scenario.model, scenario.packages, scenario.model_args, scenario.arm))


@dataclasses.dataclass(frozen=True)
class ArmModel:
    """A scenario's model parsed once, from which each scenario that shares it is resolved.

    Made by :meth:`load` (a new finalized plant, gravity off) or by a station from its own
    plant; :meth:`resolve` then gives the :class:`ArmSetup` (limits, controller
    configuration) of any scenario with the same :func:`model_key`, without parsing again.

    Attributes:
        plant: the finalized MultibodyPlant that holds the arm.
        handles: :class:`wristdrake.arms.model.ArmHandles`.
        kinematics: the :class:`wristdrake.arms.kinematics.ArmKinematics` fitted from it.
        key: the :func:`model_key` of the scenario it was parsed for.
    """

    plant: object
    handles: arm.ArmHandles
    kinematics: object
    key: str

    @classmethod
    def load(cls, scenario):
        """Parse ``scenario``'s model into a new finalized plant (gravity off) and fit the arm.

        Raises:
            ScenarioError: the model does not load or fit (named in the message).
        """
        scen.check_is_scenario(scenario, "ArmModel.load")
        plant = MultibodyPlant(0.0)
        handles, kin = _add_scenario_arm(plant, scenario)
        return cls(plant, handles, kin, model_key(scenario))

    def resolve(self, scenario, *, check_initial=True):
        """The :class:`ArmSetup` of ``scenario`` (whose model this is): the model's limits
        with the scenario's overrides, and its controller configuration (built once).

        With ``check_initial`` False the initial positions are not checked against the
        limits (to choose them from the limits).

        Raises:
            ScenarioError: not a Scenario (what was passed named), a scenario of another
                model, or limits that do not fit (named).
        """
        scen.check_is_scenario(scenario, "ArmModel.resolve")
        if model_key(scenario) != self.key:
            raise scen.ScenarioError(
                "the scenario's model, packages, model_args or arm differ from the parsed "
                "model's; load an ArmModel for it (ArmModel.load)"
            )
        return _resolve_limits(
            self.plant, self.handles, self.kinematics, scenario, check_initial=check_initial
        )

    def actuators(self):
        """The six joints' actuators, in chain order (a dynamic station's plant)."""
        by_joint = {}
        for i in self.plant.GetJointActuatorIndices():
            a = self.plant.get_joint_actuator(i)
            if a.joint().model_instance() == self.handles.model_instance:
                by_joint[a.joint().index()] = a
        return [by_joint[j.index()] for j in self.handles.joints]

    def servo_gains(self, scenario):
        """kp, kd (six each): ``scenario``'s, else from the mass matrix of the plant at its
        start pose (the link inertias and the actuators' reflected rotor inertias)."""
        scen.check_is_scenario(scenario, "ArmModel.servo_gains")
        return _servo_gains(scenario, self.plant, self.handles)

    def set_servo_gains(self, scenario):
        """Set the actuators' PD gains (the plant's default parameters) to
        :meth:`servo_gains` of ``scenario``, as a fresh build of it sets them."""
        for a, p, d in zip(self.actuators(), *self.servo_gains(scenario)):
            a.set_controller_gains(PdControllerGains(p=p, d=d))


def resolve_arm(scenario, *, check_initial=True):
    """The arm, limits and controller configuration of ``scenario`` (no diagram is built):
    ``ArmModel.load(scenario).resolve(scenario)``; to resolve several scenarios of one
    model, load the :class:`ArmModel` once and call its :meth:`~ArmModel.resolve`.

    Raises:
        ScenarioError: the model or the limits do not fit (named in the message).
    """
    return ArmModel.load(scenario).resolve(scenario, check_initial=check_initial)


def load_arm(scenario):
    """The scenario's model in a new finalized plant (gravity off), its arm found and fitted.

    The same loading as every run (:func:`make_station`, :func:`resolve_arm`), for
    callers that read the plant itself (:mod:`wristdrake.station.arm_report`).

    Returns:
        (plant, :class:`wristdrake.arms.model.ArmHandles`,
        :class:`wristdrake.arms.kinematics.ArmKinematics`).

    Raises:
        ScenarioError: the model does not load or fit (named in the message).
    """
    model = ArmModel.load(scenario)
    return model.plant, model.handles, model.kinematics


def _add_scenario_arm(plant, scenario, *, gravity=False, before_finalize=None):
    """Parse the scenario's model into ``plant``, finalize, fit the arm.

    Returns:
        (:class:`wristdrake.arms.ArmHandles`, :class:`wristdrake.arms.ArmKinematics`).
    """
    try:
        handles = arm.add_arm(
            plant,
            url=scenario.model,
            spec=scenario.arm.spec(),
            packages=tuple(scenario.packages),
            model_args=dict(scenario.model_args),
        )
        if not gravity:
            plant.mutable_gravity_field().set_gravity_vector(np.zeros(3))
        if before_finalize is not None:
            before_finalize(handles)
        plant.Finalize()
        kin = fit.fit_arm_kinematics(plant, handles)
    except ValueError as e:
        raise scen.ScenarioError(f"model: {e}") from None
    return handles, kin


def _resolve_limits(plant, handles, kin, scenario, *, check_initial=True):
    """The :class:`ArmSetup`: the model's limits with the scenario's overrides."""
    model_lower, model_upper, model_rates = arm.joint_limits(plant, handles)
    lower, upper = scen.apply_limit_overrides(scenario, model_lower, model_upper)
    lower, upper = np.array(lower), np.array(upper)
    for i, j in enumerate(handles.joints):
        if not (math.isfinite(lower[i]) and math.isfinite(upper[i])):
            raise scen.ScenarioError(
                f"model: joint {i + 1} ({j.name()}) has no finite position limits; give "
                f"them in position_limits_deg"
            )
        if scenario.controller.rate_limits is None and not (
            math.isfinite(model_rates[i]) and model_rates[i] > 0
        ):
            raise scen.ScenarioError(
                f"model: joint {i + 1} ({j.name()}) has no velocity limit "
                f"({float(model_rates[i])!r} rad/s); give controller.rate_limits"
            )
    config = scen.controller_config(
        scenario, lower=lower, upper=upper, rate_limits=model_rates, arm=kin
    )
    q0 = np.array(scenario.initial_positions)
    for i, j in enumerate(handles.joints):
        if check_initial and not lower[i] - 1e-12 <= q0[i] <= upper[i] + 1e-12:
            raise scen.ScenarioError(
                f"initial_positions_deg[{i}] = {scenario.initial_positions_deg[i]!r} deg is "
                f"outside the limits [{math.degrees(lower[i]):g}, {math.degrees(upper[i]):g}] "
                f"deg of joint {i + 1} ({j.name()})"
            )
    return ArmSetup(
        kinematics=kin,
        joint_names=tuple(j.name() for j in handles.joints),
        config=config,
    )


class ArmPoses(LeafSystem):
    """The tracked tip and the hand pose of the arm from its joint angles (closed form).

    .. pydrake_system::

        name: ArmPoses
        input_ports:
        - joint_positions
        output_ports:
        - tip_position
        - hand_pose

    Args:
        kinematics: the arm's :class:`wristdrake.arms.kinematics.ArmKinematics`.
    """

    def __init__(self, kinematics):
        super().__init__()
        self._kin = kinematics
        self._q_input = self.DeclareVectorInputPort("joint_positions", 6)
        self.DeclareVectorOutputPort("tip_position", 3, self._calc_tip)
        self.DeclareAbstractOutputPort(
            "hand_pose", lambda: _abstract(RigidTransform()), self._calc_pose
        )

    def _calc_tip(self, context, output):
        output.SetFromVector(self._kin.tip_position(self._q_input.Eval(context)))

    def _calc_pose(self, context, output):
        R, p = self._kin.hand_pose(self._q_input.Eval(context))
        from pydrake.math import RotationMatrix

        output.set_value(RigidTransform(RotationMatrix(R), p))


def _abstract(value):
    from pydrake.common.value import AbstractValue

    return AbstractValue.Make(value)


class ServoSetpoint(LeafSystem):
    """The servo's desired state [q_d; v] from the integrated angles and the rates.

    .. pydrake_system::

        name: ServoSetpoint
        input_ports:
        - integrated_positions
        - joint_rates
        output_ports:
        - desired_state

    q_d(t) = q_int + v (t - t_k): q_int is q_k, the integrator's angles after its k-th
    update (its updates are at offset + j period, offset = period / 2), and t_k = k
    period the middle of the interval it shows them in, so q_d passes through q_k at
    t_k and moves at the commanded rate in between. An update at the very time of a
    plant step is not yet seen by that step (Drake's simultaneous updates read the
    state before them), so k counts the updates strictly before t, at the times Drake
    computes for them: a plant step that divides half the period (1/64 s, 1/128 s)
    sees q_d continuous at the update times too (``round(t / period)``, which rounds
    the halves to even, made q_d jump back by v period every other update).
    """

    def __init__(self, period, offset=None):
        super().__init__()
        self._period = float(period)
        self._offset = self._period / 2.0 if offset is None else float(offset)
        self._q_input = self.DeclareVectorInputPort("integrated_positions", 6)
        self._v_input = self.DeclareVectorInputPort("joint_rates", 6)
        self.DeclareVectorOutputPort("desired_state", 12, self._calc)

    def updates_before(self, t):
        """How many of the integrator's updates (at offset + j period, j >= 0, in
        floating point as Drake computes them) lie strictly before ``t``."""
        h, offset = self._period, self._offset
        j = math.floor((t - offset) / h)  # about the last j at or before t
        while offset + (j + 1) * h < t:
            j += 1
        while j >= 0 and not offset + j * h < t:
            j -= 1
        return max(j + 1, 0)

    def _calc(self, context, output):
        t = context.get_time()
        t_k = self.updates_before(t) * self._period
        v = self._v_input.Eval(context)
        q = self._q_input.Eval(context) + v * (t - t_k)
        output.SetFromVector(np.concatenate([q, v]))


class GravityFeedForward(LeafSystem):
    """Actuation that cancels gravity at the measured angles: u = -tau_g(q).

    .. pydrake_system::

        name: GravityFeedForward
        input_ports:
        - state
        output_ports:
        - actuation
    """

    def __init__(self, plant, handles, actuators):
        super().__init__()
        self._plant = plant
        self._context = plant.CreateDefaultContext()
        self._v_index = [a.joint().velocity_start() for a in actuators]
        self._nq = plant.num_positions()
        self._state_input = self.DeclareVectorInputPort("state", plant.num_multibody_states())
        self.DeclareVectorOutputPort("actuation", len(actuators), self._calc)

    def _calc(self, context, output):
        x = self._state_input.Eval(context)
        self._plant.SetPositions(self._context, x[: self._nq])
        tau_g = self._plant.CalcGravityGeneralizedForces(self._context)
        output.SetFromVector(-tau_g[self._v_index])


@dataclasses.dataclass(frozen=True)
class Station:
    """A built station and handles to its parts (frozen: one copy of each, the limits in
    :attr:`setup` only).

    Attributes:
        diagram: the station Diagram (named ``station``, ports in the module docstring).
        plant: the arm's MultibodyPlant (in the diagram only for the dynamic station).
        arm: :class:`wristdrake.arms.model.ArmHandles`.
        scene_graph: the SceneGraph in the station.
        integrator: the :class:`~wristdrake.station.integrator.JointRateIntegrator`.
        setup: :class:`ArmSetup` (kinematics, limits, controller configuration) as built.
        model: the :class:`ArmModel` of ``plant`` (resolves a scenario of the same model).
        initial_positions: the start (rad, clipped to the limits) a context starts from.
        dynamic: True for ``plant: {type: dynamic}``.
        visualizer: the MeshcatVisualizer, when a Meshcat was passed.
        effort_limits: the actuators' effort limits (N m; dynamic only, read from the plant).
        kp, kd: the servo gains in force (dynamic only, read from the plant's actuators).
    """

    diagram: object
    plant: object
    arm: arm.ArmHandles
    scene_graph: object
    integrator: JointRateIntegrator
    setup: ArmSetup
    model: ArmModel
    initial_positions: np.ndarray
    dynamic: bool = False
    visualizer: object = None

    @property
    def effort_limits(self):
        if not self.dynamic:
            return None
        return np.array([a.effort_limit() for a in self.model.actuators()])

    @property
    def kp(self):
        if not self.dynamic:
            return None
        return np.array([a.get_controller_gains().p for a in self.model.actuators()])

    @property
    def kd(self):
        if not self.dynamic:
            return None
        return np.array([a.get_controller_gains().d for a in self.model.actuators()])


def make_station(scenario, meshcat=None):
    """The station of ``scenario`` (kinematic or dynamic, by ``scenario.plant.type``).

    The scenario is checked here (:func:`wristdrake.scenarios.scenario.check_scenario`)
    and resolved once (:meth:`ArmModel.resolve`).

    Args:
        scenario: a :class:`wristdrake.scenarios.scenario.Scenario`.
        meshcat: a pydrake Meshcat; when given, a MeshcatVisualizer of the station's
            SceneGraph is added (the model's own geometry).

    Returns:
        :class:`Station`.

    Raises:
        ScenarioError: the scenario, the model or its limits do not fit (named in the
            message); for the dynamic station also a model without masses or without
            effort limits, or servo gains that do not fit.
    """
    scen.check_is_scenario(scenario, "make_station")
    scen.check_scenario(scenario)
    builder = DiagramBuilder()
    if scenario.plant.type == "dynamic":
        parts = _build_dynamic(builder, scenario)
    else:
        parts = _build_kinematic(builder, scenario)
    visualizer = None
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer

        visualizer = MeshcatVisualizer.AddToBuilder(builder, parts["scene_graph"], meshcat)
    diagram = builder.Build()
    diagram.set_name("station")
    setup = parts["setup"]
    return Station(
        diagram=diagram,
        initial_positions=np.clip(np.array(scenario.initial_positions), setup.lower, setup.upper),
        dynamic=scenario.plant.type == "dynamic",
        visualizer=visualizer,
        **parts,
    )


def _integrator(builder, scenario, setup):
    q0 = np.clip(np.array(scenario.initial_positions), setup.lower, setup.upper)
    return builder.AddNamedSystem(
        "integrator",
        JointRateIntegrator(
            period=scenario.controller.period,
            scheme=scenario.integrator,
            lower=setup.lower,
            upper=setup.upper,
            initial_positions=q0,
        ),
    )


def _build_kinematic(builder, scenario):
    scene_graph = builder.AddNamedSystem("scene_graph", SceneGraph())
    plant = MultibodyPlant(0.0)  # geometry and kinematics only: not a system here
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    handles, kin = _add_scenario_arm(plant, scenario)
    model = ArmModel(plant, handles, kin, model_key(scenario))
    setup = model.resolve(scenario)
    integrator = _integrator(builder, scenario, setup)
    builder.ExportInput(integrator.get_input_port(), "joint_rates")
    q_port = integrator.get_output_port()
    to_pose = builder.AddNamedSystem("to_pose", MultibodyPositionToGeometryPose(plant))
    builder.Connect(_to_plant_order(builder, handles, q_port), to_pose.get_input_port())
    builder.Connect(
        to_pose.get_output_port(), scene_graph.get_source_pose_port(plant.get_source_id())
    )
    poses = builder.AddNamedSystem("probe_tip", ArmPoses(kin))
    builder.Connect(q_port, poses.get_input_port())
    builder.ExportOutput(q_port, "joint_positions")
    builder.ExportOutput(q_port, "desired_positions")
    builder.ExportOutput(poses.GetOutputPort("tip_position"), "tip_position")
    builder.ExportOutput(poses.GetOutputPort("hand_pose"), "hand_pose")
    # The station holds the plant: it outlives the diagram that references it.
    return dict(
        plant=plant,
        arm=handles,
        scene_graph=scene_graph,
        integrator=integrator,
        setup=setup,
        model=model,
    )


def _to_plant_order(builder, handles, port):
    """``port`` (arm angles, chain order) in the plant's position order."""
    starts = [j.position_start() for j in handles.joints]
    if starts == list(range(6)):
        return port
    from pydrake.systems.primitives import MatrixGain

    order = np.zeros((6, 6))
    for i, k in enumerate(starts):
        order[k, i] = 1.0
    reorder = builder.AddNamedSystem("to_plant_order", MatrixGain(order))
    builder.Connect(port, reorder.get_input_port())
    return reorder.get_output_port()


def _build_dynamic(builder, scenario):
    ps = scenario.plant
    h = scenario.controller.period
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=ps.time_step)
    plant.set_name("plant")
    scene_graph.set_name("scene_graph")
    plant.set_discrete_contact_approximation(DiscreteContactApproximation.kSap)

    def servos(handles):
        lower, upper = scen.apply_limit_overrides(scenario, *arm.joint_limits(plant, handles)[:2])
        for i, j in enumerate(handles.joints):
            j.set_position_limits([lower[i]], [upper[i]])
        if ps.inertia == "from_geometry":
            _inertia_from_geometry(plant, scene_graph, handles, ps.density)
        for a in _add_arm_actuators(plant, handles, ps.effort_limits):
            # PD-controlled from the start (the desired-state port needs it at
            # Finalize); the gains are set below, from the finalized plant.
            a.set_controller_gains(PdControllerGains(p=1.0, d=1.0))

    handles, kin = _add_scenario_arm(plant, scenario, gravity=True, before_finalize=servos)
    _exclude_self_collisions(plant, scene_graph, handles)
    model = ArmModel(plant, handles, kin, model_key(scenario))
    setup = model.resolve(scenario)
    actuators = model.actuators()
    model.set_servo_gains(scenario)
    integrator = _integrator(builder, scenario, setup)
    rates_in = builder.AddNamedSystem("rates", PassThrough(6))
    builder.ExportInput(rates_in.get_input_port(), "joint_rates")
    builder.Connect(rates_in.get_output_port(), integrator.get_input_port())
    setpoint = builder.AddNamedSystem("servo_setpoint", ServoSetpoint(h))
    builder.Connect(integrator.get_output_port(), setpoint.GetInputPort("integrated_positions"))
    builder.Connect(rates_in.get_output_port(), setpoint.GetInputPort("joint_rates"))
    builder.Connect(
        setpoint.get_output_port(), plant.get_desired_state_input_port(handles.model_instance)
    )
    gravity = builder.AddNamedSystem(
        "gravity_feed_forward", GravityFeedForward(plant, handles, actuators)
    )
    builder.Connect(plant.get_state_output_port(), gravity.get_input_port())
    builder.Connect(
        gravity.get_output_port(), plant.get_actuation_input_port(handles.model_instance)
    )
    selector = _selector(builder, plant, handles)
    poses = builder.AddNamedSystem("probe_tip", ArmPoses(kin))
    builder.Connect(selector, poses.get_input_port())
    builder.ExportOutput(selector, "joint_positions")
    builder.ExportOutput(integrator.get_output_port(), "desired_positions")
    builder.ExportOutput(poses.GetOutputPort("tip_position"), "tip_position")
    builder.ExportOutput(poses.GetOutputPort("hand_pose"), "hand_pose")
    builder.ExportOutput(
        plant.get_net_actuation_output_port(handles.model_instance), "joint_torques"
    )
    return dict(
        plant=plant,
        arm=handles,
        scene_graph=scene_graph,
        integrator=integrator,
        setup=setup,
        model=model,
    )


def _exclude_self_collisions(plant, scene_graph, handles):
    """The arm's links do not collide with each other (Drake filters only adjacent
    links; published collision meshes of the wrist links overlap at the wrist)."""
    from pydrake.geometry import CollisionFilterDeclaration

    bodies = [plant.get_body(b) for b in plant.GetBodyIndices(handles.model_instance)]
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeWithin(plant.CollectRegisteredGeometries(bodies))
    )


def _selector(builder, plant, handles):
    """The arm's six angles (chain order) from the plant's state output."""
    from pydrake.systems.primitives import MatrixGain

    S = np.zeros((6, plant.num_multibody_states()))
    for i, j in enumerate(handles.joints):
        S[i, j.position_start()] = 1.0
    gain = builder.AddNamedSystem("joint_selector", MatrixGain(S))
    builder.Connect(plant.get_state_output_port(), gain.get_input_port())
    return gain.get_output_port()


def _add_arm_actuators(plant, handles, effort_limits=None):
    """An actuator on each of the six joints (before Finalize), in chain order: the
    model's own where it has one (a ``<transmission>``, SDFormat ``<effort>``), else a
    new one. Effort limits: ``effort_limits`` (plant.effort_limits, N m) when given,
    else the model's (:attr:`wristdrake.arms.model.ArmHandles.effort_limits`).

    Raises:
        ValueError: a joint with no effort limit anywhere (named, with the field).
    """
    by_joint = {}
    for i in plant.GetJointActuatorIndices():
        a = plant.get_joint_actuator(i)
        if a.joint().model_instance() == handles.model_instance:
            by_joint[a.joint().index()] = a
    model = handles.effort_limits or (None,) * 6
    out = []
    for i, j in enumerate(handles.joints):
        limit = effort_limits[i] if effort_limits is not None else model[i]
        if limit is None:
            raise ValueError(
                f"joint {j.name()!r} has no effort limit (no actuator and no positive "
                f"<limit effort> in the model); give plant.effort_limits (N m, six)"
            )
        a = by_joint.get(j.index())
        if a is None:
            name = f"{j.name()}_actuator"
            while plant.HasJointActuatorNamed(name, handles.model_instance):
                name += "_"
            a = plant.AddJointActuator(name, j, float(limit))
        else:
            a.set_effort_limit(float(limit))
        out.append(a)
    return out


def _inertia_from_geometry(plant, scene_graph, handles, density):
    """Mass properties of each massless link of the arm's model from its collision
    geometry (else its visual geometry) at ``density`` (kg/m^3), before Finalize.

    The mass is added as a body welded to the link (Drake keeps a body's inertia
    fixed once added), so the plant's default parameters carry it. Primitives use
    Drake's ``CalcSpatialInertia``; meshes are read with trimesh (closed meshes as
    they are, open ones by their convex hull). Says what it did in one
    :class:`~wristdrake.arms.model.ModelNote`.
    """
    from pydrake.multibody.tree import SpatialInertia

    inspector = scene_graph.model_inspector()
    done, bare = [], []
    for b in plant.GetBodyIndices(handles.model_instance):
        body = plant.get_body(b)
        if body.default_mass() > 0:
            continue
        ids, source = plant.GetCollisionGeometriesForBody(body), "collision"
        if not ids:
            ids, source = plant.GetVisualGeometriesForBody(body), "visual"
        if not ids:
            bare.append(body.name())
            continue
        M = SpatialInertia.Zero()
        hulls = 0
        for g in ids:
            M_GGo_G, hull = shape_spatial_inertia(inspector.GetShape(g), density)
            hulls += hull
            X_BG = inspector.GetPoseInFrame(g)
            M += M_GGo_G.ReExpress(X_BG.rotation()).Shift(-X_BG.translation())
        if not M.get_mass() > 0:
            bare.append(body.name())
            continue
        extra = plant.AddRigidBody(f"{body.name()}_inertia_from_geometry", body.model_instance(), M)
        plant.WeldFrames(body.body_frame(), extra.body_frame(), RigidTransform())
        how = source + (", convex hull of an open mesh" if hulls else "")
        done.append(f"{body.name()} {M.get_mass():.3g} kg ({how})")
    without = f"; no geometry: {', '.join(bare)}" if bare else ""
    arm.note(
        f"plant.inertia from_geometry at {density:g} kg/m^3: "
        f"{', '.join(done) or 'no massless link with geometry'}{without}"
    )


def shape_spatial_inertia(shape, density):
    """(M_GGo_G, convex_hull_used): the spatial inertia of a solid ``shape`` of
    ``density`` (kg/m^3) about its frame's origin, in its frame.

    Meshes (Mesh, Convex) are read with trimesh (extra ``meshes``): a closed mesh
    as it is, an open one by its convex hull (``convex_hull_used``); other shapes
    by Drake's ``CalcSpatialInertia``.
    """
    from pydrake.geometry import Convex, Mesh
    from pydrake.multibody.tree import CalcSpatialInertia, RotationalInertia, SpatialInertia

    if not isinstance(shape, (Mesh, Convex)):
        return CalcSpatialInertia(shape, density), False
    try:
        import trimesh
    except ImportError:
        raise ValueError(
            "plant.inertia: from_geometry needs trimesh for meshes: install the extra "
            "'meshes' (pip install 'wristdrake[meshes]')"
        ) from None
    path = shape.source().path() if shape.source().is_path() else None
    if path is None:
        raise ValueError("plant.inertia: from_geometry cannot read an in-memory mesh")
    try:
        mesh = trimesh.load(str(path), force="mesh")
    except Exception as e:
        raise ValueError(
            f"plant.inertia: from_geometry cannot read mesh {str(path)!r}: {e}"
        ) from None
    # COLLADA lengths are in <unit meter="..."/> (ROS applies it; trimesh only records it).
    unit = _collada_unit(path) if str(path).lower().endswith(".dae") else 1.0
    mesh.apply_transform(np.diag([unit * x for x in shape.scale3()] + [1.0]))
    hull = isinstance(shape, Convex) or not mesh.is_volume
    if hull:
        mesh = _convex_hull(trimesh, mesh, path)
    mesh.density = float(density)
    I_cm = np.asarray(mesh.moment_inertia, dtype=float)  # about the centre of mass
    return (
        SpatialInertia.MakeFromCentralInertia(
            float(mesh.mass),
            np.asarray(mesh.center_mass, dtype=float),
            RotationalInertia(
                I_cm[0, 0], I_cm[1, 1], I_cm[2, 2], I_cm[0, 1], I_cm[0, 2], I_cm[1, 2]
            ),
        ),
        hull and not isinstance(shape, Convex),
    )


def _convex_hull(trimesh, mesh, path):
    """The convex hull of ``mesh`` as a closed trimesh, its faces turned outward
    (scipy's qhull; a ValueError naming ``path`` for a flat mesh or without scipy)."""
    try:
        from scipy.spatial import ConvexHull, QhullError
    except ImportError:
        raise ValueError(
            f"plant.inertia: from_geometry needs scipy for the convex hull of the open mesh "
            f"{str(path)!r}: install the extra 'meshes' (pip install 'wristdrake[meshes]')"
        ) from None
    points = np.asarray(mesh.vertices, dtype=float)
    try:
        hull = ConvexHull(points)
    except (QhullError, ValueError):
        raise ValueError(
            f"plant.inertia: from_geometry: mesh {str(path)!r} encloses no volume (flat or "
            f"fewer than four points); give its link an <inertial>"
        ) from None
    centre = points[hull.vertices].mean(axis=0)
    faces = np.array(hull.simplices)
    a, b, c = (points[faces[:, i]] for i in range(3))
    inward = np.einsum("ij,ij->i", np.cross(b - a, c - a), a - centre) < 0
    faces[inward] = faces[inward][:, ::-1]
    return trimesh.Trimesh(vertices=points, faces=faces, process=False)


def _collada_unit(path):
    """The metres per unit of a COLLADA file (its ``<asset><unit meter>``; 1 if none)."""
    import re

    head = Path(path).read_text(errors="replace")[:20000]
    m = re.search(r"<unit\b[^>]*\bmeter\s*=\s*[\"']([^\"']+)[\"']", head)
    try:
        unit = float(m.group(1)) if m else 1.0
    except ValueError:
        unit = 1.0
    return unit if math.isfinite(unit) and unit > 0 else 1.0


def _check_masses(plant, handles, from_geometry=False):
    """A ScenarioError naming a link the arm moves that carries no mass (``from_geometry``:
    plant.inertia from_geometry was given, so the link had no geometry either)."""
    link_of = arm.body_links(plant)
    context = plant.CreateDefaultContext()
    mass = {}
    for b in plant.GetBodyIndices(handles.model_instance):
        mass[link_of(b)] = mass.get(link_of(b), 0.0) + plant.get_body(b).get_mass(context)
    for j in handles.joints:
        body = j.child_body()
        if not mass.get(link_of(body.index()), 0.0) > 0 and from_geometry:
            raise scen.ScenarioError(
                f"model: link {body.name()!r} has no mass and no geometry for "
                f"plant.inertia: from_geometry to compute it from; give it an <inertial>, "
                f"or a collision or visual shape, in the model"
            )
        if not mass.get(link_of(body.index()), 0.0) > 0:
            raise scen.ScenarioError(
                f"model: link {body.name()!r} has no mass; plant: dynamic needs the model's "
                f"inertias, or plant: {{inertia: from_geometry, density: KG_PER_M3}} to "
                f"compute them from its meshes"
            )


def _servo_gains(scenario, plant, handles):
    """kp, kd (six each): the scenario's, else from the mass matrix of the finalized
    ``plant`` at the start pose (the link inertias and the actuators' reflected rotor
    inertias)."""
    ps = scenario.plant
    _check_masses(plant, handles, from_geometry=ps.inertia == "from_geometry")
    context = plant.CreateDefaultContext()
    plant.SetPositions(
        context, arm.arm_positions_to_plant(plant, handles, np.array(scenario.initial_positions))
    )
    M = plant.CalcMassMatrix(context)
    v = [j.velocity_start() for j in handles.joints]
    inertia = np.maximum(np.diag(M)[v], MIN_JOINT_INERTIA)
    kp = ps.kp if ps.kp is not None else list(inertia * SERVO_FREQUENCY**2)
    kd = ps.kd if ps.kd is not None else list(inertia * 2.0 * SERVO_DAMPING * SERVO_FREQUENCY)
    return [float(x) for x in kp], [float(x) for x in kd]


def set_initial_state(station, root_context, positions=None):
    """Put the dynamic plant at rest at ``positions`` (rad, model convention; default the
    station's :attr:`Station.initial_positions`) in the diagram context ``root_context``
    (the kinematic station starts there by construction)."""
    if not station.dynamic:
        return
    q0 = station.initial_positions if positions is None else positions
    plant_context = station.plant.GetMyMutableContextFromRoot(root_context)
    station.plant.SetPositions(
        plant_context, arm.arm_positions_to_plant(station.plant, station.arm, q0)
    )


def reset_state(station, root_context, positions=None):
    """Put the whole station back at the scenario's start in ``root_context`` (a
    context of a diagram that holds ``station.diagram``, or of the station itself),
    time kept: every state and parameter of the station as in its default context
    (the integrator's angles and history, the dynamic plant's state and sampled
    outputs, ...), then :func:`set_initial_state` (at ``positions`` when given). Its pose
    and its ``joint_positions`` output are then those of a fresh build's context."""
    context = station.diagram.GetMyMutableContextFromRoot(root_context)
    context.SetStateAndParametersFrom(station.diagram.CreateDefaultContext())
    set_initial_state(station, root_context, positions)
