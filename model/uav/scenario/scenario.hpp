// The scenario fixed before the run: air bases, each UAV's base and route, the targets' and
// obstacles' initial placement, the cell grids and the actor layout. Built once from the
// parameters and the seed (setup-time random streams, one per kind of object, so that the
// target-free twin has exactly the same obstacles), then shared read-only by all actors.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "uav/common/geometry.hpp"
#include "uav/scenario/grid.hpp"
#include "uav/scenario/layout.hpp"
#include "uav/scenario/params.hpp"

namespace uavwarp::uav {

struct TargetSpec {
  Vec2 pos;
  bool mobile = false;
  double heading = 0.0;
};

struct TowerSpec {
  Vec2 pos;
  double radius = 0.0, height = 0.0;
};

inline constexpr std::size_t kMaxAircraftPath = 4;
struct AircraftSpec {
  std::array<Vec2, kMaxAircraftPath> path{};
  std::uint8_t points = 0;
  Vec3 start;
  std::uint8_t next = 0;  // index of the path point it flies to first
  double heading = 0.0;
};

struct Scenario {
  Params p;
  std::uint64_t seed = 0;
  Layout layout;
  CellGrid sensor_grid, broker_grid;
  std::vector<Vec2> bases;
  std::vector<std::uint32_t> uav_base;
  std::vector<std::vector<Vec2>> routes;           // global waypoints, the last one the UAV's base
  std::vector<std::vector<Vec2>> external_routes;  // the same for each external vehicle slot
  std::vector<TargetSpec> targets;
  std::vector<TowerSpec> towers;
  std::vector<AircraftSpec> aircraft;
  // Towers by place, for the keep-out test of moving targets (radius + targets.tower_clearance).
  BucketIndex tower_index;
  double tower_reach = 1.0;

  // Whether a target at p would be within targets.tower_clearance of a tower.
  bool too_close_to_tower(const Vec2& p) const;

  double dt() const { return p.uav.time_slice; }
  double turn_rate() const;  // rad/s
  // Arrival radius, at least wide enough that the turn circle cannot loop around a waypoint.
  double arrival_radius() const;
};

// Throws ConfigError (naming `origin`) when the parameters cannot make a scenario.
Scenario make_scenario(const Params& p, std::uint64_t seed, const std::string& origin);

}  // namespace uavwarp::uav
