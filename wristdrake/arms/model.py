"""The paper's arm as a Drake model: parser set-up, loading, limits, plant kinematics.

The model is ``package://wristdrake/arm.sdf`` (the ``models/`` folder, installed
as ``wristdrake.models``). Joints are named ``joint1`` ... ``joint6``, the hand
body is ``link6`` (frame H) and the probe tip is the frame ``probe_tip``.
"""

import dataclasses
import math
import warnings
import xml.etree.ElementTree as ET

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable

from wristdrake.arms import kinematics as kin
from wristdrake.arms import model_files
from wristdrake.arms.model_files import models_dir

ARM_URL = "package://wristdrake/arm.sdf"
JOINT_NAMES = tuple(f"joint{i}" for i in range(1, 7))
BASE_BODY = "base"
HAND_BODY = "link6"
PROBE_FRAME = "probe_tip"


class ModelNote(UserWarning):
    """What the library made of a model that the user should know (a joint held,
    masses computed): one line, issued once; the commands print it as
    ``wristdrake: note: ...``."""


def note(text):
    """Issue ``text`` as a :class:`ModelNote` (shown once per distinct text)."""
    warnings.warn(text, ModelNote, stacklevel=2)


def configure_parser(parser):
    """Let ``parser`` resolve ``package://wristdrake/...`` URIs."""
    package_xml = models_dir() / "package.xml"
    if not parser.package_map().Contains("wristdrake"):
        parser.package_map().AddPackageXml(str(package_xml))
    return parser


@dataclasses.dataclass(frozen=True)
class ArmSpec:
    """Which parts of a model are the arm (every field optional).

    Attributes:
        joints: the six joint names from base to hand (default: the model's six
            revolute joints, ordered along the chain).
        base_frame: the frame the arm stands on (default: the parent body of the
            first joint).
        hand_frame: the frame whose twist is commanded (default: the child body
            of joint 6).
        tip_offset: the tracked tip in hand-frame coordinates (m; default: the
            model's frame ``probe_tip`` if it has one, else the hand origin).
    """

    joints: tuple = None
    base_frame: str = None
    hand_frame: str = None
    tip_offset: tuple = None


@dataclasses.dataclass(frozen=True)
class ArmHandles:
    """The arm's parts in a plant (from :func:`add_arm` or :func:`find_arm`).

    Attributes:
        model_instance: the arm's model instance.
        joints: the six revolute joints, in order from base to hand.
        hand_frame: H, the frame whose twist is commanded.
        probe_frame: the model's frame ``probe_tip``, or None.
        base_frame: B, the arm's base frame.
        tip_offset: p_HT given by the user (m), or None.
        held: names of the model's moving joints off the base-to-hand chain
            (held at their default positions by :func:`add_arm`).
        effort_limits: the model's effort limit of each of the six joints (N m;
            its actuator's, else the URDF ``<limit effort>``; None where the
            model gives none or 0).
    """

    model_instance: object
    joints: tuple
    hand_frame: object
    probe_frame: object
    base_frame: object
    tip_offset: tuple = None
    held: tuple = ()
    effort_limits: tuple = None


def add_arm(
    plant,
    *,
    url=ARM_URL,
    X_WB=None,
    weld=True,
    model_name=None,
    spec=None,
    packages=(),
    model_args=None,
    hold=True,
):
    """Parse an arm model into ``plant`` and (by default) weld its base to the world.

    The base is the model's root: a pedestal or cell link the file puts below
    the arm's base link (world -> pedestal -> base_link) is part of the base and
    is welded with it. Moving joints off the base-to-hand chain (a balancer, mimic
    joints, a gripper's fingers) are held at their default positions (welded;
    ``hold``) and named once in a :class:`ModelNote`.

    Args:
        plant: a MultibodyPlant, not yet finalized.
        url: the model's URL or file path, URDF, xacro or SDFormat (see
            :func:`wristdrake.arms.model_files.load_model`: ``package://`` URLs resolved,
            xacro expanded, geometry Drake cannot register left out with a note).
        packages: folders searched for packages (besides ``ROS_PACKAGE_PATH`` and
            the model's own package).
        model_args: xacro arguments {name: value}.
        X_WB: pose of the arm's base frame in the world, or, when the file puts a
            pedestal or cell link below the base, of that root link (identity
            by default).
        weld: weld the model's root to the world frame (skipped when the model
            already welds it).
        model_name: rename the model instance (to add several arms).
        spec: an :class:`ArmSpec` naming joints and frames (default: found).
        hold: weld the moving joints off the arm's chain at their default
            positions (False: leave them to the caller).

    Returns:
        :class:`ArmHandles`.

    Raises:
        ValueError: the model is missing or malformed, or its joints and frames
            do not make a six-joint arm (the message names what is wrong).
    """
    constraints_before = set(plant.GetConstraintIds())
    parser = configure_parser(Parser(plant))
    if model_name is not None:
        parser.SetAutoRenaming(True)
    instances = model_files.add_model(parser, url, packages=packages, model_args=model_args)
    if len(instances) != 1:
        raise ValueError(f"model {url!r} must hold exactly one model, got {len(instances)}")
    instance = instances[0]
    if model_name is not None:
        plant.RenameModelInstance(instance, model_name)
    return _arm_from_model(
        plant,
        instance,
        spec=spec,
        X_WB=X_WB,
        weld=weld,
        hold=hold,
        # The URDF as published, xacro expanded (its <limit effort>); None for SDFormat.
        urdf_text=model_files.load_model(url, packages=packages, model_args=model_args).urdf,
        constraints=[c for c in plant.GetConstraintIds() if c not in constraints_before],
    )


