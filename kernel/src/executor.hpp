// What every executor shares: the resolved run setup, the fingerprint, committed-output delivery,
// progress reporting. Internal to the kernel.
#pragma once

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "pacer.hpp"
#include "time_limits.hpp"
#include "uavwarp/checkpoint.hpp"
#include "uavwarp/digest.hpp"
#include "uavwarp/external.hpp"
#include "uavwarp/model.hpp"
#include "uavwarp/output.hpp"
#include "uavwarp/run.hpp"
#include "uavwarp/state.hpp"

namespace uavwarp::detail {

// The reserved channel that carries the committed message log through the output path.
inline constexpr ChannelId kMessageLogChannel = 0xFFFF;
// No padding: the record's bytes travel through the commit merge as they are.
struct MessageLogRecord {
  std::uint64_t digest;  // the event's payload digest (check_determinism compares it)
  ActorId dst;
  MsgType type;
  std::uint16_t unused = 0;
};
static_assert(sizeof(MessageLogRecord) == 16);

class CommitSink;
class ProfileWriter;

// What a segment of a run in segments (run_segmented) leaves for the next one, or for the
// checkpoint between them: every actor's fingerprint words and the pending events, in key order.
struct SegmentOut {
  std::vector<std::uint64_t> fingerprint;
  std::vector<PendingEvent> pending;
  // An interrupt ended the segment early at this clean cut (everything below it committed, nothing
  // at or above it run); kInf: it ran to its end.
  Time cut = kInf;
  // Across processes, at rank 0: every actor's state, gathered from the process that runs it
  // (empty in a run of one process, whose actors are all at hand).
  std::vector<Checkpoint::ActorState> actors;
  // Across processes: whether rank 0 is to gather every process's pending events and actors'
  // states (a checkpoint), and whether it did (an interrupt's cut gathers too). Otherwise each
  // process keeps its own pending events, and rank 0 has every fingerprint word.
  bool gather = true;
  bool gathered = false;
};

struct Setup {
  Model& model;
  RunOptions options;
  std::span<ActorBase* const> actors;
  unsigned threads = 1;
  unsigned lps = 1;
  std::vector<LpId> lp_of;  // actor -> LP
  bool message_log = false;
  // Across processes: this one's rank of `ranks`, each running `threads` workers. The LPs go in
  // contiguous blocks, process by process (rank_first[r] is rank r's first LP), and within a
  // process in blocks to its workers. The blocks start even (LP l on global worker
  // l * ranks * threads / lps) and move at segment ends when LPs move between processes
  // (RunOptions::rank_balance_every, rank_balance.cpp).
  Interconnect* ic = nullptr;
  unsigned rank = 0;
  unsigned ranks = 1;
  std::vector<LpId> rank_first{};     // ranks + 1 bounds
  std::vector<unsigned> lp_worker{};  // LP -> global worker (rank * threads + worker)
  void even_blocks();                 // the blocks at the start
  void set_blocks(std::vector<LpId> first);
  unsigned global_worker_of_lp(LpId l) const { return lp_worker[l]; }
  unsigned rank_of_lp(LpId l) const { return lp_worker[l] / threads; }
  bool local(ActorId a) const { return rank_of_lp(lp_of[a]) == rank; }
  // LPs moved from one process to another at segment ends, over the run; segment ends so far.
  std::uint64_t rank_moves = 0;
  std::uint64_t segments_ended = 0;
  std::vector<LpId> proposed{};  // the bounds the last segment's speeds asked for (rank 0)
  // Threads that may share this machine and spin while they wait: every rank's workers
  // (mpirun -np R on one host) and, with kernel.mpi_progress = "thread", each rank's progress
  // thread. The spin policy (spin_policy.hpp) compares it with the cores.
  unsigned spinning_threads() const {
    const bool progress = ranks > 1 && options.mpi_progress == MpiProgress::thread;
    return ranks * (threads + (progress ? 1u : 0u));
  }
  // The whole run's end (options.end_time is the segment's in a run in segments).
  Time run_end = 0;
  // A run in segments: the executor starts from `start` (its pending events and fingerprint
  // words; the actors are restored already) instead of init(), delivers through `sink` and
  // `profile`, which outlive it, never finishes the model, and fills `out`. Null: a whole run.
  const Checkpoint* start = nullptr;
  SegmentOut* out = nullptr;
  CommitSink* sink = nullptr;
  ProfileWriter* profile = nullptr;
  // RunOptions::realtime > 0: the clock every executor paces by, for the whole run (segments
  // included). Null: as fast as possible.
  Pacer* pacer = nullptr;
  // RunOptions::inputs: taken by the sequential loop at each new time, by lock-step worker 0 at
  // each window, by optimistic worker 0 at each of its GVT cuts (external.hpp). Null: none.
  ExternalInputs* inputs = nullptr;
  // Optimistic mode: the workers hand the commit thread a profile row per LP and round, for the
  // --profile file or the live view's rollbacks per LP (RunOptions::on_live).
  bool profile_rows = false;
};

// A pending event put back into a pending set, from a pool's allocate(payload bytes).
template <class Allocate>
Event* make_event(const PendingEvent& p, Allocate&& allocate) {
  Event* e = allocate(p.payload.size());
  e->key_ = p.key;
  e->dst_ = p.dst;
  e->type_ = p.type;
  e->digest_ = p.digest;
  e->size_ = static_cast<std::uint32_t>(p.payload.size());
  e->flags_ = 0;
  e->round_ = 0;
  if (!p.payload.empty()) std::memcpy(e->payload_data(), p.payload.data(), p.payload.size());
  return e;
}
PendingEvent to_pending(const Event& e);
// An actor's part of a checkpoint: its send and random-stream counters and its saved state.
void save_actor(const ActorBase& a, Checkpoint::ActorState& s);
// And back: the counters and the state restored through r; returns the bytes the state read.
std::size_t restore_actor(ActorBase& a, const Checkpoint::ActorState& s, StateReader& r);
// An actor's kernel fields at the start of a run (id, LP, fresh random stream and send counter,
// no saved epoch): prepare() for every actor, a move between processes for one built anew.
void bind_actor(const Setup& s, ActorBase& a, ActorId id);
// A checkpoint's body as bytes and back (checkpoint.cpp): how rank 0 hands the checkpoint a run
// resumes from to the other processes.
std::vector<std::byte> encode_checkpoint(const Checkpoint& cp);
Checkpoint decode_checkpoint(std::span<const std::byte> bytes);
// Key order, then destination: the same list in every mode.
void sort_pending(std::vector<PendingEvent>& v);

Setup prepare(Model& model, const RunOptions& options);

// RunOptions::stop, set.
inline bool stop_requested(const RunOptions& o) noexcept {
  return o.stop != nullptr && o.stop->load(std::memory_order_relaxed);
}
inline bool interrupt_requested(const RunOptions& o) noexcept {
  return o.interrupt != nullptr && o.interrupt->load(std::memory_order_relaxed);
}
inline constexpr const char* kStoppedMessage = "the run was stopped before its end time";

// Per-actor digests of the committed event sequence. Each actor's entry is written only by the
// thread that owns the actor, in the actor's committed order.
class Fingerprint {
 public:
  explicit Fingerprint(std::size_t actors) : per_actor_(actors) {}
  void commit(const Event& e) noexcept {
    PerActor& p = per_actor_[e.dst_];
    std::uint64_t h = p.digest;
    h = mix64(h ^ std::bit_cast<std::uint64_t>(e.key_.time));
    h = mix64(h ^ (static_cast<std::uint64_t>(e.type_) << 32 | e.key_.src));
    h = mix64(h ^ e.digest_);
    p.digest = h;
    ++p.count;
  }
  // Across processes: each actor's entry as raw words (digest, count), and one taken back.
  std::span<const std::uint64_t> words() const noexcept {
    return {reinterpret_cast<const std::uint64_t*>(per_actor_.data()), per_actor_.size() * 2};
  }
  void set(std::size_t actor, std::uint64_t digest, std::uint64_t count) noexcept {
    per_actor_[actor] = {digest, count};
  }
  // From words() of another run's (a checkpoint's): that many actors' entries.
  void load(std::span<const std::uint64_t> w) noexcept {
    for (std::size_t a = 0; a < per_actor_.size() && 2 * a + 1 < w.size(); ++a)
      per_actor_[a] = {w[2 * a], w[2 * a + 1]};
  }
  std::uint64_t combine(std::uint64_t model_digest) const noexcept {
    Digest d;
    for (std::size_t a = 0; a < per_actor_.size(); ++a)
      d.add(std::uint64_t{a}).add(per_actor_[a].count).add(per_actor_[a].digest);
    return d.add(model_digest).value();
  }

