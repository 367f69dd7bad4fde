#include "uav/scenario/scenario.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "uav/scenario/routes.hpp"
#include "uavwarp/config.hpp"
#include "uavwarp/rng.hpp"

namespace uavwarp::uav {
namespace {

// Setup-time random streams (the run seed keys them; per-actor streams are separate).
enum Stream : std::uint64_t {
  kTargetStream = 0x7a11,
  kTowerStream = 0x70e3,
  kAircraftStream = 0xa1c7
};

constexpr double kBaseKeepout = 20'000.0;  // no tower this close to an air base

std::vector<Vec2> make_bases(const Params& p) {
  if (p.abs.bases_x * p.abs.bases_y == 1) return {p.abs.position};
  std::vector<Vec2> bases;
  const CellGrid g(p.area.mission, p.abs.bases_x, p.abs.bases_y);
  for (std::uint32_t c = 0; c < g.count(); ++c) bases.push_back(g.rect(c).center());
  return bases;
}

std::uint32_t nearest(const std::vector<Vec2>& points, const Vec2& q) {
  std::uint32_t best = 0;
  for (std::uint32_t i = 1; i < points.size(); ++i)
    if (dist2d(points[i], q) < dist2d(points[best], q)) best = i;
  return best;
}

std::vector<TowerSpec> make_towers(const Params& p, const std::vector<Vec2>& bases,
                                   std::uint64_t seed) {
  const ObstacleParams& o = p.obstacles;
  Rng rng(seed, kTowerStream);
  std::vector<TowerSpec> towers;
  const Rect& m = p.area.mission;
  for (std::uint32_t i = 0; i < o.towers; ++i) {
    TowerSpec t;
    for (int tries = 0; tries < 1000; ++tries) {
      t.pos = {rng.uniform(m.x0, m.x1), rng.uniform(m.y0, m.y1)};
      if (dist2d(bases[nearest(bases, t.pos)], t.pos) > kBaseKeepout) break;
    }
    t.radius = rng.uniform(o.tower_radius_min, o.tower_radius_max);
    t.height = rng.uniform(o.tower_height_min, o.tower_height_max);
    towers.push_back(t);
  }
  for (std::size_t i = 0; i + 3 < o.tower_list.size(); i += 4)
    towers.push_back(
        {{o.tower_list[i], o.tower_list[i + 1]}, o.tower_list[i + 2], o.tower_list[i + 3]});
  return towers;
}

bool clear_of_towers(const Vec2& q, const std::vector<TowerSpec>& towers, double clearance) {
  return std::all_of(towers.begin(), towers.end(),
                     [&](const TowerSpec& t) { return dist2d(t.pos, q) > t.radius + clearance; });
}

std::vector<TargetSpec> make_targets(const Params& p, const std::vector<TowerSpec>& towers,
                                     std::uint64_t seed) {
  const TargetParams& tp = p.targets;
  Rng rng(seed, kTargetStream);
  std::vector<TargetSpec> out;
  const Rect& m = p.area.mission;
  for (std::uint32_t j = 0; j < tp.count; ++j) {
    TargetSpec t;
    // Evenly interleaved, so any prefix of the targets has the configured mobile share.
    t.mobile = std::floor((j + 1) * tp.mobile_fraction) > std::floor(j * tp.mobile_fraction);
    if (!tp.positions.empty()) {
      t.pos = tp.positions[j];
    } else {
      // A normal distribution truncated to the mission area and kept clear of towers (a UAV
      // could not orbit a target inside a tower's keep-out ring).
      for (int tries = 0; tries < 1000; ++tries) {
        t.pos = {rng.normal(tp.mean.x, tp.sigma.x), rng.normal(tp.mean.y, tp.sigma.y)};
        if (m.contains(t.pos) && clear_of_towers(t.pos, towers, tp.tower_clearance)) break;
      }
      t.pos = m.clamp(t.pos);
    }
    t.heading = rng.uniform(-std::numbers::pi, std::numbers::pi);
    out.push_back(t);
  }
  return out;
}

Vec2 edge_point(Rng& rng, const Rect& a, int edge) {
  switch (edge) {
    case 0:
      return {a.x0, rng.uniform(a.y0, a.y1)};
    case 1:
      return {a.x1, rng.uniform(a.y0, a.y1)};
    case 2:
      return {rng.uniform(a.x0, a.x1), a.y0};
    default:
      return {rng.uniform(a.x0, a.x1), a.y1};
  }
}

std::vector<AircraftSpec> make_aircraft(const Params& p, std::uint64_t seed) {
  const ObstacleParams& o = p.obstacles;
  Rng rng(seed, kAircraftStream);
  const Rect area = p.simulation_area();
  std::vector<AircraftSpec> out;
  for (std::uint32_t i = 0; i < o.aircraft; ++i) {
    AircraftSpec a;
    if (o.aircraft_path == AircraftPath::straight) {
      const int edge = static_cast<int>(rng.below(4));
      a.path[0] = edge_point(rng, area, edge);
      a.path[1] = edge_point(rng, area, edge ^ 1);  // the opposite edge
      a.points = 2;
    } else {
      a.points = kMaxAircraftPath;
      for (auto& q : a.path) q = {rng.uniform(area.x0, area.x1), rng.uniform(area.y0, area.y1)};
    }
    // Start somewhere along the first leg, already flying.
    const double f = rng.uniform();
    const Vec2 from = a.path[0], to = a.path[1];
    a.start = {from.x + f * (to.x - from.x), from.y + f * (to.y - from.y),
               rng.uniform(o.aircraft_altitude_min, o.aircraft_altitude_max)};
    a.next = 1;
    a.heading = std::atan2(to.y - from.y, to.x - from.x);
    out.push_back(a);
  }
  return out;
}

}  // namespace

bool Scenario::too_close_to_tower(const Vec2& q) const {
  bool close = false;
  tower_index.for_each_near(q, [&](std::uint32_t i) {
    close = close || dist2d(towers[i].pos, q) <= towers[i].radius + p.targets.tower_clearance;
  });
  return close;
}

double Scenario::turn_rate() const {
  return p.uav.turn_rate_deg * std::numbers::pi / 180.0;
}

double Scenario::arrival_radius() const {
  return std::max(p.uav.arrival_radius, 2.2 * p.uav.speed / turn_rate());
}

Scenario make_scenario(const Params& p, std::uint64_t seed, const std::string& origin) {
  Scenario s;
  s.p = p;
  s.seed = seed;
  s.bases = make_bases(p);
  s.towers = make_towers(p, s.bases, seed);
  s.targets = make_targets(p, s.towers, seed);
  s.aircraft = make_aircraft(p, seed);
  std::vector<Vec2> tower_points;
  for (const TowerSpec& t : s.towers) {
    tower_points.push_back(t.pos);
    s.tower_reach = std::max(s.tower_reach, t.radius + p.targets.tower_clearance);
  }
  s.tower_index.build(tower_points, s.tower_reach);
  const auto sweeps = sweep_routes(p.area.mission, p.gcs.route, p.gcs.lane_spacing, p.uav.count);
  for (std::uint32_t i = 0; i < p.uav.count; ++i) {
    std::vector<Vec2> r = sweeps[i];
    Vec2 mid{0.0, 0.0};
    for (const Vec2& q : r) mid = {mid.x + q.x / r.size(), mid.y + q.y / r.size()};
    const std::uint32_t base = nearest(s.bases, mid);
    r.push_back(s.bases[base]);
    if (r.size() > kMaxRoute)
      throw ConfigError(origin + ": the route of UAV " + std::to_string(i) + " has " +
                        std::to_string(r.size()) + " waypoints, more than the " +
                        std::to_string(kMaxRoute) +
                        " a UAV can hold: use more UAVs, a wider gcs.lane_spacing or "
                        "gcs.route = \"segments\"");
    s.routes.push_back(std::move(r));
    s.uav_base.push_back(base);
  }
  // External vehicles get routes of their own, the mission area shared among them, ending at the
  // first base: the scenario's UAVs keep theirs whether or not any vehicle connects.
  if (p.feed.vehicles > 0)
    for (std::vector<Vec2> r :
         sweep_routes(p.area.mission, p.gcs.route, p.gcs.lane_spacing, p.feed.vehicles)) {
      r.push_back(s.bases[0]);
      if (r.size() > 0xFFFF)
        throw ConfigError(origin + ": an external vehicle's route has " + std::to_string(r.size()) +
                          " waypoints, more than a route message can number: use a wider "
                          "gcs.lane_spacing or more feed.vehicles");
      s.external_routes.push_back(std::move(r));
    }
  const Rect area = p.simulation_area();
  s.sensor_grid = CellGrid(area, p.sensor.cells_x, p.sensor.cells_y);
  s.broker_grid = CellGrid(area, p.broker.cells_x, p.broker.cells_y);
  s.layout = Layout{p.uav.count,
                    static_cast<std::uint32_t>(s.targets.size()),
                    static_cast<std::uint32_t>(s.towers.size()),
                    static_cast<std::uint32_t>(s.aircraft.size()),
                    s.sensor_grid.count(),
                    s.broker_grid.count(),
                    p.feed.vehicles};
  return s;
}

}  // namespace uavwarp::uav
