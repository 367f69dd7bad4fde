// Team-based coordination with the Contract Net protocol. A free UAV that detects more than one
// target becomes a group leader: it keeps the best target for itself, announces the others (call
// for proposals), collects bids (travel time) until team.bid_window has passed, awards each
// target to one bidder and rejects the rest. Members report newly detected targets to their
// leader, who adds them and calls again; a member that has consumed its target secedes. Every
// wait has a timeout (bids: bid_window; a bidder waiting for its award: award_timeout; announced
// targets stay reserved for managed_timeout), so a leader out of radio range deadlocks no one.
#include <algorithm>
#include <array>
#include <limits>

#include "uav/common/value.hpp"
#include "uav/strategies/cooperative.hpp"

namespace uavwarp::uav {
namespace {

constexpr float kNoBid = std::numeric_limits<float>::infinity();
constexpr float kKept = -1.0f;  // a CFP item's cost: the leader serves it, no bids

template <std::size_t N>
bool contains(const std::array<std::uint32_t, N>& a, std::uint8_t n, std::uint32_t id) {
  return std::find(a.begin(), a.begin() + n, id) != a.begin() + n;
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

void secede(UavCtx& u, std::uint32_t leader, std::uint32_t target, bool declined) {
  TargetInfo t{};
  t.id = target;
  if (const KnownTarget* k = u.st.known.find(target)) t = info_of(*k, u.now());
  unicast(u, RadioKind::secede, leader, declined ? 1u : 0u, &t, 1);
}

void add_pending(UavCtx& u, std::uint32_t target) {
  TeamState& t = u.st.team;
  if (static_cast<std::int32_t>(target) == u.st.engaged ||
      contains(t.pending, t.pending_count, target) ||
      contains(t.member_target, t.member_count, target) || t.pending_count == kMaxPending)
    return;
  t.pending[t.pending_count++] = target;
}

void call_for_proposals(UavCtx& u) {
  TeamState& t = u.st.team;
  RadioPayload p;
  p.kind = RadioKind::cfp;
  p.subject = u.self;
  t.announced_count = 0;
  // The leader's own target goes along, marked kept: not up for bids, but reserved.
  if (const KnownTarget* e =
          u.st.engaged >= 0 ? u.st.known.find(static_cast<std::uint32_t>(u.st.engaged)) : nullptr)
    p.items[p.count++] = info_of(*e, u.now(), kKept);
  for (std::uint8_t i = 0; i < t.pending_count && p.count < kMaxRadioItems; ++i) {
    const KnownTarget* k = u.st.known.find(t.pending[i]);
    if (k == nullptr) continue;
    p.items[p.count++] = info_of(*k, u.now());
    t.announced[t.announced_count++] = t.pending[i];
  }
  if (p.count == 0) return;
  u.radio(p);
  if (t.announced_count == 0) return;  // only the kept target: no bids to wait for
  t.bid_count = 0;
  t.cfp_deadline = u.now() + u.sc.p.team.bid_window;
  t.last_cfp = u.now();
}

// Greedy assignment by increasing distance, the paper's "distance between a target detected
// and neighboring UAVs": each announced target goes to the nearest of the bidders and the leader
// itself (from where each is now). A bidder gets at most one target; the targets the leader
// wins stay pending and it serves them itself, one after another.
void award_round(UavCtx& u) {
  TeamState& t = u.st.team;
  const double speed = u.sc.p.uav.speed;
  std::array<bool, kMaxBids> got{};
  std::array<bool, kMaxPending> decided{};
  for (std::uint8_t j = 0; j < t.announced_count; ++j) {
    const KnownTarget* k = u.st.known.find(t.announced[j]);
    decided[j] =
        k == nullptr || !k->live() || !contains(t.pending, t.pending_count, t.announced[j]);
  }
  for (;;) {
    // The cheapest remaining (bidder or leader, target) pair; ties: bidders by id, then target.
    float best = kNoBid;
    int best_b = -2, best_j = -1;  // best_b == -1: the leader itself
    for (std::uint8_t j = 0; j < t.announced_count; ++j) {
      if (decided[j]) continue;
      const KnownTarget* k = u.st.known.find(t.announced[j]);
      const auto own = static_cast<float>(u.distance_to(*k) / speed);
      if (own < best) {
        best = own;
        best_b = -1;
        best_j = j;
      }
      for (std::uint8_t b = 0; b < t.bid_count; ++b) {
        const float c = t.bid_cost[b][j];
        if (got[b] || c >= kNoBid) continue;
        const bool better =
            c < best || (c == best && (best_b == -1 || t.bidder[b] < t.bidder[best_b]));
        if (better) {
          best = c;
          best_b = b;
          best_j = j;
        }
      }
    }
    if (best_j < 0) break;
    decided[best_j] = true;
    const std::uint32_t target = t.announced[best_j];
    const KnownTarget* k = u.st.known.find(target);
    if (best_b < 0 || t.member_count == kMaxMembers) continue;
    got[best_b] = true;
    manage(*u.st.known.find(target), t.bidder[best_b], u.now());
    const TargetInfo info = info_of(*k, u.now());
    unicast(u, RadioKind::award, t.bidder[best_b], u.self, &info, 1);
    t.member[t.member_count] = t.bidder[best_b];
    t.member_target[t.member_count++] = target;
    remove_item(t.pending, t.pending_count, target);
  }
  for (std::uint8_t b = 0; b < t.bid_count; ++b)
    if (!got[b]) unicast(u, RadioKind::reject, t.bidder[b], u.self, nullptr, 0);
  t.bid_count = 0;
  t.announced_count = 0;
  t.cfp_deadline = -1;
}

// The live targets the radar sees now that no other leader has reserved, best first.
std::size_t free_candidates(const UavCtx& u, std::array<Candidate, kMaxKnown>& c) {
  std::size_t n = 0;
  for (std::uint32_t i = 0; i < u.st.known.count; ++i) {
    const KnownTarget& k = u.st.known.items[i];
    if (u.sensed_now(k) && k.live() && !managed_by_other(u, k))
      c[n++] = {k.id, k.value, u.distance_to(k)};
  }
  std::sort(c.begin(), c.begin() + n, [](const Candidate& a, const Candidate& b) {
    const double fa = attractive_force(a.value, a.distance),
                 fb = attractive_force(b.value, b.distance);
    return fa != fb ? fa > fb : a.id < b.id;
  });
  return n;
}

void become_leader(UavCtx& u, const std::array<Candidate, kMaxKnown>& c, std::size_t n) {
  TeamState& t = u.st.team;
  t.role = Role::leader;
  t.leader = u.self;
  t.member_count = 0;
  t.pending_count = 0;
  if (u.st.engaged < 0) u.engage(static_cast<std::int32_t>(c[0].id));
  for (std::size_t i = 0; i < n; ++i) add_pending(u, c[i].id);
  call_for_proposals(u);
}

void lead(UavCtx& u) {
  TeamState& t = u.st.team;
  // Targets emptied meanwhile (by anyone) leave the list.
  for (std::uint8_t i = 0; i < t.pending_count;) {
    const KnownTarget* k = u.st.known.find(t.pending[i]);
    if (k == nullptr || !k->live())
      remove_item(t.pending, t.pending_count, t.pending[i]);
    else
      ++i;
  }
  // The leader's own detections join the team's work.
  for (std::uint32_t i = 0; i < u.st.known.count; ++i) {
    const KnownTarget& k = u.st.known.items[i];
    if (k.has(KnownTarget::kFresh) && k.live() && !managed_by_other(u, k)) add_pending(u, k.id);
  }
  if (t.cfp_deadline >= 0 && u.now() >= t.cfp_deadline) award_round(u);
  if (t.cfp_deadline < 0 && t.pending_count > 0 && u.now() - t.last_cfp >= u.sc.p.team.cfp_interval)
    call_for_proposals(u);
  if (u.st.engaged < 0) {
    // Serve the best pending target that is not up for bids.
    std::array<Candidate, kMaxKnown> c;
    std::size_t n = 0;
    for (std::uint8_t i = 0; i < t.pending_count; ++i) {
      const KnownTarget* k = u.st.known.find(t.pending[i]);
      if (k != nullptr && !contains(t.announced, t.announced_count, k->id))
        c[n++] = {k->id, k->value, u.distance_to(*k)};
    }
    const int best = select_target(std::span(c.data(), n));
    if (best >= 0) {
      const std::uint32_t id = c[static_cast<std::size_t>(best)].id;
      remove_item(t.pending, t.pending_count, id);
      u.engage(static_cast<std::int32_t>(id));
    }
  }
  if (u.st.engaged < 0 && t.pending_count == 0 && t.cfp_deadline < 0) {
    t.role = Role::none;  // nothing left to lead; members finish on their own
    t.member_count = 0;
  }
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
        if (static_cast<std::int32_t>(it.id) == u.st.engaged) continue;
        if (t.role == Role::leader && contains(t.pending, t.pending_count, it.id)) {
          if (p.sender > u.self) continue;  // the lower-id leader keeps a doubly announced target
          remove_item(t.pending, t.pending_count, it.id);
          remove_item(t.announced, t.announced_count, it.id);
        }
        if (!managed_by_other(u, k) || p.sender <= k.other) manage(k, p.sender, now);
      }
      if (t.role == Role::none && (!t.cfp_heard || p.sender < t.cfp_leader)) {
        t.cfp_heard = true;
        t.cfp_leader = p.sender;
        t.cfp_count = p.count;
        std::copy(p.items.begin(), p.items.begin() + p.count, t.cfp_items.begin());
      }
      break;
    case RadioKind::bid:
      if (t.role == Role::leader && t.cfp_deadline >= 0 && p.subject == u.self &&
          t.bid_count < kMaxBids) {
        auto& costs = t.bid_cost[t.bid_count];
        costs.fill(kNoBid);
        for (std::uint8_t j = 0; j < t.announced_count; ++j)
          for (std::uint8_t i = 0; i < p.count; ++i)
            if (p.items[i].id == t.announced[j]) costs[j] = p.items[i].cost;
        t.bidder[t.bid_count++] = p.sender;
      }
      break;
    case RadioKind::award:
      if (p.count > 0 && t.awards_in < kMaxAwardsIn) {
        u.st.known.observe(p.items[0].id, p.items[0], heard_at(u), u.st.engaged);
        t.award_leader[t.awards_in] = p.sender;
        t.award_target[t.awards_in++] = p.items[0].id;
      }
      break;
    case RadioKind::reject:
      if (t.bid_pending && p.sender == t.bid_leader) t.rejected = true;
      break;
    case RadioKind::report:
      for (std::uint8_t i = 0; i < p.count; ++i) {
        KnownTarget& k = u.st.known.observe(p.items[i].id, p.items[i], heard_at(u), u.st.engaged);
        if (t.role == Role::leader)
          add_pending(u, k.id);
        else if (k.has(KnownTarget::kManaged) && k.other == p.sender)
          k.clear(KnownTarget::kManaged);  // not my team any more: a plain candidate
      }
      break;
    case RadioKind::secede:
      if (t.role == Role::leader) {
        for (std::uint8_t m = 0; m < t.member_count; ++m)
          if (t.member[m] == p.sender) {
            const std::uint32_t target = t.member_target[m];
            std::copy(t.member.begin() + m + 1, t.member.begin() + t.member_count,
                      t.member.begin() + m);
            std::copy(t.member_target.begin() + m + 1, t.member_target.begin() + t.member_count,
                      t.member_target.begin() + m);
            --t.member_count;
            if (p.subject == 1) {  // declined: the target is the team's again
              if (const KnownTarget* k = u.st.known.find(target); k != nullptr && k->live())
                add_pending(u, target);
            }
            break;
          }
      }
      break;
    default:
      break;
  }
}

void team_decide(UavCtx& u) {
  TeamState& t = u.st.team;
  const double now = u.now();
  // Awards: the first acceptable one binds; the others are declined at once.
  for (std::uint8_t i = 0; i < t.awards_in; ++i) {
    const std::uint32_t leader = t.award_leader[i], target = t.award_target[i];
    const bool available =
        t.role == Role::none && u.st.engaged < 0 && (!t.bid_pending || t.bid_leader == leader);
    if (available) {
      t.role = Role::member;
      t.leader = leader;
      t.bid_pending = false;
      manage(u.st.known.upsert(target, -1), leader, now);
      u.engage(static_cast<std::int32_t>(target));
    } else {
      secede(u, leader, target, true);
    }
  }
  t.awards_in = 0;
  if (t.bid_pending && (t.rejected || now > t.bid_deadline)) t.bid_pending = false;
  t.rejected = false;

  const std::int32_t before = u.st.engaged;
  if (engaged_done(u) && t.role == Role::member) {
    secede(u, t.leader, static_cast<std::uint32_t>(before), false);
    t.role = Role::none;
  }

  if (t.role == Role::leader) lead(u);

  if (t.role == Role::member) {
    RadioPayload report;
    report.kind = RadioKind::report;
    report.dest = t.leader;
    report.subject = t.leader;
    for (std::uint32_t i = 0; i < u.st.known.count && report.count < kMaxRadioItems; ++i) {
      KnownTarget& k = u.st.known.items[i];
      if (!k.has(KnownTarget::kFresh) || !k.live() || managed_by_other(u, k) ||
          static_cast<std::int32_t>(k.id) == u.st.engaged)
        continue;
      report.items[report.count++] = info_of(k, now);
      manage(k, t.leader, now);
    }
    if (report.count > 0) u.radio(report);
  }

  if (t.role == Role::none) {
    if (t.cfp_heard && !t.bid_pending && u.st.engaged < 0) {
      RadioPayload bid;
      bid.kind = RadioKind::bid;
      bid.dest = t.cfp_leader;
      bid.subject = t.cfp_leader;
      for (std::uint8_t i = 0; i < t.cfp_count; ++i) {
        TargetInfo it = t.cfp_items[i];
        if (it.cost == kKept) continue;
        const KnownTarget* k = u.st.known.find(it.id);
        const Vec2 at = k != nullptr ? k->predicted(now) : Vec2{it.x, it.y};
        // When it could start serving: the flight there.
        it.cost = static_cast<float>(dist2d(u.position(), at) / u.sc.p.uav.speed);
        bid.items[bid.count++] = it;
      }
      if (bid.count > 0) u.radio(bid);
      t.bid_pending = bid.count > 0;
      t.bid_leader = t.cfp_leader;
      t.bid_deadline = now + u.sc.p.team.award_timeout;
    }
    if (!t.bid_pending) {
      std::array<Candidate, kMaxKnown> c;
      const std::size_t n = free_candidates(u, c);
      const std::size_t others = u.st.engaged < 0
                                     ? n
                                     : static_cast<std::size_t>(std::count_if(
                                           c.begin(), c.begin() + n, [&](const Candidate& x) {
                                             return static_cast<std::int32_t>(x.id) != u.st.engaged;
                                           }));
      if (u.st.engaged < 0 ? n >= 2 : others >= 1) {
        become_leader(u, c, n);
      } else if (n == 1 && u.st.engaged < 0) {
        // A team of one: serve it, and say so, so that neighbours do not pile on.
        u.engage(static_cast<std::int32_t>(c[0].id));
        call_for_proposals(u);
      }
    }
  }
  t.cfp_heard = false;
}

}  // namespace uavwarp::uav
