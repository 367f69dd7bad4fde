// A worker of the optimistic executor: one thread, a set of LPs, one pending set for all of them.
// It always executes its lowest-keyed allowed event, and between bursts of events it takes in
// what other workers sent (worker_delivery.hpp), joins GVT rounds and commits what GVT passed
// (worker_rounds.hpp). Executing, rolling back and cancelling are in worker_execution.hpp. The
// parts it calls keep their own state: the outboxes and the transport (comm/), its side of the
// GVT rounds (gvt/), the adaptive lead (optimism/), state saving and fossil collection (lp/).
//
// Tests drive a worker step by step (tests/test_support.hpp, Harness) through the public
// functions below the Engine ones; the rest is private.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>
#include <new>
#include <optional>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "comm/outbox.hpp"
#include "comm/remote_twins.hpp"
#include "comm/wire.hpp"
#include "cpu_relax.hpp"
#include "event_pool.hpp"
#include "executor.hpp"
#include "fault_hook.hpp"
#include "gvt/gvt_member.hpp"
#include "lp/fossil_collection.hpp"
#include "lp/lp.hpp"
#include "lp/state_saver.hpp"
#include "optimism/adaptive_lead.hpp"
#include "optimistic/shared.hpp"
#include "pending_set.hpp"
#include "spin_policy.hpp"
#include "uavwarp/context.hpp"

namespace uavwarp::detail::optimistic {

// Rollbacks by the type of the event that caused them. The table spans all of MsgType so that no
// type is folded into another; calloc'd, so only the pages of types that do roll back become
// resident, and counting one is an increment.
struct CauseCount {
  std::uint64_t primary;
  std::uint64_t secondary;
};
constexpr std::size_t kMsgTypes = std::size_t{std::numeric_limits<MsgType>::max()} + 1;

class Worker final : public Engine {
 public:
  Worker(Shared& sh, unsigned id)
      : sh_(sh),
        setup_(sh.setup),
        actors_(sh.setup.actors),
        slot_(sh.slots[id]),
        id_(id),
        ctx_(*this, static_cast<ActorId>(sh.setup.actors.size())),
        pool_(&sh.depot, /*prefetch_next=*/true),
        heap_(sh.setup.model.lookahead()),
        outbox_(sh.transport, id, sh.setup.threads, sh.setup.options.tuning.batch),
        gvt_member_(sh.rounds.report(id)),
        lead_(sh.setup.options.tuning) {
    const auto& o = setup_.options;
    end_ = o.end_time;
    window_ = o.window;
    adaptive_ = o.adaptive_window && sh.setup.threads * sh.setup.ranks > 1;
    adaptive_chi_ = o.checkpoint_interval == 0;
    gvt_interval_ = std::max(1u, o.gvt_interval);
    lookahead_ = std::max(0.0, setup_.model.lookahead());
    if (!causes_) throw std::bad_alloc();
    pacer_ = sh.setup.pacer;
    // Paced, optimism runs ahead of the clock by the window, as it runs ahead of GVT; unbounded,
    // by the lookahead, below which a paced run would otherwise be lock-step's.
    if (pacer_ != nullptr) pace_ahead_ = window_ > 0 ? window_ : lookahead_;
    update_bounded();
    message_log_ = setup_.message_log;
    safe_horizon_ = o.safe_horizon && lookahead_ > 0;
    burst_ = o.tuning.burst;
    flush_every_ = o.tuning.flush_every;
    hint_mask_ = o.tuning.hint_every - 1;
    probe_mask_ = o.tuning.probe_every - 1;
    // With a core per worker, a waiting worker spins (about a millisecond) before it yields: on
    // paper.toml at 2 threads the workers wait for each other at every half slice, tens of
    // microseconds each time, and a yield there (a system call, slow under this VM's
    // hypervisor) took 16% of the samples and raised the idle time by a third. With more workers
    // than cores, spinning would hold a core another worker needs: yield early as before.
    // At least one, so that spin = 0 still yields a few times before the first sleep.
    spin_limit_ = std::max(1u, spin_limit(sh.setup.spinning_threads(), o.tuning.spin));
    if (sh.setup.ranks > 1) {
      multi_ = true;
      to_process_.resize(std::size_t{sh.setup.ranks} * sh.setup.threads);
    }
  }

