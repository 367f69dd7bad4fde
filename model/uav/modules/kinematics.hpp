// The physical process module: constant cruise speed, bounded turn rate (the aircraft turns
// toward its steering point as an aircraft does, never faster than its rate), bounded climb
// rate, altitude kept inside the layer. Also used by the mobile obstacles.
#pragma once

#include "uav/common/geometry.hpp"

namespace uavwarp::uav {

struct Pose {
  Vec3 pos;
  double heading = 0.0;  // rad, counter-clockwise from +x
};

struct Limits {
  double speed = 0.0;       // ft/s
  double turn_rate = 0.0;   // rad/s
  double climb_rate = 0.0;  // ft/s
  double floor = 0.0, ceiling = 0.0;
};

// Advances `pose` by dt seconds toward `steer` (horizontal) and `altitude`.
void step_toward(Pose& pose, const Vec2& steer, double altitude, const Limits& lim, double dt);

// A steering point that flies a counter-clockwise circle of `radius` around `center`: far away
// it points at the centre, on the circle along the tangent (a guidance vector field).
Vec2 orbit_steer(const Pose& pose, const Vec2& center, double radius);

inline bool arrived(const Pose& pose, const Vec2& waypoint, double radius) {
  return dist2d(xy(pose.pos), waypoint) <= radius;
}

}  // namespace uavwarp::uav
