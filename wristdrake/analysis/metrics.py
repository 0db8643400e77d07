"""Probe-tip error analysis of a run against the ideal motion.

The ideal motion is the hand pose obtained by integrating the commanded twist
exactly (the SE(3) exponential of each constant hand-axes twist) from the initial
pose: no rate limits, no singularity, no joint limits. All lengths in metres,
times in seconds, angles in radians unless a name ends in ``_deg``.

:func:`analyze` takes a :class:`wristdrake.simulation.runner.RunLog`; :func:`analyze_run`
takes plain arrays (a log of one's own: times, joint angles, joint rates and the
commanded twist schedule). Both return a frozen :class:`Metrics` (its fields are
documented there); :meth:`Metrics.to_dict` is the JSON-ready dict of ``metrics.json``.

The cost is about linear in the number of samples: the nearest points of the dense
ideal motion are found by an exact branch-and-bound search over a k-d tree of boxes of
its samples (:class:`_BoxTree`; the same answers as comparing every pair, ties to the
earliest sample), and the lag's grid of shifts is screened at once by an FFT
cross-correlation, the near-best shifts evaluated exactly (:func:`_lag_grid_argmin`).
"""

import dataclasses
import math
import typing

import numpy as np

from wristdrake.arms import kinematics
from wristdrake.control import resolved_rate as rr
from wristdrake.control.config import ControllerConfig
from wristdrake.scenarios.schedule import segment_in_force

# The end on the ideal path: the tip within COMPLETION_TOLERANCE_M on an arm of the
# paper's size, scaled by the arm's length scale (its reach / 0.864 m, so 5 mm on the
# paper's arm, 50 mm on one 10 times larger), and the orientation within 2 deg (an angle:
# the same on every arm).
COMPLETION_TOLERANCE_M = 0.005
COMPLETION_TOLERANCE_DEG = 2.0
DENSE_FACTOR = 8  # ideal samples per control period
# Two hand poses whose hand points differ by less than this fraction of the points' size
# are the same pose to the analysis (its nearest-time search cannot tell them apart): an
# ideal motion that moves less on a segment stands still there.
SAME_POSE_RELATIVE = 1e-9
# A rate below this fraction of its joint's limit has no sign (reversal counting).
REVERSAL_TOLERANCE = 1e-3
# An oscillation: at least this many reversals, each within the gap of the previous one.
OSCILLATION_MIN_REVERSALS = 3
OSCILLATION_MAX_GAP_S = 0.25


def _plain(value):
    """``value`` as JSON-ready builtins: tuples as lists, dataclasses by ``to_dict``."""
    if isinstance(value, tuple):
        return [_plain(x) for x in value]
    if hasattr(value, "to_dict"):
        return value.to_dict()
    return value


def _fields_dict(obj):
    return {f.name: _plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}


@dataclasses.dataclass(frozen=True)
class OscillationEpisode:
    """A run of at least :data:`OSCILLATION_MIN_REVERSALS` sign reversals of one joint's
    rate, each within :data:`OSCILLATION_MAX_GAP_S` of the previous one.

    Attributes:
        joint: the joint (1-6).
        start_s: the time of the first reversal (s).
        end_s: the time of the last reversal (s).
        reversals: how many reversals.
        frequency_hz: (reversals - 1) half-cycles over end - start (Hz).
        peak_to_peak_rad_s: the peak-to-peak of that joint's rate over the episode
            (rad/s).
    """

    joint: int
    start_s: float
    end_s: float
    reversals: int
    frequency_hz: float
    peak_to_peak_rad_s: float

    def to_dict(self):
        """The JSON-ready dict (the fields, in order)."""
        return _fields_dict(self)


@dataclasses.dataclass(frozen=True)
class DynamicMetrics:
    """What a dynamic arm's servos did (:func:`dynamic_metrics`); six values each.

    Attributes:
        max_tracking_error_rad: per joint, the largest |q - qd| (rad).
        max_torque_ratio: per joint, the largest |u| / effort limit.
        torque_limit_steps: per joint, the samples at the limit,
            |u| >= (1 - 1e-9) limit.
    """

    max_tracking_error_rad: tuple[float, ...]
    max_torque_ratio: tuple[float, ...]
    torque_limit_steps: tuple[int, ...]

    def to_dict(self):
        """The JSON-ready dict (the fields, in order; tuples as lists)."""
        return _fields_dict(self)


@dataclasses.dataclass(frozen=True)
class Metrics:
    """The metrics of a run against the ideal motion (:func:`analyze`, :func:`analyze_run`).

    Per-joint values are tuples of six, joint 1 first.

    Attributes:
        path_deviation_m: the largest distance from the actual probe tip to the ideal
            tip path (a polyline sampled at period / 8), independent of timing (m).
        final_deviation_m: the same distance at the last sample (what is left of the
            uncommanded motion at the end) (m).
        lag_s: the time shift tau that best aligns the actual hand with the ideal one
            delayed by tau (least squares over the samples where the actual hand moves;
            the hand is represented by the probe tip and two points 188 mm along X6 and
            Y6, so a rotation about Z6 counts too) (s). ``None`` when the hand never
            moves.
        max_error_m: the largest distance between the actual and the ideal tip at the
            same time (m).
        orientation_error_deg: the largest angle between the actual hand orientation
            and the ideal one at the point of the ideal motion the hand is nearest to
            (timing-independent, like the path deviation) (degrees, at the edge).
        rate_reversals: per joint, how often the commanded rate changes sign (rates
            below :data:`REVERSAL_TOLERANCE` of the joint's limit have no sign and are
            skipped, so numerical noise around zero does not count).
        rate_roughness: per joint, the RMS second difference of the rate divided by its
            limit (0 for a smooth profile, up to 4 for a full +-limit flip every step).
        rate_high_frequency: per joint, the largest step-to-step change of the rate that
            the next step reverses, over twice the limit: 1 for a full +-limit flip every
            step (an oscillation at the Nyquist frequency 1 / (2 period)), 0 for a
            smooth, ramped or stepwise profile, about A / (2 M) for a sine of amplitude A
            at a quarter of the sampling frequency.
        oscillation: the main :class:`OscillationEpisode` (:func:`main_oscillation`:
            the joint whose rate reverses at least :data:`OSCILLATION_MIN_REVERSALS`
            times with no more than :data:`OSCILLATION_MAX_GAP_S` between reversals,
            with the most reversals; ties: the earliest, then the lowest joint), or
            ``None``.
        completed: the hand ends on the ideal path (tip within 5 mm times the arm's
            length scale, its reach / 0.864 m, so 5 mm on the paper's arm; orientation
            within 2 deg) having reached the ideal motion's end (within two control steps when
            the motion lasts at least four; exactly otherwise), or having gone as far along it
            as the joint limits allow: it stops at a joint limit (within two steps of
            motion) that the command pushes against, and two control steps further
            along, the ideal pose has no joint solution within the limits that continues
            the final configuration (closed-form inverse kinematics,
            :func:`wristdrake.arms.kinematics.inverse_kinematics`; at a singular wrist any
            split of theta4 + theta6 counts, since the coordinated movement reaches it
            with the hand still), so no controller could follow it further. ``False``
            when it stalls (even against a limit some other joint solution would avoid)
            or ends off the path. A hand that still lags when the window ends is on the
            path but not completed (``on_path`` true, ``late_s`` how far behind the
            fastest controller it ends).
        stopped_by_joint_limit: on the path, short of the end, where the ideal motion
            leaves the joint limits' reach.
        progress: the ideal time reached by the end, over the ideal motion's end time.
        max_rate_ratio: the largest commanded |rate| / limit (at most 1 with rate
            scaling).
        max_motion_ratio: the largest |q_{k+1} - q_k| / (period * limit): how fast the
            joints actually moved. It can exceed 1 for one step although every commanded
            rate is within its limit: the Adams-Bashforth predictor moves
            h (1.5 v_k - 0.5 v_{k-1}), 1.5 h M when a rate jumps from 0 to M.
        final_positions_deg: the joint angles at the end (degrees, at the edge).
        lag_at_ideal_s, lag_bound_s, lag_at_s, lag_excess_s, on_path, late_s,
        bound_completed: how far the run is from the fastest controller on its exact
            path (:class:`LagBound`, :func:`lag_bound`): the exact path is the ideal
            motion's joint path from the start (closed-form inverse kinematics, ending
            where it leaves the joint limits), T(s) its time-optimal traversal within
            the rate limits (:func:`exact_path`); at the ideal time ``lag_at_ideal_s``
            = s* (by default where the fastest controller gets in the window, less two
            control steps), ``lag_bound_s`` = T(s*) - s* is the least lag any
            controller can have, ``lag_at_s`` the run's (when it first reaches s* on
            the path, less s*; ``None`` when it does not) and ``lag_excess_s`` their
            difference. ``on_path``: the hand never leaves the path (5 mm times the
            arm's length scale, 2 deg);
            ``late_s``: a run on the path that does not reach s* ends that long behind
            the fastest controller (0 when it reaches s*; ``None`` off the path).
            ``bound_completed``: the fastest controller completes (reaches the path's
            end within the window).
        dynamic: a dynamic arm's :class:`DynamicMetrics` (:func:`analyze` of a dynamic
            run), else ``None``.
    """

    path_deviation_m: float
    final_deviation_m: float
    lag_s: float | None
    max_error_m: float
    orientation_error_deg: float
    rate_reversals: tuple[int, ...]
    rate_roughness: tuple[float, ...]
    rate_high_frequency: tuple[float, ...]
    oscillation: OscillationEpisode | None
    completed: bool
    stopped_by_joint_limit: bool
    progress: float
    max_rate_ratio: float
    max_motion_ratio: float
    final_positions_deg: tuple[float, ...]
    lag_at_ideal_s: float | None = None
    lag_bound_s: float | None = None
    lag_at_s: float | None = None
    lag_excess_s: float | None = None
    on_path: bool | None = None
    late_s: float | None = None
    bound_completed: bool | None = None
    dynamic: DynamicMetrics | None = None

    @property
    def oscillation_time_s(self):
        """The oscillation's ``start_s`` (``None`` without one): "the oscillation
        slightly beyond 3 s" of the paper's fig. 4, as a number (s)."""
        return None if self.oscillation is None else self.oscillation.start_s

    def to_dict(self):
        """The JSON-ready dict of ``metrics.json``: the fields in order (tuples as
        lists), ``oscillation_time_s`` after ``oscillation``, and a dynamic run's
        :class:`DynamicMetrics` fields last in place of ``dynamic``."""
        out = {}
        for f in dataclasses.fields(self):
            if f.name == "dynamic":
                continue
            out[f.name] = _plain(getattr(self, f.name))
            if f.name == "oscillation":
                out["oscillation_time_s"] = self.oscillation_time_s
        if self.dynamic is not None:
            out.update(self.dynamic.to_dict())
        return out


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
        R = np.eye(3) + math.sin(theta) / theta * W + (1.0 - math.cos(theta)) / theta**2 * W @ W
        V = (
            np.eye(3)
            + (1.0 - math.cos(theta)) / theta**2 * W
            + (theta - math.sin(theta)) / theta**3 * W @ W
        )
    return R, V @ v