  void add_lp(Lp* lp) {
    lp->chi = adaptive_chi_ ? 1 : setup_.options.checkpoint_interval;
    lps_.push_back(lp);
  }

  // Engine --------------------------------------------------------------------------------------
  Event* allocate(std::size_t payload) override { return pool_.allocate(payload); }

  void send(Event* e, Time delay) override {
    // The safe horizon rests on every send keeping the lookahead: one below it is the model's
    // error, reported as lock-step reports it once the event commits, and never delivered.
    if (delay < lookahead_) [[unlikely]] {
      const std::string msg = lookahead_violation("optimistic", setup_.model, cur_actor_, *e, delay,
                                                  lookahead_, cur_key_->time);
      pool_.release(e);
      fail(msg);
      return;
    }
    const bool recorded = !in_init_ && !cur_safe_;
    if (recorded) {
      if (multi_ && sh_.worker_of_lp[setup_.lp_of[e->dst_]].load(std::memory_order_relaxed) >=
                        setup_.threads) [[unlikely]]
        cur_lp_->sent.push_back(shadow_record(e));
      else
        cur_lp_->sent.push_back(e);
    }
    send_recorded_ = recorded;
    route(e);
  }

  void emit(ChannelId ch, std::span<const std::byte> bytes) override {
    const RecordHeader h{*cur_key_, cur_actor_, ch, 0, static_cast<std::uint32_t>(bytes.size())};
    if (cur_eager_) {  // committed as soon as the event has run: straight to its batch
      eager_.order.push_back(eager_.data.size());
      append_record(eager_.data, h, bytes.data());
      return;
    }
    write_record(cur_lp_->out.append(record_span(h.len)), h, bytes.data());
  }

  void fail(std::string message) override {
    if (in_init_) {
      sh_.fail(std::move(message));
      return;
    }
    // Only a committed event's error stops the run; a speculative one may be rolled back.
    if (!cur_lp_->error || *cur_key_ < cur_lp_->error->first)
      cur_lp_->error = std::make_pair(*cur_key_, std::move(message));
  }

  // Main loop -----------------------------------------------------------------------------------
  // Runs one actor's init at time 0 (before the worker threads start).
  void init_actor(ActorId a) {
    in_init_ = true;
    cur_lp_ = sh_.lp_store[setup_.lp_of[a]].get();
    const EventKey init_key{0.0, 0, a, 0};
    cur_key_ = &init_key;
    cur_actor_ = a;
    ctx_.bind(*actors_[a], init_key);
    actors_[a]->init(ctx_);
    in_init_ = false;
  }

  // Across processes, at a segment's end with every worker stopped (Cluster::drain_processes):
  // takes in whatever other processes sent this worker.
  void receive_remaining() { receive_from_processes(); }

  // Resuming: one pending event of the checkpoint, for an LP of this worker.
  void inject(const PendingEvent& p) {
    push_pending(make_event(p, [&](std::size_t n) { return pool_.allocate(n); }));
  }

