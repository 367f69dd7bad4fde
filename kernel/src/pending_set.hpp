// The pending-event set: the near future in order, the far future in an unordered list.
//
// Events at or above the threshold are appended to `far_` in O(1). Below it they are in order:
// when the near tier is empty and the top is asked for, every far event below the earliest far
// time plus a width moves into it at once, and the threshold moves up to that bound. A
// time-stepped model sends every message one time slice (its lookahead) ahead, so with the width
// at the lookahead no send touches the ordered part, and that part holds one slice instead of
// two. It is the two-tier special case of Tang and Goh's ladder queue. Lock-step, which knows its
// windows, moves exactly one window into the near tier at a time (take_below).
//
// The near tier is ordered one of two ways, chosen at each refill from the times it moves:
// - mostly equal times (the UAV scenarios: every UAV ticks at the same instant): a sorted run of
//   full keys, popped from the front. In a heap, equal times are decided by the events' keys in
//   their (cold) headers at every level; here each header is read once, in the refill.
// - mostly distinct times (PHOLD): the EventHeap, built in O(n); it decides on the inline time
//   alone (sorting them cost PHOLD's lock-step 20% of its samples).
// Events pushed below the threshold after a refill (stragglers, rollbacks, zero-delay sends) go
// into the heap either way, and pop takes the smaller of the heap's top and the run's front.
//
// The width only grows: when scanning the far list has cost more than 8 entries per event
// popped, over enough pops to tell, it doubles. A width past the spread of the pending times
// leaves the heap alone, as it was before the far list existed.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "event_heap.hpp"
#include "time_limits.hpp"

namespace uavwarp::detail {

class PendingSet {
 public:
  using Top = EventHeap::Top;

  // width: the first threshold step; the model's lookahead is the natural one. 0 = estimate it at
  // the first refill.
  explicit PendingSet(Time width = 0.0) : width_(width > 0 && std::isfinite(width) ? width : 0) {}

  // Invariant: every time in the near tier (run and heap) is below threshold_, every time in far_
  // is at or above it. The near tier is refilled lazily, when it is empty and the top is asked
  // for: not when its last event leaves, since the next events may be about to arrive.
  bool empty() const noexcept { return near_empty() && far_.empty(); }
  std::size_t size() const noexcept { return run_.size() - head_ + heap_.size() + far_.size(); }
  Time top_time() noexcept {
    settle();
    return near_top_time();
  }
  Event* top_event() noexcept {
    settle();
    return from_run() ? run_[head_].ev : heap_.top_event();
  }
  Top top() noexcept {
    settle();
    return from_run() ? Top{run_[head_].key, run_[head_].ev} : heap_.top();
  }
  // The earliest pending time (infinity if none), without refilling.
  Time min_time() const noexcept {
    if (!near_empty()) return near_top_time();
    return far_.empty() ? kInf : far_min_;
  }
  void reserve(std::size_t n) {
    run_.reserve(n);
    heap_.reserve(n);
    far_.reserve(n);
    moving_.reserve(n);
  }

  void push(Event* e) {
    const Time t = e->key_.time;
    if (t < threshold_) {
      heap_.push(e);
    } else if (empty()) {  // (a threshold that no pending event needs any more)
      heap_.push(e);
      threshold_ = width_ > 0 ? t + width_ : std::nextafter(t, kInf);
    } else {
      far_.push_back({t, e});
      far_min_ = std::min(far_min_, t);
    }
  }

  Event* pop() noexcept {
    settle();
    return pop_near();
  }

  // Lock-step: moves every event below `bound` (the window's end) into the near tier. Then, with
  // no pushes below the bound in between, pop_near() while near_top_time() < bound runs the
  // window in order.
  void take_below(Time bound) noexcept {
    if (far_.empty() || !(far_min_ < bound)) return;
    if (near_empty()) {
      refill(bound);
      return;
    }
    threshold_ = bound;
    std::size_t w = 0;
    far_min_ = kInf;
    for (const Entry& x : far_) {
      if (x.time < bound) {
        heap_.push(x.ev);
      } else {
        far_[w++] = x;
        far_min_ = std::min(far_min_, x.time);
      }
    }
    far_.resize(w);
  }
  bool near_empty() const noexcept { return head_ == run_.size() && heap_.empty(); }
  Time near_top_time() const noexcept {
    return from_run() ? run_[head_].key.time : heap_.top_time();
  }
  Event* near_top_event() const noexcept { return from_run() ? run_[head_].ev : heap_.top_event(); }
  Event* pop_near() noexcept {
    ++popped_;
    if (from_run()) {
      Event* out = run_[head_++].ev;
      if (head_ < run_.size()) __builtin_prefetch(run_[head_].ev);
      return out;
    }
    return heap_.pop();
  }

