// Dynamic load balancing: LPs move between workers while the run goes on.
//
// LPs are placed in blocks at the start; a worker whose core runs slower (another process, a
// busy neighbour on a shared host) then holds everyone back: the others wait at the adaptive
// lead, or idle at the end. On the 2-core development machine one core often ran at 70% of the
// other's speed for hundreds of milliseconds, and each worker of a PHOLD reference run at 2
// threads waited 7-10% of the time, in turns. So the worker completing a GVT round compares how
// long each worker waited over the last Tuning::balance_rounds rounds, and when one waited clearly
// more than another twice in a row, moves one LP from the one that waited least to it.
//
// At most one LP moves at a time. The completing worker announces a move (fields, then round,
// both release) before it publishes the round; the LP's worker lets it go after it has committed
// that round (the owner table, then hand_over); the receiving worker takes it into its set before
// it commits any later round (take_handed), which ends the move.
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

#include "uavwarp/event.hpp"
#include "uavwarp/tuning.hpp"

namespace uavwarp::detail {

namespace optimistic {
struct Lp;
}

class LoadBalancer {
 public:
  // What a worker reported at its latest cut.
  struct Load {
    std::uint64_t idle_ns;    // time spent waiting so far
    std::uint64_t processed;  // events processed so far
    std::uint32_t lps;        // LPs it holds
  };
  struct Move {
    std::uint64_t round;  // announced at this round
    LpId lp;
    unsigned from, to;
  };

  // enabled: kernel.balance; forced_every: a move every that many rounds, round robin (tests).
  LoadBalancer(unsigned workers, bool enabled, unsigned forced_every, const Tuning& tuning)
      : workers_(workers),
        enabled_(enabled && workers > 1),
        forced_every_(workers > 1 ? forced_every : 0),
        rounds_(tuning.balance_rounds),
        threshold_(tuning.balance_threshold),
        idle_(workers),
        processed_(workers) {}

  // The move in flight, if any. The fields are read between two reads of the round: a newer
  // move (written only after this one completed) shows as a changed round.
  std::optional<Move> current() const {
    const std::uint64_t r = round_.load(std::memory_order_acquire);
    if (r == 0) return std::nullopt;
    const Move v{r, lp_.load(std::memory_order_acquire), from_.load(std::memory_order_acquire),
                 to_.load(std::memory_order_acquire)};
    if (round_.load(std::memory_order_acquire) != r) return std::nullopt;
    return v;
  }

  // Called by the worker completing round r, before it publishes the round. elapsed(): wall
  // nanoseconds since the run began; load(w): worker w's Load; owner(l): LP l's worker; lps: the
  // number of LPs.
  template <class Elapsed, class LoadOf, class OwnerOf>
  void plan(std::uint64_t r, Elapsed&& elapsed, LoadOf&& load, OwnerOf&& owner, LpId lps) {
    if ((!enabled_ && forced_every_ == 0) || round_.load(std::memory_order_acquire) != 0) return;
    unsigned from = 0, to = 0;
    if (forced_every_ != 0) {
      if (r % forced_every_ != 0) return;
      from = static_cast<unsigned>((r / forced_every_) % workers_);
      to = (from + 1) % workers_;
    } else if (!worth_moving(r, elapsed, load, from, to)) {
      return;
    }
    // The LP of `from` next to one of `to`'s, so that block partitions stay blocks; any of
    // `from`'s otherwise.
    std::optional<LpId> pick, any;
    for (LpId l = 0; l < lps && !pick; ++l) {
      if (owner(l) != from) continue;
      any = l;
      if ((l > 0 && owner(l - 1) == to) || (l + 1 < lps && owner(l + 1) == to)) pick = l;
    }
    if (!pick) pick = any;
    if (!pick) return;  // `from` holds no LP (tests' forced moves)
    lp_.store(*pick, std::memory_order_release);
    from_.store(from, std::memory_order_release);
    to_.store(to, std::memory_order_release);
    round_.store(r, std::memory_order_release);
  }

  // The LP's old worker, done with it (after it has changed the owner table).
  void hand_over(optimistic::Lp* lp) { handed_.store(lp, std::memory_order_release); }

