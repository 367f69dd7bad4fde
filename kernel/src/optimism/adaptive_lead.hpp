// How far a worker may run ahead of the slowest one (kernel.adaptive_window): AIMD on the lead,
// halved while more than 1% of the work since the last adjustment was rolled back, grown by an
// eighth of a unit otherwise, between a quarter of a unit and 64 units (Tuning::lead_*). The unit
// is how far GVT moves while this worker processes gvt_interval events, measured over at least a
// quarter of that many events. (A unit of "GVT progress per round" shrank whenever a waiting worker
// started rounds back to back, and a smaller lead made it wait more: a spiral that left a core
// idle.)
//
// Why these steps: with one core shared with another busy process, each worker is descheduled
// for a time slice now and then, and the other runs ahead by its whole lead meanwhile. With
// ×0.75 and +0.5 between 1 and 64 units, the lead grew back to several units between two such
// slices (a few thousand events), and the PHOLD reference load at 2 threads rolled back a third
// of its work and ran 1.7 to 1.9 times slower than with these steps; on an unshared machine both
// settings gave the same speed.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "time_limits.hpp"
#include "uavwarp/tuning.hpp"

namespace uavwarp::detail {

class AdaptiveLead {
 public:
  explicit AdaptiveLead(const Tuning& t)
      : decrease_(t.lead_decrease),
        increase_(t.lead_increase),
        min_(t.lead_min),
        max_(t.lead_max) {}

  // The lead allowed over the slowest worker's hint (infinite until GVT has moved once).
  double lead() const { return lead_; }

  // At each new GVT g, with this worker's processed and rolled-back totals so far.
  void update(double g, std::uint64_t processed, std::uint64_t rolled_back, unsigned gvt_interval) {
    if (!std::isfinite(g)) return;
    if (std::isfinite(last_gvt_)) {  // else the first finite GVT: only the starting point
      const std::uint64_t p = processed - last_processed_, rb = rolled_back - last_rolled_back_;
      if (p * 4 < gvt_interval) return;
      if (g > last_gvt_) {
        const double unit = (g - last_gvt_) / static_cast<double>(p) * gvt_interval;
        gvt_step_ = gvt_step_ > 0 ? 0.8 * gvt_step_ + 0.2 * unit : unit;
      }
      units_ =
          rb * 100 > p ? std::max(min_, units_ * decrease_) : std::min(max_, units_ + increase_);
      lead_ = gvt_step_ > 0 ? units_ * gvt_step_ : kInf;
    }
    last_gvt_ = g, last_processed_ = processed, last_rolled_back_ = rolled_back;
  }

 private:
  double decrease_, increase_, min_, max_;
  double lead_ = kInf;
  double units_ = 1.0;
  double gvt_step_ = 0.0;  // smoothed GVT progress per gvt_interval events of this worker
  double last_gvt_ = -kInf;
  std::uint64_t last_processed_ = 0;
  std::uint64_t last_rolled_back_ = 0;
};

}  // namespace uavwarp::detail
