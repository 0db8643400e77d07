"""Soak test: a long random teleoperation, checked step by step against the invariants.

Run ``python -m wristdrake soak --hours 1``: a random operator changes the hand
twist every 0.1 to 2 s (zero, pure wz, pure linear, one axis, everything at once,
far beyond the limits, and now and then a NaN or an infinity) for the given
simulated time at the control period, with both methods and both integrators.
Each run goes through the full diagram (:func:`wristdrake.simulation.runner.make_simulation`
fed by a :class:`wristdrake.simulation.command.TwistSchedule`) or, with ``--engine loop``,
through :func:`wristdrake.control.resolved_rate.solve_step` and
:func:`wristdrake.station.integrator.integrate_step` called directly (the same numbers,
without the framework). The report gives, per run, the invariants of
:func:`check_invariants` and the largest rate ratio and smallest limit margin seen.
Exit status 0 when every invariant held, 1 otherwise.

Invariants (``check_invariants``):

- no joint rate exceeds its limit: max |v_i| / M_i <= 1 + :data:`RATE_TOLERANCE`;
- no joint angle leaves its limits; with ``limit_aware`` (``check_invariants(...,
  limit_aware=True)``) no joint that is off its limits at step k is on one at
  step k + 1 (a joint may start on a limit);
- direction: on every step in resolved-rate mode with no fault and none of the
  status bits dead_band, arm_damped, settling, at_limit, the achieved hand twist
  J(q_k) v_k is parallel to the commanded twist at t_k: the angle between
  the two 6-vectors, angular parts multiplied by the probe length (0.188 m) so
  both halves are in m/s, is at most :data:`DIRECTION_TOLERANCE_RAD` (a zero
  achieved twist, the hand stopped, counts as parallel);
- coordinated movement: on every step in coordinated mode joints 1, 2, 3 and 5
  do not move and the probe tip moves at most L |sin theta5| |d theta4| + 1e-12 m
  (L the probe length: what a counter-rotation of joints 4 and 6 can do to the
  tip with joint 5 held), which within the band |theta5| < delta5 is at most
  L sin(delta5) 2 M4 h per step (1.0e-6 m with the paper's numbers);
- hand orientation in the coordinated movement: on the same steps the hand turns
  (the angle of R_BH(q_k)^T R_BH(q_k+1)) by at most 2 |sin(theta5 / 2)| |d theta4|
  + 1e-12 rad (joints 4 and 6 turning by -d and +d about axes 2 |sin(theta5 / 2)|
  apart), at most 2 sin(delta5 / 2) 2 M4 h within the band: zero at theta5 = 0;
- hand orientation on the first step after a coordinated one (the landing, whose
  AB2 bookkeeping the next step inherits), unless arm_damped or at_limit is set:
  the hand turns by at most 1.5 h G_k |w_k| (the command's angular part as
  scaled, moved by AB2's 1.5 h or Euler's h; twice that with dead_band, as eq. 6
  changes only the tilt part, by at most |w_k|) plus
  2 |sin(theta5 / 2)| 2 M6 h (what an equal-and-opposite rest of the coordinated
  movement can do) plus (sum |d q_i|)^2 / 2 (the second-order rest of composing
  the joints' rotations) + 1e-12 rad;
- the tube of ``singular_tolerance`` = eps > 0 (``check_invariants(...,
  singular_tolerance=eps)``): from the pose where a run of steps with status
  ``tolerance`` begins, the exact path's orientation is integrated here from the
  commands, R <- R exp(h s_k [w_k]x) (w_k the command's rotation when it is one
  about the wrist centre, else none; s_k the step's ``scale``, its progress along
  the path); on every such step the hand lies within eps + :data:`TUBE_SLACK_RAD`
  of it (and the controller's reported deviation agrees with it to that slack),
  and on the first step after the run, within :data:`TUBE_SLACK_RAD` (back on the
  path); a fault ends the tube;
- faults: a step whose command has a NaN or infinity reports fault 1, zero
  rates, and the arm does not move; the next finite command clears the fault;
- nothing is NaN or infinite (positions, rates, scale, probe tip).
"""

import argparse
import math
import sys
import time

import numpy as np

from wristdrake.analysis.invariants import check_invariants
from wristdrake.apps.cli import number
from wristdrake.control.config import PAPER_RATE_LIMITS
from wristdrake.scenarios import scenario as scen
from wristdrake.scenarios.package_paths import add_package_path_argument
from wristdrake.simulation.loop import run_diagram, run_loop
from wristdrake.station import station


