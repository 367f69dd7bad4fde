// Sharing-based cooperation: a UAV that discovers a target claims it and broadcasts the claim
// with its distance; the others purge advertised targets from their candidates. Several UAVs
// may claim a target before hearing each other; then the nearest (by the distances they
// claimed with, ties to the lower id) serves it. Every claimant applies that rule to the claims
// it has heard, and the lowest id among them broadcasts the decision, as the paper has it. The
// radio reaches twice as far as the radar, so every claimant hears every other claim within
// one radio latency: the nearest never drops its claim, and all the others do.
#include <algorithm>
#include <array>

#include "uav/common/value.hpp"
#include "uav/strategies/cooperative.hpp"

namespace uavwarp::uav {
namespace {

// When what a radio message says about a target was true.
double heard_at(const UavCtx& u) {
  return u.now() - kRadioLatencySlices * u.sc.dt();
}

void drop_claim(KnownTarget& k, std::uint32_t winner) {
  k.clear(KnownTarget::kMine);
  k.clear(KnownTarget::kConflict);
  k.set(KnownTarget::kPurged);
  k.other = winner;
}

void announce(UavCtx& u, RadioPayload& p) {
  if (p.count == 0) return;
  u.radio(p);
  p.count = 0;
}

}  // namespace

void sharing_on_radio(UavCtx& u, const RadioPayload& p) {
  if (p.kind != RadioKind::found && p.kind != RadioKind::resolve) return;
  for (std::uint8_t i = 0; i < p.count; ++i) {
    const TargetInfo& t = p.items[i];
    // A claim (found) or the decision naming the winner and its claimed distance (resolve).
    const std::uint32_t claimant = p.kind == RadioKind::found ? p.sender : p.subject;
    KnownTarget& k = u.st.known.observe(t.id, t, heard_at(u), u.st.engaged);
    if (claimant == u.self) continue;
    if (k.has(KnownTarget::kMine)) {
      if (!k.has(KnownTarget::kConflict) || t.cost < k.best_rival_dist ||
          (t.cost == k.best_rival_dist && claimant < k.best_rival)) {
        k.best_rival = claimant;
        k.best_rival_dist = t.cost;
      }
      k.other = k.has(KnownTarget::kConflict) ? std::min(k.other, claimant) : claimant;
      k.set(KnownTarget::kConflict);
    } else if (!k.has(KnownTarget::kPurged)) {
      drop_claim(k, claimant);
    }
  }
}

void sharing_decide(UavCtx& u) {
  const double now = u.now();
  // Claim what this UAV found since the last tick, and say so.
  RadioPayload found;
  found.kind = RadioKind::found;
  for (std::uint32_t i = 0; i < u.st.known.count; ++i) {
    KnownTarget& k = u.st.known.items[i];
    if (!k.has(KnownTarget::kFresh) || !k.live() || k.has(KnownTarget::kPurged) ||
        k.has(KnownTarget::kMine))
      continue;
    k.set(KnownTarget::kMine);
    k.claim_dist = static_cast<float>(u.distance_to(k));
    found.items[found.count++] = info_of(k, now, k.claim_dist);
    if (found.count == kMaxRadioItems) announce(u, found);
  }
  announce(u, found);
  // Settle double claims: the nearest claimant keeps it; the lowest id says so.
  for (std::uint32_t i = 0; i < u.st.known.count; ++i) {
    KnownTarget& k = u.st.known.items[i];
    if (!k.has(KnownTarget::kMine) || !k.has(KnownTarget::kConflict)) continue;
    const bool keep = k.claim_dist < k.best_rival_dist ||
                      (k.claim_dist == k.best_rival_dist && u.self < k.best_rival);
    if (u.self < k.other) {
      RadioPayload decision;
      decision.kind = RadioKind::resolve;
      decision.subject = keep ? u.self : k.best_rival;
      decision.items[decision.count++] = info_of(k, now, keep ? k.claim_dist : k.best_rival_dist);
      u.radio(decision);
    }
    if (keep)
      k.clear(KnownTarget::kConflict);  // the best rival is remembered for later claims
    else
      drop_claim(k, k.best_rival);
  }
  // Serve the best of my claims.
  engaged_done(u);
  if (u.st.engaged >= 0) {
    const KnownTarget* e = u.st.known.find(static_cast<std::uint32_t>(u.st.engaged));
    if (e == nullptr || !e->has(KnownTarget::kMine)) u.engage(-1);  // lost it to a rival
  }
  if (consuming(u)) return;
  std::array<Candidate, kMaxKnown> c;
  std::size_t n = 0;
  for (std::uint32_t i = 0; i < u.st.known.count; ++i) {
    KnownTarget& k = u.st.known.items[i];
    if (!k.has(KnownTarget::kMine) || !k.live()) continue;
    if (lost_track(u, k)) {
      k.clear(KnownTarget::kMine);  // leave it to whoever finds it next
      continue;
    }
    c[n++] = {k.id, k.value, u.distance_to(k)};
  }
  const int best = select_target(std::span(c.data(), n));
  if (best >= 0) u.engage(static_cast<std::int32_t>(c[static_cast<std::size_t>(best)].id));
}

}  // namespace uavwarp::uav

namespace uavwarp::uav {

std::int64_t sharing_claimant(const UavCtx& u, const KnownTarget& k) {
  if (k.has(KnownTarget::kMine)) return u.self;
  if (k.has(KnownTarget::kPurged)) return k.other;
  return -1;
}

// Claims learnt on meeting: a target claimed by the other is purged here; one both claim stays
// with the lower id (the paper's rule, applied the same way on both sides of the meeting).
void sharing_on_exchange(UavCtx& u, const RadioPayload& p) {
  for (std::uint8_t i = 0; i < p.count; ++i) {
    const TargetInfo& t = p.items[i];
    if (t.cost < 0) continue;
    const auto claimant = static_cast<std::uint32_t>(t.cost);
    KnownTarget* k = u.st.known.find(t.id);
    if (claimant == u.self || k == nullptr || !k->live()) continue;
    if (k->has(KnownTarget::kMine)) {
      if (claimant < u.self) drop_claim(*k, claimant);
    } else if (!k->has(KnownTarget::kPurged)) {
      drop_claim(*k, claimant);
    }
  }
}

}  // namespace uavwarp::uav
