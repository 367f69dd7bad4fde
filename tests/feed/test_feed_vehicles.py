#!/usr/bin/python3
"""External vehicles over the feed, end to end: a run of configs/feed.toml paced at 20x real time,
two reference vehicles (tools/feed_vehicle.py) flying in it, and replays of its recording.

usage: test_feed_vehicles.py [--uavwarp PATH] [--source DIR] [unittest options]
(defaults: $UAVWARP_BIN or DIR/build/uavwarp, and the repository holding this file)

One live run serves every test: it is the slow part (10 s of wall time) and the only one that
cannot be repeated exactly, since what the vehicles send depends on the wall clock. The replays
are what must be exact: the recording alone has to give the live run's results in every mode.
"""
import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
import tomllib
import threading
import unittest
import urllib.request


def parse_paths():
    p = argparse.ArgumentParser(add_help=False)
    here = os.path.dirname(os.path.abspath(__file__))
    p.add_argument("--source", default=os.path.dirname(os.path.dirname(here)))
    p.add_argument("--uavwarp", default=os.environ.get("UAVWARP_BIN"))
    args, rest = p.parse_known_args()
    args.uavwarp = args.uavwarp or os.path.join(args.source, "build", "uavwarp")
    return args, [sys.argv[0]] + rest


PATHS, UNITTEST_ARGV = parse_paths()
CONFIG = os.path.join(PATHS.source, "configs", "feed.toml")
VEHICLE = os.path.join(PATHS.source, "tools", "feed_vehicle.py")
with open(CONFIG, "rb") as f:
    SCENARIO = tomllib.load(f)
# The scenario's own UAVs take indices 0..count-1; the vehicles' come after them.
VIRTUAL_UAVS = SCENARIO["uav"]["count"]
SLOTS = SCENARIO["feed"]["vehicles"]

FACTOR = 20  # virtual seconds per wall second: feed.toml's 200 s mission in 10 s
LISTEN_TIMEOUT = 20  # wall seconds for uavwarp to open its port (a sanitizer build starts slower)
RUN_TIMEOUT = 120  # wall seconds for the paced run and its vehicles, all together
REPLAY_TIMEOUT = 120
# Only scout-1 shares what it finds, so that hearing it is the vehicles' part in the strategy.
VEHICLES = [("scout-1", True), ("scout-2", False)]
# The results a replay must reproduce byte for byte (summary.json and stats.json hold the mode
# and timings, so they differ; stats.json's fingerprint is compared on its own).
SAME_BYTES = ["metrics.json", "targets.csv", "uavs.csv", "utility.csv", "collisions.csv",
              "trajectory.bin"]
LISTENING = re.compile(r"uavwarp: feed: listening on 127\.0\.0\.1:(\d+) for (\d+) vehicle\(s\)")
SERVING = re.compile(r"uavwarp: live view at http://127\.0\.0\.1:(\d+)/")


def wait_for_line(proc, pattern, what):
    """The first match of pattern in proc's output, or None if it exits or LISTEN_TIMEOUT passes."""
    deadline = time.monotonic() + LISTEN_TIMEOUT
    while time.monotonic() < deadline:
        m = pattern.search(proc.output())
        if m or proc.popen.poll() is not None:
            return m
        time.sleep(0.05)
    return None


def poll_live(port, until):
    """Every /api/live report of the run serving on port, twice a second, until `until` (a
    Popen) exits or the server goes."""
    reports = []
    while until.poll() is None:
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/live", timeout=5) as r:
                reports.append(json.load(r))
        except OSError:
            break  # the run ended and took its server with it
        time.sleep(0.5)
    return reports


def read_json(path):
    with open(path) as f:
        return json.load(f)


