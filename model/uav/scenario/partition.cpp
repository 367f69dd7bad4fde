#include "uav/scenario/partition.hpp"

#include <algorithm>
#include <cstdint>
#include <tuple>

namespace uavwarp::uav {
namespace {

// Hilbert index of (x, y) on an n x n grid (n a power of two).
std::uint64_t hilbert(std::uint32_t n, std::uint32_t x, std::uint32_t y) {
  std::uint64_t d = 0;
  for (std::uint32_t s = n / 2; s > 0; s /= 2) {
    const std::uint32_t rx = (x & s) ? 1 : 0, ry = (y & s) ? 1 : 0;
    d += static_cast<std::uint64_t>(s) * s * ((3 * rx) ^ ry);
    if (ry == 0) {
      if (rx == 1) {
        x = n - 1 - x;
        y = n - 1 - y;
      }
      std::swap(x, y);
    }
  }
  return d;
}

}  // namespace

std::vector<LpId> spatial_partition(const Scenario& sc, LpId lps) {
  const Layout& l = sc.layout;
  const Rect area = sc.p.simulation_area();
  constexpr std::uint32_t kGrid = 1024;
  auto key = [&](const Vec2& p) {
    const Vec2 q = area.clamp(p);
    const auto gx = static_cast<std::uint32_t>(std::min(kGrid - 1.0, q.x / area.width() * kGrid));
    const auto gy = static_cast<std::uint32_t>(std::min(kGrid - 1.0, q.y / area.height() * kGrid));
    return hilbert(kGrid, gx, gy);
  };
  // (curve position, actor, expected events per slice)
  std::vector<std::tuple<std::uint64_t, ActorId, double>> order;
  for (std::uint32_t i = 0; i < l.uavs; ++i) {
    Vec2 mid{0, 0};
    const auto& r = sc.routes[i];
    for (const Vec2& q : r) mid = {mid.x + q.x / r.size(), mid.y + q.y / r.size()};
    order.emplace_back(key(mid), l.uav(i), 4.0);
  }
  for (std::uint32_t j = 0; j < l.targets; ++j)
    order.emplace_back(key(sc.targets[j].pos), l.target(j), sc.targets[j].mobile ? 2.0 : 0.2);
  for (std::uint32_t k = 0; k < l.towers; ++k)
    order.emplace_back(key(sc.towers[k].pos), l.obstacle(k), 0.01);
  for (std::uint32_t k = 0; k < l.aircraft; ++k)
    order.emplace_back(key(xy(sc.aircraft[k].start)), l.obstacle(l.towers + k), 2.0);
  order.emplace_back(key(sc.bases[0]), l.gcs(), 0.01);
  order.emplace_back(key(sc.bases[0]), l.abs(), 0.01);
  const double per_sensor = 1.0 + 2.0 * (l.uavs + l.targets) / l.sensor_cells;
  for (std::uint32_t c = 0; c < l.sensor_cells; ++c)
    order.emplace_back(key(sc.sensor_grid.rect(c).center()), l.sensor(c), per_sensor);
  const double per_broker = 1.0 + 1.0 * l.uavs / l.broker_cells;
  for (std::uint32_t c = 0; c < l.broker_cells; ++c)
    order.emplace_back(key(sc.broker_grid.rect(c).center()), l.broker(c), per_broker);
  // External vehicles start at the base like the UAVs (where they fly is theirs to say).
  for (std::uint32_t k = 0; k < l.externals; ++k)
    order.emplace_back(key(sc.bases[0]), l.external(k), 4.0);
  std::sort(order.begin(), order.end());

  double total = 0;
  for (const auto& o : order) total += std::get<2>(o);
  std::vector<LpId> lp(l.actors());
  const std::uint64_t n = order.size();
  double before = 0;
  LpId prev = 0;
  for (std::uint64_t i = 0; i < n; ++i) {
    // By load, but never skipping an LP and always leaving one actor for each LP still empty.
    auto want = static_cast<LpId>(std::min<double>(lps - 1, before / total * lps));
    want = std::clamp<LpId>(want, prev, i == 0 ? 0 : prev + 1);
    if (lps > n - i) want = std::max<LpId>(want, static_cast<LpId>(lps - (n - i)));
    want = std::min<LpId>(want, lps - 1);
    lp[std::get<1>(order[i])] = want;
    prev = want;
    before += std::get<2>(order[i]);
  }
  return lp;
}

}  // namespace uavwarp::uav
