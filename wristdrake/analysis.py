"""Probe-tip error analysis of a run against the ideal motion.

The ideal motion is the hand pose obtained by integrating the commanded twist
exactly (the SE(3) exponential of each constant hand-axes twist) from the initial
pose: no rate limits, no singularity, no joint limits. All lengths in metres,
times in seconds, angles in radians unless a name ends in ``_deg``.

Metrics (:func:`analyze`):

- ``path_deviation_m``: the largest distance from the actual probe tip to the
  ideal tip path (a polyline sampled at period / 8), independent of timing.
- ``lag_s``: the time shift tau that best aligns the actual hand with the ideal
  one delayed by tau (least squares over the samples where the actual hand
  moves; the hand is represented by the probe tip and two points 188 mm along
  X6 and Y6, so a rotation about Z6 counts too). ``None`` when the hand never moves.
- ``max_error_m``: the largest distance between the actual and the ideal tip at
  the same time.
- ``orientation_error_deg``: the largest angle between the actual hand
  orientation and the ideal one at the point of the ideal motion the hand is
  nearest to (timing-independent, like the path deviation).
- ``rate_reversals``: per joint, how often the commanded rate changes sign.
- ``rate_roughness``: per joint, the RMS second difference of the rate divided by
  its limit (0 for a smooth profile, up to 4 for a full +-limit flip every step).
- ``completed``: the hand ends on the ideal path (tip within 5 mm, orientation
  within 2 deg) having reached the ideal motion's end, or having gone as far
  along it as the joint limits allow (a joint at its limit would have to move
  outward to continue).
- ``progress``: the ideal time reached by the end, over the ideal motion's end time.
"""

import math

import numpy as np

from wristdrake import kinematics
from wristdrake import resolved_rate as rr

COMPLETION_TOLERANCE_M = 0.005
COMPLETION_TOLERANCE_DEG = 2.0
DENSE_FACTOR = 8  # ideal samples per control period


def _skew(w):
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def twist_exp(twist, tau):
    """(R, p) of the hand after a constant hand-axes twist for ``tau`` seconds.

    The SE(3) exponential: R = exp([w] tau), p = V(w tau) v tau, in the frame the
    hand had at the start.
    """
    w = np.asarray(twist[:3], dtype=float) * tau
    v = np.asarray(twist[3:], dtype=float) * tau
    theta = float(np.linalg.norm(w))
    W = _skew(w)
    if theta < 1e-9:
        R = np.eye(3) + W + 0.5 * W @ W
        V = np.eye(3) + 0.5 * W + W @ W / 6.0
    else:
        R = (np.eye(3) + math.sin(theta) / theta * W
             + (1.0 - math.cos(theta)) / theta ** 2 * W @ W)
        V = (np.eye(3) + (1.0 - math.cos(theta)) / theta ** 2 * W
             + (theta - math.sin(theta)) / theta ** 3 * W @ W)
    return R, V @ v


def twist_exp_many(twist, taus):
    """:func:`twist_exp` for an array of durations: (N, 3, 3) and (N, 3)."""
    taus = np.asarray(taus, dtype=float).reshape(-1)
    w = np.asarray(twist[:3], dtype=float)
    v = np.asarray(twist[3:], dtype=float)
    speed = float(np.linalg.norm(w))
    W = _skew(w)
    W2 = W @ W
    theta = speed * taus
    with np.errstate(divide="ignore", invalid="ignore"):
        small = theta < 1e-6
        safe = np.where(small, 1.0, theta)
        a = np.where(small, taus, np.sin(safe) / safe * taus)  # coefficient of W
        b = np.where(small, taus ** 2 / 2, (1 - np.cos(safe)) / safe ** 2 * taus ** 2)
        c = np.where(small, taus ** 3 / 6, (safe - np.sin(safe)) / safe ** 3 * taus ** 3)
    eye = np.eye(3)
    R = eye[None] + a[:, None, None] * W[None] + b[:, None, None] * W2[None]
    V_tau = (taus[:, None, None] * eye[None] + b[:, None, None] * W[None]
             + c[:, None, None] * W2[None])
    return R, V_tau @ v


