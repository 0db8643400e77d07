"""``wristdrake compare``: our controllers against the baselines on singular maneuvers.

Every controller (:data:`CONTROLLERS`) runs every maneuver (:data:`MANEUVERS`)
in the same simulation diagram (:func:`wristdrake.simulation.runner.make_simulation`
with ``controller=``): same command, integrator, limits and period. Each pair
is scored by :func:`wristdrake.analysis.metrics.analyze`; the controller's update
callback is timed in the run (:func:`make_controller` with ``update_times``).

Writes ``DIR/compare.md`` (tables, the best value of each column marked),
``DIR/compare.json`` (``{"rows": [...]}``) and ``DIR/compare_paths.png`` (the
probe-tip paths of the basic maneuver, every controller on one plot).
"""

import copy
import dataclasses
import json
import math
import statistics
from pathlib import Path

import numpy as np

from wristdrake import outputs
from wristdrake.analysis import metrics as analysis
from wristdrake.control.config import DEG, MAX_SINGULAR_TOLERANCE, is_finite_number
from wristdrake.scenarios import catalog as examples_index
from wristdrake.scenarios import scenario as scen
from wristdrake.scenarios.catalog import ARM_MANEUVERS, MANEUVERS, PLANTS, load_maneuver
from wristdrake.scenarios.package_paths import add_package_path_argument, with_package_paths
from wristdrake.simulation import runner as simulation
from wristdrake.simulation.controllers import (
    CONTROLLER_TITLES,
    CONTROLLERS,
    OURS,
    make_controller,
    set_method,
)
from wristdrake.station import arm_report, station

# The maneuver of any other arm (--arm MODEL or scenario): from its arm report.
CROSSING_MANEUVER = "singular_crossing"

ROW_KEYS = (
    "controller",
    "maneuver",
    "completed",
    "lag_s",
    "path_deviation_mm",
    "orientation_error_deg",
    "oscillations",
    "update_us",
    "singular_tolerance_deg",
)


def run_pair(controller, scenario):
    """Run ``scenario`` with controller ``controller``.

    Returns:
        (the :class:`~wristdrake.simulation.runner.RunLog`, its
        :class:`~wristdrake.analysis.metrics.Metrics`, the update times in s).
    """
    scenario = copy.deepcopy(scenario)
    set_method(controller, scenario)
    times = []
    sim = simulation.make_simulation(  # the controller from the station's setup: one parse
        scenario,
        controller=lambda setup: make_controller(
            controller, scenario, update_times=times, setup=setup
        ),
    )
    log = simulation.simulate(scenario, sim=sim)
    return log, analysis.analyze(log), times


def row_of(controller, maneuver, metrics, times, scenario=None):
    """One ``compare.json`` row (SI units except the named mm, deg and us).

    ``singular_tolerance_deg``: the eps ours ran with (``scenario.controller``'s, 0 when
    no ``scenario`` is given), None for a baseline (it follows the command as it does).
    """
    eps = None
    if controller in OURS:
        eps = 0.0 if scenario is None else float(scenario.controller.singular_tolerance_deg)
    return {
        "controller": controller,
        "maneuver": maneuver,
        "completed": bool(metrics.completed),
        "lag_s": None if metrics.lag_s is None else round(metrics.lag_s, 4),
        "path_deviation_mm": round(metrics.path_deviation_m * 1000.0, 3),
        "orientation_error_deg": round(metrics.orientation_error_deg, 3),
        "oscillations": int(sum(metrics.rate_reversals)),
        "update_us": round(statistics.fmean(times) * 1e6, 1) if times else None,
        "singular_tolerance_deg": eps,
    }


def check_singular_tolerance_deg(value, what="--singular-tolerance-deg"):
    """``value`` (deg) as a float, when it is a singular tolerance eps ours can run with
    (0 <= eps below :data:`~wristdrake.control.config.MAX_SINGULAR_TOLERANCE`, 45 deg).

    Raises:
        ValueError: one line naming ``what`` and the value.
    """
    if isinstance(value, str):  # the command line's text: 1_0 is refused, not read as 10
        eps = scen.parse_number(value, what)
    elif is_finite_number(value) or isinstance(value, float):  # nan, inf: refused below
        eps = float(value)
    else:
        raise ValueError(f"{what} must be a number of degrees, got {value!r}")
    if not (math.isfinite(eps) and 0.0 <= eps and eps * DEG < MAX_SINGULAR_TOLERANCE):
        raise ValueError(f"{what} must be >= 0 and below 45 deg, got {value!r}")
    return eps


