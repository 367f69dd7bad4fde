#include "uav/modules/kinematics.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace uavwarp::uav {

void step_toward(Pose& pose, const Vec2& steer, double altitude, const Limits& lim, double dt) {
  const Eigen::Vector2d p = eig_xy(pose.pos);
  const Eigen::Vector2d to = eig(steer) - p;
  double turn = 0.0;
  if (to.squaredNorm() > 1e-12) {
    const double wanted = std::atan2(to.y(), to.x());
    const double max_turn = lim.turn_rate * dt;
    turn = std::clamp(wrap_angle(wanted - pose.heading), -max_turn, max_turn);
  }
  // Fly the chord of the turn arc: along the mean of the old and new headings.
  const Eigen::Vector2d moved = p + lim.speed * dt * unit(pose.heading + turn / 2.0);
  pose.heading = wrap_angle(pose.heading + turn);
  const double target_z = std::clamp(altitude, lim.floor, lim.ceiling);
  const double climb = std::clamp(target_z - pose.pos.z, -lim.climb_rate * dt, lim.climb_rate * dt);
  pose.pos = {moved.x(), moved.y(), pose.pos.z + climb};
}

Vec2 orbit_steer(const Pose& pose, const Vec2& center, double radius) {
  const Eigen::Vector2d rel = eig_xy(pose.pos) - eig(center);
  const double rho = rel.norm();
  const double phi = rho > 1e-9 ? std::atan2(rel.y(), rel.x()) : pose.heading;
  const double heading = phi + std::numbers::pi / 2.0 + std::atan(2.0 * (rho - radius) / radius);
  return vec2(eig_xy(pose.pos) + 1000.0 * unit(heading));
}

}  // namespace uavwarp::uav
