// One optimistic run's threads and state: the shared state, the workers and their LPs, and the
// commit sink; plus the drivers the tests use to run a cluster on one thread.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <unordered_set>
#include <vector>

#include "executor.hpp"
#include "optimistic/commit_thread.hpp"
#include "optimistic/shared.hpp"
#include "optimistic/worker.hpp"

namespace uavwarp::detail::optimistic {

// Shared state, workers and their LPs for one run; the initial events are sent on construction.
class Cluster {
 public:
  explicit Cluster(Setup& setup)
      : sink(setup.sink != nullptr
                 ? *setup.sink
                 : own_sink_.emplace(setup.model, setup.options, nullptr, setup.pacer)),
        sh(setup) {
    sh.t0 = std::chrono::steady_clock::now();
    for (unsigned w = 0; w < setup.threads; ++w) workers.push_back(std::make_unique<Worker>(sh, w));
    sh.worker_of_lp = std::vector<std::atomic<unsigned>>(setup.lps);
    for (LpId l = 0; l < setup.lps; ++l) {
      // Contiguous LPs on one worker: block partitions keep neighbouring actors together. Across
      // processes the blocks go process by process; another process's LP is held here as
      // threads + its global worker (Worker::send_remote), and its Lp stays empty.
      const unsigned g = setup.global_worker_of_lp(l);
      const bool here = g / setup.threads == setup.rank;
      const unsigned w = here ? g % setup.threads : setup.threads + g;
      sh.lp_store.push_back(std::make_unique<Lp>(l));
      sh.worker_of_lp[l].store(w, std::memory_order_relaxed);
      if (here) workers[w]->add_lp(sh.lp_store.back().get());
    }
    if (const Checkpoint* start = setup.start) {  // a run in segments
      for (const PendingEvent& p : start->pending)
        if (setup.local(p.dst)) workers[sh.worker_of_lp[setup.lp_of[p.dst]].load()]->inject(p);
      sh.fp.load(start->fingerprint);
    } else {
      for (ActorId a = 0; a < setup.actors.size(); ++a)
        if (setup.local(a)) workers[sh.worker_of_lp[setup.lp_of[a]].load()]->init_actor(a);
    }
    // External inputs posted before the start (a replay's: all of them) go in as initial events:
    // in a live run too nothing has run yet, so none can be a straggler.
    if (ExternalInputs* in = setup.inputs)
      in->take(kInf, [&](PendingEvent&& p) {
        inputs_at_start += p.key.time < setup.options.end_time ? 1 : 0;
        workers[sh.worker_of_lp[setup.lp_of[p.dst]].load()]->inject(p);
      });
    for (auto& w : workers) w->flush_sends();
  }

  // A run (or a segment of one) across processes, after the workers have stopped: what they sent
  // each other may still be on its way (events at or after the end, and their anti-messages).
  // Every process sends what its workers hold, then takes in what arrives until the sums over all
  // processes of records sent and received agree; each pass of that test is one reduction, and
  // every process sees the same sums, so all make the same passes.
  void drain_processes() {
    for (auto& w : workers) w->flush_sends();
    Interconnect& ic = *sh.setup.ic;
    for (;;) {
      Interconnect::Reduction mine, all;
      for (auto& w : workers) {
        w->receive_remaining();
        mine.sums[0] += w->remote_sent();
        mine.sums[1] += w->remote_received();
      }
      ic.start_reduction(mine);
      while (!ic.test_reduction(all))
        for (auto& w : workers) w->receive_remaining();
      if (all.sums[0] == all.sums[1]) break;
    }
    for (auto& w : workers) w->receive_remaining();
    ic.finish();
  }

  // A run in segments, after the workers have stopped: every pending positive that no
  // anti-message cancels, in key order, handed back to the pools.
  std::vector<PendingEvent> take_pending() {
    for (auto& w : workers) w->flush_sends();
    std::vector<Event*> all;
    for (auto& w : workers) w->take_leftovers(all);
    std::unordered_set<const Event*> cancelled;
    for (const Event* e : all)
      if (e->flags_ & Event::kAnti) cancelled.insert(e->twin());
    std::vector<PendingEvent> out;
    for (Event* e : all)
      if (!(e->flags_ & (Event::kAnti | Event::kCancelled)) && !cancelled.contains(e))
        out.push_back(to_pending(*e));
    for (Event* e : all) workers[0]->release(e);
    sort_pending(out);
    return out;
  }
  Cluster(const Cluster&) = delete;
  Cluster& operator=(const Cluster&) = delete;
  ~Cluster() {
    // Events move between workers, so a block may belong to another worker's slab: hand every
    // event back before any pool dies.
    for (auto& lp : sh.lp_store) workers[0]->release_processed(*lp);
    for (auto& w : workers) w->release_all();
  }

