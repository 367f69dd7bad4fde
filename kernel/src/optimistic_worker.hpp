// The optimistic executor's parts: LPs, workers and the commit thread. Internal to the kernel;
// tests drive a Worker step by step through OptimisticHarness to build rollback cases on purpose.
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <mutex>
#include <new>
#include <optional>
#include <thread>

#include "commit_merge.hpp"
#include "cpu_relax.hpp"
#include "event_pool.hpp"
#include "executor.hpp"
#include "fault_hook.hpp"
#include "log.hpp"
#include "pending_set.hpp"
#include "spsc_ring.hpp"
#include "uavwarp/context.hpp"

namespace uavwarp::detail {
namespace optimistic {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr std::uint64_t kNoEpoch = ~std::uint64_t{0};
constexpr EventKey kMinKey{-kInf, 0, 0, 0};

using Index = std::uint64_t;

// What an anti-message needs is the positive itself: while the sending event can still roll
// back, the positive is uncommitted (its time is at or after the sender's, which is at or after
// GVT) and has had no other anti-message, so it is alive wherever it sits. The sender reads only
// its key and destination, which nobody writes after the send; its receiver, which handles the
// anti-message, is the only one to change it. (A 32-byte copy of key and destination per send
// cost more than the rare read of another core's line on rollback.)
using SentRecord = Event*;

// One processed event and what undoing it needs. An event saves its actor's state when it is
// that actor's first in a checkpoint epoch, at most once, so the snapshot's record lives here
// rather than in a log of its own: one record written per event instead of two (an entry of 32
// bytes and a state record of 40, in two logs, before).
struct ProcessedEntry {
  Event* ev;
  Index sent_begin;      // first SentRecord of this event
  Index bytes_begin;     // the LP's state bytes before this event: its snapshot starts here
  Index out_begin : 63;  // first output byte of this event
  Index checkpoint : 1;  // a checkpoint epoch starts here (in out_begin's spare bit)
  // Valid when saved: the actor's send sequence, RNG counter and snapshot length before the event.
  std::uint64_t send_seq;
  std::uint64_t rng_counter;
  std::uint32_t state_len;
  bool saved;
  // Below the safe horizon when it ran: no straggler or anti-message can reach it, so it saved no
  // state and kept no records of what it sent.
  bool safe;
};

// Rollbacks by the type of the event that caused them. The table spans all of MsgType so that no
// type is folded into another; calloc'd, so only the pages of types that do roll back become
// resident, and counting one is an increment.
struct CauseCount {
  std::uint64_t primary;
  std::uint64_t secondary;
};
constexpr std::size_t kMsgTypes = std::size_t{std::numeric_limits<MsgType>::max()} + 1;

struct ProfileRow {
  std::uint64_t round;
  double wall;
  double gvt;
  std::int64_t lp;  // -1: the worker's own row
  unsigned worker;
  double lvt;
  LpStats delta;
};

// Every event touches an LP's log tails, LVT and checkpoint counters; the heap streams through L1
// between two events of one LP, so those fields come first and share as few lines as possible,
// and what only fossil collection, rollback or Cereal states need comes last.
struct alignas(64) Lp {
  explicit Lp(LpId i) : id(i) {}

  Log<ProcessedEntry> processed;
  Log<std::byte> state_bytes;
  Log<SentRecord> sent;
  EventKey lvt = kMinKey;
  std::uint64_t epoch = kNoEpoch;
  std::uint32_t since_ckpt = 0;
  std::uint32_t chi = 1;
  bool force_ckpt = true;
  LpStats stats;
  std::size_t cancelled_waiting = 0;  // positives marked cancelled, not yet dropped
  Log<std::byte> out;                 // tentative output records (RecordHeader + bytes)
  LpId id;
  EventKey freed_key = kMinKey;
  Index commit_idx = 0;
  // One past the newest safe entry (0: none yet). Nothing at or before it can roll back, and the
  // entry after it, if not safe itself, starts a checkpoint epoch.
  Index safe_end = 0;
  // A moved LP's pending events travel to its new worker as messages of the round the move
  // happened in, and may lie below the safe horizon of the rounds before the next: until that
  // round is seen, none of its events is safe.
  std::uint64_t safe_from_round = 0;
  std::optional<std::pair<EventKey, std::string>> error;
  LpStats reported;  // stats at the last profile row
  // The latest GVT round whose commit (and profile row) this LP has had: a worker it moves to
  // skips the rounds its previous worker has already done for it.
  std::uint64_t collected_round = 0;
};

// One worker's handoff to the commit thread for one GVT round (which round, and up to which GVT,
// the commit thread reads from WorkerSlot::committed_round and committed_gvt).
struct Handoff {
  RecordBatch records;
  std::vector<ProfileRow> rows;
};

// What other threads may read or write of a worker: cache-line separated, single writer each.
struct alignas(64) WorkerSlot {
  // The inbox: inbox[p] carries worker p's messages to this worker (none for p == this one).
  std::vector<std::unique_ptr<SpscRing>> inbox;
  // Roughly where this worker is: a throttle hint, not GVT. On a line of its own: it is written
  // between GVT rounds, the line below only at a cut, and each write makes the other cores' next
  // read a transfer.
  alignas(64) std::atomic<double> lvt_hint{-kInf};
  alignas(64) std::atomic<std::uint64_t> reported{0};
  std::atomic<double> local_min{kInf};
  std::atomic<double> late_min{kInf};
  std::atomic<std::uint64_t> sent_before_cut{0};
  std::atomic<std::uint64_t> recv_old{0};
  std::atomic<std::int64_t> mem_bytes{0};
  std::atomic<std::int64_t> pending_bytes{0};
  std::atomic<std::uint64_t> committed{0};
  std::atomic<std::uint64_t> processed{0};
  std::atomic<std::uint64_t> idle_ns{0};   // time spent waiting so far (load balancing)
  std::atomic<std::uint32_t> lp_count{0};  // LPs it holds
  std::atomic<bool> finished{false};
  // GVT of the latest round this worker has committed; its handoffs up to that round (if it had
  // anything to hand off) were queued before this was stored.
  std::atomic<double> committed_gvt{-kInf};
  std::atomic<std::uint64_t> committed_round{0};
  alignas(64) std::mutex handoff_mu;  // once per GVT round, between this worker and the writer
  std::vector<Handoff> handoffs;
  std::vector<Handoff> spare;
};

struct Shared {
  explicit Shared(Setup& s) : setup(s), slots(s.threads), fp(s.actors.size()) {
    for (unsigned c = 0; c < s.threads; ++c)
      for (unsigned p = 0; p < s.threads; ++p)
        slots[c].inbox.push_back(p == c ? nullptr : std::make_unique<SpscRing>());
  }

  Setup& setup;
  std::vector<WorkerSlot> slots;
  // Which worker holds each LP. Read by every sender; written only by an LP's worker when it
  // gives the LP away (Worker::give_away).
  std::vector<std::atomic<unsigned>> worker_of_lp;
  std::vector<std::unique_ptr<Lp>> lp_store;  // every LP by id, whichever worker holds it
  Fingerprint fp;
  EventPool::Depot depot;  // outlives the workers' pools (declared before Cluster::workers)
  std::chrono::steady_clock::time_point t0;

  alignas(64) std::atomic<std::uint64_t> round{0};       // latest GVT round started
  alignas(64) std::atomic<std::uint64_t> claimed{0};     // latest round whose result is claimed
  alignas(64) std::atomic<std::uint64_t> done_round{0};  // latest round completed
  std::atomic<double> gvt{-kInf};
  // GVT of the latest rounds by round number (mod kGvtHistory): a worker that finds two or more
  // rounds completed since it last looked still commits, and writes its profile rows, round by
  // round. A worker further behind than that (never seen) merges the older rounds into the next.
  static constexpr std::uint64_t kGvtHistory = 64;
  std::array<std::atomic<double>, kGvtHistory> gvt_history{};
  // Dynamic load balancing: at most one LP moves at a time. The worker completing a GVT round
  // announces a move (fields, then round, both release); the LP's worker lets it go after it has
  // committed that round (worker_of_lp, then handed); the receiving worker takes it into its set
  // before it commits any later round, then clears round.
  struct Migration {
    std::atomic<std::uint64_t> round{0};  // announced at this round; 0: none in flight
    std::atomic<LpId> lp{0};
    std::atomic<unsigned> from{0};
    std::atomic<unsigned> to{0};
    std::atomic<Lp*> handed{nullptr};
  };
  alignas(64) Migration migration;
  std::atomic<std::uint64_t> migrations{0};
  // The balancer's window, touched only by the worker completing a round (rounds complete one
  // after another); atomics so that the hand-over between those workers is plain to see.
  std::atomic<std::uint64_t> balance_round{0};
  std::atomic<std::int64_t> balance_wall_ns{0};
  std::vector<std::atomic<std::uint64_t>> balance_idle_ns =
      std::vector<std::atomic<std::uint64_t>>(slots.size());
  std::vector<std::atomic<std::uint64_t>> balance_processed =
      std::vector<std::atomic<std::uint64_t>>(slots.size());
  std::atomic<std::int64_t> balance_candidate{-1};  // from * threads + to seen in the last window

