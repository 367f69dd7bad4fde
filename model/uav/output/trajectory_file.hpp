// The trajectory file for the viewer (format: model/uav/README.md). Fixed-size frames after a
// header, so frame k lies at header_bytes + k * frame_bytes: seekable by time.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "uav/output/records.hpp"
#include "uav/scenario/scenario.hpp"
#include "uavwarp/output.hpp"

namespace uavwarp::uav {

inline constexpr char kTrajectoryMagic[8] = {'U', 'A', 'V', 'T', 'R', 'J', '1', '\0'};
inline constexpr std::uint32_t kTrajectoryVersion = 1;

class TrajectoryFile {
 public:
  TrajectoryFile() = default;
  TrajectoryFile(const TrajectoryFile&) = delete;
  TrajectoryFile& operator=(const TrajectoryFile&) = delete;
  ~TrajectoryFile() { close(); }

  // Creates the file and writes the header and the static section (throws OutputError when it
  // cannot create it); later write failures go to `status`.
  void open(const std::string& path, const Scenario& sc, double interval, OutputStatus& status);
  // Resuming: the file as a checkpoint found it, `frames` frames in `size` bytes (throws
  // CheckpointError when it is not that file; the count in its header is patched at close()).
  void reopen(const std::string& path, const Scenario& sc, std::uint64_t size, std::uint64_t frames,
              OutputStatus& status);
  // At a checkpoint: the frame count patched into the header, the file flushed to disk; returns
  // its size.
  std::uint64_t checkpoint();
  bool is_open() const { return f_.is_open(); }
  void write_frame(double time, const std::vector<UavFrame>& uavs,
                   const std::vector<TargetFrame>& targets,
                   const std::vector<ObstacleFrame>& obstacles);
  // Patches the count of the frames the file holds whole into the header and closes the file
  // (after a failed write too, so that what is left reads as a shorter trajectory).
  void close();
  std::uint64_t frames() const { return frames_; }

 private:
  OutputStream f_;
  std::uint64_t frames_ = 0;
  std::uint64_t header_bytes_ = 0, frame_bytes_ = 0;
};

}  // namespace uavwarp::uav