def random_twist(rng, limits):
    """One operator command [wx, wy, wz, vx, vy, vz] (hand axes), drawn at random.

    Kinds: zero, pure wz, pure linear, a single axis, all six at once, far beyond
    the limits (1e3 to 1e300 times), and, rarely, a NaN or an infinity.
    """
    m = float(np.min(limits))
    kind = rng.choice(
        ["zero", "wz", "linear", "axis", "all", "huge", "not_finite"],
        p=[0.08, 0.12, 0.15, 0.2, 0.33, 0.1, 0.02],
    )
    mag = m * 10.0 ** rng.uniform(-2.0, 1.0)  # 1 % to 10 times the smallest limit
    t = np.zeros(6)
    if kind == "wz":
        t[2] = mag * rng.choice([-1.0, 1.0])
    elif kind == "linear":
        t[3:] = rng.normal(size=3)
        t[3:] *= 0.5 * mag / np.linalg.norm(t[3:])
    elif kind == "axis":
        i = rng.integers(6)
        t[i] = mag * rng.choice([-1.0, 1.0]) * (0.5 if i >= 3 else 1.0)
    elif kind == "all":
        t = rng.normal(size=6) * mag
        t[3:] *= 0.5
    elif kind == "huge":
        t = rng.normal(size=6) * m * 10.0 ** rng.uniform(3.0, 300.0)
    elif kind == "not_finite":
        t = rng.normal(size=6) * mag
        t[rng.integers(6)] = rng.choice([np.nan, np.inf, -np.inf])
    return t


def random_schedule(rng, duration, limits, *, shortest=0.1, longest=2.0):
    """[(start s, twist)]: a new :func:`random_twist` every ``shortest``-``longest`` s."""
    segments, t = [], 0.0
    while t < duration:
        segments.append((t, random_twist(rng, limits)))
        t += rng.uniform(shortest, longest)
    return segments


def soak_limit_aware(base=None, limit_aware=None):
    """The ``limit_aware`` a soak runs with: ``limit_aware`` when given (True or
    False), else the scenario ``base``'s ``controller.limit_aware`` (without one, the
    default scenario's: on)."""
    if limit_aware is not None:
        return bool(limit_aware)
    return bool((base if base is not None else scen.Scenario()).controller.limit_aware)


def soak_period(base=None):
    """The control period (s) a soak runs at: ``base``'s ``controller.period``, else
    the default scenario's (1/32 s)."""
    return (base if base is not None else scen.Scenario()).controller.period


def soak(*, hours, seed, method, integrator, engine, limit_aware=None, base=None):
    """One soak run; returns (report dict, wall time in seconds).

    ``base``: a scenario whose arm (model, ``arm`` block, joint and rate limits) and
    controller block (its ``period``, ``coordination_band``, ...; ``method`` is the
    run's) are used (default: the paper's arm with 0.5 rad/s on every joint), always
    on the kinematic arm (its ``plant`` block is not used); the run starts
    at a random pose within the limits with the wrist singular (canonical theta5 = 0).
    ``limit_aware``: as :func:`soak_limit_aware` (None: the scenario's).
    """
    import copy

    rng = np.random.default_rng(seed)
    duration = hours * 3600.0
    if base is None:
        s = scen.Scenario()
        s.controller.rate_limits = list(PAPER_RATE_LIMITS)
    else:
        s = copy.deepcopy(base)
        s.plant = scen.PlantScenario()  # the invariants are the kinematic arm's: exact
    s.name = f"soak {method} {integrator}"
    s.duration = duration
    s.integrator = integrator
    s.controller.method = method
    limit_aware = soak_limit_aware(base, limit_aware)
    s.controller.limit_aware = limit_aware
    s.command = [scen.CommandSegment(0.0, [0.0] * 6)]
    setup = station.resolve_arm(s, check_initial=False)
    kin = setup.kinematics
    q0 = rng.uniform(setup.lower, setup.upper)
    theta = kin.canonical(q0)
    theta[4] = 0.0  # start at the wrist singularity
    q0 = np.clip(kin.joints(theta), setup.lower, setup.upper)
    s.initial_positions_deg = list(np.degrees(q0))
    segments = random_schedule(rng, duration, setup.rate_limits)
    n = int(math.floor(duration / s.controller.period + 1e-9))
    start = time.perf_counter()
    if engine == "diagram":
        trace, sim = run_diagram(s, segments)
        lower, upper = sim.lower, sim.upper
        config = sim.controller.config
    else:
        lower, upper, config = setup.lower, setup.upper, setup.config
        trace = run_loop(q0, segments, config, n)
    wall = time.perf_counter() - start
    report = check_invariants(
        trace,
        rate_limits=config.rate_limits,
        lower=lower,
        upper=upper,
        period=config.period,
        coordination_band=config.coordination_band,
        limit_aware=limit_aware,
        arm=kin,
        singular_tolerance=config.singular_tolerance,
    )
    report["segments"] = len(segments)
    return report, wall


# The longest soak run: its log (about 2 kB a simulated second) fits in memory.
MAX_HOURS = 100.0


