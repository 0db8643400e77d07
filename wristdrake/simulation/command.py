"""The command source: the twist schedule as a Drake TrajectorySource of a
zero-order hold, and the equivalent LeafSystem :class:`TwistSchedule` (the segment
in force looked up by :mod:`wristdrake.scenarios.schedule`)."""

import numpy as np
from pydrake.systems.framework import LeafSystem
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from wristdrake.scenarios.schedule import schedule_arrays, twist_in_force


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
        self._set_segments(segments)
        self.DeclareVectorOutputPort("commanded_twist", 6, self._calc)

    def _set_segments(self, segments):
        self._starts, self._twists = schedule_arrays(segments)

    def twist_at(self, t):
        """The commanded twist at time ``t`` (s) (:func:`wristdrake.scenarios.twist_in_force`)."""
        return twist_in_force(self._starts, self._twists, t)

    def _calc(self, context, output):
        output.SetFromVector(self.twist_at(context.get_time()))


def schedule_trajectory(segments):
    """The piecewise-constant twist of ``segments`` as a zero-order-hold trajectory.

    The value is exactly :meth:`TwistSchedule.twist_at`'s at every time: zero
    before the first start, segment i from its start (inclusive: at the start
    time itself the new segment's value, as ``side="right"``) until the next
    start, the last one held for ever. Of several segments with the same start
    the last one wins, as in :class:`TwistSchedule`. Starts one ulp apart are
    kept apart (Drake's segment search is exact at the breaks).

    Args:
        segments: a list of (start time in seconds, six-vector twist
            [wx, wy, wz, vx, vy, vz] in rad/s and m/s, hand axes).

    Returns:
        A ``PiecewisePolynomial`` (6 rows).

    Raises:
        ValueError: starts that decrease or are not finite.
    """
    starts = [float(s) for s, _ in segments]
    if not all(np.isfinite(starts)):
        raise ValueError(f"command segment starts must be finite, got {starts!r}")
    starts, twists = schedule_arrays(segments)
    if not len(starts):
        return PiecewisePolynomial(np.zeros((6, 1)))
    kept_starts, kept = [], []
    for start, twist in zip(starts.tolist(), twists):
        if kept_starts and start == kept_starts[-1]:
            kept[-1] = twist  # the later of two equal starts wins
        else:
            kept_starts.append(start)
            kept.append(twist)
    first, last = kept_starts[0], kept_starts[-1]
    # A zero segment before the first start and a break after the last (a
    # zero-order hold ignores its last sample and holds the segment before it).
    breaks = [first - max(1.0, abs(first))] + kept_starts + [last + max(1.0, abs(last))]
    samples = np.column_stack([np.zeros(6)] + kept + [kept[-1]])
    return PiecewisePolynomial.ZeroOrderHold(breaks, samples)


def make_command_source(segments):
    """The scenario's operator: a Drake ``TrajectorySource`` of :func:`schedule_trajectory`.

    C++, so no Python call per step; its one output is the commanded twist (6),
    exactly :meth:`TwistSchedule.twist_at` at every time.
    :func:`set_command_segments` gives it new segments without a rebuild.
    """
    return TrajectorySource(schedule_trajectory(segments))


def command_output(system):
    """The commanded-twist output port of a command system: a TrajectorySource's one
    output, or the ``commanded_twist`` port of any other (a TwistSchedule, an operator)."""
    if isinstance(system, TrajectorySource):
        return system.get_output_port()
    return system.GetOutputPort("commanded_twist")


def set_command_segments(system, segments):
    """Give a built command system (a TrajectorySource or a :class:`TwistSchedule`)
    new ``segments``; the diagram need not be rebuilt.

    Raises:
        ValueError: another kind of command system (an operator), or bad segments.
    """
    if isinstance(system, TrajectorySource):
        system.UpdateTrajectory(schedule_trajectory(segments))
    elif isinstance(system, TwistSchedule):
        system._set_segments(segments)
    else:
        raise ValueError(f"the command system {system.get_name()!r} takes no segments")
