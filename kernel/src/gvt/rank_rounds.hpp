// GVT rounds across processes: Mattern's cut extended over ranks. Inside a process the rounds run
// as before (gvt_rounds.hpp); a round completes only when every process's part agrees: the sum
// over all processes of messages sent before the cuts equals the sum of old-colour messages
// received. Each process's part is one snapshot (GvtRounds::part), taken once all its workers have
// cut, and the parts are combined by a non-blocking all-reduce (sums and minimum), repeated with a
// fresh snapshot while messages are still in transit. Every process sees the same results, so
// every one starts the same sequence of reductions, as a collective requires.
//
// Whoever of a process's workers polls drives it, one at a time (a flag, never waited on): the
// reduction is a collective, and only one may be in flight.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <optional>

#include "gvt/gvt_rounds.hpp"
#include "time_limits.hpp"
#include "uavwarp/interconnect.hpp"

namespace uavwarp::detail {

class RankRounds {
 public:
  struct Completed {
    std::uint64_t round;
    double gvt;
  };

  // end: the run's (its segment's) end time; once a round's GVT reaches it, no reduction starts.
  // interrupt: RunOptions::interrupt (null: none), which every reduction carries: once any
  // process's is set, every process learns it from the same reduction (interrupt_agreed()).
  explicit RankRounds(double end = kInf, const std::atomic<bool>* interrupt = nullptr)
      : end_(end), interrupt_(interrupt) {}

  // An interrupted run's cut moves the end down, before any worker runs on to it.
  void lower_end(double end) {
    end_.store(std::min(end_.load(std::memory_order_relaxed), end), std::memory_order_relaxed);
  }
  // Some process was interrupted before the run reached its end, as every process sees it.
  bool interrupt_agreed() const { return interrupt_agreed_.load(std::memory_order_acquire); }

  // Advances the reduction of the round after the last completed one; returns it when it has
  // completed (the caller publishes it), nullopt otherwise or when another worker is driving.
  // hint(): the earliest of this process's workers' hints (where they are), which the reduction
  // carries too: the slowest worker of the whole run, for the adaptive lead (slowest()).
  template <class Hint>
  std::optional<Completed> poll(GvtRounds& rounds, Interconnect& ic, Hint&& hint) {
    if (busy_.test_and_set(std::memory_order_acquire)) return std::nullopt;
    std::optional<Completed> c = step(rounds, ic, hint);
    busy_.clear(std::memory_order_release);
    return c;
  }

  std::uint64_t reductions() const { return reductions_.load(std::memory_order_relaxed); }
  // The slowest worker's hint over every process, as of the latest reduction.
  double slowest() const { return slowest_.load(std::memory_order_relaxed); }

 private:
  template <class Hint>
  std::optional<Completed> step(GvtRounds& rounds, Interconnect& ic, Hint& hint) {
    // A round completed here may not be published yet (its caller is still at it): it must not
    // be reduced again, or this process would start one reduction more than the others. Nor may
    // any start after a round that reached the end: the others start none, and the collectives
    // that follow the run (a checkpoint's, the results' gather) would pair with it.
    const std::uint64_t r = std::max(rounds.done(), completed_) + 1;
    if (!reducing_) {
      if (!(last_gvt_ < end_.load(std::memory_order_relaxed))) return std::nullopt;
      if (rounds.started() < r) return std::nullopt;
      const std::optional<GvtRounds::Part> p = rounds.part(r);
      if (!p) return std::nullopt;
      Interconnect::Reduction mine;
      mine.sums[0] = p->sent;
      mine.sums[1] = p->received;
      mine.mins[0] = p->min;
      mine.mins[1] = hint();
      mine.sums[2] = interrupt_ != nullptr && interrupt_->load(std::memory_order_relaxed) ? 1 : 0;
      ic.start_reduction(mine);
      reducing_ = true;
      reductions_.fetch_add(1, std::memory_order_relaxed);
      return std::nullopt;
    }
    Interconnect::Reduction all;
    if (!ic.test_reduction(all)) return std::nullopt;
    reducing_ = false;
    slowest_.store(all.mins[1], std::memory_order_relaxed);
    const bool complete = all.sums[0] == all.sums[1];
    // A round that reaches the end completes the run: an interrupt it carries comes too late.
    if (all.sums[2] != 0 && !(complete && !(all.mins[0] < end_.load(std::memory_order_relaxed))))
      interrupt_agreed_.store(true, std::memory_order_release);
    if (!complete) return std::nullopt;  // in transit: the next poll asks again
    completed_ = r;
    last_gvt_ = all.mins[0];
    return Completed{r, all.mins[0]};
  }

  std::atomic_flag busy_;
  bool reducing_ = false;        // under busy_, as are the two below
  std::uint64_t completed_ = 0;  // the latest round whose reduction completed
  double last_gvt_ = -kInf;      // its GVT
  std::atomic<std::uint64_t> reductions_{0};
  std::atomic<double> slowest_{kInf};  // unknown before the first reduction: no bound
  std::atomic<double> end_;
  const std::atomic<bool>* interrupt_;
  std::atomic<bool> interrupt_agreed_{false};
};

}  // namespace uavwarp::detail
