// The lock-step executor: the paper's Simulation Control Manager as a conservative baseline.
//
// Virtual time advances in windows one lookahead wide. Inside a window no event can affect
// another LP's window (every send is at least one lookahead away), so the workers run their LPs'
// events in parallel, then meet at a barrier, exchange the messages they sent each other, and
// start the next window at the earliest pending time. Nothing is ever rolled back.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <thread>

#include "commit/commit_merge.hpp"
#include "event_pool.hpp"
#include "executor.hpp"
#include "pending_set.hpp"
#include "spin_barrier.hpp"
#include "time_limits.hpp"
#include "uavwarp/context.hpp"

namespace uavwarp::detail {
namespace {

struct LockstepShared;

class LockstepWorker final : public Engine {
 public:
  LockstepWorker(LockstepShared& sh, unsigned id);

  Event* allocate(std::size_t payload) override { return pool_.allocate(payload); }
  void send(Event* e, Time delay) override;
  void emit(ChannelId ch, std::span<const std::byte> bytes) override {
    const RecordHeader h{*cur_key_, cur_actor_, ch, 0, static_cast<std::uint32_t>(bytes.size())};
    records_.order.push_back(records_.data.size());
    append_record(records_.data, h, bytes.data());
  }
  void fail(std::string message) override {
    if (!error_ || *cur_key_ < error_->first)
      error_ = std::make_pair(*cur_key_, std::move(message));
  }

  void init_actor(ActorId a);
  // Resuming: one pending event of the checkpoint, for an LP of this worker.
  void inject(const PendingEvent& p) {
    heap_.push(make_event(p, [&](std::size_t n) { return pool_.allocate(n); }));
  }
  // A run in segments: hands over the pending events (every send is in the heaps by now).
  void collect(std::vector<PendingEvent>& out) {
    while (!heap_.empty()) {
      Event* e = heap_.pop();
      out.push_back(to_pending(*e));
      pool_.release(e);
    }
  }
  void run();
  void release_all();
  // Moves what the other workers sent this worker into its pending set.
  void take_inbound();

  // Read by others only between the two barriers of a window.
  std::vector<std::vector<Event*>> outbox;  // per destination worker
  std::vector<Event*> external_in;          // inputs for this worker's LPs, from worker 0
  RecordBatch records_;
  std::optional<std::pair<EventKey, std::string>> error_;
  double next_time = kInf;
  std::uint64_t committed = 0;

 private:
  void process_window(Time window_end);
  // Worker 0, with every worker past the clock's wait for the window at `m`: the window's
  // start (an input may lie below m) and its inputs, into each worker's external_in.
  Time take_external(Time m);