def add_arguments(parser):
    """Arguments of the soak test."""
    parser.add_argument(
        "--hours", type=number(float), default=1.0, help="simulated time of each run (h, default 1)"
    )
    parser.add_argument("--seed", type=number(int), default=0, help="random seed (default 0)")
    parser.add_argument(
        "--engine",
        choices=("diagram", "loop"),
        default="diagram",
        help="the Drake diagram (default) or the plain functions",
    )
    parser.add_argument(
        "--method", choices=("both", "resolved_rate", "coordinated"), default="both"
    )
    parser.add_argument("--integrator", choices=("both", "ab2", "euler"), default="both")
    parser.add_argument(
        "--limit-aware",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="turn the controller's limit_aware option on (or off with "
        "--no-limit-aware); default: the scenario's, else on",
    )
    parser.add_argument(
        "--scenario",
        default=None,
        help="scenario YAML or shipped name whose arm to soak (its model, "
        "arm block and limits; default: the paper's arm)",
    )
    add_package_path_argument(parser)


def run(args):
    """Run the soak and print the report; 0 when every invariant held."""
    if not (math.isfinite(args.hours) and 0 < args.hours <= MAX_HOURS):  # inf would never end
        raise ValueError(
            f"--hours must be a finite number in (0, {MAX_HOURS:g}], got {args.hours!r}"
        )
    if args.seed < 0:  # numpy's own message would come after the header
        raise ValueError(f"--seed must be a non-negative whole number, got {args.seed!r}")
    base = None
    if args.scenario is not None:
        from wristdrake.scenarios import catalog as examples_index
        from wristdrake.scenarios import scenario as scen
        from wristdrake.scenarios.package_paths import with_package_paths

        base = scen.load_scenario(examples_index.resolve_scenario(args.scenario))
        base = with_package_paths(base, args.package_path)
    elif args.package_path:
        raise ValueError("--package-path applies to the model of --scenario; give --scenario")
    methods = ("resolved_rate", "coordinated") if args.method == "both" else (args.method,)
    schemes = ("ab2", "euler") if args.integrator == "both" else (args.integrator,)
    ok = True
    limit_aware = soak_limit_aware(base, args.limit_aware)
    print(
        f"soak: {args.hours:g} h simulated per run at {_period_text(soak_period(base))}, "
        f"arm {base.model if base is not None else 'package://wristdrake/arm.sdf'}, "
        f"engine {args.engine}, "
        f"seed {args.seed}, limit_aware {limit_aware}"
    )
    for i, method in enumerate(methods):
        for j, scheme in enumerate(schemes):
            r, wall = soak(
                hours=args.hours,
                seed=args.seed + 2 * i + j,
                method=method,
                integrator=scheme,
                engine=args.engine,
                limit_aware=limit_aware,
                base=base,
            )
            ok = ok and not r["violations"]
            print(
                f"{method:13s} {scheme:5s}: {r['steps']} steps, {r['segments']} commands, "
                f"{wall:.1f} s wall; violations {r['violation_count']}; "
                f"max rate/limit {r['max_rate_ratio']:.15f}; "
                f"min limit margin {r['min_limit_margin_rad']:.3g} rad "
                f"({r['steps_at_limit']} steps at a limit); "
                f"direction checked on {r['direction_steps']} steps, max error "
                f"{r['max_direction_error_rad']:.2e} rad; coordinated "
                f"{r['coordinated_steps']} steps, max tip step "
                f"{r['max_coordinated_tip_step_m']:.2e} m (bound "
                f"{r['tip_step_bound_m']:.2e}), max hand turn "
                f"{r['max_coordinated_turn_rad']:.2e} rad (bound "
                f"{r['turn_bound_rad']:.2e}); after a landing {r['landing_steps']} steps, "
                f"turn - bound at most {r['max_landing_turn_excess_rad']:.2e} rad; "
                f"faulted commands {r['fault_steps']} steps; "
                f"limit-slowed {r['limit_slowed_steps']} steps; "
                f"at a limit (status) {r['at_limit_steps']} steps"
            )
            for line in r["violations"]:
                print(f"  VIOLATION {line}")
    print("all invariants held" if ok else "INVARIANTS VIOLATED")
    return 0 if ok else 1


def _period_text(period):
    """``1/32 s`` for a period that is one over a whole number, else ``0.3 s``."""
    per_second = 1.0 / period
    if abs(per_second - round(per_second)) < 1e-9 * per_second:
        return f"1/{round(per_second)} s"
    return f"{period:g} s"


def main(argv=None):
    """``python -m wristdrake soak``."""
    parser = argparse.ArgumentParser(
        prog="python -m wristdrake soak", description=__doc__.splitlines()[0]
    )
    add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return run(args)
    except ValueError as e:
        print(f"soak: error: {str(e).splitlines()[0]}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
