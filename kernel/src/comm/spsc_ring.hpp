// A bounded single-producer single-consumer ring of pointers. SpscRing (of event pointers) is one
// per ordered pair of workers, so every inbox is a set of these and no index is written by two
// threads; the progress thread (progress_thread.hpp) passes byte parcels through them too.
//
// Why not a linked queue through the events: the consumer of a linked queue learns where the next
// event is only by reading the current one, a line that the other core wrote, so the transfers
// (about 200 ns each on this machine) happen one after another. Here the consumer reads eight
// pointers per line and can ask for all of a batch's events at once (prefetch), so their
// transfers overlap. Producers publish a batch with one store; each side caches the other's index
// and reads it again only when the ring looks full (or empty). FIFO, which the anti-message
// protocol relies on: from one sender, a positive always arrives before its anti-message.
#pragma once

#include <atomic>
#include <cstddef>
#include <memory>

#include "uavwarp/event.hpp"

namespace uavwarp::detail {

template <class T>
class BasicSpscRing {
 public:
  // capacity: a power of two.
  explicit BasicSpscRing(std::size_t capacity = 4096)
      : mask_(capacity - 1), slots_(std::make_unique<T[]>(capacity)) {}
  BasicSpscRing(const BasicSpscRing&) = delete;
  BasicSpscRing& operator=(const BasicSpscRing&) = delete;

  // Producer: stages e; false when the ring is full (keep it and try again later).
  bool push(T e) noexcept {
    if (ptail_ - phead_ > mask_) {
      phead_ = head_.load(std::memory_order_acquire);
      if (ptail_ - phead_ > mask_) return false;
    }
    slots_[ptail_ & mask_] = e;
    ++ptail_;
    return true;
  }
  // Producer: makes everything staged visible to the consumer.
  void publish() noexcept { tail_.store(ptail_, std::memory_order_release); }

  // Consumer: takes up to max events, oldest first; returns how many.
  std::size_t pop(T* out, std::size_t max) noexcept {
    if (chead_ == ctail_) {
      ctail_ = tail_.load(std::memory_order_acquire);
      if (chead_ == ctail_) return 0;
    }
    const std::size_t n = ctail_ - chead_ < max ? ctail_ - chead_ : max;
    for (std::size_t i = 0; i < n; ++i) out[i] = slots_[(chead_ + i) & mask_];
    chead_ += n;
    head_.store(chead_, std::memory_order_release);
    return n;
  }

 private:
  const std::size_t mask_;
  const std::unique_ptr<T[]> slots_;
  alignas(64) std::atomic<std::size_t> tail_{0};  // written by the producer
  alignas(64) std::atomic<std::size_t> head_{0};  // written by the consumer
  alignas(64) std::size_t ptail_ = 0;             // producer's own: staged end
  std::size_t phead_ = 0;                         // producer's copy of head_
  alignas(64) std::size_t chead_ = 0;             // consumer's own
  std::size_t ctail_ = 0;                         // consumer's copy of tail_
};

using SpscRing = BasicSpscRing<Event*>;

}  // namespace uavwarp::detail