class Process:
    """A child whose output goes to a file: a pipe nobody reads while waiting on another child
    could fill and stall it, and the file is there to quote when something fails."""

    def __init__(self, name, cmd, directory):
        self.name = name
        self.cmd = cmd
        self.log = os.path.join(directory, f"{name}.log")
        with open(self.log, "w") as out:
            self.popen = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=out,
                                          stderr=subprocess.STDOUT)

    def output(self):
        with open(self.log, errors="replace") as f:
            return f.read()

    def kill(self):
        if self.popen.poll() is None:
            self.popen.kill()
            self.popen.wait()

    def describe(self):
        rc = self.popen.poll()
        state = "still running" if rc is None else f"exit code {rc}"
        return f"--- {self.name} ({state}): {' '.join(self.cmd)}\n{self.output()}"


class LiveRun:
    """uavwarp and its vehicles; any failure kills them all and quotes everything they said."""

    def __init__(self, directory):
        self.directory = directory
        self.processes = []

    def start(self, name, cmd):
        p = Process(name, cmd, self.directory)
        self.processes.append(p)
        return p

    def fail(self, why):
        self.kill_all()
        raise RuntimeError(why + "\n" + "\n".join(p.describe() for p in self.processes))

    def kill_all(self):
        for p in self.processes:
            p.kill()

    def wait_for_port(self, sim):
        deadline = time.monotonic() + LISTEN_TIMEOUT
        while time.monotonic() < deadline:
            m = LISTENING.search(sim.output())
            if m:
                if int(m.group(2)) != SLOTS:
                    self.fail(f"uavwarp listens for {m.group(2)} vehicles, feed.toml says {SLOTS}")
                return int(m.group(1))
            if sim.popen.poll() is not None:
                self.fail("uavwarp exited before it listened for vehicles")
            time.sleep(0.05)
        self.fail(f"uavwarp did not say it was listening within {LISTEN_TIMEOUT} s")

    def wait_all(self):
        deadline = time.monotonic() + RUN_TIMEOUT
        for p in self.processes:
            try:
                p.popen.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                self.fail(f"{p.name} did not finish within {RUN_TIMEOUT} s")


