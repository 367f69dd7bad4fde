// Pooled event storage: size classes 64, 96, 128, 192, 256, 384, ... bytes (steps of 1.5x and 4/3x,
// so a small message wastes little: PHOLD's 72-byte event takes a 96-byte block) carved from slabs,
// recycled LIFO so the
// next allocation gets the most recently freed (cache-warm) block. One pool per worker thread, no
// locks; a block freed by another worker simply joins that worker's lists. Memory is reused for
// the whole run and returned only when the pool dies.
#pragma once

#include <array>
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
    e->next_.store(free_[cls], std::memory_order_relaxed);
    free_[cls] = e;
    in_use_ -= block_bytes(cls);
  }

  // Bytes of blocks handed out and not yet released through this pool (may go negative for a
  // pool that frees more foreign blocks than it allocates; sum over pools is exact).
  std::int64_t in_use() const noexcept { return in_use_; }

 private:
  Event* refill(int cls) {
    const std::size_t bs = block_bytes(cls);
    const std::size_t slab = bs >= (std::size_t{1} << 16) ? bs * 4 : (std::size_t{1} << 16);
    auto* base = static_cast<std::byte*>(::operator new[](slab, std::align_val_t{kPayloadAlign}));
    slabs_.emplace_back(base);
    // Thread all blocks but the first onto the free list, in address order.
    const std::size_t n = slab / bs;
    for (std::size_t i = n; i-- > 1;) {
      auto* b = reinterpret_cast<Event*>(base + i * bs);
      b->next_.store(free_[cls], std::memory_order_relaxed);
      free_[cls] = b;
    }
    return reinterpret_cast<Event*>(base);
  }

  struct AlignedDelete {
    void operator()(std::byte* p) const noexcept {
      ::operator delete[](p, std::align_val_t{kPayloadAlign});
    }
  };

  std::array<Event*, kClasses> free_{};
  std::vector<std::unique_ptr<std::byte[], AlignedDelete>> slabs_;
  std::int64_t in_use_ = 0;
};

}  // namespace uavwarp::detail
