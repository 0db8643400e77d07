"""The control step compiled with numba: :func:`wristdrake.resolved_rate.solve_step`
as one nopython kernel, and the integrator's step beside it (the optional ``fast``
extra: ``pip install wristdrake[fast]``).

The whole step is ported, branching included (faults, hold, the arm filter with
its SVD path, the coordinated movement and its target search, the dead band,
rate scaling, limit_aware, the at-limit rule, the AB2 books, the overflow
rescue, any arm through its :class:`~wristdrake.kinematics.ArmKinematics`
numbers), so one call from the controller does the whole update without a
Python object per step. The pure-Python functions of
:mod:`wristdrake.resolved_rate` stay the reference; ``tests/test_fast.py``
checks that both agree to 1e-12 on random steps of every shipped arm, and that
the integrator's kernel gives :func:`wristdrake.integrator.integrate_step`'s
numbers to the bit.

- :data:`AVAILABLE`: True when numba imports and ``WRISTDRAKE_NO_JIT`` is not set
  to a non-empty value other than ``0``.
- :func:`pack_parameters`: a :class:`~wristdrake.params.ControllerConfig` as the
  kernel's float vector.
- :func:`step`: one step on packed parameters and a 13-vector memory (clean
  rates, pending, started); :func:`step_into` the same read from and written into
  the controller's named state groups in place (one call per update).
- :func:`solve_step`: the same with :func:`~wristdrake.resolved_rate.solve_step`'s
  arguments and result (for tests and direct use).
- :func:`integrate_into`: :func:`wristdrake.integrator.integrate_step` in place on
  the integrator's state groups; :func:`integrate_step` the same with the
  reference's arguments and result.

The kernels are compiled with ``cache=True``: the first call in a new environment
compiles them (a few seconds, see ``wristdrake bench``), later processes load them
from numba's cache next to this file (or ``NUMBA_CACHE_DIR``).

``singular_tolerance`` > 0 (the tube of
:func:`~wristdrake.resolved_rate.solve_tolerant_step`) is not compiled: such a
config runs the Python reference (:func:`solve_step` calls it, the controller
uses it, and :func:`pack_parameters` refuses the config, so the kernel never
computes the exact step in its place).

The 3x3 singular-value decomposition of the arm filter is a one-sided Jacobi
sweep (numba's ``np.linalg`` would need SciPy's LAPACK); the smallest singular
vector is the cross product of the other two, so a lost direction is exact.
"""

import math
import os

import numpy as np

from wristdrake import resolved_rate as rr

try:
    if os.environ.get("WRISTDRAKE_NO_JIT", "") not in ("", "0"):
        raise ImportError("WRISTDRAKE_NO_JIT is set")
    import numba
except ImportError:  # the pure-Python path only
    numba = None

AVAILABLE = numba is not None

# Layout of the packed parameters (indices into the float vector).
_METHOD, _DEAD_BAND, _BAND, _RATES, _LOWER, _UPPER = 0, 1, 2, 3, 9, 15
_PERIOD, _AB2, _THRESHOLD, _DAMPING, _LIMIT_AWARE = 21, 22, 23, 24, 25
_A1, _B, _C1, _C2, _K, _PSI3, _IDENTITY, _SIGNS, _OFFSETS, _R_FH, _P_FH = (
    26,
    27,
    28,
    29,
    30,
    31,
    32,
    33,
    39,
    45,
    54,
)
_LOWER_MODEL, _UPPER_MODEL = 57, 63  # the limits in the model's joints
PARAMETER_SIZE = 69
# Layout of the result vector.
_OUT_RATES, _OUT_MODE, _OUT_SCALE, _OUT_STATUS, _OUT_FAULT, _OUT_MEMORY = 0, 6, 7, 8, 9, 10
RESULT_SIZE = 23
MEMORY_SIZE = 13


def pack_parameters(p):
    """The kernel's parameter vector (float64, :data:`PARAMETER_SIZE`) of ``p``.

    Args:
        p: :class:`wristdrake.params.ControllerConfig` (model joint convention;
            the limits are packed as canonical angles, as the equations use them).

    Raises:
        ValueError: ``p.singular_tolerance`` > 0 (not compiled).
    """
    if p.singular_tolerance != 0.0:
        raise ValueError(
            "the compiled kernel does not compute singular_tolerance > 0; "
            "use wristdrake.resolved_rate.solve_step (the controller does)"
        )
    c = p.canonical
    arm = p.arm
    lengths = arm.lengths
    k, psi3 = lengths.forearm
    out = np.zeros(PARAMETER_SIZE)
    out[_METHOD] = 1.0 if p.method == "coordinated" else 0.0
    out[_DEAD_BAND] = p.dead_band
    out[_BAND] = p.coordination_band
    out[_RATES : _RATES + 6] = p.rate_limits
    out[_LOWER : _LOWER + 6] = c.position_lower
    out[_UPPER : _UPPER + 6] = c.position_upper
    out[_PERIOD] = p.period
    out[_AB2] = 1.0 if p.integrator == "ab2" else 0.0
    out[_THRESHOLD], out[_DAMPING] = p.arm_filter  # scaled to the arm's size
    out[_LIMIT_AWARE] = 1.0 if p.limit_aware else 0.0
    out[_A1], out[_B], out[_C1], out[_C2] = lengths.a1, lengths.b, lengths.c1, lengths.c2
    out[_K], out[_PSI3] = k, psi3
    out[_IDENTITY] = 1.0 if arm.canonical_is_model else 0.0
    out[_SIGNS : _SIGNS + 6] = arm.signs
    out[_OFFSETS : _OFFSETS + 6] = arm.offsets
    out[_R_FH : _R_FH + 9] = np.asarray(arm.R_FH, dtype=float).reshape(9)
    out[_P_FH : _P_FH + 3] = arm.p_FH
    out[_LOWER_MODEL : _LOWER_MODEL + 6] = p.position_lower
    out[_UPPER_MODEL : _UPPER_MODEL + 6] = p.position_upper
    return out


