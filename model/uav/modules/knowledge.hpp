// What a UAV knows about targets: sensed by its own radar or heard over the radio. A fixed
// table (the UAV's state is saved by memcpy) with an eviction rule for when it is full.
#pragma once

#include <array>
#include <cstdint>

#include "uav/common/geometry.hpp"
#include "uav/common/messages.hpp"

namespace uavwarp::uav {

struct KnownTarget {
  enum Flags : std::uint16_t {
    kSensed = 1,     // seen by this UAV's own radar
    kFresh = 2,      // first sensed since the last tick: not yet acted on
    kEmptied = 4,    // value known to be 0
    kPurged = 8,     // sharing: claimed by another UAV (`other`)
    kMine = 16,      // sharing: claimed by me
    kConflict = 32,  // sharing: `other` claims it too, awaiting the decision
    kManaged = 64,   // team: announced or reported to leader `other` at `other_time`
  };
  std::uint32_t id = 0;
  std::uint16_t flags = 0;
  float x = 0, y = 0, vx = 0, vy = 0;
  float value = 0;
  double seen = -1;              // time of the observation x, y refer to
  std::uint32_t other = 0;       // sharing: the claimant (or lowest-id rival); team: the leader
  float claim_dist = 0;          // sharing: this UAV's distance when it claimed
  std::uint32_t best_rival = 0;  // sharing: the rival nearest when it claimed, and how near
  float best_rival_dist = 0;
  double other_time = 0;

  bool has(Flags f) const { return (flags & f) != 0; }
  void set(Flags f) { flags = static_cast<std::uint16_t>(flags | f); }
  void clear(Flags f) { flags = static_cast<std::uint16_t>(flags & ~f); }
  Vec2 predicted(double now) const {
    const double age = seen >= 0 ? now - seen : 0.0;
    return {x + vx * age, y + vy * age};
  }
  bool live() const { return !has(kEmptied) && value > 0; }
};

inline constexpr std::size_t kMaxKnown = 48;

struct Knowledge {
  std::uint32_t count = 0;
  std::uint32_t evicted = 0;  // entries dropped because the table was full
  std::array<KnownTarget, kMaxKnown> items{};

  KnownTarget* find(std::uint32_t id);
  // The entry for `id`, created if missing (evicting an emptied or the stalest entry that is
  // neither `keep` nor claimed when the table is full).
  KnownTarget& upsert(std::uint32_t id, std::int32_t keep);
  // Position and value from an observation or a radio message, if newer than what we have.
  KnownTarget& observe(std::uint32_t id, const TargetInfo& info, double when, std::int32_t keep);
};

// What to tell others about a known target: its position predicted to `now`.
inline TargetInfo info_of(const KnownTarget& k, double now, float cost = 0.0f) {
  const Vec2 p = k.predicted(now);
  return {k.id, static_cast<float>(p.x), static_cast<float>(p.y), k.vx, k.vy, k.value, cost};
}

}  // namespace uavwarp::uav
