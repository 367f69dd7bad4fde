#!/usr/bin/env python3
"""A reference external vehicle for uavwarp's feed (docs/feed.md), standard library only.

It connects to a run started with --feed HOST:PORT and says hello. Then, as a UAV of the mission
does, it asks the GCS for its route and the ABS for a take-off slot, flies the route once cleared,
and asks for a landing slot at its end; or, with --script FILE, it flies that route from where
the script starts, without GCS or ABS. It sends its state several times a wall second, watches
the sensor reports and radio messages it is given, flies to the most attractive target it knows
of (value over distance, as the paper's UAVs choose) or the one a team leader awards it, and, with
--share, broadcasts the targets it finds as the sharing strategy's "found" messages. It stops at
the run's "end" line, or after --duration wall seconds (then it says bye), and can write what it
saw to --summary FILE (JSON).

    tools/feed_vehicle.py --connect 127.0.0.1:7600 --id scout-1 --share

A script (JSON): {"start": [x, y], "altitude": 4000, "speed": 150,
                  "waypoints": [[x, y], ...], "loop": true, "follow": true}
"""

import argparse
import json
import math
import select
import socket
import sys
import time


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--connect", required=True, metavar="HOST:PORT", help="the run's --feed address")
    p.add_argument("--id", default="feed-vehicle", help="the name it gives in its hello")
    p.add_argument("--script", metavar="FILE", help="a route to fly (JSON, see above)")
    p.add_argument("--factor", type=float, default=1.0,
                   help="the run's --realtime factor (virtual seconds per wall second)")
    p.add_argument("--rate", type=float, default=10.0, help="states sent per wall second")
    p.add_argument("--speed", type=float, default=None, help="ft/s (default: the script's, or 150)")
    p.add_argument("--share", action="store_true",
                   help="broadcast the targets it finds (the sharing strategy's 'found')")
    p.add_argument("--no-follow", action="store_true",
                   help="keep to the route: do not fly to the targets it knows of")
    p.add_argument("--duration", type=float, default=None,
                   help="say bye after this many wall seconds (default: fly until the run ends)")
    p.add_argument("--wait", type=float, default=10.0,
                   help="how long to keep trying to connect (wall seconds)")
    p.add_argument("--summary", metavar="FILE", help="write what it saw as JSON at the end")
    a = p.parse_args(argv)
    host, _, port = a.connect.rpartition(":")
    if not host or not port.isdigit():
        p.error("--connect: expected HOST:PORT, got %r" % a.connect)
    a.host, a.port = host, int(port)
    return a


