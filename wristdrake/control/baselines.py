"""Baseline rate controllers, with the ports of :class:`~wristdrake.control.WristRateController`.

Four common ways to turn a commanded hand twist into joint rates, to compare
with the paper's resolved rate and coordinated wrist movement. Each is a
LeafSystem with the inputs ``commanded_twist`` (6, [w; v] in hand axes, rad/s
and m/s) and ``joint_positions`` (6, rad) and the outputs ``joint_rates``
(6, rad/s), ``mode``, ``scale``, ``status`` and ``fault`` (1 each), all
discrete state updated every ``period`` seconds at offset 0, so any of them
drops into :func:`wristdrake.simulation.runner.make_simulation` (``controller=``).

- :class:`DrakeDiffIkController`: Drake's ``DoDifferentialInverseKinematics``
  (a QP that keeps the command's direction and scales its magnitude, within
  the joint rate and position limits).
- :class:`DlsController`: damped least squares on the plant's 6x6 hand
  Jacobian with singular-value-dependent damping (:func:`dls_rates`).
- :class:`PinvController`: the pseudo-inverse with small singular values
  truncated (:func:`truncated_pinv_rates`).
- :class:`ServoController`: the pseudo-inverse slowed down by the
  condition-number ramp of MoveIt Servo (:func:`servo_ramp`).

The last three scale all six rates together to the rate limits (the paper's
eq. 13, :func:`wristdrake.control.resolved_rate.scale_to_limits`), so every controller
respects the same limits and they differ only in how they treat small
singular values. The Jacobian is the MultibodyPlant's (a private plant of the
arm's model from :func:`wristdrake.arms.model.make_arm_plant`, ``model`` and ``spec``
as in the scenario: any arm), not the closed form the paper's controller uses.

Outputs:

- ``mode``: always 0 (:attr:`wristdrake.control.status.Mode.RESOLVED_RATE`;
  no baseline has a coordinated movement).
- ``scale``: the fraction of the command the rates achieve along its
  direction, V . (J qdot) / |V|^2 (1: as commanded; 0: the hand does not move
  the commanded way). For Drake's differential IK this is its alpha.
- ``status``: bit flags of :class:`wristdrake.control.status.Status` (one enumeration
  for every controller): ``HOLD`` (zero command) and :data:`STATUS_DAMPED`,
  :data:`STATUS_SLOWED`, :data:`STATUS_STALLED`, :data:`STATUS_NO_SOLUTION`
  below (bits 128-1024, none of the paper controller's).
- ``fault``: :class:`wristdrake.control.status.Fault` (the paper controller's codes)
  for a NaN or infinite input (zero rates for that step).
"""

import math

import numpy as np
from pydrake.multibody.inverse_kinematics import (
    DifferentialInverseKinematicsParameters,
    DifferentialInverseKinematicsStatus,
    DoDifferentialInverseKinematics,
)

from wristdrake.arms import model as arm
from wristdrake.control import config as params
from wristdrake.control import controller as ctl
from wristdrake.control import resolved_rate as rr
from wristdrake.control import status
from wristdrake.control.status import Fault, Mode, Status

# Status bits of the baselines (wristdrake.control.status.Status, above the paper controller's).
STATUS_DAMPED = int(Status.DAMPED)  # DLS damped or the pseudo-inverse truncated a singular value
STATUS_SLOWED = int(Status.SLOWED)  # the servo ramp slowed the command (scale < 1 from the ramp)
STATUS_STALLED = int(Status.STALLED)  # a non-zero command, but the hand does not move its way
STATUS_NO_SOLUTION = int(Status.NO_SOLUTION)  # Drake's differential IK found no solution
STATUS_NAMES = status.STATUS_NAMES  # every controller's bits, by name

# A command achieved below this fraction (scale) counts as stalled.
STALL_SCALE = 1e-3

# MoveIt Servo's default thresholds on the Jacobian's condition number.
SERVO_LOWER_THRESHOLD = 17.0
SERVO_HARD_STOP_THRESHOLD = 30.0


def dls_rates(J, V, *, threshold, damping):
    """Damped least squares with singular-value-dependent damping (KDL's wdls).

    With J = U S V^T, every singular value s_i below ``threshold`` has its
    inverse 1/s_i replaced by s_i / (s_i^2 + lambda^2), with
    lambda^2 = (1 - (s_min / threshold)^2) damping^2 and s_min the smallest
    singular value; the others are inverted exactly. Far from a singularity
    (s_min >= threshold) this is the exact inverse.

    Args:
        J: (6x6) Jacobian.
        V: the commanded twist (6).
        threshold: singular values below it are damped (J's units, positive).
        damping: lambda at s_min = 0 (J's units, non-negative).

    Returns:
        (rates, True when the damping changed the solution).
    """
    U, S, Vt = np.linalg.svd(J)
    coeff = U.T @ np.asarray(V, dtype=float)
    s_min = S[-1]
    lam2 = (1.0 - (s_min / threshold) ** 2) * damping**2 if s_min < threshold else 0.0
    gains = np.empty(len(S))
    damped = False
    for i, s in enumerate(S):
        if s < threshold:
            denom = s * s + lam2
            gains[i] = s / denom if denom > 0.0 else 0.0
            damped = damped or (lam2 > 0.0 and abs(coeff[i]) > 1e-15)
        else:
            gains[i] = 1.0 / s
    return Vt.T @ (gains * coeff), damped