  // Which worker holds each LP now.
  std::vector<unsigned> owners() const {
    std::vector<unsigned> o;
    for (const auto& w : sh.worker_of_lp) o.push_back(w.load());
    return o;
  }

  Lp& lp(LpId l) { return *sh.lp_store[l]; }

  // Totals over all LPs and workers, after the run.
  RunStats stats() {
    RunStats s;
    s.per_lp.resize(sh.setup.lps);
    for (const auto& lp : sh.lp_store) {
      s.per_lp[lp->id] = lp->stats;
      s.events_committed += lp->stats.committed;
      s.events_processed += lp->stats.processed;
      s.events_rolled_back += lp->stats.rolled_back;
      s.rollbacks += lp->stats.rollbacks;
    }
    s.external_inputs = inputs_at_start;
    for (auto& w : workers) {
      s.external_inputs += w->inputs_taken();
      s.anti_messages += w->anti_messages();
      s.primary_rollbacks += w->primary();
      s.secondary_rollbacks += w->secondary();
      s.gvt_violations += w->gvt_violations();
      s.events_safe += w->events_safe();
      s.safe_horizon_violations += w->safe_violations();
      s.events_coasted += w->events_coasted();
      s.events_committed_early += w->events_committed_early();
      s.idle_seconds.push_back(w->idle_seconds());
      remote.messages_sent += w->remote_sent();
      remote.anti_messages_sent += w->remote_antis_sent();
      remote.messages_received += w->remote_received();
      remote.bytes_sent += w->remote_bytes_sent();
      remote.bytes_received += w->remote_bytes_received();
    }
    for (std::size_t t = 0; t < kMsgTypes; ++t) {
      RollbackCause c;
      for (auto& w : workers) {
        c.primary += w->cause(static_cast<MsgType>(t)).primary;
        c.secondary += w->cause(static_cast<MsgType>(t)).secondary;
      }
      if (c.primary == 0 && c.secondary == 0) continue;
      c.type = sh.setup.model.message_name(static_cast<MsgType>(t));
      s.rollback_causes.push_back(std::move(c));
    }
    s.gvt_rounds = sh.rounds.done();
    s.ranks = sh.setup.ranks;
    s.throttle_rounds = sh.throttle.rounds();
    s.lp_migrations = sh.balancer.moves();
    return s;
  }

  // This process's traffic with the others (RankStats' message and byte counts), after the run.
  RankStats remote;
  std::uint64_t inputs_at_start = 0;  // external inputs taken in as initial events

 private:
  std::optional<CommitSink> own_sink_;  // a whole run's; a run in segments shares one

 public:
  CommitSink& sink;
  Shared sh;
  std::vector<std::unique_ptr<Worker>> workers;
};

// Test drivers: a whole GVT round, and a run to the end, on the calling thread.
inline void run_gvt_round(Cluster& c) {
  c.workers[0]->maybe_start_round();
  const std::uint64_t r = c.sh.rounds.started();
  for (auto& w : c.workers) {
    w->drain();
    w->gvt_step();  // cut
  }
  for (auto& w : c.workers) w->drain();  // messages of the old colour
  c.workers[0]->try_complete(r);
  for (auto& w : c.workers) w->gvt_step();  // observe GVT, fossil-collect
}

// Round-robin over the workers, one event each, with a GVT round every `gvt_every` steps.
inline void run_to_end(Cluster& c, unsigned gvt_every = 16) {
  CommitThread commit(c.sh, c.sink);
  for (unsigned n = 0; !c.sh.stop.load(); ++n) {
    bool all_finished = true;
    for (auto& w : c.workers) {
      w->drain();
      w->gvt_step();
      if (!w->finished()) {
        all_finished = false;
        w->step();
      }
    }
    if (all_finished) break;
    if (n % gvt_every == 0) run_gvt_round(c);
    commit.collect(false);
  }
  commit.collect(true);
}

}  // namespace uavwarp::detail::optimistic
