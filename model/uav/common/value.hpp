// The paper's target value, utility and attractive-force functions (section 2.3).
#pragma once

#include <algorithm>
#include <cstdint>
#include <limits>
#include <span>

namespace uavwarp::uav {

// Pi_j(t+1) = max{Pi_j(t) - d * n_j(t), 0} per second, applied over one step of dt seconds.
// With count_uavs = false (the paper's Figure 7) n_j(t) is 1 whenever any UAV is in range.
inline double next_value(double value, double discount, std::uint32_t in_range, bool count_uavs,
                         double dt) {
  const double n = count_uavs ? in_range : (in_range > 0 ? 1.0 : 0.0);
  return std::max(value - discount * n * dt, 0.0);
}

// U_j(t) = Pi_j(0) - Pi_j(t).
inline double utility(double initial, double value) {
  return initial - value;
}

// Pi_j(t) / ||x_i(t) - psi_j(t)||, the distance floored at 1 ft so a UAV on top of a target
// does not divide by zero.
inline double attractive_force(double value, double distance) {
  return value / std::max(distance, 1.0);
}

struct Candidate {
  std::uint32_t id = 0;
  double value = 0.0;
  double distance = 0.0;
};

// Theta_i(t) = argmax_j Pi_j(t) / ||x_i(t) - psi_j(t)|| over the candidates with value left;
// ties go to the lower id. Returns the index into `c`, or -1 when none qualifies.
inline int select_target(std::span<const Candidate> c) {
  int best = -1;
  double best_force = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (!(c[i].value > 0.0)) continue;
    const double f = attractive_force(c[i].value, c[i].distance);
    if (f > best_force || (f == best_force && c[i].id < c[static_cast<std::size_t>(best)].id)) {
      best = static_cast<int>(i);
      best_force = f;
    }
  }
  return best;
}

}  // namespace uavwarp::uav