def _arm_from_model(plant, instance, *, spec, X_WB, weld, hold, urdf_text, constraints):
    """add_arm after parsing: find the arm, weld the model's root, hold the rest."""
    handles = find_arm(plant, instance, spec=spec)
    _check_no_free_bodies(plant, instance, handles)
    base_body = handles.base_frame.body()
    parent_joint = {
        plant.get_joint(j).child_body().index(): plant.get_joint(j)
        for j in plant.GetJointIndices(instance)
    }
    world = plant.world_body().index()
    moved = {handles.joints[0].child_body().index()}  # the links the arm moves
    joints = [plant.get_joint(j) for j in plant.GetJointIndices(instance)]
    while True:
        more = {j.child_body().index() for j in joints if j.parent_body().index() in moved}
        if more <= moved:
            break
        moved |= more
    for joint in joints:
        if joint.parent_body().index() == world and joint.child_body().index() in moved:
            raise ValueError(
                f"joint {joint.name()!r} attaches {joint.child_body().name()!r} "
                f"to the world; only the arm's base ({base_body.name()!r}) may be"
            )
    root = base_body
    while root.index() in parent_joint and root.index() != world:
        root = parent_joint[root.index()].parent_body()
    if weld and root.index() != world:
        frame = handles.base_frame if root.index() == base_body.index() else root.body_frame()
        plant.WeldFrames(plant.world_frame(), frame, X_WB if X_WB is not None else RigidTransform())
    efforts = _model_effort_limits(plant, handles, urdf_text)
    if hold and handles.held:
        _hold_joints(plant, instance, handles.held, constraints)
    return dataclasses.replace(handles, effort_limits=efforts)


def _hold_joints(plant, instance, names, constraints):
    """Weld each joint named in ``names`` at its default position (before Finalize);
    remove its actuator and the model's couplings (mimic elements), then say so."""
    for i in list(plant.GetJointActuatorIndices()):
        a = plant.get_joint_actuator(i)
        if a.joint().name() in names and a.joint().model_instance() == instance:
            plant.RemoveJointActuator(a)
    for c in constraints:
        plant.RemoveConstraint(c)
    for name in names:
        joint = plant.GetJointByName(name, instance)
        X_FM = _default_pose(joint)
        F, M = joint.frame_on_parent(), joint.frame_on_child()
        plant.RemoveJoint(joint)
        plant.WeldFrames(F, M, X_FM)
    coupled = f" (and the model's {len(constraints)} mimic couplings)" if constraints else ""
    note(f"joints off the arm's chain held at their default positions: {', '.join(names)}{coupled}")


def _default_pose(joint):
    """X_FM of ``joint`` at its default position (revolute, prismatic or floating)."""
    q = np.asarray(joint.default_positions(), dtype=float)
    kind = joint.type_name()
    if kind in ("revolute", "continuous"):
        axis = np.asarray(joint.revolute_axis(), dtype=float)
        return RigidTransform(RotationMatrix(AngleAxis(float(q[0]), axis / np.linalg.norm(axis))))
    if kind == "prismatic":
        return RigidTransform(np.asarray(joint.translation_axis(), dtype=float) * float(q[0]))
    try:
        return joint.GetDefaultPose()
    except Exception:
        raise ValueError(
            f"joint {joint.name()!r} ({kind}) is off the arm's chain and cannot be held "
            f"at its default position; remove it from the model"
        ) from None


