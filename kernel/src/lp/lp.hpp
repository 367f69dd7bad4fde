// A logical process: the rollback unit of the optimistic executor. It owns the logs of what its
// actors have done since the last commit (processed events, the states they saved, what they sent,
// the output they emitted) and where it stands (LVT, checkpoint epoch, commit point).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <utility>

#include "log.hpp"
#include "time_limits.hpp"
#include "uavwarp/event.hpp"
#include "uavwarp/run.hpp"

namespace uavwarp::detail::optimistic {

using Index = std::uint64_t;
constexpr std::uint64_t kNoEpoch = ~std::uint64_t{0};

// What an anti-message needs is the positive itself: while the sending event can still roll
// back, the positive is uncommitted (its time is at or after the sender's, which is at or after
// GVT) and has had no other anti-message, so it is alive wherever it sits. The sender reads only
// its key and destination, which nobody writes after the send; its receiver, which handles the
// anti-message, is the only one to change it. (A 32-byte copy of key and destination per send
// cost more than the rare read of another core's line on rollback.) A transport that crosses
// processes turns this address into an id and back (comm/transport.hpp).
using SentRecord = Event*;
// Across processes the positive went as a copy, and the record of such a send is the sender's
// own copy (worker_remote.hpp), marked in the pointer's low bit (events are whole cache-line
// blocks): it is freed when the record goes. The mark is in the record, not in the event, since
// an in-process record may name an event its receiver has already freed and reused.
inline SentRecord shadow_record(Event* copy) {
  return reinterpret_cast<Event*>(reinterpret_cast<std::uintptr_t>(copy) | 1);
}
inline bool is_shadow(SentRecord r) {
  return (reinterpret_cast<std::uintptr_t>(r) & 1) != 0;
}
inline Event* sent_event(SentRecord r) {
  return reinterpret_cast<Event*>(reinterpret_cast<std::uintptr_t>(r) & ~std::uintptr_t{1});
}

// One processed event and what undoing it needs. An event saves its actor's state when it is
// that actor's first in a checkpoint epoch, at most once, so the snapshot's record lives here
// rather than in a log of its own: one record written per event instead of two (an entry of 32
// bytes and a state record of 40, in two logs, before).
struct ProcessedEntry {
  Event* ev;
  Index sent_begin;      // first SentRecord of this event
  Index bytes_begin;     // the LP's state bytes before this event: its snapshot starts here
  Index out_begin : 63;  // first output byte of this event
  Index checkpoint : 1;  // a checkpoint epoch starts here (in out_begin's spare bit)
  // Valid when saved: the actor's send sequence, RNG counter and snapshot length before the event.
  std::uint64_t send_seq;
  std::uint64_t rng_counter;
  std::uint32_t state_len;
  bool saved;
  // Below the safe horizon when it ran: no straggler or anti-message can reach it, so it saved no
  // state and kept no records of what it sent.
  bool safe;
};

// Every event touches an LP's log tails, LVT and checkpoint counters; the pending set streams
// through L1 between two events of one LP, so those fields come first and share as few lines as
// possible, and what only fossil collection, rollback or Cereal states need comes last.
struct alignas(64) Lp {
  explicit Lp(LpId i) : id(i) {}

  Log<ProcessedEntry> processed;
  Log<std::byte> state_bytes;
  Log<SentRecord> sent;
  EventKey lvt = kMinKey;
  std::uint64_t epoch = kNoEpoch;
  std::uint32_t since_ckpt = 0;
  std::uint32_t chi = 1;
  bool force_ckpt = true;
  LpStats stats;
  std::size_t cancelled_waiting = 0;  // positives marked cancelled, not yet dropped
  Log<std::byte> out;                 // tentative output records (RecordHeader + bytes)
  LpId id;
  EventKey freed_key = kMinKey;
  Index commit_idx = 0;
  // One past the newest safe entry (0: none yet). Nothing at or before it can roll back, and the
  // entry after it, if not safe itself, starts a checkpoint epoch.
  Index safe_end = 0;
  // A moved LP's pending events travel to its new worker as messages of the round the move
  // happened in, and may lie below the safe horizon of the rounds before the next: until that
  // round is seen, none of its events is safe.
  std::uint64_t safe_from_round = 0;
  std::optional<std::pair<EventKey, std::string>> error;
  LpStats reported;  // stats at the last profile row
  // The latest GVT round whose commit (and profile row) this LP has had: a worker it moves to
  // skips the rounds its previous worker has already done for it.
  std::uint64_t collected_round = 0;
};

// The first uncommitted processed entry whose key is above k (where a straggler at k rolls back
// to).
inline Index first_after(const Lp& lp, const EventKey& k) {
  Index lo = lp.commit_idx, hi = lp.processed.end();
  while (lo < hi) {
    const Index mid = lo + (hi - lo) / 2;
    if (k < lp.processed[mid].ev->key_)
      hi = mid;
    else
      lo = mid + 1;
  }
  return lo;
}

// The first uncommitted processed entry whose key is at or above k (where an anti-message's twin
// would be).
inline Index first_at_or_after(const Lp& lp, const EventKey& k) {
  Index lo = lp.commit_idx, hi = lp.processed.end();
  while (lo < hi) {
    const Index mid = lo + (hi - lo) / 2;
    if (lp.processed[mid].ev->key_ < k)
      lo = mid + 1;
    else
      hi = mid;
  }
  return lo;
}

}  // namespace uavwarp::detail::optimistic
