// Plain-old-data vectors for actor states and messages (Eigen's fixed-size types are not
// trivially copyable, so states holding them could not be saved by memcpy), with conversions to
// Eigen for the arithmetic.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <numbers>

namespace uavwarp::uav {

struct Vec2 {
  double x = 0.0;
  double y = 0.0;
  template <class A>
  void serialize(A& a) {
    a(x, y);
  }
};

struct Vec3 {
  double x = 0.0;
  double y = 0.0;
  double z = 0.0;
  template <class A>
  void serialize(A& a) {
    a(x, y, z);
  }
};

inline Eigen::Vector2d eig(const Vec2& v) {
  return {v.x, v.y};
}
inline Eigen::Vector2d eig_xy(const Vec3& v) {
  return {v.x, v.y};
}
inline Eigen::Vector3d eig(const Vec3& v) {
  return {v.x, v.y, v.z};
}
inline Vec2 vec2(const Eigen::Vector2d& v) {
  return {v.x(), v.y()};
}
inline Vec3 vec3(const Eigen::Vector3d& v) {
  return {v.x(), v.y(), v.z()};
}
inline Vec2 xy(const Vec3& v) {
  return {v.x, v.y};
}

inline double dist2d(const Vec2& a, const Vec2& b) {
  return std::hypot(a.x - b.x, a.y - b.y);
}
inline double dist2d(const Vec3& a, const Vec3& b) {
  return std::hypot(a.x - b.x, a.y - b.y);
}
inline double dist3d(const Vec3& a, const Vec3& b) {
  return (eig(a) - eig(b)).norm();
}

// Heading in radians, counter-clockwise from +x, kept in (-pi, pi].
inline double wrap_angle(double a) {
  a = std::remainder(a, 2.0 * std::numbers::pi);
  return a <= -std::numbers::pi ? a + 2.0 * std::numbers::pi : a;
}
inline Eigen::Vector2d unit(double heading) {
  return {std::cos(heading), std::sin(heading)};
}

// An axis-aligned rectangle in the horizontal plane.
struct Rect {
  double x0 = 0.0, y0 = 0.0, x1 = 0.0, y1 = 0.0;

  double width() const { return x1 - x0; }
  double height() const { return y1 - y0; }
  Vec2 center() const { return {(x0 + x1) / 2.0, (y0 + y1) / 2.0}; }
  bool contains(const Vec2& p) const { return p.x >= x0 && p.x <= x1 && p.y >= y0 && p.y <= y1; }
  // Horizontal distance from p to the rectangle (0 inside).
  double distance(const Vec2& p) const {
    const double dx = std::max({x0 - p.x, 0.0, p.x - x1});
    const double dy = std::max({y0 - p.y, 0.0, p.y - y1});
    return std::hypot(dx, dy);
  }
  Vec2 clamp(const Vec2& p) const { return {std::clamp(p.x, x0, x1), std::clamp(p.y, y0, y1)}; }
};

}  // namespace uavwarp::uav
