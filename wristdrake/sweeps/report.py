"""A sweep's ``summary.md`` and maps: a table per controller, heat maps over two axes."""

import math
import os
from pathlib import Path

import numpy as np

MAP_METRICS = (
    ("completed", "completion", "{:.0%}"),
    ("lag_s", "lag (s)", "{:.2f}"),
    ("path_deviation_m", "path deviation (mm)", "{:.1f}"),
)


def controller_summary(table, controller):
    """{runs, errors, completion, lag and deviation medians and worst, oscillation share,
    the bound's completion, the shares late on the path and off it, the median and worst
    lag excess over the bound}."""
    ctrls = table.column("controller").to_pylist()
    sel = [i for i, c in enumerate(ctrls) if c == controller]
    errs = table.column("error").to_pylist()
    ok = [i for i in sel if not errs[i]]

    def col(name):
        values = table.column(name).to_pylist()
        return [values[i] for i in ok]

    lag = [x for x in col("lag_s") if x is not None]
    dev = [x for x in col("path_deviation_m") if x is not None]
    osc = col("oscillation_time_s")
    done = col("completed")
    on_path = col("on_path")
    bound_done = [x for x in col("bound_completed") if x is not None]
    excess = [x for x in col("lag_excess_s") if x is not None]
    late = sum(bool(p) and not bool(d) for p, d in zip(on_path, done, strict=True))
    return {
        "runs": len(sel),
        "errors": len(sel) - len(ok),
        "completion": (sum(bool(x) for x in done) / len(ok)) if ok else None,
        "lag_median_s": float(np.median(lag)) if lag else None,
        "lag_worst_s": float(np.max(lag)) if lag else None,
        "deviation_median_m": float(np.median(dev)) if dev else None,
        "deviation_worst_m": float(np.max(dev)) if dev else None,
        "oscillation_share": (sum(x is not None for x in osc) / len(ok)) if ok else None,
        "bound_completion": (sum(bound_done) / len(bound_done)) if bound_done else None,
        "late_on_path_share": (late / len(ok)) if ok else None,
        "off_path_share": (sum(p is False for p in on_path) / len(ok)) if ok else None,
        "lag_excess_median_s": float(np.median(excess)) if excess else None,
        "lag_excess_worst_s": float(np.max(excess)) if excess else None,
    }


def _scaled(x, factor):
    return None if x is None else x * factor


def _fmt(x, fmt):
    return "-" if x is None else fmt.format(x)


