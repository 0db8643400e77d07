"""The paper's arm as a Drake model: parser set-up, loading, limits, plant kinematics.

The model is ``package://wristdrake/arm.sdf`` (the ``models/`` folder, installed
as ``wristdrake.models``). Joints are named ``joint1`` ... ``joint6``, the hand
body is ``link6`` (frame H) and the probe tip is the frame ``probe_tip``.
"""

import dataclasses
import importlib.resources
import math
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable, JointIndex

from wristdrake import kinematics as kin
from wristdrake import model_files

ARM_URL = "package://wristdrake/arm.sdf"
JOINT_NAMES = tuple(f"joint{i}" for i in range(1, 7))
BASE_BODY = "base"
HAND_BODY = "link6"
PROBE_FRAME = "probe_tip"


def models_dir():
    """The folder that holds ``package.xml`` and the arm model."""
    return Path(str(importlib.resources.files("wristdrake.models")))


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
    """

    model_instance: object
    joints: tuple
    hand_frame: object
    probe_frame: object
    base_frame: object
    tip_offset: tuple = None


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
):
    """Parse an arm model into ``plant`` and (by default) weld its base to the world.

    Args:
        plant: a MultibodyPlant, not yet finalized.
        url: the model's URL or file path, URDF, xacro or SDFormat (see
            :func:`wristdrake.model_files.load_model`: ``package://`` URLs resolved,
            xacro expanded, geometry Drake cannot register left out with a note).
        packages: folders searched for packages (besides ``ROS_PACKAGE_PATH`` and
            the model's own package).
        model_args: xacro arguments {name: value}.
        X_WB: pose of the arm's base in the world (identity by default).
        weld: weld the base to the world frame (skipped when the model already
            welds it).
        model_name: rename the model instance (to add several arms).
        spec: an :class:`ArmSpec` naming joints and frames (default: found).

    Returns:
        :class:`ArmHandles`.

    Raises:
        ValueError: the model is missing or malformed, or its joints and frames
            do not make a six-joint arm (the message names what is wrong).
    """
    parser = configure_parser(Parser(plant))
    if model_name is not None:
        parser.SetAutoRenaming(True)
    instances = model_files.add_model(parser, url, packages=packages, model_args=model_args)
    if len(instances) != 1:
        raise ValueError(f"model {url!r} must hold exactly one model, got {len(instances)}")
    instance = instances[0]
    if model_name is not None:
        plant.RenameModelInstance(instance, model_name)
    handles = find_arm(plant, instance, spec=spec)
    base_body = handles.base_frame.body()
    welded = any(
        plant.get_joint(j).child_body().index() == base_body.index()
        for j in plant.GetJointIndices(instance)
    )
    world = plant.world_body().index()
    for j in plant.GetJointIndices(instance):
        joint = plant.get_joint(j)
        if joint.parent_body().index() == world and joint.child_body().index() != (
            base_body.index()
        ):
            raise ValueError(
                f"joint {joint.name()!r} attaches {joint.child_body().name()!r} "
                f"to the world; only the arm's base "
                f"({base_body.name()!r}) may be"
            )
    if weld and not welded:
        plant.WeldFrames(
            plant.world_frame(), handles.base_frame, X_WB if X_WB is not None else RigidTransform()
        )
    _check_no_free_bodies(plant, instance, handles)
    return handles


def find_arm(plant, model_instance, *, spec=None):
    """The six joints and the frames of the arm in ``model_instance`` of ``plant``.

    Works before or after ``plant.Finalize()``. See :class:`ArmSpec` for the defaults.

    Raises:
        ValueError: fewer or more than six moving joints, a joint that is not
            revolute, joints that do not form one chain, or a named joint or frame
            the model does not have (the message names it).
    """
    spec = spec or ArmSpec()
    instance = model_instance
    joints = [plant.get_joint(j) for j in plant.GetJointIndices(instance)]
    moving = [j for j in joints if j.num_velocities() > 0]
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
        extra = [j.name() for j in moving if j.name() not in names]
        if extra:
            raise ValueError(
                f"the model has moving joints besides the arm's six: {', '.join(extra)}"
            )
    else:
        if len(moving) != 6:
            raise ValueError(
                f"the model has {len(moving)} moving joints "
                f"({', '.join(j.name() for j in moving) or 'none'}); the arm must have "
                f"exactly 6"
            )
        chosen = moving
    for j in chosen:
        if j.type_name() != "revolute":
            raise ValueError(
                f"joint {j.name()!r} is {j.type_name()}; the arm must have six revolute joints"
            )
    ordered = _chain_order(plant, chosen)
    if spec.base_frame is not None:
        base_frame = _frame(plant, instance, spec.base_frame, "arm.base_frame")
    else:
        base_frame = ordered[0].parent_body().body_frame()
    if spec.hand_frame is not None:
        hand_frame = _frame(plant, instance, spec.hand_frame, "arm.hand_frame")
    else:
        hand_frame = ordered[5].child_body().body_frame()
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
    return ArmHandles(
        model_instance=instance,
        joints=tuple(ordered),
        hand_frame=hand_frame,
        probe_frame=probe,
        base_frame=base_frame,
        tip_offset=tip,
    )


def _frame(plant, instance, name, field):
    if not plant.HasFrameNamed(name, instance):
        raise ValueError(f"{field} names {name!r}, which is not a frame of the model")
    return plant.GetFrameByName(name, instance)


def _chain_order(plant, joints):
    """``joints`` ordered from base to hand; a ValueError unless they form one chain.

    Bodies welded together count as one link.
    """
    welds = {}
    for i in range(plant.num_joints()):
        j = plant.get_joint(JointIndex(i))
        if j.num_velocities() == 0:
            welds[j.child_body().index()] = j.parent_body().index()

    def link_of(body_index):
        seen = set()
        while body_index in welds and body_index not in seen:
            seen.add(body_index)
            body_index = welds[body_index]
        return body_index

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

    Used to check the closed form of :mod:`wristdrake.kinematics` and available to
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


# Structural checks of the arm class: angles (rad) and distances (m).
FIT_TOLERANCE = 1e-9
# Random configurations at which the fitted kinematics must equal the plant's.
FIT_CHECK_POSES = 24


def fit_arm_kinematics(plant, handles, *, tolerance=FIT_TOLERANCE, seed=0):
    """The :class:`wristdrake.kinematics.ArmKinematics` of the arm in a finalized plant.

    The joint axes are read at the reference pose q = 0 (joint frames and
    ``RevoluteJoint.revolute_axis``); the arm must be ortho-parallel with a
    spherical wrist: axis 2 perpendicular to axis 1, axes 2 and 3 parallel, axis 4
    perpendicular to axis 3, axes 4, 5 and 6 meeting in one point (the wrist
    centre) with axis 5 perpendicular to 4 and 6. From them come the six OPW
    lengths, each joint's sign and zero offset, and the fixed transforms of the
    canonical base and of the hand. The result is then checked against the plant's
    own forward kinematics at q = 0 and at ``FIT_CHECK_POSES`` random
    configurations within the joint limits: hand position and orientation must
    agree to ``tolerance`` (m, rad).

    Raises:
        ValueError: the arm is outside the class; the message names the failing
            check and the number (e.g. "axes of joints 4 and 5 are 3.2 mm apart;
            the wrist is not spherical").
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

    def perpendicular(a, b, i, j):
        c = abs(float(a @ b))
        if c > tolerance:
            raise ValueError(
                f"axes of joints {i} and {j} are {math.degrees(math.acos(min(c, 1.0))):.6g} "
                f"deg apart, not perpendicular; the arm is not ortho-parallel with a "
                f"spherical wrist"
            )

    perpendicular(u1, u2, 1, 2)
    if np.linalg.norm(np.cross(u2, u3)) > tolerance:
        angle = math.degrees(math.asin(min(1.0, np.linalg.norm(np.cross(u2, u3)))))
        raise ValueError(
            f"axes of joints 2 and 3 are {angle:.6g} deg from parallel; the arm "
            f"is not ortho-parallel"
        )
    perpendicular(u3, u4, 3, 4)
    W, gap45 = _closest_point(p4, u4, p5, u5)
    if gap45 > tolerance:
        raise ValueError(
            f"axes of joints 4 and 5 are {gap45 * 1000:.6g} mm apart; the wrist is not spherical"
        )
    gap6 = _line_distance(W, p6, u6)
    if gap6 > tolerance:
        raise ValueError(
            f"axis of joint 6 passes {gap6 * 1000:.6g} mm from the point where "
            f"axes 4 and 5 meet; the wrist is not spherical"
        )
    if abs(float(u4 @ u5)) > tolerance:
        raise ValueError(
            f"axis of joint 5 is not perpendicular to axis 4 (cosine "
            f"{float(u4 @ u5):.3g}); the wrist is not spherical"
        )
    if abs(float(u5 @ u6)) > tolerance:
        raise ValueError(
            f"axis of joint 5 is not perpendicular to axis 6 (cosine "
            f"{float(u5 @ u6):.3g}); the wrist is not spherical"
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
    if c2 < 1e-6:
        raise ValueError(
            "axes of joints 2 and 3 coincide (upper arm of zero length); the "
            "arm is not ortho-parallel"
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

    X_BH = plant.CalcRelativeTransform(context, B, handles.hand_frame)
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
    _check_fit(plant, handles, arm_kin, tolerance, seed)
    return arm_kin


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


def _check_fit(plant, handles, arm_kin, tolerance, seed):
    """A ValueError unless ``arm_kin`` reproduces the plant's hand pose at many poses."""
    lower, upper, _ = joint_limits(plant, handles)
    lo = np.where(np.isfinite(lower), lower, -math.pi)
    hi = np.where(np.isfinite(upper), upper, math.pi)
    rng = np.random.default_rng(seed)
    poses = [np.zeros(6)] + [rng.uniform(lo, hi) for _ in range(FIT_CHECK_POSES)]
    context = plant.CreateDefaultContext()
    worst = (0.0, 0.0, None)
    for q in poses:
        plant.SetPositions(context, arm_positions_to_plant(plant, handles, q))
        X = plant.CalcRelativeTransform(context, handles.base_frame, handles.hand_frame)
        R, p = arm_kin.hand_pose(q)
        dp = float(np.linalg.norm(p - X.translation()))
        dR = float(np.linalg.norm(R - X.rotation().matrix()))
        if max(dp, dR) > max(worst[0], worst[1]):
            worst = (dp, dR, q)
    if max(worst[0], worst[1]) > tolerance:
        q_deg = np.round(np.degrees(worst[2]), 1).tolist()
        raise ValueError(
            f"the arm's kinematics fitted from its joint axes differ from the plant's by "
            f"{worst[0] * 1000:.3g} mm / {worst[1]:.3g} rad at q = {q_deg} deg; the arm is "
            f"not ortho-parallel with a spherical wrist"
        )
