#!/usr/bin/python3
"""The team strategy's grid (figure6_team.toml or figure7_team.toml) against sharing.

usage: plot_team_grid.py TEAM_SWEEP_DIR SHARING_SWEEP_DIR OUT.png [--count-uavs true|false]

TEAM_SWEEP_DIR is what `uavwarp sweep configs/figure6_team.toml` (or figure7_team.toml) wrote;
SHARING_SWEEP_DIR a sweep of sharing over the same UAV counts and seeds, with a
`targets.count_uavs` grid key or none (--count-uavs picks its rows). Left: ASC against the number
of UAVs, sharing and each award rule x commitment (k, the UAVs per target, makes no difference
in these grids: the k = 1 rows are drawn, and the script says if k = 2 or 3 ever differ), with
95% bands. Right: each team variant's ASC over sharing's. Also prints the table behind it.
"""
import argparse
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)


def rows(directory):
    path = os.path.join(directory, "aggregate.csv")
    if not os.path.isfile(path):
        sys.exit(f"plot_team_grid.py: {path}: no such file")
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("team")
    ap.add_argument("sharing")
    ap.add_argument("out")
    ap.add_argument("--count-uavs", default=None, choices=["true", "false"])
    a = ap.parse_args()

    sharing = {}
    for r in rows(a.sharing):
        if a.count_uavs is not None and r.get("targets.count_uavs", a.count_uavs) != a.count_uavs:
            continue
        sharing[int(r["uav.count"])] = (float(r["asc_seconds_mean"]), float(r["asc_seconds_ci95"]))
    team = {}
    for r in rows(a.team):
        v = (r["team.award"], r["team.commitment"], int(r["team.max_uavs_per_target"]))
        team.setdefault(v, {})[int(r["uav.count"])] = (
            float(r["asc_seconds_mean"]),
            float(r["asc_seconds_ci95"]),
        )
    for (award, commitment, k), by_count in sorted(team.items()):
        if k != 1 and by_count != team[(award, commitment, 1)]:
            print(f"note: k = {k} differs from k = 1 for {award}/{commitment}")
    variants = sorted(v for v in team if v[2] == 1)
    counts = sorted(sharing)

    print("UAVs | sharing | " + " | ".join(f"{aw}, {c}" for aw, c, _ in variants))
    for n in counts:
        cells = [f"{sharing[n][0]:.0f} ± {sharing[n][1]:.0f}"]
        for v in variants:
            m, ci = team[v][n]
            cells.append(f"{m:.0f} ± {ci:.0f} ({m / sharing[n][0]:.3f})")
        print(f"{n} | " + " | ".join(cells))

    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 4.5))
    xs = counts
    m = [sharing[n][0] for n in xs]
    c = [sharing[n][1] for n in xs]
    left.plot(xs, m, color="black", marker="o", label="sharing")
    left.fill_between(xs, [x - y for x, y in zip(m, c)], [x + y for x, y in zip(m, c)],
                      color="black", alpha=0.15)
    for v in variants:
        m = [team[v][n][0] for n in xs]
        c = [team[v][n][1] for n in xs]
        label = f"team, award {v[0]}, {v[1]}"
        line, = left.plot(xs, m, marker=".", label=label)
        left.fill_between(xs, [x - y for x, y in zip(m, c)], [x + y for x, y in zip(m, c)],
                          color=line.get_color(), alpha=0.15)
        right.plot(xs, [team[v][n][0] / sharing[n][0] for n in xs], marker=".",
                   color=line.get_color(), label=label)
    right.axhline(1.0, color="black", linewidth=0.8)
    left.set_yscale("log")
    left.set_xlabel("Number of UAVs")
    left.set_ylabel("Average Service Cost (s), mean and 95% band")
    right.set_xlabel("Number of UAVs")
    right.set_ylabel("team ASC / sharing ASC")
    left.legend(fontsize=8)
    right.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(a.out, dpi=90)
    print(a.out)


if __name__ == "__main__":
    main()
