// How long a waiting thread spins before it gives up its core, for every wait that spins (the
// optimistic worker's idle loop, lock-step's barrier): one rule, so that the two cannot drift.
#pragma once

#include <algorithm>
#include <thread>

namespace uavwarp::detail {

// Spins a waiter makes when there are more threads than cores: spinning then holds a core that
// the thread it waits for may need, so it gives the core back almost at once.
inline constexpr unsigned kOversubscribedSpins = 64;

// The spin limit for one of `threads` waiting threads: `spin` (from uavwarp::Tuning) when every
// thread has a core of its own, else kOversubscribedSpins.
inline unsigned spin_limit(unsigned threads, unsigned spin) {
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  return threads <= cores ? spin : kOversubscribedSpins;
}

}  // namespace uavwarp::detail
