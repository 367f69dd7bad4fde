#!/usr/bin/python3
"""Figures of a `uavwarp sweep` aggregate.csv or of a bench CSV (bench_phold, bench_uav).

usage: plot_sweep.py DIR_OR_CSV [--x KEY] [--group KEY] [--metric NAME]

A sweep directory or its aggregate.csv: METRIC's mean against KEY, one line per GROUP value with
its 95% confidence band (mean +- ci95); every combination of the other grid keys is a panel.
A bench CSV (it has a committed_events_per_second column): committed events/s, speedup over
sequential and efficiency against the LP count, per load, and against threads when the CSV has
several thread counts.  Figures go next to the CSV as PNG and SVG; their paths are printed.
Exit code 2, with a message naming the file and the column, for unusable input.
"""
import argparse
import csv
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)

BENCH_MARKER = "committed_events_per_second"
EVENTS_SCALE = 1e6  # bench events/s are plotted in millions
PANEL_COLUMNS = 3  # panels of a sweep figure per row

METRIC_LABELS = {
    "asc_seconds": "Average Service Cost (s)",
    "mnt_seconds": "MNT: mean mission time without targets (s)",
    "nt_mean_seconds": "Mean mission time NT (s)",
    "mission_end_seconds": "Mission end (s)",
    "targets_found": "Targets found (count)",
    "targets_emptied": "Targets emptied (count)",
    "utility_total": "Total utility consumed",
    "services": "Services (count)",
    "collisions": "Collision episodes (count)",
    "uavs_landed": "UAVs landed (count)",
}
KEY_LABELS = {
    "uav.count": "Number of UAVs",
    "uav.strategy": "Strategy",
    "targets.count": "Number of targets",
    "targets.count_uavs": "n_j(t) in the target value",
}


class PlotError(Exception):
    """Unusable input: main() prints it and exits with code 2."""


# ---------------------------------------------------------------- input
def read_table(path):
    """The CSV's header and rows (dicts); a PlotError if it is missing or has no data rows."""
    if not os.path.isfile(path):
        raise PlotError(f"{path}: no such file")
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        header = reader.fieldnames or []
        rows = list(reader)
    if not header:
        raise PlotError(f"{path}: empty file (no header)")
    if not rows:
        raise PlotError(f"{path}: no data rows")
    return header, rows


def require_columns(path, header, columns):
    for c in columns:
        if c not in header:
            raise PlotError(f"{path}: missing column '{c}'")


def number(path, row_index, row, column):
    """row[column] as a float; row_index counts data rows from 1 (the header is line 1)."""
    text = (row.get(column) or "").strip()
    try:
        return float(text)
    except ValueError:
        raise PlotError(
            f"{path} line {row_index + 1}: column '{column}': expected a number, got '{text}'"
        ) from None


def resolve_csv(target):
    """A sweep directory stands for its aggregate.csv."""
    return os.path.join(target, "aggregate.csv") if os.path.isdir(target) else target


# ---------------------------------------------------------------- shared plotting helpers
def key_label(key):
    return KEY_LABELS.get(key, key)


def metric_label(metric):
    if metric in METRIC_LABELS:
        return METRIC_LABELS[metric]
    if metric.endswith("_seconds"):
        return metric[: -len("_seconds")].replace("_", " ") + " (s)"
    return metric.replace("_", " ")


def all_numeric(values):
    try:
        for v in values:
            float(v)
    except ValueError:
        return False
    return True


def ordered_unique(values):
    seen = []
    for v in values:
        if v not in seen:
            seen.append(v)
    return seen


def value_ticks(ax, values, max_ticks=12):
    """A sweep's few grid values as the ticks, so that each point sits on a labelled tick."""
    values = sorted(set(values))
    if len(values) <= max_ticks:
        ax.set_xticks(values, [f"{v:g}" for v in values])


