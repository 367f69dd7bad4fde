// The receiving side of cancellation between processes. In one process an anti-message carries
// its positive's address (Event::twin()); between processes each side has its own copy, so an
// arriving anti-message names its positive by the id both share, (key, destination), and this
// table finds the local copy. One table per receiving rank; only its communication side uses it.
//
// At most one positive per id is live at a time: a rolled-back sender re-sends with the same key,
// but its anti-message for the first copy travels on the same ordered link ahead of the second.
// So the table maps an id to one event. An anti-message that arrives before its positive (a
// transport that forwards, or links that do not keep order between them) is held until the
// positive comes, which it then cancels on arrival. Positives leave the table when cancelled, or
// in forget() when the worker frees them (committed: they can no longer be cancelled).
//
// Open addressing with linear probing and backward-shift deletion: no allocation once the table
// has grown to the number of uncommitted remote events, and no tombstones to sweep.
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "uavwarp/event.hpp"

namespace uavwarp::detail {

class RemoteTwins {
 public:
  enum class Outcome {
    remembered,    // a positive, now waiting for a possible anti-message
    cancelled,     // the pair met: the positive is *twin, to be cancelled (and the anti freed)
    held,          // an anti-message whose positive has not arrived
    duplicate_id,  // a positive whose id is already live: the ordering promise was broken
  };
  struct Result {
    Outcome outcome;
    Event* twin =
        nullptr;  // cancelled: the positive; for a positive that met a held anti, that anti
  };

  explicit RemoteTwins(std::size_t capacity = 1024) { resize(std::bit_ceil(capacity | 15)); }

  // A positive arrived. If an anti-message for it is held, the pair has met: returns cancelled
  // with the held anti-message in twin (the positive must not be delivered).
  Result arrive_positive(Event* p) {
    if (Slot* s = find(held_, p->key_, p->dst_)) {
      Event* anti = s->ev;
      erase(held_, s);
      return {Outcome::cancelled, anti};
    }
    if (find(live_, p->key_, p->dst_) != nullptr) return {Outcome::duplicate_id, nullptr};
    insert(live_, p);
    return {Outcome::remembered, nullptr};
  }

  // An anti-message arrived: returns cancelled with the local positive, or held.
  Result arrive_anti(Event* a) {
    if (Slot* s = find(live_, a->key_, a->dst_)) {
      Event* p = s->ev;
      erase(live_, s);
      return {Outcome::cancelled, p};
    }
    insert(held_, a);
    return {Outcome::held, nullptr};
  }

  // A positive that can no longer be cancelled (committed) and is about to be freed: it leaves
  // the table, if it is there. (A sweep at each GVT would visit the whole table; this is one
  // probe per freed remote event.)
  void forget(const Event* p) {
    if (Slot* s = find(live_, p->key_, p->dst_); s != nullptr && s->ev == p) erase(live_, s);
  }

  std::size_t live() const { return live_.count; }
  std::size_t held() const { return held_.count; }

 private:
  struct Slot {
    Event* ev = nullptr;
  };
  struct Table {
    std::vector<Slot> slots;
    std::size_t count = 0;
  };

  static std::uint64_t hash(const EventKey& k, ActorId dst) {
    std::uint64_t h = k.seq * 0x9E3779B97F4A7C15ull;
    h ^= (std::uint64_t{k.src} << 32 | dst) + 0x632BE59BD9B4E019ull + (h << 6) + (h >> 2);
    h ^= h >> 29;
    h *= 0xBF58476D1CE4E5B9ull;
    return h ^ (h >> 32);
  }
  static bool same(const Event* e, const EventKey& k, ActorId dst) {
    return e->key_ == k && e->dst_ == dst;
  }
  std::size_t mask(const Table& t) const { return t.slots.size() - 1; }

  Slot* find(Table& t, const EventKey& k, ActorId dst) {
    for (std::size_t i = hash(k, dst) & mask(t);; i = (i + 1) & mask(t)) {
      Slot& s = t.slots[i];
      if (s.ev == nullptr) return nullptr;
      if (same(s.ev, k, dst)) return &s;
    }
  }

  void insert(Table& t, Event* e) {
    if ((t.count + 1) * 4 > t.slots.size() * 3) grow(t);
    for (std::size_t i = hash(e->key_, e->dst_) & mask(t);; i = (i + 1) & mask(t)) {
      if (t.slots[i].ev == nullptr) {
        t.slots[i].ev = e;
        ++t.count;
        return;
      }
    }
  }

  // Backward-shift deletion: every entry after the hole that could live in it moves up, so a
  // probe never stops early at a hole that was once full.
  void erase(Table& t, Slot* s) {
    std::size_t hole = static_cast<std::size_t>(s - t.slots.data());
    for (std::size_t j = (hole + 1) & mask(t);; j = (j + 1) & mask(t)) {
      Event* e = t.slots[j].ev;
      if (e == nullptr) break;
      const std::size_t home = hash(e->key_, e->dst_) & mask(t);
      // e may fill the hole if its home is not in (hole, j], cyclically.
      const bool stays = hole <= j ? (hole < home && home <= j) : (hole < home || home <= j);
      if (!stays) {
        t.slots[hole].ev = e;
        hole = j;
      }
    }
    t.slots[hole].ev = nullptr;
    --t.count;
  }

  void grow(Table& t) {
    std::vector<Slot> old = std::move(t.slots);
    t.slots.assign(old.size() * 2, Slot{});
    t.count = 0;
    for (const Slot& s : old)
      if (s.ev != nullptr) insert(t, s.ev);
  }

  void resize(std::size_t n) {
    live_.slots.assign(n, Slot{});
    held_.slots.assign(n, Slot{});
  }

  Table live_, held_;
};

}  // namespace uavwarp::detail