def solve_step(q, twist, p, memory, packed=None):
    """:func:`wristdrake.resolved_rate.solve_step` through the compiled kernel.

    Args:
        q, twist, p, memory: as :func:`wristdrake.resolved_rate.solve_step`.
        packed: :func:`pack_parameters` of ``p`` (computed when None).

    Returns:
        :class:`wristdrake.resolved_rate.StepResult`.

    With ``p.singular_tolerance`` > 0: the Python reference's result (the tube is
    not compiled).
    """
    if p.singular_tolerance != 0.0:
        return rr.solve_step(q, twist, p, memory)
    if packed is None:
        packed = pack_parameters(p)
    mem = np.concatenate(
        [memory.clean_rates, memory.pending, [1.0 if memory.started else 0.0]]
    ).astype(float)
    out = step(np.asarray(q, dtype=float), np.asarray(twist, dtype=float), packed, mem)
    return rr.StepResult(
        rates=out[0:6].copy(),
        mode=int(out[_OUT_MODE]),
        scale=float(out[_OUT_SCALE]),
        status=int(out[_OUT_STATUS]),
        fault=int(out[_OUT_FAULT]),
        memory=rr.StepMemory(
            clean_rates=out[10:16].copy(), pending=out[16:22].copy(), started=bool(out[22])
        ),
    )


def _jit(fn):
    if numba is None:
        return fn
    return numba.njit(cache=True, nogil=True)(fn)


MAX_ABS_POSITION = rr.MAX_ABS_POSITION
HUGE_TWIST = rr.HUGE_TWIST
TILT_TOLERANCE = rr.TILT_TOLERANCE
ALIGN_TOLERANCE = rr.ALIGN_TOLERANCE
TAIL_CUTOFF = rr.TAIL_CUTOFF
ARM_DAMPED_TOLERANCE = rr.ARM_DAMPED_TOLERANCE
WRIST_RELATIVE_FLOOR = rr.WRIST_RELATIVE_FLOOR
ALIGNED_TOLERANCE = rr.ALIGNED_TOLERANCE
EPS = rr.EPS
LIMIT_BRAKE_TIME = rr.LIMIT_BRAKE_TIME
LIMIT_MARGIN = rr.LIMIT_MARGIN
FAULT_TWIST_NOT_FINITE = rr.FAULT_TWIST_NOT_FINITE
FAULT_POSITIONS_NOT_FINITE = rr.FAULT_POSITIONS_NOT_FINITE
FAULT_RATES_NOT_FINITE = rr.FAULT_RATES_NOT_FINITE
FAULT_POSITIONS_OUT_OF_RANGE = rr.FAULT_POSITIONS_OUT_OF_RANGE
STATUS_DEAD_BAND = rr.STATUS_DEAD_BAND
STATUS_ARM_DAMPED = rr.STATUS_ARM_DAMPED
STATUS_SETTLING = rr.STATUS_SETTLING
STATUS_BLOCKED = rr.STATUS_BLOCKED
STATUS_HOLD = rr.STATUS_HOLD
STATUS_LIMIT_SLOWED = rr.STATUS_LIMIT_SLOWED
STATUS_AT_LIMIT = rr.STATUS_AT_LIMIT


@_jit
def _held(out, fault, status, mode):
    """Zero rates, every joint held; memory cleared and started (rr._held)."""
    for i in range(RESULT_SIZE):
        out[i] = 0.0
    out[_OUT_MODE] = mode
    out[_OUT_SCALE] = 1.0 if status == STATUS_HOLD else 0.0
    out[_OUT_STATUS] = status
    out[_OUT_FAULT] = fault
    out[22] = 1.0


