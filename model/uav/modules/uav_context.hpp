// What the four modules of one UAV share while it handles one event: the kernel context, the
// scenario, the UAV's own state, and the radio (through the Active Broker).
#pragma once

#include <cstdint>

#include "uav/modules/uav_state.hpp"
#include "uav/scenario/scenario.hpp"
#include "uavwarp/context.hpp"

namespace uavwarp::uav {

struct UavCtx {
  Context& ctx;
  const Scenario& sc;
  UavState& st;
  std::uint32_t self;

  double now() const { return ctx.now(); }
  Vec2 position() const { return xy(st.pose.pos); }
  // Sends `p` (from this UAV, to p.dest or to everyone) over the radio: to every broker cell
  // within radio range, each of which delivers it to its UAVs in range a slice later.
  void radio(RadioPayload p);
  // Horizontal distance to a known target's predicted position.
  double distance_to(const KnownTarget& k) const { return dist2d(position(), k.predicted(now())); }
  // In the newest sensor report.
  bool sensed_now(const KnownTarget& k) const {
    return k.has(KnownTarget::kSensed) && k.seen >= st.last_report && st.last_report >= 0;
  }
  // Serve `target` (or nothing, -1); remembers where the route was left.
  void engage(std::int32_t target);
};

}  // namespace uavwarp::uav
