#include "uav/broker.hpp"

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
  CellOutputs(Context& ctx, const Scenario& sc, SendCounters& sent)
      : ctx_(ctx), sc_(sc), sent_(sent) {}
  void deliver(std::uint32_t uav, const RadioPayload& p) override {
    counted_send(ctx_, sent_, sc_.layout.uav(uav), sc_.dt(), RadioDeliver{p});
  }

 private:
  Context& ctx_;
  const Scenario& sc_;
  SendCounters& sent_;
};

}  // namespace

void BrokerCellActor::init(Context& ctx) {
  counted_send(ctx, state.sent, ctx.self(), 1.5 * sc_.dt(), Flush{});
}

void BrokerCellActor::on_event(Context& ctx, const Event& ev) {
  switch (ev.type()) {
    case kBrokerRegisterMsg:
      state.homes.push_back(ev.as<BrokerRegistration>());
      break;
    case kRadioSendMsg:
      state.requests.push_back(ev.as<RadioSend>());
      break;
    case kFlushMsg: {
      if (state.stopped) break;
      CellOutputs out(ctx, sc_, state.sent);
      deliver(state.homes, state.requests, sc_.p.broker.radio_range, scratch_, out);
      state.homes.clear();
      state.requests.clear();
      counted_send(ctx, state.sent, ctx.self(), sc_.dt(), Flush{});
      break;
    }
    case kMissionCompleteMsg:
      state.stopped = true;
      break;
    default:
      ctx.fail("broker cell " + std::to_string(cell_) + ": unexpected message type " +
               std::to_string(ev.type()));
  }
}

}  // namespace uavwarp::uav
