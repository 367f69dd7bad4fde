// A run in segments: checkpoints (RunOptions::checkpoint_every) and resuming from one
// (RunOptions::resume), in any mode.
//
// Each segment is a whole run of the chosen executor to the segment's end s: it commits every
// event below s and runs none at or above it, so at its end the actors' states are their
// committed states at s and the pending events are exactly those a sequential run would hold
// there. That is the checkpoint, taken with no executor's help beyond handing over its pending
// events; the next segment starts from it as a resumed run does. The segments' ends depend only on
// checkpoint_every, never on the mode, and no result depends on them.
#include <algorithm>
#include <chrono>
#include <cmath>

#include "commit/profile_writer.hpp"
#include "executor.hpp"
#include "uavwarp/state.hpp"

namespace uavwarp::detail {

PendingEvent to_pending(const Event& e) {
  const auto* p = e.payload_data();
  return {e.key_, e.dst_, e.type_, e.digest_, std::vector<std::byte>(p, p + e.size_)};
}

void sort_pending(std::vector<PendingEvent>& v) {
  std::sort(v.begin(), v.end(), [](const PendingEvent& a, const PendingEvent& b) {
    if (a.key != b.key) return a.key < b.key;
    return a.dst < b.dst;
  });
}

namespace {

// The counters of one more segment. Per-LP and per-worker figures add up while the LP and thread
// counts stay; a run resumed with other counts reports its own from there.
void add_counts(RunStats& t, const RunStats& p) {
  t.events_committed += p.events_committed;
  t.events_processed += p.events_processed;
  t.events_rolled_back += p.events_rolled_back;
  t.rollbacks += p.rollbacks;
  t.primary_rollbacks += p.primary_rollbacks;
  t.secondary_rollbacks += p.secondary_rollbacks;
  t.anti_messages += p.anti_messages;
  t.gvt_rounds += p.gvt_rounds;
  t.throttle_rounds += p.throttle_rounds;
  t.lp_migrations += p.lp_migrations;
  t.gvt_violations += p.gvt_violations;
  t.events_coasted += p.events_coasted;
  t.events_safe += p.events_safe;
  t.safe_horizon_violations += p.safe_horizon_violations;
  t.events_committed_early += p.events_committed_early;
  if (t.per_lp.size() != p.per_lp.size()) {
    t.per_lp = p.per_lp;
  } else {
    for (std::size_t i = 0; i < p.per_lp.size(); ++i) add_lp_stats(t.per_lp[i], p.per_lp[i]);
  }
  if (t.idle_seconds.size() != p.idle_seconds.size()) {
    t.idle_seconds = p.idle_seconds;
  } else {
    for (std::size_t i = 0; i < p.idle_seconds.size(); ++i) t.idle_seconds[i] += p.idle_seconds[i];
  }
  for (const RollbackCause& c : p.rollback_causes) add_rollback_cause(t.rollback_causes, c);
  if (t.per_rank.size() != p.per_rank.size()) {
    t.per_rank = p.per_rank;
  } else {
    for (std::size_t i = 0; i < p.per_rank.size(); ++i) {
      RankStats& a = t.per_rank[i];
      const RankStats& b = p.per_rank[i];
      a.events_committed += b.events_committed;
      a.events_processed += b.events_processed;
      a.events_rolled_back += b.events_rolled_back;
      a.rollbacks += b.rollbacks;
      a.anti_messages += b.anti_messages;
      a.messages_sent += b.messages_sent;
      a.anti_messages_sent += b.anti_messages_sent;
      a.messages_received += b.messages_received;
      a.bytes_sent += b.bytes_sent;
      a.bytes_received += b.bytes_received;
      a.idle_seconds += b.idle_seconds;
      a.wall_seconds += b.wall_seconds;
      a.peak_rss_mb = std::max(a.peak_rss_mb, b.peak_rss_mb);
    }
  }
}

void restore_actors(const Setup& setup, const Checkpoint& cp) {
  const std::string model(setup.model.name());
  if (cp.actors.size() != setup.actors.size() || cp.fingerprint.size() != 2 * setup.actors.size())
    throw CheckpointError("the checkpoint holds " + std::to_string(cp.actors.size()) +
                          " actors and model '" + model + "' builds " +
                          std::to_string(setup.actors.size()) +
                          ": it was taken of another configuration");
  StateReader r;
  for (std::size_t i = 0; i < setup.actors.size(); ++i) {
    if (setup.actors[i] == nullptr) continue;  // another process's
    const auto& s = cp.actors[i];
    if (restore_actor(*setup.actors[i], s, r) != s.state.size())
      throw CheckpointError("actor " + std::to_string(i) + "'s state in the checkpoint is " +
                            std::to_string(s.state.size()) + " bytes and model '" + model +
                            "' read " + std::to_string(r.consumed()) +
                            ": it was taken of another configuration");
  }
  for (const PendingEvent& e : cp.pending)
    if (e.dst >= setup.actors.size())
      throw CheckpointError("a pending event of the checkpoint is for actor " +
                            std::to_string(e.dst) + ", which model '" + model + "' does not build");
}

void save_actors(const Setup& setup, Checkpoint& cp,
                 std::vector<Checkpoint::ActorState>&& gathered) {
  if (!gathered.empty()) {  // across processes: gathered by the segment from every process
    cp.actors = std::move(gathered);
    return;
  }
  cp.actors.resize(setup.actors.size());
  for (std::size_t i = 0; i < setup.actors.size(); ++i) save_actor(*setup.actors[i], cp.actors[i]);
}

}  // namespace

std::size_t restore_actor(ActorBase& a, const Checkpoint::ActorState& s, StateReader& r) {
  a.send_seq_ = s.send_seq;
  a.rng_.set_counter(s.rng_counter);
  r.reset(s.state.data(), s.state.size());
  a.restore_state(r);
  return r.consumed();
}

void save_actor(const ActorBase& a, Checkpoint::ActorState& s) {
  s.send_seq = a.send_seq_;
  s.rng_counter = a.rng_.counter();
  s.state.clear();
  StateWriter w(s.state);
  a.save_state(w);
}

RunStats run_segmented(Setup& setup) {
  const RunOptions o = setup.options;
  Model& model = setup.model;
  if (!model.resumable())
    throw RunError("model '" + std::string(model.name()) +
                   "' cannot be checkpointed: it does not save its committed output's state "
                   "(Model::resumable)");
  const auto t0 = std::chrono::steady_clock::now();
  // Across processes rank 0 writes every file and every checkpoint, and holds the one a run
  // resumes from: it hands that to the others, each of which takes its own actors' part. The
  // checkpoint knows nothing of processes, so it resumes with any number of them, or in one.
  const bool root = setup.rank == 0;
  const Checkpoint* start = o.resume;
  Checkpoint received;
  if (setup.ranks > 1) {
    std::vector<std::byte> bytes;
    if (root && start != nullptr) bytes = encode_checkpoint(*start);
    setup.ic->broadcast(bytes);
    if (!root && !bytes.empty()) {
      received = decode_checkpoint(bytes);
      start = &received;
    }
  }
  if (start != nullptr) restore_actors(setup, *start);
  CommitSink sink(model, o, start != nullptr ? &start->message_log_bytes : nullptr, setup.pacer);
  ProfileWriter profile(o.mode == Mode::optimistic && root ? o.profile_path : std::string(),
                        model.output_status(), start != nullptr ? &start->profile_bytes : nullptr);
  setup.sink = &sink;
  setup.profile = &profile;

  RunStats total = start != nullptr && root ? start->stats : RunStats{};
  const double wall_before = total.wall_seconds;
  const Time end = o.end_time, every = o.checkpoint_every;
  // Across processes the segments may also end where LPs move between processes; no checkpoint
  // is taken there.
  const Time balance_every = rank_balance_period(setup);
  const auto next_multiple = [](Time t, Time every) {
    Time next = (std::floor(t / every) + 1.0) * every;
    while (!(next > t)) next += every;  // rounding must not give an empty segment
    return next;
  };
  Time t = start != nullptr ? start->time : 0.0;
  Checkpoint current;
  SegmentOut out;
  for (;;) {
    const Time checkpoint_end = every > 0 ? std::min(end, next_multiple(t, every)) : end;
    Time seg_end = checkpoint_end;
    if (balance_every > 0) seg_end = std::min(seg_end, next_multiple(t, balance_every));
    setup.options.end_time = seg_end;
    // The optimistic executor's state-saving epochs count from zero in each segment: an epoch
    // left from the last one could pass for a state saved in this one.
    for (ActorBase* a : setup.actors)
      if (a != nullptr) a->saved_epoch_ = ~std::uint64_t{0};
    setup.start = start;
    out = SegmentOut{};
    out.gather = every > 0 && seg_end == checkpoint_end && seg_end < end;
    setup.out = &out;
    const RunStats part = run_mode(setup);
    add_counts(total, part);
    const bool cut = out.cut < seg_end;
    const Time at = cut ? out.cut : seg_end;
    // (Across processes only a cut counts, which every process agreed on; one that was signalled
    // as its segment ended goes on, and the next segment's first GVT round carries its request.)
    const bool interrupted = cut || (setup.ranks == 1 && interrupt_requested(o) && at < end);
    if (!interrupted && !(at < end)) {
      if (root) {  // (across processes the others' parts of the model were absorbed already)
        Fingerprint fp(setup.actors.size());
        fp.load(out.fingerprint);
        total.fingerprint = fp.combine(sink.finish_model());
      }
      break;
    }
    const bool checkpoint = interrupted || (every > 0 && seg_end == checkpoint_end);
    if (balance_every > 0 && !interrupted) balance_ranks(setup, part, out);
    if (!root || !checkpoint) {  // what this process needs for the next segment
      if (!root && interrupted) {
        total.interrupted = true;
        total.gvt_reached = at;
        break;
      }
      current.time = at;
      current.fingerprint = std::move(out.fingerprint);
      current.pending = std::move(out.pending);
      start = &current;
      t = at;
      continue;
    }
    // A checkpoint at `at`: the files first, so that they hold at least what it records.
    Checkpoint next;
    next.time = at;
    save_actors(setup, next, std::move(out.actors));
    next.fingerprint = std::move(out.fingerprint);
    next.pending = std::move(out.pending);
    next.model_outputs = model.checkpoint_outputs();
    next.message_log_bytes = sink.checkpoint();
    next.profile_bytes = profile.checkpoint();
    sink.throw_if_failed();
    next.stats = total;
    next.stats.wall_seconds = wall_before + seconds_since(t0);
    if (o.on_checkpoint) o.on_checkpoint(next);
    if (interrupted) {
      total.interrupted = true;
      total.gvt_reached = at;
      sink.interrupt_model(at);
      Fingerprint fp(setup.actors.size());
      fp.load(next.fingerprint);
      total.fingerprint = fp.combine(0);
      break;
    }
    current = std::move(next);
    start = &current;
    t = at;
  }
  setup.options.end_time = end;
  setup.start = nullptr;
  setup.out = nullptr;
  setup.sink = nullptr;
  setup.profile = nullptr;
  finish_stats(total, setup, t0);
  total.ranks = setup.ranks;
  total.rank_lp_moves = setup.rank_moves;
  for (const RankStats& r : total.per_rank)
    total.peak_rss_mb = std::max(total.peak_rss_mb, r.peak_rss_mb);
  total.wall_seconds += wall_before;
  total.committed_events_per_second =
      total.wall_seconds > 0 ? static_cast<double>(total.events_committed) / total.wall_seconds
                             : 0.0;
  return total;
}

}  // namespace uavwarp::detail
