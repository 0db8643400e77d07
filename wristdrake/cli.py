"""The ``wristdrake`` command line.

Subcommands are modules of this package that provide ``add_arguments(parser)``
and ``run(args) -> int``; ``simulate`` lives here. A bad scenario, model,
argument or output place prints one line ``wristdrake: error: ...`` and exits
with status 2; Ctrl-C exits with 130. Output folders and files go through
:mod:`wristdrake.outputs` (checked up front, written atomically).
"""

import argparse
import importlib
import json
import sys
from pathlib import Path

# name -> (module, help); modules are imported only when their command runs.
COMMANDS = {
    "simulate": ("wristdrake.cli", "run a scenario; write log.csv and metrics.json"),
    "reproduce": (
        "wristdrake.reproduce",
        "run every maneuver of the paper; write figures and a report",
    ),  # noqa: E501
    "teleop": ("wristdrake.teleop", "drive the arm in Meshcat in real time"),
    "arm": (
        "wristdrake.arm_command",
        "what the library made of a model: joints, frames, OPW parameters, a singular crossing",
    ),
    "compare": ("wristdrake.compare", "compare our controllers with the baselines"),
    "bench": ("wristdrake.bench", "measure controller and simulation speed"),
    "soak": ("wristdrake.soak", "long random teleoperation, checking the invariants"),
    "sweep": (
        "wristdrake.sweep",
        "many runs over the workspace on Dask: results.parquet, summary, maps",
    ),
}