  void run() {
    unsigned idle_spins = 0;
    while (!sh_.stop.load(std::memory_order_relaxed)) {
      if (sh_.cut_requested.load(std::memory_order_relaxed) && !cut_seen_) [[unlikely]]
        pause_for_cut();
      drain();
      gvt_step();
      if (finished_) break;
      if (!step()) {
        if (idle_spins == 0) {
          idle_since_ = std::chrono::steady_clock::now();
          idling_ = true;
        }
        idle(idle_spins);
        continue;
      }
      if (idle_spins != 0) {
        idle_ns_ += idle_episode_ns();
        idling_ = false;
        idle_spins = 0;
      }
      // A few more events before the next look at the inbox and the GVT round: both cost a
      // handful of loads each, a share of a PHOLD event, and a message or a round noticed a few
      // events later changes nothing but how much may roll back. A deferred event (a local
      // straggler or an anti-message) ends the burst: it is handled in drain().
      unsigned n = 1;
      while (n < burst_ && deferred_.empty() && step()) ++n;
      since_flush_ += n;
      if (since_flush_ >= flush_every_) flush_sends();
    }
    if (idling_) idle_ns_ += idle_episode_ns();
    slot_.high_water.store(high_water_, std::memory_order_relaxed);
    slot_.finished.store(true, std::memory_order_release);
  }

  // A run in segments: every event this worker still holds (pending, received, waiting to be
  // sent), its own and other workers' alike, once all have stopped. Anti-messages included: the
  // caller matches them to their positives.
  void take_leftovers(std::vector<Event*>& out) {
    while (!heap_.empty()) out.push_back(heap_.pop());
    pending_bytes_ = 0;
    out.insert(out.end(), deferred_.begin(), deferred_.end());
    deferred_.clear();
    out.insert(out.end(), staged_.begin(), staged_.end());
    staged_.clear();
    for (Event* e : take_inbox()) out.push_back(e);
    outbox_.release_all([&](Event* e) { out.push_back(e); });
  }
  void release(Event* e) { pool_.release(e); }

  // Executes the next allowed event, if any.
  bool step() {
    if (adaptive_ && (++hint_count_ & hint_mask_) == 0) refresh_hints();
    Event* e = next_event();
    if (e == nullptr) return false;
    // The first event past GVT: say so at once, not up to a hint period later, since a worker
    // held by the window waits for GVT and starts its round on this hint (round_could_advance).
    // Only with a window, where workers wait for GVT at every slice; unbounded (PHOLD) they
    // rarely wait for it, and the hint, which also steers the adaptive lead, stays as it was.
    if (window_ > 0 && adaptive_ && published_hint_ <= gvt_ && e->key_.time > gvt_) [[unlikely]]
      publish_hint(e->key_.time);
    process(e);
    if (++since_round_ >= gvt_interval_ && round_could_advance()) maybe_start_round();
    return true;
  }

  // Messages to other workers wait in the outboxes and go out as one batch per destination when
  // Tuning::batch wait for it or flush_every_ events have run, and at once after a
  // rollback (anti-messages), at a GVT cut and whenever this worker waits. 1 sends every message
  // at once (the step-by-step tests).
  void set_flush_every(unsigned n) { flush_every_ = std::max(1u, n); }
  void flush_sends() {
    since_flush_ = 0;
    outbox_.flush_all();
    if (multi_)
      for (unsigned g = 0; g < to_process_.size(); ++g) flush_process(g);
  }
  // Events sent to other workers and not yet flushed.
  std::size_t unflushed() const { return outbox_.waiting(); }

  // Takes in what the other workers sent, then the deferred events (worker_delivery.hpp).
  void drain();
  // Takes what other workers sent without handling it (tests reorder deliveries with this), and
  // hands one such event in.
  std::vector<Event*> take_inbox();
  void deliver(Event* e) { take_in(e); }

  // GVT rounds (worker_rounds.hpp): joins a started round, commits completed ones.
  void gvt_step();
  void maybe_start_round() {
    if (sh_.rounds.start_next()) since_round_ = 0;
  }
  // Completes round r if every worker has cut it and nothing of the old colour is in transit.
  void try_complete(std::uint64_t r);
  std::uint64_t my_round() const { return gvt_member_.round(); }
  bool finished() const { return finished_; }