class FeedVehicles(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="uavwarp-feed-")
        cls.addClassCleanup(cls.tmp.cleanup)
        cls.live = os.path.join(cls.tmp.name, "live")
        run = LiveRun(cls.tmp.name)
        # Class cleanups run last first: nothing is left running when the directory goes.
        cls.addClassCleanup(run.kill_all)
        sim = run.start("uavwarp", [PATHS.uavwarp, "run", CONFIG, "--realtime", str(FACTOR),
                                    "--feed", "127.0.0.1:0", "--serve", "0", "--out", cls.live,
                                    "--quiet"])
        # Port 0: the system picks a free port, so parallel tests never collide on one.
        port = run.wait_for_port(sim)
        serving = wait_for_line(sim, SERVING, "the live view")
        if serving is None:
            run.fail("uavwarp did not say where its live view is")
        cls.reports = []
        watcher = threading.Thread(
            target=lambda: cls.reports.extend(poll_live(int(serving.group(1)), sim.popen)))
        watcher.start()
        cls.summaries = {}
        for name, share in VEHICLES:
            cls.summaries[name] = os.path.join(cls.tmp.name, f"{name}.json")
            run.start(name, [sys.executable, VEHICLE, "--connect", f"127.0.0.1:{port}",
                             "--factor", str(FACTOR), "--id", name, *(["--share"] if share else []),
                             "--summary", cls.summaries[name]])
        run.wait_all()
        watcher.join()
        cls.processes = {p.name: p for p in run.processes}
        # Without the run's outputs no test could say anything useful.
        if sim.popen.returncode != 0:
            run.fail("uavwarp failed")

    def summary(self, name):
        p = self.processes[name]
        self.assertEqual(p.popen.returncode, 0, p.describe())
        return read_json(self.summaries[name])

    def metrics(self):
        return read_json(os.path.join(self.live, "metrics.json"))["external_vehicles"]

    def test_processes_exit_cleanly(self):
        for p in self.processes.values():
            with self.subTest(p.name):
                self.assertEqual(p.popen.returncode, 0, p.describe())

    def test_vehicles_fly_until_the_end(self):
        for name, _ in VEHICLES:
            with self.subTest(name):
                s = self.summary(name)
                self.assertEqual(s["end"], "complete", s)
                self.assertEqual(s["errors"], [])
                self.assertGreater(s["states_sent"], 0, s)
                self.assertGreater(s["reports"], 0, s)
                self.assertGreaterEqual(s["uav"], VIRTUAL_UAVS, s)

    def test_vehicles_see_and_hear_the_virtual_uavs(self):
        # The Sensor Simulator reports the scenario's UAVs to a vehicle's radar, and the broker
        # delivers their sharing messages ("found", "resolve") to it.
        for name, _ in VEHICLES:
            with self.subTest(name):
                s = self.summary(name)
                self.assertTrue(any(u < VIRTUAL_UAVS for u in s["uavs_seen"]), s)
                self.assertGreater(sum(s["radio"].values()), 0, s)
                self.assertTrue(any(u is not None and u < VIRTUAL_UAVS for u in s["radio_from"]),
                                s)

    def test_vehicles_get_a_route_and_a_takeoff_slot(self):
        # Each asked the GCS for its route and the ABS for a take-off slot, as a UAV does, and
        # flew only once cleared.
        for name, _ in VEHICLES:
            with self.subTest(name):
                s = self.summary(name)
                self.assertGreater(s["route_points"], 1, s)
                self.assertIn("takeoff", s["clearances"], s)

    def test_the_live_view_shows_the_vehicles_as_committed(self):
        # --serve: reports while the run went on, GVT moving, the vehicles on the map once they
        # had said where they are, and the lag of a paced run.
        # (Before the first report the kernel's figures are null.)
        running = [r for r in self.reports if r["status"] == "running" and r["kernel"]]
        self.assertGreaterEqual(len(running), 5, [r["status"] for r in self.reports])
        gvts = [r["kernel"]["gvt"] for r in running]
        self.assertEqual(gvts, sorted(gvts))
        self.assertGreater(gvts[-1], gvts[0])
        last = running[-1]
        self.assertEqual(len(last["model"]["uavs"]), VIRTUAL_UAVS)
        self.assertEqual(sorted(e[4] for e in last["model"]["externals"]), list(range(SLOTS)))
        self.assertEqual(last["kernel"]["realtime"], FACTOR)
        self.assertIn("lag", last["kernel"])
        # The history holds every report so far, this one last (a poll can see a report twice).
        distinct = {r["kernel"]["wall_seconds"] for r in running}
        self.assertGreaterEqual(len(last["history"]), len(distinct))
        self.assertEqual(last["history"][-1][1], last["kernel"]["gvt"])
        lengths = [len(r["history"]) for r in running]
        self.assertEqual(lengths, sorted(lengths))

    def test_only_the_sharing_vehicle_broadcasts(self):
        self.assertGreater(self.summary("scout-1")["found_sent"], 0)
        self.assertEqual(self.summary("scout-2")["found_sent"], 0)

    def test_metrics_count_the_vehicles(self):
        m = self.metrics()
        self.assertEqual(m["slots"], SLOTS, m)
        self.assertEqual(m["connected"], len(VEHICLES), m)
        self.assertEqual(m["lost"], 0, m)
        self.assertGreater(m["states"], 0, m)
        # The virtual UAVs' radar saw the vehicles, and they heard scout-1's "found": the vehicle
        # takes part in the sharing strategy, not just flies past.
        self.assertGreater(m["sightings_by_uavs"], 0, m)
        self.assertGreater(m["radio_heard_by_uavs"], 0, m)

    def test_recording_is_ordered_and_starts_with_hello(self):
        # feed_replay.cpp refuses a recording otherwise; checked here so that a broken one is
        # named as such, not as a replay that fails.
        slot_of = {}
        for name, _ in VEHICLES:
            s = self.summary(name)
            slot_of[s["vehicle"]] = name
        self.assertEqual(sorted(slot_of), list(range(len(VEHICLES))))
        first = {}
        last_t = 0.0
        with open(os.path.join(self.live, "feed.jsonl")) as f:
            lines = f.readlines()
        for n, line in enumerate(lines):
            where = f"feed.jsonl line {n + 1}: {line.rstrip()}"
            rec = json.loads(line)
            self.assertEqual(rec["seq"], n, where)
            self.assertGreaterEqual(rec["t"], last_t, where)
            last_t = rec["t"]
            self.assertIn(rec["vehicle"], slot_of, where)
            first.setdefault(rec["vehicle"], rec["msg"])
        # More than the hellos: the vehicles' states and radio were recorded too.
        self.assertGreater(len(lines), len(VEHICLES))
        for slot, msg in first.items():
            with self.subTest(slot=slot):
                self.assertEqual(msg["type"], "hello", msg)
                self.assertEqual(msg["id"], slot_of[slot], msg)
        self.assertEqual(sorted(first), sorted(slot_of))

    def assert_replay_matches(self, mode):
        out = os.path.join(self.tmp.name, f"replay-{mode}")
        # No --realtime: nothing is waited for, so a replay is as fast as the mode allows.
        r = subprocess.run([PATHS.uavwarp, "run", CONFIG, "--replay-feed",
                            os.path.join(self.live, "feed.jsonl"), "--mode", mode, "--threads", "2",
                            "--out", out, "--quiet"],
                           capture_output=True, text=True, timeout=REPLAY_TIMEOUT)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(read_json(os.path.join(out, "stats.json"))["fingerprint"],
                         read_json(os.path.join(self.live, "stats.json"))["fingerprint"])
        for name in SAME_BYTES:
            with self.subTest(file=name):
                with open(os.path.join(self.live, name), "rb") as a, \
                        open(os.path.join(out, name), "rb") as b:
                    # assertEqual on megabytes of bytes would print them all.
                    self.assertTrue(a.read() == b.read(), f"{name}: the {mode} replay differs")

    def test_replay_sequential(self):
        self.assert_replay_matches("sequential")

    def test_replay_lockstep(self):
        self.assert_replay_matches("lockstep")

    def test_replay_optimistic(self):
        self.assert_replay_matches("optimistic")