def summary_markdown(spec, table, maps):
    """``summary.md``: the spec, a table of every controller and the maps."""
    n = table.num_rows
    runs = set(table.column("run").to_pylist())
    samples = len(runs)
    whole = spec.num_samples
    if spec.samples is not None:
        of_all, seed = f"{whole} random samples", f", seed {spec.seed}"
    else:
        of_all, seed = f"the full grid's {whole} points", ""
    if samples == whole:
        how = f"{whole} random samples, seed {spec.seed}" if seed else "the full grid"
    elif runs == set(range(samples)):  # --limit: the first samples
        how = f"the first {samples} of {of_all}{seed}, --limit"
    else:  # some runs not done yet (interrupted; --resume runs them)
        how = f"{samples} of {of_all}{seed}"
    lines = [
        f"# Sweep{': ' + spec.name if spec.name else ''}",
        "",
        f"{n} runs: {samples} samples ({how}) x {len(spec.controllers)} controllers. "
        f"Spec hash `{spec.hash[:12]}`.",
        "",
        "Axes:",
        "",
    ]
    for a in spec.axes:
        if a.kind == "uniform":
            rng = f"uniform in [{a.values[0]:g}, {a.values[1]:g}]"
        else:
            shown = ", ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in a.values[:8])
            rng = f"{len(a.values)} values: {shown}{', ...' if len(a.values) > 8 else ''}"
        lines.append(f"- `{a.path}`: {rng}")
    lines += [
        "",
        "| controller | runs | errors | completed | median lag (s) | worst lag (s) | "
        "median deviation (mm) | worst deviation (mm) | oscillation | bound completes | "
        "late on the path | off the path | median lag excess (s) | worst lag excess (s) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in spec.controllers:
        s = controller_summary(table, c)
        mm = 1000.0
        lines.append(
            f"| {c} | {s['runs']} | {s['errors']} | {_fmt(s['completion'], '{:.1%}')} | "
            f"{_fmt(s['lag_median_s'], '{:.3f}')} | {_fmt(s['lag_worst_s'], '{:.3f}')} | "
            f"{_fmt(_scaled(s['deviation_median_m'], mm), '{:.2f}')} | "
            f"{_fmt(_scaled(s['deviation_worst_m'], mm), '{:.2f}')} | "
            f"{_fmt(s['oscillation_share'], '{:.1%}')} | "
            f"{_fmt(s['bound_completion'], '{:.1%}')} | "
            f"{_fmt(s['late_on_path_share'], '{:.1%}')} | "
            f"{_fmt(s['off_path_share'], '{:.1%}')} | "
            f"{_fmt(s['lag_excess_median_s'], '{:.3f}')} | "
            f"{_fmt(s['lag_excess_worst_s'], '{:.3f}')} |"
        )
    lines += [
        "",
        "Completed: the share of runs (without an error) that end on the ideal path "
        "having reached its end or as far as the joint limits allow; lag: the time shift "
        "that best aligns the hand with the ideal motion; deviation: the largest "
        "distance of the probe tip from the ideal tip path; oscillation: the share of "
        "runs with an oscillation episode (rate reversals on a joint). Bound completes: "
        "the share of samples where the fastest controller within the rate limits on "
        "the exact path (the ideal motion's joint path, to where it leaves the joint "
        "limits) reaches its end in the window; late on the path: runs that never leave "
        "the path (5 mm, 2 deg) but do not complete; off the path: runs that leave it; "
        "lag excess: the run's lag over that fastest controller's, at the farthest "
        "ideal time it reaches less two steps (runs that get there). Errors: runs "
        "that could not be set up or failed (the `error` column of "
        "`results.parquet`).",
    ]
    if maps:
        lines += ["", "## Maps", ""]
        for path, caption in maps:
            lines += [f"![{caption}]({path.name})", "", f"*{caption}*", ""]
    errs = [e for e in table.column("error").to_pylist() if e]
    if errs:
        lines += ["", "## Errors", ""]
        for e, count in sorted(
            {e: errs.count(e) for e in set(errs)}.items(), key=lambda kv: -kv[1]
        )[:10]:
            lines.append(f"- {count} x `{e}`")
    return "\n".join(lines) + "\n"


def map_axes(spec):
    """The two numeric axes the maps are drawn over (the spec's first two), or fewer."""
    return [a for a in spec.axes if a.dtype == "float64"][:2]


def _bins(axis, values, n_bins=12):
    """(cell index per value, tick labels) of ``axis``: its own values, or bins of its range."""
    if axis.kind != "uniform" and len(axis.values) <= 24:
        index = {v: i for i, v in enumerate(axis.values)}
        return [index[v] for v in values], [f"{v:g}" for v in axis.values]
    lo, hi = (
        (axis.values[0], axis.values[1])
        if axis.kind == "uniform"
        else (min(axis.values), max(axis.values))
    )
    edges = np.linspace(lo, hi, n_bins + 1)
    idx = [
        min(n_bins - 1, max(0, int(np.searchsorted(edges, v, side="right")) - 1)) for v in values
    ]
    centres = 0.5 * (edges[:-1] + edges[1:])
    return idx, [f"{c:.3g}" for c in centres]


def write_maps(spec, table, out):
    """One PNG per metric of :data:`MAP_METRICS`: a heat map over the two map axes per
    controller, side by side. Returns [(path, caption)]."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from wristdrake.analysis.plots import save

    axes = map_axes(spec)
    if not axes or table.num_rows == 0:
        return []
    errs = table.column("error").to_pylist()
    ctrls = table.column("controller").to_pylist()
    ok = [i for i, e in enumerate(errs) if not e]
    if not ok:
        return []
    xa = axes[0]
    ya = axes[1] if len(axes) > 1 else None
    # Bins of a random axis: about 3 runs of each controller per cell, 3 to 16 bins.
    per_controller = len(ok) / max(1, len(spec.controllers))
    n_bins = max(3, min(16, int(math.sqrt(per_controller / 3.0))))
    xv = table.column(xa.path).to_pylist()
    xi, xlabels = _bins(xa, [xv[i] for i in ok], n_bins)
    if ya is not None:
        yv = table.column(ya.path).to_pylist()
        yi, ylabels = _bins(ya, [yv[i] for i in ok], n_bins)
    else:
        yi, ylabels = [0] * len(ok), [""]
    maps = []
    for metric, title, _ in MAP_METRICS:
        values = table.column(metric).to_pylist()
        ncol = len(spec.controllers)
        fig, axs = plt.subplots(
            1,
            ncol,
            figsize=(2.2 * ncol + 1.0, 2.8),
            squeeze=False,
            sharey=True,
            layout="constrained",
        )
        grids = []
        for c in spec.controllers:
            total = np.zeros((len(ylabels), len(xlabels)))
            count = np.zeros_like(total)
            for k, i in enumerate(ok):
                v = values[i]
                if ctrls[i] != c or v is None:
                    continue
                total[yi[k], xi[k]] += float(v) * (1000.0 if metric == "path_deviation_m" else 1.0)
                count[yi[k], xi[k]] += 1
            with np.errstate(invalid="ignore", divide="ignore"):
                grids.append(np.where(count > 0, total / np.maximum(count, 1), np.nan))
        finite = np.concatenate([g[np.isfinite(g)] for g in grids]) if grids else np.zeros(0)
        if metric == "completed":
            vmin, vmax, cmap = 0.0, 1.0, "RdYlGn"
        else:
            vmin = 0.0
            vmax = float(np.percentile(finite, 98)) if finite.size else 1.0
            vmax = vmax if vmax > 0 else 1.0
            cmap = "viridis"
        image = None
        for ax, c, g in zip(axs[0], spec.controllers, grids):
            image = ax.imshow(
                g,
                origin="lower",
                aspect="auto",
                vmin=vmin,
                vmax=vmax,
                cmap=cmap,
                interpolation="nearest",
            )
            ax.set_title(c, fontsize=8)
            step = max(1, len(xlabels) // 4)
            ax.set_xticks(range(0, len(xlabels), step), xlabels[::step], fontsize=6)
            ax.set_xlabel(xa.path, fontsize=7)
            ystep = max(1, len(ylabels) // 5)
            ax.set_yticks(range(0, len(ylabels), ystep), ylabels[::ystep], fontsize=6)
        if ya is not None:
            axs[0][0].set_ylabel(ya.path, fontsize=7)
        fig.colorbar(image, ax=list(axs[0]), shrink=0.85).ax.tick_params(labelsize=6)
        fig.suptitle(
            title + ("" if metric == "completed" else " (colours capped at the 98th percentile)"),
            fontsize=9,
        )
        path = Path(out) / f"map_{metric}.png"
        save(fig, path)
        over = f"{xa.path}" + (f" and {ya.path}" if ya is not None else "")
        maps.append(
            (
                path,
                f"{title} over {over}, per controller (mean of the runs in each "
                f"cell; blank: no run)",
            )
        )
    return maps


def write_summary(spec, table, out):
    """Write ``summary.md`` and the maps into ``out``; returns the files written."""
    maps = write_maps(spec, table, out)
    path = Path(out) / "summary.md"
    tmp = path.with_name(".summary.md.tmp")
    tmp.write_text(summary_markdown(spec, table, maps))
    os.replace(tmp, path)
    return [path] + [p for p, _ in maps]
