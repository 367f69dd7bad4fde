#!/usr/bin/python3
"""tools/plot_sweep.py and tools/profile_report.py on real output of the uavwarp binary, and
tools/plot_compare.py on a compare.csv written here.

usage: test_plots.py [--uavwarp PATH] [--source DIR] [unittest options]
(defaults: $UAVWARP_BIN or DIR/build/uavwarp, and the repository holding this file)

The figures must exist and be well-formed files, and what they draw must be what the CSVs say:
the checks read the CSVs on their own and compare with the artists of the returned Figures.
"""
import argparse
import collections
import csv
import importlib.util
import math
import os
import subprocess
import sys
import tempfile
import unittest
import xml.etree.ElementTree as ET

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
STRATEGIES = ["self-interested", "team"]
UAV_COUNTS = [4, 8]


def parse_paths():
    p = argparse.ArgumentParser(add_help=False)
    here = os.path.dirname(os.path.abspath(__file__))
    p.add_argument("--source", default=os.path.dirname(os.path.dirname(here)))
    p.add_argument("--uavwarp", default=os.environ.get("UAVWARP_BIN"))
    args, rest = p.parse_known_args()
    args.uavwarp = args.uavwarp or os.path.join(args.source, "build", "uavwarp")
    return args, [sys.argv[0]] + rest


PATHS, UNITTEST_ARGV = parse_paths()
TOOLS = os.path.join(PATHS.source, "tools")


def load_tool(name):
    spec = importlib.util.spec_from_file_location(name, os.path.join(TOOLS, f"{name}.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


plot_sweep = load_tool("plot_sweep")
profile_report = load_tool("profile_report")
plot_compare = load_tool("plot_compare")


def run(cmd, **kw):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300, **kw)


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def write_csv(path, header, rows):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)


def line_by_label(ax, label):
    lines = [ln for ln in ax.get_lines() if ln.get_label() == label]
    assert len(lines) == 1, f"{len(lines)} lines labelled {label!r}: " \
                            f"{[ln.get_label() for ln in ax.get_lines()]}"
    return lines[0]


def by_gid(ax, gid):
    found = [a for a in ax.get_children() if a.get_gid() == gid]
    assert len(found) == 1, f"{len(found)} artists with gid {gid!r}"
    return found[0]


class FigureFiles:
    """Shared checks of what a script printed and wrote (a mixin for TestCases)."""

    def assert_figure_files(self, stdout, expected_names, directory):
        printed = [ln for ln in stdout.splitlines() if ln.strip()]
        expected = [os.path.join(directory, f"{n}.{ext}") for n in expected_names
                    for ext in ("png", "svg")]
        self.assertEqual(sorted(map(os.path.realpath, printed)),
                         sorted(map(os.path.realpath, expected)))
        for path in expected:
            self.assertGreater(os.path.getsize(path), 0, path)
            if path.endswith(".png"):
                with open(path, "rb") as f:
                    self.assertEqual(f.read(8), PNG_SIGNATURE, path)
            else:
                self.assertTrue(ET.parse(path).getroot().tag.endswith("svg"), path)

    def assert_exit_2(self, cmd, *needles):
        r = run(cmd)
        self.assertEqual(r.returncode, 2, r.stderr)
        for needle in needles:
            self.assertIn(needle, r.stderr)


