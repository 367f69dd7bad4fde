#include "uav/scenario/routes.hpp"

#include <algorithm>
#include <cmath>

namespace uavwarp::uav {
namespace {

// Lanes along y at evenly spaced x inside [x0, x1], alternating direction.
std::vector<Vec2> boustrophedon(double x0, double x1, double y0, double y1, double spacing,
                                bool start_up) {
  const auto lanes = static_cast<std::uint32_t>(std::max(1.0, std::ceil((x1 - x0) / spacing)));
  std::vector<Vec2> path;
  for (std::uint32_t i = 0; i < lanes; ++i) {
    const double x = x0 + (i + 0.5) * (x1 - x0) / lanes;
    const bool up = (i % 2 == 0) == start_up;
    path.push_back({x, up ? y0 : y1});
    path.push_back({x, up ? y1 : y0});
  }
  return path;
}

// The piece of `path` between arc lengths a and b.
std::vector<Vec2> piece(const std::vector<Vec2>& path, double a, double b) {
  std::vector<Vec2> out;
  double s = 0.0;
  auto at = [&](std::size_t i, double len, double want) {
    const double f = len > 0 ? (want - s) / len : 0.0;
    return Vec2{path[i].x + f * (path[i + 1].x - path[i].x),
                path[i].y + f * (path[i + 1].y - path[i].y)};
  };
  for (std::size_t i = 0; i + 1 < path.size(); ++i) {
    const double len = dist2d(path[i], path[i + 1]);
    const double e = s + len;
    if (e >= a && s <= b) {
      if (out.empty()) out.push_back(at(i, len, std::max(a, s)));
      if (e <= b)
        out.push_back(path[i + 1]);
      else
        out.push_back(at(i, len, b));
    }
    s = e;
    if (s > b) break;
  }
  // Drop consecutive duplicates (a cut exactly at a corner).
  out.erase(std::unique(out.begin(), out.end(),
                        [](const Vec2& p, const Vec2& q) { return dist2d(p, q) < 1e-6; }),
            out.end());
  return out;
}

}  // namespace

std::vector<std::vector<Vec2>> sweep_routes(const Rect& m, RouteKind kind, double spacing,
                                            std::uint32_t n) {
  std::vector<std::vector<Vec2>> routes(n);
  if (kind == RouteKind::strips) {
    for (std::uint32_t i = 0; i < n; ++i) {
      const double x0 = m.x0 + i * m.width() / n, x1 = m.x0 + (i + 1) * m.width() / n;
      routes[i] = boustrophedon(x0, x1, m.y0, m.y1, spacing, true);
    }
    return routes;
  }
  const std::vector<Vec2> path = boustrophedon(m.x0, m.x1, m.y0, m.y1, spacing, true);
  double total = 0.0;
  for (std::size_t i = 0; i + 1 < path.size(); ++i) total += dist2d(path[i], path[i + 1]);
  for (std::uint32_t i = 0; i < n; ++i) routes[i] = piece(path, total * i / n, total * (i + 1) / n);
  return routes;
}

}  // namespace uavwarp::uav
