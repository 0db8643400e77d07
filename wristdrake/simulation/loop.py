"""The closed loop without Drake (solve_step and integrate_step), and through the diagram."""

import dataclasses

import numpy as np

from wristdrake.control import resolved_rate as rr
from wristdrake.scenarios.schedule import schedule_arrays, twist_in_force
from wristdrake.simulation import runner as simulation
from wristdrake.simulation.command import TwistSchedule
from wristdrake.station.integrator import integrate_step


@dataclasses.dataclass
class Trace:
    """One run, one row per control step k (t_k, q_k, and what the controller did at t_k)."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    twist: np.ndarray
    tip: np.ndarray
    mode: np.ndarray
    scale: np.ndarray
    status: np.ndarray
    fault: np.ndarray
    deviation: np.ndarray = None  # the controller's orientation deviation (rad), or None


def run_loop(q0, segments, config, n):
    """Run ``n + 1`` control steps with solve_step and integrate_step (no Drake).

    The same numbers as the diagram of :func:`wristdrake.simulation.runner.make_simulation`:
    at t_k the controller computes v_k from q_k and the twist at t_k, then the
    integrator makes q_{k+1}. ``config``: the
    :class:`~wristdrake.control.config.ControllerConfig` of the step and the integrator.
    """
    h = config.period
    lower, upper = np.asarray(config.position_lower), np.asarray(config.position_upper)
    q = np.array(q0, dtype=float)
    memory = rr.StepMemory()
    history, started = np.zeros(6), False
    starts, twists = schedule_arrays(segments)
    rows = {
        k: [] for k in ("t", "q", "v", "twist", "mode", "scale", "status", "fault", "deviation")
    }
    for k in range(n + 1):
        t = k * h
        twist = twist_in_force(starts, twists, t)
        out = rr.solve_step(q, twist, config, memory)
        memory = out.memory
        for key, value in (
            ("t", t),
            ("q", q),
            ("v", out.rates),
            ("twist", twist),
            ("mode", out.mode),
            ("scale", out.scale),
            ("status", out.status),
            ("fault", out.fault),
            ("deviation", out.deviation),
        ):
            rows[key].append(value)
        q, history = integrate_step(
            q, out.rates, history, started, h, config.integrator, lower, upper
        )
        started = True
    a = {k: np.array(v, dtype=float) for k, v in rows.items()}
    tip = np.array([config.arm.tip_position(x) for x in a["q"]])
    return Trace(
        t=a["t"],
        q=a["q"],
        v=a["v"],
        twist=a["twist"],
        tip=tip,
        mode=a["mode"],
        scale=a["scale"],
        status=a["status"],
        fault=a["fault"],
        deviation=a["deviation"],
    )


def run_diagram(scenario, segments):
    """Run ``scenario`` through the diagram with ``segments`` as the operator."""
    sim = simulation.make_simulation(scenario, command=TwistSchedule(segments))
    log = simulation.simulate(scenario, sim=sim)
    twist = twist_in_force(*schedule_arrays(segments), log.t)
    return Trace(
        t=log.t,
        q=log.q,
        v=log.v,
        twist=twist,
        tip=log.tip,
        mode=log.mode,
        scale=log.scale,
        status=log.status,
        fault=log.fault,
        deviation=log.orientation_deviation,
    ), sim