def with_singular_tolerance(scenarios, eps):
    """A copy of ``scenarios`` ({name: Scenario}) whose ``controller.singular_tolerance_deg``
    is ``eps`` (deg; checked by :func:`check_singular_tolerance_deg`); only ours read it."""
    eps = check_singular_tolerance_deg(eps)
    out = {}
    for name, scenario in scenarios.items():
        s = copy.deepcopy(scenario)
        s.controller.singular_tolerance_deg = eps
        scen.check_scenario(s)
        out[name] = s
    return out


def compare(
    *,
    controllers=CONTROLLERS,
    maneuvers=None,
    examples_dir=None,
    progress=None,
    arm="paper",
    plant=None,
    scenarios=None,
    singular_tolerance_deg=None,
):
    """Run every pair; returns (rows, extras, basic logs by controller).

    ``maneuvers`` are names of ``arm``'s set (:data:`ARM_MANEUVERS`; default: all);
    ``plant`` ("kinematic" or "dynamic") overrides every scenario's plant type.
    ``scenarios`` ({name: Scenario}, any arm) replaces the maneuvers altogether.
    ``singular_tolerance_deg`` (eps, deg; default: each scenario's own
    ``controller.singular_tolerance_deg``) is set on every scenario; ours run with it
    (the hand's orientation may leave the exact path by at most eps near theta5 = 0),
    the baselines as they do; each row names the eps ours ran with.

    ``extras`` maps (controller, maneuver) to the progress along the ideal
    motion and whether a joint limit stopped it; ``progress`` is called with a
    line of text per pair.
    """
    if scenarios is None:
        if maneuvers is None:
            maneuvers = tuple(ARM_MANEUVERS[arm])
        scenarios = {m: load_maneuver(m, examples_dir, arm=arm, plant=plant) for m in maneuvers}
    elif plant is not None:
        for s in scenarios.values():
            # A scenario's own dynamic settings (effort limits, inertia from geometry,
            # gains) stay with --plant dynamic; --plant kinematic drops them.
            s.plant = (
                dataclasses.replace(s.plant, type=plant)
                if plant == "dynamic"
                else scen.PlantScenario(type=plant)
            )
            scen.check_scenario(s)
    if singular_tolerance_deg is not None:
        scenarios = with_singular_tolerance(scenarios, singular_tolerance_deg)
    rows, extras, basic_logs = [], {}, {}
    for m, scenario in scenarios.items():
        for c in controllers:
            log, metrics, times = run_pair(c, scenario)
            row = row_of(c, m, metrics, times, scenario)
            rows.append(row)
            extras[(c, m)] = {
                "progress": metrics.progress,
                "stopped_by_joint_limit": metrics.stopped_by_joint_limit,
                "note": analysis.not_completed_note(metrics),
            }
            if m == "basic":
                basic_logs[c] = log
            if progress is not None:
                progress(
                    f"{m:>20} {label(row):>14}: completed {row['completed']!s:5} "
                    f"progress {metrics.progress:.2f} "
                    f"deviation {row['path_deviation_mm']:.2f} mm"
                    f"{extras[(c, m)]['note']}"
                )
    return rows, extras, basic_logs


def _best(rows, key, among_completed=True):
    values = [
        r[key] for r in rows if r[key] is not None and (r["completed"] or not among_completed)
    ]
    return min(values) if values else None


def _cell(value, best, fmt):
    if value is None:
        return "-"
    text = fmt.format(value)
    return f"**{text}**" if best is not None and value == best else text


def label(row):
    """The row's controller as the tables name it: ours with eps > 0 as
    ``coordinated (eps 1 deg)``."""
    eps = row.get("singular_tolerance_deg")
    return f"{row['controller']} (eps {eps:g} deg)" if eps else row["controller"]


