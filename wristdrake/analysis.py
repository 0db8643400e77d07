"""Probe-tip error analysis of a run against the ideal motion.

The ideal motion is the hand pose obtained by integrating the commanded twist
exactly (the SE(3) exponential of each constant hand-axes twist) from the initial
pose: no rate limits, no singularity, no joint limits. All lengths in metres,
times in seconds, angles in radians unless a name ends in ``_deg``.

:func:`analyze` takes a :class:`wristdrake.simulation.RunLog`; :func:`analyze_run`
takes plain arrays (a log of one's own: times, joint angles, joint rates and the
commanded twist schedule). Both return the same JSON-ready dict:

- ``path_deviation_m``: the largest distance from the actual probe tip to the
  ideal tip path (a polyline sampled at period / 8), independent of timing.
- ``final_deviation_m``: the same distance at the last sample (what is left of
  the uncommanded motion at the end).
- ``lag_s``: the time shift tau that best aligns the actual hand with the ideal
  one delayed by tau (least squares over the samples where the actual hand
  moves; the hand is represented by the probe tip and two points 188 mm along
  X6 and Y6, so a rotation about Z6 counts too). ``None`` when the hand never moves.
- ``max_error_m``: the largest distance between the actual and the ideal tip at
  the same time.
- ``orientation_error_deg``: the largest angle between the actual hand
  orientation and the ideal one at the point of the ideal motion the hand is
  nearest to (timing-independent, like the path deviation).
- ``rate_reversals``: per joint, how often the commanded rate changes sign
  (rates below :data:`REVERSAL_TOLERANCE` of the joint's limit have no sign and
  are skipped, so numerical noise around zero does not count).
- ``rate_roughness``: per joint, the RMS second difference of the rate divided by
  its limit (0 for a smooth profile, up to 4 for a full +-limit flip every step).
- ``rate_high_frequency``: per joint, the largest step-to-step change of the rate
  that the next step reverses, over twice the limit: 1 for a full +-limit flip
  every step (an oscillation at the Nyquist frequency 1 / (2 period)), 0 for a
  smooth, ramped or stepwise profile, about A / (2 M) for a sine of amplitude A
  at a quarter of the sampling frequency.
- ``oscillation``: the main oscillation episode, or ``None``: the joint whose rate
  reverses at least :data:`OSCILLATION_MIN_REVERSALS` times with no more than
  :data:`OSCILLATION_MAX_GAP_S` between reversals, with the most reversals
  (ties: the earliest, then the lowest joint). A dict with ``joint`` (1-6),
  ``start_s`` and ``end_s`` (first and last reversal), ``reversals``,
  ``frequency_hz`` ((reversals - 1) half-cycles over end - start) and
  ``peak_to_peak_rad_s`` (of that joint's rate over the episode).
- ``oscillation_time_s``: the episode's ``start_s`` (``None`` without one): "the
  oscillation slightly beyond 3 s" of the paper's fig. 4, as a number.
- ``completed``: the hand ends on the ideal path (tip within 5 mm, orientation
  within 2 deg) having reached the ideal motion's end, or having gone as far
  along it as the joint limits allow: it stops at a joint limit (within two
  steps of motion) that the command pushes against, and two control steps further
  along, the ideal pose has no joint solution within the limits that continues the final
  configuration (closed-form inverse kinematics,
  :func:`wristdrake.kinematics.inverse_kinematics`; at a singular wrist any split of
  theta4 + theta6 counts, since the coordinated movement reaches it with the hand
  still), so no controller could follow it further. ``False`` when it stalls (even against
  a limit some other joint solution would avoid) or ends off the path.
- ``stopped_by_joint_limit``: on the path, short of the end, where the ideal motion
  leaves the joint limits' reach.
- ``progress``: the ideal time reached by the end, over the ideal motion's end time.
- ``max_rate_ratio``: the largest commanded |rate| / limit (at most 1 with rate scaling).
- ``max_motion_ratio``: the largest |q_{k+1} - q_k| / (period * limit): how fast the
  joints actually moved. It can exceed 1 for one step although every commanded
  rate is within its limit: the Adams-Bashforth predictor moves
  h (1.5 v_k - 0.5 v_{k-1}), 1.5 h M when a rate jumps from 0 to M.
- ``final_positions_deg``: the joint angles at the end.
"""