def count_axis(ax, values, max_ticks=12):
    """LP and thread counts: their own values as ticks, on a log2 axis when they are powers-of-two
    sweeps wide enough for a linear axis to crowd the small ones."""
    values = sorted(set(values))
    if not values:
        return
    if values[0] > 0 and values[-1] / values[0] >= 4:
        ax.set_xscale("log", base=2)
    if len(values) <= max_ticks:
        value_ticks(ax, values, max_ticks)
        ax.minorticks_off()


def panel_grid(count, width=6.4, height=4.4):
    cols = min(PANEL_COLUMNS, count)
    rows = math.ceil(count / cols)
    fig, axes = plt.subplots(
        rows, cols, figsize=(width * cols, height * rows), squeeze=False, sharey=True
    )
    for ax in axes.flat[count:]:
        ax.set_visible(False)
    return fig, list(axes.flat[:count])


def save_figures(figures, directory):
    """Writes each (name, figure) as NAME.png and NAME.svg; returns the paths written."""
    written = []
    for name, fig in figures:
        for ext in ("png", "svg"):
            path = os.path.join(directory, f"{name}.{ext}")
            fig.savefig(path, dpi=120 if ext == "png" else None, bbox_inches="tight")
            written.append(path)
        plt.close(fig)
    return written


# ---------------------------------------------------------------- sweep aggregate.csv
def grid_keys(header):
    """aggregate.csv puts the grid keys before its 'n' column."""
    return header[: header.index("n")]


def default_x(keys):
    return "uav.count" if "uav.count" in keys else keys[0]


def default_group(keys, x):
    if "uav.strategy" in keys and x != "uav.strategy":
        return "uav.strategy"
    return None


def sweep_points(path, rows, x, metric):
    """Per row: (x value, mean, ci95); rows with n = 0 (every run failed) carry no mean."""
    points = []
    for i, row in enumerate(rows, start=1):
        if number(path, i, row, "n") == 0:
            continue
        mean = number(path, i, row, f"{metric}_mean")
        points.append((row[x], mean, number(path, i, row, f"{metric}_ci95")))
    return points


def plot_series(ax, label, points, numeric_x):
    """One group: the mean line and its shaded band; the band's gid ties it to the line."""
    if numeric_x:
        points = sorted(points, key=lambda p: float(p[0]))
    xs = [float(p[0]) if numeric_x else p[0] for p in points]
    mean = [p[1] for p in points]
    lo = [p[1] - p[2] for p in points]
    hi = [p[1] + p[2] for p in points]
    (line,) = ax.plot(xs, mean, marker="o", label=label)
    ax.fill_between(xs, lo, hi, color=line.get_color(), alpha=0.2, linewidth=0,
                    gid=f"ci95:{label}")


def panel_title(fixed):
    return ", ".join(f"{key_label(k)} = {v}" for k, v in fixed)


def build_sweep_figures(path, header, rows, x=None, group=None, metric="asc_seconds"):
    """[(name, Figure)] for an aggregate.csv; group=None picks the default, '' means no groups."""
    keys = grid_keys(header)
    if not keys:
        raise PlotError(f"{path}: no grid keys before column 'n' to plot against")
    x = x or default_x(keys)
    group = default_group(keys, x) if group is None else (group or None)
    require_columns(path, header, [x] + ([group] if group else []))
    require_columns(path, header, [f"{metric}_mean", f"{metric}_ci95"])
    if group == x:
        raise PlotError(f"{path}: --group and --x are both '{x}'")
    others = [k for k in keys if k not in (x, group)]
    numeric_x = all_numeric(r[x] for r in rows)
    panels = ordered_unique(tuple((k, r[k]) for k in others) for r in rows)
    fig, axes = panel_grid(len(panels))
    for ax, fixed in zip(axes, panels):
        mine = [r for r in rows if all(r[k] == v for k, v in fixed)]
        groups = ordered_unique(r[group] for r in mine) if group else [None]
        for g in groups:
            members = [r for r in mine if group is None or r[group] == g]
            label = g if group else metric_label(metric)
            plot_series(ax, label, sweep_points(path, members, x, metric), numeric_x)
        if numeric_x:
            value_ticks(ax, [float(r[x]) for r in mine])
        ax.set_xlabel(key_label(x))
        ax.set_title(panel_title(fixed))
        ax.grid(True, alpha=0.3)
        ax.legend(title=key_label(group) if group else None)
    for i, ax in enumerate(axes):
        if i % PANEL_COLUMNS == 0:
            ax.set_ylabel(metric_label(metric))
    fig.suptitle(f"{metric_label(metric)}: mean and 95% CI over seeds ({os.path.basename(path)})")
    short = metric[: -len("_seconds")] if metric.endswith("_seconds") else metric
    return [(f"{short}_vs_{x}", fig)]


