// The UAV coordination model of Jang, Reddy, Tosic, Chen and Agha, "An Actor-Based Simulation
// for Studying UAV Coordination": GCS, ABS, UAVs, targets, obstacles, Sensor Simulator and
// Active Broker cells as actors; its results (metrics.hpp) and output files (README.md).
// One instance runs once. The actors are built when the kernel first asks for them (all, or in
// a run spread over processes only this process's: build_only); finish() reads their message
// counters, or the shares of every process (final_share, absorb_share: output/share.hpp).
#pragma once

#include <atomic>
#include <cstddef>
#include <functional>
#include <future>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "uav/output/collector.hpp"
#include "uav/output/metrics.hpp"
#include "uav/output/share.hpp"
#include "uav/scenario/params.hpp"
#include "uav/scenario/scenario.hpp"
#include "uavwarp/external.hpp"
#include "uavwarp/model.hpp"
#include "uavwarp/run.hpp"

namespace uavwarp::uav {

namespace feed {
class FeedServer;
}

class UavModel final : public Model {
 public:
  // `listing` is the effective configuration (for summary.json); `origin` names the config in
  // errors. Throws ConfigError when the parameters make no scenario.
  UavModel(const Params& p, const RunOptions& options, std::string listing = {},
           const std::string& origin = "uav");
  ~UavModel() override;

  std::string_view name() const override { return "uav"; }
  // Builds the actors on the first call: every one, or after build_only() only the local ones
  // (nullptr in the others' places).
  std::span<ActorBase* const> actors() override;
  std::size_t actor_count() const override { return sc_.layout.actors(); }
  // Before actors() only (throws std::logic_error after).
  void build_only(const std::function<bool(ActorId)>& local) override;
  // The actors' constructors read only the scenario, the same on every process.
  bool relocatable() const override { return true; }
  void rebuild_only(const std::function<bool(ActorId)>& local) override;
  Time lookahead() const override { return sc_.dt(); }
  // Time-stepped: one slice past GVT keeps every event below the safe horizon (bench/README.md,
  // "The window": 10-20% faster than two slices on 2 cores, and no rollbacks).
  Time optimism_window() const override { return sc_.dt(); }
  std::string message_name(MsgType type) const override;
  // A feed (feed.listen, feed.replay): the external vehicles' inputs; null without one.
  ExternalInputs* external_inputs() override { return inputs_.get(); }
  // The live feed's server, once open_outputs() has started it (null: none).
  feed::FeedServer* feed_server() { return server_.get(); }
  std::vector<LpId> partition(LpId lps) const override;
  void open_outputs(const std::string& out_dir) override;
  void prepare(const RunOptions& options, Auxiliary how = Auxiliary::before) override;
  double auxiliary_wall_seconds() const override { return twin_wall_seconds_; }
  std::vector<std::string> auxiliary_results() const override;
  void after_run(const RunStats& stats) override;
  void on_commit(const OutputRecord& record) override;
  // Where every UAV, external vehicle, target and obstacle is, as committed: {"area", "mission",
  // "base", "uavs": [[x, y, heading, phase, role], ...], "externals": [[x, y, heading, flying,
  // slot], ...], "targets": [[x, y, value], ...], "obstacles": [[x, y], ...]}.
  std::string live_state() const override;
  std::uint64_t finish() override;
  void interrupted(Time gvt) override;
  bool resumable() const override { return true; }
  std::vector<std::byte> checkpoint_outputs() override { return collector_->checkpoint(); }
  void resume_outputs(const std::string& out_dir, std::span<const std::byte> saved) override;
  // The message counters of the actors built here, summed (ActorTotals' bytes).
  std::vector<std::byte> final_share() const override;
  // Adds one process's share; once any is absorbed, finish() reads the shares' sum, which must
  // cover every actor exactly once (RunError otherwise), instead of the actors.
  void absorb_share(std::span<const std::byte> share) override;

  const Scenario& scenario() const { return sc_; }
  const Metrics& metrics() const { return metrics_; }
  const Collector& collector() const { return *collector_; }

  // The mean navigation time of the scenario's target-free twin, run with `options` (without
  // their outputs).
  static double measure_mnt(const Params& p, const RunOptions& options);

 private:
  void build(const std::function<bool(ActorId)>& local);
  // What finish() needs of the actors built here.
  ActorTotals built_totals() const;
  void compute_metrics();
  void write_tables();
  void write_summary(const RunStats* stats);

  Scenario sc_;
  RunOptions options_;
  std::string listing_;
  std::string out_dir_;
  // By ActorId, nullptr for an actor not built here; empty until built.
  std::vector<std::unique_ptr<ActorBase>> owned_;
  std::vector<ActorBase*> ptrs_;
  bool built_ = false;
  std::optional<ActorTotals> absorbed_;  // the shares' sum, once one was absorbed
  std::unique_ptr<Collector> collector_;
  Metrics metrics_;
  bool mnt_known_ = false;
  double twin_wall_seconds_ = 0;  // written by the twin's thread before twin_ is ready
  // Declared last: destroyed first, so the twin's thread (which reads twin_stop_ and writes
  // twin_wall_seconds_) has ended before anything it uses goes.
  std::unique_ptr<ExternalInputs> inputs_;
  std::vector<UavFrame> external_frames_;  // the latest committed, by slot (kExternalFrameChannel)
  std::unique_ptr<feed::FeedServer> server_;  // started by open_outputs()
  std::atomic<bool> twin_stop_{false};
  std::future<double> twin_;
};

}  // namespace uavwarp::uav