import math

import numpy as np

from wristdrake import kinematics
from wristdrake import resolved_rate as rr

COMPLETION_TOLERANCE_M = 0.005
COMPLETION_TOLERANCE_DEG = 2.0
DENSE_FACTOR = 8  # ideal samples per control period
# A rate below this fraction of its joint's limit has no sign (reversal counting).
REVERSAL_TOLERANCE = 1e-3
# An oscillation: at least this many reversals, each within the gap of the previous one.
OSCILLATION_MIN_REVERSALS = 3
OSCILLATION_MAX_GAP_S = 0.25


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

    def __init__(self, segments, q0, probe_length=kinematics.PROBE_LENGTH, *,
                 arm=kinematics.PAPER_ARM):
        self.probe_length = probe_length
        self.p_HT = arm.p_HT
        self._starts = [0.0] + [float(s) for s, _ in segments]
        self._twists = [np.zeros(6)] + [np.asarray(t, dtype=float) for _, t in segments]
        R, p = arm.hand_pose(q0)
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

    def twist_at(self, t):
        """The commanded twist in force at time ``t`` (s); zero before the first segment."""
        i = int(np.searchsorted(self._starts, max(float(t), 0.0), side="right")) - 1
        return self._twists[i].copy()

    def pose(self, t):
        """(R_BH, p_BH) at time ``t`` (s); before 0 the initial pose."""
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
        """The ideal tip (N, 3) at ``times``."""
        Rs, ps = self.poses(times)
        return ps + Rs @ self.p_HT


def hand_points(Rs, ps, probe_length=kinematics.PROBE_LENGTH, p_HT=None):
    """(N, 3, 3): the tip and the points ``probe_length`` along the hand's X and Y axes.

    The tip is ``p_HT`` in hand coordinates (default: ``probe_length`` along Z, the
    paper's probe).
    """
    tip = ps + Rs[:, :, 2] * probe_length if p_HT is None else ps + Rs @ p_HT
    return np.stack([tip, ps + Rs[:, :, 0] * probe_length,
                     ps + Rs[:, :, 1] * probe_length], axis=1)


def actual_poses(q, arm=kinematics.PAPER_ARM):
    """(R_BH, p_BH) of each row of joint positions ``q`` (closed form)."""
    poses = [arm.hand_pose(x) for x in q]
    Rs = np.array([R for R, _ in poses])
    ps = np.array([p for _, p in poses])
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


