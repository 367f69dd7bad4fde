#include "uav/actors/gcs.hpp"

#include <algorithm>

#include "uavwarp/context.hpp"

namespace uavwarp::uav {

void GcsActor::on_event(Context& ctx, const Event& ev) {
  if (!ev.is<RouteRequest>()) {
    ctx.fail("GCS: unexpected message type " + std::to_string(ev.type()));
    return;
  }
  const std::uint32_t uav = ev.as<RouteRequest>().uav;
  const std::uint32_t k = uav - sc_.layout.uavs;  // an external vehicle's slot, past the UAVs
  if (uav >= sc_.layout.uavs && k >= sc_.external_routes.size()) {
    ctx.fail("GCS: a route request from UAV " + std::to_string(uav) + ", which does not exist");
    return;
  }
  const auto& route = uav < sc_.layout.uavs ? sc_.routes[uav] : sc_.external_routes[k];
  for (std::size_t at = 0; at < route.size(); at += kRouteChunk) {
    RouteReply r;
    r.uav = uav;
    r.total = static_cast<std::uint16_t>(route.size());
    r.offset = static_cast<std::uint16_t>(at);
    r.count = static_cast<std::uint16_t>(std::min(kRouteChunk, route.size() - at));
    std::copy(route.begin() + at, route.begin() + at + r.count, r.waypoints.begin());
    counted_send(ctx, state.sent, sc_.layout.uav(uav), sc_.dt(), r);
  }
  ++state.routes_sent;
}

}  // namespace uavwarp::uav
