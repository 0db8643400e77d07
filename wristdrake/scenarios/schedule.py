"""The piecewise-constant twist schedule: which segment is in force at a time.

A schedule is a list of segments (start time in seconds, six-vector twist
[wx, wy, wz, vx, vy, vz] in rad/s and m/s, hand axes); each holds from its start
until the next one starts, the last one for ever. At a start time itself the new
segment is in force; of several segments with the same start the last one wins;
before the first start the twist is zero. The command source
(:mod:`wristdrake.simulation.command`), the ideal motion
(:mod:`wristdrake.analysis.metrics`) and the
soak (:mod:`wristdrake.apps.soak`) all look segments up here.

>>> starts, twists = schedule_arrays([(0.0, [0.5, 0, 0, 0, 0, 0]), (2.0, [0] * 6)])
>>> segment_in_force(starts, [-1.0, 0.0, 1.999, 2.0, 9.0]).tolist()
[-1, 0, 0, 1, 1]
>>> twist_in_force(starts, twists, 1.0).tolist()
[0.5, 0.0, 0.0, 0.0, 0.0, 0.0]
"""

import numpy as np


def schedule_arrays(segments):
    """``segments`` as arrays: (starts (N,) in s, twists (N, 6) in rad/s and m/s).

    Raises:
        ValueError: starts that decrease.
    """
    starts = [float(s) for s, _ in segments]
    if any(b < a for a, b in zip(starts, starts[1:])):
        raise ValueError(f"command segment starts must not decrease, got {starts!r}")
    twists = np.array([np.asarray(t, dtype=float).reshape(6) for _, t in segments]).reshape(-1, 6)
    return np.array(starts), twists


def segment_in_force(starts, t):
    """The index of the segment in force at ``t`` (s): the last one started at or
    before ``t``; -1 before the first start.

    Args:
        starts: the segments' starts (s), not decreasing.
        t: a time or an array of times (s).

    Returns:
        An integer, or an integer array shaped as ``t``.
    """
    return np.searchsorted(starts, t, side="right") - 1


def twist_in_force(starts, twists, t):
    """The twist in force at ``t`` (s): (6,) for a time, (N, 6) for N times; zero
    before the first start (rad/s, m/s).

    Args:
        starts, twists: as :func:`schedule_arrays` returns them.
        t: a time or an array of times (s).
    """
    i = segment_in_force(starts, t)
    if np.ndim(i) == 0:
        return np.zeros(6) if i < 0 else twists[i]
    out = np.zeros((len(i), 6))
    held = i >= 0
    out[held] = twists[i[held]]
    return out