def truncated_pinv_rates(J, V, *, tolerance):
    """The pseudo-inverse solution with singular values below ``tolerance`` dropped.

    Returns:
        (rates, True when a dropped direction carried part of the command).
    """
    U, S, Vt = np.linalg.svd(J)
    coeff = U.T @ np.asarray(V, dtype=float)
    keep = S >= tolerance
    gains = np.where(keep, 1.0 / np.where(keep, S, 1.0), 0.0)
    truncated = bool(np.any(~keep & (np.abs(coeff) > 1e-15)))
    return Vt.T @ (gains * coeff), truncated


def condition_number(J):
    """s_max / s_min of J (infinite when s_min is 0)."""
    S = np.linalg.svd(J, compute_uv=False)
    return math.inf if S[-1] <= 0.0 else float(S[0] / S[-1])


def servo_ramp(condition, *, lower=SERVO_LOWER_THRESHOLD, hard_stop=SERVO_HARD_STOP_THRESHOLD):
    """MoveIt Servo's singularity slowdown for a Jacobian condition number.

    1 up to ``lower``; 1 - (condition - lower) / (hard_stop - lower) between the
    thresholds (linear down to 0); 0 (halt) beyond ``hard_stop``.

    >>> servo_ramp(23.5)
    0.5
    """
    if not hard_stop > lower:
        raise ValueError(f"hard_stop {hard_stop!r} must be above lower {lower!r}")
    if condition <= lower:
        return 1.0
    if condition >= hard_stop:
        return 0.0
    return 1.0 - (condition - lower) / (hard_stop - lower)


def achieved_scale(J, rates, V):
    """V . (J rates) / |V|^2: the fraction of the command ``V`` achieved along it."""
    V = np.asarray(V, dtype=float)
    vv = float(V @ V)
    return float(V @ (J @ rates)) / vv if vv > 0.0 else 1.0


def _six_positive(name, values):
    """Six finite positive numbers as an array (the controller's checks, element-wise)."""
    return np.array(
        [_positive(f"{name}[{i}]", v) for i, v in enumerate(params.check_six(name, values))]
    )


_positive = params.check_positive


class _BaselineController(ctl.RateControllerSystem):
    """The shared ports and update of the baselines; a subclass supplies :meth:`solve`."""

    def __init__(
        self, *, rate_limits, period, model=arm.ARM_URL, spec=None, packages=(), model_args=None
    ):
        self._rate_limits = _six_positive("rate_limits", rate_limits)
        self._period = _positive("period", period)
        super().__init__(period=self._period)
        plant, handles = arm.make_arm_plant(
            url=model, spec=spec, packages=packages, model_args=model_args
        )
        self._plant = plant
        self._handles = handles
        self._kinematics = arm.PlantKinematics(plant, handles)

    @property
    def rate_limits(self):
        """The joint rate limits (rad/s)."""
        return self._rate_limits.copy()

    def hand_jacobian(self, q):
        """The plant's (6x6) hand Jacobian [w_H; v_H] in hand axes at ``q``."""
        return self._kinematics.hand_jacobian(q)

    def solve(self, q, twist):
        """(rates, scale, status bits) for a finite, non-zero ``twist`` at ``q``."""
        raise NotImplementedError

    def _scaled(self, J, rates, twist, status):
        rates, _ = rr.scale_to_limits(rates, self._rate_limits)
        scale = achieved_scale(J, rates, twist)
        if scale < STALL_SCALE:
            status |= STATUS_STALLED
        return rates, scale, status

    def compute(self, context, twist, q, memory):
        """Faults and zero commands as the controller handles them, else :meth:`solve`."""
        twist = np.asarray(twist, dtype=float)
        q = np.asarray(q, dtype=float)
        fault = Fault.NONE
        if not np.all(np.isfinite(twist)):
            fault = Fault.TWIST_NOT_FINITE
        elif not np.all(np.isfinite(q)):
            fault = Fault.POSITIONS_NOT_FINITE
        if fault != Fault.NONE:
            rates, scale, status = np.zeros(6), 0.0, 0
        elif not np.any(twist):
            rates, scale, status = np.zeros(6), 1.0, int(Status.HOLD)
        else:
            rates, scale, status = self.solve(q, twist)
        return rates, int(Mode.RESOLVED_RATE), scale, status, int(fault), None