class LiveViewOfAnOrdinaryRun(unittest.TestCase):
    """--serve on a run that is not paced: the live view reports as the commit goes, whatever its
    speed. large.toml to 1000 s runs for seconds on any machine (its MNT given: no twin first)."""

    def test_reports_follow_the_commit(self):
        with tempfile.TemporaryDirectory(prefix="uavwarp-live-") as tmp:
            sim = Process("uavwarp", [PATHS.uavwarp, "run",
                                      os.path.join(PATHS.source, "configs", "large.toml"),
                                      "--set", "run.end_time=1000", "--set", "metrics.mnt=1.0",
                                      "--mode", "lockstep", "--threads", "2", "--serve", "0",
                                      "--quiet"], tmp)
            try:
                serving = wait_for_line(sim, SERVING, "the live view")
                self.assertIsNotNone(serving, sim.describe())
                reports = poll_live(int(serving.group(1)), sim.popen)
                self.assertEqual(sim.popen.wait(timeout=RUN_TIMEOUT), 0, sim.describe())
                running = [r for r in reports if r["status"] == "running" and r["kernel"]]
                self.assertGreaterEqual(len(running), 2, sim.describe())
            finally:
                sim.kill()
        self.assertLess(running[0]["kernel"]["gvt"], running[-1]["kernel"]["gvt"])
        self.assertEqual(running[-1]["kernel"]["mode"], "lockstep")
        self.assertEqual(running[-1]["kernel"]["lp_rollbacks"], [])  # nothing rolls back
        self.assertEqual(len(running[-1]["model"]["uavs"]), 2000)


if __name__ == "__main__":
    unittest.main(argv=UNITTEST_ARGV)
