"""``wristdrake reproduce``: every maneuver of the paper, its figures and a report.

Runs the paper's maneuvers (:func:`paper_scenarios`: the shipped ``examples/*.yaml``)
plus one of our own (the theta4-limit maneuver with joint 4's range extended, for
the paper's last conclusion), analyses each run (:mod:`wristdrake.analysis.metrics`), and
writes to ``--out DIR``:

- the figures, in the paper's layout: ``fig3_borderlines.png`` ...
  ``fig9_theta4_limit_coordinated.png`` (:mod:`wristdrake.analysis.plots`);
- ``report.md``: one row per result of the paper (PAPER.md "Results" 1-6): the
  paper's statement, our measured figure, the criterion and whether it holds,
  then the per-run metrics and the figures;
- ``summary.json``: ``{"results": [{"id", "paper", "measured", "holds",
  "criterion", "values"}], "runs": {name: metrics}}`` (each run's
  :meth:`wristdrake.analysis.metrics.Metrics.to_dict`).

Each result is one function returning a frozen :class:`ResultRow`
(:func:`borderlines_result` ... :func:`conclusions_result`); :func:`evaluate` calls
the six.

Every "measured" figure comes from the runs (or, for fig. 3, from the controller's
own step function); nothing is copied from the paper. The command exits with 0
when every row holds, 1 otherwise.
"""

import copy
import dataclasses
import json
import math
from pathlib import Path

import numpy as np

from wristdrake import outputs
from wristdrake.analysis import borderlines
from wristdrake.analysis import metrics as analysis
from wristdrake.apps.cli import Progress, number
from wristdrake.control import resolved_rate as rr
from wristdrake.control.config import DEG, ControllerConfig
from wristdrake.scenarios import catalog as examples_index
from wristdrake.scenarios import scenario as scen
from wristdrake.simulation import runner as simulation

ETAS = (1e-5, 1e-4, 1e-3, 1e-2, 1e-1)

# The paper's maneuvers, shipped as wristdrake.examples (examples/NAME.yaml).
PAPER_MANEUVERS = (
    "basic_resolved_rate",
    "basic_coordinated",
    *(f"dead_band_{eta:.0e}".replace("e-0", "e-") for eta in ETAS),
    "theta4_limit_resolved_rate",
    "theta4_limit_coordinated",
)


def paper_scenarios():
    """The paper's maneuvers (and our extended-range variant), by name.

    Each is the shipped scenario of that name (:mod:`wristdrake.scenarios.catalog`);
    ``theta4_extended_range_resolved_rate`` is ours: ``theta4_limit_resolved_rate``
    with joint 4 allowed +-270 deg.
    """
    out = {name: examples_index.load_example(name) for name in PAPER_MANEUVERS}
    extended = copy.deepcopy(out["theta4_limit_resolved_rate"])
    extended.name = "theta4-limit maneuver, resolved rate, joint 4 range +-270 deg"
    extended.position_limits_deg = {4: [-270.0, 270.0]}
    scen.check_scenario(extended)
    out["theta4_extended_range_resolved_rate"] = extended
    return out


def dead_band_name(eta):
    """The run name of dead band ``eta`` (``dead_band_1e-3``)."""
    return f"dead_band_{eta:.0e}".replace("e-0", "e-")


FIGURES = {
    "fig3": "fig3_borderlines.png",
    "fig4": "fig4_resolved_rate_joints.png",
    "fig5": "fig5_probe_tip.png",
    "fig6": "fig6_dead_band_x.png",
    "fig7": "fig7_coordinated_joints.png",
    "fig8": "fig8_theta4_limit_resolved_rate.png",
    "fig9": "fig9_theta4_limit_coordinated.png",
    "fig10": "fig10_dynamic_joint4.png",
}
FIGURE_CAPTIONS = {
    "fig3": "Fig. 3 (a-d): rate-limiting borderlines, eqs. 9-12.",
    "fig4": "Fig. 4: joint rates and angles, resolved rate, eta = 1e-5.",
    "fig5": "Fig. 5: probe tip x, y, z and y against z: ideal, resolved rate, coordinated.",
    "fig6": "Fig. 6: probe tip x for the five dead bands eta.",
    "fig7": "Fig. 7: joint rates and angles, coordinated wrist movement.",
    "fig8": "Fig. 8: theta4-limit maneuver (|theta4| <= 135 deg), resolved rate.",
    "fig9": "Fig. 9: theta4-limit maneuver (|theta4| <= 135 deg), coordinated.",
    "fig10": "Beyond the paper: the basic maneuver on the dynamic arm, joint 4 torque and "
    "tracking error, both methods.",
}

