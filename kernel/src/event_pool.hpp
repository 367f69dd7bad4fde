// Pooled event storage: size classes 64, 96, 128, 192, 256, 384, ... bytes (steps of 1.5x and 4/3x,
// so a small message wastes little: PHOLD's 72-byte event takes a 96-byte block) carved from slabs,
// recycled LIFO so the next allocation gets the most recently freed (cache-warm) block. One pool
// per worker thread, no locks. Memory is reused for the whole run and returned only when the pools
// die (all together, at the end of a run).
//
// A block joins the free list of the pool that releases it, whoever carved it: the releasing
// worker has just read the event, so the block is in its cache, and reusing it there costs no
// transfer between cores. (Sending it back to the pool that carved it cost two or three cache-line
// transfers per message between workers, each about 200 ns on this machine: more than an event.)
// Traffic between workers can be lopsided, though (in the UAV model one worker sends small
// registrations, the other large sensor reports): the pool that frees more than it allocates would
// pile up blocks while the other kept carving slabs. So a pool whose free list of a class grows
// past a bound gives a chain of blocks to the run's Depot, lock-free; a pool that runs dry takes
// chains from it before it carves a new slab. Balanced traffic never touches the depot.
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <new>
#include <vector>

#include "uavwarp/event.hpp"

namespace uavwarp::detail {

class EventPool {
 public:
  static constexpr std::size_t kMinBlock = 64;  // header only
  static constexpr int kClasses = 40;           // up to 32 MiB per event
  static constexpr std::size_t kSlabBytes = std::size_t{1} << 16;

  // Surplus blocks shared by the pools of one run: per class, a stack of chains. Pushing a chain
  // is a CAS; taking is an exchange of the whole stack, which is free of ABA.
  class Depot {
   public:
    Depot() = default;
    Depot(const Depot&) = delete;
    Depot& operator=(const Depot&) = delete;

   private:
    friend class EventPool;
    std::array<std::atomic<Event*>, kClasses> chains_{};
  };

  explicit EventPool(Depot* depot = nullptr) : depot_(depot) {}
  EventPool(const EventPool&) = delete;
  EventPool& operator=(const EventPool&) = delete;

  static int class_of(std::size_t payload) noexcept {
    const std::size_t total = sizeof(Event) + payload;
    if (total <= kMinBlock) return 0;
    // 2^(b-1) < total <= 2^b; the class below 2^b is 3 * 2^(b-2).
    const int b = static_cast<int>(std::bit_width(total - 1));
    const int even = 2 * (b - 6);
    return (std::size_t{3} << (b - 2)) >= total ? even - 1 : even;
  }
  static std::size_t block_bytes(int cls) noexcept {
    return (cls % 2 == 0 ? kMinBlock : kMinBlock * 3 / 2) << (cls / 2);
  }

  Event* allocate(std::size_t payload) {
    const int cls = class_of(payload);
    Event* e = free_[cls];
    if (e == nullptr) [[unlikely]] {
      if (depot_ != nullptr) take_from_depot(cls);
      e = free_[cls];
    }
    if (e != nullptr) [[likely]] {
      free_[cls] = e->next_.load(std::memory_order_relaxed);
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
    e->next_.store(free_[cls], std::memory_order_relaxed);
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

  // A pool keeps at most about this many free blocks of a class (1 MiB, and at least 64 blocks);
  // past it, half go to the depot.
  static std::size_t surplus_bound(int cls) noexcept {
    return std::max<std::size_t>(64, (std::size_t{1} << 20) / block_bytes(cls));
  }

 private:
  // A chain in the depot: its blocks linked through next_, and in the first block's (free) bytes
  // where the chain ends, how long it is and the next chain.
  struct ChainHead {
    Event* tail;
    Event* next_chain;
    std::size_t count;
  };
  static_assert(sizeof(ChainHead) <= offsetof(Event, next_), "must not overlap the link");

  void give_to_depot(int cls) noexcept {
    // The most recently freed half: walking it reads lines this core has just written.
    const std::size_t n = free_count_[cls] / 2;
    Event* head = free_[cls];
    Event* tail = head;
    for (std::size_t i = 1; i < n; ++i) tail = tail->next_.load(std::memory_order_relaxed);
    free_[cls] = tail->next_.load(std::memory_order_relaxed);
    free_count_[cls] -= n;
    tail->next_.store(nullptr, std::memory_order_relaxed);
    std::atomic<Event*>& top = depot_->chains_[cls];
    ChainHead h{tail, top.load(std::memory_order_relaxed), n};
    do {
      std::memcpy(static_cast<void*>(head), &h, sizeof h);
    } while (!top.compare_exchange_weak(h.next_chain, head, std::memory_order_release,
                                        std::memory_order_relaxed));
  }

  void take_from_depot(int cls) noexcept {
    Event* chain = depot_->chains_[cls].exchange(nullptr, std::memory_order_acquire);
    while (chain != nullptr) {
      ChainHead h;
      std::memcpy(&h, static_cast<const void*>(chain), sizeof h);
      h.tail->next_.store(free_[cls], std::memory_order_relaxed);
      free_[cls] = chain;
      free_count_[cls] += h.count;
      chain = h.next_chain;
    }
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
      b->next_.store(free_[cls], std::memory_order_relaxed);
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
  std::vector<std::unique_ptr<std::byte[], AlignedDelete>> slabs_;
  std::int64_t in_use_ = 0;
  std::size_t reserved_ = 0;
};

}  // namespace uavwarp::detail
