"""``wristdrake simulate``: run a scenario; write log.csv and metrics.json."""

import json
import sys
from pathlib import Path

from wristdrake import outputs
from wristdrake.analysis import metrics as analysis
from wristdrake.apps.cli import Progress, UsageError, number
from wristdrake.arms import model_files
from wristdrake.scenarios import catalog as examples_index
from wristdrake.scenarios import scenario as scen
from wristdrake.scenarios.package_paths import add_package_path_argument, with_package_paths
from wristdrake.simulation import runner as simulation

# Files ``wristdrake simulate`` writes into --out (those of an earlier run are removed first);
# model.urdf: the URDF the run read (xacro expanded), for a URDF or xacro model.
SIMULATE_FILES = outputs.COMMAND_FILES["simulate"]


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
        type=number(float),
        default=None,
        help="target real-time rate (default with --meshcat: 1.0, otherwise as fast as possible)",
    )
    parser.add_argument(
        "--wait",
        type=number(float),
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


def run(args):
    """``wristdrake simulate``: run the scenario, write log.csv and metrics.json."""
    import math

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
    out = outputs.OutputFolder(
        args.out, SIMULATE_FILES, command="simulate", option="--out", clear=False
    )
    html = None
    if args.html is not None:
        html = outputs.check_output_file(args.html, option="--html", remove=False)
        own = (*SIMULATE_FILES, outputs.MANIFEST)
        if html.resolve() in {(out / name).resolve() for name in own}:
            raise UsageError(f"--html {args.html!r} is one of the run's own files")
        if not out.add_file(html):  # outside --out: not into another run's folder
            outputs.check_not_in_a_run_folder(html, option="--html")
        outputs.check_output_file(html, option="--html")
    out.clear()
    realtime = args.realtime
    if realtime is None and args.meshcat:
        realtime = 1.0
    long_run = scenario.duration > PROGRESS_MIN_DURATION_S
    try:
        if args.meshcat or html is not None:
            from wristdrake.viz import visualization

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
    return model_files.load_model(
        scenario.model, packages=scenario.packages, model_args=scenario.model_args
    ).urdf


def _simulate(scenario, *, progress=False, stream=None):
    """:func:`wristdrake.simulation.runner.simulate`, printing progress to ``stream`` (stderr).

    With ``progress`` a line ``simulate: 42% (t = 25.2 of 60 s simulated)`` is
    printed every :data:`PROGRESS_INTERVAL_S` of wall time; the run (and its log)
    is the same as without.
    """
    from pydrake.systems.framework import EventStatus

    if not progress:
        return simulation.simulate(scenario)
    n = simulation.num_steps(scenario)
    h = scenario.controller.period
    bar = Progress(stream=stream, name="simulate", interval_s=PROGRESS_INTERVAL_S)

    def monitor(context):
        t = min(context.get_time(), n * h)
        bar.percent(t / (n * h or 1), f"t = {t:.1f} of {n * h:g} s simulated")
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