def urdf_effort_limits(text):
    """{joint name: ``<limit effort>``} of a URDF's joints (N m; positive finite only).

    Drake makes actuators only from ``<transmission>`` elements; the effort of a
    joint without one is read here.
    """
    out = {}
    try:
        root = ET.fromstring(text)
    except ET.ParseError:
        return out
    for joint in root.iter("joint"):
        limit = joint.find("limit")
        if limit is None or joint.get("name") is None:
            continue
        try:
            effort = float(limit.get("effort", "nan"))
        except ValueError:
            continue
        if math.isfinite(effort) and effort > 0:
            out[joint.get("name")] = effort
    return out


def _model_effort_limits(plant, handles, urdf_text):
    """Each arm joint's effort limit in the model (N m), or None (see ArmHandles)."""
    by_joint = {}
    for i in plant.GetJointActuatorIndices():
        a = plant.get_joint_actuator(i)
        if a.joint().model_instance() == handles.model_instance:
            by_joint[a.joint().index()] = a.effort_limit()
    urdf = urdf_effort_limits(urdf_text) if urdf_text else {}
    out = []
    for j in handles.joints:
        e = by_joint.get(j.index())
        if e is None or not (math.isfinite(e) and e > 0):
            e = urdf.get(j.name())
        out.append(e)
    return tuple(out)


def find_arm(plant, model_instance, *, spec=None):
    """The six joints and the frames of the arm in ``model_instance`` of ``plant``.

    Works before or after ``plant.Finalize()``. See :class:`ArmSpec` for the
    defaults. With more than six moving joints the arm is the chain of six
    revolute joints from base to hand (the one nearest the model's root that ends
    on the hand frame's link, when one is named); the other moving joints are
    listed in :attr:`ArmHandles.held`.

    Raises:
        ValueError: fewer than six moving joints, a joint that is not revolute,
            joints that do not form one chain, a base or hand frame on the wrong
            link, or a named joint or frame the model does not have (the message
            names it).
    """
    spec = spec or ArmSpec()
    instance = model_instance
    joints = [plant.get_joint(j) for j in plant.GetJointIndices(instance)]
    moving = [j for j in joints if j.num_velocities() > 0]
    link_of = body_links(plant)
    base_frame = (
        _frame(plant, instance, spec.base_frame, "arm.base_frame")
        if spec.base_frame is not None
        else None
    )
    hand_frame = (
        _frame(plant, instance, spec.hand_frame, "arm.hand_frame")
        if spec.hand_frame is not None
        else None
    )
    if spec.joints is not None:
        names = list(spec.joints)
        if len(names) != 6:
            raise ValueError(f"arm.joints must name 6 joints, got {len(names)}")
        known = [j.name() for j in moving]
        chosen = []
        for n in names:
            if not plant.HasJointNamed(n, instance):
                raise ValueError(
                    f"arm.joints names {n!r}, which is not a joint of the model "
                    f"(its moving joints: {', '.join(known) or 'none'})"
                )
            chosen.append(plant.GetJointByName(n, instance))
        ordered = _chain_order(plant, chosen)
        if [j.name() for j in ordered] != names:
            raise ValueError(
                f"arm.joints {names!r} are not in order from base to hand "
                f"(the chain is {[j.name() for j in ordered]!r})"
            )
    elif len(moving) == 6:
        chosen = moving
    elif len(moving) < 6:
        raise ValueError(
            f"the model has {len(moving)} moving joints "
            f"({', '.join(j.name() for j in moving) or 'none'}); the arm must have "
            f"exactly 6"
        )
    else:
        chosen = _find_chain(plant, instance, moving, link_of, base_frame, hand_frame)
    for j in chosen:
        if j.type_name() != "revolute":
            raise ValueError(
                f"joint {j.name()!r} is {j.type_name()}; the arm must have six revolute joints"
            )
    ordered = _chain_order(plant, chosen)
    first, last = ordered[0], ordered[5]
    if base_frame is None:
        base_frame = first.parent_body().body_frame()
    elif link_of(base_frame.body().index()) != link_of(first.parent_body().index()):
        raise ValueError(
            f"arm.base_frame {spec.base_frame!r} is on link {base_frame.body().name()!r}, "
            f"which is not welded to {first.parent_body().name()!r}, the link joint 1 "
            f"({first.name()}) turns on; the base frame must be on "
            f"{first.parent_body().name()!r} or a link welded to it"
        )
    if hand_frame is None:
        hand_frame = last.child_body().body_frame()
    elif link_of(hand_frame.body().index()) != link_of(last.child_body().index()):
        raise ValueError(
            f"arm.hand_frame {spec.hand_frame!r} is on link {hand_frame.body().name()!r}, "
            f"which is not welded to {last.child_body().name()!r}, the link joint 6 "
            f"({last.name()}) turns; the hand frame must be on "
            f"{last.child_body().name()!r} or a link welded to it"
        )
    probe = (
        plant.GetFrameByName(PROBE_FRAME, instance)
        if plant.HasFrameNamed(PROBE_FRAME, instance)
        else None
    )
    tip = None
    if spec.tip_offset is not None:
        tip = tuple(float(x) for x in spec.tip_offset)
        if len(tip) != 3 or not np.all(np.isfinite(tip)):
            raise ValueError(
                f"arm.tip_offset must be 3 finite numbers (m), got {spec.tip_offset!r}"
            )
    arm_names = {j.name() for j in ordered}
    return ArmHandles(
        model_instance=instance,
        joints=tuple(ordered),
        hand_frame=hand_frame,
        probe_frame=probe,
        base_frame=base_frame,
        tip_offset=tip,
        held=tuple(j.name() for j in moving if j.name() not in arm_names),
    )