class DrakeDiffIkController(_BaselineController):
    """Drake's differential inverse kinematics as a rate controller.

    .. pydrake_system::

        name: DrakeDiffIkController
        input_ports:
        - commanded_twist
        - joint_positions
        output_ports:
        - joint_rates
        - mode
        - scale
        - status
        - fault

    Every ``period`` it sets a private plant to the joint positions and calls
    ``DoDifferentialInverseKinematics(plant, context, V_WE_desired, H,
    parameters)`` with V_WE_desired = [R_WH w_H; R_WH v_H] (the commanded twist
    re-expressed in the world, H the hand frame), the joint rate limits, the
    joint position limits (q + h qdot within them) and time step h = ``period``.
    The QP keeps the command's direction and scales it by alpha in [0, 1]; at
    the exact wrist singularity a command about the lost axis admits only
    alpha = 0, and Drake reports ``kStuck`` (status :data:`STATUS_STALLED`).

    Args:
        rate_limits: six joint rate limits (rad/s).
        lower, upper: six joint position limits each (rad).
        period: control period and the QP's time step (s).
    """

    def __init__(self, *, rate_limits, lower, upper, period, **model):
        super().__init__(rate_limits=rate_limits, period=period, **model)
        lower = np.asarray(lower, dtype=float).reshape(-1)
        upper = np.asarray(upper, dtype=float).reshape(-1)
        if lower.shape != (6,) or upper.shape != (6,) or not np.all(lower < upper):
            raise ValueError(
                f"lower {lower.tolist()!r} must be six values below upper {upper.tolist()!r}"
            )
        # The plant orders its positions and velocities as it parsed the joints.
        self._q_index = np.array([j.position_start() for j in self._handles.joints])
        self._v_index = np.array([j.velocity_start() for j in self._handles.joints])
        plant_lower, plant_upper = np.empty(6), np.empty(6)
        plant_lower[self._q_index], plant_upper[self._q_index] = lower, upper
        plant_rates = np.empty(6)
        plant_rates[self._v_index] = self._rate_limits
        params = DifferentialInverseKinematicsParameters(6, 6)
        params.set_time_step(self._period)
        params.set_joint_position_limits((plant_lower, plant_upper))
        params.set_joint_velocity_limits((-plant_rates, plant_rates))
        self._params = params
        self._plant_context = self._plant.CreateDefaultContext()
        self._world = self._plant.world_frame()
        self._hand = self._handles.hand_frame

    @property
    def parameters(self):
        """The DifferentialInverseKinematicsParameters in force."""
        return self._params

    def solve(self, q, twist):
        self._plant.SetPositions(
            self._plant_context, arm.arm_positions_to_plant(self._plant, self._handles, q)
        )
        R_WH = (
            self._plant.CalcRelativeTransform(self._plant_context, self._world, self._hand)
            .rotation()
            .matrix()
        )
        V_WE = np.concatenate([R_WH @ twist[:3], R_WH @ twist[3:]])
        result = DoDifferentialInverseKinematics(
            self._plant, self._plant_context, V_WE, self._hand, self._params
        )
        status = 0
        if result.status == DifferentialInverseKinematicsStatus.kNoSolutionFound or (
            result.joint_velocities is None
        ):
            return np.zeros(6), 0.0, STATUS_NO_SOLUTION | STATUS_STALLED
        rates = np.asarray(result.joint_velocities, dtype=float).reshape(6)[self._v_index]
        scale = achieved_scale(self.hand_jacobian(q), rates, twist)
        if result.status == DifferentialInverseKinematicsStatus.kStuck or scale < STALL_SCALE:
            status |= STATUS_STALLED
        return rates, scale, status


class DlsController(_BaselineController):
    """Damped least squares on the plant's hand Jacobian, then uniform rate scaling.

    .. pydrake_system::

        name: DlsController
        input_ports:
        - commanded_twist
        - joint_positions
        output_ports:
        - joint_rates
        - mode
        - scale
        - status
        - fault

    The rates are :func:`dls_rates` of the 6x6 hand Jacobian (damping active
    below ``threshold``, status :data:`STATUS_DAMPED`), scaled together to the
    rate limits.

    Args:
        rate_limits: six joint rate limits (rad/s).
        period: control period (s).
        threshold: singular values below it are damped (J's mixed units:
            rad/rad for rotation rows, m/rad for translation rows).
        damping: the damping lambda at a zero singular value (same units).
    """

    def __init__(self, *, rate_limits, period, threshold=0.1, damping=0.1, **model):
        super().__init__(rate_limits=rate_limits, period=period, **model)
        self._threshold = _positive("threshold", threshold)
        self._damping = _positive("damping", damping, allow_zero=True)

    def solve(self, q, twist):
        J = self.hand_jacobian(q)
        rates, damped = dls_rates(J, twist, threshold=self._threshold, damping=self._damping)
        return self._scaled(J, rates, twist, STATUS_DAMPED if damped else 0)