  // Returns every event this worker still holds to a pool. Called on all workers before any is
  // destroyed: events move between workers, so a block may belong to another worker's slab.
  // (The LPs' processed events: release_processed, once per LP, whichever worker holds it.)
  void release_all();
  void release_processed(Lp& lp) {
    for (Index i = lp.processed.begin(); i < lp.processed.end(); ++i)
      pool_.release(lp.processed[i].ev);
    lp.processed.truncate(lp.processed.begin());
  }

  // Statistics, after the run.
  const EventPool& pool() const { return pool_; }
  std::uint64_t anti_messages() const { return anti_messages_; }
  std::uint64_t primary() const { return primary_; }
  std::uint64_t secondary() const { return secondary_; }
  const CauseCount& cause(MsgType t) const { return causes_[t]; }
  std::uint64_t gvt_violations() const { return gvt_violations_; }
  std::uint64_t events_safe() const { return events_safe_; }
  std::uint64_t safe_violations() const { return safe_violations_; }
  std::uint64_t events_coasted() const { return coasted_; }
  std::uint64_t events_committed_early() const { return committed_early_; }
  std::uint64_t inputs_taken() const { return inputs_taken_; }
  double idle_seconds() const { return static_cast<double>(idle_ns_) * 1e-9; }
  std::uint64_t remote_sent() const { return remote_sent_; }
  std::uint64_t remote_antis_sent() const { return remote_antis_sent_; }
  std::uint64_t remote_received() const { return remote_received_; }
  std::uint64_t remote_bytes_sent() const { return remote_bytes_sent_; }
  std::uint64_t remote_bytes_received() const { return remote_bytes_received_; }

 private:
  Lp& lp_of(const Event* e) { return *sh_.lp_store[setup_.lp_of[e->dst_]]; }

  // Execution bounds ----------------------------------------------------------------------------
  void update_bounded() { bounded_ = window_ > 0 || throttled_ || adaptive_ || pacer_ != nullptr; }
  bool allowed(Time t) const {
    if (!bounded_) return t < end_;
    return allowed_by_gvt(t) && !(adaptive_ && t > slowest_ + lead_.lead() && t > gvt_);
  }
  // The bounds that only a newer GVT can lift (end time, window, throttle), and the wall clock
  // of a paced run, read again only once an event is past where it stood: a worker that waits
  // for it takes part in the GVT rounds, so that the commit keeps up with the clock.
  bool allowed_by_gvt(Time t) const {
    if (!(t < end_)) return false;
    const double g = gvt_;
    if (window_ > 0 && !(t < g + window_) && !(t <= g)) return false;
    if (throttled_ && !(t <= g + lookahead_)) return false;
    if (pacer_ != nullptr && t > pace_limit_) [[unlikely]] {
      pace_limit_ = pacer_->now() + pace_ahead_;
      if (t > pace_limit_) return false;
    }
    return true;
  }

  // Publishes where this worker is and reads where the slowest one is, every Tuning::hint_every
  // events and whenever it waits: the hint only steers optimism, correctness never depends on it.
  //
  // Why every 256 events: each publish and each read of another worker's hint is a cache-line
  // transfer between the cores once the other side has touched the line (about 200 ns here). At
  // every 32 events that was a few percent of a PHOLD event: interleaved A/B runs of the
  // reference load at 2 threads ran 1% faster at 256 on a quiet machine and 6-9% in slow phases,
  // and 128 and 1024 were no faster than 256.
  void publish_hint(double mine) {
    if (mine != published_hint_) {  // a waiting worker calls this in a loop: dirty the line once
      published_hint_ = mine;
      slot_.lvt_hint.store(mine, std::memory_order_relaxed);
    }
  }
  void refresh_hints() {
    publish_hint(heap_.empty() ? kInf : heap_.top_time());
    double m = kInf;
    for (const auto& s : sh_.slots) m = std::min(m, s.lvt_hint.load(std::memory_order_relaxed));
    local_slowest_ = m;
    // Across processes the other ranks' hints come with each GVT round (rank_rounds.hpp): older
    // than this rank's, so never above where the slowest worker now is.
    if (multi_) m = std::min(m, sh_.rank_rounds.slowest());
    slowest_ = m;
  }