  std::atomic<bool> throttled{false};
  std::atomic<bool> stop{false};
  std::atomic<std::uint64_t> throttle_rounds{0};
  std::atomic<std::uint32_t> stalled_rounds{0};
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
        heap_(sh.setup.model.lookahead()) {
    const auto& o = setup_.options;
    end_ = o.end_time;
    window_ = o.window;
    adaptive_ = o.adaptive_window && sh.setup.threads > 1;
    adaptive_chi_ = o.checkpoint_interval == 0;
    gvt_interval_ = std::max(1u, o.gvt_interval);
    memory_budget_ = o.memory_mb > 0 ? static_cast<std::int64_t>(o.memory_mb * 1048576.0) : 0;
    lookahead_ = std::max(0.0, setup_.model.lookahead());
    if (!causes_) throw std::bad_alloc();
    bounded_ = window_ > 0 || adaptive_;
    message_log_ = setup_.message_log;
    balance_ = o.balance && sh.setup.threads > 1;
    migrate_every_ = o.migrate_every;
    safe_horizon_ = o.safe_horizon && lookahead_ > 0;
    // With a core per worker, a waiting worker spins (about a millisecond) before it yields: on
    // paper.toml at 2 threads the workers wait for each other at every half slice, tens of
    // microseconds each time, and a yield there (a system call, slow under this VM's
    // hypervisor) took 16% of the samples and raised the idle time by a third. With more workers
    // than cores, spinning would hold a core another worker needs: yield early as before.
    const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
    spin_limit_ = sh.setup.threads <= cores ? 4096 : 64;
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
    if (!in_init_ && !cur_safe_) cur_lp_->sent.push_back(e);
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

  void run() {
    unsigned idle_spins = 0;
    while (!sh_.stop.load(std::memory_order_relaxed)) {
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
      while (n < kBurst && deferred_.empty() && step()) ++n;
      since_flush_ += n;
      if (since_flush_ >= flush_every_) flush_sends();
    }
    if (idling_) idle_ns_ += idle_episode_ns();
    slot_.finished.store(true, std::memory_order_release);
  }

  // Messages to other workers wait in a per-destination outbox and go out as one published batch
  // when kFlushMessages wait for one destination or flush_every_ events have run, and at once
  // after a rollback (anti-messages), at a GVT cut and whenever this worker waits. 1 sends every
  // message at once (the step-by-step tests). What a full ring cannot take stays in the outbox, in
  // order, for the next flush.
  //
  // Why batches this large: every publish moves the ring's tail line and its last, partly
  // written, slot line to the other core and back (about 200 ns each way here). Published every
  // 32 events, a batch on the PHOLD reference load at 2 threads held 4 messages and cost about
  // two such transfers per four messages. 32 messages fill four slot lines; the 256-event bound
  // keeps a sparse destination's messages from waiting long, since waiting raises the chance
  // that they arrive as stragglers.
  static constexpr unsigned kFlushMessages = 32;  // per destination
  void set_flush_every(unsigned n) { flush_every_ = std::max(1u, n); }
  void flush_sends() {
    since_flush_ = 0;
    for (std::size_t w = 0; w < outbox_.size(); ++w) flush_to(w);
  }
  void flush_to(std::size_t w) {
    Outbox& o = outbox_[w];
    if (o.head == o.events.size()) return;
    SpscRing& ring = *sh_.slots[w].inbox[id_];
    while (o.head < o.events.size() && ring.push(o.events[o.head])) ++o.head;
    ring.publish();
    if (o.head == o.events.size()) {
      o.events.clear();  // keeps its capacity: no allocation once warm
      o.head = 0;
    }
  }

  // Executes the next allowed event, if any.
  bool step() {
    if (adaptive_ && (++hint_count_ & (kHintEvery - 1)) == 0) refresh_hints();
    Event* e = next_event();
    if (e == nullptr) return false;
    // The first event past GVT: say so at once, not up to kHintEvery events later, since a worker
    // held by the window waits for GVT and starts its round on this hint (round_could_advance).
    // Only with a window, where workers wait for GVT at every slice; unbounded (PHOLD) they
    // rarely wait for it, and the hint, which also steers the adaptive lead, stays as it was.
    if (window_ > 0 && adaptive_ && published_hint_ <= gvt_ && e->key_.time > gvt_) [[unlikely]]
      publish_hint(e->key_.time);
    process(e);
    if (++since_round_ >= gvt_interval_ && round_could_advance()) maybe_start_round();
    return true;
  }

  // A round moves GVT past gvt_ only once every worker is past it. The hints say where each one is
  // (at most kHintEvery events late); without them (no adaptive window) any round might. In a
  // time-stepped model the workers spend most of a slice at its time, and 78% of the rounds of
  // large.toml to 400 s at 2 threads found GVT where it was, each costing the busy worker a cut
  // and a fossil collection.
  bool round_could_advance() const { return !adaptive_ || slowest_ > gvt_; }

  // Takes what other workers sent without handling it (tests reorder deliveries with this).
  std::vector<Event*> take_inbox() {
    std::vector<Event*> out;
    for_each_received(
        [&](Event* const* batch, std::size_t n) { out.insert(out.end(), batch, batch + n); });
    return out;
  }

  // Calls f(batch, n) for every batch waiting in this worker's inbox, oldest first per sender.
  template <class F>
  void for_each_received(F&& f) {
    Event* batch[kReceiveBatch];
    for (auto& ring : slot_.inbox) {
      if (!ring) continue;
      while (const std::size_t n = ring->pop(batch, kReceiveBatch)) f(batch, n);
    }
  }
  void deliver(Event* e) { take_in(e); }

  // A message from another worker. One whose LP has moved on since it was sent is passed on to
  // the LP's worker as it is: its colour kept and neither its receipt nor a send counted, so
  // that for GVT it is still in transit from its sender. (Counted here and sent again in this
  // worker's colour, a message of the old colour could still be on its way when the round it
  // belongs to completes, below the round's GVT + lookahead: the safe horizon would not hold.)
  void take_in(Event* e) {
    const unsigned owner = sh_.worker_of_lp[setup_.lp_of[e->dst_]].load(std::memory_order_acquire);
    if (owner != id_) [[unlikely]] {
      Outbox& o = outbox_[owner];
      o.events.push_back(e);
      if (flush_every_ == 1 || o.events.size() - o.head >= kFlushMessages) flush_to(owner);
      return;
    }
    account_receipt(e);
    receive(e);
  }
  // Events sent to other workers and not yet flushed (tests look at this).
  std::size_t unflushed() const {
    std::size_t n = 0;
    for (const Outbox& o : outbox_) n += o.events.size() - o.head;
    return n;
  }

  // Returns every event this worker still holds to a pool. Called on all workers before any is
  // destroyed: events move between workers, so a block may belong to another worker's slab.
  // (The LPs' processed events: release_processed, once per LP, whichever worker holds it.)
  void release_all() {
    while (!heap_.empty()) pool_.release(heap_.pop());
    for (Event* e : deferred_) pool_.release(e);
    deferred_.clear();
    for (Event* e : staged_) pool_.release(e);
    staged_.clear();
    for (Event* e : take_inbox()) pool_.release(e);
    for (Outbox& o : outbox_) {
      for (std::size_t i = o.head; i < o.events.size(); ++i) pool_.release(o.events[i]);
      o.events.clear();
      o.head = 0;
    }
  }
  void release_processed(Lp& lp) {
    for (Index i = lp.processed.begin(); i < lp.processed.end(); ++i)
      pool_.release(lp.processed[i].ev);
    lp.processed.truncate(lp.processed.begin());
  }

  const EventPool& pool() const { return pool_; }
  std::uint64_t anti_messages() const { return anti_messages_; }
  std::uint64_t primary() const { return primary_; }
  std::uint64_t secondary() const { return secondary_; }
  const CauseCount& cause(MsgType t) const { return causes_[t]; }
  bool finished() const { return finished_; }
  std::uint64_t gvt_violations() const { return gvt_violations_; }
  std::uint64_t events_safe() const { return events_safe_; }
  std::uint64_t safe_violations() const { return safe_violations_; }
  std::uint64_t events_coasted() const { return coasted_; }
  double idle_seconds() const { return static_cast<double>(idle_ns_) * 1e-9; }
  std::uint64_t my_round() const { return my_round_; }

  // The loop's steps, public so that tests can drive a worker by hand (OptimisticHarness).
  Lp& lp_of(const Event* e) { return *sh_.lp_store[setup_.lp_of[e->dst_]]; }

  // Delivery ------------------------------------------------------------------------------------
  void route(Event* e) {
    if (e->dst_ == cur_actor_ && !in_init_ && !(e->flags_ & Event::kAnti)) {
      push_pending(e);  // to the actor being run: later than anything its LP has processed
      return;
    }
    const LpId l = setup_.lp_of[e->dst_];
    const unsigned w = sh_.worker_of_lp[l].load(std::memory_order_acquire);
    if (w == id_) {
      const Lp& d = *sh_.lp_store[l];
      // Safe to enqueue at once unless it rolls the LP back or is an anti-message: those go
      // through the deferred queue, handled between events.
      if (!(e->flags_ & Event::kAnti) && d.lvt < e->key_)
        push_pending(e);
      else
        deferred_.push_back(e);
      return;
    }
    send_remote(e, w);
  }

  // To another worker's inbox, through the outbox. Writes only the event's colour and reads
  // nothing of it: an event forwarded after its LP moved may at that moment be marked cancelled
  // (flags_) by the LP's new worker, which received the anti-message first.
  void send_remote(Event* e, unsigned w) {
    e->round_ = static_cast<std::uint32_t>(my_round_);
    ++sent_total_;
    Outbox& o = outbox_[w];
    o.events.push_back(e);
    if (flush_every_ == 1 || o.events.size() - o.head >= kFlushMessages) flush_to(w);
  }

  void push_pending(Event* e) {
    heap_.push(e);
    pending_bytes_ += static_cast<std::int64_t>(EventPool::block_bytes(e->size_class_));
  }
  Event* pop_pending() {
    Event* e = heap_.pop();
    pending_bytes_ -= static_cast<std::int64_t>(EventPool::block_bytes(e->size_class_));
    return e;
  }

  void drain() {
    // What the other workers sent is handled one drain after it is taken from the rings: taking
    // it asks for the events' lines (the other core wrote them), and by the next drain, a burst
    // of events later, they have arrived; handled at once, the first of them stalled.
    // Until handled they count as in transit, as in the ring: neither received (so no GVT round
    // can complete without them) nor pending. The step-by-step harness (flush_every_ == 1)
    // handles them at once.
    for (Event* e : staged_) take_in(e);
    staged_.clear();
    for_each_received([&](Event* const* batch, std::size_t n) {
      for (std::size_t i = 0; i < n; ++i) {
        __builtin_prefetch(batch[i]);
        __builtin_prefetch(reinterpret_cast<const std::byte*>(batch[i]) + 64);
      }
      if (flush_every_ > 1) {
        staged_.insert(staged_.end(), batch, batch + n);
        return;
      }
      for (std::size_t i = 0; i < n; ++i) take_in(batch[i]);
    });
    // Handling one deferred event may defer more (anti-messages of a rollback); index loop.
    for (std::size_t i = 0; i < deferred_.size(); ++i) receive(deferred_[i]);
    deferred_.clear();
    if (lazy_cancelled_ > 1024 && lazy_cancelled_ * 4 > heap_.size()) purge_cancelled();
    if (rolled_back_since_flush_) {  // anti-messages: the sooner they land, the less they undo
      rolled_back_since_flush_ = false;
      flush_sends();
    }
  }

  // A cancelled positive leaves the pending set (or never enters it).
  void drop_cancelled(Event* e) {
    --lp_of(e).cancelled_waiting;
    pool_.release(e);
  }

  // Cancelled events wait in the heap until they surface; when they become a large share of it
  // (long rollback storms), sweep them out so they neither hold memory nor count as pending.
  void purge_cancelled() {
    heap_.remove_if([&](Event* e) {
      const bool dead = (e->flags_ & Event::kCancelled) != 0;
      if (dead) {
        pending_bytes_ -= static_cast<std::int64_t>(EventPool::block_bytes(e->size_class_));
        drop_cancelled(e);
      }
      return dead;
    });
    lazy_cancelled_ = 0;
  }

  void receive(Event* e) {
    const LpId l = setup_.lp_of[e->dst_];
    const unsigned owner = sh_.worker_of_lp[l].load(std::memory_order_acquire);
    if (owner != id_) [[unlikely]] {  // its LP has moved to another worker: pass it on unread
      send_remote(e, owner);
      return;
    }
    Lp& lp = *sh_.lp_store[l];
    if (e->flags_ & Event::kAnti) {
      receive_anti(lp, e);
      return;
    }
    if (e->flags_ & Event::kCancelled) [[unlikely]] {  // its anti-message came first
      drop_cancelled(e);
      return;
    }
    if (e->key_ < lp.lvt) {
      // Below an event already committed (a safe one commits as soon as it runs): nothing can
      // undo that one, and the horizon promised that this could not happen.
      if (e->key_ < lp.freed_key) [[unlikely]] {
        ++safe_violations_;
        broken("a straggler below an event already committed", lp.id, e->key_.time);
      }
      ++primary_;
      ++causes_[e->type_].primary;
      rollback(lp, first_after(lp, e->key_));
    }
    push_pending(e);
  }

  // The anti-message names its twin: processed (roll back to it), pending, or not yet received.
  // In the last two cases it is only marked, and dropped where it is next met, so neither the
  // pending set nor the inbox is searched and no set of waiting anti-messages is kept.
  //
  // The twin is found by address among the processed events of its key: there may be two. An
  // event forwarded after its LP moved overtakes nothing, but the sender's next messages go to
  // the new worker directly, so a rolled-back sender's re-sent positive (the same key) can arrive
  // and run before the anti-message of the first one, which took the longer way.
  void receive_anti(Lp& lp, Event* anti) {
    Event* twin = anti->twin();
    if (!(twin->key_ == anti->key_) || twin->dst_ != anti->dst_) [[unlikely]] {
      broken("an anti-message that does not match its twin", lp.id, anti->key_.time);
      pool_.release(anti);
      return;
    }
    if (anti->key_ <= lp.lvt) {
      Index i = first_at_or_after(lp, anti->key_);
      const Index end = lp.processed.end();
      while (i < end && lp.processed[i].ev != twin && lp.processed[i].ev->key_ == anti->key_) ++i;
      if (i < end && lp.processed[i].ev == twin) {
        ++secondary_;
        ++causes_[twin->type_].secondary;
        rollback(lp, i);  // back in the pending set now
      }
    }
    twin->flags_ |= Event::kCancelled;
    ++lp.cancelled_waiting;
    ++lazy_cancelled_;
    pool_.release(anti);
  }

  Index first_after(Lp& lp, const EventKey& k) {
    Index lo = lp.commit_idx, hi = lp.processed.end();
    while (lo < hi) {
      const Index mid = lo + (hi - lo) / 2;
      if (k < lp.processed[mid].ev->key_)
        hi = mid;
      else
        lo = mid + 1;
    }
    return lo;
  }
  Index first_at_or_after(Lp& lp, const EventKey& k) {
    Index lo = lp.commit_idx, hi = lp.processed.end();
    while (lo < hi) {
      const Index mid = lo + (hi - lo) / 2;
      if (lp.processed[mid].ev->key_ < k)
        lo = mid + 1;
      else
        hi = mid;
    }
    return lo;
  }

  // Execution -----------------------------------------------------------------------------------
  bool allowed(Time t) const {
    if (!bounded_) return t < end_;
    return allowed_by_gvt(t) && !(adaptive_ && t > slowest_ + lead_ && t > gvt_);
  }
  // The bounds that only a newer GVT can lift (end time, window, throttle).
  bool allowed_by_gvt(Time t) const {
    if (!(t < end_)) return false;
    const double g = gvt_;
    if (window_ > 0 && !(t < g + window_) && !(t <= g)) return false;
    if (throttled_ && !(t <= g + lookahead_)) return false;
    return true;
  }

  // Publishes where this worker is and reads where the slowest one is, every kHintEvery events
  // and whenever it waits: the hint only steers optimism, correctness never depends on it.
  //
  // Why every 256 events: each publish and each read of another worker's hint is a cache-line
  // transfer between the cores once the other side has touched the line (about 200 ns here). At
  // every 32 events that was a few percent of a PHOLD event: interleaved A/B runs of the
  // reference load at 2 threads ran 1% faster at 256 on a quiet machine and 6-9% in slow phases,
  // and 128 and 1024 were no faster than 256.
  static constexpr unsigned kHintEvery = 256;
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
    slowest_ = m;
  }

