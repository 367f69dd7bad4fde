#!/usr/bin/python3
"""A small report of one `uavwarp run --profile FILE.csv` (optimistic mode).

usage: profile_report.py PROFILE.csv [--out DIR]

Writes into DIR (default: <stem>_report/ next to the CSV) PNG and SVG figures -- rollback rate
over wall time and over GVT (all LPs and per worker), rollbacks per LP, efficiency over time,
GVT progress against wall time -- and report.md, a summary table that links them.  A long run's
rounds are pooled into MAX_POINTS equal bins of wall time (or GVT), each plotted as the ratio of
its sums, so that the rate lines stay readable; a short run keeps about one point per round.
Exit code 2, with a message naming the file and the column, for unusable input.
"""
import argparse
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
# One CSV reader, one error convention and one way of saving figures for both scripts.
from plot_sweep import (PlotError, number, plt, read_table, require_columns,  # noqa: E402
                        save_figures)

REQUIRED = ["round", "wall_s", "gvt", "kind", "id", "processed", "committed", "rolled_back",
            "rollbacks"]
COUNTERS = ["processed", "committed", "rolled_back", "rollbacks"]
MAX_POINTS = 200
WORST_LPS = 5


# ---------------------------------------------------------------- input
class Rounds:
    """Per GVT round, in round order: wall time (the last observer's), GVT and summed counters."""

    def __init__(self):
        self.by_round = {}

    def add(self, rnd, wall, gvt, counts):
        r = self.by_round.setdefault(rnd, {"wall": wall, "gvt": gvt, **{c: 0 for c in COUNTERS}})
        r["wall"] = max(r["wall"], wall)
        r["gvt"] = max(r["gvt"], gvt)
        for c in COUNTERS:
            r[c] += counts[c]

    def ordered(self):
        return [dict(round=k, **self.by_round[k]) for k in sorted(self.by_round)]


class Profile:
    def __init__(self, path):
        self.path = path
        self.all_lps = Rounds()    # the LP rows of each round summed
        self.workers = {}          # worker id -> Rounds of its worker rows
        self.lp_totals = {}        # LP id -> counters over the whole run


def read_profile(path):
    header, rows = read_table(path)
    require_columns(path, header, REQUIRED)
    p = Profile(path)
    for i, row in enumerate(rows, start=1):
        kind = row["kind"].strip()
        if kind not in ("lp", "worker"):
            raise PlotError(f"{path} line {i + 1}: column 'kind': expected 'lp' or 'worker', "
                            f"got '{kind}'")
        ident = int(number(path, i, row, "id"))
        counts = {c: int(number(path, i, row, c)) for c in COUNTERS}
        where = (int(number(path, i, row, "round")), number(path, i, row, "wall_s"),
                 number(path, i, row, "gvt"))
        if kind == "lp":
            p.all_lps.add(*where, counts)
            totals = p.lp_totals.setdefault(ident, {c: 0 for c in COUNTERS})
            for c in COUNTERS:
                totals[c] += counts[c]
        else:
            p.workers.setdefault(ident, Rounds()).add(*where, counts)
    if not p.lp_totals:
        raise PlotError(f"{path}: no rows with kind 'lp'")
    return p


# ---------------------------------------------------------------- derived series
def finite_gvt(rounds):
    """The last round of a run that drains every event reports GVT = inf: it has counts to total
    but no place on a GVT axis."""
    return [r for r in rounds if math.isfinite(r["gvt"])]


def bin_width(rounds, field, max_points=MAX_POINTS):
    """Rounds crowd where GVT rounds are quick; equal-width bins of wall time (or GVT) keep a
    slow phase from being squeezed into a few points."""
    span = max((r[field] for r in rounds), default=0.0)
    return span / max_points if span > 0 else 1.0


