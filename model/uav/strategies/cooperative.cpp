// Strategy dispatch, what all strategies share, and the self-interested strategy.
#include "uav/strategies/cooperative.hpp"

#include <algorithm>
#include <array>
#include <utility>

#include "uav/common/counters.hpp"
#include "uav/common/value.hpp"

namespace uavwarp::uav {

void UavCtx::radio(RadioPayload p) {
  p.sender = self;
  p.seq = st.radio_seq++;
  const RadioSend m{st.pose.pos, sc.p.broker.radio_range, p};
  bool first = true;
  sc.broker_grid.for_each_within(position(), sc.p.broker.radio_range, [&](std::uint32_t c) {
    counted_send(ctx, st.sent, sc.layout.broker(c), sc.dt(), m, first);
    first = false;
  });
  ++st.sent.radio[static_cast<std::size_t>(p.kind)];
}

void UavCtx::engage(std::int32_t target) {
  if (target == st.engaged) return;
  if (target >= 0 && st.engaged < 0 && st.phase == Phase::mission && !st.plan.resume_set) {
    st.plan.resume_set = true;
    st.plan.resume = position();
  }
  st.engaged = target;
  st.engaged_since = now();
}

bool engaged_done(UavCtx& u) {
  if (u.st.engaged < 0) return false;
  const KnownTarget* k = u.st.known.find(static_cast<std::uint32_t>(u.st.engaged));
  const bool emptied = k == nullptr || !k->live();
  const bool lost = k != nullptr && lost_track(u, *k);
  if (!emptied && !lost) return false;
  if (emptied) {
    ++u.st.served;
    u.ctx.emit(kUavEventChannel, UavEvent{u.self, UavEventKind::served, {}, u.st.engaged});
  }
  u.st.engaged = -1;
  return true;
}

bool lost_track(const UavCtx& u, const KnownTarget& k) {
  return u.now() - k.seen > u.sc.p.uav.target_timeout &&
         u.distance_to(k) < 0.8 * u.sc.p.sensor.radar_range;
}

bool consuming(const UavCtx& u) {
  if (u.st.engaged < 0) return false;
  const KnownTarget* k = u.st.known.find(static_cast<std::uint32_t>(u.st.engaged));
  return k != nullptr && k->live() && u.distance_to(*k) <= u.sc.p.targets.consume_radius;
}

namespace {

// A neighbour's knowledge, heard a radio latency after it was sent. Self-interested UAVs take
// nothing from it: they choose among what their radar sees, whatever others know.
void on_exchange(UavCtx& u, const RadioPayload& p) {
  if (u.sc.p.uav.strategy == Strategy::self_interested) return;
  // The item says when it was heard, not when it was seen: it may only add a target or report
  // one emptied. Had it refreshed what this UAV knows, a stale sighting extrapolated by its
  // velocity would pass for a fresh one, and a UAV chase a mobile target that is not there
  // (team on the paper scenario: ASC 352 -> 483 s, missions up to 6,000 s longer).
  const double when = u.now() - kRadioLatencySlices * u.sc.dt();
  for (std::uint8_t i = 0; i < p.count; ++i) {
    const TargetInfo& it = p.items[i];
    if (KnownTarget* k = u.st.known.find(it.id)) {
      if (!(it.value > 0)) k->set(KnownTarget::kEmptied);
    } else {
      u.st.known.observe(it.id, it, when, u.st.engaged);
    }
  }
  if (u.sc.p.uav.strategy == Strategy::sharing)
    sharing_on_exchange(u, p);
  else
    team_on_exchange(u, p);
}

std::int64_t claimant(const UavCtx& u, const KnownTarget& k) {
  switch (u.sc.p.uav.strategy) {
    case Strategy::sharing:
      return sharing_claimant(u, k);
    case Strategy::team:
      return team_claimant(u, k);
    default:
      return -1;
  }
}

// Section 3.2.2.1: "If a new neighboring UAV is detected, the UAV might exchange some
// information with the new neighboring UAV." What it tells: the targets it knows, those someone
// claims first, then the others with value left, then the emptied ones (so the neighbour does
// not fly to them), each group by id, as many as one radio message holds.
void exchange_with_new_neighbours(UavCtx& u) {
  Neighbours& nb = u.st.neighbours;
  if (nb.met_count == 0) return;
  std::array<std::pair<int, std::uint32_t>, kMaxKnown> order;
  std::size_t n = 0;
  for (std::uint32_t i = 0; i < u.st.known.count; ++i) {
    const KnownTarget& k = u.st.known.items[i];
    // Only what is still worth knowing: a live target seen lately, or an emptied one.
    if (k.live() && u.now() - k.seen > u.sc.p.uav.target_timeout) continue;
    const int rank = !k.live() ? 2 : claimant(u, k) >= 0 ? 0 : 1;
    order[n++] = {rank, i};
  }
  std::sort(order.begin(), order.begin() + n, [&](const auto& a, const auto& b) {
    return a.first != b.first ? a.first < b.first
                              : u.st.known.items[a.second].id < u.st.known.items[b.second].id;
  });
  RadioPayload p;
  p.kind = RadioKind::exchange;
  for (std::size_t i = 0; i < n && p.count < kMaxRadioItems; ++i) {
    const KnownTarget& k = u.st.known.items[order[i].second];
    const std::int64_t c = claimant(u, k);
    p.items[p.count++] = info_of(k, u.now(), c >= 0 ? static_cast<float>(c) : -1.0f);
  }
  for (std::uint8_t m = 0; m < nb.met_count && p.count > 0; ++m) {
    p.dest = nb.met[m];
    u.radio(p);
  }
  nb.met_count = 0;
}

}  // namespace

void coop_on_radio(UavCtx& u, const RadioPayload& p) {
  if (p.kind == RadioKind::exchange) {
    on_exchange(u, p);
    return;
  }
  switch (u.sc.p.uav.strategy) {
    case Strategy::self_interested:
      break;  // deaf by design
    case Strategy::sharing:
      sharing_on_radio(u, p);
      break;
    case Strategy::team:
      team_on_radio(u, p);
      break;
  }
}

void coop_decide(UavCtx& u) {
  switch (u.sc.p.uav.strategy) {
    case Strategy::self_interested:
      self_interested_decide(u);
      break;
    case Strategy::sharing:
      sharing_decide(u);
      break;
    case Strategy::team:
      team_decide(u);
      break;
  }
  if (u.sc.p.uav.exchange_on_meeting) exchange_with_new_neighbours(u);
  for (std::uint32_t i = 0; i < u.st.known.count; ++i)
    u.st.known.items[i].clear(KnownTarget::kFresh);
}

// Approach the best target the radar sees now, whatever the others do; once in consumption
// range, stay until it is empty.
void self_interested_decide(UavCtx& u) {
  engaged_done(u);
  if (consuming(u)) return;
  std::array<Candidate, kMaxKnown> c;
  std::size_t n = 0;
  for (std::uint32_t i = 0; i < u.st.known.count; ++i) {
    const KnownTarget& k = u.st.known.items[i];
    if (u.sensed_now(k) && k.live()) c[n++] = {k.id, k.value, u.distance_to(k)};
  }
  const int best = select_target(std::span(c.data(), n));
  if (best >= 0) u.engage(static_cast<std::int32_t>(c[static_cast<std::size_t>(best)].id));
}

}  // namespace uavwarp::uav