# ---------------------------------------------------------------- bench CSV
def bench_rows(path, header, rows):
    """Rows that ran (a failed configuration has events_committed 0), with numeric fields parsed."""
    require_columns(path, header, ["load", "mode", "threads", "lps", BENCH_MARKER])
    parsed = []
    for i, row in enumerate(rows, start=1):
        if "events_committed" in header and number(path, i, row, "events_committed") == 0:
            continue
        r = {
            "load": row["load"],
            "mode": row["mode"],
            "chi": (row.get("chi") or "").strip(),
            "threads": int(number(path, i, row, "threads")),
            "lps": int(number(path, i, row, "lps")),
            "events_per_second": number(path, i, row, BENCH_MARKER),
        }
        if "efficiency" in header:
            r["efficiency"] = number(path, i, row, "efficiency")
        if "ratio_vs_sequential" in header:
            ratio = number(path, i, row, "ratio_vs_sequential")
            # bench_phold writes 0 where there is no sequential baseline to divide by.
            r["speedup"] = ratio if ratio > 0 else float("nan")
        parsed.append(r)
    if not parsed:
        raise PlotError(f"{path}: no configuration ran (every row has events_committed 0)")
    return parsed


def bench_panels(header):
    """(field, y label) for each quantity the CSV has."""
    panels = [("events_per_second", "Committed events/s (millions)")]
    if "ratio_vs_sequential" in header:
        panels.append(("speedup", "Speedup over sequential (x)"))
    if "efficiency" in header:
        panels.append(("efficiency", "Efficiency (committed / processed)"))
    return panels


def scaled(field, value):
    return value / EVENTS_SCALE if field == "events_per_second" else value


def sequential_reference(field, sequential):
    """Where the sequential run sits on a panel: its own speedup is 1 by definition (the CSV
    has no ratio for the baseline itself)."""
    if sequential is None:
        return None
    if field == "speedup":
        return 1.0
    return scaled(field, sequential[field]) if field in sequential else None


def series_label(mode, chi, **fixed):
    parts = [mode] + ([f"chi={chi}"] if chi else [])
    parts += [f"{name}={value}" for name, value in fixed.items()]
    return ", ".join(parts)


def lps_series(rows):
    """vs LPs: one line per (mode, threads, chi)."""
    keys = ordered_unique((r["mode"], r["threads"], r["chi"]) for r in rows)
    return [(series_label(m, c, T=t),
             [r for r in rows if (r["mode"], r["threads"], r["chi"]) == (m, t, c)])
            for m, t, c in keys]


def thread_series(rows):
    """vs threads: one line per (mode, chi, K); where K changed with T (automatic LPs, 32 per
    thread) each K has one point, so those rows join a line per LPs-per-thread instead."""
    series, rest = [], []
    for m, c, k in ordered_unique((r["mode"], r["chi"], r["lps"]) for r in rows):
        mine = [r for r in rows if (r["mode"], r["chi"], r["lps"]) == (m, c, k)]
        if len({r["threads"] for r in mine}) > 1:
            series.append((series_label(m, c, K=k), mine))
        else:
            rest += mine
    for m, c, per in ordered_unique((r["mode"], r["chi"], r["lps"] / r["threads"]) for r in rest):
        mine = [r for r in rest if (r["mode"], r["chi"], r["lps"] / r["threads"]) == (m, c, per)]
        series.append((series_label(m, c, K=f"{per:g}/thread"), mine))
    return series


