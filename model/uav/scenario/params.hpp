// Every parameter of the UAV model, read from the config's model sections. Defaults and their
// sources (the paper, or our choice and why) are listed in configs/README.md.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "uav/common/geometry.hpp"
#include "uavwarp/config.hpp"

namespace uavwarp::uav {

enum class Strategy : std::uint8_t { self_interested, sharing, team };
enum class RouteKind : std::uint8_t { segments, strips };
enum class TargetMotion : std::uint8_t { random_walk, random_waypoint };
enum class AircraftPath : std::uint8_t { straight, waypoints };

const char* to_string(Strategy s);

struct UavParams {
  std::uint32_t count = 50;
  Strategy strategy = Strategy::self_interested;
  double time_slice = 1.0;      // s: the model's lookahead and kinematics step
  double speed = 150.0;         // ft/s
  double turn_rate_deg = 15.0;  // deg/s
  double climb_rate = 30.0;     // ft/s
  double cruise_altitude = 4000.0;
  double min_altitude = 1000.0;  // lowest altitude an avoidance manoeuvre may use
  double arrival_radius = 1500.0;
  double orbit_radius = 700.0;
  double hold_radius = 3000.0;
  double target_timeout = 60.0;      // s without a sighting before an engaged target is dropped
  bool exchange_on_meeting = false;  // tell a newly met UAV what this one knows (3.2.2.1)
};

struct AreaParams {
  Vec3 size{1'000'000.0, 800'000.0, 8'000.0};
  Rect mission{300'000.0, 150'000.0, 700'000.0, 650'000.0};
};

struct AbsParams {
  Vec2 position{500'000.0, 50'000.0};
  std::uint32_t bases_x = 1, bases_y = 1;
  double takeoff_separation = 10.0;
  double landing_separation = 10.0;
};

struct GcsParams {
  RouteKind route = RouteKind::segments;
  double lane_spacing = 40'000.0;
};

struct TargetParams {
  std::uint32_t count = 50;
  double mobile_fraction = 0.5;
  double value = 100.0;
  double discount = 5.0;  // d, value per second per UAV in range
  double consume_radius = 1'000.0;
  bool count_uavs = true;
  Vec2 mean{500'000.0, 400'000.0};
  Vec2 sigma{100'000.0, 125'000.0};
  double speed = 10.0;
  TargetMotion motion = TargetMotion::random_walk;
  double turn_sigma_deg = 10.0;
  double tower_clearance = 3'000.0;
  std::vector<Vec2> positions;  // explicit placement (tests, hand-built scenarios)
};

struct ObstacleParams {
  std::uint32_t towers = 10;
  double tower_radius_min = 300.0, tower_radius_max = 1'000.0;
  double tower_height_min = 2'000.0, tower_height_max = 8'000.0;
  std::uint32_t aircraft = 4;
  double aircraft_speed = 400.0;
  double aircraft_radius = 500.0;
  double aircraft_half_height = 300.0;
  double aircraft_altitude_min = 1'000.0, aircraft_altitude_max = 7'000.0;
  AircraftPath aircraft_path = AircraftPath::straight;
  double aircraft_turn_rate_deg = 3.0;
  double safety_margin = 1'000.0;
  double vertical_separation = 1'000.0;
  // Explicit towers (x, y, radius, height), placed after the random ones.
  std::vector<double> tower_list;
};

struct SensorParams {
  double radar_range = 25'000.0;
  std::uint32_t cells_x = 1, cells_y = 1;
  std::uint32_t max_contacts = 64;
};

struct BrokerParams {
  double radio_range = 50'000.0;
  std::uint32_t cells_x = 1, cells_y = 1;
};

enum class Award : std::uint8_t { distance, queue_aware };
enum class Commitment : std::uint8_t { full, leveled };

struct TeamParams {
  double bid_window = 6.0;
  double award_timeout = 8.0;
  double cfp_interval = 10.0;
  double managed_timeout = 300.0;
  bool leader_bids = false;
  Award award = Award::queue_aware;
  std::uint32_t max_uavs_per_target = 1;
  Commitment commitment = Commitment::full;
  double decommit_penalty = 30.0;  // s of cost a change of assignment must gain
};

struct OutputParams {
  bool trajectory = true;
  double trajectory_interval = 1.0;
};

// External vehicles (feed/README.md, docs/feed.md): live over TCP, or replayed from a recording.
struct FeedParams {
  std::string listen;  // feed.listen, "HOST:PORT" (IPv4; port 0: any free one); empty: none
  std::string host;    // listen's parts
  std::uint16_t port = 0;
  bool allow_remote = false;   // feed.allow_remote: listen on an address other than loopback
  std::string replay;          // feed.replay: a feed.jsonl to replay instead; empty: none
  std::uint32_t vehicles = 0;  // feed.vehicles: slots (default 2 with a feed, else 0)
  double max_rate = 200.0;     // feed.max_rate: messages per wall second per vehicle
  bool enabled() const { return !listen.empty() || !replay.empty(); }
};

struct Params {
  UavParams uav;
  AreaParams area;
  AbsParams abs;
  GcsParams gcs;
  TargetParams targets;
  ObstacleParams obstacles;
  SensorParams sensor;
  BrokerParams broker;
  TeamParams team;
  OutputParams output;
  FeedParams feed;
  double mnt = 0.0;  // metrics.mnt: known MNT; 0 = measure it with the target-free twin

  Rect simulation_area() const { return {0.0, 0.0, area.size.x, area.size.y}; }
};

// Reads and checks every model key (throws ConfigError naming the key).
Params read_params(Config& config);

}  // namespace uavwarp::uav