def _exp_coefficients(theta, tau):
    """(a, b, c): the coefficients of W, W^2 in exp(W tau) and of W, W^2 in its
    integral, per duration ``tau`` (W the unit-free skew of w, theta = |w| tau); the
    series below theta = 1e-6."""
    with np.errstate(divide="ignore", invalid="ignore"):
        small = theta < 1e-6
        safe = np.where(small, 1.0, theta)
        a = np.where(small, tau, np.sin(safe) / safe * tau)  # coefficient of W
        b = np.where(small, tau**2 / 2, (1 - np.cos(safe)) / safe**2 * tau**2)
        c = np.where(small, tau**3 / 6, (safe - np.sin(safe)) / safe**3 * tau**3)
    return a, b, c


def twist_exp_many(twist, taus):
    """:func:`twist_exp` for an array of durations: (N, 3, 3) and (N, 3)."""
    taus = np.asarray(taus, dtype=float).reshape(-1)
    w = np.asarray(twist[:3], dtype=float)
    v = np.asarray(twist[3:], dtype=float)
    speed = float(np.linalg.norm(w))
    W = _skew(w)
    W2 = W @ W
    a, b, c = _exp_coefficients(speed * taus, taus)
    eye = np.eye(3)
    R = eye[None] + a[:, None, None] * W[None] + b[:, None, None] * W2[None]
    V_tau = (
        taus[:, None, None] * eye[None] + b[:, None, None] * W[None] + c[:, None, None] * W2[None]
    )
    return R, V_tau @ v


# IdealMotion.poses computes at most this many poses at once.
_POSES_CHUNK = 1 << 16


class IdealMotion:
    """The commanded twist schedule integrated exactly from the initial hand pose.

    Args:
        segments: [(start s, twist)] as in the scenario.
        q0: initial joint positions (rad).
        probe_length: the probe along Z6 (m).
    """

    def __init__(
        self, segments, q0, probe_length=kinematics.PROBE_LENGTH, *, arm=kinematics.PAPER_ARM
    ):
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
        # Per segment, as stacked arrays: its start pose, twist, |w| and [w], [w]^2.
        self._starts_array = np.array(self._starts)
        self._R0 = np.array([R0 for R0, _ in self._poses])
        self._p0 = np.array([p0 for _, p0 in self._poses])
        self._v = np.array([t[3:] for t in self._twists])
        self._speed = np.array([float(np.linalg.norm(t[:3])) for t in self._twists])
        self._W = np.array([_skew(t[:3]) for t in self._twists])
        self._W2 = self._W @ self._W
        # The size of the hand points at the start (their largest coordinate, m): the
        # scale of the analysis' resolution (SAME_POSE_RELATIVE).
        start_points = hand_points(self._R0[:1], self._p0[:1], probe_length, self.p_HT)
        self.size = max(float(np.max(np.abs(start_points))), 1e-300)

    def path_lengths(self, duration):
        """Per segment, a bound (m) on how far the hand points (:func:`hand_points`: the
        tip and the points ``probe_length`` along X and Y) move within [0, ``duration``]:
        (|v| + |w| r) times the part of the segment inside the window, r the farthest
        hand point from the hand's origin (0 for a segment that starts at or after
        ``duration``)."""
        ends = np.minimum(np.append(self._starts_array[1:], np.inf), duration)
        spans = np.maximum(ends - np.minimum(self._starts_array, duration), 0.0)
        r = max(float(np.linalg.norm(self.p_HT)), float(self.probe_length))
        speeds = np.linalg.norm(self._v, axis=1) + self._speed * r
        return speeds * spans

    def standing(self, duration):
        """Per segment, whether the hand stands still on it within [0, ``duration``] as
        far as the analysis can tell: its :meth:`path_lengths` within
        :data:`SAME_POSE_RELATIVE` of the hand points' size (a zero twist, a twist of
        rounding size, or a segment starting at or after ``duration``)."""
        return self.path_lengths(duration) <= SAME_POSE_RELATIVE * self.size

    def end_time(self, duration):
        """When the ideal motion stops: the start of the trailing segments on which the
        hand stands (:meth:`standing`; 0 when it stands throughout), else ``duration``."""
        still = self.standing(duration)
        i = len(still)
        while i > 0 and still[i - 1]:
            i -= 1
        return duration if i == len(still) else min(duration, float(self._starts[i]))

    def pauses(self, duration):
        """The intervals [a, b] (s) before :meth:`end_time` on which the hand stands
        (:meth:`standing`, consecutive segments merged): every time there is the same
        pose to the analysis' resolution."""
        end = self.end_time(duration)
        still = self.standing(duration)
        out = []
        for i, start in enumerate(self._starts):
            b = min(end, self._starts[i + 1] if i + 1 < len(self._starts) else end)
            if not still[i] or start >= b:
                continue
            if out and out[-1][1] >= start:
                out[-1] = (out[-1][0], b)
            else:
                out.append((float(start), float(b)))
        return out

    def twist_at(self, t):
        """The commanded twist in force at time ``t`` (s); zero before the first segment."""
        i = int(segment_in_force(self._starts_array, max(float(t), 0.0)))
        return self._twists[i].copy()

    def pose(self, t):
        """(R_BH, p_BH) at time ``t`` (s); before 0 the initial pose."""
        Rs, ps = self.poses([t])
        return Rs[0], ps[0]

    def poses(self, times):
        """Arrays (N, 3, 3) and (N, 3) at ``times`` (s); before 0 the initial pose."""
        times = np.maximum(np.asarray(times, dtype=float).reshape(-1), 0.0)
        if len(times) > _POSES_CHUNK:  # bounded temporaries
            parts = [
                self._poses_of(times[i : i + _POSES_CHUNK])
                for i in range(0, len(times), _POSES_CHUNK)
            ]
            return (np.concatenate([R for R, _ in parts]), np.concatenate([p for _, p in parts]))
        return self._poses_of(times)

    def _poses_of(self, times):
        seg = segment_in_force(self._starts_array, times)
        # Every time at once (no pass per segment): twist_exp_many with each time's
        # segment gathered.
        tau = times - self._starts_array[seg]
        a, b, c = _exp_coefficients(self._speed[seg] * tau, tau)
        W, W2 = self._W[seg], self._W2[seg]
        eye = np.eye(3)
        dR = eye[None] + a[:, None, None] * W + b[:, None, None] * W2
        V_tau = tau[:, None, None] * eye[None] + b[:, None, None] * W + c[:, None, None] * W2
        dp = np.matmul(V_tau, self._v[seg][:, :, None])[:, :, 0]
        # p0 + R0 dp as one product per segment (the same arithmetic as a single
        # segment's, to the last bit).
        ps = np.empty((len(times), 3))
        order = np.argsort(seg, kind="stable")
        cuts = np.flatnonzero(np.diff(seg[order])) + 1
        for sel in np.split(order, cuts):
            if len(sel):
                i = seg[sel[0]]
                ps[sel] = self._p0[i] + dp[sel] @ self._R0[i].T
        return self._R0[seg] @ dR, ps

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
    return np.stack([tip, ps + Rs[:, :, 0] * probe_length, ps + Rs[:, :, 1] * probe_length], axis=1)