# ---------------------------------------------------------------- sweeps
class SweepPlots(FigureFiles, unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="uavwarp-plots-")
        cls.dir = os.path.join(cls.tmp.name, "sweep")
        toml = os.path.join(cls.tmp.name, "tiny.toml")
        with open(toml, "w") as f:
            f.write(f"""[sweep]
config = "{os.path.join(PATHS.source, 'configs', 'small.toml')}"
seeds = 2
jobs = 2
out = "{cls.dir}"
[grid]
"uav.count" = {UAV_COUNTS}
"uav.strategy" = {STRATEGIES}
[set]
"targets.count_uavs" = true
""".replace("'", '"'))
        r = run([PATHS.uavwarp, "sweep", toml, "--quiet"])
        if r.returncode != 0:
            raise RuntimeError(f"uavwarp sweep failed ({r.returncode}): {r.stderr}")
        cls.csv = os.path.join(cls.dir, "aggregate.csv")

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def assert_series_match_csv(self, ax, rows, metric):
        for strategy in STRATEGIES:
            mine = sorted((r for r in rows if r["uav.strategy"] == strategy),
                          key=lambda r: float(r["uav.count"]))
            x = [float(r["uav.count"]) for r in mine]
            mean = [float(r[f"{metric}_mean"]) for r in mine]
            ci = [float(r[f"{metric}_ci95"]) for r in mine]
            line = line_by_label(ax, strategy)
            self.assertEqual(list(line.get_xdata()), x)
            for got, want in zip(line.get_ydata(), mean, strict=True):
                self.assertAlmostEqual(got, want, places=9)
            band = by_gid(ax, f"ci95:{strategy}").get_paths()[0].vertices
            for xi, m, c in zip(x, mean, ci):
                for edge in (m - c, m + c):
                    at = [math.isclose(vx, xi) and math.isclose(vy, edge, abs_tol=1e-9)
                          for vx, vy in band]
                    self.assertTrue(any(at), f"{strategy}: no band vertex at ({xi}, {edge})")
        self.assertEqual(len(ax.get_lines()), len(STRATEGIES))

    def test_aggregate_has_the_grid(self):
        rows = read_csv(self.csv)
        self.assertEqual(len(rows), len(UAV_COUNTS) * len(STRATEGIES))
        self.assertTrue(all(int(r["n"]) == 2 for r in rows))

    def test_cli_writes_png_and_svg_next_to_the_csv(self):
        r = run([sys.executable, os.path.join(TOOLS, "plot_sweep.py"), self.dir])
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assert_figure_files(r.stdout, ["asc_vs_uav.count"], self.dir)

    def test_asc_lines_and_bands_match_the_csv(self):
        _, figures = plot_sweep.build_figures(self.csv)
        self.assertEqual([name for name, _ in figures], ["asc_vs_uav.count"])
        ax = figures[0][1].axes[0]
        self.assertEqual(ax.get_ylabel(), "Average Service Cost (s)")
        self.assertEqual(ax.get_xlabel(), "Number of UAVs")
        self.assert_series_match_csv(ax, read_csv(self.csv), "asc_seconds")

    def test_other_metric(self):
        _, figures = plot_sweep.build_figures(self.dir, metric="mission_end_seconds")
        self.assertEqual(figures[0][0], "mission_end_vs_uav.count")
        self.assert_series_match_csv(figures[0][1].axes[0], read_csv(self.csv),
                                     "mission_end_seconds")

    def test_extra_grid_key_makes_one_panel_per_value(self):
        path = os.path.join(self.tmp.name, "three_keys", "aggregate.csv")
        os.makedirs(os.path.dirname(path))
        header = ["targets.count", "uav.count", "uav.strategy", "n", "asc_seconds_mean",
                  "asc_seconds_ci95"]
        rows = [[t, u, s, 3, 1000 * t + 10 * u + len(s), u / 10]
                for t in (8, 16) for u in (20, 10) for s in ("sharing", "team")]
        write_csv(path, header, rows)
        _, figures = plot_sweep.build_figures(path)
        axes = [ax for ax in figures[0][1].axes if ax.get_visible()]
        self.assertEqual(len(axes), 2)
        for ax, t in zip(axes, (8, 16)):
            self.assertIn(f"= {t}", ax.get_title())
            for s in ("sharing", "team"):
                line = line_by_label(ax, s)
                self.assertEqual(list(line.get_xdata()), [10.0, 20.0])
                self.assertEqual(list(line.get_ydata()),
                                 [1000 * t + 10 * u + len(s) for u in (10, 20)])

    def test_missing_metric_column_is_exit_2(self):
        self.assert_exit_2([sys.executable, os.path.join(TOOLS, "plot_sweep.py"), self.csv,
                            "--metric", "no_such_metric"], self.csv, "'no_such_metric_mean'")

    def test_missing_x_column_is_exit_2(self):
        self.assert_exit_2([sys.executable, os.path.join(TOOLS, "plot_sweep.py"), self.csv,
                            "--x", "uav.speed"], "'uav.speed'")


