#include "uav/actors/external_vehicle.hpp"

#include <cstring>
#include <vector>

#include "uav/output/records.hpp"
#include "uavwarp/context.hpp"

namespace uavwarp::uav {
namespace {

// A committed record for the feed: the header, then the body's bytes.
template <class B>
void to_feed(Context& ctx, std::uint32_t vehicle, FeedOutKind kind, const B& body) {
  static_assert(std::is_trivially_copyable_v<B>);
  alignas(8) std::byte buf[sizeof(FeedOutHeader) + sizeof(B)];
  const FeedOutHeader h{vehicle, kind};
  std::memcpy(buf, &h, sizeof h);
  std::memcpy(buf + sizeof h, &body, sizeof body);
  ctx.emit_bytes(kFeedChannel, buf);
}

}  // namespace

ExternalVehicleActor::ExternalVehicleActor(const Scenario& sc, std::uint32_t k) : sc_(sc), k_(k) {
  const Vec2 base = sc.bases[0];
  state.pos = {base.x, base.y, 0.0};
}

void ExternalVehicleActor::init(Context& ctx) {
  // Its own clock, on the UAVs' slices, from the first: it registers whatever it was last told.
  counted_send(ctx, state.sent, ctx.self(), sc_.dt(), Tick{});
}

void ExternalVehicleActor::on_event(Context& ctx, const Event& ev) {
  switch (ev.type()) {
    case kTickMsg:
      if (state.stopped) break;
      if (flying()) register_position(ctx);
      if (state.link != Link::waiting)  // where it is, for a live view
        ctx.emit(kExternalFrameChannel,
                 UavFrame{uav_index(), flying() ? Phase::mission : Phase::landed, Role::none, 0, -1,
                          -1, static_cast<float>(state.pos.x), static_cast<float>(state.pos.y),
                          static_cast<float>(state.pos.z), state.heading});
      counted_send(ctx, state.sent, ctx.self(), sc_.dt(), Tick{});
      break;
    case kFeedHelloMsg:
      if (state.link == Link::waiting) state.link = Link::connected;
      break;
    case kFeedStateMsg: {
      if (state.link != Link::connected) break;
      const FeedState& s = ev.as<FeedState>();
      state.pos = s.pos;
      state.vx = s.vx;
      state.vy = s.vy;
      state.heading = s.heading;
      state.mode = s.mode;
      state.last_state = s.time;
      ++state.states;
      break;
    }
    case kFeedRadioMsg:
      if (flying()) radio(ctx, ev.as<FeedRadio>().payload);
      break;
    case kFeedLeaveMsg:
      if (state.link != Link::connected) break;
      state.link = ev.as<FeedLeave>().lost != 0 ? Link::lost : Link::left;
      // Lost, it is a failed UAV to the ABS (which gives back a runway slot it still holds).
      if (state.link == Link::lost) ctx.send(sc_.layout.abs(), sc_.dt(), VehicleLost{uav_index()});
      break;
    case kSensorReportMsg:
      if (!flying()) break;
      ++state.reports;
      to_feed(ctx, k_, FeedOutKind::report, ev.as<SensorReport>());
      break;
    case kRadioDeliverMsg:
      if (!flying()) break;
      ++state.deliveries;
      to_feed(ctx, k_, FeedOutKind::radio, ev.as<RadioDeliver>().payload);
      break;
    case kFeedRequestMsg: {
      if (state.link != Link::connected) break;
      const Layout& l = sc_.layout;
      ++state.requests;
      switch (ev.as<FeedRequest>().what) {
        case FeedAsk::route:
          counted_send(ctx, state.sent, l.gcs(), sc_.dt(), RouteRequest{uav_index()});
          break;
        case FeedAsk::takeoff:
          counted_send(ctx, state.sent, l.abs(), sc_.dt(), TakeoffRequest{uav_index(), 0});
          break;
        case FeedAsk::landing:
          counted_send(ctx, state.sent, l.abs(), sc_.dt(), LandingRequest{uav_index(), 0});
          break;
      }
      break;
    }
    case kRouteReplyMsg:
      if (state.link == Link::connected) to_feed(ctx, k_, FeedOutKind::route, ev.as<RouteReply>());
      break;
    case kTakeoffClearMsg:
    case kLandingClearMsg:
      if (state.link == Link::connected)
        to_feed(ctx, k_, FeedOutKind::clearance,
                FeedClearance{ev.type() == kTakeoffClearMsg ? FeedAsk::takeoff : FeedAsk::landing,
                              uav_index()});
      break;
    case kMissionCompleteMsg:
      state.stopped = true;
      break;
    default:
      ctx.fail("external vehicle " + std::to_string(k_) + ": unexpected message type " +
               std::to_string(ev.type()));
  }
}

// As a UAV registers (uav.cpp): with every sensor cell within radar range, home cell flagged,
// and with the broker cell of its position.
void ExternalVehicleActor::register_position(Context& ctx) {
  Registration r;
  r.kind = ObjectKind::uav;
  r.id = uav_index();
  r.pos = state.pos;
  r.vx = state.vx;
  r.vy = state.vy;
  r.heading = state.heading;
  const Vec2 p = xy(state.pos);
  bool first = true;
  for_each_cell_and_home(sc_.sensor_grid, p, sc_.p.sensor.radar_range,
                         [&](std::uint32_t c, bool home) {
                           r.flags = home ? Registration::kHome : 0;
                           counted_send(ctx, state.sent, sc_.layout.sensor(c), sc_.dt(), r, first);
                           first = false;
                         });
  counted_send(ctx, state.sent, sc_.layout.broker(sc_.broker_grid.cell_of(p)), sc_.dt(),
               BrokerRegistration{uav_index(), 0, state.pos});
}

// As a UAV sends (UavCtx::radio): to every broker cell within radio range, in the vehicle's own
// (sender, seq) order.
void ExternalVehicleActor::radio(Context& ctx, RadioPayload p) {
  p.sender = uav_index();
  p.seq = state.radio_seq++;
  const RadioSend m{state.pos, sc_.p.broker.radio_range, p};
  bool first = true;
  sc_.broker_grid.for_each_within(xy(state.pos), sc_.p.broker.radio_range, [&](std::uint32_t c) {
    counted_send(ctx, state.sent, sc_.layout.broker(c), sc_.dt(), m, first);
    first = false;
  });
  ++state.radios;
  if (static_cast<std::size_t>(p.kind) < state.sent.radio.size())
    ++state.sent.radio[static_cast<std::size_t>(p.kind)];
}

}  // namespace uavwarp::uav