def body_links(plant):
    """body index -> the index of its link (bodies welded together are one link)."""
    welds = {}
    for i in plant.GetJointIndices():
        j = plant.get_joint(i)
        if j.num_velocities() == 0:
            welds[j.child_body().index()] = j.parent_body().index()

    def link_of(body_index):
        seen = set()
        while body_index in welds and body_index not in seen:
            seen.add(body_index)
            body_index = welds[body_index]
        return body_index

    return link_of


def _find_chain(plant, instance, moving, link_of, base_frame, hand_frame):
    """The arm's six joints in a model with more moving joints: six consecutive
    revolute joints on a path from the model's root (the nearest to the root),
    starting on the base frame's link and ending on the hand frame's when named."""
    parent_joint = {}
    for j in (plant.get_joint(i) for i in plant.GetJointIndices(instance)):
        parent_joint[j.child_body().index()] = j
    candidates, seen_keys = [], set()
    for b in plant.GetBodyIndices(instance):
        path, seen = [], set()
        while b in parent_joint and b not in seen:
            seen.add(b)
            j = parent_joint[b]
            if j.num_velocities() > 0:
                path.append(j)
            b = j.parent_body().index()
        path.reverse()
        for k in range(len(path) - 5):
            window = path[k : k + 6]
            key = tuple(j.index() for j in window)
            if all(j.type_name() == "revolute" for j in window) and key not in seen_keys:
                seen_keys.add(key)
                candidates.append((k, window))
    if not candidates:
        raise ValueError(
            f"the model has {len(moving)} moving joints "
            f"({', '.join(j.name() for j in moving)}) but no chain of six revolute "
            f"joints; name the arm's six in arm.joints"
        )

    def on_frames(window):
        return (
            base_frame is None
            or link_of(base_frame.body().index()) == link_of(window[0].parent_body().index())
        ) and (
            hand_frame is None
            or link_of(hand_frame.body().index()) == link_of(window[5].child_body().index())
        )

    # The frames pick among the chains; if none ends on them, the nearest the root is
    # taken and find_arm names the frame that is on the wrong link.
    fitting = [c for c in candidates if on_frames(c[1])] or candidates
    return min(fitting, key=lambda c: c[0])[1]


def _frame(plant, instance, name, field):
    if not plant.HasFrameNamed(name, instance):
        raise ValueError(f"{field} names {name!r}, which is not a frame of the model")
    return plant.GetFrameByName(name, instance)


def _chain_order(plant, joints):
    """``joints`` ordered from base to hand; a ValueError unless they form one chain.

    Bodies welded together count as one link.
    """
    link_of = body_links(plant)
    by_parent = {}
    for j in joints:
        by_parent.setdefault(link_of(j.parent_body().index()), []).append(j)
    children = {link_of(j.child_body().index()) for j in joints}
    roots = [j for j in joints if link_of(j.parent_body().index()) not in children]
    if len(roots) != 1 or any(len(v) > 1 for v in by_parent.values()):
        raise ValueError(
            f"joints {', '.join(j.name() for j in joints)} do not form one chain from base to hand"
        )
    ordered = [roots[0]]
    while len(ordered) < len(joints):
        nxt = by_parent.get(link_of(ordered[-1].child_body().index()))
        if not nxt:
            raise ValueError(
                f"joints {', '.join(j.name() for j in joints)} do not form one "
                f"chain from base to hand"
            )
        ordered.append(nxt[0])
    return ordered


def _check_no_free_bodies(plant, instance, handles):
    """A ValueError naming a body of the model that no joint attaches to the arm."""
    attached = {handles.base_frame.body().index()}
    changed = True
    joints = [plant.get_joint(j) for j in plant.GetJointIndices(instance)]
    while changed:
        changed = False
        for j in joints:
            p, c = j.parent_body().index(), j.child_body().index()
            if (p in attached) != (c in attached):
                attached |= {p, c}
                changed = True
    for b in plant.GetBodyIndices(instance):
        if b not in attached:
            raise ValueError(
                f"body {plant.get_body(b).name()!r} is not attached to the arm "
                f"(it would be a free body); weld it or remove it"
            )


