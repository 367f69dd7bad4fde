// The trajectory file for the viewer (format: model/uav/README.md). Fixed-size frames after a
// header, so frame k lies at header_bytes + k * frame_bytes: seekable by time.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "uav/records.hpp"
#include "uav/scenario.hpp"

namespace uavwarp::uav {

inline constexpr char kTrajectoryMagic[8] = {'U', 'A', 'V', 'T', 'R', 'J', '1', '\0'};
inline constexpr std::uint32_t kTrajectoryVersion = 1;

class TrajectoryFile {
 public:
  TrajectoryFile() = default;
  TrajectoryFile(const TrajectoryFile&) = delete;
  TrajectoryFile& operator=(const TrajectoryFile&) = delete;
  ~TrajectoryFile();

  // Creates the file and writes the header and the static section (throws ConfigError-free
  // std::runtime_error when it cannot).
  void open(const std::string& path, const Scenario& sc, double interval);
  bool is_open() const { return f_ != nullptr; }
  void write_frame(double time, const std::vector<UavFrame>& uavs,
                   const std::vector<TargetFrame>& targets,
                   const std::vector<ObstacleFrame>& obstacles);
  // Patches the frame count into the header and closes the file.
  void close();
  std::uint64_t frames() const { return frames_; }

 private:
  std::FILE* f_ = nullptr;
  std::uint64_t frames_ = 0;
};

}  // namespace uavwarp::uav