@_jit
def _hand_rotation(q, R):
    """kinematics.hand_rotation, into R (3x3)."""
    c1, s1 = math.cos(q[0]), math.sin(q[0])
    c23, s23 = math.cos(q[1] + q[2]), math.sin(q[1] + q[2])
    c4, s4 = math.cos(q[3]), math.sin(q[3])
    c5, s5 = math.cos(q[4]), math.sin(q[4])
    c6, s6 = math.cos(q[5]), math.sin(q[5])
    w00 = c4 * c5 * c6 - s4 * s6
    w01 = -c4 * c5 * s6 - s4 * c6
    w02 = c4 * s5
    w10 = s4 * c5 * c6 + c4 * s6
    w11 = -s4 * c5 * s6 + c4 * c6
    w12 = s4 * s5
    w20 = -s5 * c6
    w21 = s5 * s6
    w22 = c5
    a00, a01, a02 = c1 * c23, -s1, c1 * s23
    a10, a11, a12 = s1 * c23, c1, s1 * s23
    a20, a22 = -s23, c23
    R[0, 0] = a00 * w00 + a01 * w10 + a02 * w20
    R[0, 1] = a00 * w01 + a01 * w11 + a02 * w21
    R[0, 2] = a00 * w02 + a01 * w12 + a02 * w22
    R[1, 0] = a10 * w00 + a11 * w10 + a12 * w20
    R[1, 1] = a10 * w01 + a11 * w11 + a12 * w21
    R[1, 2] = a10 * w02 + a11 * w12 + a12 * w22
    R[2, 0] = a20 * w00 + a22 * w20
    R[2, 1] = a20 * w01 + a22 * w21
    R[2, 2] = a20 * w02 + a22 * w22


@_jit
def _jacobi_svd(J, U, S, V):
    """J = U diag(S) V^T for a 3x3 J (one-sided Jacobi).

    U's columns: the largest's J V_i / S_i; the middle one's too, made orthogonal to
    it (any unit vector orthogonal to it when S_i is rounding noise); the smallest's
    the cross product of those two, signed as J V_i, so U is orthonormal even where
    J has rank 1 or 2."""
    A = J.copy()
    for i in range(3):
        for j in range(3):
            V[i, j] = 1.0 if i == j else 0.0
    for _ in range(60):
        rotated = False
        for p in range(2):
            for r in range(p + 1, 3):
                alpha = A[0, p] * A[0, p] + A[1, p] * A[1, p] + A[2, p] * A[2, p]
                beta = A[0, r] * A[0, r] + A[1, r] * A[1, r] + A[2, r] * A[2, r]
                gamma = A[0, p] * A[0, r] + A[1, p] * A[1, r] + A[2, p] * A[2, r]
                if gamma == 0.0 or abs(gamma) <= 1e-17 * math.sqrt(alpha * beta):
                    continue
                rotated = True
                zeta = (beta - alpha) / (2.0 * gamma)
                t = (1.0 if zeta >= 0.0 else -1.0) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                c = 1.0 / math.sqrt(1.0 + t * t)
                s = c * t
                for i in range(3):
                    ap, ar = A[i, p], A[i, r]
                    A[i, p], A[i, r] = c * ap - s * ar, s * ap + c * ar
                    vp, vr = V[i, p], V[i, r]
                    V[i, p], V[i, r] = c * vp - s * vr, s * vp + c * vr
        if not rotated:
            break
    for j in range(3):
        S[j] = math.sqrt(A[0, j] * A[0, j] + A[1, j] * A[1, j] + A[2, j] * A[2, j])
    # Columns by decreasing singular value: i0 >= i1 >= i2.
    i0, i1, i2 = 0, 1, 2
    if S[i1] > S[i0]:
        i0, i1 = i1, i0
    if S[i2] > S[i1]:
        i1, i2 = i2, i1
    if S[i1] > S[i0]:
        i0, i1 = i1, i0
    negligible = S[i0] * 3.0 * 2.220446049250313e-16
    if S[i0] > 0.0:
        for i in range(3):
            U[i, i0] = A[i, i0] / S[i0]
    else:
        U[0, i0], U[1, i0], U[2, i0] = 1.0, 0.0, 0.0
    if S[i1] > negligible:
        for i in range(3):
            U[i, i1] = A[i, i1] / S[i1]
    else:
        # Any unit vector orthogonal to U_i0: across the axis U_i0 leans on least.
        axis = 0
        for i in range(1, 3):
            if abs(U[i, i0]) < abs(U[axis, i0]):
                axis = i
        for i in range(3):
            U[i, i1] = 1.0 if i == axis else 0.0
    # Gram-Schmidt against U_i0, then normalize.
    proj = U[0, i1] * U[0, i0] + U[1, i1] * U[1, i0] + U[2, i1] * U[2, i0]
    for i in range(3):
        U[i, i1] -= proj * U[i, i0]
    norm = math.sqrt(U[0, i1] ** 2 + U[1, i1] ** 2 + U[2, i1] ** 2)
    for i in range(3):
        U[i, i1] /= norm
    U[0, i2] = U[1, i0] * U[2, i1] - U[2, i0] * U[1, i1]
    U[1, i2] = U[2, i0] * U[0, i1] - U[0, i0] * U[2, i1]
    U[2, i2] = U[0, i0] * U[1, i1] - U[1, i0] * U[0, i1]
    # The pair (U_i2, V_i2) must have J V_i2 = S_i2 U_i2: A's column (J V_i2) signs it.
    dot = U[0, i2] * A[0, i2] + U[1, i2] * A[1, i2] + U[2, i2] * A[2, i2]
    if dot < 0.0:
        for i in range(3):
            U[i, i2] = -U[i, i2]