def make_arm_plant(*, time_step=0.0, url=ARM_URL, spec=None, packages=(), model_args=None):
    """A finalized MultibodyPlant holding only the arm (gravity off: kinematic use).

    ``packages`` and ``model_args`` as for :func:`add_arm`.

    Returns:
        (plant, :class:`ArmHandles`).
    """
    plant = MultibodyPlant(time_step)
    handles = add_arm(plant, url=url, spec=spec, packages=packages, model_args=model_args)
    plant.mutable_gravity_field().set_gravity_vector(np.zeros(3))
    plant.Finalize()
    return plant, handles


def joint_limits(plant, handles):
    """(lower, upper, velocity) limits of the six joints, from the model (rad, rad/s)."""
    lower = np.array([j.position_lower_limits()[0] for j in handles.joints])
    upper = np.array([j.position_upper_limits()[0] for j in handles.joints])
    velocity = np.array([j.velocity_upper_limits()[0] for j in handles.joints])
    return lower, upper, velocity


def arm_positions_to_plant(plant, handles, q_arm, plant_q=None):
    """The plant's generalized positions with the arm's six joints set to ``q_arm``."""
    out = np.array(plant_q if plant_q is not None else plant.GetDefaultPositions(), dtype=float)
    for joint, value in zip(handles.joints, q_arm):
        out[joint.position_start()] = value
    return out


def tip_offset(plant, handles, context):
    """p_HT, the tracked tip in hand coordinates (m): the user's offset, else the
    model's frame ``probe_tip``, else the hand origin."""
    if handles.tip_offset is not None:
        return np.array(handles.tip_offset, dtype=float)
    if handles.probe_frame is not None:
        return plant.CalcRelativeTransform(
            context, handles.hand_frame, handles.probe_frame
        ).translation()
    return np.zeros(3)


class PlantKinematics:
    """Probe tip, hand pose and Jacobians of the arm computed by a MultibodyPlant.

    Used to check the closed form of :mod:`wristdrake.arms.kinematics` and available to
    users who carry their own plant. Quantities are in the arm's base frame B.
    """

    def __init__(self, plant, handles):
        self._plant = plant
        self._handles = handles
        self._context = plant.CreateDefaultContext()
        self._v_index = [j.velocity_start() for j in handles.joints]
        self._p_HT = tip_offset(plant, handles, self._context)

    def _set(self, q):
        self._plant.SetPositions(
            self._context, arm_positions_to_plant(self._plant, self._handles, q)
        )

    def probe_tip_position(self, q):
        """p_BT, the tracked tip (m)."""
        self._set(q)
        p = self._plant.CalcPointsPositions(
            self._context, self._handles.hand_frame, self._p_HT, self._handles.base_frame
        )
        return p[:, 0]

    def hand_pose(self, q):
        """X_BH as a RigidTransform."""
        self._set(q)
        return self._plant.CalcRelativeTransform(
            self._context, self._handles.base_frame, self._handles.hand_frame
        )

    def hand_jacobian(self, q):
        """(6x6) [w_H; v_H] in hand axes from the arm's six joint rates."""
        self._set(q)
        H = self._handles.hand_frame
        J = self._plant.CalcJacobianSpatialVelocity(
            self._context, JacobianWrtVariable.kV, H, np.zeros(3), self._handles.base_frame, H
        )
        return J[:, self._v_index]


# The class check, scaled to the arm and to the precision model files are written in.
# Angles between joint axes (rad): perpendicular or parallel within this. A file that
# writes pi/2 to 4 decimals (1.5708) is 3.7e-6 rad off, 1.570796325 1.8e-9 rad; any
# 4-decimal rounding is at most 5e-5 rad, and two such rotations can stand between two
# axes, so 1e-4 rad (0.0057 deg) accepts every file written to 4 decimals or more.
FIT_ANGLE_TOLERANCE = 1e-4
# Distances between joint axes (the spherical wrist), as a fraction of the arm's size
# L (:func:`arm_size`): 0.1 mm on a 1 m arm, twice the rounding of lengths written to
# 4 decimals in metres.
FIT_LENGTH_TOLERANCE = 1e-4
# The fitted kinematics must reproduce the plant's hand pose to this, as a fraction of
# L (m) and in rad: six joints each within the tolerances above move the hand by at most
# about their angle times L each.
FIT_RESIDUAL_TOLERANCE = 1e-3
# A residual below this (fraction of L, and rad) is round-off: the model is exactly in
# the class, and nothing is said; above it a note gives the residual.
EXACT_FIT = 1e-9
# The tracked tip may lie at most this many times the arm's size from the hand origin.
MAX_TIP_OFFSET = 10.0
# Random configurations at which the fitted kinematics must equal the plant's.
FIT_CHECK_POSES = 24


