"""The paper's figures from our runs (matplotlib, Agg backend, PNG).

Each ``figN_...`` function takes :class:`wristdrake.simulation.runner.RunLog` objects (and
what else it needs) and returns a matplotlib Figure laid out like the paper's
figure N; :func:`save` writes it as a compact PNG. Axes are in degrees, deg/s,
millimetres and seconds (the paper's units for plots; the logs are SI).
"""

import io
import math

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after choosing the backend)

from wristdrake.analysis import borderlines  # noqa: E402
from wristdrake.analysis.metrics import IdealMotion  # noqa: E402

WRIST = (3, 4, 5)  # indices of joints 4, 5, 6
WRIST_COLOURS = ("tab:blue", "tab:green", "tab:red")
IDEAL_STYLE = dict(color="black", linestyle="--", linewidth=1.2, label="ideal")
RR_STYLE = dict(color="tab:red", linewidth=1.4, label="resolved rate")
COORD_STYLE = dict(color="tab:blue", linewidth=1.4, label="coordinated")


def save(fig, path, *, dpi=90):
    """Write ``fig`` to ``path`` as a PNG quantized to a 256-colour palette."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    plt.close(fig)
    buffer.seek(0)
    try:
        from PIL import Image
    except ImportError:  # pragma: no cover - Pillow ships with matplotlib
        with open(path, "wb") as f:
            f.write(buffer.getvalue())
        return
    image = Image.open(buffer).convert("RGB")
    image = image.quantize(colors=256, method=Image.Quantize.MEDIANCUT)
    image.save(path, format="PNG", optimize=True)


def ideal_tip(log):
    """The ideal probe tip (N, 3) at the log's times (m)."""
    ideal = IdealMotion(log.scenario.command_segments(), log.q[0], arm=log.kinematics)
    return ideal.tip(log.t)


def _shade(ax, window):
    if window is not None:
        ax.axvspan(
            window[0],
            window[1],
            color="0.85",
            zorder=0,
            label=f"oscillation {window[0]:.2f}-{window[1]:.2f} s",
        )


def fig_joints(log, title, *, oscillation=None):
    """Joint rates (a) and joint angles (b) of joints 4-6 against time (figs. 4, 7, 8, 9)."""
    fig, (ax_rate, ax_angle) = plt.subplots(2, 1, figsize=(7.0, 6.0), sharex=True)
    window = None if oscillation is None else (oscillation.start_s, oscillation.end_s)
    for ax in (ax_rate, ax_angle):
        _shade(ax, window)
    for j, colour in zip(WRIST, WRIST_COLOURS):
        ax_rate.step(
            log.t, np.degrees(log.v[:, j]), where="post", color=colour, label=f"joint {j + 1}"
        )
        ax_angle.plot(log.t, np.degrees(log.q[:, j]), color=colour, label=f"theta{j + 1}")
    if window is not None:
        # A zoom on the oscillation, where the rates flip every step.
        inset = ax_rate.inset_axes([0.62, 0.52, 0.36, 0.4])
        sel = (log.t >= window[0] - 0.15) & (log.t <= window[1] + 0.15)
        for j, colour in zip(WRIST, WRIST_COLOURS):
            inset.step(log.t[sel], np.degrees(log.v[sel, j]), where="post", color=colour)
        inset.set_title("zoom", fontsize=7)
        inset.tick_params(labelsize=6)
        inset.grid(True, alpha=0.3)
    ax_rate.set_ylabel("commanded rate (deg/s)")
    ax_rate.set_title(f"(a) commanded joint angle rates — {title}", fontsize=10)
    ax_angle.set_ylabel("joint angle (deg)")
    ax_angle.set_xlabel("time (s)")
    ax_angle.set_title("(b) joint angles", fontsize=10)
    for ax in (ax_rate, ax_angle):
        ax.grid(True, alpha=0.3)
    ax_rate.legend(fontsize=8, loc="lower left")
    ax_angle.legend(fontsize=8, loc="best")
    fig.tight_layout()
    return fig


