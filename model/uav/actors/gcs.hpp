// The Ground Control System: hands each UAV its default air route when the UAV asks at start
// (the routes come from the generator in routes.hpp, fixed with the scenario). After that the
// UAVs act on their own.
#pragma once

#include <cstdint>

#include "uav/common/counters.hpp"
#include "uav/scenario/scenario.hpp"
#include "uavwarp/actor.hpp"

namespace uavwarp::uav {

struct GcsState {
  std::uint32_t routes_sent = 0;
  SendCounters sent;
};

class GcsActor final : public Actor<GcsState> {
 public:
  explicit GcsActor(const Scenario& sc) : sc_(sc) {}
  void on_event(Context& ctx, const Event& ev) override;

 private:
  const Scenario& sc_;
};

}  // namespace uavwarp::uav