  // A round moves GVT past gvt_ only once every worker is past it. The hints say where each one is
  // (at most a hint period late); without them (no adaptive window) any round might. In a
  // time-stepped model the workers spend most of a slice at its time, and 78% of the rounds of
  // large.toml to 400 s at 2 threads found GVT where it was, each costing the busy worker a cut
  // and a fossil collection.
  // Across processes: as far as this rank's workers show (the others' hints are a round old).
  bool round_could_advance() const { return !adaptive_ || local_slowest_ > gvt_; }

  Event* next_event() {
    while (!heap_.empty()) {
      Event* e = heap_.top_event();
      if (e->flags_ & Event::kCancelled) {
        drop_cancelled(pop_pending());
        continue;
      }
      if (!allowed(heap_.top_time())) return nullptr;
      return pop_pending();
    }
    return nullptr;
  }

  // A worker that waits only for the slowest worker to catch up (the adaptive lead) needs no GVT
  // round: the hint it waits for is published without one, and the busy workers start rounds
  // every gvt_interval_ events of their own. Rounds it started cost the busy worker a cut and a
  // fossil collection each: a worker held one lead ahead idles between single events, and when
  // it started a round every 64th idle call, the PHOLD reference load at 2 threads ran 16,000 to
  // 54,000 rounds instead of 6,400. It starts one only when it has waited long enough to sleep
  // (then every 256th call in a row). One that waits for GVT itself (nothing pending, end time,
  // window, throttle) starts one whenever none is running.
  void idle(unsigned& spins) {
    flush_sends();
    if (adaptive_) refresh_hints();
    // Across processes the other ranks' hints come only with GVT rounds (rank_rounds.hpp): a
    // worker held by the lead needs a round as much as one held by GVT, or it waits for a hint
    // that never comes while the other ranks wait for its cut.
    const bool needs_gvt = multi_ || heap_.empty() || !allowed_by_gvt(heap_.top_time());
    const bool sleeping = spins + 1 >= spin_limit_ * 4 && (spins & 255) == 255;
    if ((needs_gvt && round_could_advance()) || sleeping) maybe_start_round();
    if (my_round() > sh_.rounds.done()) try_complete(my_round());
    back_off(++spins, spin_limit_, std::chrono::microseconds(50));
  }

  // Shared::cut_requested: publishes how far this worker has run, waits until the commit thread
  // has set the segment's new end from every worker's, and takes it.
  [[gnu::cold, gnu::noinline]] void pause_for_cut() {
    cut_seen_ = true;
    flush_sends();
    slot_.high_water.store(high_water_, std::memory_order_relaxed);
    slot_.paused.store(true, std::memory_order_release);
    while (!sh_.cut_published.load(std::memory_order_acquire)) {
      // A failed run stops asking for the cut (a model error committed meanwhile): go on to stop.
      if (sh_.failed()) return;
      std::this_thread::sleep_for(std::chrono::microseconds(50));
    }
    end_ = std::min(end_, sh_.cut_end.load(std::memory_order_relaxed));
    // An interrupt's cut ends the run: a paced one reaches it without waiting for the clock
    // (workers held by the clock from the start have run nothing, and their cut is the segment's
    // end, which at a hundredth of real time could be hours away).
    pace_limit_ = kInf;
  }

