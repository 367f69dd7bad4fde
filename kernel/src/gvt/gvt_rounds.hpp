// GVT rounds, shared by the workers: a Mattern-style two-colour cut in shared memory that stops
// no one. Any worker may start a round; each worker joins it when it notices it (or receives a
// message of the new colour), flushes what it holds for others and reports its cut (CutReport);
// old-colour messages received after a cut lower that worker's late minimum. The round completes
// when every worker has cut and every old-colour message has been received; whichever worker sees
// this first claims the round, computes GVT and publishes it. A worker's own side (its colour and
// its message counts) is GvtMember.
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <cstdint>
#include <optional>
#include <vector>

#include "time_limits.hpp"

namespace uavwarp::detail {

// What one worker reports at its cut of a round, read by whoever completes the round. Written
// only by that worker (late_min and recv_old also between cuts); reported last, with release.
struct alignas(64) CutReport {
  std::atomic<std::uint64_t> reported{0};  // the latest round this worker has cut
  std::atomic<double> local_min{kInf};     // its earliest pending event at the cut
  std::atomic<double> late_min{kInf};      // earliest old-colour message received since the cut
  std::atomic<std::uint64_t> sent_before_cut{0};
  std::atomic<std::uint64_t> recv_old{0};  // old-colour messages received, all rounds so far
};

class GvtRounds {
 public:
  // GVT of the latest rounds by round number (mod kHistory): a worker that finds two or more
  // rounds completed since it last looked still commits round by round. One further behind than
  // that merges the older rounds into the next.
  static constexpr std::uint64_t kHistory = 64;

  explicit GvtRounds(unsigned workers) : reports_(workers) {}

  CutReport& report(unsigned worker) { return reports_[worker]; }
  std::uint64_t started() const { return round_.load(std::memory_order_acquire); }
  std::uint64_t done() const { return done_.load(std::memory_order_acquire); }
  double gvt() const { return gvt_.load(std::memory_order_acquire); }
  double gvt_of(std::uint64_t round) const {
    return history_[round % kHistory].load(std::memory_order_relaxed);
  }

  // Starts the next round unless one is running; true when this call started it.
  bool start_next() {
    const std::uint64_t done = done_.load(std::memory_order_acquire);
    std::uint64_t expected = done;
    return round_.load(std::memory_order_relaxed) == done &&
           round_.compare_exchange_strong(expected, done + 1, std::memory_order_acq_rel);
  }

  // Round r's GVT when every worker has cut it and every message sent before the cuts has been
  // received, and this caller is the first to see it; nullopt otherwise. The caller then
  // publishes the round (after anything the round decides, such as a move of an LP).
  std::optional<double> claim(std::uint64_t r) {
    std::uint64_t sent = 0, recv = 0;
    for (const CutReport& c : reports_) {
      if (c.reported.load(std::memory_order_acquire) < r) return std::nullopt;
      sent += c.sent_before_cut.load(std::memory_order_relaxed);
    }
    for (const CutReport& c : reports_) recv += c.recv_old.load(std::memory_order_acquire);
    if (recv != sent) return std::nullopt;
    std::uint64_t expected = r - 1;
    if (!claimed_.compare_exchange_strong(expected, r, std::memory_order_acq_rel))
      return std::nullopt;
    double g = kInf;
    for (const CutReport& c : reports_)
      g = std::min({g, c.local_min.load(std::memory_order_relaxed),
                    c.late_min.load(std::memory_order_relaxed)});
    return g;
  }

  // Across processes (gvt/rank_rounds.hpp): this process's part of round r once every worker
  // has cut it: messages sent before the cuts, old-colour messages received so far, and the
  // earliest time (read after the receipts, so it covers them).
  struct Part {
    std::uint64_t sent = 0, received = 0;
    double min = kInf;
  };
  std::optional<Part> part(std::uint64_t r) const {
    Part p;
    for (const CutReport& c : reports_) {
      if (c.reported.load(std::memory_order_acquire) < r) return std::nullopt;
      p.sent += c.sent_before_cut.load(std::memory_order_relaxed);
    }
    for (const CutReport& c : reports_) p.received += c.recv_old.load(std::memory_order_acquire);
    for (const CutReport& c : reports_)
      p.min = std::min({p.min, c.local_min.load(std::memory_order_relaxed),
                        c.late_min.load(std::memory_order_relaxed)});
    return p;
  }
  // Across processes: a message of round r's colour came from another process, so round r has
  // started; starts it here too if this process has completed the one before.
  void join(std::uint64_t r) {
    std::uint64_t expected = r - 1;
    if (done_.load(std::memory_order_acquire) == r - 1)
      round_.compare_exchange_strong(expected, r, std::memory_order_acq_rel);
  }
  // Whether some worker has already cut a round after r (drawn in by another process's message).
  bool cut_beyond(std::uint64_t r) const {
    for (const CutReport& c : reports_)
      if (c.reported.load(std::memory_order_acquire) > r) return true;
    return false;
  }

  void publish(std::uint64_t r, double g) {
    history_[r % kHistory].store(g, std::memory_order_relaxed);
    gvt_.store(g, std::memory_order_release);
    done_.store(r, std::memory_order_release);
  }

 private:
  std::vector<CutReport> reports_;
  alignas(64) std::atomic<std::uint64_t> round_{0};    // latest round started
  alignas(64) std::atomic<std::uint64_t> claimed_{0};  // latest round whose result is claimed
  alignas(64) std::atomic<std::uint64_t> done_{0};     // latest round completed
  std::atomic<double> gvt_{-kInf};
  std::array<std::atomic<double>, kHistory> history_{};
};

}  // namespace uavwarp::detail