 private:
  struct PerActor {  // together: one cache miss per committed event
    std::uint64_t digest = 0x6a09e667f3bcc908ULL;
    std::uint64_t count = 0;
  };
  std::vector<PerActor> per_actor_;
};

// A handler's first touch of its actor misses the cache whenever there are more actors than the
// caches hold (PHOLD's 16,384, each its own allocation). The executors call this right after a
// handler returns, with the next pending event, whose header line the pending set asked for when
// it popped the one that ran: the next actor's line then arrives while this event is committed.
// (Its second line and its fingerprint entry as well measured no faster.)
inline void prefetch_actor(const Event& next, std::span<ActorBase* const> actors) noexcept {
  __builtin_prefetch(actors[next.dst_]);
}

// Delivers committed records to the model (and the message log) in key order, and tells the
// executor when an output has failed, so that the run stops.
class CommitSink {
 public:
  // resume_at: the message log's size at the checkpoint a run resumes from (null: a new log).
  // pacer: a paced run's clock; no record is delivered before the clock reaches its time.
  CommitSink(Model& model, const RunOptions& options, const std::uint64_t* resume_at = nullptr,
             const Pacer* pacer = nullptr);
  CommitSink(const CommitSink&) = delete;
  CommitSink& operator=(const CommitSink&) = delete;
  void deliver(const OutputRecord& r);
  bool failed() const noexcept { return model_.output_status().failed(); }
  // After the last commit: closes the message log and lets the model finish its outputs; throws
  // OutputError if any output failed. Returns the model's digest.
  std::uint64_t finish_model();
  // The run was interrupted with everything below gvt delivered: closes the message log, lets the
  // model close its streams (Model::interrupted); throws OutputError if any output failed.
  void interrupt_model(Time gvt);
  void throw_if_failed() const { model_.output_status().throw_if_failed(); }
  // At a checkpoint: the message log flushed to disk; returns its size.
  std::uint64_t checkpoint() {
    log_.sync();
    return log_.is_open() ? log_.size() : 0;
  }

