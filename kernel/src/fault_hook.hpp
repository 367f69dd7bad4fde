// Test-only fault injection: each fault breaks one invariant of the optimistic executor on
// purpose, so that tests can see the invariant checks stop the run. Production code never sets
// it; the checks it exercises run in every build. Read only off the per-event path (GVT rounds,
// rollbacks, anti-messages).
#pragma once

#include <atomic>

namespace uavwarp::detail {

enum class Fault {
  none,
  gvt_backwards,             // a completed round reports a GVT below the last one
  gvt_too_high,              // a completed round reports a GVT above events still to run
  anti_mismatch,             // an anti-message's key differs from its twin's
  coast_without_checkpoint,  // a rollback finds no checkpoint to coast forward from
  safe_event_rolled_back,    // a rollback undoes an event run below the safe horizon
};

inline std::atomic<Fault> g_test_fault{Fault::none};

inline bool fault(Fault f) noexcept {
  return g_test_fault.load(std::memory_order_relaxed) == f;
}

}  // namespace uavwarp::detail