class IdealMotion:
    """The commanded twist schedule integrated exactly from the initial hand pose.

    Args:
        segments: [(start s, twist)] as in the scenario.
        q0: initial joint positions (rad).
        probe_length: the probe along Z6 (m).
    """

    def __init__(self, segments, q0, probe_length=kinematics.PROBE_LENGTH):
        self.probe_length = probe_length
        self._starts = [0.0] + [float(s) for s, _ in segments]
        self._twists = [np.zeros(6)] + [np.asarray(t, dtype=float) for _, t in segments]
        R = kinematics.hand_rotation(q0)
        p = kinematics.wrist_centre_position(q0)
        self._poses = []
        for i, start in enumerate(self._starts):
            self._poses.append((R, p))
            if i + 1 < len(self._starts):
                dR, dp = twist_exp(self._twists[i], self._starts[i + 1] - start)
                R, p = R @ dR, p + R @ dp

    def end_time(self, duration):
        """When the ideal motion stops: the last zero-twist segment's start, else ``duration``."""
        end = duration
        if not np.any(self._twists[-1]):
            # Walk back over trailing zero segments.
            i = len(self._twists) - 1
            while i > 0 and not np.any(self._twists[i]):
                i -= 1
            end = min(duration, self._starts[i + 1] if i + 1 < len(self._starts) else duration)
        return end

    def pose(self, t):
        """(R_BH, p_BW) at time ``t`` (s); before 0 the initial pose."""
        Rs, ps = self.poses([t])
        return Rs[0], ps[0]

    def poses(self, times):
        """Arrays (N, 3, 3) and (N, 3) at ``times`` (s); before 0 the initial pose."""
        times = np.maximum(np.asarray(times, dtype=float).reshape(-1), 0.0)
        seg = np.searchsorted(self._starts, times, side="right") - 1
        Rs = np.empty((len(times), 3, 3))
        ps = np.empty((len(times), 3))
        for i in np.unique(seg):
            sel = seg == i
            R0, p0 = self._poses[i]
            dR, dp = twist_exp_many(self._twists[i], times[sel] - self._starts[i])
            Rs[sel] = R0 @ dR
            ps[sel] = p0 + dp @ R0.T
        return Rs, ps

    def tip(self, times):
        """The ideal probe tip (N, 3) at ``times``."""
        Rs, ps = self.poses(times)
        return ps + Rs[:, :, 2] * self.probe_length


def hand_points(Rs, ps, probe_length=kinematics.PROBE_LENGTH):
    """(N, 3, 3): the probe tip and the points ``probe_length`` along X6 and Y6."""
    return np.stack([ps + Rs[:, :, 2] * probe_length, ps + Rs[:, :, 0] * probe_length,
                     ps + Rs[:, :, 1] * probe_length], axis=1)


def actual_poses(q):
    """(R_BH, p_BW) of each row of joint positions ``q`` (closed form)."""
    Rs = np.array([kinematics.hand_rotation(x) for x in q])
    ps = np.array([kinematics.wrist_centre_position(x) for x in q])
    return Rs, ps


def distance_to_polyline(points, path):
    """For each of ``points`` (N, 3), the distance to the polyline ``path`` (M, 3)."""
    points = np.asarray(points, dtype=float)
    path = np.asarray(path, dtype=float)
    if len(path) == 1:
        return np.linalg.norm(points - path[0], axis=1)
    a = path[:-1]
    ab = path[1:] - a
    denom = np.einsum("ij,ij->i", ab, ab)
    out = np.empty(len(points))
    for k, x in enumerate(points):
        ax = x - a
        s = np.where(denom > 0, np.einsum("ij,ij->i", ax, ab) / np.where(denom > 0, denom, 1), 0)
        s = np.clip(s, 0.0, 1.0)
        d = ax - s[:, None] * ab
        out[k] = math.sqrt(float(np.min(np.einsum("ij,ij->i", d, d))))
    return out


def nearest_samples(points, reference, chunk=64):
    """For each of ``points`` (N, K, 3), the index of the nearest ``reference`` (M, K, 3)."""
    a = np.asarray(points, dtype=float).reshape(len(points), -1)
    b = np.asarray(reference, dtype=float).reshape(len(reference), -1)
    out = np.empty(len(a), dtype=int)
    for i in range(0, len(a), chunk):
        d2 = np.sum((a[i:i + chunk, None, :] - b[None, :, :]) ** 2, axis=2)
        out[i:i + chunk] = np.argmin(d2, axis=1)
    return out


def rotation_angle(Ra, Rb):
    """Angle (rad) of the rotation Ra^T Rb, for stacks of rotations."""
    M = np.einsum("nji,njk->nik", Ra, Rb)
    c = (np.trace(M, axis1=1, axis2=2) - 1.0) / 2.0
    return np.arccos(np.clip(c, -1.0, 1.0))


def estimate_lag(times, actual_points, ideal_points_at, period, *, moving_fraction=0.1):
    """The shift tau (s) minimising the mean squared distance of actual(t) to ideal(t - tau).

    Args:
        times: sample times (s).
        actual_points: (N, K, 3) points of the actual hand at ``times``.
        ideal_points_at: function of an array of times -> (N, K, 3) ideal points.
        period: sample period (s), sets the search resolution.
        moving_fraction: samples count when the actual points move faster than
            this fraction of their fastest motion.

    Returns:
        tau in seconds, or None if the actual hand never moves.
    """
    times = np.asarray(times, dtype=float)
    pts = np.asarray(actual_points, dtype=float).reshape(len(times), -1)
    if len(times) < 2:
        return None
    speed = np.linalg.norm(np.diff(pts, axis=0), axis=1) / np.diff(times)
    if not np.any(speed > 1e-9):
        return None
    moving = np.zeros(len(times), dtype=bool)
    fast = speed > moving_fraction * speed.max()
    moving[1:] |= fast
    moving[:-1] |= fast
    t_m = times[moving]
    a_m = pts[moving]

    def cost(tau):
        ideal = ideal_points_at(t_m - tau).reshape(len(t_m), -1)
        return float(np.mean(np.sum((a_m - ideal) ** 2, axis=1)))

    span = times[-1] - times[0]
    grid = np.arange(-0.25 * span, span + period / 4, period / 4)
    costs = [cost(tau) for tau in grid]
    i = int(np.argmin(costs))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    g = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = lo, hi
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = cost(c), cost(d)
    for _ in range(40):
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = cost(c)
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = cost(d)
    return 0.5 * (a + b)


