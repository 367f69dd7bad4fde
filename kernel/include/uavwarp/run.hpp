// Running a model: options, statistics, the one entry point.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "uavwarp/event.hpp"
#include "uavwarp/interconnect.hpp"
#include "uavwarp/model.hpp"
#include "uavwarp/tuning.hpp"

namespace uavwarp {

struct Checkpoint;
class ExternalInputs;

enum class Mode { sequential, lockstep, optimistic };
enum class Partitioning { block, round_robin, model };
// Across processes: who moves events between the processes. `worker`: each worker thread polls
// the interconnect itself, between events; `thread`: one progress thread per process does, and
// the workers hand their events to it and take theirs from it.
enum class MpiProgress { worker, thread };

std::string_view to_string(Mode m);
std::string_view to_string(Partitioning p);
std::string_view to_string(MpiProgress p);

// A committed event as the message log sees it: its key (time, sender, the sender's sequence
// number), receiver, type and the digest of its payload.
struct CommittedMessage {
  EventKey key;
  ActorId dst = 0;
  MsgType type = 0;
  std::uint64_t digest = 0;
};

// What a live view shows of a run while it goes on (RunOptions::on_live).
struct LiveReport {
  double wall_seconds = 0;  // since the run started
  Time gvt = 0;             // every record below it has been delivered (Model::on_commit)
  std::uint64_t committed = 0, processed = 0;
  double lag = 0, lag_max = 0;  // a paced run's (RunOptions::realtime), else 0
  // Optimistic mode: each LP's rollbacks so far, as the commit has seen them; empty otherwise
  // (nothing rolls back).
  const std::vector<std::uint64_t>* lp_rollbacks = nullptr;
};

struct RunOptions {
  Mode mode = Mode::sequential;
  unsigned threads = 1;   // worker threads; 0 = all hardware threads
  unsigned lps = 0;       // logical processes; 0 = automatic
  Time end_time = 100.0;  // events with time < end_time are executed
  std::uint64_t seed = 1;
  Partitioning partition = Partitioning::block;
  // Optimistic knobs.
  unsigned checkpoint_interval = 1;  // χ: save state every χ events per LP; 0 = adaptive
  // Execute only events below GVT + window; 0 = unbounded; kAutoWindow = the model's
  // Model::optimism_window() (the default: config "auto").
  static constexpr double kAutoWindow = -1.0;
  double window = kAutoWindow;
  // Keep each worker within an adaptive distance of the slowest one (AIMD on the rolled-back
  // share), so a worker that is descheduled or slower does not make the others run far ahead.
  bool adaptive_window = true;
  double memory_mb = 0.0;  // throttle optimism at this budget; 0 = unlimited
  unsigned gvt_interval =
      1024;  // events a worker processes between GVT rounds (measured best on PHOLD)
  // Move LPs from a worker that waits less to one that waits more (optimistic mode, T >= 2).
  bool balance = true;
  // Optimistic mode: run events below GVT + lookahead without saving state or keeping send
  // records (nothing can roll them back). Off only to measure what it saves.
  bool safe_horizon = true;
  // Tests: move one LP every migrate_every GVT rounds, whatever the load; 0 = never.
  unsigned migrate_every = 0;
  // The machinery's constants ([kernel.tuning]): speed only, never results.
  Tuning tuning;
  // Set from another thread to end the run early: run() then throws RunError ("stopped"). Checked
  // where the executors check their outputs (sequential: every 1024 events; lock-step: each
  // window; optimistic: each pass of the commit thread). Null: never.
  const std::atomic<bool>* stop = nullptr;
  // Set from another thread (the CLI's SIGINT handler) to end the run early but cleanly: it stops
  // at the next point where everything below some time is committed (sequential: the next of
  // every 1024 events; lock-step: the window's end; optimistic: the next pass of the commit
  // thread, at the GVT it has delivered), delivers every committed record below that time, calls
  // Model::interrupted() instead of finish(), and run() returns with RunStats::interrupted set
  // and gvt_reached that time. Null: never. A run across processes ignores it.
  const std::atomic<bool>* interrupt = nullptr;
  // Checkpoints (uavwarp/checkpoint.hpp; one process only): with checkpoint_every > 0 the run
  // stops at every multiple of it below end_time, where everything below is committed and
  // nothing at or above has run, hands on_checkpoint the run's state there, and goes on. An
  // interrupt then ends the run at the next such point in every mode (not at GVT) and hands that
  // one on too, so that it can be resumed. Results are those of a run without checkpoints.
  Time checkpoint_every = 0;
  std::function<void(const Checkpoint&)> on_checkpoint;
  // Start from this checkpoint instead of from init() (the model built as for the run that took
  // it, Model::resume_outputs() called instead of open_outputs()). Any mode, threads and LPs.
  const Checkpoint* resume = nullptr;
  // Real-time pacing (run.realtime): commit no faster than `realtime` units of virtual time per
  // wall second (1 = real time; virtual time 0, or the checkpoint resumed from, at the start);
  // optimistic workers run at most the window (or, unbounded, the lookahead) ahead of the clock.
  // RunStats::lag_max and lag_mean say how far the committed time fell behind. 0 = as fast as
  // possible. Timing only, never results.
  double realtime = 0.0;
  // Inputs from outside the run (uavwarp/external.hpp): live ones need realtime > 0; a replay
  // runs in any mode, paced or not. One process, no checkpoints. Null: none.
  ExternalInputs* inputs = nullptr;
  // Reporting.
  bool progress = false;         // a progress line on stderr about once a second
  std::string profile_path;      // --profile CSV; empty = none
  std::string message_log_path;  // committed message log; empty = none
  // A run spread over processes (uavwarp/mpi.hpp gives one over MPI): each runs its share of the
  // LPs with `threads` workers; rank 0 delivers all committed output and returns the run's
  // fingerprint and statistics. Optimistic mode only. Null: this process runs everything.
  Interconnect* interconnect = nullptr;
  // Across processes: see MpiProgress (config kernel.mpi_progress). Speed only, never results.
  MpiProgress mpi_progress = MpiProgress::worker;
  // Across processes: a process that sees no GVT round complete and no output arrive for this
  // long stops the run (another process stopped answering: stopped, swapping, a lost host);
  // 0 = never. A run of one process has no use for it (its rounds cannot stall that way).
  double watchdog_seconds = 60.0;
  // Across processes: LPs move between processes while the run goes on, so that a process on a
  // slower host is given less work. The run goes in segments this long in virtual time (as
  // checkpoints do); at each end every process's speed over the segment (events committed per
  // busy second) sets where the blocks of LPs begin and end for the next. 0 (the default) = never:
  // on the 2-core development machine the segments' ends cost more than the moves gained
  // (bench/README.md, "2026-12-25"). Needs a model that can be checkpointed and can rebuild its
  // actors (Model::relocatable); others keep their blocks. Speed only, never results.
  Time rank_balance_every = 0;
  // A live view (`uavwarp run --serve`): called about twice a second on the thread that delivers
  // committed output, right after it delivered every record below report.gvt, so that the
  // model's committed state (Model::live_state) is that of report.gvt. Null: never.
  std::function<void(const LiveReport&)> on_live;
  // Every committed message, in commit order (the key order), on the one thread that delivers
  // committed output: what check_determinism (check.hpp) compares between two runs. Empty = none.
  std::function<void(const CommittedMessage&)> on_committed_message;
};

struct LpStats {
  std::uint64_t committed = 0;
  std::uint64_t processed = 0;
  std::uint64_t rolled_back = 0;
  std::uint64_t rollbacks = 0;
};

// Rollbacks of one message type: primary ones by the type of the straggler, secondary ones by the
// type of the processed event an anti-message cancelled.
struct RollbackCause {
  std::string type;  // Model::message_name
  std::uint64_t primary = 0;
  std::uint64_t secondary = 0;
};

// One process's share of a run spread over processes.
struct RankStats {
  std::uint64_t events_committed = 0;
  std::uint64_t events_processed = 0;
  std::uint64_t events_rolled_back = 0;
  std::uint64_t rollbacks = 0;
  std::uint64_t anti_messages = 0;
  std::uint64_t messages_sent = 0;       // events and anti-messages to other processes
  std::uint64_t anti_messages_sent = 0;  // of which anti-messages
  std::uint64_t messages_received = 0;   // from other processes
  std::uint64_t bytes_sent = 0;
  std::uint64_t bytes_received = 0;
  double idle_seconds = 0;  // over its workers
  double wall_seconds = 0;
  double peak_rss_mb = 0;
};

struct RunStats {
  std::string model;
  Mode mode = Mode::sequential;
  unsigned threads = 1;
  unsigned lps = 1;
  std::uint64_t actors = 0;
  std::uint64_t seed = 0;
  Time end_time = 0;
  std::uint64_t events_committed = 0;
  std::uint64_t events_processed = 0;
  std::uint64_t events_rolled_back = 0;
  std::uint64_t rollbacks = 0;
  std::uint64_t primary_rollbacks = 0;
  std::uint64_t secondary_rollbacks = 0;
  std::uint64_t anti_messages = 0;
  double window = 0;  // the optimism window the run used (0 = unbounded; 0 unless optimistic)
  std::uint64_t gvt_rounds = 0;
  std::uint64_t throttle_rounds = 0;
  std::uint64_t lp_migrations = 0;  // optimistic mode: LPs moved between workers (balance)
  std::uint64_t rank_lp_moves = 0;  // across processes: LPs moved between processes
  double efficiency = 1.0;
  double wall_seconds = 0;
  double committed_events_per_second = 0;
  double peak_rss_mb = 0;
  // Wall time of Model::prepare() before the run (the UAV model's target-free twin), filled in
  // by the front end that called it; not part of wall_seconds.
  double twin_wall_seconds = 0;
  std::uint64_t fingerprint = 0;
  // RunOptions::realtime, and how far the committed virtual time trailed the wall clock's (in
  // virtual time units; 0 when never behind): the largest lag and its mean over wall time.
  double realtime = 0;
  double lag_max = 0;
  double lag_mean = 0;
  // External inputs that entered the run (RunOptions::inputs; committed ones: those below its end).
  std::uint64_t external_inputs = 0;
  // RunOptions::interrupt stopped the run before its end time: every event below gvt_reached is
  // committed and its output delivered, nothing at or above it (the fingerprint and the counts
  // then cover a prefix of the run, not the whole). A complete run has gvt_reached = end_time.
  bool interrupted = false;
  Time gvt_reached = 0;
  // Kernel self-check: events below GVT that ran again or rolled back (always 0 when correct).
  std::uint64_t gvt_violations = 0;
  // Optimistic mode: events re-executed to coast forward from a checkpoint (work, counted in
  // efficiency); events run below the safe horizon; safe events rolled back (always 0).
  std::uint64_t events_coasted = 0;
  std::uint64_t events_safe = 0;
  std::uint64_t safe_horizon_violations = 0;
  // Optimistic mode: events committed before GVT passed them, because a later event of their LP
  // ran below the safe horizon (which makes everything before it final).
  std::uint64_t events_committed_early = 0;
  std::vector<double> idle_seconds;  // optimistic mode: per worker, time spent waiting
  unsigned ranks = 1;                // processes (RunOptions::interconnect)
  MpiProgress mpi_progress = MpiProgress::worker;  // when ranks > 1
  std::vector<RankStats> per_rank;  // by rank, when ranks > 1 (threads and idle_seconds: rank 0's)
  std::vector<LpStats> per_lp;
  std::vector<RollbackCause> rollback_causes;  // optimistic mode: non-zero types, by type id
};

// A model error found while running (a committed event broke a rule), or a run that cannot
// progress (memory budget). Reported by the CLI with exit code 3.
class RunError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A broken invariant of the kernel (GVT going backwards, an event below GVT running, a rollback
// below the commit point, an anti-message that does not match its twin, a coast-forward without
// a checkpoint, a safe event undone): a kernel bug, never the model's. The run stops at once.
class InternalError : public RunError {
 public:
  using RunError::RunError;
};

// Runs the model to options.end_time in the chosen mode. Throws RunError on a model error.
RunStats run(Model& model, const RunOptions& options);

std::string stats_json(const RunStats& stats);

}  // namespace uavwarp
