"""Small LeafSystems: the command schedule and the probe-tip position."""

import numpy as np

from pydrake.systems.framework import LeafSystem

from wristdrake import arm


class TwistSchedule(LeafSystem):
    """A piecewise-constant hand twist, the scenario's operator.

    .. pydrake_system::

        name: TwistSchedule
        output_ports:
        - commanded_twist

    Args:
        segments: a list of (start time in seconds, six-vector twist
            [wx, wy, wz, vx, vy, vz] in rad/s and m/s, hand axes); each holds
            from its start until the next one starts. Before the first start
            the twist is zero.
    """

    def __init__(self, segments):
        super().__init__()
        starts = [float(s) for s, _ in segments]
        if any(b < a for a, b in zip(starts, starts[1:])):
            raise ValueError(f"command segment starts must not decrease, got {starts!r}")
        self._starts = np.array(starts)
        self._twists = np.array([np.asarray(t, dtype=float).reshape(6) for _, t in segments]
                                ).reshape(-1, 6)
        self.DeclareVectorOutputPort("commanded_twist", 6, self._calc)

    def twist_at(self, t):
        """The commanded twist at time ``t`` (s)."""
        i = np.searchsorted(self._starts, t, side="right") - 1
        return np.zeros(6) if i < 0 else self._twists[i]

    def _calc(self, context, output):
        output.SetFromVector(self.twist_at(context.get_time()))


class ProbeTipPosition(LeafSystem):
    """p_BT, the probe tip in the arm's base frame, from the plant's kinematics.

    .. pydrake_system::

        name: ProbeTipPosition
        input_ports:
        - joint_positions
        output_ports:
        - probe_tip_position

    Args:
        plant: a finalized MultibodyPlant holding the arm.
        handles: the :class:`wristdrake.arm.ArmHandles` of that arm.
    """

    def __init__(self, plant, handles):
        super().__init__()
        self._kinematics = arm.PlantKinematics(plant, handles)
        self._q_input = self.DeclareVectorInputPort("joint_positions", 6)
        self.DeclareVectorOutputPort("probe_tip_position", 3, self._calc)

    def _calc(self, context, output):
        output.SetFromVector(self._kinematics.probe_tip_position(self._q_input.Eval(context)))
