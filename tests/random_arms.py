"""Arms of the class generated at random (URDF text), for the tests of arms/ and station/."""

import math

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix


def _rotation(axis, angle):
    return (
        RotationMatrix.MakeZRotation(angle)
        if axis == "z"
        else (RotationMatrix.MakeYRotation(angle))
    )


def _origin(X):
    rpy = RollPitchYaw(X.rotation())
    xyz = " ".join(f"{v:.17g}" for v in X.translation())
    return (
        f'<origin xyz="{xyz}" rpy="{rpy.roll_angle():.17g} {rpy.pitch_angle():.17g} '
        f'{rpy.yaw_angle():.17g}"/>'
    )


def random_arm_urdf(seed, *, joint5_tilt=0.0, wrist_gap=0.0, prismatic=False, seventh=False):
    """A URDF of a random arm of the class: random OPW lengths, axis signs, zero offsets,
    link frames, base pose, hand frame and names (the canonical chain of kinematics.py
    built from transforms, then every frame turned at random). The keyword arguments
    break the class on purpose."""
    rng = np.random.default_rng(seed)
    a1, a2, b = rng.uniform(-0.15, 0.15, 3)
    c1, c2, c3 = rng.uniform(0.3, 0.8, 3)
    theta_ref = np.concatenate(
        [rng.uniform(-1.0, 1.0, 4), rng.uniform(-0.8, 0.8, 1), rng.uniform(-1.0, 1.0, 1)]
    )
    signs = rng.choice([-1.0, 1.0], 6)
    axes = ["z", "y", "y", "z", "y", "z"]
    fixed = [
        RigidTransform(),
        RigidTransform([a1, b, c1]),
        RigidTransform([0, 0, c2]),
        RigidTransform([a2, 0, c3]),
        RigidTransform([wrist_gap, 0.0, 0.0]),
        RigidTransform(),
    ]
    G = [
        RigidTransform(RotationMatrix(RollPitchYaw(rng.uniform(-math.pi, math.pi, 3))))
        for _ in range(6)
    ]
    X_BO = RigidTransform(
        RotationMatrix(RollPitchYaw(rng.uniform(-0.5, 0.5, 3))), rng.uniform(-0.2, 0.2, 3)
    )
    names = [f"{w}_{i}" for i, w in enumerate(rng.choice(["ax", "rot", "j", "gelenk"], 6))]
    links = ["foot"] + [f"seg{i}" for i in range(1, 7)]
    out = ['<?xml version="1.0"?>', '<robot name="random_arm">']
    for link in links + ["flange"] + (["extra"] if seventh else []):
        out.append(
            f'<link name="{link}"><inertial><mass value="1"/>'
            f'<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>'
            f"</inertial></link>"
        )
    previous = X_BO.inverse() if False else None  # noqa: F841 (documentation only)
    for i in range(6):
        rot = RigidTransform(_rotation(axes[i], theta_ref[i]))
        tilt = (
            RigidTransform(RotationMatrix.MakeXRotation(joint5_tilt))
            if i == 4
            else (RigidTransform())
        )
        parent_G = RigidTransform() if i == 0 else G[i - 1]
        base = X_BO if i == 0 else RigidTransform()
        origin = base @ parent_G.inverse() @ fixed[i] @ tilt @ rot @ G[i]
        axis = (
            G[i]
            .rotation()
            .inverse()
            .multiply(np.array([0, 0, 1.0]) if axes[i] == "z" else np.array([0, 1.0, 0]))
            * signs[i]
        )
        kind = "prismatic" if prismatic and i == 2 else "revolute"
        lo, hi = (-2.0, 2.0) if i == 4 else (-3.0, 3.0)
        out.append(
            f'<joint name="{names[i]}" type="{kind}"><parent link="{links[i]}"/>'
            f'<child link="{links[i + 1]}"/>{_origin(origin)}'
            f'<axis xyz="{axis[0]:.17g} {axis[1]:.17g} {axis[2]:.17g}"/>'
            f'<limit lower="{lo}" upper="{hi}" effort="0" velocity="1.0"/></joint>'
        )
    X_6H = RigidTransform(
        RotationMatrix(RollPitchYaw(rng.uniform(-math.pi, math.pi, 3))), rng.uniform(-0.1, 0.1, 3)
    )
    out.append(
        f'<joint name="to_flange" type="fixed"><parent link="seg6"/>'
        f'<child link="flange"/>{_origin(X_6H)}</joint>'
    )
    if seventh:
        out.append(
            '<joint name="extra_joint" type="revolute"><parent link="flange"/>'
            '<child link="extra"/><axis xyz="0 0 1"/>'
            '<limit lower="-1" upper="1" effort="0" velocity="1"/></joint>'
        )
    out.append("</robot>")
    offsets = -theta_ref
    return "\n".join(out), names, signs, offsets
