// The optimistic executor: Jefferson's Time Warp on T worker threads.
//
// Each worker owns a set of LPs and one pending-event heap for all of them; it always executes its
// lowest-keyed event. An LP is the rollback unit: it keeps its processed events, the records of
// what they sent, the states it saved and the output they emitted, until GVT commits them.
// Its parts are in the folders beside this file (kernel/src/README.md); the design is in
// kernel/README.md.
#include <cstring>

#include "optimistic/cluster.hpp"

namespace uavwarp::detail {

using namespace optimistic;

namespace {

// What each process sends rank 0 at the end of a run spread over processes: its share of the
// statistics, its LPs' and actors' figures (zero for the others'), the model's final share.
class Results {
 public:
  template <class T>
  void put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto* p = reinterpret_cast<const std::byte*>(&v);
    bytes_.insert(bytes_.end(), p, p + sizeof v);
  }
  void put_bytes(std::span<const std::byte> b) {
    put(static_cast<std::uint64_t>(b.size()));
    bytes_.insert(bytes_.end(), b.begin(), b.end());
  }
  std::span<const std::byte> bytes() const { return bytes_; }

 private:
  std::vector<std::byte> bytes_;
};

class ResultsReader {
 public:
  explicit ResultsReader(std::span<const std::byte> b) : b_(b) {}
  template <class T>
  T get() {
    T v;
    if (at_ + sizeof v > b_.size()) throw InternalError("internal error: short end-of-run results");
    std::memcpy(&v, b_.data() + at_, sizeof v);
    at_ += sizeof v;
    return v;
  }
  bool done() const { return at_ == b_.size(); }
  std::span<const std::byte> get_bytes() {
    const auto n = get<std::uint64_t>();
    if (at_ + n > b_.size()) throw InternalError("internal error: short end-of-run results");
    const auto s = b_.subspan(at_, n);
    at_ += n;
    return s;
  }