class PinvController(_BaselineController):
    """The truncated pseudo-inverse of the plant's hand Jacobian, then uniform rate scaling.

    .. pydrake_system::

        name: PinvController
        input_ports:
        - commanded_twist
        - joint_positions
        output_ports:
        - joint_rates
        - mode
        - scale
        - status
        - fault

    The rates are :func:`truncated_pinv_rates` (singular values below
    ``tolerance`` dropped, status :data:`STATUS_DAMPED` when that removed part
    of the command), scaled together to the rate limits.

    Args:
        rate_limits: six joint rate limits (rad/s).
        period: control period (s).
        tolerance: singular values below it are dropped (J's units).
    """

    def __init__(self, *, rate_limits, period, tolerance=0.02, **model):
        super().__init__(rate_limits=rate_limits, period=period, **model)
        self._tolerance = _positive("tolerance", tolerance)

    def solve(self, q, twist):
        J = self.hand_jacobian(q)
        rates, truncated = truncated_pinv_rates(J, twist, tolerance=self._tolerance)
        return self._scaled(J, rates, twist, STATUS_DAMPED if truncated else 0)


class ServoController(_BaselineController):
    """MoveIt-Servo-style control: pseudo-inverse, singularity slowdown, uniform rate scaling.

    .. pydrake_system::

        name: ServoController
        input_ports:
        - commanded_twist
        - joint_positions
        output_ports:
        - joint_rates
        - mode
        - scale
        - status
        - fault

    Each update takes the pseudo-inverse of the plant's hand Jacobian
    (numerical rank only: singular values below 1e-9 s_max dropped), and, when
    the command moves toward the singularity, multiplies it by
    :func:`servo_ramp` of the Jacobian's condition number (status
    :data:`STATUS_SLOWED`; a halt gives :data:`STATUS_STALLED`); the rates are
    then scaled together to the rate limits.

    "Toward the singularity" is MoveIt Servo's test: u, the left singular
    vector of the smallest singular value, is oriented by a look-ahead step
    J^+ u / 100 (flipped unless the condition number grows along it); the
    command moves toward the singularity when u . V > 0. When the look-ahead
    cannot change the condition number (u in the dropped space, at the exact
    singularity) the command counts as moving toward it.

    Args:
        rate_limits: six joint rate limits (rad/s).
        period: control period (s).
        lower_threshold: condition number where the slowdown starts (17 in MoveIt).
        hard_stop_threshold: condition number where the command halts (30 in MoveIt).
    """

    def __init__(
        self,
        *,
        rate_limits,
        period,
        lower_threshold=SERVO_LOWER_THRESHOLD,
        hard_stop_threshold=SERVO_HARD_STOP_THRESHOLD,
        **model,
    ):
        super().__init__(rate_limits=rate_limits, period=period, **model)
        self._lower = _positive("lower_threshold", lower_threshold)
        self._hard_stop = _positive("hard_stop_threshold", hard_stop_threshold)
        if not self._hard_stop > self._lower:
            raise ValueError(
                f"hard_stop_threshold {hard_stop_threshold!r} must be above "
                f"lower_threshold {lower_threshold!r}"
            )

    def singularity_scale(self, q, J, twist):
        """The ramp factor at ``q`` for ``twist`` (1 when moving away or far from it)."""
        U, S, Vt = np.linalg.svd(J)
        condition = math.inf if S[-1] <= 0.0 else float(S[0] / S[-1])
        if condition <= self._lower:
            return 1.0
        toward = U[:, -1]
        # J^+ u / 100 with U^T u = e_6 taken exactly (not as the product U^T u, whose
        # rounding noise in the dropped directions made a look-ahead at the exact
        # singularity, and a halt or a full-speed step, depend on the CPU's last bits).
        dq = Vt[-1] / (100.0 * S[-1]) if S[-1] >= 1e-9 * S[0] else np.zeros(len(S))
        if np.any(dq):
            new_condition = condition_number(self.hand_jacobian(q + dq))
            if not new_condition > condition:
                toward = -toward
        if float(toward @ twist) <= 0.0 and np.any(dq):
            return 1.0
        return servo_ramp(condition, lower=self._lower, hard_stop=self._hard_stop)

    def solve(self, q, twist):
        J = self.hand_jacobian(q)
        rates, _ = truncated_pinv_rates(J, twist, tolerance=1e-9 * np.linalg.norm(J, 2))
        ramp = self.singularity_scale(q, J, twist)
        status = STATUS_SLOWED if ramp < 1.0 else 0
        return self._scaled(J, rates * ramp, twist, status)
