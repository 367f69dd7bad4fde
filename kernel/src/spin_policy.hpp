// How long a waiting thread spins before it gives up its core, for every wait that spins (the
// optimistic worker's idle loop, lock-step's barrier): one rule, so that the two cannot drift.
#pragma once

#include <algorithm>
#include <chrono>
#include <thread>

#include "cpu_relax.hpp"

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

// One step of a waiter's back-off, its `spins`-th wait in a row (from 1): a pause instruction
// while below `limit`, then a yield of the core up to 4 x limit, then a nap.
inline void back_off(unsigned spins, unsigned limit, std::chrono::microseconds nap) {
  if (spins < limit)
    cpu_relax();
  else if (spins < limit * 4)
    std::this_thread::yield();
  else
    std::this_thread::sleep_for(nap);
}

}  // namespace uavwarp::detail