  // The new worker: the LP once handed over (the move then ends), else null.
  optimistic::Lp* take_handed() {
    optimistic::Lp* lp = handed_.load(std::memory_order_acquire);
    if (lp == nullptr) return nullptr;
    handed_.store(nullptr, std::memory_order_relaxed);
    moves_.fetch_add(1, std::memory_order_relaxed);
    round_.store(0, std::memory_order_release);
    return lp;
  }

  std::uint64_t moves() const { return moves_.load(std::memory_order_relaxed); }

 private:
  // Over the window since the last decision: the worker that waited most (to) and the one that
  // waited least with two LPs or more (from). A move takes an average LP's work off `from` and
  // puts it on `to`: worth it only when the difference in waiting is larger than what the move
  // shifts (else the next window would move it back), and only when that holds twice in a row.
  template <class Elapsed, class LoadOf>
  bool worth_moving(std::uint64_t r, Elapsed&& elapsed, LoadOf&& load, unsigned& from,
                    unsigned& to) {
    if (r < window_round_.load(std::memory_order_relaxed) + rounds_) return false;
    const std::int64_t now = elapsed();
    const std::int64_t wall = now - window_ns_.load(std::memory_order_relaxed);
    window_round_.store(r, std::memory_order_relaxed);
    window_ns_.store(now, std::memory_order_relaxed);
    std::int64_t most = -1, least = std::numeric_limits<std::int64_t>::max();
    double rate_from = 0, rate_to = 0;  // events per busy nanosecond
    std::uint64_t from_events = 0;
    std::uint32_t from_lps = 1;
    for (unsigned w = 0; w < workers_; ++w) {
      const Load l = load(w);
      const auto d = static_cast<std::int64_t>(
          l.idle_ns - idle_[w].exchange(l.idle_ns, std::memory_order_relaxed));
      const std::uint64_t p =
          l.processed - processed_[w].exchange(l.processed, std::memory_order_relaxed);
      const double rate =
          static_cast<double>(p) / static_cast<double>(std::max<std::int64_t>(wall - d, 1));
      if (d > most) most = d, to = w, rate_to = rate;
      if (d < least && l.lps >= 2)
        least = d, from = w, from_events = p, from_lps = l.lps, rate_from = rate;
    }
    if (from == to || rate_from <= 0 || rate_to <= 0) {
      candidate_.store(-1, std::memory_order_relaxed);
      return false;
    }
    const double lp_events = static_cast<double>(from_events) / from_lps;
    const double shift = lp_events / rate_from + lp_events / rate_to;
    const std::int64_t candidate =
        static_cast<double>(most - least) > std::max(shift, threshold_ * static_cast<double>(wall))
            ? std::int64_t{from} * workers_ + to
            : -1;
    if (candidate_.exchange(candidate, std::memory_order_relaxed) != candidate || candidate < 0)
      return false;
    candidate_.store(-1, std::memory_order_relaxed);
    return true;
  }

  const unsigned workers_;
  const bool enabled_;
  const unsigned forced_every_;
  const std::uint64_t rounds_;                       // the window, in GVT rounds
  const double threshold_;                           // share of the window's wall time
  alignas(64) std::atomic<std::uint64_t> round_{0};  // 0: no move in flight
  std::atomic<LpId> lp_{0};
  std::atomic<unsigned> from_{0};
  std::atomic<unsigned> to_{0};
  std::atomic<optimistic::Lp*> handed_{nullptr};
  std::atomic<std::uint64_t> moves_{0};
  // The balancer's window, touched only by the worker completing a round (rounds complete one
  // after another); atomics so that the hand-over between those workers is plain to see.
  std::atomic<std::uint64_t> window_round_{0};
  std::atomic<std::int64_t> window_ns_{0};
  std::vector<std::atomic<std::uint64_t>> idle_;
  std::vector<std::atomic<std::uint64_t>> processed_;
  std::atomic<std::int64_t> candidate_{-1};  // from * workers + to seen in the last window
};

}  // namespace uavwarp::detail