# compare.md's opening lines: what the columns mean.
INTRO_LINES = (
    "# How the controllers compare",
    "",
    "Every controller runs every maneuver in the same diagram (command, AB2 "
    "integrator, the arm's rate and joint limits, 1/32 s period). Columns:",
    "",
    "- **completed**: the hand ends on the ideal path having reached its end, or "
    "as far along it as the joint limits allow (tip within 5 mm times the arm's "
    "reach / 0.864 m, orientation within 2 deg); **progress**: the fraction of "
    "the ideal motion's duration reached (below 1 for a completed run when a "
    "joint limit ends the motion early, as joint 5's limit does in most "
    "maneuvers here). A run that does not complete but never leaves the path "
    "says so: *on the path, late by* the time it ends behind the fastest "
    "controller within the rate limits on the exact path, or *as far as the "
    "fastest controller* when no controller completes it.",
    "- **lag (s)**: the time shift that best aligns the hand with the ideal motion "
    "(none when the hand never moves).",
    "- **deviation (mm)**: the largest distance of the probe tip from the ideal "
    "tip path; **orientation (deg)**: the largest hand orientation error at the "
    "nearest point of the ideal motion (both timing-independent).",
    "- **oscillations**: rate reversals (sign changes of a joint rate) summed over the six joints.",
    "- **update (us)**: mean wall time of the controller's update callback in the "
    "run (reading the ports, computing the rates, writing the state), warm: one "
    "untimed update comes first (the compiled kernel's first call is not counted).",
    "",
    "Best values in **bold**: for completed runs only (a controller that never "
    "moves has zero deviation), the update time over all runs.",
    "",
)


def _head(controller, rows):
    """A controller's column in the completed table: named with its eps when every
    maneuver ran with the same one."""
    epss = {r.get("singular_tolerance_deg") for r in rows}
    if len(epss) == 1:
        return label(rows[0])
    return f"{controller} (eps per maneuver)"


def _tolerance_note(rows):
    """The lines saying which eps ours ran with, when any is > 0 (none otherwise)."""
    epss = sorted({r["singular_tolerance_deg"] for r in rows if r.get("singular_tolerance_deg")})
    if not epss:
        return []
    text = ", ".join(f"{e:g}" for e in epss)
    return [
        f"Ours ran with `controller.singular_tolerance_deg` eps = {text} deg (named in "
        "the tables): near theta5 = 0 the hand's orientation may leave the exact path by "
        "at most eps, so that the wrist cuts through the singularity; the baselines follow "
        "the command as they do, and the deviation and orientation columns are against the "
        "exact path.",
        "",
    ]


def markdown(rows, extras):
    """``compare.md``: a summary and one table per maneuver, the best values in bold."""
    controllers = list(dict.fromkeys(r["controller"] for r in rows))
    maneuvers = list(dict.fromkeys(r["maneuver"] for r in rows))
    by = {(r["controller"], r["maneuver"]): r for r in rows}
    heads = {c: _head(c, [r for r in rows if r["controller"] == c]) for c in controllers}
    lines = [*INTRO_LINES, *_tolerance_note(rows)]
    lines += [
        "## Completed (progress)",
        "",
        "| maneuver | " + " | ".join(heads[c] for c in controllers) + " |",
        "|---|" + "---|" * len(controllers),
    ]
    for m in maneuvers:
        cells = []
        for c in controllers:
            r = by.get((c, m))
            if r is None:
                cells.append("-")
                continue
            p = extras.get((c, m), {}).get("progress")
            mark = "yes" if r["completed"] else "no" + extras.get((c, m), {}).get("note", "")
            cells.append(f"{mark} ({p:.2f})" if p is not None else mark)
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    columns = (
        ("lag_s", "lag (s)", "{:.2f}"),
        ("path_deviation_mm", "deviation (mm)", "{:.2f}"),
        ("orientation_error_deg", "orientation (deg)", "{:.2f}"),
        ("oscillations", "oscillations", "{:d}"),
        ("update_us", "update (us)", "{:.0f}"),
    )
    for m in maneuvers:
        mrows = [by[(c, m)] for c in controllers if (c, m) in by]
        best = {k: _best(mrows, k, among_completed=(k != "update_us")) for k, _, _ in columns}
        lines += [
            "",
            f"## {m}",
            "",
            "| controller | completed | " + " | ".join(t for _, t, _ in columns) + " |",
            "|---|---|" + "---|" * len(columns),
        ]
        for r in mrows:
            done = "**yes**" if r["completed"] else "no"
            cells = [
                _cell(r[k], best[k] if (r["completed"] or k == "update_us") else None, f)
                for k, _, f in columns
            ]
            lines.append(f"| {label(r)} | {done} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Controllers: "
        + "; ".join(f"`{c}` {CONTROLLER_TITLES.get(c, c)}" for c in controllers)
        + ".",
        "",
    ]
    return "\n".join(lines)