  // AIMD on the lead allowed over the slowest worker: halve it while more than 1% of the work
  // since the last adjustment was rolled back, grow it by an eighth of a unit otherwise, between
  // a quarter of a unit and 64 units. The unit is how far GVT moves while this worker processes
  // gvt_interval_ events, measured over at least a quarter of that many events. (A unit of "GVT
  // progress per round" shrank whenever a waiting worker started rounds back to back, and a
  // smaller lead made it wait more: a spiral that left a core idle.)
  //
  // Why these steps: with one core shared with another busy process, each worker is descheduled
  // for a time slice now and then, and the other runs ahead by its whole lead meanwhile. With
  // ×0.75 and +0.5 between 1 and 64 units, the lead grew back to several units between two such
  // slices (a few thousand events), and the PHOLD reference load at 2 threads rolled back a third
  // of its work and ran 1.7 to 1.9 times slower than with these steps; on an unshared machine both
  // settings gave the same speed.
  void adapt_lead(double g) {
    if (!adaptive_ || !std::isfinite(g)) return;
    if (std::isfinite(lead_gvt_)) {  // else the first finite GVT: only the starting point
      const std::uint64_t p = processed_ - lead_processed_, rb = rolled_back_ - lead_rolled_back_;
      if (p * 4 < gvt_interval_) return;
      if (g > lead_gvt_) {
        const double unit = (g - lead_gvt_) / static_cast<double>(p) * gvt_interval_;
        gvt_step_ = gvt_step_ > 0 ? 0.8 * gvt_step_ + 0.2 * unit : unit;
      }
      lead_units_ =
          rb * 100 > p ? std::max(0.25, lead_units_ * 0.5) : std::min(64.0, lead_units_ + 0.125);
      lead_ = gvt_step_ > 0 ? lead_units_ * gvt_step_ : kInf;
    }
    lead_gvt_ = g, lead_processed_ = processed_, lead_rolled_back_ = rolled_back_;
  }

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

