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


# The fit's names, readable here as before the fit had its own module
# (``from wristdrake.arms import model as arm; arm.fit_arm_kinematics(plant, handles)``).
# :mod:`wristdrake.arms.fit` imports this module, so they are read through the package
# on first use instead of imported here.
_FIT_NAMES = frozenset(
    (
        "EXACT_FIT",
        "FIT_ANGLE_TOLERANCE",
        "FIT_CHECK_POSES",
        "FIT_LENGTH_TOLERANCE",
        "FIT_RESIDUAL_TOLERANCE",
        "MAX_TIP_OFFSET",
        "FitResidual",
        "arm_size",
        "fit_arm_kinematics",
    )
)


def __getattr__(name):
    if name in _FIT_NAMES:
        import wristdrake.arms

        return getattr(wristdrake.arms, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
