#pragma once

// The lock-step barrier. std::barrier (libstdc++) spins a few rounds and then sleeps on a futex,
// so at a fine-grained window (paper.toml: tens of microseconds of work per window, three
// barriers each) a worker that arrives first is usually asleep when the last one arrives and
// pays a wake-up. With a core per worker this one spins for about a millisecond first and only
// then sleeps (C++20 atomic wait); with more workers than cores it sleeps almost at once, as
// std::barrier does, so that the worker still running gets the core.

#include <atomic>
#include <cstdint>

#include "cpu_relax.hpp"
#include "spin_policy.hpp"

namespace uavwarp::detail {

class SpinBarrier {
 public:
  // spin: pause spins before sleeping when every party has a core (Tuning::barrier_spin).
  SpinBarrier(unsigned parties, unsigned spin)
      : parties_(parties), left_(parties), spin_limit_(spin_limit(parties, spin)) {}

  void arrive_and_wait() noexcept {
    const std::uint32_t phase = phase_.load(std::memory_order_acquire);
    if (left_.fetch_sub(1, std::memory_order_acq_rel) == 1) {
      left_.store(parties_, std::memory_order_relaxed);
      phase_.store(phase + 1, std::memory_order_release);  // publishes left_ too
      phase_.notify_all();
      return;
    }
    for (unsigned i = 0; i < spin_limit_; ++i) {
      if (phase_.load(std::memory_order_acquire) != phase) return;
      cpu_relax();
    }
    while (phase_.load(std::memory_order_acquire) == phase)
      phase_.wait(phase, std::memory_order_acquire);
  }

 private:
  const unsigned parties_;
  alignas(64) std::atomic<unsigned> left_;
  alignas(64) std::atomic<std::uint32_t> phase_{0};
  const unsigned spin_limit_;
};

}  // namespace uavwarp::detail