  // How long the current idle episode has lasted.
  std::uint64_t idle_episode_ns() const {
    return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                          std::chrono::steady_clock::now() - idle_since_)
                                          .count());
  }

  // A kernel invariant does not hold: stop the run, naming it, the worker, the LP (-1: none) and
  // the times. Counted in gvt_violations too, for the tests that read the statistics.
  [[gnu::cold, gnu::noinline]] void broken(const char* what, std::int64_t lp, double time,
                                           double previous_gvt = -kInf) {
    ++gvt_violations_;
    char buf[320];
    if (lp >= 0)
      std::snprintf(buf, sizeof buf,
                    "internal error: kernel invariant broken: %s (worker %u, LP %lld, event time "
                    "%.17g, GVT %.17g)",
                    what, id_, static_cast<long long>(lp), time, gvt_);
    else
      std::snprintf(buf, sizeof buf,
                    "internal error: kernel invariant broken: %s (worker %u, new GVT %.17g, "
                    "previous GVT %.17g)",
                    what, id_, time, previous_gvt);
    sh_.fail_internal(buf);
  }

  // The worker's number in the profile: across processes, its global one (rank * threads + id).
  unsigned profile_worker() const { return setup_.rank * setup_.threads + id_; }

  // Delivery (worker_delivery.hpp).
  template <class F>
  void for_each_received(F&& f);
  void take_in(Event* e);
  void route(Event* e);
  void send_remote(Event* e, unsigned w);
  // Across processes (worker_remote.hpp).
  void send_to_process(Event* e, unsigned global_worker);
  void flush_process(unsigned global_worker);
  void receive_from_processes();
  void arrive_from_process(Event* e);
  void push_pending(Event* e) {
    heap_.push(e);
    pending_bytes_ += static_cast<std::int64_t>(EventPool::block_bytes(e->size_class_));
  }
  Event* pop_pending() {
    Event* e = heap_.pop();
    pending_bytes_ -= static_cast<std::int64_t>(EventPool::block_bytes(e->size_class_));
    return e;
  }
  void drop_cancelled(Event* e);
  void purge_cancelled();
  void receive(Event* e);
  void receive_anti(Lp& lp, Event* anti);

  // Execution and rollback (worker_execution.hpp).
  void process(Event* e);
  void commit_now(Lp& lp, Event* e);
  void commit_final(Lp& lp);
  void take_eager_records(double g, RecordBatch& batch);
  void rollback(Lp& lp, Index first);
  void send_anti(Event* twin);

  // GVT rounds, commit, LP moves (worker_rounds.hpp).
  void account_receipt(const Event* e);
  void cut(std::uint64_t r);
  double take_external();
  std::int64_t memory_in_use() const;
  void fossil_collect(double g, std::uint64_t round);
  void commit(Lp& lp, double g, std::uint64_t round, RecordBatch& batch);
  void release_committed(Lp& lp);
  Handoff take_spare();
  void give_away(Lp& lp, unsigned to);
  bool take_arrived_lp(std::uint64_t k);

  Shared& sh_;
  Setup& setup_;
  std::span<ActorBase* const> actors_;
  WorkerSlot& slot_;
  unsigned id_;
  Context ctx_;
  EventPool pool_;
  PendingSet heap_;
  Outboxes outbox_;
  GvtMember gvt_member_;
  AdaptiveLead lead_;
  StateSaver saver_;
  std::vector<Event*> deferred_;
  std::vector<Event*> staged_;  // taken from the transport, handled at the next drain
  std::vector<Lp*> lps_;
  std::vector<Event*> moving_;    // an LP's pending events on their way to its new worker
  std::optional<Handoff> spare_;  // last round's empty handoff, kept for the next

  Lp* cur_lp_ = nullptr;
  const EventKey* cur_key_ = nullptr;
  ActorId cur_actor_ = 0;
  bool in_init_ = false;
  bool finished_ = false;
  bool cut_seen_ = false;
  double high_water_ = -kInf;  // the latest time an event ran at
  bool throttled_ = false;
  bool bounded_ = false;             // any bound but end_time on which events may run (allowed())
  const Pacer* pacer_ = nullptr;     // a paced run's clock (Setup::pacer)
  double pace_ahead_ = 0;            // how far past the clock events may run
  mutable Time pace_limit_ = -kInf;  // the clock's time, last read, plus pace_ahead_
  bool message_log_ = false;
  bool adaptive_chi_ = false;
  bool adaptive_ = false;
  bool idling_ = false;
  std::chrono::steady_clock::time_point idle_since_;
  std::uint64_t idle_ns_ = 0;
  double slowest_ = -kInf;        // slowest worker's hint
  double local_slowest_ = -kInf;  // of this process's workers
  std::uint64_t rolled_back_ = 0;
  unsigned hint_count_ = 0;
  double published_hint_ = -kInf;   // the value last stored in slot_.lvt_hint
  std::size_t lazy_cancelled_ = 0;  // cancellations since the last purge
  unsigned flush_every_ = 256;
  static constexpr std::size_t kReceiveBatch = 32;
  unsigned burst_ = 8;        // events per look at the inbox and GVT (run())
  unsigned hint_mask_ = 255;  // hint period - 1
  unsigned since_flush_ = 0;
  bool rolled_back_since_flush_ = false;

  Time end_ = 0;
  double window_ = 0;
  double lookahead_ = 0;
  double gvt_ = -kInf;
  unsigned gvt_interval_ = 1024;
  unsigned spin_limit_ = 64;  // idle calls that spin before the worker yields
  unsigned since_round_ = 0;
  unsigned complete_polls_ = 0;

  std::uint64_t seen_round_ = 0;
  std::int64_t pending_bytes_ = 0;
  std::uint64_t processed_ = 0;
  std::uint64_t committed_ = 0;
  std::uint64_t anti_messages_ = 0;
  std::uint64_t primary_ = 0;
  std::uint64_t secondary_ = 0;
  std::uint64_t gvt_violations_ = 0;
  // The safe horizon: GVT + lookahead as of the latest round seen. Every message not yet sent
  // comes from an event at or above GVT, so it lands at or above this; every message of the
  // round's cut was received, and handled, before the round completed.
  bool safe_horizon_ = false;
  double safe_ = -kInf;
  std::uint64_t safe_round_ = 0;  // the round whose GVT gave safe_
  bool cur_safe_ = false;
  bool cur_eager_ = false;
  RecordBatch eager_, eager_rest_;  // output of eagerly committed events, GVT not yet past it
  std::uint64_t events_safe_ = 0;
  std::uint64_t inputs_taken_ = 0;  // external inputs taken at this worker's cuts
  std::uint64_t safe_violations_ = 0;
  std::uint64_t coasted_ = 0;
  std::uint64_t committed_early_ = 0;  // by commit_final()
  // Across processes: records waiting for each global worker of the other processes (wire
  // format), the last message taken in, the table that matches anti-messages to positives from
  // other processes, and the traffic.
  bool multi_ = false;
  unsigned drains_ = 0;
  unsigned probe_mask_ = 3;     // a busy worker probes every Tuning::probe_every drains
  bool send_recorded_ = false;  // the positive being routed is in its LP's send records
  struct ToProcess {
    std::vector<std::byte> bytes;
    unsigned records = 0;
  };
  std::vector<ToProcess> to_process_;
  std::vector<std::byte> from_process_;
  RemoteTwins twins_;
  std::uint64_t remote_sent_ = 0, remote_antis_sent_ = 0, remote_received_ = 0;
  std::uint64_t remote_bytes_sent_ = 0, remote_bytes_received_ = 0;
  std::unique_ptr<CauseCount[], decltype(&std::free)> causes_{
      static_cast<CauseCount*>(std::calloc(kMsgTypes, sizeof(CauseCount))), &std::free};
};

}  // namespace uavwarp::detail::optimistic

#include "optimistic/worker_delivery.hpp"
#include "optimistic/worker_execution.hpp"
#include "optimistic/worker_remote.hpp"
#include "optimistic/worker_rounds.hpp"