def buckets(rounds, field, width):
    """The rounds pooled into bins of `width` along `field` ('wall' or 'gvt'): each bin takes its
    last round's wall time and GVT and sums its counters; empty bins are left out."""
    pooled = {}
    for r in rounds:
        b = pooled.setdefault(int(r[field] // width), {c: 0 for c in COUNTERS})
        b["wall"], b["gvt"] = r["wall"], r["gvt"]
        for c in COUNTERS:
            b[c] += r[c]
    return [pooled[k] for k in sorted(pooled)]


def ratio(numerator, denominator):
    return numerator / denominator if denominator else float("nan")


def rollback_rate(pooled):
    return [ratio(b["rolled_back"], b["processed"]) for b in pooled]


def efficiency(pooled):
    return [ratio(b["committed"], b["processed"]) for b in pooled]


def cumulative_efficiency(rounds):
    out, committed, processed = [], 0, 0
    for r in rounds:
        committed += r["committed"]
        processed += r["processed"]
        out.append(ratio(committed, processed))
    return out


def totals(profile):
    t = {c: sum(lp[c] for lp in profile.lp_totals.values()) for c in COUNTERS}
    rounds = profile.all_lps.ordered()
    t["rounds"] = len(rounds)
    t["lps"] = len(profile.lp_totals)
    t["workers"] = len(profile.workers)
    t["wall_s"] = rounds[-1]["wall"]
    t["final_gvt"] = finite_gvt(rounds)[-1]["gvt"] if finite_gvt(rounds) else float("nan")
    t["drained"] = math.isinf(rounds[-1]["gvt"])
    t["efficiency"] = ratio(t["committed"], t["processed"])
    return t


def worst_lps(profile, count=WORST_LPS):
    return sorted(profile.lp_totals.items(), key=lambda kv: (-kv[1]["rollbacks"], kv[0]))[:count]


# ---------------------------------------------------------------- figures
def rate_figure(profile):
    fig, (by_wall, by_gvt) = plt.subplots(1, 2, figsize=(12.8, 4.4), sharey=True)
    everything = {"wall": profile.all_lps.ordered(), "gvt": finite_gvt(profile.all_lps.ordered())}
    series = [("all LPs", profile.all_lps)] + [
        (f"worker {w}", profile.workers[w]) for w in sorted(profile.workers)]
    for label, rounds in series:
        style = {"linewidth": 2.0, "color": "black"} if label == "all LPs" else {"linewidth": 1.0}
        for ax, field in ((by_wall, "wall"), (by_gvt, "gvt")):
            mine = rounds.ordered() if field == "wall" else finite_gvt(rounds.ordered())
            pooled = buckets(mine, field, bin_width(everything[field], field))
            ax.plot([b[field] for b in pooled], rollback_rate(pooled), label=label,
                    gid=f"rate:{field}:{label}", **style)
    by_wall.set_xlabel("Wall time (s)")
    by_gvt.set_xlabel("GVT (simulated time)")
    by_wall.set_ylabel("Rollback rate (rolled back / processed)")
    for ax in (by_wall, by_gvt):
        ax.grid(True, alpha=0.3)
    by_wall.legend(fontsize="small")
    fig.suptitle(f"Rollback rate per bin of wall time or GVT ({os.path.basename(profile.path)})")
    fig.tight_layout()
    return fig


def lp_figure(profile):
    ids = sorted(profile.lp_totals)
    fig, (rb, events) = plt.subplots(1, 2, figsize=(12.8, 4.4))
    rb.bar(ids, [profile.lp_totals[i]["rollbacks"] for i in ids], gid="rollbacks")
    events.bar(ids, [profile.lp_totals[i]["rolled_back"] for i in ids], color="tab:orange",
               gid="rolled_back")
    rb.set_ylabel("Rollbacks (count)")
    events.set_ylabel("Events rolled back (count)")
    for ax in (rb, events):
        ax.set_xlabel("LP id")
        ax.grid(True, axis="y", alpha=0.3)
    fig.suptitle(f"Rollbacks per LP over the run ({os.path.basename(profile.path)})")
    fig.tight_layout()
    return fig


def efficiency_figure(profile):
    rounds = profile.all_lps.ordered()
    pooled = buckets(rounds, "wall", bin_width(rounds, "wall"))
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    ax.plot([b["wall"] for b in pooled], efficiency(pooled), label="per wall-time bin",
            linewidth=1.0, gid="efficiency:bin")
    ax.plot([r["wall"] for r in rounds], cumulative_efficiency(rounds), label="cumulative",
            linewidth=2.0, color="black", gid="efficiency:cumulative")
    ax.set_xlabel("Wall time (s)")
    ax.set_ylabel("Efficiency (committed / processed)")
    ax.grid(True, alpha=0.3)
    ax.legend()
    ax.set_title(f"Efficiency ({os.path.basename(profile.path)})")
    fig.tight_layout()
    return fig


def gvt_figure(profile):
    rounds = finite_gvt(profile.all_lps.ordered())
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    ax.plot([r["wall"] for r in rounds], [r["gvt"] for r in rounds],
            marker="." if len(rounds) < 50 else None, gid="gvt")
    ax.set_xlabel("Wall time (s)")
    ax.set_ylabel("GVT (simulated time)")
    ax.grid(True, alpha=0.3)
    ax.set_title(f"GVT progress ({os.path.basename(profile.path)})")
    fig.tight_layout()
    return fig


FIGURES = [
    ("rollback_rate", "Rollback rate over wall time and GVT", rate_figure),
    ("lp_rollbacks", "Rollbacks per LP", lp_figure),
    ("efficiency", "Efficiency over time", efficiency_figure),
    ("gvt_progress", "GVT progress against wall time", gvt_figure),
]


def build_figures(profile):
    return [(name, make(profile)) for name, _, make in FIGURES]


# ---------------------------------------------------------------- report.md
def report_markdown(profile):
    t = totals(profile)
    drained = " (then inf: every event committed)" if t["drained"] else ""
    lines = [
        f"# Profile report: {os.path.basename(profile.path)}",
        "",
        "| quantity | value |",
        "|---|---|",
        f"| rounds | {t['rounds']} |",
        f"| LPs | {t['lps']} |",
        f"| workers | {t['workers']} |",
        f"| wall time (s) | {t['wall_s']:.6g} |",
        f"| final GVT | {t['final_gvt']:.6g}{drained} |",
        f"| events processed | {t['processed']} |",
        f"| events committed | {t['committed']} |",
        f"| events rolled back | {t['rolled_back']} |",
        f"| rollbacks | {t['rollbacks']} |",
        f"| efficiency (committed / processed) | {t['efficiency']:.4f} |",
        "",
        f"## Worst {WORST_LPS} LPs by rollbacks",
        "",
        "| LP | rollbacks | events rolled back | processed | committed |",
        "|---|---|---|---|---|",
    ]
    for lp, c in worst_lps(profile):
        lines.append(f"| {lp} | {c['rollbacks']} | {c['rolled_back']} | {c['processed']} | "
                     f"{c['committed']} |")
    lines += ["", "## Figures", ""]
    for name, title, _ in FIGURES:
        lines += [f"### {title}", "", f"![{title}]({name}.png) ([SVG]({name}.svg))", ""]
    return "\n".join(lines)


# ---------------------------------------------------------------- entry point
def default_out(path):
    stem = os.path.splitext(os.path.basename(path))[0]
    return os.path.join(os.path.dirname(os.path.abspath(path)), f"{stem}_report")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("profile", metavar="PROFILE.csv")
    p.add_argument("--out", metavar="DIR", help="output directory (default: <stem>_report/ next "
                                                "to the CSV)")
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        profile = read_profile(args.profile)
    except PlotError as e:
        print(f"profile_report.py: error: {e}", file=sys.stderr)
        return 2
    out = args.out or default_out(args.profile)
    os.makedirs(out, exist_ok=True)
    for written in save_figures(build_figures(profile), out):
        print(written)
    report = os.path.join(out, "report.md")
    with open(report, "w") as f:
        f.write(report_markdown(profile) + "\n")
    print(report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
