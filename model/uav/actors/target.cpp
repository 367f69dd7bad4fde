#include "uav/actors/target.hpp"

#include <cmath>
#include <numbers>

#include "uav/common/value.hpp"
#include "uav/output/records.hpp"
#include "uavwarp/context.hpp"

namespace uavwarp::uav {

TargetActor::TargetActor(const Scenario& sc, std::uint32_t index)
    : sc_(sc), spec_(sc.targets[index]), index_(index) {
  state.pos = {spec_.pos.x, spec_.pos.y, 0.0};
  state.heading = spec_.heading;
  state.value = sc.p.targets.value;
}

void TargetActor::init(Context& ctx) {
  register_position(ctx);
  if (spec_.mobile) counted_send(ctx, state.sent, ctx.self(), sc_.dt(), Tick{});
}

void TargetActor::on_event(Context& ctx, const Event& ev) {
  switch (ev.type()) {
    case kTickMsg:
      if (state.stopped) break;
      move(ctx);
      register_position(ctx);
      emit_frame(ctx);
      counted_send(ctx, state.sent, ctx.self(), sc_.dt(), Tick{});
      break;
    case kTargetUpdateMsg:
      on_update(ctx, ev.as<TargetUpdate>());
      break;
    case kMissionCompleteMsg:
      state.stopped = true;
      break;
    default:
      ctx.fail("target " + std::to_string(index_) + ": unexpected message type " +
               std::to_string(ev.type()));
  }
}

void TargetActor::move(Context& ctx) {
  const TargetParams& tp = sc_.p.targets;
  const double dt = sc_.dt();
  const Rect& m = sc_.p.area.mission;
  if (tp.motion == TargetMotion::random_walk) {
    const double sigma = tp.turn_sigma_deg * std::numbers::pi / 180.0 * std::sqrt(dt);
    state.heading = wrap_angle(state.heading + ctx.rng().normal(0.0, sigma));
  } else {
    if (!state.has_waypoint || dist2d(xy(state.pos), state.waypoint) <= tp.speed * dt) {
      state.waypoint = {ctx.rng().uniform(m.x0, m.x1), ctx.rng().uniform(m.y0, m.y1)};
      state.has_waypoint = true;
    }
    state.heading = std::atan2(state.waypoint.y - state.pos.y, state.waypoint.x - state.pos.x);
  }
  Eigen::Vector2d p = eig_xy(state.pos) + tp.speed * dt * unit(state.heading);
  // Reflect off the mission area's border.
  Eigen::Vector2d h = unit(state.heading);
  if (p.x() < m.x0 || p.x() > m.x1) {
    p.x() = std::clamp(2.0 * std::clamp(p.x(), m.x0, m.x1) - p.x(), m.x0, m.x1);
    h.x() = -h.x();
  }
  if (p.y() < m.y0 || p.y() > m.y1) {
    p.y() = std::clamp(2.0 * std::clamp(p.y(), m.y0, m.y1) - p.y(), m.y0, m.y1);
    h.y() = -h.y();
  }
  state.heading = std::atan2(h.y(), h.x());
  // Keep out of the towers' rings, as the placement does: turn back instead of stepping in.
  if (sc_.too_close_to_tower(vec2(p))) {
    state.heading = wrap_angle(state.heading + std::numbers::pi);
    state.has_waypoint = false;
    return;
  }
  state.pos = {p.x(), p.y(), 0.0};
}

void TargetActor::on_update(Context& ctx, const TargetUpdate& u) {
  const bool was_found = state.found;
  const double before = state.value;
  TargetEvent e{};
  e.target = index_;
  e.in_range = u.in_range;
  e.finder = u.finder;
  e.server_count = u.server_count;
  e.servers = u.servers;
  if (!state.found && u.detected) {
    state.found = true;
    e.kind = TargetEventKind::found;
    e.value_after = state.value;
    ctx.emit(kTargetEventChannel, e);
  }
  if (u.in_range > 0 && state.value > 0) {
    const TargetParams& tp = sc_.p.targets;
    state.value = next_value(state.value, tp.discount, u.in_range, tp.count_uavs, sc_.dt());
    e.kind = TargetEventKind::consumed;
    e.amount = before - state.value;
    e.value_after = state.value;
    ctx.emit(kTargetEventChannel, e);
    if (state.value <= 0) {
      e.kind = TargetEventKind::emptied;
      ctx.emit(kTargetEventChannel, e);
    }
  }
  const bool changed = state.found != was_found || state.value != before;
  if (changed) emit_frame(ctx);
  if (changed && !spec_.mobile) register_position(ctx);
}

void TargetActor::register_position(Context& ctx) {
  Registration r;
  r.kind = ObjectKind::target;
  r.id = index_;
  r.pos = state.pos;
  if (spec_.mobile) {
    const Eigen::Vector2d v = sc_.p.targets.speed * unit(state.heading);
    r.vx = static_cast<float>(v.x());
    r.vy = static_cast<float>(v.y());
  }
  r.heading = static_cast<float>(state.heading);
  r.value = static_cast<float>(state.value);
  const std::uint8_t base = static_cast<std::uint8_t>(
      (spec_.mobile ? 0 : Registration::kPersistent) | (state.found ? Registration::kFound : 0));
  bool first = true;
  for_each_cell_and_home(
      sc_.sensor_grid, xy(state.pos), sc_.p.sensor.radar_range, [&](std::uint32_t c, bool home) {
        r.flags = static_cast<std::uint8_t>(base | (home ? Registration::kHome : 0));
        counted_send(ctx, state.sent, sc_.layout.sensor(c), sc_.dt(), r, first);
        first = false;
      });
}

void TargetActor::emit_frame(Context& ctx) {
  ctx.emit(kTargetFrameChannel,
           TargetFrame{index_, static_cast<float>(state.pos.x), static_cast<float>(state.pos.y),
                       static_cast<float>(state.heading), static_cast<float>(state.value)});
}

}  // namespace uavwarp::uav
