// Real-time pacing (run.realtime): virtual time tied to the wall clock, so that a run commits no
// faster than `factor` units of virtual time per wall second, and a record of how far the
// committed virtual time fell behind the clock. Internal to the kernel.
//
// The clock: virtual time `start` (0, or the checkpoint a run resumes from) at construction,
// then `factor` per wall second. Results never depend on it, only when things happen.
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <thread>

#include "time_limits.hpp"
#include "uavwarp/event.hpp"

namespace uavwarp::detail {

class Pacer {
 public:
  using Clock = std::chrono::steady_clock;

  // stop, interrupt: RunOptions::stop and ::interrupt. Once either is set, wait_until() waits no
  // more: a run that is ending does not wait for a far-off time (at a hundredth of real time the
  // next slice can be minutes away).
  Pacer(double factor, Time start, const std::atomic<bool>* stop,
        const std::atomic<bool>* interrupt)
      : factor_(factor),
        start_(start),
        stop_(stop),
        interrupt_(interrupt),
        t0_(Clock::now()),
        last_(t0_),
        committed_(start) {}

  double factor() const noexcept { return factor_; }
  // The virtual time the wall clock stands at. Any thread.
  Time now() const noexcept { return at(Clock::now()); }

  // Waits until the wall clock reaches virtual time t, or a stop or an interrupt (looked at every
  // 20 ms at most). Any thread.
  void wait_until(Time t) const {
    for (;;) {
      const double wall_ahead = (t - now()) / factor_;
      if (!(wall_ahead > 0) || released()) return;
      std::this_thread::sleep_for(std::chrono::duration<double>(std::min(wall_ahead, 0.02)));
    }
  }

  // Everything below `committed` is committed and delivered. Only the thread that delivers
  // committed output calls this (and lag()).
  void observe(Time committed) noexcept {
    const auto now = Clock::now();
    accumulate(now);
    committed_ = committed;
  }
  // How far the committed virtual time trails the clock now (0 when it is ahead).
  Time lag() const noexcept { return std::max(0.0, now() - committed_); }
  // Over the run so far: the largest lag, and its mean over wall time.
  Time lag_max() const noexcept { return std::max(0.0, max_); }
  Time lag_mean() const noexcept {
    const double span = seconds(last_ - t0_);
    return span > 0 ? area_ / span : 0.0;
  }

 private:
  static double seconds(Clock::duration d) noexcept {
    return std::chrono::duration<double>(d).count();
  }
  Time at(Clock::time_point w) const noexcept { return start_ + seconds(w - t0_) * factor_; }
  bool released() const noexcept {
    return (stop_ != nullptr && stop_->load(std::memory_order_relaxed)) ||
           (interrupt_ != nullptr && interrupt_->load(std::memory_order_relaxed));
  }

  // Adds the lag since the last observation, during which the committed time stood at
  // committed_: the integral of max(0, V(w) - committed_) over [last_, now], exact because the
  // clock's virtual time V is linear in wall time (so a run observed once per time slice and one
  // observed every 2 ms give the same mean).
  void accumulate(Clock::time_point now) noexcept {
    const double a = at(last_) - committed_, b = at(now) - committed_;
    const double dt = seconds(now - last_);
    if (b > 0 && dt > 0) area_ += (a >= 0 ? (a + b) / 2 : b * b / (2 * (b - a))) * dt;
    max_ = std::max(max_, b);
    last_ = now;
  }

  double factor_;
  Time start_;
  const std::atomic<bool>* stop_;
  const std::atomic<bool>* interrupt_;
  Clock::time_point t0_, last_;
  Time committed_;
  double area_ = 0;  // lag x wall seconds
  double max_ = 0;
};

}  // namespace uavwarp::detail
