// The pending-event set: a 4-ary min-heap of (key, event) pairs. Keys are stored inline so a
// comparison never chases the event pointer; four children per node halve the depth of a binary
// heap and keep siblings in one cache line pair.
#pragma once

#include <cstddef>
#include <vector>

#include "uavwarp/event.hpp"

namespace uavwarp::detail {

class PendingSet {
 public:
  struct Entry {
    EventKey key;
    Event* ev;
  };

  bool empty() const noexcept { return heap_.empty(); }
  std::size_t size() const noexcept { return heap_.size(); }
  const Entry& top() const noexcept { return heap_.front(); }
  void reserve(std::size_t n) { heap_.reserve(n); }

  void push(Event* e) {
    heap_.push_back({e->key_, e});
    sift_up(heap_.size() - 1);
  }

  Event* pop() noexcept {
    Event* out = heap_.front().ev;
    const Entry last = heap_.back();
    heap_.pop_back();
    if (!heap_.empty()) {
      heap_.front() = last;
      sift_down_from(0);
    }
    return out;
  }

  // Removes every entry for which pred(event) holds (used when an LP leaves a worker or when
  // cancelled events are purged in bulk); O(n).
  template <class Pred>
  void remove_if(Pred pred) {
    std::size_t w = 0;
    for (std::size_t r = 0; r < heap_.size(); ++r)
      if (!pred(heap_[r].ev)) heap_[w++] = heap_[r];
    heap_.resize(w);
    for (std::size_t i = heap_.size() / kArity + 1; i-- > 0;)
      if (i < heap_.size()) sift_down_from(i);
  }

  void clear() noexcept { heap_.clear(); }

 private:
  static constexpr std::size_t kArity = 4;

  void sift_up(std::size_t i) noexcept {
    const Entry x = heap_[i];
    while (i > 0) {
      const std::size_t p = (i - 1) / kArity;
      if (!(x.key < heap_[p].key)) break;
      heap_[i] = heap_[p];
      i = p;
    }
    heap_[i] = x;
  }

  void sift_down_from(std::size_t i) noexcept {
    const Entry x = heap_[i];
    const std::size_t n = heap_.size();
    for (;;) {
      const std::size_t c0 = i * kArity + 1;
      if (c0 >= n) break;
      std::size_t best = c0;
      const std::size_t cend = c0 + kArity < n ? c0 + kArity : n;
      for (std::size_t c = c0 + 1; c < cend; ++c)
        if (heap_[c].key < heap_[best].key) best = c;
      if (!(heap_[best].key < x.key)) break;
      heap_[i] = heap_[best];
      i = best;
    }
    heap_[i] = x;
  }

  std::vector<Entry> heap_;
};

}  // namespace uavwarp::detail
