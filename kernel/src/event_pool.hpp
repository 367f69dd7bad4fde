// Pooled event storage: size classes of whole cache lines, 64, 128, 192, 256, 384, 512, 768, ...
// bytes (steps of 1.5x and 4/3x past 128), carved from slabs, recycled LIFO so the next
// allocation gets the most recently freed (cache-warm) block. One pool per worker thread, no
// locks. Memory is reused for the whole run and returned only when the pools die (all together,
// at the end of a run).
//
// Whole lines, not the 96-byte class the scheme would put between 64 and 128: in 96-byte blocks
// every other event's header straddles two lines, and two neighbouring blocks share one, which
// the threaded modes turn into false sharing once blocks move between workers' pools. On the
// PHOLD reference load (72-byte events then, 6 interleaved pairs) 128-byte blocks were 2% faster
// sequentially and 1% in lock-step and optimistic T=1, and T=2 moved within the noise. Since the
// header shrank to 48 bytes (no link field, no twin pointer: see event.hpp), a PHOLD event is 56
// bytes and takes one 64-byte block: 2.5% faster in every mode (6 interleaved pairs).
//
// A block joins the free list of the pool that releases it, whoever carved it: the releasing
// worker has just read the event, so the block is in its cache, and reusing it there costs no
// transfer between cores. (Sending it back to the pool that carved it cost two or three cache-line
// transfers per message between workers, each about 200 ns on this machine: more than an event.)
// Traffic between workers can be lopsided, though (in the UAV model one worker sends small
// registrations, the other large sensor reports): the pool that frees more than it allocates would
// pile up blocks while the other kept carving slabs. So a pool whose free list of a class grows
// past a bound gives one chain of blocks to the run's Depot, and a pool that runs dry takes one
// chain from it before it carves a new slab: the shape of tcmalloc's per-thread caches over its
// central free lists. A depot operation moves a chain of many blocks and takes the class's lock
// for a few instructions; balanced traffic (PHOLD) never touches it. One chain at a time matters:
// when a dry pool took everything the depot held, the other pool ran dry in turn and carved,
// and the blocks in transit grew with every exchange (the large UAV scenario reached 700 MB).
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <mutex>
#include <new>
#include <vector>

#include "uavwarp/event.hpp"

namespace uavwarp::detail {

// Bytes in a block of size class cls: 64, 128, 192, 256, 384, ... (EventPool::block_bytes).
constexpr std::size_t size_class_bytes(int cls) noexcept {
  if (cls == 0) return 64;
  return (cls % 2 == 1 ? std::size_t{128} : std::size_t{192}) << ((cls - 1) / 2);
}

class EventPool {
 public:
  static constexpr std::size_t kMinBlock = 64;  // header only
  static_assert(size_class_bytes(0) == kMinBlock);
  static constexpr int kClasses = 40;  // up to 64 MiB per event
  static constexpr std::size_t kSlabBytes = std::size_t{1} << 16;

  // Surplus blocks shared by the pools of one run: per class, chains of chain_length(class)
  // blocks linked as on the free lists (link()).
  class Depot {
   public:
    Depot() = default;
    Depot(const Depot&) = delete;
    Depot& operator=(const Depot&) = delete;

    // Blocks of class cls it holds (tests).
    std::size_t blocks(int cls) {
      std::lock_guard lock(classes_[cls].mu);
      return classes_[cls].chains.size() * chain_length(cls);
    }

   private:
    friend class EventPool;
    struct Chain {
      Event* head;
      Event* tail;
    };
    struct Class {
      std::mutex mu;
      std::vector<Chain> chains;  // keeps its capacity: no allocation once warm
    };
    std::array<Class, kClasses> classes_;
  };

  // prefetch_next: each allocation asks for the next free block's line, which the next
  // allocation reads (its link) and writes (the header). For the optimistic workers: their blocks
  // come back in bulk at fossil collection, up to a GVT round after their events ran, and a
  // worker running ahead of GVT allocates deeper into its list than it has freed, into blocks
  // that have left the cache. Interleaved ABBA runs of the PHOLD reference load: optimistic T=2
  // 7% faster, T=1 2%. The sequential and lock-step executors free each event as soon as it has
  // run, so their next block is the one just freed, and there the prefetch made the sequential
  // run 2-4% slower.
  explicit EventPool(Depot* depot = nullptr, bool prefetch_next = false)
      : depot_(depot), prefetch_next_(prefetch_next) {}
  EventPool(const EventPool&) = delete;
  EventPool& operator=(const EventPool&) = delete;

  static int class_of(std::size_t payload) noexcept {
    const std::size_t total = sizeof(Event) + payload;
    if (total <= kMinBlock) return 0;
    if (total <= 2 * kMinBlock) return 1;
    // 2^(b-1) < total <= 2^b (b >= 8): 2^b is class 2(b-7)+1, the class below it, 3 * 2^(b-2).
    const int b = static_cast<int>(std::bit_width(total - 1));
    const int pow2 = 2 * (b - 7) + 1;
    return (std::size_t{3} << (b - 2)) >= total ? pow2 - 1 : pow2;
  }
  // A table: the pending-set accounting asks on every push and pop.
  static constexpr std::size_t block_bytes(int cls) noexcept { return kBlockBytes[cls]; }