 private:
  std::span<const std::byte> b_;
  std::size_t at_ = 0;
};

// The other counters every process adds to the run's totals.
struct Totals {
  std::uint64_t primary_rollbacks, secondary_rollbacks, gvt_violations, events_coasted, events_safe,
      safe_horizon_violations, throttle_rounds, events_committed_early;
};

// Every process hands rank 0 its results; rank 0 combines them (the fingerprint in actor-id
// order, from the process that ran each actor), finishes the model with every process's share
// and returns the run's statistics. The other processes return their own.
//
// A segment of a run in segments does the same, finishing the model only when it is the last, and
// hands rank 0 its pending events and its actors' states as well: rank 0 builds the checkpoint.
// An interrupted run (its processes agreed on a cut) ends there: rank 0 lets the model close its
// streams (Model::interrupted) instead of finishing it.
RunStats finish_across_processes(Cluster& cluster, Setup& setup, RunStats s,
                                 std::chrono::steady_clock::time_point t0) {
  Interconnect& ic = *setup.ic;
  SegmentOut* const seg = setup.out;
  // What is still in transit is taken in, even where it is dropped: a send the receiver never
  // matches may never complete (a large message waits for it), and the collectives below would
  // wait for that process.
  cluster.drain_processes();
  const Time cut = cluster.sh.cut_published.load(std::memory_order_relaxed)
                       ? cluster.sh.cut_end.load(std::memory_order_relaxed)
                       : kInf;
  const bool cut_early = cut < setup.options.end_time;
  if (seg != nullptr && cut_early) seg->cut = cut;
  const bool last = !cut_early && (seg == nullptr || !(setup.options.end_time < setup.run_end));
  RankStats mine = cluster.remote;
  mine.events_committed = s.events_committed;
  mine.events_processed = s.events_processed;
  mine.events_rolled_back = s.events_rolled_back;
  mine.rollbacks = s.rollbacks;
  mine.anti_messages = s.anti_messages;
  for (double i : s.idle_seconds) mine.idle_seconds += i;
  mine.wall_seconds = seconds_since(t0);
  mine.peak_rss_mb = peak_rss_mb();
  Results out;
  out.put(mine);
  out.put(Totals{s.primary_rollbacks, s.secondary_rollbacks, s.gvt_violations, s.events_coasted,
                 s.events_safe, s.safe_horizon_violations, s.throttle_rounds,
                 s.events_committed_early});
  for (const LpStats& l : s.per_lp) out.put(l);
  const auto words = cluster.sh.fp.words();
  out.put_bytes(std::as_bytes(words));
  out.put(static_cast<std::uint64_t>(s.rollback_causes.size()));
  for (const RollbackCause& c : s.rollback_causes) {
    out.put_bytes(std::as_bytes(std::span(c.type)));
    out.put(c.primary);
    out.put(c.secondary);
  }
  out.put_bytes(last ? setup.model.final_share() : std::vector<std::byte>());
  std::vector<PendingEvent> pending;
  if (seg != nullptr) pending = cluster.take_pending();
  const bool gather = seg != nullptr && (seg->gather || cut_early);
  if (gather) {
    out.put(static_cast<std::uint64_t>(pending.size()));
    for (const PendingEvent& p : pending) {
      out.put(p.key);
      out.put(p.dst);
      out.put(p.type);
      out.put(p.digest);
      out.put_bytes(p.payload);
    }
    Checkpoint::ActorState st;
    for (ActorId a = 0; a < setup.actors.size(); ++a) {
      if (setup.actors[a] == nullptr) continue;  // another process's
      save_actor(*setup.actors[a], st);
      out.put(a);
      out.put(st.send_seq);
      out.put(st.rng_counter);
      out.put_bytes(st.state);
    }
  }
  const std::vector<std::vector<std::byte>> all = ic.gather(out.bytes());
  if (setup.rank != 0) {
    if (seg != nullptr) {  // what this process needs for the next segment: its own part
      seg->fingerprint.assign(words.begin(), words.end());
      seg->pending = std::move(pending);
    }
    finish_stats(s, setup, t0);
    return s;
  }

  RunStats t = s;
  t.per_rank.clear();
  t.events_committed = t.events_processed = t.events_rolled_back = t.rollbacks = t.anti_messages =
      t.primary_rollbacks = t.secondary_rollbacks = t.gvt_violations = t.events_coasted =
          t.events_safe = t.safe_horizon_violations = t.throttle_rounds = t.events_committed_early =
              0;
  for (LpStats& l : t.per_lp) l = {};
  t.rollback_causes.clear();
  std::vector<std::span<const std::byte>> fps, shares;
  for (const auto& blob : all) {
    ResultsReader in(blob);
    const auto r = in.get<RankStats>();
    t.per_rank.push_back(r);
    t.events_committed += r.events_committed;
    t.events_processed += r.events_processed;
    t.events_rolled_back += r.events_rolled_back;
    t.rollbacks += r.rollbacks;
    t.anti_messages += r.anti_messages;
    const auto x = in.get<Totals>();
    t.primary_rollbacks += x.primary_rollbacks;
    t.secondary_rollbacks += x.secondary_rollbacks;
    t.gvt_violations += x.gvt_violations;
    t.events_coasted += x.events_coasted;
    t.events_safe += x.events_safe;
    t.safe_horizon_violations += x.safe_horizon_violations;
    t.throttle_rounds += x.throttle_rounds;
    t.events_committed_early += x.events_committed_early;
    for (LpStats& l : t.per_lp) add_lp_stats(l, in.get<LpStats>());
    fps.push_back(in.get_bytes());
    const auto causes = in.get<std::uint64_t>();
    for (std::uint64_t i = 0; i < causes; ++i) {
      const auto name = in.get_bytes();
      RollbackCause c{std::string(reinterpret_cast<const char*>(name.data()), name.size()),
                      in.get<std::uint64_t>(), 0};
      c.secondary = in.get<std::uint64_t>();
      add_rollback_cause(t.rollback_causes, std::move(c));
    }
    shares.push_back(in.get_bytes());
    if (!gather) continue;
    const auto n = in.get<std::uint64_t>();
    for (std::uint64_t i = 0; i < n; ++i) {
      PendingEvent p;
      p.key = in.get<EventKey>();
      p.dst = in.get<ActorId>();
      p.type = in.get<MsgType>();
      p.digest = in.get<std::uint64_t>();
      const auto b = in.get_bytes();
      p.payload.assign(b.begin(), b.end());
      seg->pending.push_back(std::move(p));
    }
    seg->actors.resize(setup.actors.size());
    while (!in.done()) {
      const auto a = in.get<ActorId>();
      if (a >= seg->actors.size()) throw InternalError("internal error: a checkpoint's actor id");
      Checkpoint::ActorState& st = seg->actors[a];
      st.send_seq = in.get<std::uint64_t>();
      st.rng_counter = in.get<std::uint64_t>();
      const auto b = in.get_bytes();
      st.state.assign(b.begin(), b.end());
    }
  }
  Fingerprint fp(setup.lp_of.size());
  for (std::size_t a = 0; a < setup.lp_of.size(); ++a) {
    const auto& words_of = fps[setup.rank_of_lp(setup.lp_of[a])];
    std::uint64_t w[2];
    std::memcpy(w, words_of.data() + a * sizeof w, sizeof w);
    fp.set(a, w[0], w[1]);
  }
  if (last)
    for (const auto& share : shares) setup.model.absorb_share(share);
  if (seg != nullptr) {  // the run in segments finishes the model after the last
    const auto w = fp.words();
    seg->fingerprint.assign(w.begin(), w.end());
    seg->gathered = gather;
    if (!gather) seg->pending = std::move(pending);
    sort_pending(seg->pending);
  } else if (cut_early) {
    t.interrupted = true;
    t.gvt_reached = cut;
    cluster.sink.interrupt_model(cut);
    t.fingerprint = fp.combine(0);
  } else {
    t.fingerprint = fp.combine(cluster.sink.finish_model());
  }
  finish_stats(t, setup, t0);
  t.peak_rss_mb = 0;
  for (const RankStats& r : t.per_rank) t.peak_rss_mb = std::max(t.peak_rss_mb, r.peak_rss_mb);
  return t;
}

}  // namespace

