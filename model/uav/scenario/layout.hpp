// Actor ids by component. Everything whose id the sensor/broker split could shift comes last,
// so UAV, target and obstacle ids (and the random streams keyed by them) are the same for every
// split.
#pragma once

#include <cstdint>

#include "uavwarp/event.hpp"

namespace uavwarp::uav {

struct Layout {
  std::uint32_t uavs = 0, targets = 0, towers = 0, aircraft = 0;
  std::uint32_t sensor_cells = 1, broker_cells = 1;

  ActorId uav(std::uint32_t i) const { return i; }
  ActorId target(std::uint32_t j) const { return uavs + j; }
  ActorId obstacle(std::uint32_t k) const { return uavs + targets + k; }  // towers, then aircraft
  ActorId gcs() const { return uavs + targets + towers + aircraft; }
  ActorId abs() const { return gcs() + 1; }
  ActorId sensor(std::uint32_t c) const { return abs() + 1 + c; }
  ActorId broker(std::uint32_t c) const { return sensor(0) + sensor_cells + c; }
  std::uint32_t actors() const { return broker(0) + broker_cells; }
  std::uint32_t obstacles() const { return towers + aircraft; }
};

}  // namespace uavwarp::uav
