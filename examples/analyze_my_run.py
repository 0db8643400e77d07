"""Probe-tip error analysis of a run of your own, from Python.

Two ways in (from any folder; ``python examples/analyze_my_run.py`` in a clone is the same):

    # a scenario of yours, or a shipped one by name: simulate it and analyse the run
    python -m wristdrake.examples.analyze_my_run my_scenario.yaml
    python -m wristdrake.examples.analyze_my_run basic_coordinated

    # a log.csv written by `wristdrake simulate my_scenario.yaml --out out/`
    python -m wristdrake.examples.analyze_my_run my_scenario.yaml --log out/log.csv \
        --plot out/tip.png

It prints the metrics (the same JSON as metrics.json, ``Metrics.to_dict()``), then the
path deviation, lag, orientation error, oscillation and completion and, with --plot,
draws the probe tip against the ideal motion.
"""

import argparse
import json

import numpy as np

from wristdrake.analysis import metrics as analysis
from wristdrake.scenarios import catalog as examples_index
from wristdrake.scenarios import scenario as scen
from wristdrake.simulation import runner as simulation


def log_from_csv(scenario, log_path):
    """The :class:`wristdrake.simulation.runner.RunLog` of a log.csv of ``scenario`` (columns
    as wristdrake.simulation.runner.LOG_COLUMNS; a dynamic run's also DYNAMIC_COLUMNS), with
    the limits, kinematics and effort limits of the scenario's arm as built."""
    columns = simulation.read_csv(log_path)
    sim = simulation.make_simulation(scenario, log=False)  # the limits actually in force

    def six(prefix):
        return np.column_stack([columns[f"{prefix}{i}"] for i in range(1, 7)])

    dynamic = "qd1" in columns
    n = len(columns["t"])
    return simulation.RunLog(
        t=columns["t"],
        q=six("q"),
        v=six("v"),
        tip=np.column_stack([columns["tip_x"], columns["tip_y"], columns["tip_z"]]),
        mode=columns["mode"],
        scale=columns["scale"],
        status=columns.get("status", np.zeros(n, dtype=np.int64)),
        fault=columns.get("fault", np.zeros(n, dtype=np.int64)),
        scenario=scenario,
        lower=sim.lower,
        upper=sim.upper,
        rate_limits=sim.rate_limits,
        kinematics=sim.kinematics,
        qd=six("qd") if dynamic else None,
        u=six("u") if dynamic else None,
        effort_limits=sim.station.effort_limits if dynamic else None,
    )


def analyze_csv(scenario, log_path):
    """The :class:`wristdrake.analysis.metrics.Metrics` of a log.csv of ``scenario``: those
    ``wristdrake simulate`` wrote to metrics.json beside it."""
    return analysis.analyze(log_from_csv(scenario, log_path))


def plot_tip(log, path):
    """Probe tip x, y, z (mm) against time, actual and ideal (the commanded twist
    integrated on the run's own arm), into ``path``; returns the ideal tip (N, 3, m)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from wristdrake.analysis import plots

    ideal = plots.ideal_tip(log)
    fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    for k, ax in enumerate(axes):
        ax.plot(log.t, 1000 * ideal[:, k], "k--", label="ideal")
        ax.plot(log.t, 1000 * log.tip[:, k], label="actual")
        ax.set_ylabel(f"tip {'xyz'[k]} (mm)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    print(f"wrote {path}")
    return ideal


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "scenario",
        help="scenario YAML (its command is the ideal motion), or a shipped scenario's name",
    )
    parser.add_argument("--log", help="a log.csv of that scenario (default: simulate it)")
    parser.add_argument("--plot", help="write the probe tip against the ideal to this PNG")
    args = parser.parse_args()

    try:
        scenario = scen.load_scenario(examples_index.resolve_scenario(args.scenario))
    except ValueError as e:  # a missing or malformed scenario: one line, exit status 2
        parser.error(str(e))
    log = log_from_csv(scenario, args.log) if args.log else simulation.simulate(scenario)
    metrics = analysis.analyze(log)

    print(json.dumps(metrics.to_dict(), indent=2))
    osc = metrics.oscillation
    lag = metrics.lag_s
    print(
        f"path deviation {metrics.path_deviation_m * 1000:.3f} mm, "
        f"lag {lag if lag is None else round(lag, 3)} s, "
        f"orientation error {metrics.orientation_error_deg:.3f} deg, "
        + (
            f"oscillation of joint {osc.joint} from {osc.start_s:.2f} s to "
            f"{osc.end_s:.2f} s at {osc.frequency_hz:.0f} Hz, "
            if osc
            else "no oscillation, "
        )
        + ("completed" if metrics.completed else "did NOT complete")
    )
    if args.plot:
        plot_tip(log, args.plot)


if __name__ == "__main__":
    main()