@_jit
def _solve3(J, v, x):
    """x = J^-1 v by Gaussian elimination with partial pivoting (LAPACK's gesv order)."""
    A = J.copy()
    b = v.copy()
    for col in range(3):
        piv = col
        for r in range(col + 1, 3):
            if abs(A[r, col]) > abs(A[piv, col]):
                piv = r
        if piv != col:
            for j in range(3):
                A[col, j], A[piv, j] = A[piv, j], A[col, j]
            b[col], b[piv] = b[piv], b[col]
        for r in range(col + 1, 3):
            f = A[r, col] / A[col, col]
            for j in range(col, 3):
                A[r, j] -= f * A[col, j]
            b[r] -= f * b[col]
    for r in range(2, -1, -1):
        acc = b[r]
        for j in range(r + 1, 3):
            acc -= A[r, j] * x[j]
        x[r] = acc / A[r, r]


@_jit
def _arm_rates(v_B, q, P, u):
    """resolved_rate.arm_rates into u[0:3]; returns the damped flag."""
    if v_B[0] == 0.0 and v_B[1] == 0.0 and v_B[2] == 0.0:
        u[0] = u[1] = u[2] = 0.0
        return False
    threshold, max_damping = P[_THRESHOLD], P[_DAMPING]
    k, psi3 = P[_K], P[_PSI3]
    s2, c2 = math.sin(q[1]), math.cos(q[1])
    s23, c23 = math.sin(q[1] + q[2] + psi3), math.cos(q[1] + q[2] + psi3)
    c1, s1 = math.cos(q[0]), math.sin(q[0])
    reach = P[_A1] + P[_C2] * s2 + k * s23
    d2 = P[_C2] * c2 + k * c23
    d3 = k * c23
    h2 = -P[_C2] * s2 - k * s23
    h3 = -k * s23
    b = P[_B]
    J = np.empty((3, 3))
    J[0, 0], J[0, 1], J[0, 2] = -s1 * reach - c1 * b, c1 * d2, c1 * d3
    J[1, 0], J[1, 1], J[1, 2] = c1 * reach - s1 * b, s1 * d2, s1 * d3
    J[2, 0], J[2, 1], J[2, 2] = 0.0, h2, h3
    det = (
        J[0, 0] * (J[1, 1] * J[2, 2] - J[1, 2] * J[2, 1])
        - J[0, 1] * (J[1, 0] * J[2, 2] - J[1, 2] * J[2, 0])
        + J[0, 2] * (J[1, 0] * J[2, 1] - J[1, 1] * J[2, 0])
    )
    # numpy's pairwise sum of the nine squares (eight accumulators, then the ninth).
    f = J.ravel()
    sq = f * f
    frob = ((sq[0] + sq[1]) + (sq[2] + sq[3])) + ((sq[4] + sq[5]) + (sq[6] + sq[7]))
    frob = frob + sq[8]
    x = np.empty(3)
    if 2.0 * abs(det) >= threshold * frob:
        _solve3(J, v_B, x)
        u[0], u[1], u[2] = x[0], x[1], x[2]
        return False
    U = np.empty((3, 3))
    S = np.empty(3)
    V = np.empty((3, 3))
    _jacobi_svd(J, U, S, V)
    coeff = np.empty(3)
    size = 0.0
    for i in range(3):
        coeff[i] = U[0, i] * v_B[0] + U[1, i] * v_B[1] + U[2, i] * v_B[2]
        size = max(size, abs(coeff[i]))
    damped = False
    g = np.empty(3)
    s_max = max(S[0], max(S[1], S[2]))
    lost_below = s_max * 3.0 * 2.220446049250313e-16
    for i in range(3):
        s = S[i]
        if s <= lost_below:
            g[i] = 0.0
            lost = abs(coeff[i]) / size if size > 0.0 else 0.0
            damped = damped or lost > ARM_DAMPED_TOLERANCE
        elif s < threshold:
            lam2 = (1.0 - (s / threshold) ** 2) * max_damping**2
            g[i] = s / (s * s + lam2) if s * s + lam2 > 0.0 else 0.0
            lost = (1.0 - s * g[i]) * (abs(coeff[i]) / size) if size > 0.0 else 0.0
            damped = damped or lost > ARM_DAMPED_TOLERANCE
        else:
            g[i] = 1.0 / s
    for r in range(3):
        u[r] = V[r, 0] * g[0] * coeff[0] + V[r, 1] * g[1] * coeff[1] + V[r, 2] * g[2] * coeff[2]
    return damped


