// A 4-ary min-heap of (time, event) pairs: the PendingSet's near tier for distinct times. Only the
// time is stored inline: it decides almost every comparison, and a 16-byte entry puts a node's
// four children in one 64-byte line (the storage is offset so that every sibling group is
// line-aligned), half the memory traffic of inline full keys. Equal times fall back to the events'
// (gen, src, seq).
#pragma once

#include <cstddef>
#include <new>
#include <vector>

#include "uavwarp/event.hpp"

namespace uavwarp::detail {

class EventHeap {
 public:
  struct Entry {
    Time time;
    Event* ev;
  };
  struct Top {
    const EventKey& key;
    Event* ev;
  };

  EventHeap() : heap_(kPad) {}

  bool empty() const noexcept { return heap_.size() == kPad; }
  std::size_t size() const noexcept { return heap_.size() - kPad; }
  Time top_time() const noexcept { return heap_[kPad].time; }
  Event* top_event() const noexcept { return heap_[kPad].ev; }
  Top top() const noexcept { return {heap_[kPad].ev->key_, heap_[kPad].ev}; }
  void reserve(std::size_t n) { heap_.reserve(n + kPad); }

  void push(Event* e) {
    heap_.push_back({e->key_.time, e});
    sift_up(size() - 1, heap_.back());
  }

  // Floyd's bottom-up pop: the hole left by the minimum descends to a leaf along the smaller
  // children (three comparisons a level, none against the moved element), then the last element
  // rises from there, usually not at all, since it came from the bottom.
  Event* pop() noexcept {
    Event* out = at(0).ev;
    const Entry last = heap_.back();
    heap_.pop_back();
    const std::size_t n = size();
    if (n == 0) return out;
    std::size_t i = 0;
    for (;;) {
      const std::size_t c0 = i * kArity + 1;
      if (c0 + kArity <= n) {
        const std::size_t a = before(at(c0 + 1), at(c0)) ? c0 + 1 : c0;
        const std::size_t b = before(at(c0 + 3), at(c0 + 2)) ? c0 + 3 : c0 + 2;
        const std::size_t best = before(at(b), at(a)) ? b : a;
        at(i) = at(best);
        i = best;
      } else {
        if (c0 < n) {
          std::size_t best = c0;
          for (std::size_t c = c0 + 1; c < n; ++c)
            if (before(at(c), at(best))) best = c;
          at(i) = at(best);
          i = best;
        }
        break;
      }
    }
    sift_up(i, last);
    // The next event is known now, and will be needed after this one has run: ask for its header
    // line while this one runs (events wait long enough in the set to fall out of cache).
    __builtin_prefetch(at(0).ev);
    return out;
  }

  // Bulk build: append without order, then make_heap() once (Floyd's O(n) construction).
  void append_unordered(const Entry& x) { heap_.push_back(x); }
  void make_heap() noexcept {
    for (std::size_t i = size() / kArity + 1; i-- > 0;)
      if (i < size()) sift_down_from(i);
    if (!empty()) __builtin_prefetch(at(0).ev);
  }

  // Removes every entry for which pred(event) holds (used when an LP leaves a worker or when
  // cancelled events are purged in bulk); O(n).
  template <class Pred>
  void remove_if(Pred pred) {
    std::size_t w = kPad;
    for (std::size_t r = kPad; r < heap_.size(); ++r)
      if (!pred(heap_[r].ev)) heap_[w++] = heap_[r];
    heap_.resize(w);
    make_heap();
  }

  void clear() noexcept { heap_.resize(kPad); }

 private:
  static constexpr std::size_t kArity = 4;
  // Logical entry i sits at heap_[i + kPad]: children 4i+1..4i+4 then start at a multiple of 4.
  static constexpr std::size_t kPad = kArity - 1;

  template <class T>
  struct LineAligned {
    using value_type = T;
    LineAligned() = default;
    template <class U>
    LineAligned(const LineAligned<U>&) noexcept {}
    T* allocate(std::size_t n) {
      return static_cast<T*>(::operator new (n * sizeof(T), std::align_val_t{64}));
    }
    void deallocate(T* p, std::size_t) noexcept { ::operator delete (p, std::align_val_t{64}); }
    friend bool operator==(const LineAligned&, const LineAligned&) noexcept { return true; }
  };

  static bool before(const Entry& a, const Entry& b) noexcept {
    if (a.time != b.time) return a.time < b.time;
    const EventKey& x = a.ev->key_;
    const EventKey& y = b.ev->key_;
    if (x.gen != y.gen) return x.gen < y.gen;
    if (x.src != y.src) return x.src < y.src;
    return x.seq < y.seq;
  }

  Entry& at(std::size_t i) noexcept { return heap_[i + kPad]; }

  void sift_up(std::size_t i, const Entry x) noexcept {
    while (i > 0) {
      const std::size_t p = (i - 1) / kArity;
      if (!before(x, at(p))) break;
      at(i) = at(p);
      i = p;
    }
    at(i) = x;
  }

  void sift_down_from(std::size_t i) noexcept {
    const Entry x = at(i);
    const std::size_t n = size();
    for (;;) {
      const std::size_t c0 = i * kArity + 1;
      if (c0 >= n) break;
      std::size_t best = c0;
      const std::size_t cend = c0 + kArity < n ? c0 + kArity : n;
      for (std::size_t c = c0 + 1; c < cend; ++c)
        if (before(at(c), at(best))) best = c;
      if (!before(at(best), x)) break;
      at(i) = at(best);
      i = best;
    }
    at(i) = x;
  }

  std::vector<Entry, LineAligned<Entry>> heap_;
};

}  // namespace uavwarp::detail
