// An Active Broker cell: local broadcast. Each UAV registers its position with the cell of its
// region every slice; a sender hands its message to every cell within radio range of it, and
// each cell delivers it to those of its own UAVs within range of the sender's position (so
// every receiver gets it exactly once, from its own cell). Unicast messages (dest set) are
// delivered only if the receiver is in range. Requests are handled in (sender, seq) order, so
// the split into cells changes nothing a receiver sees.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "uav/actors/regional_cell.hpp"
#include "uav/common/counters.hpp"
#include "uav/common/messages.hpp"
#include "uav/common/pod_archive.hpp"
#include "uav/scenario/grid.hpp"
#include "uav/scenario/scenario.hpp"
#include "uavwarp/actor.hpp"

namespace uavwarp::uav {

struct BrokerCellState {
  std::vector<BrokerRegistration> homes;
  std::vector<RadioSend> requests;
  bool stopped = false;
  SendCounters sent;
  template <class A>
  void save(A& ar) const {
    save_pod(ar, homes);
    save_pod(ar, requests);
    pod(ar, stopped);
    pod(ar, sent);
  }
  template <class A>
  void load(A& ar) {
    load_pod(ar, homes);
    load_pod(ar, requests);
    pod_in(ar, stopped);
    pod_in(ar, sent);
  }
};

struct DeliverScratch {
  std::vector<Vec2> points;
  BucketIndex index;
  std::vector<std::uint32_t> receivers;
};

class DeliverOutputs {
 public:
  virtual void deliver(std::uint32_t uav, const RadioPayload& p) = 0;

 protected:
  ~DeliverOutputs() = default;
};

// One flush. Sorts `homes` and `requests` in place into their canonical order.
void deliver(std::vector<BrokerRegistration>& homes, std::vector<RadioSend>& requests,
             double radio_range, DeliverScratch& scratch, DeliverOutputs& out);

// The Active Broker's side of a regional cell (regional_cell.hpp).
class BrokerCell {
 public:
  using State = BrokerCellState;
  static constexpr const char* kName = "broker";
  BrokerCell(const Scenario& sc, std::uint32_t) : sc_(sc) {}
  bool take(const Event& ev, State& state);
  void flush(Context& ctx, State& state);

 private:
  const Scenario& sc_;
  DeliverScratch scratch_;
};
using BrokerCellActor = RegionalCellActor<BrokerCell>;

}  // namespace uavwarp::uav
