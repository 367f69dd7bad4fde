#include "uav/actors/broker.hpp"

#include <algorithm>

#include "uavwarp/context.hpp"

namespace uavwarp::uav {

void deliver(std::vector<BrokerRegistration>& homes, std::vector<RadioSend>& requests, double range,
             DeliverScratch& s, DeliverOutputs& out) {
  std::sort(homes.begin(), homes.end(),
            [](const BrokerRegistration& a, const BrokerRegistration& b) { return a.uav < b.uav; });
  std::sort(requests.begin(), requests.end(), [](const RadioSend& a, const RadioSend& b) {
    if (a.payload.sender != b.payload.sender) return a.payload.sender < b.payload.sender;
    return a.payload.seq < b.payload.seq;
  });
  s.points.clear();
  for (const auto& h : homes) s.points.push_back(xy(h.pos));
  s.index.build(s.points, range);
  for (const RadioSend& r : requests) {
    s.receivers.clear();
    s.index.for_each_near(xy(r.sender_pos), [&](std::uint32_t j) {
      const BrokerRegistration& h = homes[j];
      if (h.uav == r.payload.sender) return;
      if (r.payload.dest != kBroadcast && r.payload.dest != h.uav) return;
      if (dist3d(h.pos, r.sender_pos) <= r.range) s.receivers.push_back(j);
    });
    std::sort(s.receivers.begin(), s.receivers.end());
    for (std::uint32_t j : s.receivers) out.deliver(homes[j].uav, r.payload);
  }
}

namespace {

class CellOutputs final : public DeliverOutputs {
 public:
  explicit CellOutputs(CellSender s) : s_(s) {}
  void deliver(std::uint32_t uav, const RadioPayload& p) override {
    s_.send(s_.scenario().layout.uav(uav), RadioDeliver{p});
  }

 private:
  CellSender s_;
};

}  // namespace

bool BrokerCell::take(const Event& ev, State& state) {
  switch (ev.type()) {
    case kBrokerRegisterMsg:
      state.homes.push_back(ev.as<BrokerRegistration>());
      return true;
    case kRadioSendMsg:
      state.requests.push_back(ev.as<RadioSend>());
      return true;
    default:
      return false;
  }
}

void BrokerCell::flush(Context& ctx, State& state) {
  CellOutputs out(CellSender(ctx, sc_, state.sent));
  deliver(state.homes, state.requests, sc_.p.broker.radio_range, scratch_, out);
  state.homes.clear();
  state.requests.clear();
}

}  // namespace uavwarp::uav