  LockstepShared& sh_;
  unsigned id_;
  Context ctx_;
  EventPool pool_;
  PendingSet heap_;
  const EventKey* cur_key_ = nullptr;
  ActorId cur_actor_ = 0;
  Time lookahead_;  // the model's, read once: send() is the hot path
};

struct LockstepShared {
  LockstepShared(Setup& s, CommitSink& k)
      : setup(s),
        sink(k),
        fp(s.actors.size()),
        barrier(s.threads, s.options.tuning.barrier_spin),
        per_lp(s.lps) {}
  Setup& setup;
  CommitSink& sink;
  Fingerprint fp;
  EventPool::Depot depot;  // declared before workers: it outlives their pools
  // Boost.Fiber's barrier, tried first, parks the thread's fiber scheduler and costs a scheduler
  // time slice per window when the cores are shared (bench/bench_concurrency: see
  // docs/decisions.md); std::barrier, used next, sleeps on a futex after a few spins.
  SpinBarrier barrier;
  std::vector<std::unique_ptr<LockstepWorker>> workers;
  std::vector<const RecordBatch*> batches;  // the workers' records_, for the merge
  std::vector<std::size_t> merge_next;      // the merge's cursors (worker 0, between barriers)
  std::vector<unsigned> worker_of_lp;
  std::vector<LpStats> per_lp;  // entry l written only by the worker owning LP l
  std::atomic<bool> failed{false};
  std::optional<std::string> failure;  // written by worker 0 between barriers
  std::uint64_t windows = 0;
  Time interrupted_at = kInf;  // the end of the window after which an interrupt stopped the run
  // External inputs (Setup::inputs): the earliest time one not taken may have, and the window's
  // start, both written by worker 0 between barriers; inputs taken below the end.
  ExternalInputs* inputs = nullptr;
  Time input_next = kInf;
  Time window_start = kInf;
  std::uint64_t inputs_taken = 0;
};

LockstepWorker::LockstepWorker(LockstepShared& sh, unsigned id)
    : outbox(sh.setup.threads),
      sh_(sh),
      id_(id),
      ctx_(*this, static_cast<ActorId>(sh.setup.actors.size())),
      pool_(&sh.depot),
      heap_(sh.setup.model.lookahead()),
      lookahead_(sh.setup.model.lookahead()) {}

void LockstepWorker::send(Event* e, Time delay) {
  const Time la = lookahead_;
  if (delay < la) [[unlikely]] {
    const std::string msg = lookahead_violation("lock-step", sh_.setup.model, cur_actor_, *e, delay,
                                                la, cur_key_->time);
    pool_.release(e);
    fail(msg);
    return;
  }
  outbox[sh_.worker_of_lp[sh_.setup.lp_of[e->dst_]]].push_back(e);
}

void LockstepWorker::init_actor(ActorId a) {
  const EventKey init_key{0.0, 0, a, 0};
  cur_key_ = &init_key;
  cur_actor_ = a;
  ctx_.bind(*sh_.setup.actors[a], init_key);
  sh_.setup.actors[a]->init(ctx_);
}

void LockstepWorker::process_window(Time window_end) {
  const auto actors = sh_.setup.actors;
  const bool log = sh_.setup.message_log;
  // The window's events, and nothing pushed meanwhile (every send waits in an outbox), so they
  // come out of the near tier in order without a refill in between.
  heap_.take_below(window_end);
  while (!heap_.near_empty() && heap_.near_top_time() < window_end) {
    Event* e = heap_.pop_near();
    cur_key_ = &e->key_;
    cur_actor_ = e->dst_;
    ctx_.bind(*actors[e->dst_], e->key_);
    actors[e->dst_]->on_event(ctx_, *e);
    if (!heap_.near_empty()) prefetch_actor(*heap_.near_top_event(), actors);
    if (log) {
      const MessageLogRecord rec{e->digest_, e->dst_, e->type_};
      emit(kMessageLogChannel, {reinterpret_cast<const std::byte*>(&rec), sizeof rec});
    }
    sh_.fp.commit(*e);
    ++sh_.per_lp[sh_.setup.lp_of[e->dst_]].committed;
    ++committed;
    pool_.release(e);
  }
}

void LockstepWorker::run() {
  const Time end = sh_.setup.options.end_time;
  const Time la = sh_.setup.model.lookahead();
  Pacer* const pacer = sh_.setup.pacer;
  Progress progress(id_ == 0 && sh_.setup.options.progress, "lockstep", sh_.setup.run_end, pacer,
                    id_ == 0 ? &sh_.setup.options.on_live : nullptr);
  Time window_start = -kInf;  // the first window starts at the earliest initial event
  for (;;) {
    // Phase 1: agree on the window. Everyone reads the mins published before the last barrier.
    double m = kInf;
    for (auto& w : sh_.workers) m = std::min(m, w->next_time);
    if (sh_.inputs != nullptr) m = std::min(m, sh_.input_next);
    if (sh_.failed.load(std::memory_order_relaxed) || !(m < end)) break;
    window_start = m;
    // Paced: every worker waits for the clock to reach the window (the same m for all), so the
    // barrier below is not where they wait. Worker 0 has delivered everything below it.
    if (pacer != nullptr) {
      if (id_ == 0) pacer->observe(window_start);
      pacer->wait_until(window_start);
    }
    sh_.barrier.arrive_and_wait();  // everyone has read next_time
    if (sh_.inputs != nullptr) [[unlikely]] {
      if (id_ == 0) sh_.window_start = take_external(m);
      sh_.barrier.arrive_and_wait();  // the window's start and inputs are set
      window_start = sh_.window_start;
      for (Event* e : external_in) heap_.push(e);
      external_in.clear();
    }
    const Time window_end = std::min(end, window_start + la);
    process_window(window_end);
    sh_.barrier.arrive_and_wait();  // every send of this window is in an outbox
    take_inbound();
    if (id_ == 0) {
      // Commit order: merge every worker's window output by key; report the earliest error.
      const std::pair<EventKey, std::string>* first_error = nullptr;
      for (auto& w : sh_.workers)
        if (w->error_ && (!first_error || w->error_->first < first_error->first))
          first_error = &*w->error_;
      if (first_error) {
        sh_.failure = first_error->second;
        sh_.failed.store(true, std::memory_order_relaxed);
      } else {
        // Each worker's records are in key order already (it ran its events in order): merged
        // in place, no copy.
        deliver_merged(sh_.batches, sh_.merge_next, sh_.sink);
        for (auto& w : sh_.workers) w->records_.clear();
        if (sh_.sink.failed()) sh_.failed.store(true, std::memory_order_relaxed);
      }
      if (!sh_.failed.load(std::memory_order_relaxed) && stop_requested(sh_.setup.options)) {
        sh_.failure = kStoppedMessage;
        sh_.failed.store(true, std::memory_order_relaxed);
      }
      // Interrupted: this window's output is delivered, everything below its end committed.
      if (!sh_.failed.load(std::memory_order_relaxed) && interrupt_requested(sh_.setup.options) &&
          window_end < end) {
        sh_.interrupted_at = window_end;
        sh_.failed.store(true, std::memory_order_relaxed);
      }
      ++sh_.windows;
      if (sh_.inputs != nullptr) sh_.input_next = sh_.inputs->next();
      if (progress.due()) {
        std::uint64_t c = 0;
        for (auto& w : sh_.workers) c += w->committed;
        progress.maybe_print(window_end, c, c);
      }
    }
    sh_.barrier.arrive_and_wait();  // outboxes drained, next_time published, output delivered
  }
  progress.finish();
}

Time LockstepWorker::take_external(Time m) {
  // The clock has reached m, so any input posted from now on lies at m + delay or later, past the
  // window (delay >= lookahead): every input of the window has been posted. One posted during the
  // wait may lie below m, and then starts the window.
  const Time start = std::min(m, sh_.inputs->next());
  const Time window_end = std::min(sh_.setup.options.end_time, start + lookahead_);
  sh_.inputs->take(window_end, [&](PendingEvent&& p) {
    ++sh_.inputs_taken;
    Event* e = make_event(p, [&](std::size_t n) { return pool_.allocate(n); });
    sh_.workers[sh_.worker_of_lp[sh_.setup.lp_of[e->dst_]]]->external_in.push_back(e);
  });
  return start;
}

void LockstepWorker::take_inbound() {
  for (auto& w : sh_.workers) {
    for (Event* e : w->outbox[id_]) heap_.push(e);
    w->outbox[id_].clear();
  }
  next_time = heap_.min_time();
}

void LockstepWorker::release_all() {
  while (!heap_.empty()) pool_.release(heap_.pop());
  for (auto& box : outbox) {
    for (Event* e : box) pool_.release(e);
    box.clear();
  }
  for (Event* e : external_in) pool_.release(e);
  external_in.clear();
}

}  // namespace

RunStats run_lockstep(Setup& setup) {
  const Time la = setup.model.lookahead();
  if (!(la > 0.0))
    throw RunError("lock-step mode needs a lookahead > 0, and model '" +
                   std::string(setup.model.name()) + "' declares " + std::to_string(la) +
                   " (use --mode optimistic or sequential)");
  const auto t0 = std::chrono::steady_clock::now();
  std::optional<CommitSink> own;
  CommitSink& sink = setup.sink != nullptr
                         ? *setup.sink
                         : own.emplace(setup.model, setup.options, nullptr, setup.pacer);
  LockstepShared sh(setup, sink);
  sh.inputs = setup.inputs;
  for (unsigned w = 0; w < setup.threads; ++w) {
    sh.workers.push_back(std::make_unique<LockstepWorker>(sh, w));
    sh.batches.push_back(&sh.workers.back()->records_);
  }
  sh.worker_of_lp.resize(setup.lps);
  for (LpId l = 0; l < setup.lps; ++l)
    sh.worker_of_lp[l] = static_cast<unsigned>(std::uint64_t{l} * setup.threads / setup.lps);
  if (const Checkpoint* start = setup.start) {
    for (const PendingEvent& p : start->pending)
      sh.workers[sh.worker_of_lp[setup.lp_of[p.dst]]]->inject(p);
    sh.fp.load(start->fingerprint);
  } else {
    for (ActorId a = 0; a < setup.actors.size(); ++a)
      sh.workers[sh.worker_of_lp[setup.lp_of[a]]]->init_actor(a);
  }
  for (auto& w : sh.workers) w->take_inbound();  // initial sends may cross workers
  if (sh.inputs != nullptr) sh.input_next = sh.inputs->next();
  for (auto& w : sh.workers)
    if (w->error_) throw RunError(w->error_->second);
  {
    std::vector<std::jthread> threads;
    for (auto& w : sh.workers) threads.emplace_back([wp = w.get()] { wp->run(); });
  }
  SegmentOut* out = setup.out;
  if (out != nullptr && !sh.failure)
    for (auto& w : sh.workers) w->collect(out->pending);
  for (auto& w : sh.workers) w->release_all();
  if (sh.failure) throw RunError(*sh.failure);
  sink.throw_if_failed();
  const bool interrupted = sh.interrupted_at < setup.options.end_time;

  RunStats s;
  for (auto& w : sh.workers) s.events_committed += w->committed;
  s.events_processed = s.events_committed;
  s.per_lp = sh.per_lp;
  for (auto& l : s.per_lp) l.processed = l.committed;
  s.gvt_rounds = sh.windows;
  s.external_inputs = sh.inputs_taken;
  if (out != nullptr) {  // a run in segments: the model is finished by it
    const auto w = sh.fp.words();
    out->fingerprint.assign(w.begin(), w.end());
    if (interrupted) out->cut = sh.interrupted_at;
    sort_pending(out->pending);
    s.interrupted = interrupted;
    finish_stats(s, setup, t0);
    return s;
  }
  if (interrupted) {
    s.interrupted = true;
    s.gvt_reached = sh.interrupted_at;
    sink.interrupt_model(s.gvt_reached);
    s.fingerprint = sh.fp.combine(0);
  } else {
    s.fingerprint = sh.fp.combine(sink.finish_model());
  }
  finish_stats(s, setup, t0);
  return s;
}

}  // namespace uavwarp::detail
