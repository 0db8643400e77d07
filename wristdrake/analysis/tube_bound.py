"""Whether any controller can pass the singularity without lag inside the tube.

An upper bound for ``controller.singular_tolerance`` (docs/sweeps.md): a start is
*possible* unless no motion of joint 4 within its rate limit lets the hand stay
within eps of the commanded path while keeping (all but ``lag_s`` of) the command's
speed. It rests on one fact of the Z-Y-Z wrist: the hand's Z6 lies, in the
forearm's axes (joint 4's axis along Z), on the great circle through that axis at
azimuth theta4, whatever joints 5 and 6 do; the orientation deviation is at least
the angle between the hand's Z6 and the reference's, so at least the distance from
the reference's Z6 to that circle, asin |z . (-sin theta4, cos theta4, 0)|.

Everything else is left free (joints 5 and 6 at any rate, the roll about Z6, the
integrator, the control period), so the bound is optimistic: a start it calls
impossible lags for every controller in the tube; one it calls possible may still
lag for all of them. It works on a grid of joint 4's angle (``resolution``) and of
time (``dt``), each rounded in the hand's favour.
"""

import math

import numpy as np

from wristdrake.arms import kinematics

# Grid of joint 4's angle (rad) and of time (s): 1e-3 rad, 1/128 s (a quarter of the
# paper's control period).
RESOLUTION_RAD = 1e-3
TIME_STEP_S = 1.0 / 128.0


def reference_z6(q0, w, times):
    """The reference's Z6 in the forearm's axes, A^T R0 exp(t [w]x) e_z, at ``times``
    (joints 1-3 still; Rodrigues' formula about w)."""
    w = np.asarray(w, dtype=float)
    size = float(np.linalg.norm(w))
    e_z = np.array([0.0, 0.0, 1.0])
    angle = np.asarray(times, dtype=float)[:, None] * size
    if size == 0.0:
        z6 = np.tile(e_z, (len(angle), 1))
    else:
        u = w / size
        z6 = e_z * np.cos(angle) + np.cross(u, e_z) * np.sin(angle)
        z6 = z6 + np.outer(1.0 - np.cos(angle[:, 0]), u * u[2])
    A_T = kinematics.hand_rotation([q0[0], q0[1], q0[2], 0.0, 0.0, 0.0]).T
    R0 = kinematics.hand_rotation(q0)
    return (A_T @ R0 @ z6.T).T


def tube_no_lag_possible(
    q0,
    w,
    eps,
    rate_limit4,
    until_s,
    lag_s=0.0,
    lower4=-math.inf,
    upper4=math.inf,
    resolution=RESOLUTION_RAD,
    dt=TIME_STEP_S,
):
    """Whether joint 4 can move so that the hand stays within ``eps`` of the path.

    Args:
        q0: the start, six canonical joint angles (rad; the Z-Y-Z wrist of
            ``kinematics.hand_rotation``).
        w: the commanded rotation in hand axes (rad/s), joints 1-3 still.
        eps: the tube's half-width (rad, >= 0).
        rate_limit4: joint 4's rate limit (rad/s, > 0).
        until_s: the ideal time the hand must reach (s).
        lag_s: the lag allowed on reaching it (s; the issue's "no lag" is two
            control steps, 2/32 s).
        lower4, upper4: joint 4's position limits (rad).

    Raises:
        ValueError: a value out of its range (named), or q0[3] outside joint 4's
            limits.

    Returns:
        True for eps >= pi/2 (every Z6 lies within pi/2 of every such circle).
        False when no joint 4 motion within its rate and position limits keeps the
        hand's Z6 within eps of the reference's on the way to ideal time
        ``until_s`` with at most ``lag_s`` of lag; True otherwise.
    """
    q0 = np.asarray(q0, dtype=float)
    w = np.asarray(w, dtype=float)
    if q0.shape != (6,) or not np.all(np.isfinite(q0)):
        raise ValueError(f"q0 must be six finite angles (rad), got {q0!r}")
    if w.shape != (3,) or not np.all(np.isfinite(w)):
        raise ValueError(f"w must be three finite rates (rad/s), got {w!r}")
    for name, value, low in (
        ("eps", eps, 0.0),
        ("until_s", until_s, 0.0),
        ("lag_s", lag_s, 0.0),
    ):
        if not (math.isfinite(value) and value >= low):
            raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    for name, value in (("rate_limit4", rate_limit4), ("resolution", resolution), ("dt", dt)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    if not (lower4 <= q0[3] <= upper4):
        raise ValueError(
            f"q0[3] = {q0[3]!r} must lie within [lower4, upper4] = [{lower4!r}, {upper4!r}]"
        )
    if eps >= math.pi / 2:
        return True  # every Z6 lies within pi/2 of every great circle through the pole
    lags = int(round(lag_s / dt))
    steps = int(math.ceil((until_s + lag_s) / dt - 1e-9))
    # Joint 4 within 2 pi of its start covers every great circle twice (the circle of
    # theta4 is the one of theta4 + pi), so the grid need not reach farther.
    span = min(rate_limit4 * steps * dt, 2 * math.pi) + 2 * resolution
    grid = q0[3] + np.arange(-span, span + resolution / 2, resolution)
    inside = (grid >= lower4 - resolution) & (grid <= upper4 + resolution)
    normals = np.stack([-np.sin(grid), np.cos(grid)], axis=1)
    z = reference_z6(q0, w, np.arange(steps + 1) * dt)
    reach = np.zeros((lags + 1, len(grid)), dtype=bool)
    reach[0, int(np.argmin(np.abs(grid - q0[3])))] = True
    widen = int(math.ceil(rate_limit4 * dt / resolution))
    sin_eps = math.sin(eps)
    for step in range(1, steps + 1):
        # Joint 4 moves up to its rate for dt: widen each reachable set by that many
        # cells, as a sum of shifts 1, 2, 4, ... (each widening adds its width).
        grown = reach.copy()
        left, shift = widen, 1
        while left > 0:
            k = min(shift, left)
            before = grown.copy()
            grown[:, k:] |= before[:, :-k]
            grown[:, :-k] |= before[:, k:]
            left -= k
            shift *= 2
        new = grown.copy()
        new[1:] |= grown[:-1]  # or the reference waits for dt (one more dt of lag)
        for j in range(lags + 1):
            sigma = step - j  # the reference's ideal time, in steps of dt
            if sigma < 0:
                new[j] = False
                continue
            zs = z[sigma]
            tilt = math.sqrt(max(0.0, 1.0 - zs[2] * zs[2]))
            # Rounded in the hand's favour: half a cell of joint 4 moves the
            # circle by at most tilt * resolution / 2 there.
            near = np.abs(normals @ zs[:2]) <= sin_eps + tilt * resolution
            new[j] &= near & inside
        reach = new
        if not reach.any():
            return False
    return bool(reach.any())