 private:
  Model& model_;
  OutputStream log_;
  const std::function<void(const CommittedMessage&)>* on_message_ = nullptr;
  const Pacer* pacer_ = nullptr;
  Time paced_to_ = -kInf;  // the clock has reached this time
};

// A line on stderr about once a second.
// The progress line (about once a second) and the live view's reports (RunOptions::on_live,
// about twice a second), both from the thread that delivers committed output.
class Progress {
 public:
  // print: the progress line; pacer: a paced run's clock, whose lag the line shows (read on the
  // thread that observes it); live: RunOptions::on_live, or null.
  Progress(bool print, std::string_view mode, Time end, const Pacer* pacer = nullptr,
           const std::function<void(const LiveReport&)>* live = nullptr);
  // gvt: committed virtual time (everything below it delivered); processed/committed: totals.
  void maybe_print(Time gvt, std::uint64_t committed, std::uint64_t processed);
  void finish();
  bool due() const;
  // Optimistic mode: each LP's rollbacks so far, which the live reports carry.
  void set_lp_rollbacks(const std::vector<std::uint64_t>* r) { lp_rollbacks_ = r; }

 private:
  bool print_;
  std::string mode_;
  Time end_;
  const Pacer* pacer_;
  const std::function<void(const LiveReport&)>* live_;
  const std::vector<std::uint64_t>* lp_rollbacks_ = nullptr;
  std::chrono::steady_clock::time_point start_, last_, last_live_;
  std::uint64_t last_committed_ = 0;
  bool printed_ = false;
};

// The model error of a send below the declared lookahead (lock-step and optimistic modes).
std::string lookahead_violation(std::string_view mode, const Model& model, ActorId src,
                                const Event& e, Time delay, Time lookahead, Time now);

double peak_rss_mb();
double seconds_since(std::chrono::steady_clock::time_point t0);

RunStats run_sequential(Setup& setup);
RunStats run_lockstep(Setup& setup);
RunStats run_optimistic(Setup& setup);
// RunOptions::checkpoint_every or resume: segments of the chosen mode, checkpoints between them.
RunStats run_segmented(Setup& setup);

// LPs that move between processes (rank_balance.cpp). balanced_blocks: where the blocks of LPs
// (rank r's from first[r] to first[r + 1]) go next, given each process's busy seconds over the
// last segment and each LP's events committed in it: each process is given a share of the events
// in proportion to its speed, at least min_lps LPs, and the bounds stay unless that shortens the
// slowest process's time by more than `gain`. balance_ranks: at a segment's end, every process
// (with no worker running): rank 0 decides, each process takes in the actors it gains (their
// states, fingerprint words and pending events, from rank 0) and drops the ones it lost.
std::vector<LpId> balanced_blocks(std::span<const LpId> first, std::span<const double> busy,
                                  std::span<const std::uint64_t> lp_events, LpId min_lps,
                                  double gain);
// confirmed_blocks: the bounds to move to, given the bounds now and what the last two segments'
// speeds asked for: a bound moves only where both asked the same way, as far as the nearer.
std::vector<LpId> confirmed_blocks(std::span<const LpId> now, std::span<const LpId> before,
                                   std::span<const LpId> proposed);
void balance_ranks(Setup& setup, const RunStats& part, SegmentOut& out);
// The segment length of RunOptions::rank_balance_every for this setup (0: LPs stay).
Time rank_balance_period(const Setup& setup);

// The executor of setup.options.mode (run() and each segment of run_segmented).
RunStats run_mode(Setup& setup);

// Adding up statistics from several parts of a run (processes, segments).
inline void add_lp_stats(LpStats& to, const LpStats& d) noexcept {
  to.committed += d.committed;
  to.processed += d.processed;
  to.rolled_back += d.rolled_back;
  to.rollbacks += d.rollbacks;
}
// Adds c to the entry of its type, or appends it.
void add_rollback_cause(std::vector<RollbackCause>& causes, RollbackCause c);

// Fills the fields common to all modes.
void finish_stats(RunStats& s, const Setup& setup, std::chrono::steady_clock::time_point t0);

}  // namespace uavwarp::detail
