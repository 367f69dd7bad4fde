#include "uav/actors/abs.hpp"

#include <algorithm>
#include <cmath>

#include "uavwarp/context.hpp"

namespace uavwarp::uav {

double runway_slot(double now, double free, double slice) {
  const double t = std::max(now, free);
  return std::ceil(t / slice - 1e-9) * slice;
}

// Remembers an external vehicle's slot (uav past the scenario's UAVs), to give it back if lost.
void AbsActor::note_external(std::uint32_t uav, std::uint32_t base, double slot, double before) {
  const std::uint32_t k = uav - sc_.layout.uavs;
  if (uav < sc_.layout.uavs || k >= kMaxExternals || base != 0) return;
  state.external[k] = {slot, before, state.runway_free[base]};
}

void AbsActor::on_event(Context& ctx, const Event& ev) {
  const double dt = sc_.dt();
  const double now = ctx.now();
  if (ev.is<VehicleLost>()) {
    ++state.failed;
    const std::uint32_t k = ev.as<VehicleLost>().uav - sc_.layout.uavs;
    if (k >= kMaxExternals) return;
    ExternalSlot& x = state.external[k];
    // Its slot is still to come and the runway was not promised to anyone after it: free again.
    if (x.slot >= now && state.runway_free[0] == x.free_after) {
      state.runway_free[0] = x.free_before;
      ++state.slots_released;
    }
    x = {};
    return;
  }
  if (ev.is<TakeoffRequest>()) {
    const auto& r = ev.as<TakeoffRequest>();
    const double before = state.runway_free[r.base];
    const double slot = runway_slot(now, state.runway_free[r.base], dt);
    state.runway_free[r.base] = slot + sc_.p.abs.takeoff_separation;
    note_external(r.uav, r.base, slot, before);
    ++state.takeoffs;
    counted_send(ctx, state.sent, sc_.layout.uav(r.uav), slot - now + dt, TakeoffClear{r.uav});
  } else if (ev.is<LandingRequest>()) {
    const auto& r = ev.as<LandingRequest>();
    const double before = state.runway_free[r.base];
    const double slot = runway_slot(now, state.runway_free[r.base], dt);
    state.runway_free[r.base] = slot + sc_.p.abs.landing_separation;
    note_external(r.uav, r.base, slot, before);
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
