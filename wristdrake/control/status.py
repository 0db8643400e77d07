"""The ``status`` bits, the ``mode`` and the ``fault`` of every rate controller here: one
enumeration per concept (:class:`Status`, :class:`Mode`, :class:`Fault`).

:class:`Status` is an ``enum.IntFlag``: the ``status`` output of
:class:`~wristdrake.control.controller.WristRateController` and of every baseline
(:mod:`wristdrake.control.baselines`) is an integer made of these bits (several may be set
in one step), and ``log.csv`` writes it as the integer (column ``status``) and by
name (column ``status_names``, :func:`status_names`).

Bits 1-64 are the paper controller's (:mod:`wristdrake.control.resolved_rate` keeps them
as ``STATUS_*`` integers, which the compiled kernel uses), 128-1024 the
baselines', 2048 the controller's ``singular_tolerance`` tube. No bit means two
things.

>>> status_names(Status.ARM_DAMPED | Status.SETTLING)
'arm_damped|settling'
>>> status_names(64), status_names(128)
('at_limit', 'damped')
>>> status_names(0)
''

:class:`Mode` (column ``mode``) and :class:`Fault` (column ``fault``) are ``enum.IntEnum``:
the paper controller and every baseline write the same integers (a baseline's mode is
always ``RESOLVED_RATE``; its faults are the non-finite inputs).
:mod:`wristdrake.control.resolved_rate` keeps them as ``MODE_*`` and ``FAULT_*``
integers too (the compiled kernel's constants).

>>> int(Mode.COORDINATED), MODE_NAMES[1]
(1, 'coordinated')
>>> Fault(2).name, FAULT_NAMES[Fault.POSITIONS_NOT_FINITE]
('POSITIONS_NOT_FINITE', 'joint_positions has a NaN or infinite component')
"""

import enum


class Status(enum.IntFlag):
    """Conditions in force during a controller step (bit flags)."""

    DEAD_BAND = 1  # eq. 6 replaced sin(theta5) and changed theta4_dot
    ARM_DAMPED = 2  # elbow-singularity filter changed joints 1-3
    SETTLING = 4  # AB2 history cancellation after/before a coordinated move
    BLOCKED = 8  # coordinated move wanted but no target within the limits; or the tube blocked
    HOLD = 16  # zero command: every joint held
    LIMIT_SLOWED = 32  # limit_aware slowed the whole command near a joint limit
    AT_LIMIT = 64  # a joint's rate was cut so that it stops at (or short of) its limit
    DAMPED = 128  # baselines: DLS damped, or the pseudo-inverse truncated a singular value
    SLOWED = 256  # baselines: the servo ramp slowed the command (scale < 1 from the ramp)
    STALLED = 512  # baselines: a non-zero command, but the hand does not move its way
    NO_SOLUTION = 1024  # baselines: Drake's differential IK found no solution
    TOLERANCE = 2048  # singular_tolerance: a step in the tube around the exact path


# Every bit's name as log.csv writes it (lower case), by its integer value.
STATUS_NAMES = {int(s): s.name.lower() for s in Status}
# The bits no member names (a status with one of them is not one of ours).
_UNKNOWN = ~sum(STATUS_NAMES)


def status_names(bits):
    """The names of the bits set in ``bits``, lowest first, joined by ``|`` ('' for 0).

    Raises:
        ValueError: a negative value, or a bit that :class:`Status` does not name.
    """
    value = int(bits)
    if value < 0 or value & _UNKNOWN:
        raise ValueError(f"status {value} has bits that no Status names")
    return "|".join(name for bit, name in STATUS_NAMES.items() if value & bit)


class Mode(enum.IntEnum):
    """Which method a controller step used (column ``mode``)."""

    RESOLVED_RATE = 0  # the resolved-rate equations (every baseline, too)
    COORDINATED = 1  # the coordinated wrist movement


# Every mode's name as the logs and the CLI write it (lower case), by its integer value.
MODE_NAMES = {int(m): m.name.lower() for m in Mode}


class Fault(enum.IntEnum):
    """Why a controller step held the arm (column ``fault``; 0: no fault)."""

    NONE = 0
    TWIST_NOT_FINITE = 1
    POSITIONS_NOT_FINITE = 2
    RATES_NOT_FINITE = 3
    POSITIONS_OUT_OF_RANGE = 4


# Every fault's message (the text a user reads), by its integer value.
FAULT_NAMES = {
    int(Fault.NONE): "none",
    int(Fault.TWIST_NOT_FINITE): "commanded_twist has a NaN or infinite component",
    int(Fault.POSITIONS_NOT_FINITE): "joint_positions has a NaN or infinite component",
    int(Fault.RATES_NOT_FINITE): "the rates could not be computed as finite numbers",
    int(Fault.POSITIONS_OUT_OF_RANGE): "joint_positions has a component beyond +-1000 rad",
}