  void save_state(Lp& lp, ActorBase& a, ProcessedEntry& pe) {
    pe.send_seq = a.send_seq_;
    pe.rng_counter = a.rng_.counter();
    if (a.trivial_bytes_ != 0) {
      std::memcpy(lp.state_bytes.append(a.trivial_bytes_),
                  reinterpret_cast<const std::byte*>(&a) + a.trivial_offset_, a.trivial_bytes_);
    } else {  // Cereal writes to a stream over a vector; the snapshot is copied from there
      scratch_.clear();
      a.save_state(writer_);
      if (!scratch_.empty())
        std::memcpy(lp.state_bytes.append(scratch_.size()), scratch_.data(), scratch_.size());
    }
    pe.state_len = static_cast<std::uint32_t>(lp.state_bytes.end() - pe.bytes_begin);
    pe.saved = true;
    a.saved_epoch_ = lp.epoch;
  }

  void restore_state(Lp& lp, const ProcessedEntry& r) {
    ActorBase& a = *actors_[r.ev->dst_];
    if (a.trivial_bytes_ != 0) {
      std::memcpy(reinterpret_cast<std::byte*>(&a) + a.trivial_offset_,
                  lp.state_bytes.at_ptr(r.bytes_begin), a.trivial_bytes_);
    } else {
      reader_.reset(lp.state_bytes.at_ptr(r.bytes_begin), r.state_len);
      a.restore_state(reader_);
    }
    a.send_seq_ = r.send_seq;
    a.rng_.set_counter(r.rng_counter);
  }

  void process(Event* e) {
    if (e->key_.time < gvt_) [[unlikely]]  // GVT promised nothing below it would run again
      broken("an event below GVT ran", sh_.setup.lp_of[e->dst_], e->key_.time);
    ActorBase& a = *actors_[e->dst_];
    Lp& lp = *sh_.lp_store[a.lp_];
    ProcessedEntry pe{e,     lp.sent.end(), lp.state_bytes.end(), lp.out.end(), 0, 0, 0, 0,
                      false, false};
    cur_safe_ = e->key_.time < safe_ && safe_round_ >= lp.safe_from_round;
    // Safe, and everything its LP ran before is committed: commit it as soon as it has run.
    const bool eager = cur_safe_ && lp.commit_idx == lp.processed.end();
    cur_eager_ = eager;
    const std::size_t eager_mark = eager_.order.size();
    if (cur_safe_) {
      // Nothing can undo it: no snapshot, no send records. The next event that is not safe
      // starts a checkpoint epoch, so no rollback restores a state from before this one.
      pe.safe = true;
      lp.force_ckpt = true;
      ++events_safe_;
    } else {
      if (lp.force_ckpt || lp.since_ckpt >= lp.chi) {
        pe.checkpoint = true;
        lp.epoch = lp.processed.end();
        lp.since_ckpt = 0;
        lp.force_ckpt = false;
      }
      ++lp.since_ckpt;
      if (a.saved_epoch_ != lp.epoch) save_state(lp, a, pe);
    }
    cur_lp_ = &lp;
    cur_key_ = &e->key_;
    cur_actor_ = e->dst_;
    ctx_.bind(a, e->key_);
    a.on_event(ctx_, *e);
    if (message_log_) {
      const MessageLogRecord rec{e->dst_, e->type_};
      emit(kMessageLogChannel, {reinterpret_cast<const std::byte*>(&rec), sizeof rec});
    }
    cur_safe_ = cur_eager_ = false;
    ++lp.stats.processed;
    ++processed_;
    lp.lvt = e->key_;
    if (eager) {
      if (!(lp.error && lp.error->first == e->key_)) {
        commit_now(lp, e);
        return;
      }
      // An event that failed keeps to the ordinary path, where the run stops on the earliest
      // error: its records go back to the LP's tentative output.
      for (std::size_t i = eager_mark; i < eager_.order.size(); ++i) {
        const auto* hdr =
            reinterpret_cast<const RecordHeader*>(eager_.data.data() + eager_.order[i]);
        write_record(lp.out.append(record_span(hdr->len)), *hdr,
                     reinterpret_cast<const std::byte*>(hdr) + sizeof(RecordHeader));
      }
      if (eager_mark < eager_.order.size()) eager_.data.resize(eager_.order[eager_mark]);
      eager_.order.resize(eager_mark);
    }
    if (pe.safe) lp.safe_end = lp.processed.end() + 1;  // one past the entry pushed now
    lp.processed.push_back(pe);
  }

  // Commits a safe event of an LP with nothing uncommitted, right after it ran: its fingerprint
  // and statistics now, its output records (emit() wrote them to eager_) when GVT passes them (a
  // worker's batches to the commit thread stay sorted and increasing), the event back to the pool
  // while its lines are still in cache.
  void commit_now(Lp& lp, Event* e) {
    sh_.fp.commit(*e);
    ++lp.stats.committed;
    ++committed_;
    lp.freed_key = e->key_;
    pool_.release(e);
  }

  // Moves the eagerly committed records below g into a round's batch.
  void take_eager_records(double g, RecordBatch& batch) {
    if (eager_.order.empty()) return;
    bool all = batch.order.empty();
    for (std::size_t i = 0; all && i < eager_.order.size(); ++i)
      all = eager_.header(i).key.time < g;
    if (all) {  // the usual case: GVT has passed all of them
      std::swap(eager_, batch);
      eager_.clear();
      return;
    }
    eager_rest_.clear();
    for (const std::uint64_t off : eager_.order) {
      const auto* hdr = reinterpret_cast<const RecordHeader*>(eager_.data.data() + off);
      RecordBatch& to = hdr->key.time < g ? batch : eager_rest_;
      to.order.push_back(to.data.size());
      append_record(to.data, *hdr, eager_.data.data() + off + sizeof(RecordHeader));
    }
    std::swap(eager_, eager_rest_);
  }

  // Rollback ------------------------------------------------------------------------------------
  // Undoes processed entries [first, end): cancels what they sent, puts their events back in the
  // pending set, restores state from the last checkpoint at or before `first` and coasts forward
  // to `first` without re-sending.
  void rollback(Lp& lp, Index first) {
    const Index end = lp.processed.end();
    if (first >= end) return;
    if (first < lp.commit_idx || lp.processed[first].ev->key_.time < gvt_) [[unlikely]] {
      broken("a rollback below the commit point", lp.id, lp.processed[first].ev->key_.time);
      return;
    }
    if (fault(Fault::safe_event_rolled_back)) lp.processed[end - 1].safe = true;
    // Where the coast forward starts, found before anything is undone: a rollback stopped by a
    // broken invariant leaves the LP as it was, for the cleanup.
    const bool no_ckpt = fault(Fault::coast_without_checkpoint);  // as if none were marked
    Index c = first;
    while (c > lp.processed.begin() && (no_ckpt || !lp.processed[c].checkpoint)) --c;
    if (no_ckpt || !lp.processed[c].checkpoint) [[unlikely]] {  // the first live entry is one
      broken("a coast-forward without a checkpoint to start from", lp.id,
             lp.processed[first].ev->key_.time);
      return;
    }
    ++lp.stats.rollbacks;
    rolled_back_since_flush_ = true;
    Index sent_end = lp.sent.end();
    for (Index i = end; i-- > first;) {
      ProcessedEntry& pe = lp.processed[i];
      for (Index s = pe.sent_begin; s < sent_end; ++s) send_anti(lp.sent[s]);
      sent_end = pe.sent_begin;
      push_pending(pe.ev);
      if (pe.safe) [[unlikely]] {  // the horizon promised that this could not happen
        ++safe_violations_;
        broken("an event below the safe horizon was rolled back", lp.id, pe.ev->key_.time);
      }
      ++lp.stats.rolled_back;
      ++rolled_back_;
    }
    const ProcessedEntry& f = lp.processed[first];
    lp.sent.truncate(f.sent_begin);
    lp.out.truncate(f.out_begin);

    // Newest first, so that each actor ends with its earliest snapshot since the checkpoint; an
    // actor whose snapshot is undone must be saved again.
    for (Index i = end; i-- > c;) {
      const ProcessedEntry& pe = lp.processed[i];
      if (!pe.saved) continue;
      restore_state(lp, pe);
      if (i >= first) actors_[pe.ev->dst_]->saved_epoch_ = kNoEpoch;
    }
    lp.state_bytes.truncate(f.bytes_begin);
    if (lp.error && !(lp.error->first < f.ev->key_)) lp.error.reset();
    lp.processed.truncate(first);

    lp.epoch = c;
    lp.since_ckpt = static_cast<std::uint32_t>(first - c);
    lp.force_ckpt = (c == first);
    coasted_ += first - c;
    for (Index i = c; i < first; ++i) {  // coast forward
      const Event* ev = lp.processed[i].ev;
      ctx_.bind(*actors_[ev->dst_], ev->key_, /*silent=*/true);
      actors_[ev->dst_]->on_event(ctx_, *ev);
    }
    lp.lvt = first > lp.processed.begin() ? lp.processed[first - 1].ev->key_ : lp.freed_key;
  }