# Beyond the paper: the basic maneuver on the dynamic arm (plant: dynamic, default
# gains), both methods, reading the integrated (desired) or the measured angles.
DYNAMIC_RUNS = {
    "dynamic_resolved_rate": ("basic_resolved_rate", "desired"),
    "dynamic_coordinated": ("basic_coordinated", "desired"),
    "dynamic_resolved_rate_measured": ("basic_resolved_rate", "measured"),
    "dynamic_coordinated_measured": ("basic_coordinated", "measured"),
}


def dynamic_scenarios():
    """The scenarios of :data:`DYNAMIC_RUNS`, by name."""
    out = {}
    for name, (base, feedback) in DYNAMIC_RUNS.items():
        s = examples_index.load_example(base)
        s.name = f"{s.name}, dynamic arm, {feedback} feedback"
        s.plant = scen.PlantScenario(type="dynamic", feedback=feedback)
        scen.check_scenario(s)
        out[name] = s
    return out


@dataclasses.dataclass(frozen=True)
class DynamicRunMetrics:
    """A dynamic run's metrics and how far its tip strays from the kinematic run's.

    Attributes:
        metrics: the run's :class:`~wristdrake.analysis.metrics.Metrics` (``dynamic`` set).
        tip_vs_kinematic_m: the largest distance of the measured tip from the tip of
            the kinematic run of the same maneuver at the same time (m).
    """

    metrics: analysis.Metrics
    tip_vs_kinematic_m: float

    def to_dict(self):
        """The metrics' dict with ``tip_vs_kinematic_m`` last (``summary.json``)."""
        return {**self.metrics.to_dict(), "tip_vs_kinematic_m": self.tip_vs_kinematic_m}


def run_dynamic(runs, progress=None):
    """Simulate :func:`dynamic_scenarios`: {name: (log, :class:`DynamicRunMetrics`)},
    against the kinematic runs of the same maneuvers in ``runs``."""
    out = {}
    for name, s in dynamic_scenarios().items():
        if progress is not None:
            progress.step(f"run {name}")
        log = simulation.simulate(s)
        kin = runs[DYNAMIC_RUNS[name][0]][0]
        out[name] = (
            log,
            DynamicRunMetrics(
                metrics=analysis.analyze(log),
                tip_vs_kinematic_m=float(np.max(np.linalg.norm(log.tip - kin.tip, axis=1))),
            ),
        )
    return out


