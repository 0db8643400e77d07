"""The controller registry: our two methods and the baselines, by name, built for a scenario."""

import dataclasses

import numpy as np

from wristdrake.control import baselines
from wristdrake.control.controller import WristRateController
from wristdrake.station import station

CONTROLLERS = ("coordinated", "resolved_rate", "drake_diffik", "dls", "pinv", "servo")


OURS = ("coordinated", "resolved_rate")  # WristRateController, by method


CONTROLLER_TITLES = {
    "coordinated": "ours, coordinated wrist movement",
    "resolved_rate": "ours, resolved rate (eta = 1e-5)",
    "drake_diffik": "Drake DoDifferentialInverseKinematics",
    "dls": "damped least squares (wdls)",
    "pinv": "truncated pseudo-inverse",
    "servo": "servo condition-number ramp (17 / 30)",
}


def scenario_limits(scenario):
    """(lower, upper, rate_limits) the simulation of ``scenario`` will use (rad, rad/s)."""
    setup = station.resolve_arm(scenario)
    return setup.lower, setup.upper, setup.rate_limits


def set_method(name, scenario):
    """Set ``scenario.controller.method`` to ``name`` when it is one of our two controllers
    (the baselines leave the scenario as it is)."""
    if name in OURS:
        scenario.controller.method = name


def make_controller(name, scenario, *, update_times=None, setup=None):
    """Controller ``name`` for ``scenario`` (its limits and period).

    With a list ``update_times`` each update's wall time (s) is appended to it
    (:meth:`wristdrake.control.controller.RateControllerSystem.set_update_timer`), from a
    warm controller: one untimed update at the scenario's start is made first
    (:func:`warm_up`), so the compiled kernel's first call (its compilation or its
    load from numba's cache) is not counted, as ``wristdrake bench`` does.
    ``scenario.controller.method`` is set for our two controllers (:func:`set_method`).
    ``setup``: the scenario's :class:`~wristdrake.station.station.ArmSetup` when the caller has
    it (default: :func:`wristdrake.station.station.resolve_arm`, which parses the model).
    """
    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r}; known: {', '.join(CONTROLLERS)}")
    if setup is None:
        setup = station.resolve_arm(scenario)
    lower, upper, rates = setup.lower, setup.upper, setup.rate_limits
    period = scenario.controller.period
    set_method(name, scenario)
    if name in OURS:
        cls = WristRateController
        config = setup.config  # the setup's own when it is already for this method
        args = (config if config.method == name else dataclasses.replace(config, method=name),)
        kwargs = {}
    else:
        cls = {
            "drake_diffik": baselines.DrakeDiffIkController,
            "dls": baselines.DlsController,
            "pinv": baselines.PinvController,
            "servo": baselines.ServoController,
        }[name]
        args = ()
        kwargs = dict(
            rate_limits=rates,
            period=period,
            model=scenario.model,
            spec=scenario.arm.spec(),
            packages=tuple(scenario.packages),
            model_args=dict(scenario.model_args),
        )
        if name == "drake_diffik":
            kwargs.update(lower=lower, upper=upper)
    system = cls(*args, **kwargs)
    if update_times is not None:
        warm_up(system, scenario)
        system.set_update_timer(update_times.append)
    return system


def warm_up(system, scenario):
    """One untimed update of controller ``system`` on a context of its own, at the
    scenario's initial positions and first command: every first call (the compiled
    kernel's compilation or load, a baseline's first solve) happens here."""
    context = system.CreateDefaultContext()
    segments = scenario.command_segments()
    twist = np.asarray(segments[0][1], dtype=float) if segments else np.zeros(6)
    system.GetInputPort("commanded_twist").FixValue(context, twist)
    system.GetInputPort("joint_positions").FixValue(
        context, np.asarray(scenario.initial_positions, dtype=float)
    )
    system.EvalUniquePeriodicDiscreteUpdate(context)
