// A target: static or mobile (random walk or random waypoints inside the mission area). Its
// value falls as UAVs consume it; the Sensor Simulator tells it how many are in range. A static
// target registers once and again only when its value changes; a mobile one every slice.
#pragma once

#include <cstdint>

#include "uav/common/counters.hpp"
#include "uav/scenario/scenario.hpp"
#include "uavwarp/actor.hpp"

namespace uavwarp::uav {

struct TargetState {
  Vec3 pos;
  double heading = 0.0;
  double value = 0.0;
  Vec2 waypoint;
  bool has_waypoint = false;
  bool found = false;
  bool stopped = false;
  SendCounters sent;
};

class TargetActor final : public Actor<TargetState> {
 public:
  TargetActor(const Scenario& sc, std::uint32_t index);
  void init(Context& ctx) override;
  void on_event(Context& ctx, const Event& ev) override;
  bool mobile() const { return spec_.mobile; }

 private:
  void move(Context& ctx);
  void on_update(Context& ctx, const TargetUpdate& u);
  void register_position(Context& ctx);
  void emit_frame(Context& ctx);

  const Scenario& sc_;
  const TargetSpec& spec_;
  std::uint32_t index_;
};

}  // namespace uavwarp::uav
