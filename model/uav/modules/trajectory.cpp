#include "uav/modules/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "uav/modules/kinematics.hpp"

namespace uavwarp::uav {
namespace {

constexpr double kLookahead = 20'000.0;  // ft of the leg checked for towers
constexpr double kHorizon = 60.0;        // s ahead checked for mobile obstacles
constexpr double kTowerOverfly = 200.0;  // ft above a tower's top that counts as clear
constexpr int kTurnHorizon = 20;         // s of flight predicted for turns (a U-turn takes 12)

Eigen::Vector2d rotate(const Eigen::Vector2d& v, double a) {
  return {std::cos(a) * v.x() - std::sin(a) * v.y(), std::sin(a) * v.x() + std::cos(a) * v.y()};
}

// Climb or descend clear of the first mobile obstacle whose closest approach within the
// horizon comes too near, holding that altitude until it has passed.
void avoid_aircraft(UavCtx& u) {
  const ObstacleParams& o = u.sc.p.obstacles;
  const Pose& pose = u.st.pose;
  const Eigen::Vector2d p = eig_xy(pose.pos);
  const Eigen::Vector2d vu = u.sc.p.uav.speed * unit(pose.heading);
  double first = kHorizon + 1;
  for (std::uint32_t i = 0; i < u.st.obstacles.count; ++i) {
    const Contact& c = u.st.obstacles.items[i];
    if (c.kind != ObjectKind::aircraft) continue;
    const double age = u.now() - u.st.obstacles.obs_time;
    const Eigen::Vector2d va(c.vx, c.vy);
    const Eigen::Vector2d rel = Eigen::Vector2d(c.x, c.y) + va * age - p;
    const Eigen::Vector2d rv = va - vu;
    const double tau =
        rv.squaredNorm() > 1e-9 ? std::clamp(-rel.dot(rv) / rv.squaredNorm(), 0.0, kHorizon) : 0.0;
    const double miss = (rel + rv * tau).norm();
    const double need_z = c.aux + o.vertical_separation;
    const double z = pose.pos.z;
    if (miss >= c.value + o.safety_margin || std::abs(c.z - z) >= need_z || tau >= first) continue;
    first = tau;
    const double lo = u.sc.p.uav.min_altitude, hi = u.sc.p.area.size.z - 100.0;
    const double below = std::clamp(static_cast<double>(c.z) - need_z - 100.0, lo, hi);
    const double above = std::clamp(static_cast<double>(c.z) + need_z + 100.0, lo, hi);
    const bool prefer_below = c.z >= pose.pos.z;
    double alt = prefer_below ? below : above;
    if (std::abs(alt - c.z) < need_z) alt = prefer_below ? above : below;
    u.st.plan.alt_override = alt;
    u.st.plan.alt_until = u.now() + tau + 10.0;
  }
}

// Whether flying toward `steer` for the next kTurnHorizon slices, turn included, would come
// within half the margin of a tower the UAV cannot overfly (the leg check sees straight lines
// only; the turn circle at a lane's end can swing into a tower beside the waypoint).
bool turn_hits_tower(Pose pose, const Vec2& steer, double altitude, const Limits& lim, double dt,
                     const ObstaclePicture& seen, double margin) {
  for (int i = 0; i < kTurnHorizon; ++i) {
    step_toward(pose, steer, pose.pos.z, lim, dt);
    for (std::uint32_t k = 0; k < seen.count; ++k) {
      const Contact& c = seen.items[k];
      if (c.kind != ObjectKind::tower || c.aux + kTowerOverfly < altitude) continue;
      if (dist2d(xy(pose.pos), Vec2{c.x, c.y}) < c.value + margin / 2.0) return true;
    }
  }
  return false;
}

}  // namespace

Vec2 avoid_towers(const Vec2& p2, const Vec2& s2, double altitude, const ObstaclePicture& seen,
                  double margin, std::int64_t& id) {
  id = -1;
  const Eigen::Vector2d p = eig(p2), s = eig(s2);
  const double len = (s - p).norm();
  if (len < 1.0) return s2;
  const Eigen::Vector2d d = (s - p) / len;
  const double look = std::min(len, kLookahead);
  double best_proj = 0;
  Eigen::Vector2d best_c = Eigen::Vector2d::Zero(), best_closest = Eigen::Vector2d::Zero();
  double best_r = 0;
  for (std::uint32_t i = 0; i < seen.count; ++i) {
    const Contact& c = seen.items[i];
    if (c.kind != ObjectKind::tower || c.aux + kTowerOverfly < altitude) continue;
    const Eigen::Vector2d center(c.x, c.y);
    const double r = c.value;
    const double proj = (center - p).dot(d);
    if (proj < -r || proj > look + r) continue;
    const Eigen::Vector2d closest = p + d * std::clamp(proj, 0.0, look);
    if ((center - closest).norm() >= r + margin) continue;
    if (id < 0 || proj < best_proj) {
      id = c.id;
      best_proj = proj;
      best_c = center;
      best_closest = closest;
      best_r = r;
    }
  }
  if (id < 0) return s2;
  // Pass on the side the leg already leans to (left when it runs straight at the centre).
  Eigen::Vector2d n = best_closest - best_c;
  const double cross = d.x() * n.y() - d.y() * n.x();
  const double side = n.norm() < 1.0 || cross >= 0 ? 1.0 : -1.0;
  const double clear = best_r + 2.0 * margin;
  const Eigen::Vector2d v = best_c - p;
  const double dist = v.norm();
  if (dist <= clear) return vec2(p + 1000.0 * rotate(v / dist, side * std::numbers::pi / 2.0));
  const double a = std::asin(clear / dist);
  return vec2(p + rotate(v / dist, side * a) * dist * std::cos(a));
}

bool plan_and_move(UavCtx& u) {
  UavState& st = u.st;
  const Scenario& sc = u.sc;
  const double now = u.now();
  const double arrive = sc.arrival_radius();
  bool at_base = false;
  Vec2 steer;
  if (st.phase == Phase::holding) {
    steer = orbit_steer(st.pose, sc.bases[sc.uav_base[u.self]], sc.p.uav.hold_radius);
  } else {
    const KnownTarget* k =
        st.engaged >= 0 ? st.known.find(static_cast<std::uint32_t>(st.engaged)) : nullptr;
    if (k != nullptr) {
      steer = orbit_steer(st.pose, k->predicted(now), sc.p.uav.orbit_radius);
    } else {
      if (st.plan.resume_set && arrived(st.pose, st.plan.resume, arrive))
        st.plan.resume_set = false;
      if (st.plan.resume_set) {
        steer = st.plan.resume;
      } else {
        GlobalControl& g = st.global;
        while (g.next + 1 < g.route_len && arrived(st.pose, g.route[g.next], arrive)) ++g.next;
        steer = g.route[g.next];
        at_base = g.next + 1 == g.route_len && arrived(st.pose, steer, arrive);
      }
    }
  }
  const double cruise = sc.p.uav.cruise_altitude;
  const double alt = now < st.plan.alt_until ? st.plan.alt_override : cruise;
  std::int64_t tower = -1;
  const double low = std::min(st.pose.pos.z, alt);
  const double margin = sc.p.obstacles.safety_margin;
  Vec2 around = avoid_towers(u.position(), steer, low, st.obstacles, margin, tower);
  const Limits lim{sc.p.uav.speed, sc.turn_rate(), sc.p.uav.climb_rate, sc.p.uav.min_altitude,
                   sc.p.area.size.z};
  const bool turned = turn_hits_tower(st.pose, around, low, lim, sc.dt(), st.obstacles, margin);
  if (turned) {
    // Turn the other way round for this slice (or straight on, if that is clear and the other
    // way is not); the next slice looks again.
    const Eigen::Vector2d to = eig(around) - eig_xy(st.pose.pos);
    const double turn = wrap_angle(std::atan2(to.y(), to.x()) - st.pose.heading);
    const double away = st.pose.heading - (turn >= 0 ? 1.0 : -1.0) * std::numbers::pi / 2.0;
    const Vec2 other = vec2(eig_xy(st.pose.pos) + 1000.0 * unit(away));
    const Vec2 ahead = vec2(eig_xy(st.pose.pos) + 1000.0 * unit(st.pose.heading));
    around =
        !turn_hits_tower(st.pose, other, low, lim, sc.dt(), st.obstacles, margin) ? other : ahead;
  }
  st.plan.avoid_set = tower >= 0 || turned;
  st.plan.avoid = around;
  st.plan.avoid_tower = tower >= 0 ? static_cast<std::uint32_t>(tower) : 0;
  avoid_aircraft(u);
  const double target_alt = now < st.plan.alt_until ? st.plan.alt_override : cruise;
  step_toward(st.pose, around, target_alt, lim, sc.dt());
  return at_base && st.engaged < 0;
}

}  // namespace uavwarp::uav