def dynamic_table(dynamic):
    """The Markdown table of the dynamic runs (:func:`run_dynamic`)."""
    lines = [
        "| Run | Lag (s) | Path deviation (mm) | Tip vs kinematic (mm) | "
        "Tracking error j4 (deg) | Torque / limit j4 | Steps at limit (all joints) | "
        "Rate reversals j4 / j6 | Completed |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, (_, d) in dynamic.items():
        m, servo = d.metrics, d.metrics.dynamic
        lag = "-" if m.lag_s is None else f"{m.lag_s:.3f}"
        lines.append(
            f"| {name} | {lag} | {_mm(m.path_deviation_m):.3f} | "
            f"{_mm(d.tip_vs_kinematic_m):.3f} | "
            f"{math.degrees(servo.max_tracking_error_rad[3]):.3f} | "
            f"{servo.max_torque_ratio[3]:.3f} | {sum(servo.torque_limit_steps)} | "
            f"{m.rate_reversals[3]} / {m.rate_reversals[5]} | {m.completed} |"
        )
    return "\n".join(lines)


# ----------------------------------------------------------------------------------
# Measurements


def largest_unscaled_by_controller(axis, theta5, theta6, rate_limits, *, dead_band=1e-5):
    """Bisection on the controller's step function: the largest |command| about
    ``axis`` it passes with scale G = 1 (rad/s)."""
    p = ControllerConfig(
        method="resolved_rate",
        dead_band=dead_band,
        rate_limits=tuple(rate_limits),
        position_lower=(-math.pi,) * 6,
        position_upper=(math.pi,) * 6,
        limit_aware=False,
    )
    q = np.array([0.0, 0.0, 0.0, 0.0, theta5, theta6])
    k = 0 if axis == "wx" else 1

    def scaled(w):
        twist = np.zeros(6)
        twist[k] = w
        return rr.solve_step(q, twist, p, rr.StepMemory()).scale < 1.0

    lo, hi = 0.0, 10.0 * max(rate_limits)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if scaled(mid) else (mid, hi)
    return lo


def _tip_x_reversals(log, window):
    """Sign changes of the probe tip's x velocity inside ``window`` (s)."""
    sel = (log.t >= window[0] - 1e-9) & (log.t <= window[1] + 1e-9)
    dx = np.diff(log.tip[sel, 0])
    dx = dx[np.abs(dx) > 1e-9]
    return int(np.sum(np.sign(dx[1:]) != np.sign(dx[:-1])))


def _mm(x):
    return 1000.0 * x


# The paper's wrist rate limits M4 = M5 = M6 (rad/s).
PAPER_RATE_LIMIT = 0.5


@dataclasses.dataclass(frozen=True)
class ResultRow:
    """One result of the paper (PAPER.md "Results" 1-6) measured on our runs.

    Attributes:
        id: the result's number (1-6).
        paper: what the paper reports.
        measured: what we measure (text, with the numbers).
        criterion: what decides whether it holds.
        holds: whether it holds.
        figures: the keys of :data:`FIGURES` that show it.
        values: the measured numbers (JSON-ready; SI, or mm, deg and percent as named).
    """

    id: int
    paper: str
    measured: str
    criterion: str
    holds: bool
    figures: tuple[str, ...]
    values: dict

    def to_dict(self):
        """The row of ``summary.json``'s ``results``."""
        return {
            "id": self.id,
            "paper": self.paper,
            "measured": self.measured,
            "holds": self.holds,
            "criterion": self.criterion,
            "values": self.values,
        }


def borderlines_result():
    """Result 1, figs. 3a and 3d: where rate limiting starts, from the controller's own
    step function (by bisection) against eqs. 9 and 12."""
    M = PAPER_RATE_LIMIT
    a_eq = borderlines.wx_joint4(10 * DEG, 0.0)
    a_ctl = largest_unscaled_by_controller("wx", 10 * DEG, 0.0, [M] * 6) / M
    d_eq = M * borderlines.wy_joint6(12 * DEG, 90 * DEG)
    # Fig. 3d isolates joint 6: lift the other limits so joint 6 binds first.
    d_ctl = largest_unscaled_by_controller("wy", 12 * DEG, 90 * DEG, [1e3] * 5 + [M])
    holds = bool(
        abs(100 * a_ctl - 17.0) <= 1.0
        and abs(d_ctl - 0.1) <= 0.01
        and abs(a_ctl - a_eq) <= 1e-6
        and abs(d_ctl - d_eq) <= 1e-6
    )
    return ResultRow(
        id=1,
        paper=(
            "Fig. 3a: at theta6 = 0, theta5 = 10 deg, rate limiting on joint 4 starts "
            "above about 17 % of M4. Fig. 3d: M6 = 0.5 rad/s, theta6 = 90 deg, "
            "theta5 = 12 deg: |wy_c| must stay under about 0.1 rad/s (5.7 deg/s)."
        ),
        measured=(
            f"controller: largest unscaled wx = {100 * a_ctl:.2f} % of M4 (eq. 9: "
            f"{100 * a_eq:.2f} %); largest unscaled wy with joint 6 binding = "
            f"{d_ctl:.4f} rad/s = {math.degrees(d_ctl):.2f} deg/s (eq. 12: {d_eq:.4f})"
        ),
        criterion=(
            "controller within 1 percentage point of 17 % and within 0.01 rad/s of "
            "0.1 rad/s, and equal to eqs. 9 and 12 to 1e-6"
        ),
        holds=holds,
        figures=("fig3",),
        values=dict(
            fig3a_percent=100 * a_ctl,
            fig3a_eq9_percent=100 * a_eq,
            fig3d_rad_s=d_ctl,
            fig3d_eq12_rad_s=d_eq,
        ),
    )


def resolved_rate_result(runs):
    """Result 2, figs. 4-5: the resolved-rate equations' oscillation at eta = 1e-5 (the
    run ``basic_resolved_rate`` of ``runs``, {name: (RunLog, Metrics)})."""
    M = PAPER_RATE_LIMIT
    log, m = runs["basic_resolved_rate"]
    h = log.scenario.controller.period
    osc = m.oscillation
    q_end = m.final_positions_deg
    start = osc.start_s if osc else math.nan
    before = log.t < start - 1e-9
    counter = bool(osc and np.allclose(log.v[before, 3], -M) and np.allclose(log.v[before, 5], M))
    x_rev = _tip_x_reversals(log, (osc.start_s, osc.end_s + h)) if osc else 0
    x_max = float(np.max(np.abs(log.tip[:, 0])))
    holds = bool(
        osc
        and counter
        and 3.0 < start < 3.5
        and osc.reversals >= 3
        and osc.frequency_hz >= 4.0
        and abs(q_end[3] + 90) <= 5
        and abs(q_end[5] - 90) <= 5
        and abs(q_end[4] - 95) <= 0.5
        and m.path_deviation_m < 1e-3
        and 3.0 <= m.lag_s <= 3.5
        and x_rev >= 2
        and 0 < x_max < 1e-3
    )
    return ResultRow(
        id=2,
        paper=(
            "Figs. 4-5, resolved rate, eta = 1e-5: joints 4 and 6 counter-rotate until "
            "slightly beyond 3 s, then a high-frequency oscillation; theta4 ends near "
            "-90 deg, theta6 near +90 deg; joint 5 tilts the hand to 95 deg. The probe "
            "tip follows the ideal Y-Z path about 3 s late, with a small oscillation in x."
        ),
        measured=(
            f"counter-rotation at -M4/+M6 until {start:.2f} s, then "
            f"{osc.reversals if osc else 0} rate reversals of joint "
            f"{osc.joint if osc else '-'} at {osc.frequency_hz if osc else 0:.0f} Hz "
            f"until {osc.end_s if osc else math.nan:.2f} s (peak to peak "
            f"{math.degrees(osc.peak_to_peak_rad_s) if osc else 0:.1f} deg/s); "
            f"final theta4 {q_end[3]:.2f}, theta5 {q_end[4]:.2f}, theta6 {q_end[5]:.2f} "
            f"deg; path deviation {_mm(m.path_deviation_m):.3f} mm, lag "
            f"{m.lag_s:.3f} s, tip x within {_mm(x_max):.3f} mm, {x_rev} reversals "
            f"of x in the oscillation"
        ),
        criterion=(
            "oscillation (>= 3 reversals, >= 4 Hz) starting in (3.0, 3.5) s after "
            "a pure counter-rotation; theta4, theta6 within 5 deg of -90, +90 and "
            "theta5 within 0.5 deg of 95; path deviation < 1 mm; lag in [3.0, 3.5] s; "
            "tip x oscillates (>= 2 reversals) within 1 mm"
        ),
        holds=holds,
        figures=("fig4", "fig5"),
        values=dict(
            oscillation=osc.to_dict() if osc else None,
            final_positions_deg=list(q_end),
            path_deviation_mm=_mm(m.path_deviation_m),
            lag_s=m.lag_s,
            tip_x_max_mm=_mm(x_max),
            tip_x_reversals=x_rev,
        ),
    )


def dead_band_result(runs):
    """Result 3, fig. 6: the five dead bands' oscillation and uncommanded motion (the
    runs ``dead_band_1e-5`` ... ``dead_band_1e-1`` of ``runs``)."""
    per_eta = {}
    for eta in ETAS:
        _, me = runs[dead_band_name(eta)]
        per_eta[eta] = dict(
            reversals=me.oscillation.reversals if me.oscillation else 0,
            path_deviation_mm=_mm(me.path_deviation_m),
            final_deviation_mm=_mm(me.final_deviation_m),
            completed=me.completed,
        )
    revs = [per_eta[e]["reversals"] for e in ETAS]
    final = [per_eta[e]["final_deviation_mm"] for e in ETAS]
    dev = [per_eta[e]["path_deviation_mm"] for e in ETAS]
    holds = bool(
        revs[0] >= 3
        and revs[-1] == 0
        and all(a >= b for a, b in zip(revs, revs[1:]))
        and all(a < b for a, b in zip(final, final[1:]))
        and dev[-1] > 10 * dev[0]
    )
    return ResultRow(
        id=3,
        paper=(
            "Fig. 6: a larger eta (1e-5 ... 1e-1) removes the oscillation but adds "
            "uncommanded probe-tip motion, growing with eta."
        ),
        measured=(
            "eta: oscillation reversals / largest path deviation / lasting deviation "
            "at the end: "
            + "; ".join(
                f"{e:.0e}: {per_eta[e]['reversals']} / "
                f"{per_eta[e]['path_deviation_mm']:.3f} mm / "
                f"{per_eta[e]['final_deviation_mm']:.3f} mm"
                for e in ETAS
            )
        ),
        criterion=(
            "oscillation reversals non-increasing with eta, >= 3 at 1e-5 and 0 at "
            "1e-1; the deviation left at the end strictly increasing with eta; the "
            "largest deviation at 1e-1 over 10 times that at 1e-5 (below 1e-3 the "
            "largest deviation is the oscillation's own, about 0.1 mm)"
        ),
        holds=holds,
        figures=("fig6",),
        values={f"{e:.0e}": per_eta[e] for e in ETAS},
    )


def coordinated_result(runs):
    """Result 4, figs. 5 and 7: the coordinated wrist movement follows the ideal motion
    with the physical minimum lag (the run ``basic_coordinated`` of ``runs``)."""
    log_c, mc = runs["basic_coordinated"]
    h = log_c.scenario.controller.period
    minimum = (math.pi / 2) / PAPER_RATE_LIMIT
    holds = bool(
        mc.rate_reversals == (0,) * 6
        and mc.oscillation is None
        and mc.path_deviation_m < 1e-5
        and mc.orientation_error_deg < 0.01
        and abs(mc.lag_s - minimum) <= h
        and mc.completed
    )
    return ResultRow(
        id=4,
        paper=(
            "Figs. 5 and 7, coordinated wrist movement: no oscillation; the probe tip "
            "moves exactly as in the ideal maneuver, delayed by slightly over 3 s "
            "(pi/2 / 0.5 = 3.14 s, the physical minimum)."
        ),
        measured=(
            f"rate reversals {list(mc.rate_reversals)}; path deviation "
            f"{_mm(mc.path_deviation_m):.6f} mm, orientation error "
            f"{mc.orientation_error_deg:.5f} deg; lag {mc.lag_s:.3f} s "
            f"(counter-rotation pi/2 / M = {minimum:.3f} s; the AB2 predictor's first "
            f"step of joint 5, 1.5 h M, wins back half a step); completed "
            f"{mc.completed}"
        ),
        criterion=(
            "no rate reversal on any joint; path deviation < 0.01 mm and orientation "
            "error < 0.01 deg; lag within one period (1/32 s) of pi/2 / M; completed"
        ),
        holds=holds,
        figures=("fig5", "fig7"),
        values=dict(
            rate_reversals=list(mc.rate_reversals),
            path_deviation_mm=_mm(mc.path_deviation_m),
            orientation_error_deg=mc.orientation_error_deg,
            lag_s=mc.lag_s,
            minimum_lag_s=minimum,
        ),
    )


def theta4_limit_result(runs):
    """Result 5, figs. 8-9: at |theta4| <= 135 deg the resolved-rate equations stop at
    the limit and the coordinated movement completes (the runs
    ``theta4_limit_resolved_rate`` and ``theta4_limit_coordinated`` of ``runs``)."""
    log_r, mr = runs["theta4_limit_resolved_rate"]
    log_k, mk = runs["theta4_limit_coordinated"]
    r4_min = math.degrees(float(np.min(log_r.q[:, 3])))
    r4_end = mr.final_positions_deg[3]
    k_end = list(mk.final_positions_deg)
    k4_first = math.degrees(float(log_k.q[1, 3] - log_k.q[0, 3]))
    holds = bool(
        abs(r4_min + 135) <= 0.01
        and abs(r4_end + 135) <= 0.01
        and not mr.completed
        and k4_first > 0
        and k_end[3] > -130
        and k_end[5] < 0
        and mk.completed
        and mk.path_deviation_m < 1e-5
    )
    return ResultRow(
        id=5,
        paper=(
            "Figs. 8-9, |theta4| <= 135 deg, start theta4 = -130 deg: resolved rate "
            "drives theta4 negative to -135 deg where it stops (the maneuver fails); "
            "the coordinated movement turns theta4 positive and theta6 negative and "
            "completes it."
        ),
        measured=(
            f"resolved rate: theta4 from -130 to {r4_end:.2f} deg (lowest "
            f"{r4_min:.2f}), path deviation {_mm(mr.path_deviation_m):.0f} mm, "
            f"completed {mr.completed}; coordinated: theta4 -> {k_end[3]:.2f}, "
            f"theta6 -> {k_end[5]:.2f}, theta5 -> {k_end[4]:.2f} deg, path deviation "
            f"{_mm(mk.path_deviation_m):.6f} mm, completed {mk.completed}"
        ),
        criterion=(
            "resolved rate: theta4 reaches and ends at -135 deg (0.01 deg) and the "
            "run does not complete; coordinated: theta4 first moves positive and "
            "ends above -130 deg, theta6 ends negative, path deviation < 0.01 mm, "
            "completed"
        ),
        holds=holds,
        figures=("fig8", "fig9"),
        values=dict(
            resolved_rate=dict(
                theta4_end_deg=r4_end, theta4_min_deg=r4_min, completed=mr.completed
            ),
            coordinated=dict(final_positions_deg=k_end, completed=mk.completed),
        ),
    )


def conclusions_result(runs, rows):
    """Result 6, the paper's conclusions: ``rows`` (results 1-5) hold, no run of
    ``runs`` commands a rate above its limit, and with joint 4's range extended the
    resolved-rate theta4-limit maneuver completes (``theta4_extended_range_resolved_rate``)."""
    _, mx = runs["theta4_extended_range_resolved_rate"]
    ratio = max(m.max_rate_ratio for _, m in runs.values())
    motion = max(m.max_motion_ratio for _, m in runs.values())
    earlier = all(r.holds for r in rows)
    holds = bool(earlier and ratio <= 1.0 + 1e-9 and mx.completed)
    return ResultRow(
        id=6,
        paper=(
            "Conclusions: rates must be scaled; a small dead band oscillates and a large "
            "one moves the hand wrongly; coordinated movement removes the oscillation; "
            "joints 4 and 6 should have extended rotation range."
        ),
        measured=(
            f"rows 1-5 hold: {earlier}; largest commanded "
            f"|rate| / limit over every run {ratio:.6f} (the AB2-integrated motion "
            f"reaches {motion:.2f} x the limit for single steps where a rate jumps or "
            f"flips); "
            f"theta4-limit maneuver, resolved rate, with "
            f"joint 4 allowed +-270 deg: theta4 -> "
            f"{mx.final_positions_deg[3]:.2f} deg, completed {mx.completed}"
        ),
        criterion=(
            "rows 1-5 hold; no run commands a rate above its limit (scaling); with "
            "joint 4's range extended the resolved-rate theta4-limit maneuver "
            "completes"
        ),
        holds=holds,
        figures=(),
        values=dict(
            max_rate_ratio=ratio,
            max_motion_ratio=motion,
            extended_range_completed=mx.completed,
            extended_range_final_positions_deg=list(mx.final_positions_deg),
        ),
    )


def evaluate(runs):
    """The six :class:`ResultRow` from ``runs`` ({name: (RunLog, Metrics)}), in order."""
    rows = [
        borderlines_result(),
        resolved_rate_result(runs),
        dead_band_result(runs),
        coordinated_result(runs),
        theta4_limit_result(runs),
    ]
    return rows + [conclusions_result(runs, rows)]


# ----------------------------------------------------------------------------------
# Outputs


def make_figures(runs, out, *, dpi=90, progress=None):
    """Write the figures of :data:`FIGURES` into ``out``; returns their paths."""
    from wristdrake.analysis import plots

    def announce(name):
        if progress is not None:
            progress.step(f"figure {FIGURES[name]}")

    paths = {}

    def save(name, fig):
        path = Path(out) / FIGURES[name]
        with outputs.temporary_path(path) as tmp:  # renamed to path once complete
            plots.save(fig, tmp, dpi=dpi)
        paths[name] = path

    announce("fig3")
    save("fig3", plots.fig3_borderlines())
    log, m = runs["basic_resolved_rate"]
    announce("fig4")
    save("fig4", plots.fig_joints(log, "resolved rate, eta = 1e-5", oscillation=m.oscillation))
    announce("fig5")
    save("fig5", plots.fig5_probe_tip(log, runs["basic_coordinated"][0]))
    announce("fig6")
    save("fig6", plots.fig6_dead_band_x({e: runs[dead_band_name(e)][0] for e in ETAS}))
    announce("fig7")
    save("fig7", plots.fig_joints(runs["basic_coordinated"][0], "coordinated"))
    announce("fig8")
    log8, m8 = runs["theta4_limit_resolved_rate"]
    save("fig8", plots.fig_joints(log8, "theta4 limit, resolved rate", oscillation=m8.oscillation))
    announce("fig9")
    save("fig9", plots.fig_joints(runs["theta4_limit_coordinated"][0], "theta4 limit, coordinated"))
    if "dynamic_coordinated" in runs:
        announce("fig10")
        save(
            "fig10",
            plots.fig_dynamic_joint4(
                {
                    "resolved rate": runs["dynamic_resolved_rate"][0],
                    "coordinated": runs["dynamic_coordinated"][0],
                }
            ),
        )
    return paths


# Every file reproduce writes into --out (an earlier run's are removed first).
OUTPUT_FILES = tuple(FIGURES.values()) + ("report.md", "summary.json")


def _cell(text):
    return str(text).replace("|", "\\|").replace("\n", " ")


def results_table(rows):
    """The Markdown table of the result rows (id, paper, measured, holds)."""
    lines = ["| # | Paper | Measured | Holds |", "|---|---|---|---|"]
    for r in rows:
        lines.append(
            f"| {r.id} | {_cell(r.paper)} | {_cell(r.measured)} | "
            f"{'yes' if r.holds else '**no**'} |"
        )
    return "\n".join(lines)


def runs_table(runs):
    """The Markdown table of every run's main metrics."""
    lines = [
        "| Run | Lag (s) | Path deviation (mm) | Orientation error (deg) | "
        "Rate reversals j4 / j6 | Oscillation | Completed |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, (_, m) in runs.items():
        osc = m.oscillation
        osc_text = (
            f"joint {osc.joint}, {osc.start_s:.2f}-{osc.end_s:.2f} s, {osc.frequency_hz:.0f} Hz"
            if osc
            else "none"
        )
        lag = "-" if m.lag_s is None else f"{m.lag_s:.3f}"
        lines.append(
            f"| {name} | {lag} | {_mm(m.path_deviation_m):.3f} | "
            f"{m.orientation_error_deg:.3f} | {m.rate_reversals[3]} / "
            f"{m.rate_reversals[5]} | {osc_text} | {m.completed} |"
        )
    return "\n".join(lines)


def write_report(out, rows, runs, figure_paths):
    """Write ``report.md`` into ``out``."""
    held = sum(r.holds for r in rows)
    parts = [
        "# Reproducing the paper's results",
        "",
        "Written by `wristdrake reproduce`. Each row is a result the paper reports "
        "(resolved-rate control at the wrist singularity, NASA Langley, 1985), the figure "
        "we measure from our runs, and whether it holds by the criterion below it.",
        "",
        f"**{held} of {len(rows)} results hold.**",
        "",
        results_table(rows),
        "",
        "## Criteria",
        "",
    ]
    for r in rows:
        parts.append(f"{r.id}. {r.criterion}.")
    parts += [
        "",
        "## Runs",
        "",
        "Basic maneuver: theta1-3 = 0, start at the singularity theta4-6 = 0, command "
        "wx = 0.5 rad/s for 8 s, rate limits 0.5 rad/s, period 1/32 s, AB2. Lag and "
        "path deviation are against the ideal motion (the command integrated exactly).",
        "",
        runs_table({k: v for k, v in runs.items() if k not in DYNAMIC_RUNS}),
        "",
    ]
    dynamic = {k: runs[k] for k in DYNAMIC_RUNS if k in runs}
    if dynamic:
        parts += [
            "## Beyond the paper: the dynamic arm",
            "",
            "The basic maneuver with `plant: {type: dynamic}`: the paper's arm with the "
            "PUMA 560's inertias, motor inertias and effort limits (a documented "
            "stand-in, `models/arm.sdf`), gravity, PD servos with the default gains and "
            "gravity feed-forward, plant step 1 ms. Path deviation is the measured "
            "arm's; tip vs kinematic is the largest distance from the kinematic run's "
            "tip at the same time.",
            "",
            dynamic_table(dynamic),
            "",
        ]
    if figure_paths:
        parts += ["## Figures", ""]
        for name in FIGURES:
            if name in figure_paths:
                parts += [
                    f"### {FIGURE_CAPTIONS[name]}",
                    "",
                    f"![{FIGURE_CAPTIONS[name]}]({figure_paths[name].name})",
                    "",
                ]
    outputs.write_text(Path(out) / "report.md", "\n".join(parts))


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def run_maneuvers(progress=None, names=None):
    """Simulate and analyse the maneuvers of :func:`paper_scenarios`: {name: (RunLog, Metrics)}."""
    runs = {}
    for name, scenario in paper_scenarios().items():
        if names is not None and name not in names:
            continue
        if progress is not None:
            progress.step(f"run {name}")
        log = simulation.simulate(scenario)
        runs[name] = (log, analysis.analyze(log))
    return runs


def reproduce(out, *, figures=True, dpi=90, progress=True, stream=None):
    """Run everything and write the outputs into ``out`` (created).

    ``out`` is checked first (:class:`wristdrake.outputs.OutputFolder`); the files
    of an earlier run there (:data:`OUTPUT_FILES`) are removed (a folder holding
    another command's output is refused), each file is written under a temporary
    name and renamed when complete, and a run that fails or is interrupted removes
    the files it had written.

    Returns:
        The summary dict written to ``summary.json``.

    Raises:
        ValueError (:class:`wristdrake.outputs.OutputError`): ``out`` is a file,
            under a file, cannot be created or written, or holds another command's
            output.
    """
    folder = outputs.OutputFolder(out, OUTPUT_FILES, command="reproduce", option="--out")
    out = folder.path
    try:
        total = len(paper_scenarios()) + len(DYNAMIC_RUNS) + (len(FIGURES) if figures else 0) + 1
        bar = Progress(total, stream=stream, enabled=progress, name="reproduce")
        runs = run_maneuvers(bar)
        bar.step("measure")
        rows = evaluate(runs)
        runs = {**runs, **run_dynamic(runs, bar)}
        paths = make_figures(runs, out, dpi=dpi, progress=bar) if figures else {}
        for path in paths.values():
            folder.mark_written(path.name)
        write_report(out, rows, runs, paths)
        folder.mark_written("report.md")
        summary = _jsonable(
            {
                "results": [r.to_dict() for r in rows],
                "runs": {name: m.to_dict() for name, (_, m) in runs.items()},
            }
        )
        folder.write_text("summary.json", json.dumps(summary, indent=2) + "\n")
    except BaseException:
        folder.discard()
        raise
    bar.finish()
    return summary


# The finest figure resolution reproduce draws (dots per inch).
MAX_DPI = 600


def add_arguments(parser):
    """Arguments of ``wristdrake reproduce``."""
    parser.add_argument("--out", required=True, help="output folder (created)")
    parser.add_argument(
        "--no-figures", action="store_true", help="skip the figures (report and summary only)"
    )
    parser.add_argument(
        "--dpi", type=number(int), default=90, help="figure resolution (default 90)"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args):
    """``wristdrake reproduce``: exit status 0 when every result holds, else 1."""
    if not 0 < args.dpi <= MAX_DPI:  # a 9 x 6 in figure at 1e5 dpi would be 5e11 pixels
        raise ValueError(f"--dpi must be positive and at most {MAX_DPI}, got {args.dpi!r}")
    summary = reproduce(
        args.out, figures=not args.no_figures, dpi=args.dpi, progress=not args.quiet
    )
    results = summary["results"]
    failed = [r["id"] for r in results if not r["holds"]]
    out = Path(args.out)
    print(
        f"{len(results) - len(failed)} of {len(results)} paper results hold"
        + (f" (failing: {', '.join(map(str, failed))})" if failed else "")
        + f"; wrote {out / 'report.md'} and {out / 'summary.json'}"
    )
    return 1 if failed else 0