  void send_anti(Event* twin) {
    Event* a = pool_.allocate(sizeof(Event*));
    a->key_ = twin->key_;
    if (fault(Fault::anti_mismatch)) ++a->key_.seq;
    a->dst_ = twin->dst_;
    a->set_twin(twin);
    a->flags_ = Event::kAnti;
    ++anti_messages_;
    route(a);
  }

  // GVT -----------------------------------------------------------------------------------------
  // Mattern-style two-colour cut in shared memory, without stopping anyone: a worker joins round
  // r when it notices it (or receives a message sent in round r); it publishes the minimum of its
  // pending events and how many messages it sent before its cut; messages of the old colour that
  // arrive later lower its late minimum. The round completes when every worker has cut and every
  // old-colour message has been received; any worker that sees this computes GVT.
  void account_receipt(const Event* e) {
    if (e->round_ > my_round_) cut(e->round_);
    if (e->round_ < my_round_) {
      const double t = e->key_.time;
      if (t < slot_.late_min.load(std::memory_order_relaxed))
        slot_.late_min.store(t, std::memory_order_relaxed);
      slot_.recv_old.store(++recv_old_, std::memory_order_release);
    } else {
      ++recv_new_;
    }
  }

  void cut(std::uint64_t r) {
    flush_sends();  // the round cannot end while they are held here
    double m = heap_.empty() ? kInf : heap_.top_time();
    for (const Event* d : deferred_) m = std::min(m, d->key_.time);
    recv_old_ += recv_new_;
    recv_new_ = 0;
    slot_.late_min.store(kInf, std::memory_order_relaxed);
    slot_.local_min.store(m, std::memory_order_relaxed);
    slot_.sent_before_cut.store(sent_total_, std::memory_order_relaxed);
    slot_.recv_old.store(recv_old_, std::memory_order_relaxed);
    slot_.mem_bytes.store(memory_in_use(), std::memory_order_relaxed);
    slot_.pending_bytes.store(pending_bytes_, std::memory_order_relaxed);
    slot_.committed.store(committed_, std::memory_order_relaxed);
    slot_.processed.store(processed_, std::memory_order_relaxed);
    slot_.idle_ns.store(idle_ns_ + (idling_ ? idle_episode_ns() : 0), std::memory_order_relaxed);
    slot_.lp_count.store(static_cast<std::uint32_t>(lps_.size()), std::memory_order_relaxed);
    my_round_ = r;
    slot_.reported.store(r, std::memory_order_release);
  }

  void maybe_start_round() {
    std::uint64_t done = sh_.done_round.load(std::memory_order_acquire);
    std::uint64_t expected = done;
    if (sh_.round.load(std::memory_order_relaxed) == done &&
        sh_.round.compare_exchange_strong(expected, done + 1, std::memory_order_acq_rel))
      since_round_ = 0;
  }