@_jit
def _wrist_rates(w456, theta5, theta6, dead_band, u):
    """resolved_rate.wrist_rates into u[3:6]; returns the banded flag."""
    wx, wy, wz = w456[0], w456[1], w456[2]
    s6, c6 = math.sin(theta6), math.cos(theta6)
    s5, c5 = math.sin(theta5), math.cos(theta5)
    theta5_dot = wx * s6 + wy * c6
    numerator = -wx * c6 + wy * s6
    band = dead_band
    if numerator != 0.0:
        peak = max(abs(wx), abs(wy), abs(wz))
        size = peak * math.sqrt((wx / peak) ** 2 + (wy / peak) ** 2 + (wz / peak) ** 2)
        band = max(band, WRIST_RELATIVE_FLOOR * (abs(numerator) / size))
    banded = abs(s5) < band
    if banded:
        s5 = band * (1.0 if s5 >= 0.0 else -1.0)
    theta4_dot = numerator / s5
    u[3] = theta4_dot
    u[4] = theta5_dot
    u[5] = wz - theta4_dot * c5
    return banded and numerator != 0.0


@_jit
def _coordination_target(theta4, theta5, theta6, wx, wy, lower, upper, margin):
    """resolved_rate.coordination_target: (found, target)."""
    phi = math.atan2(wx, wy)
    k_lo = int(math.ceil((lower[5] - phi) / math.pi - 1e-12))
    k_hi = int(math.floor((upper[5] - phi) / math.pi + 1e-12))
    slack = -margin if margin > 0.0 else 1e-12
    found = False
    best_key_d, best_key_dir, best_target = 0.0, 0, 0.0
    for k in range(k_lo, k_hi + 1):
        target = phi + k * math.pi
        if target < lower[5] - slack or target > upper[5] + slack:
            continue
        d = target - theta6
        theta4_new = theta4 - d
        if theta4_new < lower[3] - slack or theta4_new > upper[3] + slack:
            continue
        direction = 1 if k % 2 == 0 else -1
        if direction > 0 and theta5 >= upper[4]:
            continue
        if direction < 0 and theta5 <= lower[4]:
            continue
        key_d = round(abs(d), 9)
        if not found or key_d < best_key_d or (key_d == best_key_d and -direction < best_key_dir):
            found = True
            best_key_d, best_key_dir, best_target = key_d, -direction, target
    return found, best_target


@_jit
def _predicted(rate, history, h, ab2, started):
    """resolved_rate.predicted_displacement."""
    if rate == 0.0:
        return 0.0
    if ab2 and started:
        return h * (1.5 * rate - 0.5 * history)
    return h * rate


@_jit
def _limit_step(room, rate_limit, h):
    """resolved_rate.limit_step."""
    r = room - LIMIT_MARGIN
    if not r > 0.0:
        return 0.0
    brake = h * math.sqrt(2.0 * (rate_limit / LIMIT_BRAKE_TIME) * room)
    return brake if brake < r else r


@_jit
def _rate_for_step(displacement, clean_prev, h, ab2, started):
    if ab2 and started:
        return (displacement / h + 0.5 * clean_prev) / 1.5
    return displacement / h


@_jit
def _clip(x, lo, hi):
    """np.clip of a scalar (NaN passes through)."""
    if x < lo:
        return lo
    if x > hi:
        return hi
    return x


@_jit
def _coordinated(d, clean, pending, started, tail, limits, h, ab2, status, out):
    """resolved_rate._coordinated into out."""
    entering = (
        ab2
        and started
        and (
            clean[0] != 0.0
            or clean[1] != 0.0
            or clean[2] != 0.0
            or clean[4] != 0.0
            or clean[3] != -clean[5]
        )
    )
    clean_prev6 = clean[5]
    if entering:
        for i in range(6):
            tail[i] = pending[i] / 3.0 + clean[i] / 3.0
        clean_prev6 = 0.0
    tail[0] = tail[1] = tail[2] = tail[4] = 0.0
    r_max = max(0.0, min(limits[3] - abs(tail[3]), limits[5] - abs(tail[5])))
    direction = 1.0 if d > 0 else -1.0
    full = h * direction * r_max
    if ab2 and started:
        full = h * (1.5 * (direction * r_max) - 0.5 * clean_prev6)
    if abs(full) >= abs(d):
        u6 = _clip(_rate_for_step(d, clean_prev6, h, ab2, started), -r_max, r_max)
    else:
        u6 = direction * r_max
    any_tail = False
    for i in range(6):
        u = -u6 if i == 3 else (u6 if i == 5 else 0.0)
        out[i] = u + tail[i]
        any_tail = any_tail or tail[i] != 0.0
        if ab2:
            out[10 + i] = 0.0
            out[16 + i] = out[i]
        else:
            out[10 + i] = u
            out[16 + i] = tail[i]
    if entering and any_tail:
        status |= STATUS_SETTLING
    out[_OUT_MODE] = 1.0
    out[_OUT_SCALE] = 0.0
    out[_OUT_STATUS] = status
    out[_OUT_FAULT] = 0.0
    out[22] = 1.0


