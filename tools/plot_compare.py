#!/usr/bin/python3
"""Wall time by mode and K from a `uavwarp compare` compare.csv.

usage: plot_compare.py CSV [--out PNG]

One bar per configuration, grouped by LP count K (sequential first, on its own): the median wall
time over the repetitions, each repetition a dot, and above the bar the median over rounds of
that round's sequential wall time divided by this configuration's (as the table's x_seq).
Writes PNG (default: compare.png beside the CSV) through a temporary file renamed into place,
and prints its path. Exit code 2, with a message naming the file and the column, for unusable
input.
"""
import argparse
import os
import statistics
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from plot_sweep import PlotError, read_table, require_columns  # noqa: E402  (the CSV reader)

COLUMNS = ["mode", "threads", "lps", "rep", "wall_seconds"]
MODE_ORDER = ["sequential", "lockstep", "optimistic"]
MODE_COLORS = {"sequential": "tab:gray", "lockstep": "tab:blue", "optimistic": "tab:orange"}
BAR_WIDTH = 0.38


def read_runs(path):
    """One dict per CSV row: mode, threads, lps, rep and wall (seconds)."""
    header, rows = read_table(path)
    require_columns(path, header, COLUMNS)
    runs = []
    for line, row in enumerate(rows, start=2):
        run = {"mode": row["mode"]}
        for column, key, kind in (("threads", "threads", int), ("lps", "lps", int),
                                  ("rep", "rep", int), ("wall_seconds", "wall", float)):
            text = (row.get(column) or "").strip()
            try:
                run[key] = kind(text)
            except ValueError:
                raise PlotError(f"{path} line {line}: column '{column}': expected a number, "
                                f"got '{text}'") from None
        runs.append(run)
    if not runs:
        raise PlotError(f"{path}: no data rows")
    return runs


def configurations(runs):
    """(mode, K) -> {rep: wall}, sequential first, then by K and mode."""
    out = {}
    for r in runs:
        out.setdefault((r["mode"], r["lps"]), {})[r["rep"]] = r["wall"]

    def order(key):
        mode, k = key
        rank = MODE_ORDER.index(mode) if mode in MODE_ORDER else len(MODE_ORDER)
        return (mode != "sequential", k, rank, mode)

    return {key: out[key] for key in sorted(out, key=order)}


def speedup(walls, sequential):
    """The median over rounds of sequential / this; None without a sequential run to pair."""
    ratios = [sequential[rep] / w for rep, w in walls.items() if rep in sequential and w > 0]
    return statistics.median(ratios) if ratios else None


def build_figure(path):
    runs = read_runs(path)
    configs = configurations(runs)
    sequential = next((w for (m, _), w in configs.items() if m == "sequential"), None)
    groups = []  # one per x position: [(mode, K, walls)]
    for (mode, k), walls in configs.items():
        key = "sequential" if mode == "sequential" else k
        if not groups or groups[-1][0] != key:
            groups.append((key, []))
        groups[-1][1].append((mode, k, walls))

    fig, ax = plt.subplots(figsize=(max(6.4, 1.6 * len(groups) + 2), 4.8))
    labelled = set()
    for x, (key, members) in enumerate(groups):
        for i, (mode, k, walls) in enumerate(members):
            offset = (i - (len(members) - 1) / 2) * BAR_WIDTH
            median = statistics.median(walls.values())
            label = mode if mode not in labelled else None
            labelled.add(mode)
            ax.bar(x + offset, median, BAR_WIDTH * 0.9, color=MODE_COLORS.get(mode, "tab:green"),
                   label=label, gid=f"{mode}:{k}")
            ax.scatter([x + offset] * len(walls), list(walls.values()), color="black", s=10,
                       zorder=3)
            ratio = speedup(walls, sequential) if sequential and mode != "sequential" else None
            if ratio is not None:
                ax.annotate(f"x{ratio:.2f}", (x + offset, max(walls.values())),
                            textcoords="offset points", xytext=(0, 5), ha="center",
                            fontsize="small")
    ax.set_xticks(range(len(groups)),
                  ["sequential" if key == "sequential" else f"K={key}" for key, _ in groups])
    ax.set_ylabel("Wall time (s)")
    ax.set_ylim(bottom=0)
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend()
    threads = sorted({r["threads"] for r in runs if r["mode"] != "sequential"})
    reps = max(len(w) for w in configs.values())
    ax.set_title(f"Wall time by mode and K (T={','.join(map(str, threads)) or '1'}; "
                 f"bars: median of {reps} reps, dots: each rep; xN: speedup over sequential)",
                 fontsize="medium")
    fig.tight_layout()
    return fig


def save_atomically(fig, out):
    """The PNG whole or not at all: written beside its final name, then renamed."""
    tmp = f"{out}.tmp-{os.getpid()}"
    try:
        fig.savefig(tmp, format="png", dpi=120, bbox_inches="tight")
        os.replace(tmp, out)
    finally:
        plt.close(fig)
        if os.path.exists(tmp):
            os.remove(tmp)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("csv", metavar="CSV", help="a uavwarp compare compare.csv")
    p.add_argument("--out", help="the PNG to write (default: compare.png beside the CSV)")
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    out = args.out or os.path.join(os.path.dirname(os.path.abspath(args.csv)), "compare.png")
    try:
        fig = build_figure(args.csv)
    except PlotError as e:
        print(f"plot_compare.py: error: {e}", file=sys.stderr)
        return 2
    save_atomically(fig, out)
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