  void gvt_step() {
    const std::uint64_t r = sh_.round.load(std::memory_order_acquire);
    if (r > my_round_) cut(r);
    if (my_round_ > sh_.done_round.load(std::memory_order_acquire) && (++complete_polls_ & 63) == 0)
      try_complete(my_round_);
    const std::uint64_t done = sh_.done_round.load(std::memory_order_acquire);
    if (done > seen_round_) {
      throttled_ = sh_.throttled.load(std::memory_order_relaxed);
      bounded_ = window_ > 0 || throttled_ || adaptive_;
      // Every round completed since this worker last looked, oldest first, each with its own GVT
      // from the history: usually just `done`, but on the UAV paper scenario at 2 threads one
      // worker found two at once in 3% of the rounds (its profile lacked their rows when only the
      // latest was collected). Read by round number, a row's GVT is its round's even when a newer
      // round completes meanwhile (sh_.gvt, read here before, could already be that one's).
      // A round after a move to this worker waits until the LP has arrived (a few events later:
      // its worker lets it go as soon as it has committed the move's round).
      const std::uint64_t oldest = done >= Shared::kGvtHistory ? done - Shared::kGvtHistory + 1 : 1;
      const std::uint64_t seen = seen_round_;
      for (std::uint64_t k = std::max(seen_round_ + 1, oldest); k <= done; ++k) {
        if (!take_arrived_lp(k)) break;
        gvt_ = sh_.gvt_history[k % Shared::kGvtHistory].load(std::memory_order_relaxed);
        fossil_collect(gvt_, k);
        seen_round_ = k;
      }
      if (seen_round_ == seen) return;
      if (safe_horizon_) {
        safe_ = gvt_ + lookahead_;
        safe_round_ = seen_round_;
      }
      adapt_lead(gvt_);
      if (!(gvt_ < end_) || sh_.fail_round.load(std::memory_order_acquire) <= done) {
        finished_ = true;
        // Pending events are never below GVT (cancelled ones included: GVT counts them).
        if (!heap_.empty() && heap_.top_time() < std::min(gvt_, end_)) [[unlikely]]
          broken("an event below GVT was left unrun", sh_.setup.lp_of[heap_.top_event()->dst_],
                 heap_.top_time());
      }
    }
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

  void try_complete(std::uint64_t r) {
    std::uint64_t sent = 0, recv = 0;
    for (auto& s : sh_.slots) {
      if (s.reported.load(std::memory_order_acquire) < r) return;
      sent += s.sent_before_cut.load(std::memory_order_relaxed);
    }
    for (auto& s : sh_.slots) recv += s.recv_old.load(std::memory_order_acquire);
    if (recv != sent) return;
    std::uint64_t expected = r - 1;
    if (!sh_.claimed.compare_exchange_strong(expected, r, std::memory_order_acq_rel)) return;
    double g = kInf;
    std::int64_t mem = 0, pending = 0;
    for (auto& s : sh_.slots) {
      g = std::min({g, s.local_min.load(std::memory_order_relaxed),
                    s.late_min.load(std::memory_order_relaxed)});
      mem += s.mem_bytes.load(std::memory_order_relaxed);
      pending += s.pending_bytes.load(std::memory_order_relaxed);
    }
    const double old = sh_.gvt.load(std::memory_order_relaxed);
    if (fault(Fault::gvt_backwards) && std::isfinite(old) && old > 0) g = old - 1;
    if (fault(Fault::gvt_too_high) && std::isfinite(g)) g += 1000;
    if (g < old) [[unlikely]] {  // cannot happen for a correct cut
      broken("GVT went backwards", -1, g, old);
      return;
    }
    update_throttle(mem, pending, g);
    plan_migration(r);
    sh_.gvt_history[r % Shared::kGvtHistory].store(g, std::memory_order_relaxed);
    sh_.gvt.store(g, std::memory_order_release);
    sh_.done_round.store(r, std::memory_order_release);
  }

  // At the memory budget, only events within one lookahead of GVT run (the LPs furthest ahead
  // wait). If what no throttling can reclaim (the pending events) stays above the budget for many
  // rounds, the budget cannot be met and the run fails with a clear message instead of thrashing.
  void update_throttle(std::int64_t mem, std::int64_t pending, double g) {
    if (memory_budget_ == 0) return;
    const bool over = mem > memory_budget_;
    const bool was = sh_.throttled.load(std::memory_order_relaxed);
    const bool now = over || (was && mem > memory_budget_ * 8 / 10);
    sh_.throttled.store(now, std::memory_order_relaxed);
    if (now) sh_.throttle_rounds.fetch_add(1, std::memory_order_relaxed);
    const bool stuck = pending > memory_budget_;
    const std::uint32_t n =
        stuck ? sh_.stalled_rounds.fetch_add(1, std::memory_order_relaxed) + 1 : 0;
    if (!stuck) sh_.stalled_rounds.store(0, std::memory_order_relaxed);
    if (n >= 16) {
      char buf[320];
      std::snprintf(buf, sizeof buf,
                    "memory budget exhausted: %.1f MB in use (%.1f MB of pending events that no "
                    "throttling can reclaim) exceeds kernel.memory_mb = %.3g at GVT %.6g; raise "
                    "the budget (--memory-mb)",
                    static_cast<double>(mem) / 1048576.0, static_cast<double>(pending) / 1048576.0,
                    static_cast<double>(memory_budget_) / 1048576.0, g);
      sh_.fail(buf);
    }
  }

  std::int64_t memory_in_use() const {
    std::int64_t m = pool_.in_use();
    for (const Lp* lp : lps_)
      m += static_cast<std::int64_t>(lp->processed.live_bytes() + lp->sent.live_bytes() +
                                     lp->state_bytes.live_bytes() + lp->out.live_bytes());
    return m;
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
    const bool needs_gvt = heap_.empty() || !allowed_by_gvt(heap_.top_time());
    const bool sleeping = spins + 1 >= spin_limit_ * 4 && (spins & 255) == 255;
    if ((needs_gvt && round_could_advance()) || sleeping) maybe_start_round();
    if (my_round_ > sh_.done_round.load(std::memory_order_acquire)) try_complete(my_round_);
    ++spins;
    if (spins < spin_limit_) {
      cpu_relax();
      return;
    }
    if (spins < spin_limit_ * 4) {
      std::this_thread::yield();
      return;
    }
    std::this_thread::sleep_for(std::chrono::microseconds(50));
  }

  // Fossil collection -----------------------------------------------------------------------------
  // Commits every processed event below GVT (fingerprint, output, errors), then frees what no
  // rollback can need any more: everything before the newest checkpoint at or below the commit
  // point.
  void fossil_collect(double g, std::uint64_t round) {
    Handoff h = take_spare();
    take_eager_records(g, h.records);
    const double wall = seconds_since(sh_.t0);
    LpStats wsum;
    for (Lp* lpp : lps_) {
      Lp& lp = *lpp;
      if (round <= lp.collected_round) continue;  // done by the worker it came from
      lp.collected_round = round;
      commit(lp, g, round, h.records);
      free_committed(lp);
      if (adaptive_chi_) adapt_chi(lp);
      if (!setup_.options.profile_path.empty()) {
        const LpStats d{lp.stats.committed - lp.reported.committed,
                        lp.stats.processed - lp.reported.processed,
                        lp.stats.rolled_back - lp.reported.rolled_back,
                        lp.stats.rollbacks - lp.reported.rollbacks};
        h.rows.push_back({round, wall, g, lp.id, id_, lp.lvt.time, d});
        wsum.committed += d.committed;
        wsum.processed += d.processed;
        wsum.rolled_back += d.rolled_back;
        wsum.rollbacks += d.rollbacks;
        lp.reported = lp.stats;
      }
    }
    if (!setup_.options.profile_path.empty())
      h.rows.push_back({round, wall, g, -1, id_, heap_.empty() ? kInf : heap_.top_time(), wsum});
    if (!h.records.order.empty() || !h.rows.empty()) {
      std::stable_sort(
          h.records.order.begin(), h.records.order.end(), [&](std::uint64_t a, std::uint64_t b) {
            return reinterpret_cast<const RecordHeader*>(h.records.data.data() + a)->key <
                   reinterpret_cast<const RecordHeader*>(h.records.data.data() + b)->key;
          });
      std::lock_guard lock(slot_.handoff_mu);
      slot_.handoffs.push_back(std::move(h));
    } else {
      spare_ = std::move(h);  // nothing to hand off (a model without output, no profile)
    }
    slot_.committed_round.store(round, std::memory_order_release);
    slot_.committed_gvt.store(g, std::memory_order_release);
    if (const auto m = current_migration();
        m && m->from == id_ && round >= m->round && sh_.worker_of_lp[m->lp].load() == id_)
      give_away(*sh_.lp_store[m->lp], m->to);
  }

  // Load balancing ------------------------------------------------------------------------------
  // LPs are placed in blocks at the start; a worker whose core runs slower (another process, a
  // busy neighbour on a shared host) then holds everyone back: the others wait at the adaptive
  // lead, or idle at the end. On the 2-core development machine one core often ran at 70% of the
  // other's speed for hundreds of milliseconds, and each worker of a PHOLD reference run at 2
  // threads waited 7-10% of the time, in turns. So the worker completing a GVT round compares how
  // long each worker waited over the last kBalanceRounds rounds, and when one waited clearly more
  // than another twice in a row, moves one LP from the one that waited least to it.
  struct MigrationView {
    std::uint64_t round;
    LpId lp;
    unsigned from, to;
  };
  // The move in flight, if any. The fields are read between two reads of the round: a newer
  // move (written only after this one completed) shows as a changed round.
  std::optional<MigrationView> current_migration() const {
    const Shared::Migration& m = sh_.migration;
    const std::uint64_t r = m.round.load(std::memory_order_acquire);
    if (r == 0) return std::nullopt;
    const MigrationView v{r, m.lp.load(std::memory_order_acquire),
                          m.from.load(std::memory_order_acquire),
                          m.to.load(std::memory_order_acquire)};
    if (m.round.load(std::memory_order_acquire) != r) return std::nullopt;
    return v;
  }

  // Lets an LP go, after committing the move's round: its pending events leave the pending set
  // (cancelled ones are dropped) and go to the new worker as messages, counted for GVT like any
  // other; events for it that are in transit here arrive later and are passed on (receive()).
  void give_away(Lp& lp, unsigned to) {
    lps_.erase(std::find(lps_.begin(), lps_.end(), &lp));
    moving_.clear();
    lp.safe_from_round = my_round_ + 1;  // the moving events are counted in that round
    heap_.remove_if([&](Event* e) {
      if (&lp_of(e) != &lp) return false;
      pending_bytes_ -= static_cast<std::int64_t>(EventPool::block_bytes(e->size_class_));
      if (e->flags_ & Event::kCancelled)
        drop_cancelled(e);
      else
        moving_.push_back(e);
      return true;
    });
    // This worker is done with the LP. Whoever sees the new owner (and sends the LP an event)
    // then sees everything this worker wrote to it; the new owner takes the LP into its set only
    // after the owner has changed, so a move planned after that finds every owner current.
    sh_.worker_of_lp[lp.id].store(to, std::memory_order_release);
    sh_.migration.handed.store(&lp, std::memory_order_release);
    for (Event* e : moving_) send_remote(e, to);
    flush_to(to);
  }

  // Before committing round k: false while an LP announced for this worker at a round before k
  // has not arrived yet; takes it into this worker's set once it has.
  bool take_arrived_lp(std::uint64_t k) {
    const auto m = current_migration();
    if (!m || m->to != id_ || k <= m->round) return true;
    Lp* lp = sh_.migration.handed.load(std::memory_order_acquire);
    if (lp == nullptr) return false;
    sh_.migration.handed.store(nullptr, std::memory_order_relaxed);
    lps_.push_back(lp);
    sh_.migrations.fetch_add(1, std::memory_order_relaxed);
    sh_.migration.round.store(0, std::memory_order_release);
    return true;
  }

  // How long the current idle episode has lasted.
  std::uint64_t idle_episode_ns() const {
    return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                          std::chrono::steady_clock::now() - idle_since_)
                                          .count());
  }

