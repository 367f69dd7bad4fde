// The regular grid that splits the simulation area into Sensor Simulator or Active Broker cells,
// and a per-flush bucket index for range queries inside one cell.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "uav/common/geometry.hpp"

namespace uavwarp::uav {

class CellGrid {
 public:
  CellGrid() = default;
  CellGrid(const Rect& area, std::uint32_t nx, std::uint32_t ny) : area_(area), nx_(nx), ny_(ny) {}

  std::uint32_t count() const { return nx_ * ny_; }
  std::uint32_t nx() const { return nx_; }
  std::uint32_t ny() const { return ny_; }
  Rect rect(std::uint32_t cell) const {
    const std::uint32_t ix = cell % nx_, iy = cell / nx_;
    const double w = area_.width() / nx_, h = area_.height() / ny_;
    return {area_.x0 + ix * w, area_.y0 + iy * h, area_.x0 + (ix + 1) * w, area_.y0 + (iy + 1) * h};
  }
  // The one cell a point belongs to (points outside the area belong to the nearest cell).
  std::uint32_t cell_of(const Vec2& p) const { return index_x(p.x) + nx_ * index_y(p.y); }
  // Every cell whose rectangle lies within horizontal distance r of p, in increasing order.
  template <class F>
  void for_each_within(const Vec2& p, double r, F&& f) const {
    const std::uint32_t x0 = index_x(p.x - r), x1 = index_x(p.x + r);
    const std::uint32_t y0 = index_y(p.y - r), y1 = index_y(p.y + r);
    for (std::uint32_t iy = y0; iy <= y1; ++iy)
      for (std::uint32_t ix = x0; ix <= x1; ++ix) {
        const std::uint32_t c = ix + nx_ * iy;
        if (rect(c).distance(p) <= r) f(c);
      }
  }

 private:
  std::uint32_t index_x(double x) const { return index(x, area_.x0, area_.width(), nx_); }
  std::uint32_t index_y(double y) const { return index(y, area_.y0, area_.height(), ny_); }
  static std::uint32_t index(double v, double lo, double extent, std::uint32_t n) {
    const double f = std::floor((v - lo) / extent * n);
    return static_cast<std::uint32_t>(std::clamp(f, 0.0, static_cast<double>(n - 1)));
  }

  Rect area_;
  std::uint32_t nx_ = 1, ny_ = 1;
};

// Buckets of side `size` over the points of one flush, so a range query visits only the 3x3
// buckets around the query point. Rebuilt from scratch at every flush; holds no state between
// events. Queries return indices in increasing order of (bucket, insertion), and callers sort
// their results canonically, so the result never depends on the bucket layout.
class BucketIndex {
 public:
  void build(const std::vector<Vec2>& points, double size) {
    size_ = size;
    keys_.clear();
    keys_.reserve(points.size());
    for (std::uint32_t i = 0; i < points.size(); ++i) keys_.push_back({key(points[i]), i});
    std::sort(keys_.begin(), keys_.end());
  }
  template <class F>
  void for_each_near(const Vec2& p, F&& f) const {
    const std::int64_t bx = coord(p.x), by = coord(p.y);
    for (std::int64_t dy = -1; dy <= 1; ++dy)
      for (std::int64_t dx = -1; dx <= 1; ++dx) {
        const std::uint64_t k = pack(bx + dx, by + dy);
        auto it = std::lower_bound(keys_.begin(), keys_.end(), Entry{k, 0});
        for (; it != keys_.end() && it->key == k; ++it) f(it->index);
      }
  }

 private:
  struct Entry {
    std::uint64_t key;
    std::uint32_t index;
    friend bool operator<(const Entry& a, const Entry& b) {
      return a.key != b.key ? a.key < b.key : a.index < b.index;
    }
  };
  std::int64_t coord(double v) const { return static_cast<std::int64_t>(std::floor(v / size_)); }
  static std::uint64_t pack(std::int64_t x, std::int64_t y) {
    return (static_cast<std::uint64_t>(x + (1 << 30)) << 32) |
           static_cast<std::uint64_t>(y + (1 << 30));
  }
  std::uint64_t key(const Vec2& p) const { return pack(coord(p.x), coord(p.y)); }

  double size_ = 1.0;
  std::vector<Entry> keys_;
};

}  // namespace uavwarp::uav

namespace uavwarp::uav {

// The cells within range r of p, plus p's own cell even when p lies beyond r outside the area;
// f(cell, is_home).
template <class F>
void for_each_cell_and_home(const CellGrid& g, const Vec2& p, double r, F&& f) {
  const std::uint32_t home = g.cell_of(p);
  bool home_seen = false;
  g.for_each_within(p, r, [&](std::uint32_t c) {
    home_seen = home_seen || c == home;
    f(c, c == home);
  });
  if (!home_seen) f(home, true);
}

}  // namespace uavwarp::uav
