// An obstacle: a static tower (position, radius, height; registers once) or a mobile aircraft
// flying a straight back-and-forth or closed waypoint path (registers every slice).
#pragma once

#include <cstdint>

#include "uav/common/counters.hpp"
#include "uav/modules/kinematics.hpp"
#include "uav/scenario/scenario.hpp"
#include "uavwarp/actor.hpp"

namespace uavwarp::uav {

struct ObstacleState {
  Pose pose;
  std::uint8_t next = 0;
  bool stopped = false;
  SendCounters sent;
};

class ObstacleActor final : public Actor<ObstacleState> {
 public:
  // Obstacle `index` counts towers first, then aircraft.
  ObstacleActor(const Scenario& sc, std::uint32_t index);
  void init(Context& ctx) override;
  void on_event(Context& ctx, const Event& ev) override;
  bool mobile() const { return aircraft_ != nullptr; }

 private:
  void register_position(Context& ctx);

  const Scenario& sc_;
  std::uint32_t index_;
  const TowerSpec* tower_ = nullptr;
  const AircraftSpec* aircraft_ = nullptr;
};

}  // namespace uavwarp::uav