  // Removes every event for which pred(event) holds (an LP leaving a worker, cancelled events
  // purged in bulk); O(n).
  template <class Pred>
  void remove_if(Pred pred) {
    heap_.remove_if(pred);
    std::size_t w = head_;
    for (std::size_t r = head_; r < run_.size(); ++r)
      if (!pred(run_[r].ev)) run_[w++] = run_[r];
    run_.resize(w);
    w = 0;
    far_min_ = kInf;
    for (const Entry& x : far_)
      if (!pred(x.ev)) {
        far_[w++] = x;
        far_min_ = std::min(far_min_, x.time);
      }
    far_.resize(w);
  }

  void clear() noexcept {
    run_.clear();
    head_ = 0;
    heap_.clear();
    far_.clear();
    far_min_ = kInf;
    threshold_ = -kInf;
  }

  // For tests and benchmarks.
  Time width() const noexcept { return width_; }
  std::uint64_t refills() const noexcept { return refills_; }
  std::uint64_t sorted_refills() const noexcept { return sorted_refills_; }

 private:
  using Entry = EventHeap::Entry;
  struct Keyed {
    EventKey key;
    Event* ev;
  };
  static constexpr std::uint64_t kJudgeAfter = 4096;  // pops between judgements of the width

  bool from_run() const noexcept {
    if (head_ == run_.size()) return false;
    return heap_.empty() || run_[head_].key < heap_.top().key;
  }

  void settle() noexcept {
    if (near_empty() && !far_.empty()) [[unlikely]] {
      if (width_ == 0) width_ = first_width();
      refill(far_min_ + width_);
    }
  }

  // The near tier is empty: move every far event below `bound` into it (and those at the far
  // minimum, which may be infinite).
  void refill(Time bound) noexcept {
    ++refills_;
    const std::size_t scanned = far_.size();
    const Time lo = far_min_;
    threshold_ = bound;
    far_min_ = kInf;
    moving_.clear();
    std::size_t w = 0, ties = 0;
    Time last = -kInf;
    for (const Entry& x : far_) {
      if (x.time < bound || x.time == lo) {
        ties += x.time == last;
        last = x.time;
        moving_.push_back(x);
      } else {
        far_[w++] = x;
        far_min_ = std::min(far_min_, x.time);
      }
    }
    far_.resize(w);
    run_.clear();
    head_ = 0;
    // Far events arrive in no particular order, so equal neighbours mean few distinct times.
    if (ties * 4 > moving_.size()) {
      ++sorted_refills_;
      for (const Entry& x : moving_) run_.push_back({x.ev->key_, x.ev});
      std::sort(run_.begin(), run_.end(),
                [](const Keyed& a, const Keyed& b) { return a.key < b.key; });
      __builtin_prefetch(run_[0].ev);
    } else {
      for (const Entry& x : moving_) heap_.append_unordered(x);
      heap_.make_heap();
    }
    // A start-up with a few far-off events and little traffic is no reason to widen: lock-step's
    // first windows on the paper scenario widened it 32 times over when each refill was judged
    // alone.
    scanned_ += scanned;
    if (popped_ >= kJudgeAfter) {
      if (width_ > 0 && scanned_ > 8 * popped_) width_ *= 2;
      scanned_ = popped_ = 0;
    }
  }

  // With no lookahead to go by: 1/16 of the spread of the far list's times (rarely right at once;
  // the doubling does the rest).
  Time first_width() const noexcept {
    Time hi = far_min_;
    for (const Entry& x : far_) hi = std::max(hi, x.time);
    const Time w = (hi - far_min_) / 16;
    return w > 0 && std::isfinite(w) ? w : 1.0;
  }

  std::vector<Keyed> run_;  // sorted; run_[head_..] still pending
  std::size_t head_ = 0;
  EventHeap heap_;
  std::vector<Entry> far_;
  std::vector<Entry> moving_;  // the refill's scratch, kept for its capacity
  Time far_min_ = kInf;
  Time threshold_ = -kInf;
  Time width_;
  std::uint64_t refills_ = 0, sorted_refills_ = 0;
  std::uint64_t scanned_ = 0, popped_ = 0;  // since the width was last judged
};

}  // namespace uavwarp::detail
