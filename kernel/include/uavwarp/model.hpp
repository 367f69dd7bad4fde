// The interface a model implements so that any executor can run it.
#pragma once

#include <cstddef>
#include <functional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "uavwarp/actor.hpp"
#include "uavwarp/event.hpp"
#include "uavwarp/output.hpp"

namespace uavwarp {

struct RunOptions;
struct RunStats;
class ExternalInputs;

// One record a handler emitted through Context::emit, delivered once its event has committed.
struct OutputRecord {
  EventKey key;  // the emitting event (records arrive in increasing key order)
  ActorId actor;
  ChannelId channel;
  std::span<const std::byte> bytes;

  template <class R>
  const R& as() const noexcept {
    return *reinterpret_cast<const R*>(bytes.data());
  }
};

class Model {
 public:
  virtual ~Model() = default;

  virtual std::string_view name() const = 0;
  // Every actor, indexed by ActorId (actors()[i]->id() == i). The model owns them.
  virtual std::span<ActorBase* const> actors() = 0;
  // The smallest delay any send uses: lock-step mode advances in windows of this size.
  virtual Time lookahead() const = 0;
  virtual std::string message_name(MsgType type) const { return "type " + std::to_string(type); }
  // How far past GVT the optimistic executor runs when the options leave the window automatic;
  // 0 = unbounded. A time-stepped model, whose every slice depends on the one before, is best
  // held to one slice (its lookahead): every event then lies below GVT + lookahead, the safe
  // horizon, and runs without saving state; past it, each slice rolls back a little.
  virtual Time optimism_window() const { return 0.0; }

  // An optional partitioner of the model's own (e.g. spatial): actor -> LP in [0, lps).
  // Empty means "use the kernel's".
  virtual std::vector<LpId> partition(LpId lps) const {
    (void)lps;
    return {};
  }

  // Called once before the run with the output directory (empty: no directory was asked for).
  // Files are opened here and written only from on_commit/finish, through OutputStream or
  // write_file_atomically reporting to output_status(); opening one that cannot be created
  // throws OutputError.
  virtual void open_outputs(const std::string& out_dir) { (void)out_dir; }

  // Called once before the run, before open_outputs(). A model may run auxiliary simulations here
  // (the UAV model runs its target-free twin to measure the mean navigation time). How they may
  // run: `Auxiliary::before` finishes them here (a caller that reads their result at once, or
  // times the main run alone); `Auxiliary::beside` lets them go on beside the main run when a core
  // is free, finished by finish() (the CLI's run: less wall time in all, but the main run shares
  // the machine).
  enum class Auxiliary { before, beside };
  virtual void prepare(const RunOptions& options, Auxiliary how = Auxiliary::before) {
    (void)options;
    (void)how;
  }
  // Wall time those auxiliary simulations took (reported as twin_wall_seconds; 0: none ran).
  virtual double auxiliary_wall_seconds() const { return 0.0; }
  // After prepare(Auxiliary::before): config assignments ("key=value", TOML values) that hand what
  // the auxiliary simulations found to another run of the same config, which then need not run
  // them again (`uavwarp compare` gives them to every repetition; the UAV model:
  // metrics.mnt=<the twin's MNT>). They must not change any result.
  virtual std::vector<std::string> auxiliary_results() const { return {}; }
  // Inputs from outside the run that the model takes (uavwarp/external.hpp: a live feed, or a
  // replay of one); run() takes them unless RunOptions::inputs names others. Null: none.
  virtual ExternalInputs* external_inputs() { return nullptr; }
  // A live view's picture of the committed state, as a JSON object (the UAV model: where every
  // UAV, target and obstacle is; "{}": nothing to show). Called from RunOptions::on_live, on the
  // thread that delivers committed output, so it may read what on_commit wrote.
  virtual std::string live_state() const { return "{}"; }
  // Called once after a successful run with the kernel's statistics (e.g. to write a summary).
  virtual void after_run(const RunStats& stats) { (void)stats; }

  // Commit hook: records emitted by committed events, in committed-event order. Runs on one
  // thread at a time, so the model may write files from here.
  virtual void on_commit(const OutputRecord& record) { (void)record; }
  // After the last commit: the model may close its outputs and contribute a digest of its
  // final state to the fingerprint (0 = none).
  virtual std::uint64_t finish() { return 0; }
  // Instead of finish() when the run was interrupted (RunOptions::interrupt): every record of an
  // event below gvt has been delivered, and none at or above it. The model closes its streaming
  // files (whole records, a prefix of what the whole run would write) and writes no result files:
  // they would describe a run that did not happen.
  virtual void interrupted(Time gvt) { (void)gvt; }

  // ---- Checkpoints (uavwarp/checkpoint.hpp) ----
  // A model that can be checkpointed says so: its commit-side state (what on_commit accumulated)
  // and its files' positions can be saved and taken back. Checkpointing another is refused.
  virtual bool resumable() const { return false; }
  // At a checkpoint, on the thread that delivers committed output: flushes the model's files to
  // disk and returns its commit-side state and each file's size, as bytes.
  virtual std::vector<std::byte> checkpoint_outputs() { return {}; }
  // Instead of open_outputs() when a run resumes: takes that state back, cuts each file back to
  // its size then (OutputStream::reopen) and appends from there. Throws CheckpointError when a
  // file is missing or shorter: it is not the one the checkpoint was taken with.
  virtual void resume_outputs(const std::string& out_dir, std::span<const std::byte> saved) {
    (void)out_dir;
    (void)saved;
  }

  // ---- A run spread over processes (MPI ranks; kernel/README.md, "Ranks") ----
  // How many actors the model has, known before any is built: the kernel partitions them across
  // the processes first. 0 (the default): the model builds all of them anyway, and the kernel
  // counts actors().
  virtual std::size_t actor_count() const { return 0; }
  // Called at most once, before actors(), when the run is spread over processes: this process
  // runs only the actors for which `local(id)` is true. A model that overrides it builds only
  // those, and actors() then holds nullptr in the others' places (a model that does not builds
  // every actor, and the kernel runs only its own). partition() must not need the actors.
  virtual void build_only(const std::function<bool(ActorId)>& local) { (void)local; }
  // LPs that move between processes (RunOptions::rank_balance_every): between two segments of the
  // run, with no worker running, this process's actors become those for which `local(id)` is
  // true. The model builds the ones it lacks, as build_only() would (the kernel then restores
  // their committed state: whatever a constructor sets that the state does not hold must be the
  // same on every process), and destroys the ones it no longer runs; actors() shows the change.
  // A model that overrides it says so with relocatable(); for others the LPs stay where they are.
  virtual bool relocatable() const { return false; }
  virtual void rebuild_only(const std::function<bool(ActorId)>& local) { (void)local; }
  // After the run, on every process: what finish() needs of this process's actors, as bytes
  // (PHOLD: their final states; the UAV model: their message counters). The process that
  // finishes the run (rank 0) is handed every process's share, its own included, in rank order,
  // before finish(), which then reads the shares instead of the actors. A model whose finish()
  // reads no actor state needs neither.
  virtual std::vector<std::byte> final_share() const { return {}; }
  virtual void absorb_share(std::span<const std::byte> share) { (void)share; }

  // Where every output of this run reports its first failure (the model's files and the
  // kernel's own: message log, profile). The kernel stops the run on it.
  OutputStatus& output_status() noexcept { return output_status_; }
  const OutputStatus& output_status() const noexcept { return output_status_; }

 private:
  OutputStatus output_status_;
};

}  // namespace uavwarp
