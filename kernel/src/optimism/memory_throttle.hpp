// The memory budget (kernel.memory_mb), decided at each GVT round by the worker completing it: at
// the budget, only events within one lookahead of GVT run (the LPs furthest ahead wait). If what
// no throttling can reclaim (the pending events) stays above the budget for many rounds, the
// budget cannot be met and the run fails with a clear message instead of thrashing.
#pragma once

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>

namespace uavwarp::detail {

class MemoryThrottle {
 public:
  explicit MemoryThrottle(double memory_mb)
      : budget_(memory_mb > 0 ? static_cast<std::int64_t>(memory_mb * 1048576.0) : 0) {}

  bool enabled() const { return budget_ != 0; }
  bool throttled() const { return throttled_.load(std::memory_order_relaxed); }
  std::uint64_t rounds() const { return rounds_.load(std::memory_order_relaxed); }

  // A round's totals: mem in use, of which pending bytes, at GVT g. Returns the run's failure
  // when the budget cannot be met.
  std::optional<std::string> update(std::int64_t mem, std::int64_t pending, double g) {
    if (budget_ == 0) return std::nullopt;
    const bool was = throttled_.load(std::memory_order_relaxed);
    const bool now = mem > budget_ || (was && mem > budget_ * 8 / 10);
    throttled_.store(now, std::memory_order_relaxed);
    if (now) rounds_.fetch_add(1, std::memory_order_relaxed);
    const bool stuck = pending > budget_;
    const std::uint32_t n = stuck ? stalled_.fetch_add(1, std::memory_order_relaxed) + 1 : 0;
    if (!stuck) stalled_.store(0, std::memory_order_relaxed);
    if (n < 16) return std::nullopt;
    char buf[320];
    std::snprintf(buf, sizeof buf,
                  "memory budget exhausted: %.1f MB in use (%.1f MB of pending events that no "
                  "throttling can reclaim) exceeds kernel.memory_mb = %.3g at GVT %.6g; raise "
                  "the budget (--memory-mb)",
                  static_cast<double>(mem) / 1048576.0, static_cast<double>(pending) / 1048576.0,
                  static_cast<double>(budget_) / 1048576.0, g);
    return std::string(buf);
  }

 private:
  std::int64_t budget_;
  // Touched only by the worker completing a round (one after another) and read by all.
  std::atomic<bool> throttled_{false};
  std::atomic<std::uint64_t> rounds_{0};
  std::atomic<std::uint32_t> stalled_{0};
};

}  // namespace uavwarp::detail
