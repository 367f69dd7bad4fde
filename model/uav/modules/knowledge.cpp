#include "uav/modules/knowledge.hpp"

namespace uavwarp::uav {

KnownTarget* Knowledge::find(std::uint32_t id) {
  for (std::uint32_t i = 0; i < count; ++i)
    if (items[i].id == id) return &items[i];
  return nullptr;
}

KnownTarget& Knowledge::upsert(std::uint32_t id, std::int32_t keep) {
  if (KnownTarget* k = find(id)) return *k;
  if (count < kMaxKnown) {
    items[count] = KnownTarget{};
    items[count].id = id;
    return items[count++];
  }
  // Full: the victim is an emptied entry if any, else the one seen longest ago; never the
  // engaged target or one this UAV claims.
  std::int32_t victim = -1;
  for (std::uint32_t i = 0; i < count; ++i) {
    const KnownTarget& k = items[i];
    if (static_cast<std::int32_t>(k.id) == keep || k.has(KnownTarget::kMine)) continue;
    if (victim < 0) {
      victim = static_cast<std::int32_t>(i);
      continue;
    }
    const KnownTarget& v = items[static_cast<std::uint32_t>(victim)];
    const bool better = k.has(KnownTarget::kEmptied) != v.has(KnownTarget::kEmptied)
                            ? k.has(KnownTarget::kEmptied)
                            : k.seen < v.seen;
    if (better) victim = static_cast<std::int32_t>(i);
  }
  if (victim < 0) victim = 0;
  ++evicted;
  KnownTarget& k = items[static_cast<std::uint32_t>(victim)];
  k = KnownTarget{};
  k.id = id;
  return k;
}

KnownTarget& Knowledge::observe(std::uint32_t id, const TargetInfo& info, double when,
                                std::int32_t keep) {
  KnownTarget& k = upsert(id, keep);
  if (when >= k.seen) {
    k.x = info.x;
    k.y = info.y;
    k.vx = info.vx;
    k.vy = info.vy;
    k.value = info.value;
    k.seen = when;
    if (!(info.value > 0)) k.set(KnownTarget::kEmptied);
  }
  return k;
}

}  // namespace uavwarp::uav