  Event* allocate(std::size_t payload) {
    const int cls = class_of(payload);
    Event* e = free_[cls];
    if (e == nullptr) [[unlikely]] {
      if (depot_ != nullptr) take_from_depot(cls);
      e = free_[cls];
    }
    if (e != nullptr) [[likely]] {
      free_[cls] = link(e);
      if (prefetch_next_) __builtin_prefetch(free_[cls]);
      --free_count_[cls];
    } else {
      e = refill(cls);
    }
    ::new (e) Event{};
    e->size_class_ = static_cast<std::uint8_t>(cls);
    in_use_ += block_bytes(cls);
    return e;
  }

  void release(Event* e) noexcept {
    const int cls = e->size_class_;
    in_use_ -= block_bytes(cls);
    set_link(e, free_[cls]);
    free_[cls] = e;
    if (++free_count_[cls] > surplus_bound(cls) && depot_ != nullptr) [[unlikely]]
      give_to_depot(cls);
  }

  // Bytes of blocks handed out and not yet released through this pool (negative for a pool that
  // frees more blocks than it allocates; the sum over a run's pools is exact).
  std::int64_t in_use() const noexcept { return in_use_; }

  // Bytes of slabs this pool holds (what it took from the system).
  std::size_t reserved_bytes() const noexcept { return reserved_; }

  // Blocks of class cls on this pool's free list.
  std::size_t free_blocks(int cls) const noexcept { return free_count_[cls]; }

  // A pool keeps at most about this many free blocks of a class (1 MiB, and at least 16 blocks);
  // past it, one chain goes to the depot.
  static std::size_t surplus_bound(int cls) noexcept { return kSurplusBound[cls]; }
  // A table, not a division on every release.
  static constexpr std::array<std::size_t, kClasses> kSurplusBound = [] {
    std::array<std::size_t, kClasses> b{};
    for (int c = 0; c < kClasses; ++c)
      b[c] = std::max<std::size_t>(16, (std::size_t{1} << 20) / size_class_bytes(c));
    return b;
  }();
  static constexpr std::array<std::size_t, kClasses> kBlockBytes = [] {
    std::array<std::size_t, kClasses> b{};
    for (int c = 0; c < kClasses; ++c) b[c] = size_class_bytes(c);
    return b;
  }();
  // Blocks per depot chain: half the bound.
  static std::size_t chain_length(int cls) noexcept { return surplus_bound(cls) / 2; }

 private:
  // A free block's link to the next free block sits in its first bytes: nothing of the event is
  // live there any more, and allocate() constructs a fresh one. (A link field in the header
  // would have cost every event 8 bytes.)
  static Event* link(const Event* b) noexcept {
    Event* n;
    std::memcpy(&n, static_cast<const void*>(b), sizeof n);
    return n;
  }
  static void set_link(Event* b, Event* n) noexcept {
    std::memcpy(static_cast<void*>(b), &n, sizeof n);
  }

  // Both depot paths are out of line: they are rare, and inlined they kept release() itself from
  // being inlined into the loops that free events (fossil collection: a call per event).

  // Gives away the most recently freed blocks: walking them reads lines this core just wrote.
  [[gnu::noinline]] void give_to_depot(int cls) {
    const std::size_t n = chain_length(cls);
    Event* head = free_[cls];
    Event* tail = head;
    for (std::size_t i = 1; i < n; ++i) tail = link(tail);
    free_[cls] = link(tail);
    set_link(tail, nullptr);
    free_count_[cls] -= n;
    Depot::Class& c = depot_->classes_[cls];
    std::lock_guard lock(c.mu);
    c.chains.push_back({head, tail});
  }

  [[gnu::noinline]] void take_from_depot(int cls) {
    Depot::Class& c = depot_->classes_[cls];
    Depot::Chain chain;
    {
      std::lock_guard lock(c.mu);
      if (c.chains.empty()) return;
      chain = c.chains.back();
      c.chains.pop_back();
    }
    set_link(chain.tail, free_[cls]);
    free_[cls] = chain.head;
    free_count_[cls] += chain_length(cls);
  }

  Event* refill(int cls) {
    const std::size_t bs = block_bytes(cls);
    const std::size_t slab = std::max(kSlabBytes, bs);
    auto* base = static_cast<std::byte*>(::operator new[](slab, std::align_val_t{kMinBlock}));
    slabs_.emplace_back(base);
    reserved_ += slab;
    // Thread all blocks but the first onto the free list, in address order.
    const std::size_t n = slab / bs;
    for (std::size_t i = n; i-- > 1;) {
      auto* b = reinterpret_cast<Event*>(base + i * bs);
      set_link(b, free_[cls]);
      free_[cls] = b;
    }
    free_count_[cls] += n - 1;
    return reinterpret_cast<Event*>(base);
  }

  struct AlignedDelete {
    void operator()(std::byte* p) const noexcept {
      ::operator delete[](p, std::align_val_t{kMinBlock});
    }
  };

  std::array<Event*, kClasses> free_{};
  std::array<std::size_t, kClasses> free_count_{};
  Depot* depot_;
  bool prefetch_next_;
  std::vector<std::unique_ptr<std::byte[], AlignedDelete>> slabs_;
  std::int64_t in_use_ = 0;
  std::size_t reserved_ = 0;
};

}  // namespace uavwarp::detail
