#include "uav/actors/obstacle.hpp"

#include <numbers>

#include "uav/output/records.hpp"
#include "uavwarp/context.hpp"

namespace uavwarp::uav {

ObstacleActor::ObstacleActor(const Scenario& sc, std::uint32_t index) : sc_(sc), index_(index) {
  if (index < sc.towers.size()) {
    tower_ = &sc.towers[index];
    state.pose.pos = {tower_->pos.x, tower_->pos.y, 0.0};
  } else {
    aircraft_ = &sc.aircraft[index - sc.towers.size()];
    state.pose.pos = aircraft_->start;
    state.pose.heading = aircraft_->heading;
    state.next = aircraft_->next;
  }
}

void ObstacleActor::init(Context& ctx) {
  register_position(ctx);
  if (mobile()) counted_send(ctx, state.sent, ctx.self(), sc_.dt(), Tick{});
}

void ObstacleActor::on_event(Context& ctx, const Event& ev) {
  if (ev.is<MissionComplete>()) {
    state.stopped = true;
    return;
  }
  if (!ev.is<Tick>() || !mobile()) {
    ctx.fail("obstacle " + std::to_string(index_) + ": unexpected message type " +
             std::to_string(ev.type()));
    return;
  }
  if (state.stopped) return;
  const ObstacleParams& o = sc_.p.obstacles;
  const double turn = o.aircraft_turn_rate_deg * std::numbers::pi / 180.0;
  const Limits lim{o.aircraft_speed, turn, 0.0, 0.0, sc_.p.area.size.z};
  const Vec2 to = aircraft_->path[state.next];
  step_toward(state.pose, to, state.pose.pos.z, lim, sc_.dt());
  if (arrived(state.pose, to, 2.2 * o.aircraft_speed / turn))
    state.next = static_cast<std::uint8_t>((state.next + 1) % aircraft_->points);
  register_position(ctx);
  ctx.emit(kObstacleFrameChannel,
           ObstacleFrame{index_, static_cast<float>(state.pose.pos.x),
                         static_cast<float>(state.pose.pos.y), static_cast<float>(state.pose.pos.z),
                         static_cast<float>(state.pose.heading)});
  counted_send(ctx, state.sent, ctx.self(), sc_.dt(), Tick{});
}

void ObstacleActor::register_position(Context& ctx) {
  Registration r;
  r.id = index_;
  r.pos = state.pose.pos;
  r.heading = static_cast<float>(state.pose.heading);
  if (mobile()) {
    const ObstacleParams& o = sc_.p.obstacles;
    r.kind = ObjectKind::aircraft;
    const Eigen::Vector2d v = o.aircraft_speed * unit(state.pose.heading);
    r.vx = static_cast<float>(v.x());
    r.vy = static_cast<float>(v.y());
    r.value = static_cast<float>(o.aircraft_radius);
    r.aux = static_cast<float>(o.aircraft_half_height);
  } else {
    r.kind = ObjectKind::tower;
    r.flags = Registration::kPersistent;
    r.value = static_cast<float>(tower_->radius);
    r.aux = static_cast<float>(tower_->height);
  }
  const std::uint8_t base = r.flags;
  bool first = true;
  for_each_cell_and_home(sc_.sensor_grid, xy(state.pose.pos), sc_.p.sensor.radar_range,
                         [&](std::uint32_t c, bool home) {
                           r.flags =
                               static_cast<std::uint8_t>(base | (home ? Registration::kHome : 0));
                           counted_send(ctx, state.sent, sc_.layout.sensor(c), sc_.dt(), r, first);
                           first = false;
                         });
}

}  // namespace uavwarp::uav