@dataclasses.dataclass(frozen=True)
class FitResidual:
    """How far the fitted kinematics are from the plant's (``ArmKinematics.residual``).

    Attributes:
        position_m: the largest hand-position difference over the check poses (m).
        rotation_rad: the largest hand-orientation difference (rad, Frobenius norm
            of the rotation matrices' difference).
        arm_size_m: L, the arm's size the tolerances scale with (:func:`arm_size`).
    """

    position_m: float
    rotation_rad: float
    arm_size_m: float


def arm_size(points):
    """L (m): the length of the chain through the joint origins ``points`` at q = 0
    and the hand origin (sum of the distances from each to the next)."""
    points = np.asarray(points, dtype=float)
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))


def fit_arm_kinematics(
    plant,
    handles,
    *,
    angle_tolerance=FIT_ANGLE_TOLERANCE,
    length_tolerance=FIT_LENGTH_TOLERANCE,
    seed=0,
):
    """The :class:`wristdrake.arms.kinematics.ArmKinematics` of the arm in a finalized plant.

    The joint axes are read at the reference pose q = 0 (joint frames and
    ``RevoluteJoint.revolute_axis``); the arm must be ortho-parallel with a
    spherical wrist: axis 2 perpendicular to axis 1, axes 2 and 3 parallel, axis 4
    perpendicular to axis 3, axes 4, 5 and 6 meeting in one point (the wrist
    centre) with axis 5 perpendicular to 4 and 6, angles within
    ``angle_tolerance`` (rad), distances within ``length_tolerance`` times the
    arm's size L (:func:`arm_size`). From them come the six OPW lengths, each
    joint's sign and zero offset, and the fixed transforms of the canonical base
    and of the hand, as the file has them (an offset of 1.5708 stays 1.5708). The
    result is then checked against the plant's own forward kinematics at q = 0 and
    at ``FIT_CHECK_POSES`` random configurations within the joint limits: hand
    position and orientation must agree to ``FIT_RESIDUAL_TOLERANCE`` times L (m)
    and in rad; the worst difference is the result's ``residual``
    (:class:`FitResidual`).

    Raises:
        ValueError: the arm is outside the class; the message names the failing
            check and the measured number (e.g. "axes of joints 4 and 5 are 3.2 mm
            apart; the wrist is not spherical").
    """
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, arm_positions_to_plant(plant, handles, np.zeros(6)))
    B = handles.base_frame
    points, axes = [], []
    for j in handles.joints:
        X_BJ = plant.CalcRelativeTransform(context, B, j.frame_on_parent())
        points.append(X_BJ.translation())
        u = X_BJ.rotation().matrix() @ np.asarray(j.revolute_axis(), dtype=float)
        axes.append(u / np.linalg.norm(u))
    u1, u2, u3, u4, u5, u6 = axes
    p1, p2, p3, p4, p5, p6 = points
    X_BH = plant.CalcRelativeTransform(context, B, handles.hand_frame)
    size = arm_size(points + [X_BH.translation()])
    gap_tolerance = length_tolerance * size
    tol_deg = math.degrees(angle_tolerance)

    def perpendicular(a, b, what):
        c = float(a @ b)
        if abs(c) > angle_tolerance:
            angle = math.degrees(math.acos(max(-1.0, min(c, 1.0))))
            raise ValueError(
                f"{what} are {angle:.6g} deg apart, {abs(angle - 90.0):.3g} deg from "
                f"perpendicular (at most {tol_deg:.3g} deg); the arm is not ortho-parallel "
                f"with a spherical wrist"
            )

    perpendicular(u1, u2, "axes of joints 1 and 2")
    sine = float(np.linalg.norm(np.cross(u2, u3)))
    if sine > angle_tolerance:
        angle = math.degrees(math.asin(min(1.0, sine)))
        raise ValueError(
            f"axes of joints 2 and 3 are {angle:.3g} deg from parallel (at most "
            f"{tol_deg:.3g} deg); the arm is not ortho-parallel"
        )
    perpendicular(u3, u4, "axes of joints 3 and 4")
    W, gap45 = _closest_point(p4, u4, p5, u5)
    if gap45 > gap_tolerance:
        raise ValueError(
            f"axes of joints 4 and 5 are {gap45 * 1000:.6g} mm apart (at most "
            f"{gap_tolerance * 1000:.3g} mm, {length_tolerance:g} of the arm's size "
            f"{size:.3g} m); the wrist is not spherical"
        )
    gap6 = _line_distance(W, p6, u6)
    if gap6 > gap_tolerance:
        raise ValueError(
            f"axis of joint 6 passes {gap6 * 1000:.6g} mm from the point where "
            f"axes 4 and 5 meet (at most {gap_tolerance * 1000:.3g} mm); the wrist is "
            f"not spherical"
        )
    for a, b, i in ((u4, u5, 4), (u5, u6, 6)):
        c = float(a @ b)
        if abs(c) > angle_tolerance:
            angle = math.degrees(math.acos(max(-1.0, min(c, 1.0))))
            raise ValueError(
                f"axis of joint 5 is {angle:.6g} deg from axis {i}, "
                f"{abs(angle - 90.0):.3g} deg from perpendicular (at most {tol_deg:.3g} "
                f"deg); the wrist is not spherical"
            )
    p_HT_check = np.asarray(tip_offset(plant, handles, context), dtype=float)
    reach = math.hypot(*p_HT_check)  # (no overflow to inf on 1e200)
    if not reach <= MAX_TIP_OFFSET * size:
        which = (
            f"arm.tip_offset {list(handles.tip_offset)!r}"
            if handles.tip_offset is not None
            else f"the model's frame {PROBE_FRAME!r}"
        )
        raise ValueError(
            f"{which} is {reach:.3g} m from the hand frame's origin; at most "
            f"{MAX_TIP_OFFSET:g} x the arm's size ({MAX_TIP_OFFSET * size:.3g} m)"
        )

    # Canonical base O: Z along axis 1 (pointed so that axis 2 lies above O, as in
    # the OPW paper), Y along axis 2 at q = 0, origin on axis 1 nearest B's origin.
    z_O = u1 if float(p2 @ u1) >= 0.0 else -u1
    y_O = u2 - (u2 @ z_O) * z_O
    y_O /= np.linalg.norm(y_O)
    x_O = np.cross(y_O, z_O)
    R_BO = np.column_stack([x_O, y_O, z_O])
    p_BO = p1 + float((np.zeros(3) - p1) @ z_O) * z_O

    def in_O(p):
        return R_BO.T @ (p - p_BO)

    signs = [1.0 if u1 @ z_O > 0 else -1.0, 1.0, 1.0 if u3 @ u2 > 0 else -1.0, 1.0, 1.0, 1.0]
    shoulder = in_O(p2)
    a1, _, c1 = shoulder
    elbow = in_O(p3)
    W_O = in_O(W)
    d = elbow - shoulder
    c2 = math.hypot(d[0], d[2])
    if c2 <= gap_tolerance:
        raise ValueError(
            f"axes of joints 2 and 3 are {c2 * 1000:.3g} mm apart (upper arm of zero "
            f"length); the arm is not ortho-parallel"
        )
    theta2_0 = math.atan2(d[0], d[2])
    u4_O = R_BO.T @ u4
    e = W_O - elbow
    along = e[0] * u4_O[0] + e[2] * u4_O[2]
    signs[3] = -1.0 if along < 0 else 1.0
    z_f = signs[3] * u4_O
    phi_0 = math.atan2(z_f[0], z_f[2])
    theta3_0 = phi_0 - theta2_0
    x_f = np.array([math.cos(phi_0), 0.0, -math.sin(phi_0)])
    a2 = float(e @ x_f)
    c3 = float(e[0] * z_f[0] + e[2] * z_f[2])
    b = float(W_O[1])
    R_f = kin.rot_y(phi_0)
    u5_f = R_f.T @ (R_BO.T @ u5)
    theta4_0 = math.atan2(-u5_f[0], u5_f[1])
    R_4 = R_f @ kin.rot_z(theta4_0)
    u6_4 = R_4.T @ (R_BO.T @ u6)
    signs[5] = -1.0 if u6_4[2] < 0 else 1.0
    theta5_0 = math.atan2(signs[5] * u6_4[0], signs[5] * u6_4[2])
    theta_0 = np.array([0.0, theta2_0, theta3_0, theta4_0, theta5_0, 0.0])
    # theta = sign * q - offset, so at q = 0: offset = -theta_0.
    offsets = [_snap_angle(-float(x)) for x in theta_0]
    lengths = kin.OpwLengths(*(round(float(x), 12) + 0.0 for x in (a1, a2, b, c1, c2, c3)))
    R_BO = _snap(R_BO)
    p_BO = np.round(p_BO, 12) + 0.0

    R_OF0 = kin.hand_rotation(theta_0)
    p_OW0 = kin.wrist_centre_position(theta_0, lengths)
    R_OH = R_BO.T @ X_BH.rotation().matrix()
    p_OH = in_O(X_BH.translation())
    R_FH = _snap(R_OF0.T @ R_OH)
    p_FH = np.round(R_OF0.T @ (p_OH - p_OW0), 12) + 0.0
    p_HT = np.round(tip_offset(plant, handles, context), 12) + 0.0
    arm_kin = kin.ArmKinematics(
        lengths=lengths,
        signs=tuple(signs),
        offsets=tuple(offsets),
        R_BO=R_BO,
        p_BO=p_BO,
        R_FH=R_FH,
        p_FH=p_FH,
        p_HT=p_HT,
    )
    position, rotation = _check_fit(plant, handles, arm_kin, size, seed)
    if max(position / size, rotation) > EXACT_FIT:
        note(
            f"the fitted kinematics differ from the model's by up to {position:.2g} m and "
            f"{rotation:.2g} rad (its joint axes are within the class tolerances, not "
            f"exactly in the class); the method runs on the fitted kinematics"
        )
    return dataclasses.replace(
        arm_kin, residual=FitResidual(position_m=position, rotation_rad=rotation, arm_size_m=size)
    )