def plot_paths(logs, path):
    """The probe-tip paths of the basic maneuver (Y-Z plane and x), every controller."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    any_log = next(iter(logs.values()))
    ideal = analysis.IdealMotion(
        any_log.scenario.command_segments(), any_log.q[0], arm=any_log.kinematics
    )
    t = np.linspace(0.0, float(any_log.t[-1]), 1024)
    tip_i = ideal.tip(t)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 4.6), gridspec_kw={"width_ratios": [1.1, 1]})
    ax.plot(
        tip_i[:, 1] * 1000, tip_i[:, 2] * 1000, color="0.6", lw=6, alpha=0.5, label="ideal path"
    )
    # (colour, line style, width): ours drawn wide underneath, so both stay visible.
    styles = {
        "coordinated": ("#1f77b4", "-", 3.5),
        "resolved_rate": ("#ff7f0e", "-", 1.3),
        "drake_diffik": ("#2ca02c", "-", 1.6),
        "dls": ("#d62728", "--", 1.6),
        "pinv": ("#9467bd", ":", 1.6),
        "servo": ("#8c564b", "-.", 1.6),
    }
    for name, log in logs.items():
        color, ls, lw = styles.get(name, ("k", "-", 1.6))
        tip = log.tip * 1000
        moved = np.max(np.linalg.norm(tip - tip[0], axis=1)) > 0.5
        label = name if moved else f"{name} (never moves)"
        if moved:
            ax.plot(tip[:, 1], tip[:, 2], color=color, ls=ls, lw=lw, label=label)
        else:
            ax.plot(
                tip[-1, 1],
                tip[-1, 2],
                marker="o",
                ms=9,
                mfc="none",
                color=color,
                ls="none",
                label=label,
            )
        bx.plot(log.t, tip[:, 0], color=color, ls=ls, lw=lw, label=name)
    if "coordinated" in logs:
        end = logs["coordinated"].tip[-1] * 1000
        ax.annotate(
            "ours stop at joint 5's limit",
            xy=(end[1], end[2]),
            xytext=(end[1] + 40, end[2] - 40),
            fontsize=8,
            arrowprops={"arrowstyle": "->", "color": "0.3"},
        )
    ax.set_xlabel("probe tip y (mm)")
    ax.set_ylabel("probe tip z (mm)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("basic maneuver: probe-tip path (Y-Z plane)")
    ax.legend(fontsize=8, loc="lower left")
    bx.set_xlabel("t (s)")
    bx.set_ylabel("probe tip x (mm), ideal 0")
    bx.set_title("uncommanded motion along x")
    bx.legend(fontsize=8)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    _compress_png(path)
    return path


def _compress_png(path):
    try:
        from PIL import Image
    except ImportError:
        return
    with Image.open(path) as im:
        small = im.convert("RGB").quantize(colors=96, method=Image.Quantize.FASTOCTREE)
    small.save(path, optimize=True)


# The files compare writes into --out (an earlier run's are removed first).
OUTPUT_FILES = outputs.COMMAND_FILES["compare"]


def add_arguments(parser):
    """Arguments of ``wristdrake compare``."""
    parser.add_argument("--out", required=True, help="output folder (created)")
    parser.add_argument(
        "--controllers",
        default=",".join(CONTROLLERS),
        help=f"comma-separated subset of {','.join(CONTROLLERS)}",
    )
    parser.add_argument(
        "--arm",
        default="paper",
        help=f"a shipped arm whose maneuvers to run ({', '.join(ARM_MANEUVERS)}; default: "
        f"paper), or any arm: a model file, a package:// URL or a scenario (its maneuver "
        f"{CROSSING_MANEUVER}: the singular pose and crossing twist of `wristdrake arm`)",
    )
    parser.add_argument(
        "--plant",
        default=None,
        choices=PLANTS,
        help="run every maneuver on this plant type (default: the scenario's, kinematic)",
    )
    parser.add_argument(
        "--maneuvers",
        default=None,
        help=f"comma-separated subset of the arm's maneuvers (paper: {','.join(MANEUVERS)})",
    )
    parser.add_argument(
        "--examples",
        default=None,
        help="folder holding the scenario files (default: the shipped wristdrake.examples)",
    )
    parser.add_argument(
        "--scenario",
        action="append",
        default=None,
        metavar="SCENARIO",
        help="compare on this scenario (YAML file or shipped name, any "
        "arm) instead of the arm's maneuvers, named by the file's stem (a set's "
        "FILE#NAME: NAME); repeatable",
    )
    parser.add_argument(
        "--singular-tolerance-deg",
        default=None,
        metavar="EPS",
        help="run ours with controller.singular_tolerance_deg EPS (deg, >= 0, below 45) on "
        "every maneuver, next to the baselines (default: each scenario's own, 0 for the "
        "shipped maneuvers)",
    )
    parser.add_argument("--quiet", action="store_true", help="no line per run")
    add_package_path_argument(parser)


def arm_maneuvers(arm, *, package_paths=()):
    """The maneuvers of an arm that is not shipped: {name: Scenario}.

    ``arm`` is a model file, a ``package://`` URL or a scenario
    (:func:`wristdrake.station.arm_report.scenario_for`), ``package_paths`` folders added to its
    ``packages`` (``--package-path``); its maneuver :data:`CROSSING_MANEUVER` is the
    starter scenario of its arm report (the singular pose and the crossing twist,
    :func:`wristdrake.station.arm_report.crossing_scenario`).

    Raises:
        ValueError: the arm does not load or fit (``--arm`` and the reason named).
    """
    try:
        scenario = with_package_paths(arm_report.scenario_for(arm), package_paths)
        return {CROSSING_MANEUVER: arm_report.crossing_scenario(scenario)}
    except ValueError as e:
        raise ValueError(f"--arm {arm!r}: {e}") from None


def _names(text, known, what):
    names = [s.strip() for s in text.split(",") if s.strip()]
    if not names:
        raise ValueError(f"--{what} must name at least one of {', '.join(known)}")
    for n in names:
        if n not in known:
            raise ValueError(f"unknown {what[:-1]} {n!r} in --{what}; known: {', '.join(known)}")
        if names.count(n) > 1:
            raise ValueError(f"--{what} names {n!r} twice")
    return names


def run(args):
    """``wristdrake compare``: write compare.md, compare.json and compare_paths.png."""
    controllers = _names(args.controllers, CONTROLLERS, "controllers")
    eps = args.singular_tolerance_deg
    if eps is not None:
        eps = check_singular_tolerance_deg(eps)
    if args.scenario and (args.maneuvers or args.arm != "paper"):
        raise ValueError("--scenario replaces the maneuvers: give it without --maneuvers and --arm")
    if args.package_path:
        with_package_paths(scen.Scenario(), args.package_path)  # the folders are checked
    scenarios = None
    if args.arm in ARM_MANEUVERS:
        known = tuple(ARM_MANEUVERS[args.arm])
    else:
        scenarios = arm_maneuvers(args.arm, package_paths=args.package_path)
        known = tuple(scenarios)
    maneuvers = _names(args.maneuvers, known, "maneuvers") if args.maneuvers else known
    if scenarios is not None:
        scenarios = {m: scenarios[m] for m in maneuvers}
    if args.scenario:
        scenarios = {}
        for text in args.scenario:
            # A set's member by its own name (FILE#NAME: NAME, as the shipped name gives
            # it), any other file by its stem.
            file, member = scen.split_member(text)
            name = member if member is not None else Path(file).stem
            if name in scenarios:
                raise ValueError(f"--scenario {text!r}: a scenario named {name!r} is given twice")
            try:
                scenarios[name] = with_package_paths(
                    scen.load_scenario(examples_index.resolve_scenario(text)), args.package_path
                )
                station.resolve_arm(scenarios[name])
            except ValueError as e:
                raise ValueError(f"--scenario {text!r}: {e}") from None
    folder = outputs.OutputFolder(args.out, OUTPUT_FILES, command="compare", option="--out")
    out = folder.path
    try:
        rows, extras, basic_logs = compare(
            controllers=controllers,
            maneuvers=maneuvers,
            examples_dir=args.examples,
            arm=args.arm,
            plant=args.plant,
            scenarios=scenarios,
            singular_tolerance_deg=eps,
            progress=None if args.quiet else (lambda s: print(s, flush=True)),
        )
        folder.write_text("compare.json", json.dumps({"rows": rows}, indent=2) + "\n")
        folder.write_text("compare.md", markdown(rows, extras))
        written = [out / "compare.md", out / "compare.json"]
        if basic_logs:
            with folder.temporary_path("compare_paths.png") as tmp:
                plot_paths(basic_logs, tmp)
            written.append(out / "compare_paths.png")
    except BaseException:
        folder.discard()
        raise
    done = sum(r["completed"] for r in rows)
    print(f"{len(rows)} runs, {done} completed; wrote " + ", ".join(str(p) for p in written))
    return 0