@_jit
def _solve_canonical(q, twist, P, memory, out, room_up, room_down):
    """resolved_rate._solve_step (canonical angles and wrist twist) into out; the rooms
    are resolved_rate.canonical_rooms."""
    limits = P[_RATES : _RATES + 6]
    lower = P[_LOWER : _LOWER + 6]
    upper = P[_UPPER : _UPPER + 6]
    h = P[_PERIOD]
    ab2 = P[_AB2] != 0.0
    for i in range(6):
        if not math.isfinite(twist[i]):
            _held(out, FAULT_TWIST_NOT_FINITE, 0, 0)
            return
    for i in range(6):
        if not math.isfinite(q[i]):
            _held(out, FAULT_POSITIONS_NOT_FINITE, 0, 0)
            return
    for i in range(6):
        if abs(q[i]) > MAX_ABS_POSITION:
            _held(out, FAULT_POSITIONS_OUT_OF_RANGE, 0, 0)
            return
    zero = True
    for i in range(6):
        zero = zero and twist[i] == 0.0
    if zero:
        _held(out, 0, STATUS_HOLD, 0)
        return
    clean = memory[0:6].copy()
    pending = memory[6:12].copy()
    started = memory[12] != 0.0
    for i in range(6):
        if room_up[i] <= 0.0 or room_down[i] <= 0.0:
            clean[i] = 0.0
            pending[i] = 0.0

    status = 0
    u = np.zeros(6)
    R = np.empty((3, 3))
    if twist[3] != 0.0 or twist[4] != 0.0 or twist[5] != 0.0:
        _hand_rotation(q, R)
        v_B = np.empty(3)
        for r in range(3):
            v_B[r] = R[r, 0] * twist[3] + R[r, 1] * twist[4] + R[r, 2] * twist[5]
        if _arm_rates(v_B, q, P, u):
            status |= STATUS_ARM_DAMPED
    w456 = np.empty(3)
    w123_size = 0.0  # |w123| (infinity norm), for the dead band's rounding test
    arm_moves = u[0] != 0.0 or u[1] != 0.0 or u[2] != 0.0
    if arm_moves:
        # w123 = R^T [z, y1, y1] u[0:3], y1 = Rz(q1) Y.
        s1, c1 = math.sin(q[0]), math.cos(q[0])
        jb = np.empty((3, 3))
        jb[0, 0], jb[1, 0], jb[2, 0] = 0.0, 0.0, 1.0
        jb[0, 1], jb[1, 1], jb[2, 1] = -s1, c1, 0.0
        jb[0, 2], jb[1, 2], jb[2, 2] = -s1, c1, 0.0
        for r in range(3):
            acc = 0.0
            for c in range(3):
                jh = R[0, r] * jb[0, c] + R[1, r] * jb[1, c] + R[2, r] * jb[2, c]
                acc += jh * u[c]
            w456[r] = twist[r] - acc
            w123_size = max(w123_size, abs(acc))
    else:
        w456[0], w456[1], w456[2] = twist[0], twist[1], twist[2]

    tail = np.zeros(6)
    if ab2:
        for i in range(6):
            tail[i] = pending[i] / 3.0
            if abs(tail[i]) < TAIL_CUTOFF:
                tail[i] = 0.0

    theta4, theta5, theta6 = q[3], q[4], q[5]
    tilt = math.hypot(w456[0], w456[1])
    if P[_METHOD] != 0.0 and abs(theta5) < P[_BAND] and tilt > TILT_TOLERANCE:
        margin = ALIGN_TOLERANCE if P[_LIMIT_AWARE] != 0.0 else 0.0
        found, target = _coordination_target(
            theta4, theta5, theta6, w456[0], w456[1], lower, upper, margin
        )
        if not found:
            _held(out, 0, STATUS_BLOCKED, 1)
            return
        d = target - theta6
        if abs(d) > ALIGN_TOLERANCE:
            d_max = min(room_up[5], room_down[3])
            d_min = max(-room_down[5], -room_up[3])
            d = min(max(d, d_min), d_max) if d_min <= d_max else 0.0
            if d == 0.0:
                _held(out, 0, STATUS_BLOCKED, 1)
                return
            _coordinated(d, clean, pending, started, tail, limits, h, ab2, status, out)
            return

    banded = _wrist_rates(w456, theta5, theta6, P[_DEAD_BAND], u)
    if banded and arm_moves:
        # resolved_rate._aligned_to_rounding
        numerator = -w456[0] * math.cos(theta6) + w456[1] * math.sin(theta6)
        w456_size = max(abs(w456[0]), max(abs(w456[1]), abs(w456[2])))
        if abs(numerator) <= ALIGNED_TOLERANCE * w123_size + 16.0 * EPS * w456_size:
            banded = False
    if banded:
        status |= STATUS_DEAD_BAND
    # scale_to_limits against the head room left by the AB2 tail.
    headroom = np.empty(6)
    for i in range(6):
        headroom[i] = max(limits[i] - abs(tail[i]), 0.0)
    G = 1.0
    kmax = -1
    for i in range(6):
        if abs(u[i]) > headroom[i] and headroom[i] / abs(u[i]) < G:
            G, kmax = headroom[i] / abs(u[i]), i
    if kmax >= 0:
        if headroom[kmax] == 0.0:
            for i in range(6):
                u[i] = 0.0
            G = 0.0
        else:
            peak = abs(u[kmax])
            for i in range(6):
                u[i] = _clip((u[i] / peak) * headroom[kmax], -headroom[i], headroom[i])
    history = np.empty(6)
    for i in range(6):
        history[i] = clean[i] + pending[i]
    limit_aware = P[_LIMIT_AWARE] != 0.0
    if limit_aware:
        G_limit = 1.0
        stop = False
        for i in range(6):
            if u[i] == 0.0:
                continue
            if (u[i] > 0.0 and room_up[i] <= 0.0) or (u[i] < 0.0 and room_down[i] <= 0.0):
                stop = True
                break
            step_up = _limit_step(room_up[i], limits[i], h)
            step_down = _limit_step(room_down[i], limits[i], h)
            if ab2 and started:
                a, b = 1.5 * h * u[i], h * (1.5 * tail[i] - 0.5 * history[i])
            else:
                a, b = h * u[i], h * tail[i]
            if a == 0.0:
                continue
            if a > 0.0:
                G_limit = min(G_limit, (step_up - b) / a)
            else:
                G_limit = min(G_limit, (step_down + b) / -a)
        if stop:
            G_limit = 0.0
        G_limit = min(max(G_limit, 0.0), 1.0)
        if G_limit < 1.0:
            for i in range(6):
                u[i] = u[i] * G_limit
            G *= G_limit
            status |= STATUS_LIMIT_SLOWED
    # _stop_at_limits
    stopped = False
    for i in range(6):
        rate = u[i] + tail[i]
        stepped = _predicted(rate, history[i], h, ab2, started)
        up = max(room_up[i], 0.0)
        down = max(room_down[i], 0.0)
        if limit_aware:
            if stepped >= up and stepped > 0.0:
                allowed = _limit_step(up, limits[i], h)
            elif stepped <= -down and stepped < 0.0:
                allowed = -_limit_step(down, limits[i], h)
            else:
                continue
        elif stepped > up:
            allowed = up
        elif stepped < -down:
            allowed = -down
        else:
            continue
        stopped = True
        if allowed == 0.0 and (history[i] == 0.0 or not started or not ab2):
            new_rate = 0.0
        else:
            new_rate = _rate_for_step(allowed, history[i], h, ab2, started)
        u[i] = _clip(new_rate, -limits[i], limits[i]) - tail[i]
    if stopped:
        status |= STATUS_AT_LIMIT
    any_tail = False
    for i in range(6):
        out[i] = _clip(u[i] + tail[i], -limits[i], limits[i])
        any_tail = any_tail or tail[i] != 0.0
        out[10 + i] = u[i]
        out[16 + i] = tail[i]
    if any_tail:
        status |= STATUS_SETTLING
    out[_OUT_MODE] = 0.0
    out[_OUT_SCALE] = G
    out[_OUT_STATUS] = status
    out[_OUT_FAULT] = 0.0
    out[22] = 1.0