# ---------------------------------------------------------------- bench CSVs
BENCH_HEADER = ["load", "mode", "threads", "lps", "chi", "reps", "events_committed",
                "committed_events_per_second", "wall_seconds", "efficiency", "rollbacks",
                "peak_rss_mb", "ratio_vs_sequential", "mem_vs_sequential", "note",
                "rolled_back", "processed", "rollback_causes"]


def bench_row(mode, threads, lps, evps, efficiency, ratio, committed=1000):
    chi = "1" if mode == "optimistic" else ""
    return ["reference", mode, threads, lps, chi, 1, committed, evps, 1.0, efficiency, 5, 50.0,
            ratio, 1.2, "", 7, 1100, "straggler:3;anti:4"]


class BenchPlots(FigureFiles, unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="uavwarp-bench-plots-")
        self.csv = os.path.join(self.tmp.name, "bench.csv")
        self.rows = [bench_row("sequential", 1, 1, 3.0e6, 1.0, 0)]
        for t in (1, 2):
            for k in (8, 32, 128):
                evps = 1e6 * (t + k / 100)
                self.rows.append(bench_row("optimistic", t, k, evps, 0.9 - k / 1000, evps / 3e6))
        self.rows.append(bench_row("optimistic", 2, 512, 0, 0, 0, committed=0))  # failed
        write_csv(self.csv, BENCH_HEADER, self.rows)

    def tearDown(self):
        self.tmp.cleanup()

    def test_cli_writes_figures_next_to_the_csv(self):
        r = run([sys.executable, os.path.join(TOOLS, "plot_sweep.py"), self.csv])
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assert_figure_files(r.stdout, ["bench_reference_vs_lps", "bench_reference_vs_threads"],
                                 self.tmp.name)

    def test_lines_match_the_csv(self):
        _, figures = plot_sweep.build_figures(self.csv)
        figures = dict(figures)
        events, speedup, efficiency = figures["bench_reference_vs_lps"].axes
        self.assertIn("events/s", events.get_ylabel())
        self.assertEqual(events.get_xlabel(), "Logical processes K")
        for t in (1, 2):
            rows = [r for r in self.rows if r[1] == "optimistic" and r[2] == t and r[6] > 0]
            label = f"optimistic, chi=1, T={t}"
            self.assertEqual(list(line_by_label(events, label).get_xdata()), [r[3] for r in rows])
            self.assertEqual([y * plot_sweep.EVENTS_SCALE for y in
                              line_by_label(events, label).get_ydata()], [r[7] for r in rows])
            self.assertEqual(list(line_by_label(speedup, label).get_ydata()), [r[12] for r in rows])
            self.assertEqual(list(line_by_label(efficiency, label).get_ydata()),
                             [r[9] for r in rows])
        self.assertEqual(list(by_gid(events, "sequential").get_ydata()), [3.0, 3.0])
        self.assertEqual(list(by_gid(speedup, "sequential").get_ydata()), [1.0, 1.0])
        threads = figures["bench_reference_vs_threads"].axes[0]
        for k in (8, 32, 128):
            line = line_by_label(threads, f"optimistic, chi=1, K={k}")
            self.assertEqual(list(line.get_xdata()), [1, 2])

    def test_optional_columns_may_be_missing(self):
        keep = ["load", "mode", "threads", "lps", "committed_events_per_second"]
        write_csv(self.csv, keep, [[r[BENCH_HEADER.index(c)] for c in keep] for r in self.rows])
        _, figures = plot_sweep.build_figures(self.csv)
        self.assertEqual(len(dict(figures)["bench_reference_vs_lps"].axes), 1)

    def test_missing_required_column_is_exit_2(self):
        header = [c for c in BENCH_HEADER if c != "lps"]
        write_csv(self.csv, header, [[v for c, v in zip(BENCH_HEADER, r) if c != "lps"]
                                     for r in self.rows])
        self.assert_exit_2([sys.executable, os.path.join(TOOLS, "plot_sweep.py"), self.csv],
                           self.csv, "missing column 'lps'")

    def test_empty_csv_is_exit_2(self):
        write_csv(self.csv, BENCH_HEADER, [])
        self.assert_exit_2([sys.executable, os.path.join(TOOLS, "plot_sweep.py"), self.csv],
                           self.csv, "no data rows")

    def test_missing_file_is_exit_2(self):
        missing = os.path.join(self.tmp.name, "nope.csv")
        self.assert_exit_2([sys.executable, os.path.join(TOOLS, "plot_sweep.py"), missing], missing)