def rate_reversals(v, limits, rel_tolerance=1e-9):
    """Per joint, the number of sign changes of the rate (rates below tolerance skipped)."""
    v = np.asarray(v, dtype=float)
    out = []
    for j in range(v.shape[1]):
        x = v[:, j]
        x = x[np.abs(x) > rel_tolerance * limits[j]]
        out.append(int(np.sum(np.sign(x[1:]) != np.sign(x[:-1]))) if len(x) > 1 else 0)
    return out


def rate_roughness(v, limits):
    """Per joint, RMS of the rate's second difference over its limit."""
    v = np.asarray(v, dtype=float)
    if len(v) < 3:
        return [0.0] * v.shape[1]
    d2 = v[2:] - 2.0 * v[1:-1] + v[:-2]
    return [float(np.sqrt(np.mean(d2[:, j] ** 2)) / limits[j]) for j in range(v.shape[1])]


def blocked_by_limits(q, twist, lower, upper, tolerance=1e-9):
    """True when continuing ``twist`` at ``q`` needs a joint at its limit to move outward."""
    p = rr.StepParameters(
        method="resolved_rate", dead_band=1e-5, coordination_band=1e-6,
        rate_limits=(1e9,) * 6, lower=tuple(lower), upper=tuple(upper), period=1.0)
    out = rr.solve_step(q, twist, p, rr.StepMemory())
    rates = out.rates
    if not np.any(rates):
        return False
    big = 1e-6 * np.max(np.abs(rates))
    for i in range(6):
        if q[i] >= upper[i] - tolerance and rates[i] > big:
            return True
        if q[i] <= lower[i] + tolerance and rates[i] < -big:
            return True
    return False


def analyze(log):
    """The metrics of a :class:`wristdrake.simulation.RunLog` (a dict, JSON-ready)."""
    scenario = log.scenario
    h = scenario.controller.period
    limits = np.asarray(scenario.controller.rate_limits, dtype=float)
    ideal = IdealMotion(scenario.command_segments(), log.q[0])
    L = ideal.probe_length

    t_end = float(log.t[-1])
    dense_t = np.linspace(0.0, t_end, int(round(t_end / h)) * DENSE_FACTOR + 1)
    R_i, p_i = ideal.poses(dense_t)
    tip_i = p_i + R_i[:, :, 2] * L
    pts_i = hand_points(R_i, p_i, L)

    R_a, p_a = actual_poses(log.q)
    pts_a = hand_points(R_a, p_a, L)
    tip_a = log.tip

    deviation = distance_to_polyline(tip_a, tip_i)
    # Nearest point of the ideal motion for each sample (hand points).
    match = nearest_samples(pts_a, pts_i)
    orientation = rotation_angle(R_a, R_i[match])

    ideal_same_time = ideal.tip(log.t)
    error = np.linalg.norm(tip_a - ideal_same_time, axis=1)

    def ideal_points_at(times):
        Rs, ps = ideal.poses(times)
        return hand_points(Rs, ps, L)

    lag = estimate_lag(log.t, pts_a, ideal_points_at, h)

    # Completion: where the run ends along the ideal motion.
    ideal_end = ideal.end_time(scenario.duration)
    s_end = float(dense_t[match[-1]])
    on_path = (deviation[-1] <= COMPLETION_TOLERANCE_M
               and math.degrees(orientation[-1]) <= COMPLETION_TOLERANCE_DEG)
    reached = s_end >= ideal_end - 2 * h
    final_twist = np.asarray(scenario.command_segments()[-1][1], dtype=float)
    blocked = bool(on_path and not reached and blocked_by_limits(
        log.q[-1], final_twist, log.lower, log.upper))
    completed = bool(on_path and (reached or blocked))

    return {
        "path_deviation_m": float(np.max(deviation)),
        "lag_s": None if lag is None else float(lag),
        "max_error_m": float(np.max(error)),
        "orientation_error_deg": float(np.degrees(np.max(orientation))),
        "rate_reversals": rate_reversals(log.v, limits),
        "rate_roughness": rate_roughness(log.v, limits),
        "completed": completed,
        "stopped_by_joint_limit": blocked,
        "progress": float(min(1.0, s_end / ideal_end)) if ideal_end > 0 else 1.0,
        "max_rate_ratio": float(np.max(np.abs(log.v) / limits)),
        "final_positions_deg": [float(x) for x in np.degrees(log.q[-1])],
    }
