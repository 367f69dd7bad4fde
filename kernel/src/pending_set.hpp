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
//   their (cold) headers at every level; here each header is read once, in the refill, asked
//   for a few ahead. The run is sorted by merging the ascending runs it arrives in: an actor
//   sends in the order it runs, so one slice's sends come nearly in the next slice's order
//   (large.toml: 3 runs per refill of 7,000 events sequentially, 6 per worker at 2 threads,
//   where std::sort cost 2.7% and 4.8% of the samples). Keys kept in the far list instead of
//   read from the headers were no faster there, and twice the far list's bytes cost PHOLD 1-3%.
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
      // The headers are cold (written a slice ago): ask for them a few ahead.
      constexpr std::size_t kAhead = 16;
      const std::size_t n = moving_.size();
      for (std::size_t i = 0; i < std::min(n, kAhead); ++i) __builtin_prefetch(moving_[i].ev);
      for (std::size_t i = 0; i < n; ++i) {
        if (i + kAhead < n) __builtin_prefetch(moving_[i + kAhead].ev);
        run_.push_back({moving_[i].ev->key_, moving_[i].ev});
      }
      sort_run();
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

  // Sorts run_ by merging its ascending runs pairwise, through merged_ (kept for its capacity);
  // with more runs than kMergeRuns (the order carries little), std::sort.
  void sort_run() noexcept {
    static constexpr std::size_t kMergeRuns = 64;
    const std::size_t n = run_.size();
    starts_.clear();
    starts_.push_back(0);
    for (std::size_t i = 1; i < n; ++i)
      if (run_[i].key < run_[i - 1].key) {
        if (starts_.size() == kMergeRuns) {
          std::sort(run_.begin(), run_.end(),
                    [](const Keyed& a, const Keyed& b) { return a.key < b.key; });
          return;
        }
        starts_.push_back(i);
      }
    starts_.push_back(n);
    if (merged_.size() < n) merged_.resize(n);
    const auto by_key = [](const Keyed& a, const Keyed& b) { return a.key < b.key; };
    while (starts_.size() > 2) {  // runs [starts_[k], starts_[k + 1]), then n
      const Keyed* in = run_.data();
      Keyed* out = merged_.data();
      std::size_t kept = 0;
      std::size_t k = 0;
      for (; k + 2 < starts_.size(); k += 2) {
        std::merge(in + starts_[k], in + starts_[k + 1], in + starts_[k + 1], in + starts_[k + 2],
                   out + starts_[k], by_key);
        starts_[kept++] = starts_[k];
      }
      if (k + 1 < starts_.size()) {  // an odd run left over
        std::copy(in + starts_[k], in + starts_[k + 1], out + starts_[k]);
        starts_[kept++] = starts_[k];
      }
      starts_[kept++] = n;
      starts_.resize(kept);
      std::swap(run_, merged_);  // merged_ may have been the longer: run_ keeps the first n
      run_.resize(n);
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
  std::vector<Entry> moving_;        // the refill's scratch, kept for its capacity
  std::vector<Keyed> merged_;        // sort_run()'s other buffer, kept for its capacity
  std::vector<std::size_t> starts_;  // sort_run()'s runs
  Time far_min_ = kInf;
  Time threshold_ = -kInf;
  Time width_;
  std::uint64_t refills_ = 0, sorted_refills_ = 0;
  std::uint64_t scanned_ = 0, popped_ = 0;  // since the width was last judged
};

}  // namespace uavwarp::detail
