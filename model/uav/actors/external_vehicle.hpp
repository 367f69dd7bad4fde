// An external vehicle (docs/feed.md): a UAV of the mission whose state comes from outside, over
// the feed, instead of from the kinematics. The Sensor Simulator and the Active Broker see it as
// UAV index layout.uavs + k, like any other: once connected it registers the position it was
// last given every slice (so the UAVs' radar sees it, and it counts as a server of the targets
// it is near), its radio messages go out through the broker cells in range, and the sensor
// reports and radio messages it receives are handed to the feed once committed (kFeedChannel).
// On request it asks the GCS for a route of its own (the mission area shared among the slots) and
// the ABS for take-off and landing slots at the first base, and hands the answers to the feed; its
// landings are not the mission's (the ABS ends the mission when the scenario's UAVs have landed).
#pragma once

#include <cstdint>

#include "uav/common/counters.hpp"
#include "uav/common/messages.hpp"
#include "uav/scenario/scenario.hpp"
#include "uavwarp/actor.hpp"

namespace uavwarp::uav {

enum class Link : std::uint8_t { waiting = 0, connected = 1, left = 2, lost = 3 };

struct ExternalState {
  Link link = Link::waiting;
  VehicleMode mode = VehicleMode::landed;
  bool stopped = false;  // the mission is over
  std::uint8_t pad = 0;
  std::uint32_t radio_seq = 0;
  Vec3 pos;
  float vx = 0, vy = 0, heading = 0;
  std::uint32_t states = 0, radios = 0, reports = 0, deliveries = 0, requests = 0;
  double last_state = 0;  // the vehicle's own time of its latest state
  SendCounters sent;
};

class ExternalVehicleActor final : public Actor<ExternalState> {
 public:
  ExternalVehicleActor(const Scenario& sc, std::uint32_t k);
  void init(Context& ctx) override;
  void on_event(Context& ctx, const Event& ev) override;
  std::uint32_t uav_index() const { return sc_.layout.external_uav_index(k_); }

 private:
  bool flying() const { return state.link == Link::connected && state.mode != VehicleMode::landed; }
  void register_position(Context& ctx);
  void radio(Context& ctx, RadioPayload p);

  const Scenario& sc_;
  std::uint32_t k_;
};

}  // namespace uavwarp::uav
