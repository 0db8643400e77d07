"""The paper's arm as a Drake model: parser set-up, loading, limits, plant kinematics.

The model is ``package://wristdrake/arm.sdf`` (the ``models/`` folder, installed
as ``wristdrake.models``). Joints are named ``joint1`` ... ``joint6``, the hand
body is ``link6`` (frame H) and the probe tip is the frame ``probe_tip``.
"""

import dataclasses
import importlib.resources
from pathlib import Path

import numpy as np

from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable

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
class ArmHandles:
    """What :func:`add_arm` put into a plant.

    Attributes:
        model_instance: the arm's model instance.
        joints: the six revolute joints, in order.
        hand_frame: H, the body frame of ``link6`` (hand axes, origin at the wrist centre).
        probe_frame: T, the probe tip frame, 188 mm along Z6.
        base_frame: B, the arm's base frame.
    """

    model_instance: object
    joints: tuple
    hand_frame: object
    probe_frame: object
    base_frame: object


def add_arm(plant, *, url=ARM_URL, X_WB=None, weld=True, model_name=None):
    """Parse the arm into ``plant`` and (by default) weld its base to the world.

    Args:
        plant: a MultibodyPlant, not yet finalized.
        url: the model's URL or file path (``package://`` URLs are resolved).
        X_WB: pose of the arm's base in the world (identity by default).
        weld: weld the base to the world frame.
        model_name: rename the model instance (to add several arms).

    Returns:
        :class:`ArmHandles`.

    Raises:
        ValueError: the model is missing, malformed, or lacks the expected
            joints and frames (the message names them).
    """
    parser = configure_parser(Parser(plant))
    if model_name is not None:
        parser.SetAutoRenaming(True)
    try:
        if url.startswith("package://"):
            instances = parser.AddModels(url=url)
        else:
            path = Path(url)
            if not path.is_file():
                raise ValueError(f"model file {url!r} does not exist")
            instances = parser.AddModels(file_name=str(path))
    except ValueError:
        raise
    except Exception as e:  # Drake raises RuntimeError with a long message
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ValueError(f"model {url!r} could not be parsed: {first}") from None
    if len(instances) != 1:
        raise ValueError(f"model {url!r} must hold exactly one model, got {len(instances)}")
    instance = instances[0]
    if model_name is not None:
        plant.RenameModelInstance(instance, model_name)
    for name in JOINT_NAMES:
        if not plant.HasJointNamed(name, instance):
            raise ValueError(f"model {url!r} has no joint named {name!r}")
    for name in (BASE_BODY, HAND_BODY):
        if not plant.HasBodyNamed(name, instance):
            raise ValueError(f"model {url!r} has no body named {name!r}")
    if not plant.HasFrameNamed(PROBE_FRAME, instance):
        raise ValueError(f"model {url!r} has no frame named {PROBE_FRAME!r}")
    base_frame = plant.GetFrameByName(BASE_BODY, instance)
    if weld:
        plant.WeldFrames(plant.world_frame(), base_frame,
                         X_WB if X_WB is not None else RigidTransform())
    return ArmHandles(
        model_instance=instance,
        joints=tuple(plant.GetJointByName(n, instance) for n in JOINT_NAMES),
        hand_frame=plant.GetFrameByName(HAND_BODY, instance),
        probe_frame=plant.GetFrameByName(PROBE_FRAME, instance),
        base_frame=base_frame,
    )


def make_arm_plant(*, time_step=0.0, url=ARM_URL):
    """A finalized MultibodyPlant holding only the arm (gravity off: kinematic use).

    Returns:
        (plant, :class:`ArmHandles`).
    """
    plant = MultibodyPlant(time_step)
    handles = add_arm(plant, url=url)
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
    out = np.array(plant_q if plant_q is not None else plant.GetDefaultPositions(),
                   dtype=float)
    for joint, value in zip(handles.joints, q_arm):
        out[joint.position_start()] = value
    return out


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

    def _set(self, q):
        self._plant.SetPositions(
            self._context, arm_positions_to_plant(self._plant, self._handles, q))

    def probe_tip_position(self, q):
        """p_BT (m)."""
        self._set(q)
        p = self._plant.CalcPointsPositions(
            self._context, self._handles.probe_frame, np.zeros(3),
            self._handles.base_frame)
        return p[:, 0]

    def hand_pose(self, q):
        """X_BH as a RigidTransform."""
        self._set(q)
        return self._plant.CalcRelativeTransform(
            self._context, self._handles.base_frame, self._handles.hand_frame)

    def hand_jacobian(self, q):
        """(6x6) [w_H; v_H] in hand axes from the arm's six joint rates."""
        self._set(q)
        H = self._handles.hand_frame
        J = self._plant.CalcJacobianSpatialVelocity(
            self._context, JacobianWrtVariable.kV, H, np.zeros(3),
            self._handles.base_frame, H)
        return J[:, self._v_index]
