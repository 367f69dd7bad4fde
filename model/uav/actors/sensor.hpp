// A Sensor Simulator cell. Every object registers its position each slice with each cell
// whose region lies within radar range of it (static objects once, and again on change), so a
// cell knows every object within radar range of any UAV or target inside its region. Half a
// slice later it flushes: it reports to each UAV of its region the objects within its radar
// range, tells each target of its region how many UAVs are consuming it, and records
// collisions. Reports are sorted canonically (priority, distance, id), so the contents do not
// depend on how the area is split into cells.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "uav/actors/regional_cell.hpp"
#include "uav/common/counters.hpp"
#include "uav/common/messages.hpp"
#include "uav/common/pod_archive.hpp"
#include "uav/output/records.hpp"
#include "uav/scenario/grid.hpp"
#include "uav/scenario/scenario.hpp"
#include "uavwarp/actor.hpp"

namespace uavwarp::uav {

struct SensorCellState {
  std::vector<Registration> current;     // this slice's registrations
  std::vector<Registration> persistent;  // static objects, sorted by (kind, id)
  bool stopped = false;
  SendCounters sent;
  template <class A>
  void save(A& ar) const {
    save_pod(ar, current);
    save_pod(ar, persistent);
    pod(ar, stopped);
    pod(ar, sent);
  }
  template <class A>
  void load(A& ar) {
    load_pod(ar, current);
    load_pod(ar, persistent);
    pod_in(ar, stopped);
    pod_in(ar, sent);
  }
};

class SenseOutputs {
 public:
  virtual void report(std::uint32_t uav, const SensorReport& r) = 0;
  virtual void target(std::uint32_t target, const TargetUpdate& u) = 0;
  virtual void collision(const CollisionRecord& c) = 0;

 protected:
  ~SenseOutputs() = default;
};

// Reused buffers of one cell's flush; hold nothing between flushes.
struct SenseScratch {
  struct Hit {
    int priority;
    double distance;
    std::uint32_t object;
  };
  std::vector<const Registration*> objects;
  std::vector<Vec2> points;
  BucketIndex index;
  std::vector<Hit> hits;
  std::vector<std::uint32_t> servers;
};

// One flush: `persistent` and `current` are the cell's registrations; obs_time is the slice
// they describe.
void sense(const Scenario& sc, std::span<const Registration> persistent,
           std::span<const Registration> current, double obs_time, SenseScratch& scratch,
           SenseOutputs& out);

// The Sensor Simulator's side of a regional cell (regional_cell.hpp).
class SensorCell {
 public:
  using State = SensorCellState;
  static constexpr const char* kName = "sensor";
  SensorCell(const Scenario& sc, std::uint32_t) : sc_(sc) {}
  bool take(const Event& ev, State& state);
  void flush(Context& ctx, State& state);

 private:
  const Scenario& sc_;
  SenseScratch scratch_;
};
using SensorCellActor = RegionalCellActor<SensorCell>;

}  // namespace uavwarp::uav
