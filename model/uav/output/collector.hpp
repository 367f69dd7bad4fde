// Turns the committed records into results: per-UAV navigation times, per-target history,
// the utility series, collisions and the trajectory frames. Fed by the model's on_commit, in
// committed-event order on one thread. Everything it writes is derived in a canonical order
// (by index, or sorted within a time), so neither the order of records at equal times nor the
// sensor/broker split can change a byte.
#pragma once

#include <cstdint>
#include <cstdio>
#include <map>
#include <set>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "uav/output/records.hpp"
#include "uav/output/trajectory_file.hpp"
#include "uav/scenario/scenario.hpp"
#include "uavwarp/digest.hpp"
#include "uavwarp/model.hpp"
#include "uavwarp/output.hpp"

namespace uavwarp::uav {

struct UavResult {
  double t_request = -1, t_takeoff = -1, t_land_request = -1, t_landed = -1;
  std::uint32_t served = 0;
};

struct TargetResult {
  double found = -1;
  std::int64_t finder = -1;
  double emptied = -1;
  double value = 0;
  std::set<std::uint32_t> servers;
};

class Collector {
 public:
  explicit Collector(const Scenario& sc);
  Collector(const Collector&) = delete;
  Collector& operator=(const Collector&) = delete;
  ~Collector() = default;

  // Streams (utility.csv, collisions.csv, trajectory.bin) into `dir`, reporting failures to
  // `status`; empty: collect only. Throws OutputError when a file cannot be created.
  void open(const std::string& dir, OutputStatus& status);
  void on_record(const OutputRecord& r);
  // Writes what is left up to the last record's time and closes the streams.
  void finish();
  // The run was interrupted: closes the streams as they are (the rows and frames of whole seconds
  // written so far), leaving out the second in progress.
  void close_interrupted();
  // Checkpoints: everything on_record has accumulated and the files' positions, with the files
  // flushed to disk; and, resuming, taken back with each file cut back to its position (throws
  // CheckpointError when the saved state or a file does not fit this scenario).
  std::vector<std::byte> checkpoint();
  void resume(const std::string& dir, std::span<const std::byte> saved, OutputStatus& status);

  const std::vector<UavResult>& uavs() const { return uavs_; }
  const std::vector<TargetResult>& targets() const { return targets_; }
  double last_time() const { return last_time_; }
  std::uint64_t collisions() const { return episodes_; }
  std::uint64_t collision_slices() const { return collision_slices_; }
  double utility_total() const;
  std::uint64_t digest() const { return digest_.value(); }
  std::uint64_t trajectory_frames() const { return traj_.frames(); }
  // The first second whose row reached `fraction` of the targets' total initial value (< 0:
  // none did).
  double time_to_utility(int percent) const { return percent == 50 ? t50_ : t90_; }

 private:
  void advance(double t);
  void write_row(double second);
  void flush_collisions();
  template <class Archive>
  void state_fields(Archive& ar);

  const Scenario& sc_;
  std::vector<UavResult> uavs_;
  std::vector<TargetResult> targets_;
  std::vector<UavFrame> uav_frames_;

 public:
  // The latest committed frames (a live view's picture).
  const std::vector<UavFrame>& uav_frames() const { return uav_frames_; }
  const std::vector<TargetFrame>& target_frames() const { return target_frames_; }
  const std::vector<ObstacleFrame>& obstacle_frames() const { return obstacle_frames_; }

 private:
  std::vector<TargetFrame> target_frames_;
  std::vector<ObstacleFrame> obstacle_frames_;
  std::vector<CollisionRecord> pending_collisions_;
  double pending_time_ = -1;
  std::map<std::pair<std::uint32_t, std::uint32_t>, double> last_collision_;
  std::uint64_t episodes_ = 0, collision_slices_ = 0;
  double last_time_ = 0;
  double t50_ = -1, t90_ = -1;
  std::uint64_t next_row_ = 0, next_frame_ = 0;
  double interval_ = 1.0;
  bool writing_ = false;
  OutputStream utility_;
  OutputStream collisions_;
  TrajectoryFile traj_;
  Digest digest_;
};

}  // namespace uavwarp::uav
