"""limit_aware never reaches a limit, also for a joint whose canonical angle has an offset.

The ABB IRB 2400's joint 3 has a canonical offset of pi/2: theta3 = q3 + pi/2 rounds
to 2.2e-16 rad, so distances to the limit measured in canonical angles vanished
while q3 was still 8 ulps (5.6e-17 rad) away, and the quarter-of-the-room step
became the whole room (found by the invariant property test). The rooms are now
measured in the model's joints (resolved_rate.canonical_rooms).
"""

import math

import numpy as np
import pytest

from wristdrake.arms import model as arm
from wristdrake.control import controller as ctl
from wristdrake.control import resolved_rate as rr
from wristdrake.simulation import loop


def abb_kinematics():
    plant, handles = arm.make_arm_plant(
        url="package://wristdrake/abb_irb2400.urdf", spec=arm.ArmSpec(hand_frame="tool0")
    )
    return arm.fit_arm_kinematics(plant, handles)


def test_a_joint_with_an_offset_approaches_its_limit_without_reaching_it():
    kin = abb_kinematics()
    assert kin.offsets[2] != 0.0  # joint 3 has a canonical offset (-pi/2)
    d = math.radians(3.0)
    config = ctl.ControllerConfig(
        method="resolved_rate",
        integrator="ab2",
        limit_aware=True,
        rate_limits=(1.0,) * 6,
        dead_band=0.1,
        period=1 / 64,
        position_lower=(-d,) * 6,
        position_upper=(d,) * 6,
        arm=kin,
    )
    trace = loop.run_loop(np.zeros(6), [(0.0, np.array([0.0, 0, 0, 0.5, 0, 0]))], config, 600)
    margin = trace.q[:, 2] + d  # joint 3 moves toward its lower limit
    # limit_aware: every step stays strictly inside (the docstring of limit_scale) ...
    assert np.all(margin > 0.0), int(np.argmin(margin > 0.0))
    # ... while the joint really arrives (rr.limit_step: at rest LIMIT_MARGIN inside).
    assert margin[-1] == pytest.approx(rr.LIMIT_MARGIN, rel=1e-6)


def test_canonical_rooms_are_the_model_distances_swapped_by_the_sign():
    # Source: theta = sign q - offset, so a joint of sign -1 moves toward its
    # canonical upper limit as q moves toward the model's lower one.
    p = ctl.ControllerConfig()
    kin = p.arm
    q = np.array([0.1, -0.2, 0.3, -0.4, 0.5, -0.6])
    up, down = rr.canonical_rooms(q, p)
    np.testing.assert_array_equal(up, np.array(p.position_upper) - q)
    np.testing.assert_array_equal(down, q - np.array(p.position_lower))
    import dataclasses

    flipped = dataclasses.replace(kin, signs=(-1.0, 1.0, 1.0, 1.0, 1.0, -1.0))
    pf = dataclasses.replace(p, arm=flipped)
    up_f, down_f = rr.canonical_rooms(q, pf)
    np.testing.assert_array_equal(up_f[[0, 5]], down[[0, 5]])
    np.testing.assert_array_equal(down_f[[0, 5]], up[[0, 5]])
    np.testing.assert_array_equal(up_f[1:5], up[1:5])
