// The sequential executor: one thread, one pending set, no state saving. The reference for every
// result and the baseline for every speedup.
#include <optional>

#include "event_pool.hpp"
#include "executor.hpp"
#include "pending_set.hpp"
#include "time_limits.hpp"
#include "uavwarp/context.hpp"

namespace uavwarp::detail {
namespace {

class SequentialEngine final : public Engine {
 public:
  SequentialEngine(Setup& s, CommitSink& sink)
      : setup_(s), sink_(sink), pending_(s.model.lookahead()) {}

  Event* allocate(std::size_t payload) override { return pool_.allocate(payload); }
  void send(Event* e, Time) override { pending_.push(e); }
  void emit(ChannelId ch, std::span<const std::byte> bytes) override {
    // Nothing rolls back here: an emitted record is committed at once.
    sink_.deliver({*current_, current_actor_, ch, bytes});
  }
  void fail(std::string message) override {
    if (!error_) error_ = std::move(message);
  }

  RunStats run() {
    const auto t0 = std::chrono::steady_clock::now();
    const auto actors = setup_.actors;
    Context ctx(*this, static_cast<ActorId>(actors.size()));
    pending_.reserve(actors.size() * 2);
    Fingerprint fp(actors.size());
    if (const Checkpoint* start = setup_.start) {
      for (const PendingEvent& p : start->pending)
        pending_.push(make_event(p, [&](std::size_t n) { return pool_.allocate(n); }));
      fp.load(start->fingerprint);
    } else {
      for (ActorBase* a : actors) {
        const EventKey init_key{0.0, 0, a->id(), 0};
        current_ = &init_key;
        current_actor_ = a->id();
        ctx.bind(*a, init_key);
        a->init(ctx);
      }
    }
    std::vector<LpStats> per_lp(setup_.lps);
    const Time end = setup_.options.end_time;
    Pacer* const pacer = setup_.pacer;
    Progress progress(setup_.options.progress, "sequential", setup_.run_end, pacer,
                      &setup_.options.on_live);
    std::uint64_t n = 0;
    bool interrupted = false;
    Time last = -kInf;
    // External inputs (external.hpp) may be taken at any point: each is later than the clock
    // when it was posted, and every event run so far waited for the clock.
    ExternalInputs* const inputs = setup_.inputs;
    const bool live = inputs != nullptr && !inputs->replay() && pacer != nullptr;
    std::uint64_t taken = 0;
    while (!error_ && !sink_.failed()) {
      if (inputs != nullptr && inputs->waiting()) [[unlikely]]
        inputs->take(kInf, [&](PendingEvent&& p) {
          taken += p.key.time < end ? 1 : 0;
          pending_.push(make_event(p, [&](std::size_t b) { return pool_.allocate(b); }));
        });
      if (pending_.empty() || !(pending_.top_time() < end)) {
        // Nothing left below the end, but a live input may still come: wait for it.
        if (!live || interrupted || !(inputs->next() < end)) break;
        pacer->wait_until(pacer->now() + inputs->delay());
        if (stop_requested(setup_.options)) error_ = kStoppedMessage;
        interrupted = interrupted || interrupt_requested(setup_.options);
        continue;
      }
      // Paced: a new time runs once the clock reaches it, everything below it committed.
      // A stop or an interrupt ends the wait (Pacer), and is seen here rather than up to 1024
      // events later.
      if (pacer != nullptr && pending_.top_time() > last && !interrupted) [[unlikely]] {
        const Time t = pending_.top_time();
        pacer->observe(t);
        pacer->wait_until(t);
        if (stop_requested(setup_.options)) error_ = kStoppedMessage;
        if (interrupt_requested(setup_.options)) interrupted = true;
        if (error_ || interrupted) continue;
        if (progress.due()) progress.maybe_print(t, n, n);
        if (inputs != nullptr && inputs->waiting()) continue;  // one may come before t
      }
      // Interrupted: finish the events of the time in progress, so that everything below the
      // next time is committed and nothing at or above it.
      if (interrupted && pending_.top_time() != last) break;
      Event* e = pending_.pop();
      ActorBase& a = *actors[e->dst_];
      current_ = &e->key_;
      current_actor_ = e->dst_;
      ctx.bind(a, e->key_);
      a.on_event(ctx, *e);
      if (!pending_.empty()) prefetch_actor(*pending_.top_event(), actors);
      if (setup_.message_log) {
        const MessageLogRecord rec{e->digest_, e->dst_, e->type_};
        sink_.deliver({e->key_,
                       e->dst_,
                       kMessageLogChannel,
                       {reinterpret_cast<const std::byte*>(&rec), sizeof rec}});
      }
      fp.commit(*e);
      ++per_lp[setup_.lp_of[e->dst_]].committed;
      const Time t = e->key_.time;
      last = t;
      pool_.release(e);
      if ((++n & 0x3FF) == 0) {
        if (stop_requested(setup_.options)) error_ = kStoppedMessage;
        interrupted = interrupted || interrupt_requested(setup_.options);
        if ((n & 0xFFFF) == 0 && progress.due()) progress.maybe_print(t, n, n);
      }
    }
    progress.finish();
    if (error_) throw RunError(*error_);
    sink_.throw_if_failed();
    RunStats s;
    s.events_committed = s.events_processed = n;
    s.external_inputs = taken;
    for (auto& lp : per_lp) lp.processed = lp.committed;
    s.per_lp = std::move(per_lp);
    s.interrupted = interrupted && !pending_.empty() && pending_.top_time() < end;
    if (SegmentOut* out = setup_.out) {  // a run in segments: the model is finished by it
      const auto w = fp.words();
      out->fingerprint.assign(w.begin(), w.end());
      if (s.interrupted) out->cut = pending_.top_time();
      while (!pending_.empty()) {
        Event* e = pending_.pop();
        out->pending.push_back(to_pending(*e));
        pool_.release(e);
      }
      sort_pending(out->pending);
      finish_stats(s, setup_, t0);
      return s;
    }
    if (s.interrupted) {
      s.gvt_reached = pending_.top_time();
      sink_.interrupt_model(s.gvt_reached);
      s.fingerprint = fp.combine(0);
    } else {
      s.fingerprint = fp.combine(sink_.finish_model());
    }
    finish_stats(s, setup_, t0);
    return s;
  }

  ~SequentialEngine() {
    while (!pending_.empty()) pool_.release(pending_.pop());
  }

 private:
  Setup& setup_;
  CommitSink& sink_;
  EventPool pool_;
  PendingSet pending_;
  const EventKey* current_ = nullptr;
  ActorId current_actor_ = 0;
  std::optional<std::string> error_;
};

}  // namespace

RunStats run_sequential(Setup& setup) {
  std::optional<CommitSink> own;
  CommitSink& sink = setup.sink != nullptr
                         ? *setup.sink
                         : own.emplace(setup.model, setup.options, nullptr, setup.pacer);
  SequentialEngine engine(setup, sink);
  return engine.run();
}

}  // namespace uavwarp::detail