@_jit
def _solve_model(q, twist, P, memory, out):
    """resolved_rate._solve_model: canonical angles and wrist twist, rates back."""
    room_up = np.empty(6)
    room_down = np.empty(6)
    for i in range(6):
        up = P[_UPPER_MODEL + i] - q[i]
        down = q[i] - P[_LOWER_MODEL + i]
        if P[_SIGNS + i] < 0.0:
            up, down = down, up
        room_up[i], room_down[i] = up, down
    if P[_IDENTITY] != 0.0:
        _solve_canonical(q, twist, P, memory, out, room_up, room_down)
        return
    theta = np.empty(6)
    for i in range(6):
        theta[i] = P[_SIGNS + i] * q[i] - P[_OFFSETS + i]
    wt = np.empty(6)
    for r in range(3):
        wt[r] = (
            P[_R_FH + 3 * r] * twist[0]
            + P[_R_FH + 3 * r + 1] * twist[1]
            + P[_R_FH + 3 * r + 2] * twist[2]
        )
    for r in range(3):
        wt[3 + r] = (
            P[_R_FH + 3 * r] * twist[3]
            + P[_R_FH + 3 * r + 1] * twist[4]
            + P[_R_FH + 3 * r + 2] * twist[5]
        )
    px, py, pz = P[_P_FH], P[_P_FH + 1], P[_P_FH + 2]
    wt[3] += py * wt[2] - pz * wt[1]
    wt[4] += pz * wt[0] - px * wt[2]
    wt[5] += px * wt[1] - py * wt[0]
    _solve_canonical(theta, wt, P, memory, out, room_up, room_down)
    for i in range(6):
        out[i] = P[_SIGNS + i] * out[i]


