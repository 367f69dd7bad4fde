// What the optimistic executor's threads share: the setup, every LP, the owner table, the parts
// every worker uses together (transport, GVT rounds, load balancer, memory throttle) and the
// run's failure; and, per worker, what other threads read of it (WorkerSlot).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "balance/load_balancer.hpp"
#include "comm/ring_transport.hpp"
#include "commit/handoff.hpp"
#include "event_pool.hpp"
#include "executor.hpp"
#include "gvt/gvt_rounds.hpp"
#include "gvt/rank_rounds.hpp"
#include "lp/lp.hpp"
#include "optimism/memory_throttle.hpp"
#include "time_limits.hpp"

namespace uavwarp::detail::optimistic {

// What other threads may read or write of a worker: cache-line separated, single writer each.
struct alignas(64) WorkerSlot {
  // Roughly where this worker is: a throttle hint, not GVT. On a line of its own: it is written
  // between GVT rounds, the lines below only at a cut, and each write makes the other cores' next
  // read a transfer.
  alignas(64) std::atomic<double> lvt_hint{-kInf};
  // Written at each cut, before the cut is visible (GvtMember::cut): the round's completer reads
  // them for the memory throttle and the load balancer.
  alignas(64) std::atomic<std::int64_t> mem_bytes{0};
  std::atomic<std::int64_t> pending_bytes{0};
  std::atomic<std::uint64_t> committed{0};
  std::atomic<std::uint64_t> processed{0};
  std::atomic<std::uint64_t> idle_ns{0};   // time spent waiting so far (load balancing)
  std::atomic<std::uint32_t> lp_count{0};  // LPs it holds
  std::atomic<bool> finished{false};
  // A run in segments, interrupted: the latest time this worker has run an event at, published
  // when it pauses for the cut (Shared::cut_requested) or finishes.
  std::atomic<double> high_water{-kInf};
  std::atomic<bool> paused{false};
  // GVT of the latest round this worker has committed; its handoffs up to that round (if it had
  // anything to hand off) were queued before this was stored.
  std::atomic<double> committed_gvt{-kInf};
  std::atomic<std::uint64_t> committed_round{0};
  alignas(64) std::mutex handoff_mu;  // once per GVT round, between this worker and the writer
  std::vector<Handoff> handoffs;
  std::vector<Handoff> spare;
};

struct Shared {
  explicit Shared(Setup& s)
      : setup(s),
        slots(s.threads),
        fp(s.actors.size()),
        transport(s.threads, s.options.tuning.ring_slots),
        rounds(s.threads),
        // LPs stay where they are across processes: every process computes where an LP is.
        balancer(s.threads, s.options.balance && s.ranks == 1,
                 s.ranks == 1 ? s.options.migrate_every : 0, s.options.tuning),
        throttle(s.options.memory_mb) {}

  Setup& setup;
  std::vector<WorkerSlot> slots;
  // Which worker holds each LP. Read by every sender; written only by an LP's worker when it
  // gives the LP away (Worker::give_away).
  std::vector<std::atomic<unsigned>> worker_of_lp;
  std::vector<std::unique_ptr<Lp>> lp_store;  // every LP by id, whichever worker holds it
  Fingerprint fp;
  EventPool::Depot depot;  // outlives the workers' pools (declared before Cluster::workers)
  std::chrono::steady_clock::time_point t0;
  RingTransport transport;
  GvtRounds rounds;
  // Across processes (setup.ranks > 1): the other processes, and the rounds' reduction over them.
  Interconnect* ic = setup.ic;
  RankRounds rank_rounds{setup.options.end_time, setup.options.interrupt};
  LoadBalancer balancer;
  MemoryThrottle throttle;

  std::atomic<bool> stop{false};
  // RunOptions::interrupt: the GVT up to which the commit thread had delivered when it stopped the
  // run (kInf: not interrupted). Written before stop, read after the workers have joined.
  double interrupted_at = kInf;
  // A run in segments (checkpoints), interrupted: the segment ends early at a clean cut instead.
  // The commit thread asks every worker to pause; once all have, it sets the segment's end just
  // above the latest time any of them ran an event at, and lets them go on to that end. No event
  // at or above it has run, so no rollback is needed to take the checkpoint there.
  std::atomic<bool> cut_requested{false};
  std::atomic<bool> cut_published{false};
  std::atomic<double> cut_end{kInf};
  std::mutex fail_mu;  // taken once, on failure
  std::optional<std::string> failure;

  // A failure outside any event (memory budget): stop now.
  void fail(std::string msg) {
    std::lock_guard lock(fail_mu);
    if (!failure) failure = std::move(msg);
    stop.store(true, std::memory_order_release);
  }
  // A broken invariant: stop now, and say so rather than any model error or other failure.
  void fail_internal(std::string msg) {
    std::lock_guard lock(fail_mu);
    if (!internal_error) failure = std::move(msg);
    internal_error = true;
    stop.store(true, std::memory_order_release);
  }
  bool internal_error = false;  // under fail_mu until the workers have stopped

  // A committed event's model error, found while committing GVT round `round`. The run reports
  // the earliest such error, as the sequential run would: every worker finishes committing that
  // round (finding any earlier error on its LPs) before it stops.
  void fail_committed(const EventKey& key, const std::string& msg, std::uint64_t round) {
    std::lock_guard lock(fail_mu);
    if (internal_error) return;
    if (!failure || !failure_key || key < *failure_key) {
      failure = msg;
      failure_key = key;
    }
    if (round < fail_round.load(std::memory_order_relaxed))
      fail_round.store(round, std::memory_order_release);
  }
  bool failed() const {
    return stop.load(std::memory_order_relaxed) ||
           fail_round.load(std::memory_order_relaxed) != ~std::uint64_t{0};
  }
  std::optional<EventKey> failure_key;
  std::atomic<std::uint64_t> fail_round{~std::uint64_t{0}};
};

}  // namespace uavwarp::detail::optimistic