  static constexpr std::uint64_t kBalanceRounds = 64;
  // Called by the worker completing round r, before it publishes the round.
  void plan_migration(std::uint64_t r) {
    if ((!balance_ && migrate_every_ == 0) || sh_.slots.size() < 2) return;
    Shared::Migration& m = sh_.migration;
    if (m.round.load(std::memory_order_acquire) != 0) return;
    const unsigned t = static_cast<unsigned>(sh_.slots.size());
    unsigned from = 0, to = 0;
    if (migrate_every_ != 0) {  // tests: a move every migrate_every_ rounds, round robin
      if (r % migrate_every_ != 0) return;
      from = static_cast<unsigned>((r / migrate_every_) % t);
      to = (from + 1) % t;
    } else {
      if (r < sh_.balance_round.load(std::memory_order_relaxed) + kBalanceRounds) return;
      const std::int64_t now = std::chrono::duration_cast<std::chrono::nanoseconds>(
                                   std::chrono::steady_clock::now() - sh_.t0)
                                   .count();
      const std::int64_t wall = now - sh_.balance_wall_ns.load(std::memory_order_relaxed);
      sh_.balance_round.store(r, std::memory_order_relaxed);
      sh_.balance_wall_ns.store(now, std::memory_order_relaxed);
      std::int64_t most = -1, least = std::numeric_limits<std::int64_t>::max();
      std::vector<double>& rate = rates_;  // events per busy nanosecond, by worker
      std::uint64_t from_events = 0;
      for (unsigned w = 0; w < t; ++w) {
        const WorkerSlot& ws = sh_.slots[w];
        const std::uint64_t idle = ws.idle_ns.load(std::memory_order_relaxed);
        const std::uint64_t done = ws.processed.load(std::memory_order_relaxed);
        const auto d = static_cast<std::int64_t>(
            idle - sh_.balance_idle_ns[w].exchange(idle, std::memory_order_relaxed));
        const std::uint64_t p =
            done - sh_.balance_processed[w].exchange(done, std::memory_order_relaxed);
        rate[w] = static_cast<double>(p) / static_cast<double>(std::max<std::int64_t>(wall - d, 1));
        if (d > most) most = d, to = w;
        if (d < least && ws.lp_count.load(std::memory_order_relaxed) >= 2)
          least = d, from = w, from_events = p;
      }
      if (from == to || rate[from] <= 0 || rate[to] <= 0) {
        sh_.balance_candidate.store(-1, std::memory_order_relaxed);
        return;
      }
      // A move takes an average LP's work off `from` and puts it on `to`: worth it only when the
      // difference in waiting is larger than what the move shifts (else the next window would
      // move it back), and only when that holds twice in a row.
      const double lp_events = static_cast<double>(from_events) /
                               sh_.slots[from].lp_count.load(std::memory_order_relaxed);
      const double shift = lp_events / rate[from] + lp_events / rate[to];
      const std::int64_t candidate =
          static_cast<double>(most - least) > std::max(shift, 0.1 * static_cast<double>(wall))
              ? std::int64_t{from} * t + to
              : -1;
      if (sh_.balance_candidate.exchange(candidate, std::memory_order_relaxed) != candidate ||
          candidate < 0)
        return;
      sh_.balance_candidate.store(-1, std::memory_order_relaxed);
    }
    // The LP of `from` next to one of `to`'s, so that block partitions stay blocks; any of
    // `from`'s otherwise.
    const LpId k = static_cast<LpId>(sh_.lp_store.size());
    std::optional<LpId> pick, any;
    for (LpId l = 0; l < k && !pick; ++l) {
      if (sh_.worker_of_lp[l].load(std::memory_order_relaxed) != from) continue;
      any = l;
      const bool next_to =
          (l > 0 && sh_.worker_of_lp[l - 1].load(std::memory_order_relaxed) == to) ||
          (l + 1 < k && sh_.worker_of_lp[l + 1].load(std::memory_order_relaxed) == to);
      if (next_to) pick = l;
    }
    if (!pick) pick = any;
    if (!pick) return;  // `from` holds no LP (tests' forced moves)
    m.lp.store(*pick, std::memory_order_release);
    m.from.store(from, std::memory_order_release);
    m.to.store(to, std::memory_order_release);
    m.round.store(r, std::memory_order_release);
  }

  Handoff take_spare() {
    if (spare_) {
      Handoff h = std::move(*spare_);
      spare_.reset();
      return h;
    }
    std::lock_guard lock(slot_.handoff_mu);
    if (slot_.spare.empty()) return {};
    Handoff h = std::move(slot_.spare.back());
    slot_.spare.pop_back();
    h.records.clear();
    h.rows.clear();
    return h;
  }

  void commit(Lp& lp, double g, std::uint64_t round, RecordBatch& batch) {
    Index i = lp.commit_idx;
    const Index end = lp.processed.end();
    // Locals: the fingerprint's stores could alias the log's indices, which would otherwise be
    // reloaded for every event.
    const ProcessedEntry* const pe = lp.processed.at_ptr(i);
    const Index n = end - i;
    Fingerprint& fp = sh_.fp;
    Index k = 0;
    if (!lp.error) {
      // The events were processed long ago and are out of cache: ask for them a few ahead.
      constexpr Index kAhead = 8;
      for (Index j = 0; j < std::min(n, kAhead); ++j) __builtin_prefetch(pe[j].ev);
      for (; k < n && pe[k].ev->key_.time < g; ++k) {
        if (k + kAhead < n) __builtin_prefetch(pe[k + kAhead].ev);
        fp.commit(*pe[k].ev);
      }
    } else {
      for (; k < n && pe[k].ev->key_.time < g; ++k) {
        const Event& ev = *pe[k].ev;
        if (lp.error->first == ev.key_) {
          sh_.fail_committed(ev.key_, lp.error->second, round);
          return;  // nothing after a failed event commits
        }
        fp.commit(ev);
      }
    }
    i += k;
    lp.stats.committed += i - lp.commit_idx;
    committed_ += i - lp.commit_idx;
    // Move the committed output into the batch.
    const Index out_end = i < end ? lp.processed[i].out_begin : lp.out.end();
    for (Index o = lp.out.begin(); o < out_end;) {
      const auto* hdr = reinterpret_cast<const RecordHeader*>(lp.out.at_ptr(o));
      batch.order.push_back(batch.data.size());
      append_record(batch.data, *hdr, lp.out.at_ptr(o) + sizeof(RecordHeader));
      o += record_span(hdr->len);
    }
    lp.out.drop_front(out_end);
    lp.commit_idx = i;
  }

  void free_committed(Lp& lp) {
    const Index begin = lp.processed.begin();
    const Index end = lp.processed.end();
    const Index ci = lp.commit_idx;
    Index keep;
    if (ci == end) {
      keep = end;
      lp.force_ckpt = true;  // the next event starts a fresh checkpoint
    } else {
      keep = ci;
      // At or before the newest safe entry nothing rolls back; past it, the entries start with a
      // checkpoint, so the walk back ends there at the latest.
      if (ci > lp.safe_end)
        while (!lp.processed[keep].checkpoint) --keep;
    }
    if (keep == begin) return;
    // Read before the release: a released block may at once be reused by the worker that owns it.
    lp.freed_key = lp.processed[keep - 1].ev->key_;
    const ProcessedEntry* const pe = lp.processed.at_ptr(begin);
    for (Index j = 0, n = keep - begin; j < n; ++j) pool_.release(pe[j].ev);
    if (keep < end) {
      const ProcessedEntry& k = lp.processed[keep];
      lp.sent.drop_front(k.sent_begin);
      lp.state_bytes.drop_front(k.bytes_begin);
    } else {
      lp.sent.drop_front(lp.sent.end());
      lp.state_bytes.drop_front(lp.state_bytes.end());
    }
    lp.processed.drop_front(keep);
  }

  // The square-root rule of Lin et al.: χ ≈ sqrt(2 · events per rolled-back event), with the
  // cost of a checkpoint taken as that of an event.
  void adapt_chi(Lp& lp) {
    const double good = static_cast<double>(lp.stats.processed - lp.stats.rolled_back);
    const double bad = static_cast<double>(lp.stats.rolled_back) + 1.0;
    const double chi = std::sqrt(2.0 * good / bad);
    lp.chi = static_cast<std::uint32_t>(std::clamp(chi, 1.0, 64.0));
  }

 private:
  Shared& sh_;
  Setup& setup_;
  std::span<ActorBase* const> actors_;
  WorkerSlot& slot_;
  unsigned id_;
  Context ctx_;
  EventPool pool_;
  PendingSet heap_;
  std::vector<Event*> deferred_;
  std::vector<Event*> staged_;  // taken from the rings, handled at the next drain
  std::vector<Lp*> lps_;
  std::vector<Event*> moving_;  // an LP's pending events on their way to its new worker
  std::vector<double> rates_ = std::vector<double>(sh_.slots.size());  // plan_migration's
  std::optional<Handoff> spare_;  // last round's empty handoff, kept for the next
  StateReader reader_;
  std::vector<std::byte> scratch_;  // a Cereal snapshot on its way into an LP's state log
  StateWriter writer_{scratch_};

  Lp* cur_lp_ = nullptr;
  const EventKey* cur_key_ = nullptr;
  ActorId cur_actor_ = 0;
  bool in_init_ = false;
  bool finished_ = false;
  bool throttled_ = false;
  bool bounded_ = false;  // any bound but end_time on which events may run (allowed())
  bool message_log_ = false;
  bool adaptive_chi_ = false;
  bool adaptive_ = false;
  bool balance_ = false;
  unsigned migrate_every_ = 0;
  bool idling_ = false;
  std::chrono::steady_clock::time_point idle_since_;
  std::uint64_t idle_ns_ = 0;
  double slowest_ = -kInf;  // slowest worker's hint
  double lead_ = kInf;      // allowed lead over it
  double lead_units_ = 1.0;
  double gvt_step_ = 0.0;  // smoothed GVT progress per gvt_interval_ events of this worker
  double lead_gvt_ = -kInf;
  std::uint64_t lead_processed_ = 0;
  std::uint64_t lead_rolled_back_ = 0;
  std::uint64_t rolled_back_ = 0;
  unsigned hint_count_ = 0;
  double published_hint_ = -kInf;   // the value last stored in slot_.lvt_hint
  std::size_t lazy_cancelled_ = 0;  // cancellations since the last purge
  struct Outbox {                   // this worker's messages to one other worker, oldest first
    std::vector<Event*> events;
    std::size_t head = 0;  // events before it have gone out
  };
  std::vector<Outbox> outbox_ = std::vector<Outbox>(sh_.slots.size());
  unsigned flush_every_ = 256;
  static constexpr std::size_t kReceiveBatch = 32;
  static constexpr unsigned kBurst = 8;  // events per look at the inbox and GVT (run())
  unsigned since_flush_ = 0;
  bool rolled_back_since_flush_ = false;