def actual_poses(q, arm=kinematics.PAPER_ARM):
    """(R_BH, p_BH) of each row of joint positions ``q`` (closed form)."""
    poses = [arm.hand_pose(x) for x in q]
    Rs = np.array([R for R, _ in poses])
    ps = np.array([p for _, p in poses])
    return Rs, ps


GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


def golden_section(cost, lo, hi, iterations=40):
    """Golden-section search of a minimum of ``cost`` in [lo, hi], elementwise.

    Args:
        cost: function of an array of abscissae (shaped as ``lo``) -> their costs,
            element i depending on abscissa i only.
        lo, hi: the brackets (arrays, or numbers), one per search.
        iterations: bracket reductions (each by the golden ratio, one cost
            evaluation each).

    Returns:
        (lo, hi): the final brackets (arrays).
    """
    lo = np.array(lo, dtype=float, ndmin=1)
    hi = np.array(hi, dtype=float, ndmin=1)
    c, d = hi - GOLDEN * (hi - lo), lo + GOLDEN * (hi - lo)
    fc, fd = cost(c), cost(d)
    for _ in range(iterations):
        # Left: the minimum is in [lo, d], d <- c and a new c; right: in [c, hi],
        # c <- d and a new d.
        left = fc < fd
        hi = np.where(left, d, hi)
        lo = np.where(left, lo, c)
        new = np.where(left, hi - GOLDEN * (hi - lo), lo + GOLDEN * (hi - lo))
        f_new = cost(new)
        c, d = np.where(left, new, d), np.where(left, c, new)
        fc, fd = np.where(left, f_new, fd), np.where(left, fc, f_new)
    return lo, hi


# Items (samples or segments) per leaf of a :class:`_BoxTree`.
TREE_LEAF = 16
# Pairs of (point, item) evaluated at once in the leaves.
_CHUNK = 1 << 17


