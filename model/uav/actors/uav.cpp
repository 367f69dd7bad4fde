#include "uav/actors/uav.hpp"

#include <algorithm>
#include <cmath>

#include "uav/common/counters.hpp"
#include "uav/modules/trajectory.hpp"
#include "uav/strategies/cooperative.hpp"

namespace uavwarp::uav {

UavActor::UavActor(const Scenario& sc, std::uint32_t index) : sc_(sc), index_(index) {
  const Vec2 base = sc.bases[sc.uav_base[index]];
  state.pose.pos = {base.x, base.y, 0.0};
}

void UavActor::init(Context& ctx) {
  // Global control: the UAV knows nothing of its route until the GCS answers.
  counted_send(ctx, state.sent, sc_.layout.gcs(), sc_.dt(), RouteRequest{index_});
}

void UavActor::on_event(Context& ctx, const Event& ev) {
  UavCtx u{ctx, sc_, state, index_};
  const bool airborne = state.phase == Phase::mission || state.phase == Phase::holding;
  switch (ev.type()) {
    case kTickMsg:
      if (airborne) tick(u);
      break;
    case kRouteReplyMsg:
      on_route(u, ev.as<RouteReply>());
      break;
    case kTakeoffClearMsg:
      on_takeoff(u);
      break;
    case kLandingClearMsg:
      on_landing(u);
      break;
    case kSensorReportMsg:
      if (airborne) on_report(u, ev.as<SensorReport>());
      break;
    case kRadioDeliverMsg:
      if (state.phase == Phase::mission) {
        const RadioPayload& p = ev.as<RadioDeliver>().payload;
        if (p.sender >= sc_.layout.uavs) ++state.external_heard;
        coop_on_radio(u, p);
      }
      break;
    default:
      ctx.fail("UAV " + std::to_string(index_) + ": unexpected message type " +
               std::to_string(ev.type()));
  }
}

void UavActor::on_route(UavCtx& u, const RouteReply& r) {
  GlobalControl& g = state.global;
  g.route_len = r.total;
  for (std::uint16_t i = 0; i < r.count; ++i) g.route[r.offset + i] = r.waypoints[i];
  g.route_received = static_cast<std::uint16_t>(g.route_received + r.count);
  if (g.route_received < g.route_len || state.phase != Phase::await_route) return;
  state.phase = Phase::await_takeoff;
  state.t_request = u.now();  // navigation time runs from the clearance request
  emit_event(u, UavEventKind::takeoff_request);
  counted_send(u.ctx, state.sent, sc_.layout.abs(), sc_.dt(),
               TakeoffRequest{index_, sc_.uav_base[index_]});
}

void UavActor::on_takeoff(UavCtx& u) {
  state.phase = Phase::mission;
  state.t_takeoff = u.now();
  const Vec2 first = state.global.route[0];
  state.pose.heading = std::atan2(first.y - state.pose.pos.y, first.x - state.pose.pos.x);
  emit_event(u, UavEventKind::takeoff);
  tick(u);
}

void UavActor::on_landing(UavCtx& u) {
  state.phase = Phase::landed;
  state.t_landed = u.now();
  const Vec2 base = sc_.bases[sc_.uav_base[index_]];
  state.pose.pos = {base.x, base.y, 0.0};
  emit_event(u, UavEventKind::landed);
  emit_frame(u);
}

void UavActor::on_report(UavCtx&, const SensorReport& r) {
  if (r.obs_time < state.last_report) return;
  const double previous = state.last_report;
  state.last_report = r.obs_time;
  state.contacts_dropped += r.dropped;
  Neighbours& nb = state.neighbours;
  std::array<std::uint32_t, kMaxNeighbours> now_seen{};
  std::uint8_t seen_count = 0;
  ObstaclePicture& obs = state.obstacles;
  obs.obs_time = r.obs_time;
  obs.count = 0;
  for (std::uint16_t i = 0; i < r.count; ++i) {
    const Contact& c = r.contacts[i];
    if (c.kind == ObjectKind::uav && c.id >= sc_.layout.uavs) ++state.external_sightings;
    if (c.kind == ObjectKind::tower || c.kind == ObjectKind::aircraft) {
      if (obs.count < kMaxObstaclesSeen) obs.items[obs.count++] = c;
    } else if (c.kind == ObjectKind::target) {
      KnownTarget* before = state.known.find(c.id);
      const bool was_visible =
          before != nullptr && before->has(KnownTarget::kSensed) && before->seen >= previous;
      KnownTarget& k = state.known.observe(c.id, {c.id, c.x, c.y, c.vx, c.vy, c.value, 0.0f},
                                           r.obs_time, state.engaged);
      k.set(KnownTarget::kSensed);
      if (!was_visible) k.set(KnownTarget::kFresh);
    } else if (c.kind == ObjectKind::uav && c.id != index_ && sc_.p.uav.exchange_on_meeting &&
               seen_count < kMaxNeighbours) {
      now_seen[seen_count++] = c.id;
      const bool known =
          std::find(nb.ids.begin(), nb.ids.begin() + nb.count, c.id) != nb.ids.begin() + nb.count;
      const bool queued = std::find(nb.met.begin(), nb.met.begin() + nb.met_count, c.id) !=
                          nb.met.begin() + nb.met_count;
      if (!known && !queued && nb.met_count < kMaxNeighbours) nb.met[nb.met_count++] = c.id;
    }
  }
  if (sc_.p.uav.exchange_on_meeting) {
    nb.ids = now_seen;
    nb.count = seen_count;
  }
}

void UavActor::tick(UavCtx& u) {
  if (state.phase == Phase::mission) coop_decide(u);
  if (plan_and_move(u) && state.phase == Phase::mission) {
    state.phase = Phase::holding;
    state.t_land_request = u.now();
    if (sc_.p.uav.strategy == Strategy::team) team_leave(u);
    emit_event(u, UavEventKind::landing_request);
    counted_send(u.ctx, state.sent, sc_.layout.abs(), sc_.dt(),
                 LandingRequest{index_, sc_.uav_base[index_]});
  }
  register_position(u);
  emit_frame(u);
  counted_send(u.ctx, state.sent, index_, sc_.dt(), Tick{});
}

void UavActor::register_position(UavCtx& u) {
  Registration r;
  r.kind = ObjectKind::uav;
  r.id = index_;
  r.pos = state.pose.pos;
  const Eigen::Vector2d v = sc_.p.uav.speed * unit(state.pose.heading);
  r.vx = static_cast<float>(v.x());
  r.vy = static_cast<float>(v.y());
  r.heading = static_cast<float>(state.pose.heading);
  bool first = true;
  for_each_cell_and_home(
      sc_.sensor_grid, u.position(), sc_.p.sensor.radar_range, [&](std::uint32_t c, bool home) {
        r.flags = home ? Registration::kHome : 0;
        counted_send(u.ctx, state.sent, sc_.layout.sensor(c), sc_.dt(), r, first);
        first = false;
      });
  counted_send(u.ctx, state.sent, sc_.layout.broker(sc_.broker_grid.cell_of(u.position())),
               sc_.dt(), BrokerRegistration{index_, 0, state.pose.pos});
}

void UavActor::emit_frame(UavCtx& u) {
  const TeamState& t = state.team;
  const std::int32_t leader = t.role == Role::none ? -1 : static_cast<std::int32_t>(t.leader);
  u.ctx.emit(
      kUavFrameChannel,
      UavFrame{index_, state.phase, t.role, 0, leader, state.engaged,
               static_cast<float>(state.pose.pos.x), static_cast<float>(state.pose.pos.y),
               static_cast<float>(state.pose.pos.z), static_cast<float>(state.pose.heading)});
}

void UavActor::emit_event(UavCtx& u, UavEventKind kind) {
  u.ctx.emit(kUavEventChannel, UavEvent{index_, kind, {}, state.engaged});
}

}  // namespace uavwarp::uav