class UsageError(Exception):
    """A bad command line or input file: reported in one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(message)


# Files ``wristdrake simulate`` writes into --out (those of an earlier run are removed first);
# model.urdf: the URDF the run read (xacro expanded), for a URDF or xacro model.
SIMULATE_FILES = ("log.csv", "metrics.json", "model.urdf")
# A run longer than this (simulated seconds) prints its progress to stderr ...
PROGRESS_MIN_DURATION_S = 60.0
# ... one line every this many seconds of wall time.
PROGRESS_INTERVAL_S = 5.0


def add_arguments(parser):
    """Arguments of ``wristdrake simulate``."""
    parser.add_argument(
        "scenario",
        help="scenario YAML file, or a shipped scenario's name "
        "(basic_coordinated, compare/lost_axis, ...)",
    )
    parser.add_argument("--out", required=True, help="output folder (created)")
    parser.add_argument(
        "--meshcat", action="store_true", help="show the run in Meshcat while it runs (URL printed)"
    )
    parser.add_argument(
        "--html", default=None, help="write a standalone replay page (e.g. DIR/run.html)"
    )
    parser.add_argument(
        "--realtime",
        type=float,
        default=None,
        help="target real-time rate (default with --meshcat: 1.0, otherwise as fast as possible)",
    )
    parser.add_argument(
        "--wait",
        type=float,
        default=None,
        metavar="SECONDS",
        help="with --meshcat: wait up to SECONDS for a browser to connect "
        "before the run starts, and as long for Enter after it (the "
        "replay stays served until then)",
    )
    parser.add_argument(
        "--no-metrics",
        action="store_true",
        help="skip the analysis: write log.csv only (no metrics.json)",
    )
    add_package_path_argument(parser)


def add_package_path_argument(parser):
    """``--package-path DIR`` (repeatable), for every command that takes a model."""
    parser.add_argument(
        "--package-path",
        action="append",
        default=[],
        metavar="DIR",
        help="a folder searched for packages (package.xml) that the model's package:// "
        "URLs and $(find) name, besides the scenario's packages: and ROS_PACKAGE_PATH; "
        "repeatable",
    )


def with_package_paths(scenario, paths):
    """``scenario`` with the ``--package-path`` folders ``paths`` added to its ``packages``.

    Raises:
        ValueError: a folder that does not exist (named with the option).
    """
    import dataclasses

    from wristdrake import model_files

    if not paths:
        return scenario
    folders = [str(model_files.check_folder(p, "--package-path")) for p in paths]
    return dataclasses.replace(scenario, packages=list(scenario.packages) + folders)


def run(args):
    """``wristdrake simulate``: run the scenario, write log.csv and metrics.json."""
    import math

    from wristdrake import analysis, examples_index, outputs
    from wristdrake import scenario as scen

    if args.wait is not None:
        if not args.meshcat:
            raise UsageError(
                "--wait needs --meshcat (it waits for a browser to open the live view)"
            )
        if not (math.isfinite(args.wait) and args.wait >= 0):
            raise UsageError(f"--wait must be a non-negative number of seconds, got {args.wait!r}")
    wait = args.wait or 0.0
    if args.realtime is not None and not (math.isfinite(args.realtime) and args.realtime >= 0):
        raise UsageError(f"--realtime must be a non-negative rate, got {args.realtime!r}")
    scenario = scen.load_scenario(examples_index.resolve_scenario(args.scenario))
    scenario = with_package_paths(scenario, args.package_path)
    # Check every output place before removing the files of an earlier run.
    out = outputs.OutputFolder(args.out, SIMULATE_FILES, option="--out", clear=False)
    html = None
    if args.html is not None:
        html = outputs.check_output_file(args.html, option="--html", remove=False)
        if html.resolve() in {(out / name).resolve() for name in SIMULATE_FILES}:
            raise UsageError(f"--html {args.html!r} is one of the run's own files")
        outputs.check_output_file(html, option="--html")
    out.clear()
    realtime = args.realtime
    if realtime is None and args.meshcat:
        realtime = 1.0
    long_run = scenario.duration > PROGRESS_MIN_DURATION_S
    try:
        if args.meshcat or html is not None:
            from wristdrake import visualization

            # The URL is printed once, here (Drake's own "listening" line is held back).
            meshcat = _quiet_meshcat(visualization)
            print(f"Meshcat: {meshcat.web_url()}", flush=True)
            if args.meshcat:
                _wait_for_browser(meshcat, wait)
            log = visualization.simulate_with_meshcat(
                scenario, meshcat, html=html, realtime=realtime
            )
            if args.meshcat and wait > 0:
                _wait_for_enter(wait)
        else:
            log = _simulate(scenario, progress=long_run)
        metrics = None
        if not args.no_metrics:
            if long_run:
                print(f"simulate: analysing {len(log.t)} steps ...", file=sys.stderr, flush=True)
            metrics = analysis.analyze(log)
        log.write_csv(out / "log.csv")
        out.mark_written("log.csv")
        if metrics is not None:
            out.write_text("metrics.json", json.dumps(metrics.to_dict(), indent=2) + "\n")
        model_urdf = _model_urdf(scenario)
        if model_urdf is not None:
            out.write_text("model.urdf", model_urdf)
    except BaseException:
        out.discard()
        if html is not None:  # removed before the run: a page there now is this run's
            html.unlink(missing_ok=True)
        raise
    finally:
        out.release()
    name = scenario.name or Path(args.scenario).stem
    written = [out / "log.csv"] + ([out / "metrics.json"] if metrics is not None else [])
    if model_urdf is not None:
        written.append(out / "model.urdf")
    if html is not None:
        written.append(html)
    wrote = "wrote " + (
        " and ".join(map(str, written))
        if len(written) < 3
        else ", ".join(map(str, written[:-1])) + f" and {written[-1]}"
    )
    if metrics is None:
        print(f"{name}: {len(log.t)} steps; metrics skipped (--no-metrics); {wrote}")
    else:
        lag = "none" if metrics.lag_s is None else f"{_fixed(metrics.lag_s, 3)} s"
        print(
            f"{name}: {len(log.t)} steps, "
            f"path deviation {metrics.path_deviation_m * 1000:.3f} mm, lag {lag}, "
            f"completed {metrics.completed}{analysis.not_completed_note(metrics)}; {wrote}"
        )
    return 0


def _fixed(x, places):
    """``x`` with ``places`` decimals, without the sign of a value that rounds to zero
    (a lag of -0.0002 s prints 0.000, not -0.000)."""
    text = f"{x:.{places}f}"
    return text.lstrip("-") if float(text) == 0.0 else text


def _model_urdf(scenario):
    """The URDF the scenario's model is (xacro expanded), or None for another format."""
    from wristdrake import model_files

    return model_files.load_model(
        scenario.model, packages=scenario.packages, model_args=scenario.model_args
    ).urdf