  Time end_ = 0;
  double window_ = 0;
  double lookahead_ = 0;
  double gvt_ = -kInf;
  std::int64_t memory_budget_ = 0;
  unsigned gvt_interval_ = 1024;
  unsigned spin_limit_ = 64;  // idle calls that spin before the worker yields
  unsigned since_round_ = 0;
  unsigned complete_polls_ = 0;

  std::uint64_t my_round_ = 0;
  std::uint64_t seen_round_ = 0;
  std::uint64_t sent_total_ = 0;
  std::uint64_t recv_old_ = 0;
  std::uint64_t recv_new_ = 0;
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
  std::uint64_t safe_violations_ = 0;
  std::uint64_t coasted_ = 0;
  std::unique_ptr<CauseCount[], decltype(&std::free)> causes_{
      static_cast<CauseCount*>(std::calloc(kMsgTypes, sizeof(CauseCount))), &std::free};
};

class ProfileWriter {
 public:
  ProfileWriter(const std::string& path, OutputStatus& status) {
    if (path.empty()) return;
    f_.open(path, status);
    f_.record(std::string_view(
        "round,wall_s,gvt,kind,id,worker,lvt,processed,committed,rolled_back,rollbacks\n"));
  }
  // Writes, in (round, worker, LP) order, the rows of rounds up to `upto`; keeps the rest for
  // later, since a worker's rows for a round may arrive a pass after another worker's.
  void write(std::vector<ProfileRow>& rows, std::uint64_t upto) {
    if (!f_.is_open()) {
      rows.clear();
      return;
    }
    std::sort(rows.begin(), rows.end(), [](const ProfileRow& a, const ProfileRow& b) {
      if (a.round != b.round) return a.round < b.round;
      if (a.worker != b.worker) return a.worker < b.worker;
      return a.lp < b.lp;
    });
    const auto stop =
        std::find_if(rows.begin(), rows.end(), [&](const ProfileRow& r) { return r.round > upto; });
    for (auto it = rows.begin(); it != stop; ++it) {
      const ProfileRow& r = *it;
      f_.printf("%llu,%.6f,%.17g,%s,%lld,%u,%.17g,%llu,%llu,%llu,%llu\n",
                static_cast<unsigned long long>(r.round), r.wall, r.gvt, r.lp < 0 ? "worker" : "lp",
                static_cast<long long>(r.lp < 0 ? r.worker : r.lp), r.worker, r.lvt,
                static_cast<unsigned long long>(r.delta.processed),
                static_cast<unsigned long long>(r.delta.committed),
                static_cast<unsigned long long>(r.delta.rolled_back),
                static_cast<unsigned long long>(r.delta.rollbacks));
    }
    rows.erase(rows.begin(), stop);
  }

 private:
  OutputStream f_;
};

// The commit thread (the caller's): merges the workers' committed output in key order, writes the
// profile and the progress line. It never touches an uncommitted event.
class CommitThread {
 public:
  CommitThread(Shared& sh, CommitSink& sink)
      : sh_(sh),
        sink_(sink),
        merger_(sh.slots.size()),
        profile_(sh.setup.options.profile_path, sh.setup.model.output_status()),
        latest_gvt_(sh.slots.size(), -kInf),
        progress_(sh.setup.options.progress, "optimistic", sh.setup.options.end_time) {}

  void run_until_workers_finish() {
    loop();
    progress_.finish();
  }

  // Takes every handoff and delivers what all workers have committed (everything when final).
  void collect(bool final_pass) { collect_pass(final_pass ? kInf : -kInf); }

 private:
  void loop() {
    for (;;) {
      bool all_done = true;
      for (auto& s : sh_.slots) all_done &= s.finished.load(std::memory_order_acquire);
      collect_pass(all_done ? kInf : -kInf);
      if (all_done) break;
      if (progress_.due()) {
        std::uint64_t c = 0, p = 0;
        for (auto& s : sh_.slots) {
          c += s.committed.load(std::memory_order_relaxed);
          p += s.processed.load(std::memory_order_relaxed);
        }
        progress_.maybe_print(sh_.gvt.load(std::memory_order_relaxed), c, p);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }

  void collect_pass(double final_bound) {
    for (std::size_t w = 0; w < sh_.slots.size(); ++w) {
      auto& s = sh_.slots[w];
      // Read before taking the handoffs: everything this worker committed up to here is in them.
      latest_gvt_[w] = std::max(latest_gvt_[w], s.committed_gvt.load(std::memory_order_acquire));
      latest_round_[w] =
          std::max(latest_round_[w], s.committed_round.load(std::memory_order_acquire));
      {
        std::lock_guard lock(s.handoff_mu);
        taken_.swap(s.handoffs);
      }
      for (auto& h : taken_) {
        merger_.add(w, h.records);
        rows_.insert(rows_.end(), h.rows.begin(), h.rows.end());
      }
      {
        std::lock_guard lock(s.handoff_mu);
        for (auto& h : taken_) s.spare.push_back(std::move(h));
      }
      taken_.clear();
    }
    double bound = final_bound;
    if (bound != kInf) bound = *std::min_element(latest_gvt_.begin(), latest_gvt_.end());
    if (!sh_.failed()) merger_.deliver_below(bound, sink_);  // a failed run writes no more
    profile_.write(rows_, bound == kInf
                              ? ~std::uint64_t{0}
                              : *std::min_element(latest_round_.begin(), latest_round_.end()));
    // An output failed: stop every worker now, within this GVT round.
    if (sink_.failed() && !sh_.failed()) sh_.fail("an output failed");
    if (!sh_.failed() && stop_requested(sh_.setup.options)) sh_.fail(kStoppedMessage);
  }

  Shared& sh_;
  CommitSink& sink_;
  CommitMerger merger_;
  ProfileWriter profile_;
  std::vector<double> latest_gvt_;
  std::vector<std::uint64_t> latest_round_ = std::vector<std::uint64_t>(sh_.slots.size(), 0);
  std::vector<Handoff> taken_;
  std::vector<ProfileRow> rows_;
  Progress progress_;
};

// Shared state, workers and their LPs for one run; the initial events are sent on construction.
class Cluster {
 public:
  explicit Cluster(Setup& setup) : sink(setup.model, setup.options.message_log_path), sh(setup) {
    sh.t0 = std::chrono::steady_clock::now();
    for (unsigned w = 0; w < setup.threads; ++w) workers.push_back(std::make_unique<Worker>(sh, w));
    sh.worker_of_lp = std::vector<std::atomic<unsigned>>(setup.lps);
    for (LpId l = 0; l < setup.lps; ++l) {
      // Contiguous LPs on one worker: block partitions keep neighbouring actors together.
      const unsigned w = static_cast<unsigned>(std::uint64_t{l} * setup.threads / setup.lps);
      sh.lp_store.push_back(std::make_unique<Lp>(l));
      sh.worker_of_lp[l].store(w, std::memory_order_relaxed);
      workers[w]->add_lp(sh.lp_store.back().get());
    }
    for (ActorId a = 0; a < setup.actors.size(); ++a)
      workers[sh.worker_of_lp[setup.lp_of[a]].load()]->init_actor(a);
    for (auto& w : workers) w->flush_sends();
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
    for (auto& w : workers) {
      s.anti_messages += w->anti_messages();
      s.primary_rollbacks += w->primary();
      s.secondary_rollbacks += w->secondary();
      s.gvt_violations += w->gvt_violations();
      s.events_safe += w->events_safe();
      s.safe_horizon_violations += w->safe_violations();
      s.events_coasted += w->events_coasted();
      s.idle_seconds.push_back(w->idle_seconds());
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
    s.gvt_rounds = sh.done_round.load();
    s.throttle_rounds = sh.throttle_rounds.load();
    s.lp_migrations = sh.migrations.load();
    return s;
  }

  CommitSink sink;
  Shared sh;
  std::vector<std::unique_ptr<Worker>> workers;
};

// Test drivers: a whole GVT round, and a run to the end, on the calling thread.
inline void run_gvt_round(Cluster& c) {
  c.workers[0]->maybe_start_round();
  const std::uint64_t r = c.sh.round.load();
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

}  // namespace optimistic
}  // namespace uavwarp::detail
