"""Rate-limiting borderlines of the resolved-rate wrist (paper eqs. 9-12, fig. 3).

For a wrist at (theta5, theta6) and a pure rotation command about X6 or Y6 of the
hand (w123 = 0), each function gives the largest |command| that the resolved-rate
equations (eqs. 3-5) turn into a rate of joint 4 or 6 within its limit, as a
fraction of that limit: a larger command is rate limited (and, with the paper's
steps 1-3, scaled down). Angles in radians; the results are dimensionless
(multiply by M4 or M6 for rad/s). ``inf`` where the command does not reach the
joint at all (cos theta6 = 0 for wx, sin theta6 = 0 for wy).

- :func:`wx_joint4` (eq. 9, fig. 3a):  |wx_c| / M4 = |sin theta5 / cos theta6|
- :func:`wx_joint6` (eq. 10, fig. 3b): |wx_c| / M6 = |tan theta5 / cos theta6|
- :func:`wy_joint4` (eq. 11, fig. 3c): |wy_c| / M4 = |sin theta5 / sin theta6|
- :func:`wy_joint6` (eq. 12, fig. 3d): |wy_c| / M6 = |tan theta5 / sin theta6|

With ``dead_band`` eta > 0, sin theta5 is replaced as the controller does (eq. 6:
|sin theta5| < eta counts as eta), so the functions stay finite at theta5 = 0.

:func:`largest_unscaled_command` combines them with joint 5 (eq. 3: theta5_dot =
wx sin theta6 + wy cos theta6) into the largest command, in rad/s, that the
controller passes unscaled.

Worked example (the paper's, fig. 3a): at theta6 = 0 and theta5 = 10 deg, rate
limiting on joint 4 starts above about 17 % of M4:

>>> import math
>>> round(wx_joint4(math.radians(10), 0.0), 4)
0.1736

and fig. 3d: M6 = 0.5 rad/s, theta6 = 90 deg, theta5 = 12 deg allows |wy_c| up to
about 0.1 rad/s:

>>> round(0.5 * wy_joint6(math.radians(12), math.radians(90)), 4)
0.1063
"""

import numpy as np

from wristdrake.control.config import is_number

AXES = ("wx", "wy")


def _sin5(theta5, dead_band):
    if not (is_number(dead_band) and 0.0 <= dead_band < 1.0):
        raise ValueError(f"dead_band must be in [0, 1), got {dead_band!r}")
    s5 = np.abs(np.sin(np.asarray(theta5, dtype=float)))
    return np.maximum(s5, dead_band)


def _ratio(numerator, denominator):
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(
            denominator > 0.0, numerator / np.where(denominator > 0.0, denominator, 1.0), np.inf
        )
    return float(out) if out.ndim == 0 else out


def _abs_cos(theta):
    c = np.abs(np.cos(np.asarray(theta, dtype=float)))
    return np.where(c < 1e-12, 0.0, c)


def _abs_sin(theta):
    s = np.abs(np.sin(np.asarray(theta, dtype=float)))
    return np.where(s < 1e-12, 0.0, s)


def wx_joint4(theta5, theta6, *, dead_band=0.0):
    """Eq. 9: the largest |wx_c| / M4 without rate limiting on joint 4."""
    return _ratio(_sin5(theta5, dead_band), _abs_cos(theta6))


def wx_joint6(theta5, theta6, *, dead_band=0.0):
    """Eq. 10: the largest |wx_c| / M6 without rate limiting on joint 6."""
    return _ratio(_sin5(theta5, dead_band), _abs_cos(theta5) * _abs_cos(theta6))


def wy_joint4(theta5, theta6, *, dead_band=0.0):
    """Eq. 11: the largest |wy_c| / M4 without rate limiting on joint 4."""
    return _ratio(_sin5(theta5, dead_band), _abs_sin(theta6))


def wy_joint6(theta5, theta6, *, dead_band=0.0):
    """Eq. 12: the largest |wy_c| / M6 without rate limiting on joint 6."""
    return _ratio(_sin5(theta5, dead_band), _abs_cos(theta5) * _abs_sin(theta6))


# Fig. 3 panel -> (function, command axis, joint, equation number).
PANELS = {
    "a": (wx_joint4, "wx", 4, 9),
    "b": (wx_joint6, "wx", 6, 10),
    "c": (wy_joint4, "wy", 4, 11),
    "d": (wy_joint6, "wy", 6, 12),
}


def borderline(axis, joint, theta5, theta6, *, dead_band=0.0):
    """The borderline of command ``axis`` ("wx" or "wy") on ``joint`` (4 or 6)."""
    for function, a, j, _ in PANELS.values():
        if a == axis and j == joint:
            return function(theta5, theta6, dead_band=dead_band)
    if axis not in AXES:
        raise ValueError(f"axis must be one of {', '.join(AXES)}; got {axis!r}")
    raise ValueError(f"joint must be 4 or 6, got {joint!r}")


def largest_unscaled_command(axis, theta5, theta6, rate_limits, *, dead_band=0.0):
    """The largest |command| (rad/s) about ``axis`` that no wrist rate limit scales.

    The least of the joint-4 and joint-6 borderlines times M4 and M6 and of joint
    5's own bound M5 / |sin theta6| (wx) or M5 / |cos theta6| (wy) (eq. 3).

    Args:
        axis: "wx" or "wy" (a pure rotation command about X6 or Y6).
        theta5, theta6: wrist angles (rad), scalars.
        rate_limits: M_i, six (rad/s); only M4, M5 and M6 matter.
        dead_band: eta of eq. 6 (0 for the paper's equations as written).
    """
    if axis not in AXES:
        raise ValueError(f"axis must be one of {', '.join(AXES)}; got {axis!r}")
    limits = np.asarray(rate_limits, dtype=float)
    if limits.shape != (6,) or not np.all(limits > 0):
        raise ValueError(f"rate_limits must be six positive numbers, got {rate_limits!r}")
    m4, m5, m6 = limits[3], limits[4], limits[5]
    j5 = _ratio(1.0, float(_abs_sin(theta6) if axis == "wx" else _abs_cos(theta6)))
    return float(
        min(
            m4 * borderline(axis, 4, theta5, theta6, dead_band=dead_band),
            m6 * borderline(axis, 6, theta5, theta6, dead_band=dead_band),
            m5 * j5,
        )
    )


def percent(fraction):
    """A borderline as the paper plots it (percent of the joint's limit)."""
    return 100.0 * np.asarray(fraction, dtype=float)
