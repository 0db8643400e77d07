"""The ``wristdrake`` command line.

Subcommands are modules of this package that provide ``add_arguments(parser)``
and ``run(args) -> int``; ``simulate`` lives here. A bad scenario, model or
argument prints one line ``wristdrake: error: ...`` and exits with status 2.
"""

import argparse
import importlib
import json
import sys
from pathlib import Path

# name -> (module, help); modules are imported only when their command runs.
COMMANDS = {
    "simulate": ("wristdrake.cli", "run a scenario; write log.csv and metrics.json"),
    "reproduce": ("wristdrake.reproduce", "run every maneuver of the paper; write figures and a report"),
    "teleop": ("wristdrake.teleop", "drive the arm in Meshcat in real time"),
    "compare": ("wristdrake.compare", "compare our controllers with the baselines"),
    "bench": ("wristdrake.bench", "measure controller and simulation speed"),
    "soak": ("wristdrake.soak", "long random teleoperation, checking the invariants"),
    "sweep": ("wristdrake.sweep", "many runs over the workspace on Dask: results.parquet, summary, maps"),
}


class UsageError(Exception):
    """A bad command line or input file: reported in one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(message)


def add_arguments(parser):
    """Arguments of ``wristdrake simulate``."""
    parser.add_argument("scenario", help="scenario YAML file")
    parser.add_argument("--out", required=True, help="output folder (created)")
    parser.add_argument("--meshcat", action="store_true",
                        help="show the run in Meshcat while it runs (URL printed)")
    parser.add_argument("--html", default=None,
                        help="write a standalone replay page (e.g. DIR/run.html)")
    parser.add_argument("--realtime", type=float, default=None,
                        help="target real-time rate (default with --meshcat: 1.0, "
                             "otherwise as fast as possible)")
    parser.add_argument("--wait", type=float, default=0.0, metavar="SECONDS",
                        help="with --meshcat: wait up to SECONDS for a browser to connect "
                             "before the run starts, and as long for Enter after it (the "
                             "replay stays served until then)")


def run(args):
    """``wristdrake simulate``: run the scenario, write log.csv and metrics.json."""
    from wristdrake import analysis, scenario as scen, simulation

    scenario = scen.load_scenario(args.scenario)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.wait < 0 or args.wait != args.wait:
        raise ValueError(f"--wait must be a non-negative number of seconds, got {args.wait!r}")
    realtime = args.realtime
    if realtime is None and args.meshcat:
        realtime = 1.0
    if args.meshcat or args.html:
        from wristdrake import visualization
        meshcat = visualization.start_meshcat()
        print(f"Meshcat: {meshcat.web_url()}", flush=True)
        if args.meshcat:
            _wait_for_browser(meshcat, args.wait)
        log = visualization.simulate_with_meshcat(
            scenario, meshcat, html=args.html, realtime=realtime)
        if args.meshcat and args.wait > 0:
            _wait_for_enter(args.wait)
    else:
        log = simulation.simulate(scenario)
    log.write_csv(out / "log.csv")
    metrics = analysis.analyze(log)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    lag = "none" if metrics["lag_s"] is None else f"{metrics['lag_s']:.3f} s"
    print(f"{scenario.name or Path(args.scenario).stem}: {len(log.t)} steps, "
          f"path deviation {metrics['path_deviation_m'] * 1000:.3f} mm, lag {lag}, "
          f"completed {metrics['completed']}; wrote {out / 'log.csv'} and "
          f"{out / 'metrics.json'}")
    return 0


def _wait_for_browser(meshcat, seconds):
    """Wait until a browser shows ``meshcat`` (at most ``seconds``)."""
    import time
    if seconds <= 0:
        return
    print(f"waiting up to {seconds:g} s for a browser to open it ...", flush=True)
    deadline = time.monotonic() + seconds
    while meshcat.GetNumActiveConnections() == 0 and time.monotonic() < deadline:
        time.sleep(0.1)


def _wait_for_enter(seconds):
    """Keep the replay served until Enter (or ``seconds``) when a terminal is attached."""
    import select
    if not sys.stdin or not sys.stdin.isatty():
        return
    print(f"replay published; press Enter to exit (or wait {seconds:g} s)", flush=True)
    select.select([sys.stdin], [], [], seconds)


def build_parser():
    parser = _Parser(prog="wristdrake", description="wristdrake: command a robot hand by "
                     "velocity through the wrist singularity (Drake systems).")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.set_defaults(_module=module)
        try:
            mod = importlib.import_module(module) if module != __name__ else sys.modules[__name__]
        except ImportError:
            continue
        mod.add_arguments(p)
    return parser


def main(argv=None):
    """Entry point of the ``wristdrake`` console script."""
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return 2
        module = sys.modules[args._module] if args._module in sys.modules else (
            importlib.import_module(args._module))
        return module.run(args)
    except UsageError as e:
        print(f"wristdrake: error: {e}", file=sys.stderr)
        return 2
    except ValueError as e:  # ScenarioError and every parameter check
        message = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        print(f"wristdrake: error: {message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("wristdrake: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