# ---------------------------------------------------------------- uavwarp compare CSVs
COMPARE_HEADER = ["mode", "threads", "lps", "rep", "wall_seconds", "events_committed",
                  "efficiency", "rollbacks", "peak_rss_mb", "fingerprint"]


class ComparePlots(unittest.TestCase):
    """Bars are per-configuration medians; xN is the median of per-round ratios to sequential."""

    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="uavwarp-compare-plots-")
        self.csv = os.path.join(self.tmp.name, "compare.csv")
        self.walls = {("sequential", 1): [4.0, 2.0, 3.0], ("lockstep", 2): [2.0, 2.0, 1.0],
                      ("optimistic", 2): [1.0, 4.0, 1.5], ("lockstep", 8): [3.0, 1.0, 2.0],
                      ("optimistic", 8): [0.5, 1.0, 1.0]}
        rows = [[mode, 1 if mode == "sequential" else 2, k, rep + 1, w, 100, 1.0, 0, 10.0, "ab"]
                for (mode, k), walls in self.walls.items() for rep, w in enumerate(walls)]
        write_csv(self.csv, COMPARE_HEADER, rows)

    def tearDown(self):
        self.tmp.cleanup()

    def test_cli_writes_the_png(self):
        out = os.path.join(self.tmp.name, "fig.png")
        r = run([sys.executable, os.path.join(TOOLS, "plot_compare.py"), self.csv, "--out", out])
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(r.stdout.strip(), out)
        with open(out, "rb") as f:
            self.assertEqual(f.read(8), PNG_SIGNATURE)
        self.assertEqual(sorted(os.listdir(self.tmp.name)), ["compare.csv", "fig.png"])

    def test_bars_and_speedups_match_the_csv(self):
        ax = plot_compare.build_figure(self.csv).axes[0]
        seq = self.walls[("sequential", 1)]
        texts = [t.get_text() for t in ax.texts]
        for (mode, k), walls in self.walls.items():
            self.assertAlmostEqual(by_gid(ax, f"{mode}:{k}").get_height(), sorted(walls)[1])
            if mode != "sequential":
                ratio = sorted(s / w for s, w in zip(seq, walls))[1]
                self.assertIn(f"x{ratio:.2f}", texts)
        self.assertEqual([t.get_text() for t in ax.get_xticklabels()],
                         ["sequential", "K=2", "K=8"])

    def test_missing_column_is_exit_2(self):
        write_csv(self.csv, ["mode", "threads", "lps", "rep"], [["sequential", 1, 1, 1]])
        r = run([sys.executable, os.path.join(TOOLS, "plot_compare.py"), self.csv])
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn(f"{self.csv}: missing column 'wall_seconds'", r.stderr)

    def test_empty_csv_is_exit_2(self):
        write_csv(self.csv, COMPARE_HEADER, [])
        r = run([sys.executable, os.path.join(TOOLS, "plot_compare.py"), self.csv])
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("no data rows", r.stderr)
        self.assertFalse(os.path.exists(os.path.join(self.tmp.name, "compare.png")))


