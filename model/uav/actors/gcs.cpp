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
  const auto& route = sc_.routes[uav];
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