def fig3_borderlines(theta6_deg_ab=(0, 30, 45, 60, 75), theta6_deg_cd=(90, 60, 45, 30, 15)):
    """Fig. 3 (a-d): eqs. 9-12 in percent of the joint's limit against |theta5|."""
    theta5 = np.radians(np.linspace(0.0, 30.0, 301))
    fig, axes = plt.subplots(2, 2, figsize=(9.0, 7.0), sharex=True)
    panels = [
        ("a", theta6_deg_ab, "|wx_c| / M4"),
        ("b", theta6_deg_ab, "|wx_c| / M6"),
        ("c", theta6_deg_cd, "|wy_c| / M4"),
        ("d", theta6_deg_cd, "|wy_c| / M6"),
    ]
    for ax, (panel, theta6s, ylabel) in zip(axes.flat, panels):
        function, axis, joint, eq = borderlines.PANELS[panel]
        for theta6 in theta6s:
            y = borderlines.percent(function(theta5, math.radians(theta6)))
            ax.plot(np.degrees(theta5), y, label=f"|theta6| = {theta6} deg")
        ax.set_ylim(0.0, 100.0)
        ax.set_xlim(0.0, 30.0)
        ax.set_title(f"({panel}) eq. {eq}: {axis} on joint {joint}", fontsize=10)
        ax.set_ylabel(f"{ylabel} (%)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="upper left")
    a, d = axes[0, 0], axes[1, 1]
    a.plot([10.0], [100 * borderlines.wx_joint4(math.radians(10), 0.0)], "ko")
    a.annotate(
        "17 % at theta5 = 10 deg",
        (10.0, 17.4),
        (12.0, 8.0),
        fontsize=8,
        arrowprops=dict(arrowstyle="->"),
    )
    y_d = 100 * borderlines.wy_joint6(math.radians(12), math.radians(90))
    d.plot([12.0], [y_d], "ko")
    d.annotate(
        f"{y_d:.0f} % at theta5 = 12 deg: {y_d / 200:.3f} rad/s for M6 = 0.5",
        (12.0, y_d),
        (9.0, 6.0),
        fontsize=8,
        arrowprops=dict(arrowstyle="->"),
    )
    for ax in axes[1]:
        ax.set_xlabel("|theta5| (deg)")
    fig.suptitle(
        "Fig. 3: largest command without rate limiting (rate-limiting borderlines)", fontsize=11
    )
    fig.tight_layout()
    return fig


def fig5_probe_tip(rr_log, coord_log):
    """Fig. 5 (a-d): probe tip x, y, z against time and y against z: ideal, resolved
    rate and coordinated (mm)."""
    ideal = 1000.0 * ideal_tip(rr_log)
    rr = 1000.0 * rr_log.tip
    co = 1000.0 * coord_log.tip
    fig, axes = plt.subplots(2, 2, figsize=(9.0, 7.0))
    for k, (ax, name) in enumerate(zip(axes.flat[:3], "xyz")):
        ax.plot(rr_log.t, ideal[:, k], **IDEAL_STYLE)
        ax.plot(rr_log.t, rr[:, k], **RR_STYLE)
        ax.plot(coord_log.t, co[:, k], **COORD_STYLE)
        ax.set_xlabel("time (s)")
        ax.set_ylabel(f"probe tip {name} (mm)")
        ax.set_title(f"({'abc'[k]}) {name}_tip", fontsize=10)
    ax = axes[1, 1]
    ax.plot(ideal[:, 2], ideal[:, 1], **IDEAL_STYLE)
    ax.plot(rr[:, 2], rr[:, 1], **RR_STYLE)
    ax.plot(co[:, 2], co[:, 1], **dict(COORD_STYLE, linestyle=":"))
    ax.set_xlabel("probe tip z (mm)")
    ax.set_ylabel("probe tip y (mm)")
    ax.set_title("(d) y_tip against z_tip", fontsize=10)
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    fig.suptitle("Fig. 5: probe tip, basic maneuver", fontsize=11)
    fig.tight_layout()
    return fig


def fig6_dead_band_x(logs_by_eta):
    """Fig. 6: probe tip x against time for each dead band eta (mm), with the ideal (0)."""
    etas = sorted(logs_by_eta)
    fig, axes = plt.subplots(len(etas), 1, figsize=(7.0, 1.7 * len(etas) + 0.8), sharex=True)
    axes = np.atleast_1d(axes)
    for ax, eta, letter in zip(axes, etas, "abcdefgh"):
        log = logs_by_eta[eta]
        ax.plot(log.t, 1000.0 * ideal_tip(log)[:, 0], **IDEAL_STYLE)
        ax.plot(
            log.t, 1000.0 * log.tip[:, 0], color="tab:red", linewidth=1.2, label="resolved rate"
        )
        ax.set_ylabel("x_tip (mm)")
        ax.set_title(f"({letter}) eta = {eta:.0e}", fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="lower left")
    axes[-1].set_xlabel("time (s)")
    fig.suptitle("Fig. 6: probe tip x for five dead bands (ideally 0)", fontsize=11)
    fig.tight_layout()
    return fig


def fig_dynamic_joint4(logs):
    """Joint 4 on the dynamic arm: torque (N m) and tracking error q - q_d (deg) against
    time, for the runs in ``logs`` ({label: RunLog}, the basic maneuver's methods)."""
    styles = [
        RR_STYLE,
        COORD_STYLE,
        dict(color="tab:orange", linewidth=1.0),
        dict(color="tab:purple", linewidth=1.0),
    ]
    fig, axes = plt.subplots(2, 1, figsize=(9.0, 6.0), sharex=True)
    for (label, log), style in zip(logs.items(), styles):
        style = dict(style, label=label)
        axes[0].plot(log.t, log.u[:, 3], **style)
        axes[1].plot(log.t, np.degrees(log.q[:, 3] - log.qd[:, 3]), **style)
    limit = next(iter(logs.values())).effort_limits[3]
    axes[0].set_ylabel(f"joint 4 torque (N m; limit {limit:g})")
    axes[1].set_ylabel("joint 4 tracking error (deg)")
    axes[1].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    fig.suptitle("Basic maneuver on the dynamic arm: joint 4", fontsize=11)
    fig.tight_layout()
    return fig