def _simulate(scenario, *, progress=False, stream=None):
    """:func:`wristdrake.simulation.simulate`, printing progress to ``stream`` (stderr).

    With ``progress`` a line ``simulate: 42% (t = 25.2 of 60 s simulated)`` is
    printed every :data:`PROGRESS_INTERVAL_S` of wall time; the run (and its log)
    is the same as without.
    """
    import time

    from pydrake.systems.framework import EventStatus

    from wristdrake import simulation

    if not progress:
        return simulation.simulate(scenario)
    stream = stream or sys.stderr
    n = simulation.num_steps(scenario)
    h = scenario.controller.period
    next_report = [time.monotonic() + PROGRESS_INTERVAL_S]

    def monitor(context):
        now = time.monotonic()
        if now >= next_report[0]:
            next_report[0] = now + PROGRESS_INTERVAL_S
            t = min(context.get_time(), n * h)
            print(
                f"simulate: {100 * t / (n * h or 1):.0f}% (t = {t:.1f} of {n * h:g} s simulated)",
                file=stream,
                flush=True,
            )
        return EventStatus.Succeeded()

    return simulation.simulate(scenario, monitor=monitor)


def _quiet_meshcat(visualization):
    """A Meshcat server started without Drake's own "listening at URL" log line."""
    import logging

    logger = logging.getLogger("drake")
    level = logger.level
    logger.setLevel(max(logging.WARNING, logger.getEffectiveLevel()))
    try:
        return visualization.start_meshcat()
    finally:
        logger.setLevel(level)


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
    parser = _Parser(
        prog="wristdrake",
        description="wristdrake: command a robot hand by "
        "velocity through the wrist singularity (Drake systems).",
    )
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


def _print_notes(show):
    """A ``warnings.showwarning`` that prints the library's model notes
    (:class:`wristdrake.arm.ModelNote`) as ``wristdrake: note: ...`` lines."""

    def showwarning(message, category, filename, lineno, file=None, line=None):
        if category.__name__ == "ModelNote":
            print(f"wristdrake: note: {message}", file=sys.stderr, flush=True)
        else:
            show(message, category, filename, lineno, file, line)

    return showwarning


def main(argv=None):
    """Entry point of the ``wristdrake`` console script."""
    import warnings

    with warnings.catch_warnings():
        # Each note once per run (UserWarnings as Python shows them by default; the
        # filter also forgets the notes an earlier run in this process showed).
        warnings.simplefilter("default", UserWarning)
        warnings.showwarning = _print_notes(warnings.showwarning)
        return _main(argv)


def _main(argv):
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return 2
        module = (
            sys.modules[args._module]
            if args._module in sys.modules
            else (importlib.import_module(args._module))
        )
        return module.run(args)
    except UsageError as e:
        print(f"wristdrake: error: {str(e).strip().splitlines()[0]}", file=sys.stderr)
        return 2
    except ValueError as e:  # ScenarioError and every parameter check
        message = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        print(f"wristdrake: error: {message}", file=sys.stderr)
        return 2
    except OSError as e:  # a file that could not be written (disk full, permissions, ...)
        where = f" {str(e.filename)!r}" if e.filename else ""
        print(f"wristdrake: error: cannot write{where}: {e.strerror or e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("wristdrake: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