def refine_nearest_times(points, ideal_points_at, times, lo, hi, iterations=40):
    """Golden-section refinement, for each of ``points`` (N, K, 3), of the ideal time
    nearest to it within [lo_i, hi_i] (the bracket around its nearest sample).

    Returns:
        (N,) times.
    """
    a = np.asarray(points, dtype=float).reshape(len(points), -1)
    lo = np.asarray(lo, dtype=float).copy()
    hi = np.asarray(hi, dtype=float).copy()

    def cost(tt):
        return np.sum((ideal_points_at(tt).reshape(len(tt), -1) - a) ** 2, axis=1)

    g = (math.sqrt(5.0) - 1.0) / 2.0
    c, d = hi - g * (hi - lo), lo + g * (hi - lo)
    fc, fd = cost(c), cost(d)
    for _ in range(iterations):
        left = fc < fd
        hi = np.where(left, d, hi)
        lo = np.where(left, lo, c)
        c_new = hi - g * (hi - lo)
        d_new = lo + g * (hi - lo)
        c, d = np.where(left, c_new, d), np.where(left, c, d_new)
        fc, fd = np.where(left, 0.0, fd), np.where(left, fc, 0.0)
        fc = np.where(left, cost(c), fc)
        fd = np.where(left, fd, cost(d))
    best = 0.5 * (lo + hi)
    # Never worse than the sample it started from.
    start = np.asarray(times, dtype=float)
    return np.where(cost(best) <= cost(start), best, start)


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
    # The grid's costs in vectorized chunks of shifts.
    costs = np.empty(len(grid))
    chunk = max(1, 20000 // len(t_m))
    for i in range(0, len(grid), chunk):
        taus = grid[i:i + chunk]
        shifted = (t_m[None, :] - taus[:, None]).reshape(-1)
        ideal = ideal_points_at(shifted).reshape(len(taus), len(t_m), -1)
        costs[i:i + chunk] = np.mean(np.sum((a_m[None] - ideal) ** 2, axis=2), axis=1)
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


def reversal_indices(x, limit, tolerance=REVERSAL_TOLERANCE):
    """Indices of the samples of the rate ``x`` where its sign differs from the last
    significant sample's (|x| above ``tolerance * limit``)."""
    x = np.asarray(x, dtype=float)
    idx = np.nonzero(np.abs(x) > tolerance * limit)[0]
    if len(idx) < 2:
        return np.zeros(0, dtype=int)
    s = np.sign(x[idx])
    return idx[1:][s[1:] != s[:-1]]


def rate_reversals(v, limits, tolerance=REVERSAL_TOLERANCE):
    """Per joint, the number of sign changes of the rate (rates below
    ``tolerance`` times the joint's limit skipped)."""
    v = np.asarray(v, dtype=float)
    return [int(len(reversal_indices(v[:, j], limits[j], tolerance)))
            for j in range(v.shape[1])]


def rate_roughness(v, limits):
    """Per joint, RMS of the rate's second difference over its limit."""
    v = np.asarray(v, dtype=float)
    if len(v) < 3:
        return [0.0] * v.shape[1]
    d2 = v[2:] - 2.0 * v[1:-1] + v[:-2]
    return [float(np.sqrt(np.mean(d2[:, j] ** 2)) / limits[j]) for j in range(v.shape[1])]


def undone_swings(v, limits):
    """(N, 6): at sample k, min(|v_k - v_{k-1}|, |v_{k+1} - v_k|) / (2 M_j) when the
    two changes have opposite signs (the step's change is undone by the next), else 0.

    1 is a full +-limit flip every step; a step, a ramp or a smooth profile gives 0.
    """
    v = np.asarray(v, dtype=float)
    out = np.zeros_like(v)
    if len(v) < 3:
        return out
    a = v[1:-1] - v[:-2]
    b = v[2:] - v[1:-1]
    undone = np.where(a * b < 0.0, np.minimum(np.abs(a), np.abs(b)), 0.0)
    out[1:-1] = undone / (2.0 * np.asarray(limits, dtype=float))
    return out


def rate_high_frequency(v, limits):
    """Per joint, the peak of :func:`undone_swings` (0 to 1, see the module docstring)."""
    swings = undone_swings(v, limits)
    return [float(x) for x in np.max(swings, axis=0)] if len(swings) else [0.0] * 6


def oscillation_episodes(t, v, limits, *, min_reversals=OSCILLATION_MIN_REVERSALS,
                         max_gap=OSCILLATION_MAX_GAP_S, tolerance=REVERSAL_TOLERANCE):
    """The oscillation episodes of every joint's rate, in time order.

    An episode is a run of at least ``min_reversals`` sign reversals of one joint's
    rate, each within ``max_gap`` seconds of the previous one.

    Returns:
        A list of dicts with ``joint`` (1-6), ``start_s``, ``end_s``, ``reversals``,
        ``frequency_hz`` and ``peak_to_peak_rad_s``.
    """
    t = np.asarray(t, dtype=float)
    v = np.asarray(v, dtype=float)
    episodes = []
    for j in range(v.shape[1]):
        rev = reversal_indices(v[:, j], limits[j], tolerance)
        significant = np.nonzero(np.abs(v[:, j]) > tolerance * limits[j])[0]
        groups = []
        for k in rev:
            if groups and t[k] - t[groups[-1][-1]] <= max_gap + 1e-12:
                groups[-1].append(k)
            else:
                groups.append([k])
        for g in groups:
            if len(g) < min_reversals:
                continue
            # The episode's samples: from the significant sample before the first
            # reversal to the last reversal.
            before = significant[significant < g[0]]
            first = int(before[-1]) if len(before) else g[0]
            window = v[first:g[-1] + 1, j]
            start, end = float(t[g[0]]), float(t[g[-1]])
            episodes.append({
                "joint": j + 1,
                "start_s": start,
                "end_s": end,
                "reversals": len(g),
                "frequency_hz": float((len(g) - 1) / (2.0 * (end - start))),
                "peak_to_peak_rad_s": float(np.ptp(window)),
            })
    episodes.sort(key=lambda e: (e["start_s"], e["joint"]))
    return episodes


def main_oscillation(episodes):
    """The episode with the most reversals (ties: the earliest, then the lowest joint)."""
    if not episodes:
        return None
    return min(episodes, key=lambda e: (-e["reversals"], e["start_s"], e["joint"]))


# How far (rad) a joint solution of the pose just ahead may lie from the final
# configuration and still count as its continuation.
CONTINUATION_TOLERANCE = 0.2
# |sin theta5| below this: the wrist is singular and its self-motion (joints 4 and 6
# counter-rotating, the hand still) connects every split of theta4 + theta6.
SINGULAR_WRIST = 1e-3


def pushes_a_joint_past_its_limit(q, twist, lower, upper, margins, arm=kinematics.PAPER_ARM):
    """True when the resolved-rate continuation of ``twist`` at ``q`` drives a joint that is
    within ``margins`` (rad, per joint) of a limit outward."""
    # The equations' own rates: no position limits, so the controller stops no joint.
    p = rr.StepParameters(
        method="resolved_rate", dead_band=1e-5, coordination_band=1e-6,
        rate_limits=(1e9,) * 6, lower=(-math.inf,) * 6, upper=(math.inf,) * 6,
        period=1.0, arm=arm)
    rates = rr.solve_step(q, twist, p, rr.StepMemory()).rates
    if not np.any(rates):
        return False
    big = 1e-6 * np.max(np.abs(rates))
    for i in range(6):
        if q[i] >= upper[i] - margins[i] and rates[i] > big:
            return True
        if q[i] <= lower[i] + margins[i] and rates[i] < -big:
            return True
    return False


def out_of_reach(ideal, s, q_final, lower, upper, arm=kinematics.PAPER_ARM):
    """True when the ideal pose at ``s`` cannot be reached from ``q_final`` within the limits.

    Reached means: a joint solution (closed-form inverse kinematics) inside the limits
    that continues ``q_final`` (joints 1-3 and, unless the wrist is singular, joints
    4-6 within :data:`CONTINUATION_TOLERANCE`). Other branches of the arm or of a
    regular wrist do not count: the hand cannot get there without leaving the path.
    """
    R, p = ideal.pose(s)
    singular = abs(math.sin(arm.canonical(q_final)[4])) < SINGULAR_WRIST
    for sol in arm.inverse_kinematics(R, p, lower, upper):
        d = np.abs(sol - q_final)
        if np.all(d[:3] <= CONTINUATION_TOLERANCE) and (
                singular or np.all(d[3:] <= CONTINUATION_TOLERANCE)):
            return False
    return True


def dynamic_metrics(q, qd, u, effort_limits):
    """What a dynamic arm's servos did (a dict, JSON-ready).

    Args:
        q: the plant's measured angles (rad), (N, 6).
        qd: the servo's desired angles (rad), (N, 6).
        u: the joint torques applied (N m), (N, 6).
        effort_limits: the actuators' effort limits (N m), six.

    Returns:
        ``max_tracking_error_rad`` (six: the largest |q - qd| per joint),
        ``max_torque_ratio`` (six: the largest |u| / effort limit) and
        ``torque_limit_steps`` (six: the samples at the limit, |u| >= (1 - 1e-9) limit).
    """
    q, qd, u = (np.asarray(a, dtype=float) for a in (q, qd, u))
    limits = np.asarray(effort_limits, dtype=float)
    ratio = np.abs(u) / limits
    return {
        "max_tracking_error_rad": [float(x) for x in np.max(np.abs(q - qd), axis=0)],
        "max_torque_ratio": [float(x) for x in np.max(ratio, axis=0)],
        "torque_limit_steps": [int(x) for x in np.sum(ratio >= 1.0 - 1e-9, axis=0)],
    }


def analyze(log):
    """The metrics of a :class:`wristdrake.simulation.RunLog` (a dict, JSON-ready).

    For a dynamic arm's log the probe-tip analysis is of the measured arm, and
    :func:`dynamic_metrics` is added.
    """
    metrics = _analyze_log(log)
    if log.qd is not None:
        metrics.update(dynamic_metrics(log.q, log.qd, log.u, log.effort_limits))
    return metrics


def _analyze_log(log):
    scenario = log.scenario
    return analyze_run(
        t=log.t, q=log.q, v=log.v, tip=log.tip, segments=scenario.command_segments(),
        rate_limits=log.rate_limits, lower=log.lower, upper=log.upper,
        period=scenario.controller.period, duration=scenario.duration,
        arm=log.kinematics if log.kinematics is not None else kinematics.PAPER_ARM)


def analyze_run(*, t, q, v, segments, rate_limits, lower, upper, tip=None, period=None,
                duration=None, probe_length=kinematics.PROBE_LENGTH,
                arm=kinematics.PAPER_ARM):
    """The metrics of a run given as arrays (see the module docstring).

    Args:
        t: sample times (s), (N,), from the start of the command (t[0] = 0).
        q: joint angles (rad), (N, 6), at ``t``.
        v: joint rates the controller commanded at ``t`` (rad/s), (N, 6).
        segments: the commanded twist schedule [(start s, [wx, wy, wz, vx, vy, vz])],
            hand axes (rad/s, m/s), as :meth:`wristdrake.scenario.Scenario.command_segments`.
        rate_limits: M_i, six (rad/s).
        lower, upper: joint position limits, six each (rad).
        tip: the probe tip (m), (N, 3); by default computed from ``q``.
        period: the control period (s); by default t[1] - t[0].
        duration: the scenario's duration (s); by default t[-1].
        probe_length: the length (m) of the hand points that represent the hand's
            orientation (along its X and Y axes; the paper's probe length).
        arm: the arm's :class:`wristdrake.kinematics.ArmKinematics` (default: the
            paper's), whose ``p_HT`` is the tracked tip.

    Returns:
        The metrics dict.

    Raises:
        ValueError: arrays of the wrong shape or not finite, times not increasing.
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    n = len(t)
    q = _check_array("q", q, (n, 6))
    v = _check_array("v", v, (n, 6))
    limits = _check_array("rate_limits", rate_limits, (6,))
    if np.any(limits <= 0):
        raise ValueError(f"rate_limits must be positive, got {limits.tolist()!r}")
    lower = _check_array("lower", lower, (6,))
    upper = _check_array("upper", upper, (6,))
    if n < 2:
        raise ValueError(f"a run needs at least 2 samples, got {n}")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ValueError("t must be finite and strictly increasing")
    h = float(t[1] - t[0]) if period is None else float(period)
    if not h > 0:
        raise ValueError(f"period must be positive, got {period!r}")
    t_end = float(t[-1])
    duration = t_end if duration is None else float(duration)
    if tip is None:
        tip = np.array([arm.tip_position(x) for x in q])
    tip_a = _check_array("tip", tip, (n, 3))

    ideal = IdealMotion(segments, q[0], probe_length, arm=arm)
    L = probe_length
    P = arm.p_HT
    dense_t = np.linspace(0.0, t_end, max(int(round(t_end / h)), 1) * DENSE_FACTOR + 1)
    R_i, p_i = ideal.poses(dense_t)
    tip_i = p_i + R_i @ P
    pts_i = hand_points(R_i, p_i, L, P)

    R_a, p_a = actual_poses(q, arm)
    pts_a = hand_points(R_a, p_a, L, P)

    deviation = distance_to_polyline(tip_a, tip_i)

    def ideal_points_at(times):
        Rs, ps = ideal.poses(times)
        return hand_points(Rs, ps, L, P)

    # Nearest point of the ideal motion for each sample (hand points): the nearest
    # dense sample, then refined between its neighbours.
    match = nearest_samples(pts_a, pts_i)
    lo = dense_t[np.maximum(match - 1, 0)]
    hi = dense_t[np.minimum(match + 1, len(dense_t) - 1)]
    s_near = refine_nearest_times(pts_a, ideal_points_at, dense_t[match], lo, hi)
    R_near, _ = ideal.poses(s_near)
    orientation = rotation_angle(R_a, R_near)

    ideal_same_time = ideal.tip(t)
    error = np.linalg.norm(tip_a - ideal_same_time, axis=1)

    lag = estimate_lag(t, pts_a, ideal_points_at, h)

    # Completion: where the run ends along the ideal motion.
    ideal_end = ideal.end_time(duration)
    s_end = float(s_near[-1])
    on_path = (deviation[-1] <= COMPLETION_TOLERANCE_M
               and math.degrees(orientation[-1]) <= COMPLETION_TOLERANCE_DEG)
    reached = s_end >= ideal_end - 2 * h
    # Short of the end, the run still completes when the ideal motion leaves what the
    # arm can reach within its joint limits right there (two control steps further on):
    # then no controller could have followed it further.
    # The hand stops at a joint limit (within two steps of motion) that the command
    # pushes against, and the pose just ahead is out of the arm's reach from there.
    blocked = bool(on_path and not reached and pushes_a_joint_past_its_limit(
        q[-1], ideal.twist_at(s_end), lower, upper, 2 * h * limits, arm) and out_of_reach(
        ideal, min(s_end + 2 * h, ideal_end), q[-1], lower, upper, arm))
    completed = bool(on_path and (reached or blocked))

    oscillation = main_oscillation(oscillation_episodes(t, v, limits))
    return {
        "path_deviation_m": float(np.max(deviation)),
        "final_deviation_m": float(deviation[-1]),
        "lag_s": None if lag is None else float(lag),
        "max_error_m": float(np.max(error)),
        "orientation_error_deg": float(np.degrees(np.max(orientation))),
        "rate_reversals": rate_reversals(v, limits),
        "rate_roughness": rate_roughness(v, limits),
        "rate_high_frequency": rate_high_frequency(v, limits),
        "oscillation": oscillation,
        "oscillation_time_s": None if oscillation is None else oscillation["start_s"],
        "completed": completed,
        "stopped_by_joint_limit": blocked,
        "progress": float(min(1.0, s_end / ideal_end)) if ideal_end > 0 else 1.0,
        "max_rate_ratio": float(np.max(np.abs(v) / limits)),
        "max_motion_ratio": float(np.max(np.abs(np.diff(q, axis=0)) / np.diff(t)[:, None]
                                         / limits)),
        "final_positions_deg": [float(x) for x in np.degrees(q[-1])],
    }


def _check_array(name, value, shape):
    a = np.asarray(value, dtype=float)
    if a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} has a NaN or infinite entry")
    return a