def draw_bench_panel(ax, field, series, x, sequential):
    for label, members in series:
        pts = sorted((r[x], scaled(field, r[field])) for r in members)
        ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="o", label=label)
    reference = sequential_reference(field, sequential)
    if reference is not None:
        ax.axhline(reference, color="black", linestyle="--", linewidth=1, label="sequential",
                   gid="sequential")
    count_axis(ax, [r[x] for _, members in series for r in members])
    ax.grid(True, alpha=0.3)


def bench_figure(path, header, load, sequential, series, x, x_label):
    panels = bench_panels(header)
    fig, axes = plt.subplots(1, len(panels), figsize=(6.0 * len(panels), 4.4), squeeze=False)
    for ax, (field, y_label) in zip(axes[0], panels):
        draw_bench_panel(ax, field, series, x, sequential)
        ax.set_xlabel(x_label)
        ax.set_ylabel(y_label)
    axes[0][0].legend(fontsize="small")
    fig.suptitle(f"{load} ({os.path.basename(path)})")
    fig.tight_layout()
    return fig


def build_bench_figures(path, header, rows):
    """[(name, Figure)]: per load, metrics vs LPs, and vs threads when several thread counts ran."""
    parsed = bench_rows(path, header, rows)
    stem = os.path.splitext(os.path.basename(path))[0]
    figures = []
    for load in ordered_unique(r["load"] for r in parsed):
        mine = [r for r in parsed if r["load"] == load]
        sequential = next((r for r in mine if r["mode"] == "sequential"), None)
        parallel = [r for r in mine if r["mode"] != "sequential"] or mine
        figures.append((f"{stem}_{load}_vs_lps",
                        bench_figure(path, header, load, sequential, lps_series(parallel), "lps",
                                     "Logical processes K")))
        if len({r["threads"] for r in parallel}) > 1:
            figures.append((f"{stem}_{load}_vs_threads",
                            bench_figure(path, header, load, sequential, thread_series(parallel),
                                         "threads", "Worker threads T")))
    return figures


# ---------------------------------------------------------------- entry points
def build_figures(target, x=None, group=None, metric="asc_seconds"):
    """(csv path, [(name, Figure)]) for a sweep directory, an aggregate.csv or a bench CSV."""
    path = resolve_csv(target)
    header, rows = read_table(path)
    if BENCH_MARKER in header:
        return path, build_bench_figures(path, header, rows)
    if "n" not in header:
        raise PlotError(f"{path}: missing column 'n' (a sweep's aggregate.csv) "
                        f"or '{BENCH_MARKER}' (a bench CSV)")
    return path, build_sweep_figures(path, header, rows, x, group, metric)


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("target", metavar="DIR_OR_CSV",
                   help="sweep directory, aggregate.csv or bench CSV")
    p.add_argument("--x", help="grid key on the x axis (default uav.count, else the first key)")
    p.add_argument("--group", help="grid key with one line per value (default uav.strategy; "
                                   "'none' for a single line per panel)")
    p.add_argument("--metric", default="asc_seconds", help="sweep metric (default asc_seconds)")
    args = p.parse_args(argv)
    if args.group == "none":
        args.group = ""
    return args


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        path, figures = build_figures(args.target, args.x, args.group, args.metric)
    except PlotError as e:
        print(f"plot_sweep.py: error: {e}", file=sys.stderr)
        return 2
    for written in save_figures(figures, os.path.dirname(os.path.abspath(path))):
        print(written)
    return 0


if __name__ == "__main__":
    sys.exit(main())
