// Dmitry Vyukov's intrusive multi-producer single-consumer queue, linked through Event::next_.
// Push is one atomic exchange; per-producer FIFO order is kept, which the anti-message protocol
// relies on in shared memory (a positive always arrives before its anti-message from one worker).
#pragma once

#include <atomic>

#include "uavwarp/event.hpp"

namespace uavwarp::detail {

class MpscQueue {
 public:
  MpscQueue() : head_(&stub_), tail_(&stub_) {}
  MpscQueue(const MpscQueue&) = delete;
  MpscQueue& operator=(const MpscQueue&) = delete;

  void push(Event* e) noexcept {
    e->next_.store(nullptr, std::memory_order_relaxed);
    Event* prev = head_.exchange(e, std::memory_order_acq_rel);
    prev->next_.store(e, std::memory_order_release);
  }

  // Returns nullptr when empty or when a producer is between its two steps (retry later).
  Event* pop() noexcept {
    Event* tail = tail_;
    Event* next = tail->next_.load(std::memory_order_acquire);
    if (tail == &stub_) {
      if (next == nullptr) return nullptr;
      tail_ = next;
      tail = next;
      next = next->next_.load(std::memory_order_acquire);
    }
    if (next != nullptr) {
      tail_ = next;
      return tail;
    }
    if (tail != head_.load(std::memory_order_acquire)) return nullptr;
    push(&stub_);
    next = tail->next_.load(std::memory_order_acquire);
    if (next != nullptr) {
      tail_ = next;
      return tail;
    }
    return nullptr;
  }

 private:
  alignas(64) std::atomic<Event*> head_;
  alignas(64) Event* tail_;
  Event stub_;
};

}  // namespace uavwarp::detail
