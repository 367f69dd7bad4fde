// The Air Base System: one runway per air base, shared by take-offs and landings. A request
// gets the first free slot (take-offs abs.takeoff_separation apart, landings
// abs.landing_separation apart, slots on whole slices); the clearance arrives at the slot and
// the UAV waits for it (its navigation time runs meanwhile). When the last UAV has landed the
// ABS tells every clocked actor to stop, so the run ends with the mission.
#pragma once

#include <array>
#include <cstdint>

#include "uav/common/counters.hpp"
#include "uav/scenario/scenario.hpp"
#include "uavwarp/actor.hpp"

namespace uavwarp::uav {

inline constexpr std::size_t kMaxBases = 256;

struct AbsState {
  std::array<double, kMaxBases> runway_free{};
  std::uint32_t takeoffs = 0, landings = 0;
  SendCounters sent;
};

// The first slot at or after max(now, free) on a whole slice.
double runway_slot(double now, double free, double slice);

class AbsActor final : public Actor<AbsState> {
 public:
  explicit AbsActor(const Scenario& sc) : sc_(sc) {}
  void on_event(Context& ctx, const Event& ev) override;

 private:
  void mission_complete(Context& ctx, double landing_time);

  const Scenario& sc_;
};

}  // namespace uavwarp::uav
