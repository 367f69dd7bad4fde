#include "uav/scenario/params.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>

#include <cmath>
#include <cstdlib>
#include <limits>

#include "uav/common/messages.hpp"

namespace uavwarp::uav {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kBig = 1e9;

Vec2 read_vec2(Config& c, std::string_view key, Vec2 def, double lo, double hi) {
  const auto v = c.get_double_array(key, {def.x, def.y}, 2, lo, hi);
  return {v[0], v[1]};
}

void read_range(Config& c, std::string_view key, double& lo_out, double& hi_out, double lo,
                double hi) {
  const auto v = c.get_double_array(key, {lo_out, hi_out}, 2, lo, hi);
  if (v[0] > v[1])
    throw ConfigError(c.path() + ": key '" + std::string(key) +
                      "': expected [min, max] with min <= max");
  lo_out = v[0];
  hi_out = v[1];
}

void read_cells(Config& c, std::string_view key, std::uint32_t& x, std::uint32_t& y) {
  const auto v = c.get_int_array(key, {x, y}, 2, 1, 256);
  x = static_cast<std::uint32_t>(v[0]);
  y = static_cast<std::uint32_t>(v[1]);
}

template <class E>
E read_enum(Config& c, std::string_view key, std::vector<std::string_view> names, E def) {
  const std::string w = c.get_string(key, names[static_cast<std::size_t>(def)], names);
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == w) return static_cast<E>(i);
  return def;
}

[[noreturn]] void fail(const Config& c, std::string_view key, const std::string& why) {
  throw ConfigError(c.path() + ": key '" + std::string(key) + "': " + why);
}

}  // namespace

const char* to_string(Strategy s) {
  switch (s) {
    case Strategy::self_interested:
      return "self-interested";
    case Strategy::sharing:
      return "sharing";
    case Strategy::team:
      return "team";
  }
  return "?";
}