@_jit
def _step(q, twist, P, memory, out):
    peak = 0.0
    for i in range(6):
        if abs(twist[i]) > peak or math.isnan(twist[i]):
            peak = abs(twist[i])
    if not peak > HUGE_TWIST or not math.isfinite(peak):
        _solve_model(q, twist, P, memory, out)
        if out[_OUT_FAULT] != 0.0:
            return
        finite = True
        for i in range(6):
            finite = finite and math.isfinite(out[i])
        if finite:
            return
    scaled = np.empty(6)
    for i in range(6):
        scaled[i] = twist[i] / peak
    _solve_model(q, scaled, P, memory, out)
    for i in range(6):
        if not math.isfinite(out[i]):
            _held(out, FAULT_RATES_NOT_FINITE, 0, 0)
            return
    out[_OUT_SCALE] = out[_OUT_SCALE] / peak


def _step_py(q, twist, P, memory):
    """One control step on packed parameters.

    Args:
        q: joint positions (rad, six, float64).
        twist: commanded hand twist (six, float64).
        P: :func:`pack_parameters`.
        memory: clean rates (6), pending (6), started (1, 0 or 1), float64.

    Returns:
        A float64 vector of :data:`RESULT_SIZE`: rates (6, rad/s), mode, scale,
        status, fault, then the new memory (13).
    """
    out = np.zeros(RESULT_SIZE)
    _step(q, twist, P, memory, out)
    return out


step = _jit(_step_py)


def _step_into_py(q, twist, P, rates, mode, scale, status, fault, clean, pending, started):
    """:func:`step` on the controller's state groups, in place.

    ``clean`` (6), ``pending`` (6) and ``started`` (1) hold the memory before the
    step and are overwritten with it after; ``rates`` (6), ``mode``, ``scale``,
    ``status`` and ``fault`` (1 each) receive the outputs (float64 vectors).
    """
    memory = np.empty(MEMORY_SIZE)
    for i in range(6):
        memory[i] = clean[i]
        memory[6 + i] = pending[i]
    memory[12] = started[0]
    out = np.zeros(RESULT_SIZE)
    _step(q, twist, P, memory, out)
    for i in range(6):
        rates[i] = out[_OUT_RATES + i]
        clean[i] = out[_OUT_MEMORY + i]
        pending[i] = out[_OUT_MEMORY + 6 + i]
    mode[0] = out[_OUT_MODE]
    scale[0] = out[_OUT_SCALE]
    status[0] = out[_OUT_STATUS]
    fault[0] = out[_OUT_FAULT]
    started[0] = out[_OUT_MEMORY + 12]


step_into = _jit(_step_into_py)


def _integrate_into_py(rates, q, history, started, period, ab2, lower, upper):
    """:func:`wristdrake.integrator.integrate_step` in place, scalar by scalar.

    Args:
        rates: joint rates held over the step (rad/s, six).
        q: joint positions (rad, six): read, then overwritten with the new ones.
        history: the predictor's rates of the previous step (six): read, then
            overwritten with the new history.
        started: a 1-vector, 0 before the first step (Euler under either scheme);
            set to 1.
        period: step h (s).
        ab2: True for the AB2 predictor, False for Euler.
        lower, upper: position limits (rad, six).
    """
    finite = True
    for i in range(6):
        finite = finite and math.isfinite(rates[i])
    predict = ab2 and started[0] != 0.0
    started[0] = 1.0
    if not finite:  # every joint held, the history cleared
        for i in range(6):
            history[i] = 0.0
        return
    for i in range(6):
        rate = rates[i]
        new_history = rate
        if rate == 0.0:  # held: no predictor drift, history cleared
            step = 0.0
            new_history = 0.0
        elif predict:
            step = period * (1.5 * rate - 0.5 * history[i])
        else:
            step = period * rate
        x = q[i] + step
        if x >= upper[i]:
            x = upper[i]
            new_history = 0.0
        elif x <= lower[i]:
            x = lower[i]
            new_history = 0.0
        q[i] = x
        history[i] = new_history


integrate_into = _jit(_integrate_into_py)


def integrate_step(q, rates, history, started, period, scheme, lower, upper):
    """:func:`wristdrake.integrator.integrate_step` through :func:`integrate_into`
    (the same arguments and result)."""
    q_new = np.array(q, dtype=float)
    new_history = np.array(history, dtype=float)
    flag = np.array([1.0 if started else 0.0])
    integrate_into(
        np.asarray(rates, dtype=float),
        q_new,
        new_history,
        flag,
        float(period),
        scheme == "ab2",
        np.asarray(lower, dtype=float),
        np.asarray(upper, dtype=float),
    )
    return q_new, new_history
