// Pooled event storage: size classes 64, 96, 128, 192, 256, 384, ... bytes (steps of 1.5x and 4/3x,
// so a small message wastes little: PHOLD's 72-byte event takes a 96-byte block) carved from slabs,
// recycled LIFO so the next allocation gets the most recently freed (cache-warm) block. One pool
// per worker thread, no locks. Memory is reused for the whole run and returned only when the pool
// dies.
//
// A block always goes back to the pool that carved it. Traffic between workers is lopsided (in
// the UAV model one worker sends small registrations, the other large sensor reports): if a
// freed block joined the releasing pool, one pool would keep carving slabs while the other piled
// up blocks of a class it never allocates, and memory would grow with the number of events. A
// foreign block is pushed onto its owner's lock-free return stack instead (one CAS); the owner
// takes the whole stack with one exchange when a free list runs dry. The owner is found from the
// block's address: slabs are aligned to kSlabAlign and start with a header naming their pool.
#pragma once

#include <array>
#include <atomic>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <vector>

#include "uavwarp/event.hpp"

namespace uavwarp::detail {

class EventPool {
 public:
  static constexpr std::size_t kMinBlock = 64;  // header only
  static constexpr int kClasses = 40;           // up to 32 MiB per event
  static constexpr std::size_t kSlabAlign = std::size_t{1} << 16;

  EventPool() = default;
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
      take_returned();
      e = free_[cls];
    }
    if (e != nullptr) [[likely]] {
      free_[cls] = e->next_.load(std::memory_order_relaxed);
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
    EventPool* owner = owner_of(e);
    if (owner == this) [[likely]] {
      e->next_.store(free_[cls], std::memory_order_relaxed);
      free_[cls] = e;
      return;
    }
    Event* head = owner->returned_.load(std::memory_order_relaxed);
    do {
      e->next_.store(head, std::memory_order_relaxed);
    } while (!owner->returned_.compare_exchange_weak(head, e, std::memory_order_release,
                                                     std::memory_order_relaxed));
  }

  // Bytes of blocks handed out and not yet released through this pool (may go negative for a
  // pool that frees more foreign blocks than it allocates; sum over pools is exact).
  std::int64_t in_use() const noexcept { return in_use_; }

  // Bytes of slabs this pool holds (what it took from the system).
  std::size_t reserved_bytes() const noexcept { return reserved_; }

 private:
  struct SlabHeader {
    EventPool* owner;
  };
  static constexpr std::size_t kHeaderBytes = 64;  // keeps blocks kPayloadAlign-aligned
  static_assert(kHeaderBytes % kPayloadAlign == 0 && sizeof(SlabHeader) <= kHeaderBytes);

  // Every block lies within kSlabAlign bytes of its slab's start (a big block gets a slab of its
  // own, with the block right after the header).
  static EventPool* owner_of(const Event* e) noexcept {
    const auto base = reinterpret_cast<std::uintptr_t>(e) & ~(kSlabAlign - 1);
    return reinterpret_cast<const SlabHeader*>(base)->owner;
  }

  // Moves every block other pools handed back onto this pool's free lists.
  void take_returned() noexcept {
    Event* e = returned_.exchange(nullptr, std::memory_order_acquire);
    while (e != nullptr) {
      Event* next = e->next_.load(std::memory_order_relaxed);
      const int cls = e->size_class_;
      e->next_.store(free_[cls], std::memory_order_relaxed);
      free_[cls] = e;
      e = next;
    }
  }

  Event* refill(int cls) {
    const std::size_t bs = block_bytes(cls);
    const bool own_slab = bs > kSlabAlign - kHeaderBytes;
    const std::size_t slab = own_slab ? kHeaderBytes + bs : kSlabAlign;
    auto* base = static_cast<std::byte*>(::operator new[](slab, std::align_val_t{kSlabAlign}));
    slabs_.emplace_back(base);
    reserved_ += slab;
    ::new (base) SlabHeader{this};
    std::byte* first = base + kHeaderBytes;
    // Thread all blocks but the first onto the free list, in address order.
    const std::size_t n = (slab - kHeaderBytes) / bs;
    for (std::size_t i = n; i-- > 1;) {
      auto* b = reinterpret_cast<Event*>(first + i * bs);
      b->next_.store(free_[cls], std::memory_order_relaxed);
      free_[cls] = b;
    }
    return reinterpret_cast<Event*>(first);
  }

  struct AlignedDelete {
    void operator()(std::byte* p) const noexcept {
      ::operator delete[](p, std::align_val_t{kSlabAlign});
    }
  };

  std::array<Event*, kClasses> free_{};
  std::vector<std::unique_ptr<std::byte[], AlignedDelete>> slabs_;
  std::int64_t in_use_ = 0;
  std::size_t reserved_ = 0;
  // Written by other workers; on its own cache line so their pushes do not slow the owner's
  // allocations.
  alignas(64) std::atomic<Event*> returned_{nullptr};
};

}  // namespace uavwarp::detail