def _snap_angle(x):
    """``x`` (rad), or the multiple of pi / 2 within 1e-12 of it (model round-off)."""
    k = round(x / (math.pi / 2))
    return k * (math.pi / 2) + 0.0 if abs(x - k * math.pi / 2) < 1e-12 else x


def _snap(R):
    """Entries within 1e-12 of 0 or +-1 made exact (model round-off)."""
    R = np.array(R, dtype=float)
    for v in (0.0, 1.0, -1.0):
        R[np.abs(R - v) < 1e-12] = v
    return R + 0.0


def _closest_point(pa, ua, pb, ub):
    """(midpoint of the closest points of two lines, their distance)."""
    w = pa - pb
    a, b, c = ua @ ua, ua @ ub, ub @ ub
    d, e = ua @ w, ub @ w
    den = a * c - b * b
    if den < 1e-15:  # parallel lines
        return pa, _line_distance(pa, pb, ub)
    s = (b * e - c * d) / den
    t = (a * e - b * d) / den
    ca, cb = pa + s * ua, pb + t * ub
    return 0.5 * (ca + cb), float(np.linalg.norm(ca - cb))


def _line_distance(x, p, u):
    r = x - p
    return float(np.linalg.norm(r - (r @ u) * u))


def _check_fit(plant, handles, arm_kin, size, seed):
    """The worst (position m, rotation rad) difference of ``arm_kin``'s hand pose from
    the plant's at many poses; a ValueError beyond ``FIT_RESIDUAL_TOLERANCE``."""
    lower, upper, _ = joint_limits(plant, handles)
    lo = np.where(np.isfinite(lower), lower, -math.pi)
    hi = np.where(np.isfinite(upper), upper, math.pi)
    rng = np.random.default_rng(seed)
    poses = [np.zeros(6)] + [rng.uniform(lo, hi) for _ in range(FIT_CHECK_POSES)]
    context = plant.CreateDefaultContext()
    worst_p, worst_R, worst, worst_q = 0.0, 0.0, -1.0, None
    for q in poses:
        plant.SetPositions(context, arm_positions_to_plant(plant, handles, q))
        X = plant.CalcRelativeTransform(context, handles.base_frame, handles.hand_frame)
        R, p = arm_kin.hand_pose(q)
        dp = float(np.linalg.norm(p - X.translation()))
        dR = float(np.linalg.norm(R - X.rotation().matrix()))
        worst_p, worst_R = max(worst_p, dp), max(worst_R, dR)
        if not max(dp / size, dR) <= worst:  # (a NaN counts as the worst)
            worst, worst_q = max(dp / size, dR), q
    if not max(worst_p / size, worst_R) <= FIT_RESIDUAL_TOLERANCE:
        q_deg = np.round(np.degrees(worst_q), 1).tolist()
        raise ValueError(
            f"the arm's kinematics fitted from its joint axes differ from the plant's by "
            f"{worst_p * 1000:.3g} mm / {worst_R:.3g} rad at q = {q_deg} deg (at most "
            f"{FIT_RESIDUAL_TOLERANCE * size * 1000:.3g} mm / {FIT_RESIDUAL_TOLERANCE:g} "
            f"rad); the arm is not ortho-parallel with a spherical wrist"
        )
    return worst_p, worst_R
