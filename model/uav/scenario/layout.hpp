// Actor ids by component. Everything whose id the sensor/broker split could shift comes last,
// so UAV, target and obstacle ids (and the random streams keyed by them) are the same for every
// split.
#pragma once

#include <cstdint>

#include "uavwarp/event.hpp"

namespace uavwarp::uav {

// External vehicles (feed.vehicles) come after everything else, so that a scenario's actor ids
// are the same with and without them. To the Sensor Simulator and the Active Broker they are
// UAVs, numbered after the scenario's own: UAV index uavs + k is external vehicle k.
struct Layout {
  std::uint32_t uavs = 0, targets = 0, towers = 0, aircraft = 0;
  std::uint32_t sensor_cells = 1, broker_cells = 1;
  std::uint32_t externals = 0;

  // The actor of UAV index i: one of the scenario's, or an external vehicle.
  ActorId uav(std::uint32_t i) const { return i < uavs ? i : external(i - uavs); }
  ActorId external(std::uint32_t k) const { return broker(0) + broker_cells + k; }
  std::uint32_t external_uav_index(std::uint32_t k) const { return uavs + k; }
  ActorId target(std::uint32_t j) const { return uavs + j; }
  ActorId obstacle(std::uint32_t k) const { return uavs + targets + k; }  // towers, then aircraft
  ActorId gcs() const { return uavs + targets + towers + aircraft; }
  ActorId abs() const { return gcs() + 1; }
  ActorId sensor(std::uint32_t c) const { return abs() + 1 + c; }
  ActorId broker(std::uint32_t c) const { return sensor(0) + sensor_cells + c; }
  std::uint32_t actors() const { return broker(0) + broker_cells + externals; }
  std::uint32_t obstacles() const { return towers + aircraft; }
};

}  // namespace uavwarp::uav
