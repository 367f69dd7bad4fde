// Team-based coordination with the Contract Net protocol (section 4.3; leveled commitment from
// section 7). A UAV that detects more than one target becomes a group leader: it keeps the one
// with the best attractive force and offers the others to its neighbours (call for proposals).
// Every UAV that hears the call bids, busy or not, with where it is and when and where it will
// be free (its queue: flight to and consumption of what it holds); nobody waits for an answer.
// When team.bid_window has passed the leader awards each target, to one or up to
// team.max_uavs_per_target UAVs, by distance or by the queue-aware cost (team.award); targets
// no one bid on stay with the leader. Members report new targets to their leader, who offers
// them in its next call; a member secedes when its target is consumed. With leveled commitment
// the leader reconsiders awards not yet reached when a member becomes free, and a member may
// leave its target for a better one it finds, in both cases only when the gain exceeds
// team.decommit_penalty. Reservations (a leader's targets, announced in its calls) expire after
// team.managed_timeout, so a lost leader blocks no one for longer.
#include <algorithm>
#include <array>
#include <limits>

#include "uav/common/value.hpp"
#include "uav/strategies/cooperative.hpp"

namespace uavwarp::uav {
namespace {

constexpr std::uint32_t kNobody = 0xFFFFFFFFu;
// A bid's first item describes the bidder: x, y where it is; vx, vy where it will be free;
// cost: in how many seconds; value: how many more targets it can take.
constexpr std::uint32_t kBidSelf = 0xFFFFFFFFu;
// A call's item costs: kept by the leader's team (reserved, not up for bids), reopened (awarded,
// up for bids again under leveled commitment), or 0 (up for bids).
constexpr float kKept = -1.0f;
constexpr float kReopened = -2.0f;
constexpr float kInf = std::numeric_limits<float>::infinity();

template <std::size_t N>
int index_of(const std::array<std::uint32_t, N>& a, std::uint8_t n, std::uint32_t id) {
  const auto it = std::find(a.begin(), a.begin() + n, id);
  return it == a.begin() + n ? -1 : static_cast<int>(it - a.begin());
}
template <std::size_t N>
bool contains(const std::array<std::uint32_t, N>& a, std::uint8_t n, std::uint32_t id) {
  return index_of(a, n, id) >= 0;
}
template <std::size_t N>
void remove_item(std::array<std::uint32_t, N>& a, std::uint8_t& n, std::uint32_t id) {
  auto end = std::remove(a.begin(), a.begin() + n, id);
  n = static_cast<std::uint8_t>(end - a.begin());
}

double heard_at(const UavCtx& u) {
  return u.now() - kRadioLatencySlices * u.sc.dt();
}

bool managed_by_other(const UavCtx& u, const KnownTarget& k) {
  return k.has(KnownTarget::kManaged) && k.other != u.self &&
         u.now() - k.other_time <= u.sc.p.team.managed_timeout;
}

void manage(KnownTarget& k, std::uint32_t leader, double now) {
  k.set(KnownTarget::kManaged);
  k.other = leader;
  k.other_time = now;
}

bool is_engaged(const UavCtx& u, std::uint32_t target) {
  return u.st.engaged == static_cast<std::int32_t>(target);
}

// How long `servers` UAVs take to consume `value` together (n_j(t) only counts when the
// target value function uses it).
double consumption(const UavCtx& u, double value, std::uint32_t servers) {
  const double n = u.sc.p.targets.count_uavs ? std::max(servers, 1u) : 1.0;
  return value / (u.sc.p.targets.discount * n);
}

int held_index(const TeamState& t, std::uint32_t target) {
  return index_of(t.held, t.held_count, target);
}

bool hold(UavCtx& u, std::uint32_t target, std::uint32_t leader, std::uint32_t servers) {
  TeamState& t = u.st.team;
  if (const int i = held_index(t, target); i >= 0) {
    t.held_leader[static_cast<std::size_t>(i)] = leader;
    t.held_servers[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(servers);
    return true;
  }
  if (t.held_count == kMaxHeld) return false;
  t.held[t.held_count] = target;
  t.held_leader[t.held_count] = leader;
  t.held_servers[t.held_count++] = static_cast<std::uint8_t>(servers);
  return true;
}

void unhold(UavCtx& u, std::uint32_t target) {
  TeamState& t = u.st.team;
  const int i = held_index(t, target);
  if (i < 0) return;
  for (std::size_t j = static_cast<std::size_t>(i); j + 1 < t.held_count; ++j) {
    t.held[j] = t.held[j + 1];
    t.held_leader[j] = t.held_leader[j + 1];
    t.held_servers[j] = t.held_servers[j + 1];
  }
  --t.held_count;
  if (is_engaged(u, target)) u.engage(-1);
}

std::uint8_t own_held(const UavCtx& u) {
  const TeamState& t = u.st.team;
  return static_cast<std::uint8_t>(
      std::count(t.held_leader.begin(), t.held_leader.begin() + t.held_count, u.self));
}

// The queue: the engaged target first, then the others by attractive force from where the UAV
// will be, each reached at the UAV's speed and consumed by the servers sent to it.
struct Busy {
  double free_time = 0;  // s from now
  Vec2 free_pos;
  double arrival = -1;  // s from now at `until`, if held
};
Busy busy(const UavCtx& u, std::uint32_t until = kNobody) {
  const TeamState& t = u.st.team;
  Busy b{0.0, u.position(), -1.0};
  std::array<bool, kMaxHeld> done{};
  for (std::uint8_t step = 0; step < t.held_count; ++step) {
    int next = -1;
    double best = -1;
    for (std::uint8_t i = 0; i < t.held_count; ++i) {
      if (done[i]) continue;
      const KnownTarget* k = u.st.known.find(t.held[i]);
      if (k == nullptr) continue;
      const double f = step == 0 && is_engaged(u, t.held[i])
                           ? std::numeric_limits<double>::infinity()
                           : attractive_force(k->value, dist2d(b.free_pos, k->predicted(u.now())));
      if (f > best) {
        best = f;
        next = i;
      }
    }
    if (next < 0) break;
    done[static_cast<std::size_t>(next)] = true;
    const KnownTarget& k = *u.st.known.find(t.held[static_cast<std::size_t>(next)]);
    const Vec2 at = k.predicted(u.now());
    b.free_time += dist2d(b.free_pos, at) / u.sc.p.uav.speed;
    if (t.held[static_cast<std::size_t>(next)] == until) b.arrival = b.free_time;
    b.free_time += consumption(u, k.value, t.held_servers[static_cast<std::size_t>(next)]);
    b.free_pos = at;
  }
  return b;
}

void unicast(UavCtx& u, RadioKind kind, std::uint32_t dest, std::uint32_t subject,
             const TargetInfo* items, std::uint8_t count) {
  RadioPayload p;
  p.kind = kind;
  p.dest = dest;
  p.subject = subject;
  p.count = count;
  std::copy(items, items + count, p.items.begin());
  u.radio(p);
}

// subject 0: done (consumed); 1: given back (declined, decommitted, lost): the team's again.
void secede(UavCtx& u, std::uint32_t leader, std::uint32_t target, bool give_back) {
  TargetInfo t{};
  t.id = target;
  if (const KnownTarget* k = u.st.known.find(target)) t = info_of(*k, u.now());
  unicast(u, RadioKind::secede, leader, give_back ? 1u : 0u, &t, 1);
}

bool assigned(const TeamState& t, std::uint32_t target) {
  return contains(t.member_target, t.member_count, target);
}

void remove_member(TeamState& t, std::uint32_t member, std::uint32_t target) {
  for (std::uint8_t m = 0; m < t.member_count; ++m) {
    if (t.member[m] != member || t.member_target[m] != target) continue;
    for (std::size_t j = m; j + 1 < t.member_count; ++j) {
      t.member[j] = t.member[j + 1];
      t.member_target[j] = t.member_target[j + 1];
      t.member_arrival[j] = t.member_arrival[j + 1];
    }
    --t.member_count;
    return;
  }
}

void add_pending(UavCtx& u, std::uint32_t target) {
  TeamState& t = u.st.team;
  if (held_index(t, target) >= 0 || contains(t.pending, t.pending_count, target) ||
      assigned(t, target) || t.pending_count == kMaxPending)
    return;
  t.pending[t.pending_count++] = target;
}

bool live(UavCtx& u, std::uint32_t target) {
  const KnownTarget* k = u.st.known.find(target);
  return k != nullptr && k->live();
}

// An award is worth reconsidering only if a new server could reach the target more than the
// penalty sooner than the holder: not once the holder is that close to it.
bool reopenable(const UavCtx& u, double arrival_abs) {
  return arrival_abs - u.now() > u.sc.p.team.decommit_penalty;
}

// One call: the leader's engaged target (kept), the pending targets (up for bids), under
// leveled commitment the awards not yet reached (reopened), then the rest of the team's
// targets (kept: the call refreshes every reservation).
void call_for_proposals(UavCtx& u, bool reopen) {
  TeamState& t = u.st.team;
  const double now = u.now();
  RadioPayload p;
  p.kind = RadioKind::cfp;
  p.subject = u.self;
  t.announced_count = 0;
  auto add = [&](std::uint32_t id, float cost) {
    const KnownTarget* k = u.st.known.find(id);
    if (k == nullptr || !k->live() || p.count == kMaxRadioItems) return false;
    p.items[p.count++] = info_of(*k, now, cost);
    return true;
  };
  auto announce = [&](std::uint32_t id, std::uint32_t holder, double arrival) {
    if (!add(id, holder == kNobody ? 0.0f : kReopened)) return;
    t.announced[t.announced_count] = id;
    t.announced_holder[t.announced_count] = holder;
    t.announced_arrival[t.announced_count++] = arrival;
  };
  if (u.st.engaged >= 0) {
    const int h = held_index(t, static_cast<std::uint32_t>(u.st.engaged));
    if (h >= 0 && t.held_leader[static_cast<std::size_t>(h)] == u.self)
      add(static_cast<std::uint32_t>(u.st.engaged), kKept);
  }
  for (std::uint8_t i = 0; i < t.pending_count; ++i) announce(t.pending[i], kNobody, 0.0);
  std::array<bool, kMaxHeld> held_sent{};
  std::array<bool, kMaxMembers> member_sent{};
  if (reopen && u.sc.p.team.commitment == Commitment::leveled) {
    for (std::uint8_t m = 0; m < t.member_count; ++m)
      if (reopenable(u, t.member_arrival[m]) &&
          !contains(t.announced, t.announced_count, t.member_target[m])) {
        announce(t.member_target[m], t.member[m], t.member_arrival[m]);
        member_sent[m] = true;
      }
    for (std::uint8_t i = 0; i < t.held_count; ++i) {
      if (t.held_leader[i] != u.self || is_engaged(u, t.held[i])) continue;
      const double arrival = now + busy(u, t.held[i]).arrival;
      if (reopenable(u, arrival)) {
        announce(t.held[i], u.self, arrival);
        held_sent[i] = true;
      }
    }
  }
  for (std::uint8_t i = 0; i < t.held_count; ++i)
    if (t.held_leader[i] == u.self && !is_engaged(u, t.held[i]) && !held_sent[i])
      add(t.held[i], kKept);
  for (std::uint8_t m = 0; m < t.member_count; ++m)
    if (!member_sent[m] && !contains(t.announced, t.announced_count, t.member_target[m]))
      add(t.member_target[m], kKept);
  t.last_refresh = now;
  if (p.count == 0) return;
  u.radio(p);
  if (t.announced_count == 0) return;  // reservations only: no bids to wait for
  ++t.counts.calls;
  t.bid_count = 0;
  t.cfp_deadline = now + u.sc.p.team.bid_window;
  t.last_cfp = now;
}

// Completion time of a target of `value` that UAVs reach at `arrival` (s from now, ascending):
// value = d * sum_i max(0, T - a_i) with n_j(t) counted, or T = a_1 + value / d without.
double completion(const UavCtx& u, const std::array<double, kMaxServers>& arrival, std::uint32_t n,
                  double value) {
  const double d = u.sc.p.targets.discount;
  if (!u.sc.p.targets.count_uavs) return arrival[0] + value / d;
  double sum = 0;
  for (std::uint32_t m = 1; m <= n; ++m) {
    sum += arrival[m - 1];
    const double t = (value / d + sum) / m;
    if (m == n || t <= arrival[m]) return t;
  }
  return arrival[0] + value / d;
}

// The award: the cheapest (server, target) pair first, repeatedly. A server is a bidder or,
// with team.leader_bids, the leader itself. "distance": the flight from where the server is
// now, one target per server per call (a distance says nothing about what it already holds);
// "queue-aware": the time until it is free plus the flight from there, and a server may win
// several targets, each adding to its queue. Up to team.max_uavs_per_target servers go to one
// target, another one only while the time it saves on the target's completion exceeds its
// flight there. A reopened target moves only when the new server reaches it more than
// team.decommit_penalty sooner than its holder.
void award_round(UavCtx& u) {
  TeamState& t = u.st.team;
  const TeamParams& tp = u.sc.p.team;
  const double now = u.now(), speed = u.sc.p.uav.speed;
  const bool queue_aware = tp.award == Award::queue_aware;
  // Servers: the bidders, then (index bid_count) the leader itself if it competes.
  const std::uint8_t nb = t.bid_count;
  const std::uint8_t ns = static_cast<std::uint8_t>(nb + (tp.leader_bids ? 1 : 0));
  std::array<std::uint32_t, kMaxBids + 1> id{};
  std::array<Vec2, kMaxBids + 1> pos{}, free_pos{};
  std::array<double, kMaxBids + 1> free_time{};
  std::array<int, kMaxBids + 1> slots{}, got{};
  std::array<std::uint16_t, kMaxBids + 1> mask{};
  for (std::uint8_t b = 0; b < nb; ++b) {
    id[b] = t.bidder[b];
    pos[b] = t.bid_pos[b];
    free_pos[b] = t.bid_free_pos[b];
    free_time[b] = t.bid_free_time[b];
    slots[b] = t.bid_slots[b];
    mask[b] = t.bid_mask[b];
  }
  if (tp.leader_bids) {
    const Busy me = busy(u);
    id[nb] = u.self;
    pos[nb] = u.position();
    free_pos[nb] = me.free_pos;
    free_time[nb] = me.free_time;
    slots[nb] = static_cast<int>(kMaxHeld - t.held_count);
    mask[nb] = 0xFFFF;
  }
  const std::uint8_t na = t.announced_count;
  std::array<Vec2, kMaxRadioItems> at{};
  std::array<double, kMaxRadioItems> value{};
  std::array<bool, kMaxRadioItems> decided{};
  for (std::uint8_t j = 0; j < na; ++j) {
    const KnownTarget* k = u.st.known.find(t.announced[j]);
    decided[j] = k == nullptr || !k->live();
    if (decided[j]) continue;
    at[j] = k->predicted(now);
    value[j] = k->value;
  }
  auto flight = [&](std::uint8_t b, std::uint8_t j) {
    return dist2d(queue_aware ? free_pos[b] : pos[b], at[j]) / speed;
  };
  auto cost = [&](std::uint8_t b, std::uint8_t j) {
    return (queue_aware ? free_time[b] : 0.0) + flight(b, j);
  };
  auto eligible = [&](std::uint8_t b, std::uint8_t j) {
    return (mask[b] >> j & 1u) != 0 && slots[b] > 0 && (queue_aware || got[b] == 0) &&
           id[b] != t.announced_holder[j];
  };
  // Per server, the targets it won this round (and how many servers each got).
  std::array<std::array<TargetInfo, kMaxRadioItems>, kMaxBids + 1> won{};
  std::array<std::uint8_t, kMaxBids + 1> won_count{};
  std::array<bool, kMaxRadioItems> given{};
  for (;;) {
    double best = kInf;
    int bb = -1, bj = -1;
    for (std::uint8_t j = 0; j < na; ++j) {
      if (decided[j]) continue;
      for (std::uint8_t b = 0; b < ns; ++b) {
        if (!eligible(b, j)) continue;
        const double c = cost(b, j);
        if (c < best || (c == best && id[b] < id[static_cast<std::size_t>(bb)])) {
          best = c;
          bb = b;
          bj = j;
        }
      }
    }
    if (bj < 0) break;
    const auto j = static_cast<std::uint8_t>(bj);
    decided[j] = true;
    const std::uint32_t holder = t.announced_holder[j];
    if (holder != kNobody && !(best + tp.decommit_penalty < t.announced_arrival[j] - now))
      continue;  // its holder stays: the gain does not pay the penalty
    // The team for this target: the best server, then more while each pays for its flight.
    std::array<std::uint8_t, kMaxServers> team{};
    std::array<double, kMaxServers> arrival{};
    std::uint32_t n = 1;
    team[0] = static_cast<std::uint8_t>(bb);
    arrival[0] = best;
    std::array<bool, kMaxBids + 1> in{};
    in[static_cast<std::size_t>(bb)] = true;
    // (the config bounds the key by kMaxServers; the min lets the compiler see it)
    const std::uint32_t most = std::min<std::uint32_t>(tp.max_uavs_per_target, kMaxServers);
    while (n < most) {
      int cb = -1;
      double cc = kInf;
      for (std::uint8_t b = 0; b < ns; ++b) {
        if (in[b] || !eligible(b, j)) continue;
        const double c = cost(b, j);
        if (c < cc || (c == cc && id[b] < id[static_cast<std::size_t>(cb)])) {
          cc = c;
          cb = b;
        }
      }
      if (cb < 0) break;
      std::array<double, kMaxServers> more = arrival;  // arrival is sorted: insert cc in order
      std::uint32_t k = n;
      for (; k > 0 && more[k - 1] > cc; --k) more[k] = more[k - 1];
      more[k] = cc;
      const double saved =
          completion(u, arrival, n, value[j]) - completion(u, more, n + 1, value[j]);
      if (!(saved > flight(static_cast<std::uint8_t>(cb), j))) break;
      team[n++] = static_cast<std::uint8_t>(cb);
      arrival = more;
      in[static_cast<std::size_t>(cb)] = true;
    }
    const double done = completion(u, arrival, n, value[j]);
    const std::uint32_t target = t.announced[j];
    for (std::uint32_t i = 0; i < n; ++i) {
      const std::uint8_t b = team[i];
      const double reach = cost(b, j);
      free_time[b] = done;
      free_pos[b] = at[j];
      --slots[b];
      ++got[b];
      TargetInfo info = info_of(*u.st.known.find(target), now, static_cast<float>(n));
      won[b][won_count[b]++] = info;
      if (id[b] != u.self && t.member_count < kMaxMembers) {
        t.member[t.member_count] = id[b];
        t.member_target[t.member_count] = target;
        t.member_arrival[t.member_count++] = now + reach;
      }
    }
    given[j] = true;
    if (holder != kNobody) {
      ++t.counts.reassignments;
      if (holder == u.self) {
        unhold(u, target);
      } else {
        remove_member(t, holder, target);
        const TargetInfo info = info_of(*u.st.known.find(target), now);
        unicast(u, RadioKind::revoke, holder, u.self, &info, 1);
      }
    }
  }
  for (std::uint8_t b = 0; b < ns; ++b) {
    if (id[b] == u.self) {
      for (std::uint8_t i = 0; i < won_count[b]; ++i)
        hold(u, won[b][i].id, u.self, static_cast<std::uint32_t>(won[b][i].cost));
    } else if (won_count[b] > 0) {
      unicast(u, RadioKind::award, id[b], u.self, won[b].data(), won_count[b]);
      t.counts.awards += won_count[b];
    } else {
      unicast(u, RadioKind::reject, id[b], u.self, nullptr, 0);
    }
  }
  // What no one took stays with the leader: the paper's leader handles its targets "together
  // with" its neighbours, not only through them.
  for (std::uint8_t j = 0; j < na; ++j) {
    if (t.announced_holder[j] != kNobody) continue;
    const std::uint32_t target = t.announced[j];
    remove_item(t.pending, t.pending_count, target);
    if (!given[j] && live(u, target)) hold(u, target, u.self, 1);
  }
  t.bid_count = 0;
  t.announced_count = 0;
  t.cfp_deadline = -1;
}

// The live targets the radar sees now that no other team has reserved and this UAV does not
// hold, best attractive force first.
std::size_t free_candidates(const UavCtx& u, std::array<Candidate, kMaxKnown>& c) {
  std::size_t n = 0;
  for (std::uint32_t i = 0; i < u.st.known.count; ++i) {
    const KnownTarget& k = u.st.known.items[i];
    if (u.sensed_now(k) && k.live() && !managed_by_other(u, k) && held_index(u.st.team, k.id) < 0)
      c[n++] = {k.id, k.value, u.distance_to(k)};
  }
  std::sort(c.begin(), c.begin() + n, [](const Candidate& a, const Candidate& b) {
    const double fa = attractive_force(a.value, a.distance),
                 fb = attractive_force(b.value, b.distance);
    return fa != fb ? fa > fb : a.id < b.id;
  });
  return n;
}

void lead(UavCtx& u) {
  TeamState& t = u.st.team;
  const TeamParams& tp = u.sc.p.team;
  const double now = u.now();
  for (std::uint8_t i = 0; i < t.pending_count;) {
    if (!live(u, t.pending[i]))
      remove_item(t.pending, t.pending_count, t.pending[i]);
    else
      ++i;
  }
  for (std::uint8_t m = 0; m < t.member_count;) {
    if (!live(u, t.member_target[m]))
      remove_member(t, t.member[m], t.member_target[m]);
    else
      ++m;
  }
  // The leader's own detections join the team's work.
  for (std::uint32_t i = 0; i < u.st.known.count; ++i) {
    const KnownTarget& k = u.st.known.items[i];
    if (k.has(KnownTarget::kFresh) && k.live() && !managed_by_other(u, k)) add_pending(u, k.id);
  }
  if (t.cfp_deadline >= 0 && now >= t.cfp_deadline) award_round(u);
  if (t.cfp_deadline < 0) {
    const bool may_call = now - t.last_cfp >= tp.cfp_interval;
    if (may_call && t.pending_count > 0) {
      call_for_proposals(u, t.reopen);
      t.reopen = false;
    } else if (may_call && t.reopen) {
      call_for_proposals(u, true);
      t.reopen = false;
    } else if (now - t.last_refresh >= tp.managed_timeout / 2 &&
               (own_held(u) > 0 || t.member_count > 0)) {
      call_for_proposals(u, false);
    }
  }
  if (own_held(u) == 0 && t.pending_count == 0 && t.cfp_deadline < 0 && t.member_count == 0)
    t.leading = false;  // nothing left to lead
}

// Starts a team of its own: no members or pending targets yet, and `first` held (and reserved)
// by itself, as every leader holds the target it keeps.
void lead_with(UavCtx& u, std::uint32_t first) {
  TeamState& t = u.st.team;
  t.leading = true;
  t.member_count = 0;
  t.pending_count = 0;
  t.last_cfp = t.last_refresh = -1e300;
  hold(u, first, u.self, 1);
  u.engage(static_cast<std::int32_t>(first));
}

void become_leader(UavCtx& u, const std::array<Candidate, kMaxKnown>& c, std::size_t n) {
  u.st.team.reopen = false;
  lead_with(u, c[0].id);
  for (std::size_t i = 1; i < n; ++i) add_pending(u, c[i].id);
  call_for_proposals(u, false);
}

void decline(UavCtx& u, std::uint32_t leader, std::uint32_t target) {
  secede(u, leader, target, true);
  ++u.st.team.counts.declines;
}

bool bid_recent(const UavCtx& u, std::uint32_t leader) {
  const TeamState& t = u.st.team;
  for (std::size_t i = 0; i < kMaxCallsIn; ++i)
    if (t.bid_leader[i] == leader && t.bid_time[i] >= 0 &&
        u.now() - t.bid_time[i] <= u.sc.p.team.award_timeout)
      return true;
  return false;
}

void bid(UavCtx& u, std::uint8_t call) {
  TeamState& t = u.st.team;
  const std::uint32_t leader = t.call_leader[call];
  if (leader == u.self || t.held_count == kMaxHeld) return;
  RadioPayload p;
  p.kind = RadioKind::bid;
  p.dest = leader;
  p.subject = leader;
  const Busy b = busy(u);
  TargetInfo& me = p.items[p.count++];
  me.id = kBidSelf;
  me.x = static_cast<float>(u.position().x);
  me.y = static_cast<float>(u.position().y);
  me.vx = static_cast<float>(b.free_pos.x);
  me.vy = static_cast<float>(b.free_pos.y);
  me.cost = static_cast<float>(b.free_time);
  me.value = static_cast<float>(kMaxHeld - t.held_count);
  for (std::uint8_t i = 0; i < t.call_count[call] && p.count < kMaxRadioItems; ++i) {
    const TargetInfo& it = t.call_items[call][i];
    if (it.cost == kKept || held_index(t, it.id) >= 0 || !live(u, it.id)) continue;
    p.items[p.count++] = it;
  }
  if (p.count == 1) return;
  u.radio(p);
  ++t.counts.bids;
  // Remember the call answered, in place of the oldest record.
  std::size_t slot = 0;
  for (std::size_t i = 0; i < kMaxCallsIn; ++i) {
    if (t.bid_leader[i] == leader) {
      slot = i;
      break;
    }
    if (t.bid_time[i] < t.bid_time[slot]) slot = i;
  }
  t.bid_leader[slot] = leader;
  t.bid_time[slot] = u.now();
}

// Under leveled commitment a member may leave the target it was given for one it has just
// found with a better attractive force, if it reaches it more than the penalty sooner.
void maybe_decommit(UavCtx& u) {
  TeamState& t = u.st.team;
  if (u.sc.p.team.commitment != Commitment::leveled || u.st.engaged < 0 || consuming(u)) return;
  const auto target = static_cast<std::uint32_t>(u.st.engaged);
  const int h = held_index(t, target);
  if (h < 0 || t.held_leader[static_cast<std::size_t>(h)] == u.self) return;
  const KnownTarget* e = u.st.known.find(target);
  if (e == nullptr) return;
  std::array<Candidate, kMaxKnown> c;
  const std::size_t n = free_candidates(u, c);
  if (n == 0) return;
  const KnownTarget* x = u.st.known.find(c[0].id);
  if (!x->has(KnownTarget::kFresh)) return;
  const double de = u.distance_to(*e);
  const double gain = (de - c[0].distance) / u.sc.p.uav.speed;
  if (!(attractive_force(c[0].value, c[0].distance) > attractive_force(e->value, de)) ||
      !(gain > u.sc.p.team.decommit_penalty))
    return;
  secede(u, t.held_leader[static_cast<std::size_t>(h)], target, true);
  ++t.counts.decommits;
  unhold(u, target);
  // It now serves what it found as a team of its own, and reserves it like any leader.
  lead_with(u, c[0].id);
  call_for_proposals(u, false);
}

// The leader whose team this UAV serves in (the engaged target's, else the first held), or
// kNobody.
std::uint32_t my_leader(const UavCtx& u) {
  const TeamState& t = u.st.team;
  if (u.st.engaged >= 0) {
    const int h = held_index(t, static_cast<std::uint32_t>(u.st.engaged));
    if (h >= 0 && t.held_leader[static_cast<std::size_t>(h)] != u.self)
      return t.held_leader[static_cast<std::size_t>(h)];
  }
  for (std::uint8_t i = 0; i < t.held_count; ++i)
    if (t.held_leader[i] != u.self) return t.held_leader[i];
  return kNobody;
}

}  // namespace

void team_on_radio(UavCtx& u, const RadioPayload& p) {
  TeamState& t = u.st.team;
  const double now = u.now();
  switch (p.kind) {
    case RadioKind::cfp:
      for (std::uint8_t i = 0; i < p.count; ++i) {
        const TargetInfo& it = p.items[i];
        KnownTarget& k = u.st.known.observe(it.id, it, heard_at(u), u.st.engaged);
        const int h = held_index(t, it.id);
        // Two teams claim one target: the lower-id leader keeps it.
        if (p.sender < u.self) {
          if (h >= 0 && t.held_leader[static_cast<std::size_t>(h)] == u.self &&
              !(is_engaged(u, it.id) && consuming(u)))
            unhold(u, it.id);
          remove_item(t.pending, t.pending_count, it.id);
        }
        if (held_index(t, it.id) < 0 && (!managed_by_other(u, k) || p.sender <= k.other))
          manage(k, p.sender, now);
      }
      if (t.calls_in < kMaxCallsIn) {
        t.call_leader[t.calls_in] = p.sender;
        t.call_count[t.calls_in] = p.count;
        std::copy(p.items.begin(), p.items.begin() + p.count, t.call_items[t.calls_in].begin());
        ++t.calls_in;
      }
      break;
    case RadioKind::bid:
      if (t.leading && t.cfp_deadline >= 0 && p.subject == u.self && t.bid_count < kMaxBids &&
          p.count > 0 && p.items[0].id == kBidSelf) {
        const std::uint8_t b = t.bid_count++;
        const TargetInfo& me = p.items[0];
        t.bidder[b] = p.sender;
        t.bid_pos[b] = {me.x, me.y};
        t.bid_free_pos[b] = {me.vx, me.vy};
        t.bid_free_time[b] = me.cost;
        t.bid_slots[b] = static_cast<std::uint8_t>(me.value);
        t.bid_mask[b] = 0;
        for (std::uint8_t j = 0; j < t.announced_count; ++j)
          for (std::uint8_t i = 1; i < p.count; ++i)
            if (p.items[i].id == t.announced[j])
              t.bid_mask[b] = static_cast<std::uint16_t>(t.bid_mask[b] | (1u << j));
      }
      break;
    case RadioKind::award:
      for (std::uint8_t i = 0; i < p.count && t.awards_in < kMaxAwardsIn; ++i) {
        u.st.known.observe(p.items[i].id, p.items[i], heard_at(u), u.st.engaged);
        t.award_leader[t.awards_in] = p.sender;
        t.award_target[t.awards_in] = p.items[i].id;
        t.award_servers[t.awards_in++] =
            static_cast<std::uint8_t>(std::max(1.0f, std::min(p.items[i].cost, 8.0f)));
      }
      break;
    case RadioKind::reject:
      for (std::size_t i = 0; i < kMaxCallsIn; ++i)
        if (t.bid_leader[i] == p.sender) t.bid_time[i] = -1;
      break;
    case RadioKind::revoke:
      if (p.count > 0 && t.revokes_in < kMaxRevokesIn) {
        t.revoke_leader[t.revokes_in] = p.sender;
        t.revoke_target[t.revokes_in++] = p.items[0].id;
      }
      break;
    case RadioKind::report:
      for (std::uint8_t i = 0; i < p.count; ++i) {
        KnownTarget& k = u.st.known.observe(p.items[i].id, p.items[i], heard_at(u), u.st.engaged);
        if (t.leading && k.live()) add_pending(u, k.id);
      }
      break;
    case RadioKind::secede:
      if (t.leading && p.count > 0) {
        const std::uint32_t target = p.items[0].id;
        remove_member(t, p.sender, target);
        if (p.subject == 1) {
          if (live(u, target)) add_pending(u, target);
        } else {
          t.reopen = true;  // a member is free: under leveled commitment, reconsider
        }
      }
      break;
    default:
      break;
  }
}

// What another UAV told this one on meeting: its claims become reservations here, as a call's
// would (the lower id keeps a target both hold).
void team_on_exchange(UavCtx& u, const RadioPayload& p) {
  TeamState& t = u.st.team;
  for (std::uint8_t i = 0; i < p.count; ++i) {
    const TargetInfo& it = p.items[i];
    if (it.cost < 0) continue;
    const auto claimant = static_cast<std::uint32_t>(it.cost);
    if (claimant == u.self) continue;
    KnownTarget* k = u.st.known.find(it.id);
    if (k == nullptr || !k->live()) continue;
    const int h = held_index(t, it.id);
    if (h >= 0) {
      if (claimant < u.self && t.held_leader[static_cast<std::size_t>(h)] == u.self &&
          !(is_engaged(u, it.id) && consuming(u)))
        unhold(u, it.id);
      else
        continue;
    }
    remove_item(t.pending, t.pending_count, it.id);
    if (!managed_by_other(u, *k) || claimant <= k->other) manage(*k, claimant, u.now());
  }
}

// What this UAV tells a UAV it meets that it claims: first-hand claims only, the targets it
// holds or leads (itself). Passing on other teams' reservations would renew them at every
// meeting, so that a lost leader's targets could stay reserved for ever.
std::int64_t team_claimant(const UavCtx& u, const KnownTarget& k) {
  const TeamState& t = u.st.team;
  if (held_index(t, k.id) >= 0 || contains(t.pending, t.pending_count, k.id) || assigned(t, k.id))
    return u.self;
  return -1;
}

void team_leave(UavCtx& u) {
  TeamState& t = u.st.team;
  for (std::uint8_t i = 0; i < t.held_count; ++i)
    if (t.held_leader[i] != u.self) secede(u, t.held_leader[i], t.held[i], true);
  t = TeamState{.counts = t.counts};
}

void team_decide(UavCtx& u) {
  TeamState& t = u.st.team;
  const double now = u.now();
  // Revoked awards (leveled commitment): dropped unless already being consumed.
  for (std::uint8_t i = 0; i < t.revokes_in; ++i) {
    const int h = held_index(t, t.revoke_target[i]);
    if (h >= 0 && t.held_leader[static_cast<std::size_t>(h)] == t.revoke_leader[i] &&
        !(is_engaged(u, t.revoke_target[i]) && consuming(u)))
      unhold(u, t.revoke_target[i]);
  }
  t.revokes_in = 0;
  // Awards bind (full commitment) unless stale, gone or beyond the UAV's capacity.
  for (std::uint8_t i = 0; i < t.awards_in; ++i) {
    const std::uint32_t leader = t.award_leader[i], target = t.award_target[i];
    if (bid_recent(u, leader) && live(u, target) && hold(u, target, leader, t.award_servers[i])) {
      manage(*u.st.known.find(target), leader, now);
    } else {
      decline(u, leader, target);
    }
  }
  t.awards_in = 0;

  // Served or lost: the engaged target, and held ones emptied by others meanwhile.
  const std::int32_t before = u.st.engaged;
  if (before >= 0 && held_index(t, static_cast<std::uint32_t>(before)) < 0)
    u.engage(-1);  // not ours any more (revoked, or given to a lower-id team)
  else if (engaged_done(u)) {
    const auto target = static_cast<std::uint32_t>(before);
    const std::uint32_t leader = t.held_leader[static_cast<std::size_t>(held_index(t, target))];
    const bool emptied = !live(u, target);
    unhold(u, target);
    if (leader != u.self) {
      secede(u, leader, target, !emptied);
      t.counts.secessions += emptied;
    }
  }
  for (std::uint8_t i = 0; i < t.held_count;) {
    const std::uint32_t target = t.held[i];
    const KnownTarget* k = u.st.known.find(target);
    const bool gone = k == nullptr || !k->live() || (!is_engaged(u, target) && lost_track(u, *k));
    if (!gone) {
      ++i;
      continue;
    }
    const std::uint32_t leader = t.held_leader[i];
    const bool emptied = k == nullptr || !k->live();
    unhold(u, target);
    if (leader != u.self) {
      secede(u, leader, target, !emptied);
      t.counts.secessions += emptied;
    }
  }

  maybe_decommit(u);

  for (std::uint8_t c = 0; c < t.calls_in; ++c) bid(u, c);
  t.calls_in = 0;

  if (t.leading) lead(u);

  const std::uint32_t leader = my_leader(u);
  if (!t.leading && leader != kNobody) {
    // A member tells its leader what it finds; the leader adds it to the team's targets.
    RadioPayload report;
    report.kind = RadioKind::report;
    report.dest = leader;
    report.subject = leader;
    for (std::uint32_t i = 0; i < u.st.known.count && report.count < kMaxRadioItems; ++i) {
      KnownTarget& k = u.st.known.items[i];
      if (!k.has(KnownTarget::kFresh) || !k.live() || managed_by_other(u, k) ||
          held_index(t, k.id) >= 0)
        continue;
      report.items[report.count++] = info_of(k, now);
      manage(k, leader, now);
    }
    if (report.count > 0) u.radio(report);
  }

  if (!t.leading && t.held_count == 0) {
    std::array<Candidate, kMaxKnown> c;
    const std::size_t n = free_candidates(u, c);
    // More than one: a leader. One: a team of one, which reserves it the same way (without
    // that, lone servers pile on exactly like self-interested UAVs).
    if (n >= 1) become_leader(u, c, n);
  }

  if (u.st.engaged < 0 && t.held_count > 0) {
    std::array<Candidate, kMaxHeld> c;
    std::size_t n = 0;
    for (std::uint8_t i = 0; i < t.held_count; ++i)
      if (const KnownTarget* k = u.st.known.find(t.held[i]))
        c[n++] = {k->id, k->value, u.distance_to(*k)};
    const int best = select_target(std::span(c.data(), n));
    if (best >= 0) u.engage(static_cast<std::int32_t>(c[static_cast<std::size_t>(best)].id));
  }

  if (t.leading) {
    t.role = Role::leader;
    t.leader = u.self;
  } else if (my_leader(u) != kNobody) {
    t.role = Role::member;
    t.leader = my_leader(u);
  } else {
    t.role = Role::none;
    t.leader = 0;
  }
}

}  // namespace uavwarp::uav
