// The Air Base System: one runway per air base, shared by take-offs and landings. A request
// gets the first free slot (take-offs abs.takeoff_separation apart, landings
// abs.landing_separation apart, slots on whole slices); the clearance arrives at the slot and
// the UAV waits for it (its navigation time runs meanwhile). When the last UAV has landed the
// ABS tells every clocked actor to stop, so the run ends with the mission. External vehicles
// (feed/) get slots at the first base like UAVs; one that is lost is a failed UAV: counted, and
// its slot given back when it is still to come and no later one was given after it.
#pragma once

#include <array>
#include <cstdint>

#include "uav/common/counters.hpp"
#include "uav/scenario/scenario.hpp"
#include "uavwarp/actor.hpp"

namespace uavwarp::uav {

inline constexpr std::size_t kMaxBases = 256;

inline constexpr std::size_t kMaxExternals = 64;  // feed.vehicles' bound

// An external vehicle's latest runway slot, so that the slot can be given back if it is lost.
struct ExternalSlot {
  double slot = -1;        // < 0: none
  double free_before = 0;  // the runway's next free time before the slot was given
  double free_after = 0;   // ... and after
};

struct AbsState {
  std::array<double, kMaxBases> runway_free{};
  std::uint32_t takeoffs = 0, landings = 0;
  std::uint32_t failed = 0;  // external vehicles lost
  std::uint32_t slots_released = 0;
  std::array<ExternalSlot, kMaxExternals> external{};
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
  void note_external(std::uint32_t uav, std::uint32_t base, double slot, double before);

  const Scenario& sc_;
};

}  // namespace uavwarp::uav
