// The UAV coordination model of Jang, Reddy, Tosic, Chen and Agha, "An Actor-Based Simulation
// for Studying UAV Coordination": GCS, ABS, UAVs, targets, obstacles, Sensor Simulator and
// Active Broker cells as actors; its results (metrics.hpp) and output files (README.md).
// One instance runs once.
#pragma once

#include <atomic>
#include <future>
#include <memory>
#include <string>
#include <vector>

#include "uav/output/collector.hpp"
#include "uav/output/metrics.hpp"
#include "uav/scenario/params.hpp"
#include "uav/scenario/scenario.hpp"
#include "uavwarp/model.hpp"
#include "uavwarp/run.hpp"

namespace uavwarp::uav {

class UavActor;
class TargetActor;
class ObstacleActor;

class UavModel final : public Model {
 public:
  // `listing` is the effective configuration (for summary.json); `origin` names the config in
  // errors. Throws ConfigError when the parameters make no scenario.
  UavModel(const Params& p, const RunOptions& options, std::string listing = {},
           const std::string& origin = "uav");
  ~UavModel() override;

  std::string_view name() const override { return "uav"; }
  std::span<ActorBase* const> actors() override { return ptrs_; }
  Time lookahead() const override { return sc_.dt(); }
  // Time-stepped: one slice past GVT keeps every event below the safe horizon (bench/README.md,
  // "The window": 10-20% faster than two slices on 2 cores, and no rollbacks).
  Time optimism_window() const override { return sc_.dt(); }
  std::string message_name(MsgType type) const override;
  std::vector<LpId> partition(LpId lps) const override;
  void open_outputs(const std::string& out_dir) override;
  void prepare(const RunOptions& options, Auxiliary how = Auxiliary::before) override;
  double auxiliary_wall_seconds() const override { return twin_wall_seconds_; }
  std::vector<std::string> auxiliary_results() const override;
  void after_run(const RunStats& stats) override;
  void on_commit(const OutputRecord& record) override;
  std::uint64_t finish() override;

  const Scenario& scenario() const { return sc_; }
  const Metrics& metrics() const { return metrics_; }
  const Collector& collector() const { return *collector_; }

  // The mean navigation time of the scenario's target-free twin, run with `options` (without
  // their outputs).
  static double measure_mnt(const Params& p, const RunOptions& options);

 private:
  void compute_metrics();
  void write_tables();
  void write_summary(const RunStats* stats);

  Scenario sc_;
  RunOptions options_;
  std::string listing_;
  std::string out_dir_;
  std::vector<std::unique_ptr<ActorBase>> owned_;
  std::vector<ActorBase*> ptrs_;
  std::vector<UavActor*> uavs_;
  std::unique_ptr<Collector> collector_;
  Metrics metrics_;
  bool mnt_known_ = false;
  double twin_wall_seconds_ = 0;  // written by the twin's thread before twin_ is ready
  // Declared last: destroyed first, so the twin's thread (which reads twin_stop_ and writes
  // twin_wall_seconds_) has ended before anything it uses goes.
  std::atomic<bool> twin_stop_{false};
  std::future<double> twin_;
};

}  // namespace uavwarp::uav