Params read_params(Config& c) {
  Params p;
  UavParams& u = p.uav;
  u.count = static_cast<std::uint32_t>(c.get_int("uav.count", u.count, 1, 1 << 20));
  u.strategy = read_enum(c, "uav.strategy", {"self-interested", "sharing", "team"}, u.strategy);
  u.time_slice = c.get_double("uav.time_slice", u.time_slice, 0.01, 60.0);
  u.speed = c.get_double("uav.speed", u.speed, 1.0, 10'000.0);
  u.turn_rate_deg = c.get_double("uav.turn_rate", u.turn_rate_deg, 0.1, 180.0);
  u.climb_rate = c.get_double("uav.climb_rate", u.climb_rate, 0.1, 1'000.0);
  u.cruise_altitude = c.get_double("uav.cruise_altitude", u.cruise_altitude, 1.0, kBig);
  u.min_altitude = c.get_double("uav.min_altitude", u.min_altitude, 0.0, kBig);
  u.arrival_radius = c.get_double("uav.arrival_radius", u.arrival_radius, 1.0, kBig);
  u.orbit_radius = c.get_double("uav.orbit_radius", u.orbit_radius, 1.0, kBig);
  u.hold_radius = c.get_double("uav.hold_radius", u.hold_radius, 1.0, kBig);
  u.target_timeout = c.get_double("uav.target_timeout", u.target_timeout, 1.0, kBig);
  u.exchange_on_meeting = c.get_bool("uav.exchange_on_meeting", u.exchange_on_meeting);

  AreaParams& a = p.area;
  const auto size = c.get_double_array("area.size", {a.size.x, a.size.y, a.size.z}, 3, 1.0, 1e12);
  a.size = {size[0], size[1], size[2]};
  const Vec2 origin = read_vec2(c, "area.mission_origin", {a.mission.x0, a.mission.y0}, 0.0, 1e12);
  const Vec2 extent =
      read_vec2(c, "area.mission_size", {a.mission.width(), a.mission.height()}, 1.0, 1e12);
  a.mission = {origin.x, origin.y, origin.x + extent.x, origin.y + extent.y};
  if (a.mission.x1 > a.size.x || a.mission.y1 > a.size.y)
    fail(c, "area.mission_size", "the mission area must lie inside the simulation area");
  if (u.cruise_altitude > a.size.z)
    fail(c, "uav.cruise_altitude", "above the top of the simulation area (area.size[2])");
  if (u.min_altitude > u.cruise_altitude) fail(c, "uav.min_altitude", "above uav.cruise_altitude");

  AbsParams& b = p.abs;
  b.position = read_vec2(c, "abs.position", b.position, 0.0, 1e12);
  if (!p.simulation_area().contains(b.position))
    fail(c, "abs.position", "outside the simulation area");
  read_cells(c, "abs.bases", b.bases_x, b.bases_y);
  if (b.bases_x * b.bases_y > 256) fail(c, "abs.bases", "at most 256 air bases");
  b.takeoff_separation = c.get_double("abs.takeoff_separation", b.takeoff_separation, 0.0, kBig);
  b.landing_separation = c.get_double("abs.landing_separation", b.landing_separation, 0.0, kBig);

  GcsParams& g = p.gcs;
  g.route = read_enum(c, "gcs.route", {"segments", "strips"}, g.route);
  g.lane_spacing = c.get_double("gcs.lane_spacing", g.lane_spacing, 100.0, 1e12);

  TargetParams& t = p.targets;
  t.count = static_cast<std::uint32_t>(c.get_int("targets.count", t.count, 0, 1 << 20));
  t.mobile_fraction = c.get_double("targets.mobile_fraction", t.mobile_fraction, 0.0, 1.0);
  t.value = c.get_double("targets.value", t.value, 1e-9, kBig);
  t.discount = c.get_double("targets.discount", t.discount, 1e-9, kBig);
  t.consume_radius = c.get_double("targets.consume_radius", t.consume_radius, 1.0, kBig);
  t.count_uavs = c.get_bool("targets.count_uavs", t.count_uavs);
  t.mean = read_vec2(c, "targets.mean", a.mission.center(), 0.0, 1e12);
  t.sigma =
      read_vec2(c, "targets.sigma", {a.mission.width() / 4.0, a.mission.height() / 4.0}, 0.0, 1e12);
  t.speed = c.get_double("targets.speed", t.speed, 0.0, 10'000.0);
  t.motion = read_enum(c, "targets.motion", {"random-walk", "random-waypoint"}, t.motion);
  t.turn_sigma_deg = c.get_double("targets.turn_sigma", t.turn_sigma_deg, 0.0, 180.0);
  t.tower_clearance = c.get_double("targets.tower_clearance", t.tower_clearance, 0.0, kBig);
  const auto pos = c.get_double_array("targets.positions", {}, 0, 0.0, 1e12);
  if (pos.size() % 2 != 0) fail(c, "targets.positions", "expected x, y pairs");
  for (std::size_t i = 0; i + 1 < pos.size(); i += 2) t.positions.push_back({pos[i], pos[i + 1]});
  if (!t.positions.empty() && t.positions.size() != t.count)
    fail(c, "targets.positions",
         "expected targets.count x, y pairs (" + std::to_string(t.count) + "), got " +
             std::to_string(t.positions.size()));

  ObstacleParams& o = p.obstacles;
  o.towers = static_cast<std::uint32_t>(c.get_int("obstacles.towers", o.towers, 0, 1 << 20));
  read_range(c, "obstacles.tower_radius", o.tower_radius_min, o.tower_radius_max, 1.0, kBig);
  read_range(c, "obstacles.tower_height", o.tower_height_min, o.tower_height_max, 0.0, kBig);
  o.aircraft = static_cast<std::uint32_t>(c.get_int("obstacles.aircraft", o.aircraft, 0, 1 << 20));
  o.aircraft_speed = c.get_double("obstacles.aircraft_speed", o.aircraft_speed, 1.0, 10'000.0);
  o.aircraft_radius = c.get_double("obstacles.aircraft_radius", o.aircraft_radius, 1.0, kBig);
  o.aircraft_half_height =
      c.get_double("obstacles.aircraft_half_height", o.aircraft_half_height, 1.0, kBig);
  read_range(c, "obstacles.aircraft_altitude", o.aircraft_altitude_min, o.aircraft_altitude_max,
             0.0, a.size.z);
  o.aircraft_path =
      read_enum(c, "obstacles.aircraft_path", {"straight", "waypoints"}, o.aircraft_path);
  o.aircraft_turn_rate_deg =
      c.get_double("obstacles.aircraft_turn_rate", o.aircraft_turn_rate_deg, 0.1, 180.0);
  o.safety_margin = c.get_double("obstacles.safety_margin", o.safety_margin, 0.0, kBig);
  o.vertical_separation =
      c.get_double("obstacles.vertical_separation", o.vertical_separation, 0.0, kBig);
  o.tower_list = c.get_double_array("obstacles.tower_list", {}, 0, 0.0, 1e12);
  if (o.tower_list.size() % 4 != 0)
    fail(c, "obstacles.tower_list", "expected x, y, radius, height quadruples");

  SensorParams& s = p.sensor;
  s.radar_range = c.get_double("sensor.radar_range", s.radar_range, 1.0, 1e12);
  read_cells(c, "sensor.cells", s.cells_x, s.cells_y);
  // A report holds at most kMaxContacts: the bound is the array's, not a copy of its size.
  s.max_contacts = static_cast<std::uint32_t>(
      c.get_int("sensor.max_contacts", s.max_contacts, 1, static_cast<std::int64_t>(kMaxContacts)));

  BrokerParams& r = p.broker;
  r.radio_range = c.get_double("broker.radio_range", r.radio_range, 1.0, 1e12);
  read_cells(c, "broker.cells", r.cells_x, r.cells_y);

  TeamParams& m = p.team;
  m.bid_window = c.get_double("team.bid_window", m.bid_window, 0.0, kBig);
  m.award_timeout = c.get_double("team.award_timeout", m.award_timeout, 0.0, kBig);
  m.cfp_interval = c.get_double("team.cfp_interval", m.cfp_interval, 0.0, kBig);
  m.managed_timeout = c.get_double("team.managed_timeout", m.managed_timeout, 0.0, kBig);
  m.leader_bids = c.get_bool("team.leader_bids", m.leader_bids);
  m.award = read_enum(c, "team.award", {"distance", "queue-aware"}, m.award);
  // At most kMaxServers: a target's consumption record names that many servers.
  m.max_uavs_per_target = static_cast<std::uint32_t>(
      c.get_int("team.max_uavs_per_target", m.max_uavs_per_target, 1, 8));
  m.commitment = read_enum(c, "team.commitment", {"full", "leveled"}, m.commitment);
  m.decommit_penalty = c.get_double("team.decommit_penalty", m.decommit_penalty, 0.0, kBig);

  p.output.trajectory = c.get_bool("output.trajectory", p.output.trajectory);
  p.output.trajectory_interval =
      c.get_double("output.trajectory_interval", p.output.trajectory_interval, 0.01, kInf);
  p.mnt = c.get_double("metrics.mnt", p.mnt, 0.0, kInf);

  FeedParams& f = p.feed;
  f.listen = c.get_string("feed.listen", "");
  f.allow_remote = c.get_bool("feed.allow_remote", f.allow_remote);
  f.replay = c.get_string("feed.replay", "");
  f.max_rate = c.get_double("feed.max_rate", f.max_rate, 1.0, 1e6);
  f.vehicles = static_cast<std::uint32_t>(c.get_int("feed.vehicles", f.enabled() ? 2 : 0, 0, 64));
  if (!f.listen.empty() && !f.replay.empty())
    fail(c, "feed.replay", "a run either listens for vehicles (feed.listen) or replays them");
  if (f.enabled() && f.vehicles == 0) fail(c, "feed.vehicles", "a feed needs at least one slot");
  if (!f.listen.empty()) {
    // "PORT" or ":PORT" alone listens on loopback.
    const std::size_t colon = f.listen.rfind(':');
    const bool port_only =
        colon == std::string::npos && f.listen.find_first_not_of("0123456789") == std::string::npos;
    if (colon == std::string::npos && !port_only)
      fail(
          c, "feed.listen",
          "expected \"HOST:PORT\" or \"PORT\" (e.g. \"127.0.0.1:7600\"), got \"" + f.listen + "\"");
    f.host = port_only || colon == 0 ? "127.0.0.1" : f.listen.substr(0, colon);
    if (f.host == "localhost") f.host = "127.0.0.1";
    const std::string port = port_only ? f.listen : f.listen.substr(colon + 1);
    char* end = nullptr;
    const long v = std::strtol(port.c_str(), &end, 10);
    if (port.empty() || *end != '\0' || v < 0 || v > 65535)
      fail(c, "feed.listen", "port \"" + port + "\" is not a number in 0..65535");
    f.port = static_cast<std::uint16_t>(v);
    in_addr addr{};
    if (inet_pton(AF_INET, f.host.c_str(), &addr) != 1)
      fail(c, "feed.listen", "host \"" + f.host + "\" is not an IPv4 address or localhost");
    const bool loopback = (ntohl(addr.s_addr) >> 24) == 127;
    if (!loopback && !f.allow_remote)
      fail(c, "feed.listen",
           "\"" + f.host +
               "\" is not a loopback address: vehicles from other hosts could connect (set "
               "feed.allow_remote = true to allow it)");
  }
  return p;
}

}  // namespace uavwarp::uav