class Vehicle:
    def __init__(self, args):
        self.args = args
        self.script = {}
        if args.script:
            with open(args.script) as f:
                self.script = json.load(f)
        self.speed = args.speed or float(self.script.get("speed", 150.0))
        self.altitude = float(self.script.get("altitude", 4000.0))
        self.follow = bool(self.script.get("follow", True)) and not args.no_follow
        self.pos = None  # set at welcome (the base) or from the script's start
        self.heading = 0.0
        self.waypoints = [tuple(w) for w in self.script.get("waypoints", [])]
        self.loop = bool(self.script.get("loop", True))
        self.leg = 0
        self.welcome = None
        self.targets = {}  # id -> {"x", "y", "value"}
        self.announced = set()
        # await_route, await_takeoff, mission, holding (waiting to land), landed
        self.phase = "mission" if self.script else "await_route"
        self.route = []
        self.awarded = None  # a target a team leader gave it: (id, x, y)
        self.summary = {"id": args.id, "vehicle": None, "uav": None, "reports": 0, "radio": {},
                        "radio_from": [], "uavs_seen": [], "targets_seen": [], "found_sent": 0,
                        "states_sent": 0, "route_points": 0, "clearances": [], "errors": [],
                        "end": None}
        self.sock = None
        self.buf = b""

    # ---- the connection ----
    def connect(self):
        deadline = time.monotonic() + self.args.wait
        while True:
            try:
                self.sock = socket.create_connection((self.args.host, self.args.port), timeout=2)
                self.sock.setblocking(False)
                return
            except OSError as e:
                if time.monotonic() > deadline:
                    sys.exit("feed_vehicle: cannot connect to %s:%d: %s"
                             % (self.args.host, self.args.port, e))
                time.sleep(0.05)

    def send(self, msg):
        data = (json.dumps(msg) + "\n").encode()
        self.sock.setblocking(True)
        try:
            self.sock.sendall(data)
        finally:
            self.sock.setblocking(False)

    def lines(self):
        """Every whole line waiting, decoded; None once the server has closed."""
        try:
            chunk = self.sock.recv(65536)
        except BlockingIOError:
            return []
        except OSError:
            return None
        if not chunk:
            return None
        self.buf += chunk
        *whole, self.buf = self.buf.split(b"\n")
        return [json.loads(x) for x in whole if x.strip()]

    # ---- what it is told ----
    def on_message(self, m):
        t = m.get("type")
        if t == "welcome":
            self.welcome = m
            self.summary["vehicle"], self.summary["uav"] = m["vehicle"], m["uav"]
            if self.pos is None:
                start = self.script.get("start", m["base"])
                self.pos = [float(start[0]), float(start[1]), self.altitude]
            if self.phase == "await_route":
                self.send({"type": "request", "what": "route"})
            elif not self.waypoints:  # a script without waypoints: round the area's middle
                w, h = m["area"][0], m["area"][1]
                self.waypoints = [(w * 0.5, h * 0.35), (w * 0.35, h * 0.5), (w * 0.5, h * 0.65),
                                  (w * 0.65, h * 0.5)]
        elif t == "route":
            self.route[m["offset"]:m["offset"] + len(m["waypoints"])] = [
                tuple(w) for w in m["waypoints"]]
            if self.phase == "await_route" and len(self.route) >= m["total"]:
                self.summary["route_points"] = len(self.route)
                self.waypoints, self.loop, self.leg = list(self.route), False, 0
                self.phase = "await_takeoff"
                self.send({"type": "request", "what": "takeoff"})
        elif t == "clearance":
            self.summary["clearances"].append(m["what"])
            if m["what"] == "takeoff" and self.phase == "await_takeoff":
                self.phase = "mission"
            elif m["what"] == "landing" and self.phase == "holding":
                self.phase = "landed"
                self.pos[2] = 0.0
        elif t == "report":
            self.summary["reports"] += 1
            found = []
            for c in m["contacts"]:
                if c["kind"] == "uav" and c["id"] != self.summary["uav"]:
                    if c["id"] not in self.summary["uavs_seen"]:
                        self.summary["uavs_seen"].append(c["id"])
                elif c["kind"] == "target":
                    self.targets[c["id"]] = {"x": c["pos"][0], "y": c["pos"][1],
                                             "value": c["value"]}
                    if c["id"] not in self.summary["targets_seen"]:
                        self.summary["targets_seen"].append(c["id"])
                    if c["value"] > 0 and c["id"] not in self.announced:
                        found.append(c)
            if self.args.share and found:
                items = []
                for c in found[:8]:
                    self.announced.add(c["id"])
                    d = math.hypot(c["pos"][0] - self.pos[0], c["pos"][1] - self.pos[1])
                    items.append({"id": c["id"], "x": c["pos"][0], "y": c["pos"][1],
                                  "vx": c["vel"][0], "vy": c["vel"][1], "value": c["value"],
                                  "cost": d})
                self.send({"type": "radio", "kind": "found", "items": items})
                self.summary["found_sent"] += 1
        elif t == "radio":
            kind = m.get("kind", "?")
            self.summary["radio"][kind] = self.summary["radio"].get(kind, 0) + 1
            if m.get("from") not in self.summary["radio_from"]:
                self.summary["radio_from"].append(m.get("from"))
            if kind == "award" and m.get("dest") == self.summary["uav"] and m.get("items"):
                it = m["items"][0]
                self.awarded = (it["id"], it["x"], it["y"])  # the contract: fly there
            if kind in ("found", "report", "award"):
                for it in m.get("items", []):
                    self.targets.setdefault(it["id"], {"x": it["x"], "y": it["y"],
                                                       "value": it["value"]})
        elif t == "error":
            self.summary["errors"].append(m.get("message"))
        elif t == "end":
            self.summary["end"] = m.get("status")

    # ---- flying ----
    def goal(self):
        if self.phase != "mission":
            return None  # on the ground, or holding over the base for its landing slot
        if self.awarded is not None:
            t = self.targets.get(self.awarded[0])
            if t is None or t["value"] > 0:
                return self.awarded[1], self.awarded[2]
            self.awarded = None  # consumed: the contract is done
        if self.follow and self.targets:
            best, score = None, 0.0
            for t in self.targets.values():
                d = max(1.0, math.hypot(t["x"] - self.pos[0], t["y"] - self.pos[1]))
                if t["value"] > 0 and t["value"] / d > score:
                    best, score = t, t["value"] / d
            if best is not None:
                return best["x"], best["y"]
        if self.leg >= len(self.waypoints):
            if not self.script:  # the GCS route flown: back at the base, ask to land
                self.phase = "holding"
                self.send({"type": "request", "what": "landing"})
                return None
            if not self.loop or not self.waypoints:
                return None
            self.leg = 0
        return self.waypoints[self.leg]

    def move(self, virtual_seconds):
        g = self.goal()
        if g is None:
            return 0.0, 0.0
        dx, dy = g[0] - self.pos[0], g[1] - self.pos[1]
        d = math.hypot(dx, dy)
        step = self.speed * virtual_seconds
        if d <= step:
            self.pos[0], self.pos[1] = g[0], g[1]
            if not (self.follow and self.targets) or g in self.waypoints:
                self.leg += 1
        else:
            self.pos[0] += dx / d * step
            self.pos[1] += dy / d * step
        if d > 0:
            self.heading = math.atan2(dy, dx)
        area = self.welcome["area"]
        self.pos[0] = min(max(self.pos[0], 0.0), area[0])
        self.pos[1] = min(max(self.pos[1], 0.0), area[1])
        return self.speed * math.cos(self.heading), self.speed * math.sin(self.heading)

    def run(self):
        self.connect()
        self.send({"type": "hello", "v": 1, "id": self.args.id, "kind": "feed_vehicle.py",
                   "capabilities": ["state", "radio"]})
        start = last = time.monotonic()
        period = 1.0 / self.args.rate
        next_state = start
        while True:
            now = time.monotonic()
            if self.args.duration is not None and now - start > self.args.duration:
                self.send({"type": "bye"})
                self.summary["end"] = self.summary["end"] or "bye"
                break
            if self.welcome is not None and now >= next_state:
                vx, vy = self.move((now - last) * self.args.factor)
                last = now
                mode = {"mission": "mission", "holding": "holding"}.get(self.phase, "landed")
                self.send({"type": "state", "time": (now - start) * self.args.factor,
                           "pos": [round(v, 3) for v in self.pos], "vel": [vx, vy],
                           "heading": self.heading, "mode": mode})
                self.summary["states_sent"] += 1
                next_state = now + period
            select.select([self.sock], [], [], max(0.0, min(period, next_state - now)))
            got = self.lines()
            if got is None:
                break
            for m in got:
                self.on_message(m)
            if self.summary["end"] is not None:
                break
        self.sock.close()
        if self.args.summary:
            with open(self.args.summary, "w") as f:
                json.dump(self.summary, f, indent=2)
        return 0


if __name__ == "__main__":
    sys.exit(Vehicle(parse_args(sys.argv[1:])).run())