# ---------------------------------------------------------------- --profile CSVs
class ProfileChecks(FigureFiles):
    """Mixed into a TestCase per profile; CONFIG and RUN_ARGS say which run."""
    CONFIG = None
    RUN_ARGS = []

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="uavwarp-profile-")
        cls.csv = os.path.join(cls.tmp.name, "profile.csv")
        r = run([PATHS.uavwarp, "run", os.path.join(PATHS.source, "configs", cls.CONFIG),
                 "--mode", "optimistic", "--threads", "2", *cls.RUN_ARGS, "--profile", cls.csv,
                 "--quiet"])
        if r.returncode != 0:
            raise RuntimeError(f"uavwarp run failed ({r.returncode}): {r.stderr}")
        cls.rows = read_csv(cls.csv)
        cls.lp_rows = [r for r in cls.rows if r["kind"] == "lp"]
        # One CLI run (default output directory) and one in-process build serve every test.
        cls.cli = run([sys.executable, os.path.join(TOOLS, "profile_report.py"), cls.csv])
        cls.figures = dict(profile_report.build_figures(profile_report.read_profile(cls.csv)))

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def csv_total(self, column):
        return sum(int(r[column]) for r in self.lp_rows)

    def per_lp(self, column):
        totals = collections.Counter()
        for r in self.lp_rows:
            totals[int(r["id"])] += int(r[column])
        return totals

    def per_round(self, rows):
        """[max wall_s, max gvt, processed, rolled_back] of each round of rows, in round order."""
        rounds = {}
        for r in rows:
            e = rounds.setdefault(int(r["round"]), [0.0, 0.0, 0, 0])
            e[0] = max(e[0], float(r["wall_s"]))
            e[1] = max(e[1], float(r["gvt"]))
            e[2] += int(r["processed"])
            e[3] += int(r["rolled_back"])
        return [rounds[k] for k in sorted(rounds)]

    def assert_rate_line(self, line, rounds, width):
        """The line is rolled_back / processed over bins of `width` seconds of wall time."""
        bins = {}
        for wall, _, processed, rolled_back in rounds:
            b = bins.setdefault(int(wall // width), [0.0, 0, 0])
            b[0] = wall
            b[1] += processed
            b[2] += rolled_back
        self.assertEqual(list(line.get_xdata()), [bins[k][0] for k in sorted(bins)])
        for got, k in zip(line.get_ydata(), sorted(bins), strict=True):
            _, processed, rolled_back = bins[k]
            if processed:
                self.assertAlmostEqual(got, rolled_back / processed)
            else:
                self.assertTrue(math.isnan(got))

    def test_cli_writes_figures_and_report_next_to_the_csv(self):
        self.assertEqual(self.cli.returncode, 0, self.cli.stderr)
        out = os.path.join(self.tmp.name, "profile_report")
        names = [name for name, _, _ in profile_report.FIGURES]
        report = os.path.join(out, "report.md")
        self.assertIn(report, self.cli.stdout.splitlines())
        self.assert_figure_files("\n".join(ln for ln in self.cli.stdout.splitlines()
                                           if ln != report), names, out)
        with open(report) as f:
            text = f.read()
        for name in names:
            self.assertIn(f"({name}.png)", text)
        cells = [[c.strip() for c in line.strip().strip("|").split("|")]
                 for line in text.splitlines() if line.startswith("| ")]
        table = {c[0]: c[1] for c in cells if len(c) == 2}
        self.assertEqual(int(table["events processed"]), self.csv_total("processed"))
        self.assertEqual(int(table["events committed"]), self.csv_total("committed"))
        self.assertEqual(int(table["events rolled back"]), self.csv_total("rolled_back"))
        self.assertEqual(int(table["rollbacks"]), self.csv_total("rollbacks"))
        self.assertEqual(int(table["rounds"]), len({r["round"] for r in self.lp_rows}))
        self.assertAlmostEqual(float(table["efficiency (committed / processed)"]),
                               self.csv_total("committed") / self.csv_total("processed"), places=4)
        worst = [c for c in cells if len(c) == 5 and c[0].isdigit()]
        rollbacks = self.per_lp("rollbacks")
        self.assertEqual([int(c[1]) for c in worst],
                         sorted(rollbacks.values(), reverse=True)[:profile_report.WORST_LPS])
        for c in worst:
            self.assertEqual(int(c[1]), rollbacks[int(c[0])])

    def test_per_lp_bars_are_the_csv_sums(self):
        rollbacks, rolled_back = self.figures["lp_rollbacks"].axes
        for ax, column in ((rollbacks, "rollbacks"), (rolled_back, "rolled_back")):
            bars = {round(p.get_x() + p.get_width() / 2): p.get_height() for p in ax.patches}
            self.assertEqual(bars, dict(self.per_lp(column)))

    def test_rate_lines_match_the_csv(self):
        by_wall = self.figures["rollback_rate"].axes[0]
        rounds = self.per_round(self.lp_rows)
        width = max(r[0] for r in rounds) / profile_report.MAX_POINTS
        self.assert_rate_line(by_gid(by_wall, "rate:wall:all LPs"), rounds, width)
        workers = sorted({int(r["id"]) for r in self.rows if r["kind"] == "worker"})
        self.assertEqual(len(workers), 2)
        for w in workers:
            mine = [r for r in self.rows if r["kind"] == "worker" and int(r["id"]) == w]
            self.assert_rate_line(by_gid(by_wall, f"rate:wall:worker {w}"), self.per_round(mine),
                                  width)

    def test_gvt_and_efficiency_lines_match_the_csv(self):
        finite = [r for r in self.per_round(self.lp_rows) if math.isfinite(r[1])]
        gvt = by_gid(self.figures["gvt_progress"].axes[0], "gvt")
        self.assertEqual(list(gvt.get_xdata()), [r[0] for r in finite])
        self.assertEqual(list(gvt.get_ydata()), [r[1] for r in finite])
        cumulative = by_gid(self.figures["efficiency"].axes[0], "efficiency:cumulative")
        self.assertAlmostEqual(cumulative.get_ydata()[-1],
                               self.csv_total("committed") / self.csv_total("processed"))


class PholdProfile(ProfileChecks, unittest.TestCase):
    """PHOLD on 2 workers rolls back a third of its work: every figure has something to show."""
    CONFIG = "phold.toml"
    RUN_ARGS = ["--lps", "8", "--set", "run.end_time=20"]

    def test_profile_has_rollbacks_to_show(self):
        self.assertGreater(len({r["round"] for r in self.lp_rows}), 5)
        self.assertGreater(self.csv_total("rollbacks"), 0)

    def test_missing_column_is_exit_2(self):
        path = os.path.join(self.tmp.name, "broken.csv")
        header = [c for c in self.rows[0] if c != "rolled_back"]
        write_csv(path, header, [[r[c] for c in header] for r in self.rows[:20]])
        self.assert_exit_2([sys.executable, os.path.join(TOOLS, "profile_report.py"), path],
                           path, "missing column 'rolled_back'")

    def test_header_only_is_exit_2(self):
        path = os.path.join(self.tmp.name, "empty.csv")
        write_csv(path, list(self.rows[0]), [])
        self.assert_exit_2([sys.executable, os.path.join(TOOLS, "profile_report.py"), path],
                           path, "no data rows")


class UavProfile(ProfileChecks, unittest.TestCase):
    """The UAV model drains every event, so its last round reports GVT = inf."""
    CONFIG = "small.toml"
    RUN_ARGS = ["--lps", "4"]

    def test_profile_ends_with_infinite_gvt(self):
        last = self.lp_rows[-1]["round"]
        self.assertEqual({r["gvt"] for r in self.lp_rows if r["round"] == last}, {"inf"})
        self.assertTrue(all(math.isfinite(float(r["gvt"])) for r in self.lp_rows
                            if r["round"] != last))


if __name__ == "__main__":
    unittest.main(argv=UNITTEST_ARGV)