class _BoxTree:
    """Bounding boxes of runs of consecutive items of a sequence, in a k-d tree.

    Item i is vertex i (samples) or the segment from vertex i to i + 1 (a polyline). A
    leaf holds :data:`TREE_LEAF` consecutive items and the bounding box of their
    vertices (so of their convex hull): the distance from a point x to any of its
    items is at least the distance from x to the box, and to one of them at most the
    distance to the box's farthest corner. The leaves are ordered by recursive median
    splits of their centres along the widest axis (a complete binary tree over the
    leaves padded to a power of two), each node's box the union of its children's.

    Args:
        vertices: (V, D) array.
        segments: whether the items are the V - 1 segments, else the V vertices.
    """

    def __init__(self, vertices, *, segments):
        self.n_items = len(vertices) - 1 if segments else len(vertices)
        n_leaves = max(1, -(-self.n_items // TREE_LEAF))
        self.depth = max(1, int(math.ceil(math.log2(n_leaves))) + 1)
        size = 1 << (self.depth - 1)
        # Vertices padded (with the last one) to whole leaves; a segments' leaf also
        # holds the vertex after its last item.
        n_pad = n_leaves * TREE_LEAF + 1
        padded = np.concatenate([vertices, np.repeat(vertices[-1:], n_pad - len(vertices), axis=0)])
        body = padded[:-1].reshape(n_leaves, TREE_LEAF, -1)
        lo, hi = body.min(axis=1), body.max(axis=1)
        if segments:
            lo = np.minimum(lo, padded[TREE_LEAF::TREE_LEAF])
            hi = np.maximum(hi, padded[TREE_LEAF::TREE_LEAF])
        dim = vertices.shape[1]
        # The k-d order of the leaves (-1: padding), splitting each node's slots in half.
        order = np.full(size, -1)
        order[:n_leaves] = np.arange(n_leaves)
        centre = np.vstack([0.5 * (lo + hi), np.full((1, dim), np.inf)])  # row -1: padding
        for level in range(self.depth - 1):
            slots = order.reshape(1 << level, -1)
            c = centre[slots]  # (nodes, per, D)
            real = slots >= 0
            spread = np.max(np.where(real[..., None], c, -np.inf), axis=1) - np.min(
                np.where(real[..., None], c, np.inf), axis=1
            )
            axis = np.argmax(np.where(np.isfinite(spread), spread, -1.0), axis=1)
            key = np.take_along_axis(c, axis[:, None, None], axis=2)[..., 0]
            slots = np.take_along_axis(slots, np.argsort(key, axis=1, kind="stable"), axis=1)
            order = slots.reshape(-1)
        self.order = order
        # Boxes, leaves up to the root (empty: lo = +inf, hi = -inf).
        lo_s = np.vstack([lo, np.full((1, dim), np.inf)])[order]
        hi_s = np.vstack([hi, np.full((1, dim), -np.inf)])[order]
        self.lo, self.hi = [lo_s], [hi_s]
        while len(lo_s) > 1:
            lo_s = np.minimum(lo_s[0::2], lo_s[1::2])
            hi_s = np.maximum(hi_s[0::2], hi_s[1::2])
            self.lo.append(lo_s)
            self.hi.append(hi_s)
        self.lo.reverse()  # level 0: the root
        self.hi.reverse()

    def _bounds(self, level, node, x):
        """Distances from ``x`` to the nodes' boxes and to their farthest corners
        (+inf and 0 for empty nodes), and whether each node is real."""
        lo, hi = self.lo[level][node], self.hi[level][node]
        real = np.isfinite(lo[:, 0])
        gap = np.maximum(np.maximum(lo - x, x - hi), 0.0)
        near = np.sqrt(np.einsum("ij,ij->i", gap, gap))
        far_gap = np.maximum(np.abs(x - lo), np.abs(x - hi))
        far = np.sqrt(np.einsum("ij,ij->i", far_gap, far_gap))
        return np.where(real, near, np.inf), np.where(real, far, 0.0), real

    def greedy_leaf(self, x):
        """For each of the points ``x`` (N, D), a leaf found by descending to the child
        with the nearer box (a first guess of the nearest leaf)."""
        node = np.zeros(len(x), dtype=int)
        for level in range(1, self.depth):
            left, right = 2 * node, 2 * node + 1
            near_l, _, _ = self._bounds(level, left, x)
            near_r, _, _ = self._bounds(level, right, x)
            node = np.where(near_l <= near_r, left, right)
        return self.order[node]

    def candidate_leaves(self, x, bound):
        """(point index, leaf) pairs of every leaf that may hold the item nearest to each
        of the points ``x`` (N, D), given ``bound`` (N,), a distance no smaller than
        that item's (tightened on the way down); grouped by point in increasing order."""
        point = np.arange(len(x))
        node = np.zeros(len(x), dtype=int)
        bound = np.array(bound, dtype=float)
        for level in range(self.depth):
            near, far, real = self._bounds(level, node, x[point])
            # Some item of a node is within its farthest corner (inflated against
            # rounding): a tighter bound as the boxes shrink.
            np.minimum.at(bound, point[real], far[real] * (1.0 + 1e-9))
            # A generous allowance for rounding: a node is skipped only when it is
            # certainly farther than the bound.
            keep = real & (near <= bound[point] * (1.0 + 1e-9) + 1e-300)
            point, node = point[keep], node[keep]
            if level + 1 < self.depth:
                point = np.repeat(point, 2)
                node = np.stack([2 * node, 2 * node + 1], axis=1).reshape(-1)
        return point, self.order[node]

    def leaf_items(self, leaves):
        """(P, TREE_LEAF) item indices of ``leaves`` and a mask of the real ones."""
        items = leaves[:, None] * TREE_LEAF + np.arange(TREE_LEAF)[None, :]
        real = items < self.n_items
        return np.where(real, items, 0), real


def _keep_first_two_of_each_run(path):
    """Indices of ``path`` (M, D) dropping repeats of a vertex beyond its first two.

    A run of identical consecutive vertices makes identical zero-length segments:
    one of them (and the segment leaving the run) gives every distance the run gives.
    """
    same = np.all(path[1:] == path[:-1], axis=1)
    drop = np.zeros(len(path), dtype=bool)
    drop[2:] = same[1:] & same[:-1]
    return np.flatnonzero(~drop)


def _segment_distances2(x, a, ab, denom):
    """Squared distances of points ``x`` to segments from ``a`` along ``ab`` (rows paired)."""
    ax = x - a
    s = np.where(denom > 0, np.einsum("ij,ij->i", ax, ab) / np.where(denom > 0, denom, 1), 0)
    s = np.clip(s, 0.0, 1.0)
    d = ax - s[:, None] * ab
    return np.einsum("ij,ij->i", d, d)


def distance_to_polyline(points, path):
    """For each of ``points`` (N, 3), the distance to the polyline ``path`` (M, 3).

    Exact (the minimum over every segment): a branch-and-bound search over
    :class:`_BoxTree` boxes of the segments, about O(N log M) when each point has
    few stretches of the path near it.
    """
    return _distance_to_polyline(points, path)


def _leaf_guesses(tree, x, hints, kept):
    """Leaves to try first for each of the points ``x``: the greedy descent's, and the
    ones holding the items of ``hints`` (arrays (N,) of indices before ``kept``)."""
    leaves = [tree.greedy_leaf(x)]
    for hint in hints:
        item = np.searchsorted(kept, np.asarray(hint, dtype=int), side="right") - 1
        leaves.append(np.clip(item, 0, max(tree.n_items - 1, 0)) // TREE_LEAF)
    return leaves


# Every this many points (a sequence's samples in time order) the nearest item is found
# first; its neighbours in between then start from it.
_ANCHOR_STRIDE = 16


def _nearest_items(tree, x, leaf_best, guesses):
    """The nearest item of ``tree`` to each of the points ``x`` (N, D), exactly.

    Args:
        tree: a :class:`_BoxTree`.
        x: the points, in sequence (neighbours in the array are near in space).
        leaf_best: function (point indices, leaves) -> (squared distances, item
            indices) of the nearest item of each leaf (the first on ties).
        guesses: list of arrays (N,) of leaves to try first.

    Returns:
        (N,) squared distances and (N,) item indices (the lowest on ties).
    """

    def search(idx, first_leaves):
        first = np.full(len(idx), np.inf)
        for leaves in first_leaves:
            first = np.minimum(first, leaf_best(idx, leaves)[0])
        point, leaves = tree.candidate_leaves(x[idx], np.sqrt(first))
        # The guesses too, in case rounding dropped one from the candidates.
        point = np.concatenate([np.arange(len(idx))] * len(first_leaves) + [point])
        d2, item = leaf_best(idx[point], np.concatenate(list(first_leaves) + [leaves]))
        best = np.full(len(idx), np.inf)
        np.minimum.at(best, point, d2)
        tie = d2 == best[point]
        index = np.full(len(idx), tree.n_items)
        np.minimum.at(index, point[tie], item[tie])
        return best, index

    n = len(x)
    if n > 4 * _ANCHOR_STRIDE:
        # Anchors first; each point then also starts from the leaves of the anchors
        # before and after it (the hand moves little in between).
        anchors = np.arange(0, n, _ANCHOR_STRIDE)
        _, anchor_item = search(anchors, [g[anchors] for g in guesses])
        k = np.arange(n) // _ANCHOR_STRIDE
        guesses = list(guesses) + [
            anchor_item[k] // TREE_LEAF,
            anchor_item[np.minimum(k + 1, len(anchors) - 1)] // TREE_LEAF,
        ]
    return search(np.arange(n), guesses)


def _distance_to_polyline(points, path, hints=()):
    """:func:`distance_to_polyline`, trying first the segments of ``hints`` (arrays (N,)
    of path indices likely near each point: a good first guess speeds the search up)."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    path = np.asarray(path, dtype=float).reshape(-1, 3)
    if len(path) == 1:
        return np.linalg.norm(points - path[0], axis=1)
    kept = _keep_first_two_of_each_run(path)
    path = path[kept]
    a = path[:-1]
    ab = path[1:] - a
    denom = np.einsum("ij,ij->i", ab, ab)
    tree = _BoxTree(path, segments=True)

    # The squared distance of each point to the segments of its leaf.
    leaf_best = _leaf_best(tree, lambda p, k: _segment_distances2(points[p], a[k], ab[k], denom[k]))
    best, _ = _nearest_items(tree, points, leaf_best, _leaf_guesses(tree, points, hints, kept))
    return np.sqrt(best)


def _leaf_best(tree, distances2):
    """The ``leaf_best`` of :func:`_nearest_items` for squared distances ``distances2``.

    ``distances2(p, k)`` gives, for arrays of point indices ``p`` and leaf items ``k``
    of the same length, the squared distance of each point to each item. The returned
    function maps (points, their leaves) to (the smallest squared distance in each
    point's leaf, the item that has it; ties to the first item).
    """

    def leaf_best(point, leaves):
        d2_out = np.empty(len(point))
        i_out = np.empty(len(point), dtype=int)
        step = _CHUNK // TREE_LEAF
        for i in range(0, len(point), step):
            p, lv = point[i : i + step], leaves[i : i + step]
            items, real = tree.leaf_items(lv)
            d2 = distances2(np.repeat(p, TREE_LEAF), items.reshape(-1)).reshape(items.shape)
            d2 = np.where(real, d2, np.inf)
            j = np.argmin(d2, axis=1)
            d2_out[i : i + len(p)] = d2[np.arange(len(p)), j]
            i_out[i : i + len(p)] = items[np.arange(len(p)), j]
        return d2_out, i_out

    return leaf_best


def nearest_samples(points, reference, chunk=64):
    """For each of ``points`` (N, K, 3), the index of the nearest ``reference`` (M, K, 3).

    Exact, ties to the lowest index (as ``np.argmin`` over all of ``reference``): a
    branch-and-bound search over :class:`_BoxTree` boxes of the reference samples.
    ``chunk`` is kept for compatibility; it no longer matters.
    """
    return _nearest_samples(points, reference)


def _nearest_samples(points, reference, hints=()):
    """:func:`nearest_samples`, trying first the samples of ``hints`` (arrays (N,) of
    reference indices likely near each point)."""
    a = np.asarray(points, dtype=float).reshape(len(points), -1)
    b = np.asarray(reference, dtype=float).reshape(len(reference), -1)
    # A sample equal to the one before it never wins: the earlier one ties and comes first.
    kept = np.flatnonzero(np.concatenate([[True], np.any(b[1:] != b[:-1], axis=1)]))
    b = b[kept]
    tree = _BoxTree(b, segments=False)

    # The squared distance of each point to the samples of its leaf.
    leaf_best = _leaf_best(tree, lambda p, k: np.sum((a[p] - b[k]) ** 2, axis=1))
    _, index = _nearest_items(tree, a, leaf_best, _leaf_guesses(tree, a, hints, kept))
    return kept[index]


def refine_nearest_times(points, ideal_points_at, times, lo, hi, iterations=40):
    """Golden-section refinement, for each of ``points`` (N, K, 3), of the ideal time
    nearest to it within [lo_i, hi_i] (the bracket around its nearest sample).

    Returns:
        (N,) times.
    """
    a = np.asarray(points, dtype=float).reshape(len(points), -1)

    def cost(tt):
        return np.sum((ideal_points_at(tt).reshape(len(tt), -1) - a) ** 2, axis=1)

    lo, hi = golden_section(
        cost, np.asarray(lo, dtype=float), np.asarray(hi, dtype=float), iterations
    )
    best = 0.5 * (lo + hi)
    # Never worse than the sample it started from.
    start = np.asarray(times, dtype=float)
    return np.where(cost(best) <= cost(start), best, start)


def continue_visits(t, s_near, points, ideal_points_at, dense_t, period):
    """``s_near`` with each revisited pose taken at the visit that continues the run.

    An ideal motion that reverses (a command undone by the next segment) passes the
    same poses twice; the nearest ideal time of a sample there is a tie that the
    search gives to the first visit, so a run that follows the command exactly would
    read as going back along the path and end at the first visit (progress 1/3 and
    "late by 2 s" for a turn there, back and there again). Where ``s_near`` goes back
    by more than half a control step, or ahead by more than the time step and one
    control step (a tie can go to a later visit too), the samples are taken in order: each at the
    nearest ideal time within a control step of the previous sample's (and one
    sample's time ahead; of equal ones, the one a time step on), refined, when that is
    as near as the nearest anywhere (within :data:`SAME_POSE_RELATIVE` of the hand
    points' size: the same pose, to the refinement's precision); else the nearest
    anywhere (the hand really went back, or jumped).

    Args:
        t: sample times (s), (N,).
        s_near: the nearest ideal time of each sample (s), (N,).
        points: the hand points of each sample, (N, 3, 3).
        ideal_points_at: function (times,) -> hand points (len, 3, 3).
        dense_t: the dense ideal times (s), increasing.
        period: the control period (s).

    Returns:
        (N,) ideal times.
    """
    jump = np.diff(s_near)
    steady = (jump >= -0.5 * period) & (jump <= np.diff(t) + period)
    if np.all(steady):
        return s_near
    points = np.asarray(points, dtype=float)
    scale = max(float(np.max(np.abs(points))), 1e-300)

    def distances(times, i):
        pts = ideal_points_at(times).reshape(len(times), -1)
        return np.linalg.norm(pts - points[i].reshape(-1), axis=1), pts

    out = np.array(s_near, dtype=float)
    nearest = np.linalg.norm((ideal_points_at(out) - points).reshape(len(out), -1), axis=1)
    moved = []
    for i in range(1, len(out)):
        if out[i - 1] == s_near[i - 1] and steady[i - 1]:
            continue  # the nearest goes on from the previous sample: no other visit
        lo = out[i - 1] - period
        hi = out[i - 1] + (t[i] - t[i - 1]) + period
        window = dense_t[(dense_t >= lo) & (dense_t <= hi)]
        candidates = np.concatenate([window, [out[i - 1], min(hi, dense_t[-1])]])
        d, pts = distances(candidates, i)
        # Of equally near candidates (to the spacing of the dense samples, which are
        # refined below), the one that goes on with the sample's time step.
        order = np.argsort(candidates)
        spacing = np.max(np.linalg.norm(np.diff(pts[order], axis=0), axis=1), initial=0.0)
        tie = np.flatnonzero(d <= np.min(d) + spacing + SAME_POSE_RELATIVE * scale)
        j = int(tie[np.argmin(np.abs(candidates[tie] - (out[i - 1] + t[i] - t[i - 1])))])
        if abs(candidates[j] - s_near[i]) <= period / DENSE_FACTOR:
            continue  # the visit the search found
        if d[j] <= nearest[i] + spacing + SAME_POSE_RELATIVE * scale:
            out[i] = candidates[j]
            moved.append(i)
    if moved:
        moved = np.array(moved)
        step = period / DENSE_FACTOR
        refined = refine_nearest_times(
            points[moved],
            ideal_points_at,
            out[moved],
            np.maximum(out[moved] - step, 0.0),
            np.minimum(out[moved] + step, dense_t[-1]),
        )
        d_r = np.linalg.norm(
            (ideal_points_at(refined) - points[moved]).reshape(len(moved), -1), axis=1
        )
        # Kept only where the visit that goes on is as near as the nearest anywhere.
        ok = d_r <= nearest[moved] + SAME_POSE_RELATIVE * scale
        out[moved] = np.where(ok, refined, s_near[moved])
    return out


def _pace_pauses(t, s_near, points, ideal_points_at, pauses, period, tolerance):
    """``s_near`` with each sample whose nearest ideal pose is a pause of the ideal
    motion (an interval [a, b] where it stands still: every time there is as near) taken
    at the time that goes on from the previous sample's, one sample's time later (a at
    the earliest, b at the latest), when that is as near as the nearest anywhere (within
    ``tolerance``, m). The search gives such a tie to a, so a hand standing where the
    ideal stands would read as stuck at a: "late by" the whole pause at its end.

    Args:
        t: sample times (s), (N,).
        s_near: the nearest ideal time of each sample (s), (N,).
        points: the hand points of each sample, (N, 3, 3).
        ideal_points_at: function (times,) -> hand points (len, 3, 3).
        pauses: the intervals [(a, b)] (s) (:meth:`IdealMotion.pauses`).
        period: the control period (s); s_near within period / 8 of a pause counts
            (the refinement's bracket).
        tolerance: the distance (m) within which two poses are the same.

    Returns:
        (N,) ideal times.
    """
    if not pauses:
        return s_near
    slack = period / DENSE_FACTOR
    pause_of = np.full(len(s_near), -1)
    for j, (a, b) in enumerate(pauses):
        pause_of[(s_near >= a - slack) & (s_near <= b + slack) & (pause_of < 0)] = j
    if not np.any(pause_of >= 0):
        return s_near
    candidates = np.array(s_near, dtype=float)
    prev, prev_t = float(t[0]), float(t[0])
    for i in range(len(s_near)):
        if pause_of[i] >= 0:
            a, b = pauses[pause_of[i]]
            candidates[i] = min(b, max(a, prev + float(t[i]) - prev_t))
        prev, prev_t = candidates[i], float(t[i])
    sel = np.flatnonzero(pause_of >= 0)

    def distances(times):
        return np.linalg.norm((ideal_points_at(times) - points[sel]).reshape(len(sel), -1), axis=1)

    ok = distances(candidates[sel]) <= distances(s_near[sel]) + tolerance
    out = np.array(s_near, dtype=float)
    out[sel[ok]] = candidates[sel[ok]]
    return out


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
    i = _lag_grid_argmin(grid, t_m, a_m, ideal_points_at, period / 4)
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    a, b = golden_section(lambda taus: np.array([cost(x) for x in taus]), lo, hi)
    return float(0.5 * (a[0] + b[0]))


def _lag_costs(taus, t_m, a_m, ideal_points_at):
    """The lag cost (mean squared hand-point distance, m^2) at each shift of ``taus``."""
    costs = np.empty(len(taus))
    chunk = max(1, 20000 // len(t_m))
    for i in range(0, len(taus), chunk):
        shifts = taus[i : i + chunk]
        shifted = (t_m[None, :] - shifts[:, None]).reshape(-1)
        ideal = ideal_points_at(shifted).reshape(len(shifts), len(t_m), -1)
        costs[i : i + chunk] = np.mean(np.sum((a_m[None] - ideal) ** 2, axis=2), axis=1)
    return costs


# At most this many shifts of the lag grid are evaluated exactly (see _lag_grid_argmin).
LAG_MAX_EXACT = 64


def _lag_grid_argmin(grid, t_m, a_m, ideal_points_at, step):
    """The index of the smallest :func:`_lag_costs` over ``grid`` (the first on ties).

    Every cost of the grid at once, as a cross-correlation: the shifted times t_k - tau_j
    fall on a lattice of ``step`` (the grid's step), where the ideal points are computed
    once, and sum_k a_k . ideal(t_k - tau_j) for every j is one FFT product. The costs so
    found are within a bound of the exact ones (the FFT's rounding, and the ideal's motion
    over the distance from each t_k to the lattice); the grid points that could be the
    smallest within that bound are evaluated exactly, as a plain evaluation of every grid
    point would (the first :data:`LAG_MAX_EXACT` of them: more only where the cost is
    flat to rounding, and there the first of exact ties wins as before).

    Args:
        grid: the shifts tau_j (s), increasing by ``step``.
        t_m: the sample times (s), (n,).
        a_m: the actual hand points at ``t_m``, (n, D).
        ideal_points_at: function of an array of times -> ideal hand points.
        step: the grid's step (s).

    Returns:
        An index into ``grid``.
    """
    n_grid = len(grid)
    n = len(t_m)
    u = (t_m - t_m[0]) / step
    lattice = np.rint(u).astype(int)
    # s from each t_k - tau_j to its lattice time (with the rounding of the times).
    eps = np.finfo(float).eps
    residual = np.abs(u - lattice) * step + 8.0 * eps * (np.max(np.abs(t_m)) + np.max(np.abs(grid)))
    # Ideal points at T_l = t_m[0] - grid[0] + (l - (n_grid - 1)) step, l = 0 .. L - 1:
    # the shifted time t_k - tau_j is (about) T at l = lattice_k - j + n_grid - 1.
    n_a = int(lattice[-1]) + 1
    n_i = n_a + n_grid - 1
    times_i = t_m[0] - grid[0] + (np.arange(n_i) - (n_grid - 1)) * step
    ideal = ideal_points_at(times_i).reshape(n_i, -1)
    A = np.zeros((n_a, a_m.shape[1]))
    np.add.at(A, lattice, a_m)
    W = np.bincount(lattice, minlength=n_a).astype(float)
    Q = np.sum(ideal**2, axis=1)
    size = 1 << int(math.ceil(math.log2(n_a + n_i)))
    # corr[c] = sum_n A[n] . ideal[n + c]: the convolution of A reversed with ideal.
    spec = np.zeros(size // 2 + 1, dtype=complex)
    for d in range(A.shape[1]):  # one coordinate at a time: a tenth of the memory
        spec += np.fft.rfft(A[::-1, d], size) * np.fft.rfft(ideal[:, d], size)
    cross = np.fft.irfft(spec, size)[n_a - 1 : n_a - 1 + n_grid]
    square = np.fft.irfft(np.fft.rfft(W[::-1], size) * np.fft.rfft(Q, size), size)[
        n_a - 1 : n_a - 1 + n_grid
    ]
    # Grid point j pairs with c = n_grid - 1 - j.
    approx = (np.sum(a_m**2) - 2.0 * cross[::-1] + square[::-1]) / n
    # The bound: the FFT's rounding (norm-wise, generous), and the ideal's motion over
    # the residuals: a change e_k of the ideal point changes |a - ideal|^2 by at most
    # e_k (2 |a - ideal| + e_k), so the mean by at most 2 sqrt(E2 approx) + E2.
    norms = (
        2.0 * np.linalg.norm(A) * np.linalg.norm(ideal)
        + np.linalg.norm(W) * np.linalg.norm(Q)
        + np.sum(a_m**2)
    )
    fft_error = 64.0 * eps * math.log2(size) * norms / n
    speed = np.max(np.linalg.norm(np.diff(ideal, axis=0), axis=1)) / step if n_i > 1 else 0.0
    # Twice the chord speed between lattice points bounds the ideal's speed while it
    # turns less than 3.79 rad a step (an arc is at most twice its chord up to there):
    # below 485 rad/s at the paper's period.
    E2 = float(np.mean((2.0 * speed * residual) ** 2))
    bound = fft_error + 2.0 * np.sqrt(E2 * np.maximum(approx, 0.0) + E2 * fft_error) + E2
    candidates = np.flatnonzero(approx - bound <= np.min(approx + bound))
    # Shifts past every sample time see the ideal's initial pose at every sample: the
    # same cost, of which only the first can be the first smallest.
    frozen = grid[candidates] >= t_m[-1]
    if np.count_nonzero(frozen) > 1:
        candidates = np.concatenate([candidates[~frozen], candidates[frozen][:1]])
    # A cost flat to rounding over very many shifts (an ideal motion standing still
    # while the hand moves): which of them is smallest is rounding noise, except for
    # exact ties, which go to the first; evaluate only the first ones.
    candidates = np.sort(candidates)[:LAG_MAX_EXACT]
    exact = _lag_costs(grid[candidates], t_m, a_m, ideal_points_at)
    return int(candidates[np.argmin(exact)])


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
    return [int(len(reversal_indices(v[:, j], limits[j], tolerance))) for j in range(v.shape[1])]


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


def oscillation_episodes(
    t,
    v,
    limits,
    *,
    min_reversals=OSCILLATION_MIN_REVERSALS,
    max_gap=OSCILLATION_MAX_GAP_S,
    tolerance=REVERSAL_TOLERANCE,
):
    """The oscillation episodes of every joint's rate, in time order.

    An episode is a run of at least ``min_reversals`` sign reversals of one joint's
    rate, each within ``max_gap`` seconds of the previous one.

    Returns:
        A list of :class:`OscillationEpisode`.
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
            window = v[first : g[-1] + 1, j]
            start, end = float(t[g[0]]), float(t[g[-1]])
            episodes.append(
                OscillationEpisode(
                    joint=j + 1,
                    start_s=start,
                    end_s=end,
                    reversals=len(g),
                    frequency_hz=float((len(g) - 1) / (2.0 * (end - start))),
                    peak_to_peak_rad_s=float(np.ptp(window)),
                )
            )
    episodes.sort(key=lambda e: (e.start_s, e.joint))
    return episodes


def main_oscillation(episodes):
    """The episode with the most reversals (ties: the earliest, then the lowest joint)."""
    if not episodes:
        return None
    return min(episodes, key=lambda e: (-e.reversals, e.start_s, e.joint))


# How far (rad) a joint solution of the pose just ahead may lie from the final
# configuration and still count as its continuation.
CONTINUATION_TOLERANCE = 0.2
# |sin theta5| below this: the wrist is singular and its self-motion (joints 4 and 6
# counter-rotating, the hand still) connects every split of theta4 + theta6.
SINGULAR_WRIST = 1e-3


def pushes_a_joint_past_its_limit(q, twist, lower, upper, margins, arm=kinematics.PAPER_ARM):
    """True when the resolved-rate continuation of ``twist`` at ``q`` drives a joint that is
    within ``margins`` (rad, per joint) of a limit outward."""
    # The equations' own rates: no limit binds, so the controller stops no joint (the
    # widest position limits a config takes, and a step of at most 1e9 rad/s x 1e-9 s =
    # 1 rad, so no joint within them reaches one).
    p = ControllerConfig(
        method="resolved_rate",
        rate_limits=(1e9,) * 6,
        position_lower=(-rr.MAX_ABS_LIMIT,) * 6,
        position_upper=(rr.MAX_ABS_LIMIT,) * 6,
        period=1e-9,
        limit_aware=False,
        arm=arm,
    )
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
            singular or np.all(d[3:] <= CONTINUATION_TOLERANCE)
        ):
            return False
    return True


# The exact joint path: no joint moves more than this between two of its points (rad;
# a longer step is halved, down to EXACT_PATH_MIN_STEP_S of ideal time, where a jump
# that remains is the wrist's self-motion at theta5 = 0 and costs its own time).
EXACT_PATH_MAX_JUMP = 0.02
EXACT_PATH_MIN_STEP_S = 1e-7
# Where the path leaves the joint limits or the reach: located to this ideal time (s).
EXACT_PATH_END_RESOLUTION_S = 1e-6


@dataclasses.dataclass(frozen=True)
class ExactPath:
    """The ideal motion's joint path from the start and its fastest traversal within
    the rate limits (:func:`exact_path`).

    Attributes:
        s: ideal times of the path's points (s), increasing from 0 to ``end_s``.
        q: the joint angles there (rad), (N, 6).
        t: the least time in which any controller within the rate limits brings the
            arm along the path to each point (s), (N,); at least ``s`` (no controller
            runs ahead of its command).
        end_s: where the path ends (s): the ideal motion's end, or where it leaves the
            joint limits or the arm's reach.
        leaves_limits: the path ends because it leaves the joint limits (or the reach)
            before the ideal motion ends.
    """

    s: np.ndarray
    q: np.ndarray
    t: np.ndarray
    end_s: float
    leaves_limits: bool

    def time_at(self, s):
        """The least time (s) to reach ideal time ``s`` on the path (``s`` <= ``end_s``)."""
        return float(np.interp(s, self.s, self.t))

    def ideal_time_at(self, t):
        """The farthest ideal time (s) the fastest controller reaches by time ``t`` (s)."""
        return float(np.interp(t, self.t, self.s))


def _continuation(R, p, q_prev, arm):
    """The joint solution of pose (R, p) nearest ``q_prev`` (largest joint difference),
    among one 2 pi window of each joint around it, or None out of reach."""
    sols = arm.inverse_kinematics(R, p, q_prev - math.pi, q_prev + math.pi)
    if not sols:
        return None
    sols = np.array(sols)
    return sols[int(np.argmin(np.max(np.abs(sols - q_prev), axis=1)))]


def exact_path(ideal, q0, end_s, lower, upper, rate_limits, *, step_s, arm=kinematics.PAPER_ARM):
    """The exact path of a run and the fastest traversal of it within the rate limits.

    The path: the ideal motion's joint angles from ``q0`` on, by the closed-form inverse
    kinematics (:meth:`wristdrake.arms.kinematics.ArmKinematics.inverse_kinematics`), each
    point the solution that continues the previous one (the same arm and wrist branch),
    points no more than :data:`EXACT_PATH_MAX_JUMP` apart; it ends at ``end_s`` or where
    it leaves the joint limits (or the reach). The traversal: with only velocity limits
    the time-optimal parameterization is explicit: the path speed ds/dt is at most
    min(1, min_i M_i / |dq_i/ds|), so the time is the integral of ds / (ds/dt), here
    the sum over the path's segments of max(ds, max_i |dq_i| / M_i).

    Args:
        ideal: the run's :class:`IdealMotion`.
        q0: the start (rad), six.
        end_s: the last ideal time to follow (s).
        lower, upper: joint limits (rad), six each.
        rate_limits: M_i (rad/s), six.
        step_s: the spacing of the path's first points (s); refined where joints move fast.
        arm: the arm's :class:`wristdrake.arms.kinematics.ArmKinematics`.

    Returns:
        The :class:`ExactPath`.
    """
    q0 = np.asarray(q0, dtype=float)
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    limits = np.asarray(rate_limits, dtype=float)
    slack = 1e-9  # rad, the limits' rounding

    grid = np.linspace(0.0, end_s, max(int(math.ceil(end_s / step_s)), 1) + 1)
    grid_poses = dict(zip(grid.tolist(), zip(*ideal.poses(grid), strict=True), strict=True))

    def point(s, q_prev):
        R, p = grid_poses[s] if s in grid_poses else ideal.pose(s)
        q = _continuation(R, p, q_prev, arm)
        if q is None or np.any(q < lower - slack) or np.any(q > upper + slack):
            return None
        return q

    s_pts, q_pts = [0.0], [q0]
    leaves = False
    for s_next in grid[1:]:
        pending = [float(s_next)]
        while pending:
            s_a, q_a, s_b = s_pts[-1], q_pts[-1], pending[-1]
            q_b = point(s_b, q_a)
            if q_b is None:
                # The path leaves the limits or the reach in (s_a, s_b]: halve toward
                # it (the points kept as close as anywhere else) to the resolution.
                if s_b - s_a > EXACT_PATH_END_RESOLUTION_S:
                    pending.append(0.5 * (s_a + s_b))
                    continue
                leaves = True
                break
            if np.max(np.abs(q_b - q_a)) > EXACT_PATH_MAX_JUMP and (
                s_b - s_a > EXACT_PATH_MIN_STEP_S
            ):
                pending.append(0.5 * (s_a + s_b))
                continue
            s_pts.append(s_b)
            q_pts.append(q_b)
            pending.pop()
        if leaves:
            break
    s_arr = np.array(s_pts)
    q_arr = np.array(q_pts)
    dt = np.maximum(np.diff(s_arr), np.max(np.abs(np.diff(q_arr, axis=0)) / limits, axis=1))
    t_arr = np.concatenate([[0.0], np.cumsum(dt)])
    return ExactPath(s=s_arr, q=q_arr, t=t_arr, end_s=float(s_arr[-1]), leaves_limits=bool(leaves))


def arrival_time(t, s_near, on_path, s):
    """When a run first reaches ideal time ``s`` on the path (s), or None.

    Args:
        t: sample times (s), (N,).
        s_near: the ideal time each sample is nearest to (s), (N,).
        on_path: per sample, whether the hand is on the path, (N,).
        s: the ideal time (s).

    Returns:
        The time, interpolated linearly between the two samples around the crossing.
    """
    ok = np.flatnonzero(on_path & (s_near >= s))
    if not len(ok):
        return None
    k = int(ok[0])
    if k == 0 or s_near[k - 1] >= s or not on_path[k - 1]:
        return float(t[k])
    f = (s - s_near[k - 1]) / (s_near[k] - s_near[k - 1])
    return float(t[k - 1] + f * (t[k] - t[k - 1]))


@dataclasses.dataclass(frozen=True)
class LagBound:
    """How far a run is from the fastest controller on its exact path (:func:`lag_bound`).

    Attributes:
        lag_at_ideal_s: the ideal time s* the lags are measured at (s).
        lag_bound_s: the least lag any controller within the rate limits has at s* on
            the exact path: T(s*) - s*, T the time-optimal traversal (s); ``None`` when
            the path ends before s*.
        lag_at_s: the run's lag at s*: when it first reaches s* on the path, less s*
            (s); ``None`` when it does not reach s* on the path.
        lag_excess_s: ``lag_at_s`` - ``lag_bound_s`` (s; 0 for a time-optimal run, up
            to the control step).
        on_path: the hand never leaves the path (tip within 5 mm times the arm's
            length scale of the ideal tip path, orientation within 2 deg of the
            nearest ideal orientation).
        late_s: for a run on the path that does not reach s*: the time the run ends
            behind the fastest controller, t_end - T(s_end) (s_end the ideal time
            where it ends); 0 when it reaches s*; ``None`` off the path.
        bound_completed: the fastest controller reaches the end of the exact path
            (the ideal end, or where the path leaves the joint limits), less the two
            control steps of slack that ``completed`` allows, within the window.
    """

    lag_at_ideal_s: float
    lag_bound_s: float | None
    lag_at_s: float | None
    lag_excess_s: float | None
    on_path: bool
    late_s: float | None
    bound_completed: bool


def lag_bound(path, t, s_near, on_path_samples, on_path, period, lag_at=None):
    """The :class:`LagBound` of a run.

    Args:
        path: the run's :class:`ExactPath` (to the ideal end or the window's end).
        t: sample times (s), (N,).
        s_near: per sample, the ideal time the hand is nearest to (s).
        on_path_samples: per sample, the hand on the path.
        on_path: the hand on the path throughout.
        period: the control period h (s).
        lag_at: the ideal time s* (s); by default the farthest ideal time the fastest
            controller reaches in the window, less the two control steps of slack that
            completion allows: min(end_s, T^-1(t_end)) - 2 h (not below 0).
    """
    t_end = float(t[-1])
    s_bound = min(path.end_s, path.ideal_time_at(t_end))
    s_star = max(0.0, s_bound - 2.0 * period) if lag_at is None else float(lag_at)
    bound = path.time_at(s_star) - s_star if s_star <= path.end_s else None
    arrived = arrival_time(t, s_near, on_path_samples, s_star)
    lag = None if arrived is None else arrived - s_star
    late = None
    if on_path:
        s_end = float(s_near[-1])
        late = (
            0.0 if arrived is not None else max(0.0, t_end - path.time_at(min(s_end, path.end_s)))
        )
    return LagBound(
        lag_at_ideal_s=s_star,
        lag_bound_s=bound,
        lag_at_s=lag,
        lag_excess_s=None if (lag is None or bound is None) else lag - bound,
        on_path=bool(on_path),
        late_s=late,
        bound_completed=bool(path.time_at(max(0.0, path.end_s - 2.0 * period)) <= t_end + 1e-9),
    )


def not_completed_note(metrics):
    """What a run that does not complete did, for a printed line: ``" (on the path,
    late by 1.234 s)"`` when it never leaves the path but ends behind the fastest
    controller within the rate limits, ``" (on the path, as far as the fastest
    controller)"`` when it is where that controller is (which does not complete
    either); empty otherwise (completed, off the path, or no bound)."""
    if metrics.completed or not metrics.on_path or metrics.late_s is None:
        return ""
    if metrics.late_s > 0.0:
        return f" (on the path, late by {metrics.late_s:.3f} s)"
    return " (on the path, as far as the fastest controller)"


def dynamic_metrics(q, qd, u, effort_limits):
    """What a dynamic arm's servos did.

    Args:
        q: the plant's measured angles (rad), (N, 6).
        qd: the servo's desired angles (rad), (N, 6).
        u: the joint torques applied (N m), (N, 6).
        effort_limits: the actuators' effort limits (N m), six.

    Returns:
        The :class:`DynamicMetrics`.
    """
    q, qd, u = (np.asarray(a, dtype=float) for a in (q, qd, u))
    limits = np.asarray(effort_limits, dtype=float)
    ratio = np.abs(u) / limits
    return DynamicMetrics(
        max_tracking_error_rad=tuple(float(x) for x in np.max(np.abs(q - qd), axis=0)),
        max_torque_ratio=tuple(float(x) for x in np.max(ratio, axis=0)),
        torque_limit_steps=tuple(int(x) for x in np.sum(ratio >= 1.0 - 1e-9, axis=0)),
    )


def analyze(log, lag_at=None):
    """The :class:`Metrics` of a :class:`wristdrake.simulation.runner.RunLog`.

    For a dynamic arm's log the probe-tip analysis is of the measured arm, and
    ``dynamic`` holds its :func:`dynamic_metrics`. ``lag_at``: the ideal time (s) of
    ``lag_at_s`` and ``lag_bound_s``, as in :func:`analyze_run` (default: s*).
    """
    metrics = _analyze_log(log, lag_at)
    if log.qd is not None:
        metrics = dataclasses.replace(
            metrics, dynamic=dynamic_metrics(log.q, log.qd, log.u, log.effort_limits)
        )
    return metrics


def _analyze_log(log, lag_at=None):
    scenario = log.scenario
    return analyze_run(
        t=log.t,
        q=log.q,
        v=log.v,
        tip=log.tip,
        segments=scenario.command_segments(),
        rate_limits=log.rate_limits,
        lower=log.lower,
        upper=log.upper,
        period=scenario.controller.period,
        duration=scenario.duration,
        arm=log.kinematics if log.kinematics is not None else kinematics.PAPER_ARM,
        lag_at=lag_at,
    )


def analyze_run(
    *,
    t,
    q,
    v,
    segments,
    rate_limits,
    lower,
    upper,
    tip=None,
    period=None,
    duration=None,
    probe_length=None,
    arm=kinematics.PAPER_ARM,
    lag_at=None,
):
    """The :class:`Metrics` of a run given as arrays.

    Args:
        t: sample times (s), (N,), from the start of the command (t[0] = 0).
        q: joint angles (rad), (N, 6), at ``t``.
        v: joint rates the controller commanded at ``t`` (rad/s), (N, 6).
        segments: the commanded twist schedule [(start s, [wx, wy, wz, vx, vy, vz])],
            hand axes (rad/s, m/s), as :meth:`wristdrake.scenarios.Scenario.command_segments`.
        rate_limits: M_i, six (rad/s).
        lower, upper: joint position limits, six each (rad).
        tip: the probe tip (m), (N, 3); by default computed from ``q``.
        period: the control period (s); by default t[1] - t[0].
        duration: the scenario's duration (s); by default t[-1].
        probe_length: the length (m) of the hand points that represent the hand's
            orientation (along its X and Y axes); by default the paper's probe length
            times the arm's length scale (its reach / 0.864 m), so that the nearest
            point and the lag weigh position and orientation alike on an arm of any size.
        arm: the arm's :class:`wristdrake.arms.kinematics.ArmKinematics` (default: the
            paper's), whose ``p_HT`` is the tracked tip.
        lag_at: the ideal time s* (s) of ``lag_at_s`` and ``lag_bound_s`` (default:
            as :func:`lag_bound`).

    Returns:
        The :class:`Metrics` (``dynamic`` is ``None``).

    Raises:
        ValueError: arrays of the wrong shape or not finite, times not increasing.
    """
    run = _checked_run(t, q, v, rate_limits, lower, upper, tip, period, duration, arm)
    if probe_length is None:
        probe_length = kinematics.PROBE_LENGTH * arm.lengths.length_scale
    ideal = IdealMotion(segments, run.q[0], probe_length, arm=arm)
    lag, deviation, s_near, orientation = _track(run, ideal, probe_length, arm)
    error = np.linalg.norm(run.tip - ideal.tip(run.t), axis=1)

    # Completion: where the run ends along the ideal motion.
    ideal_end = ideal.end_time(run.duration)
    s_end = float(s_near[-1])
    tolerance_m = COMPLETION_TOLERANCE_M * arm.lengths.length_scale
    completed, blocked = _completion(run, ideal, deviation, orientation, s_end, tolerance_m, arm)
    bound = _against_the_bound(run, ideal, deviation, orientation, s_near, tolerance_m, arm, lag_at)
    return Metrics(
        path_deviation_m=float(np.max(deviation)),
        final_deviation_m=float(deviation[-1]),
        lag_s=None if lag is None else float(lag),
        max_error_m=float(np.max(error)),
        orientation_error_deg=float(np.degrees(np.max(orientation))),
        completed=completed,
        stopped_by_joint_limit=blocked,
        progress=float(min(1.0, s_end / ideal_end)) if ideal_end > 0 else 1.0,
        final_positions_deg=tuple(float(x) for x in np.degrees(run.q[-1])),
        **_rate_fields(run),
        **_fields_dict(bound),
    )


class _RunArrays(typing.NamedTuple):
    """A run's arrays as :func:`analyze_run` checked them (SI units)."""

    t: np.ndarray  # (N,) s
    q: np.ndarray  # (N, 6) rad
    v: np.ndarray  # (N, 6) rad/s
    limits: np.ndarray  # (6,) rad/s
    lower: np.ndarray  # (6,) rad
    upper: np.ndarray  # (6,) rad
    tip: np.ndarray  # (N, 3) m
    h: float  # the control period, s
    t_end: float  # the last sample's time, s
    duration: float  # s


def _checked_run(t, q, v, rate_limits, lower, upper, tip, period, duration, arm):
    """:func:`analyze_run`'s arguments checked and as arrays (:class:`_RunArrays`).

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
    return _RunArrays(t, q, v, limits, lower, upper, tip_a, h, t_end, duration)


def _track(run, ideal, probe_length, arm):
    """Where the run is against the ideal motion: (the lag in s or None, the tip's
    distance from the ideal tip path per sample in m, the nearest ideal time per sample
    in s, the orientation error there per sample in rad)."""
    t, h, L, P = run.t, run.h, probe_length, arm.p_HT
    dense_t = np.linspace(0.0, run.t_end, max(int(round(run.t_end / h)), 1) * DENSE_FACTOR + 1)
    R_i, p_i = ideal.poses(dense_t)
    tip_i = p_i + R_i @ P
    pts_i = hand_points(R_i, p_i, L, P)

    R_a, p_a = actual_poses(run.q, arm)
    pts_a = hand_points(R_a, p_a, L, P)

    def ideal_points_at(times):
        Rs, ps = ideal.poses(times)
        return hand_points(Rs, ps, L, P)

    lag = estimate_lag(t, pts_a, ideal_points_at, h)

    # First guesses of each sample's nearest dense ideal sample (the searches are exact
    # whatever the guess; a good one makes them fast): the same time, and the time
    # one lag earlier.
    def dense_index(times):
        return np.minimum(np.searchsorted(dense_t, times), len(dense_t) - 1)

    hints = [dense_index(t)] + ([] if lag is None else [dense_index(t - lag)])
    deviation = _distance_to_polyline(run.tip, tip_i, hints)

    # Nearest point of the ideal motion for each sample (hand points): the nearest
    # dense sample, then refined between its neighbours.
    match = _nearest_samples(pts_a, pts_i, hints)
    lo = dense_t[np.maximum(match - 1, 0)]
    hi = dense_t[np.minimum(match + 1, len(dense_t) - 1)]
    s_near = refine_nearest_times(pts_a, ideal_points_at, dense_t[match], lo, hi)
    s_near = continue_visits(t, s_near, pts_a, ideal_points_at, dense_t, h)
    s_near = _pace_pauses(
        t,
        s_near,
        pts_a,
        ideal_points_at,
        ideal.pauses(run.duration),
        h,
        SAME_POSE_RELATIVE * ideal.size,
    )
    R_near, _ = ideal.poses(s_near)
    orientation = kinematics.rotation_angle(R_a, R_near)
    return lag, deviation, s_near, orientation


def _completion(run, ideal, deviation, orientation, s_end, tolerance_m, arm):
    """(completed, stopped by a joint limit) of a run that ends at ideal time ``s_end``."""
    h, q, limits = run.h, run.q, run.limits
    ideal_end = ideal.end_time(run.duration)
    on_path = (
        deviation[-1] <= tolerance_m and math.degrees(orientation[-1]) <= COMPLETION_TOLERANCE_DEG
    )
    # Within two control steps of the end (a hand that lags its command by up to two
    # steps has still arrived). An ideal motion shorter than four control steps gets
    # no such slack, nor the joint-limit rule below (both assume steps short against
    # the motion): with a period that long, a run of two samples would count as
    # arrived without the hand moving.
    steps_are_short = ideal_end >= 4 * h
    reached = s_end >= ideal_end - (2 * h if steps_are_short else 0.0)
    # Short of the end, the run still completes when the ideal motion leaves what the
    # arm can reach within its joint limits right there (two control steps further on):
    # then no controller could have followed it further.
    # The hand stops at a joint limit (within two steps of motion) that the command
    # pushes against, and the pose just ahead is out of the arm's reach from there.
    blocked = bool(
        on_path
        and not reached
        and steps_are_short
        and pushes_a_joint_past_its_limit(
            q[-1], ideal.twist_at(s_end), run.lower, run.upper, 2 * h * limits, arm
        )
        and out_of_reach(ideal, min(s_end + 2 * h, ideal_end), q[-1], run.lower, run.upper, arm)
    )
    return bool(on_path and (reached or blocked)), blocked


def _against_the_bound(run, ideal, deviation, orientation, s_near, tolerance_m, arm, lag_at):
    """The bound (the fastest controller on the exact path) and where the run is
    against it (:func:`lag_bound`)."""
    on_path_samples = (deviation <= tolerance_m) & (
        np.degrees(orientation) <= COMPLETION_TOLERANCE_DEG
    )
    ideal_end = ideal.end_time(run.duration)
    path = exact_path(
        ideal,
        run.q[0],
        min(ideal_end, run.t_end),
        run.lower,
        run.upper,
        run.limits,
        step_s=run.h,
        arm=arm,
    )
    return lag_bound(
        path, run.t, s_near, on_path_samples, bool(np.all(on_path_samples)), run.h, lag_at
    )


def _rate_fields(run):
    """The :class:`Metrics` fields of the joint rates and motion (ratios to M_i)."""
    t, q, v, limits = run.t, run.q, run.v, run.limits
    return dict(
        rate_reversals=tuple(rate_reversals(v, limits)),
        rate_roughness=tuple(rate_roughness(v, limits)),
        rate_high_frequency=tuple(rate_high_frequency(v, limits)),
        oscillation=main_oscillation(oscillation_episodes(t, v, limits)),
        max_rate_ratio=float(np.max(np.abs(v) / limits)),
        max_motion_ratio=float(np.max(np.abs(np.diff(q, axis=0)) / np.diff(t)[:, None] / limits)),
    )


def _check_array(name, value, shape):
    a = np.asarray(value, dtype=float)
    if a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} has a NaN or infinite entry")
    return a
