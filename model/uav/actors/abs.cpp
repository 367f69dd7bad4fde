#include "uav/actors/abs.hpp"

#include <algorithm>
#include <cmath>

#include "uavwarp/context.hpp"

namespace uavwarp::uav {

double runway_slot(double now, double free, double slice) {
  const double t = std::max(now, free);
  return std::ceil(t / slice - 1e-9) * slice;
}

void AbsActor::on_event(Context& ctx, const Event& ev) {
  const double dt = sc_.dt();
  const double now = ctx.now();
  if (ev.is<TakeoffRequest>()) {
    const auto& r = ev.as<TakeoffRequest>();
    const double slot = runway_slot(now, state.runway_free[r.base], dt);
    state.runway_free[r.base] = slot + sc_.p.abs.takeoff_separation;
    ++state.takeoffs;
    counted_send(ctx, state.sent, sc_.layout.uav(r.uav), slot - now + dt, TakeoffClear{r.uav});
  } else if (ev.is<LandingRequest>()) {
    const auto& r = ev.as<LandingRequest>();
    const double slot = runway_slot(now, state.runway_free[r.base], dt);
    state.runway_free[r.base] = slot + sc_.p.abs.landing_separation;
    counted_send(ctx, state.sent, sc_.layout.uav(r.uav), slot - now + dt, LandingClear{r.uav});
    // The mission is the scenario's UAVs': an external vehicle lands when it likes.
    if (r.uav < sc_.layout.uavs && ++state.landings == sc_.layout.uavs)
      mission_complete(ctx, slot + dt);
  } else {
    ctx.fail("ABS: unexpected message type " + std::to_string(ev.type()));
  }
}

void AbsActor::mission_complete(Context& ctx, double landing_time) {
  const Layout& l = sc_.layout;
  const double delay = landing_time - ctx.now() + sc_.dt();
  auto tell = [&](ActorId a) { counted_send(ctx, state.sent, a, delay, MissionComplete{}); };
  for (std::uint32_t j = 0; j < l.targets; ++j)
    if (sc_.targets[j].mobile) tell(l.target(j));
  for (std::uint32_t k = l.towers; k < l.obstacles(); ++k) tell(l.obstacle(k));
  for (std::uint32_t c = 0; c < l.sensor_cells; ++c) tell(l.sensor(c));
  for (std::uint32_t c = 0; c < l.broker_cells; ++c) tell(l.broker(c));
  for (std::uint32_t k = 0; k < l.externals; ++k) tell(l.external(k));
}

}  // namespace uavwarp::uav