RunStats run_optimistic(Setup& setup) {
  const auto t0 = std::chrono::steady_clock::now();
  Cluster cluster(setup);
  {
    std::vector<std::jthread> threads;
    for (auto& w : cluster.workers) threads.emplace_back([w = w.get()] { w->run(); });
    CommitThread(cluster.sh, cluster.sink).run_until_workers_finish();
  }
  if (cluster.sh.internal_error) throw InternalError(*cluster.sh.failure);
  cluster.sink.throw_if_failed();  // the commit thread stopped the run on it
  if (cluster.sh.failure) throw RunError(*cluster.sh.failure);
  RunStats s = cluster.stats();
  if (setup.ranks > 1) return finish_across_processes(cluster, setup, std::move(s), t0);
  if (SegmentOut* out = setup.out) {  // a run in segments: the model is finished by it
    const auto w = cluster.sh.fp.words();
    out->fingerprint.assign(w.begin(), w.end());
    out->pending = cluster.take_pending();
    const Time cut = cluster.sh.cut_end.load(std::memory_order_relaxed);
    if (cluster.sh.cut_published.load(std::memory_order_relaxed) && cut < setup.options.end_time)
      out->cut = cut;
    finish_stats(s, setup, t0);
    return s;
  }
  if (cluster.sh.interrupted_at < setup.options.end_time) {
    s.interrupted = true;
    s.gvt_reached = cluster.sh.interrupted_at;
    cluster.sink.interrupt_model(s.gvt_reached);
    s.fingerprint = cluster.sh.fp.combine(0);
  } else {
    s.fingerprint = cluster.sh.fp.combine(cluster.sink.finish_model());
  }
  finish_stats(s, setup, t0);
  return s;
}

}  // namespace uavwarp::detail
