#include "uav/output/trajectory_file.hpp"

#include <algorithm>
#include <cstring>
#include <span>

#include "uavwarp/checkpoint.hpp"

namespace uavwarp::uav {
namespace {

constexpr std::uint32_t kHeaderFixed = 64;
constexpr std::uint32_t kUavBytes = 28, kTargetBytes = 16, kObstacleBytes = 16;
constexpr std::uint64_t kFrameCountOffset = 48;

// Appends little-endian fields (the machines we run on are little-endian) to a buffer sized
// in advance: growing a vector field by field trips g++ 12's bounds warnings.
class Bytes {
 public:
  explicit Bytes(std::size_t capacity) : b_(capacity) {}
  template <class T>
  void put(T v) {
    std::memcpy(b_.data() + n_, &v, sizeof(T));
    n_ += sizeof(T);
  }
  void put_bytes(const unsigned char* p, std::size_t n) {
    std::memcpy(b_.data() + n_, p, n);
    n_ += n;
  }
  const unsigned char* data() const { return b_.data(); }
  std::size_t size() const { return n_; }

 private:
  std::vector<unsigned char> b_;
  std::size_t n_ = 0;
};

}  // namespace

void TrajectoryFile::open(const std::string& path, const Scenario& sc, double interval,
                          OutputStatus& status) {
  f_.open(path, status);
  const Layout& l = sc.layout;
  Bytes stat(12 * (l.obstacles() + l.targets + l.uavs));
  for (std::uint32_t k = 0; k < l.obstacles(); ++k) {
    const bool tower = k < l.towers;
    stat.put(static_cast<float>(tower ? sc.towers[k].radius : sc.p.obstacles.aircraft_radius));
    stat.put(static_cast<float>(tower ? sc.towers[k].height : sc.p.obstacles.aircraft_half_height));
    stat.put(static_cast<std::uint32_t>(tower ? ObjectKind::tower : ObjectKind::aircraft));
  }
  for (std::uint32_t j = 0; j < l.targets; ++j) {
    stat.put(static_cast<float>(sc.p.targets.value));
    stat.put(static_cast<std::uint32_t>(sc.targets[j].mobile ? 1 : 0));
  }
  for (std::uint32_t i = 0; i < l.uavs; ++i) {
    const Vec2 b = sc.bases[sc.uav_base[i]];
    stat.put(sc.uav_base[i]);
    stat.put(static_cast<float>(b.x));
    stat.put(static_cast<float>(b.y));
  }
  Bytes h(kHeaderFixed + stat.size());
  h.put_bytes(reinterpret_cast<const unsigned char*>(kTrajectoryMagic), 8);
  h.put(kTrajectoryVersion);
  h.put(static_cast<std::uint32_t>(kHeaderFixed + stat.size()));
  h.put(l.uavs);
  h.put(l.targets);
  h.put(l.obstacles());
  frame_bytes_ = 8 + l.uavs * kUavBytes + l.targets * kTargetBytes + l.obstacles() * kObstacleBytes;
  header_bytes_ = kHeaderFixed + stat.size();
  h.put(static_cast<std::uint32_t>(frame_bytes_));
  h.put(interval);
  h.put(0.0);               // time of frame 0
  h.put(std::uint64_t{0});  // frame count, patched by close()
  h.put(l.towers);
  h.put(std::uint32_t{0});
  h.put_bytes(stat.data(), stat.size());
  f_.record(std::as_bytes(std::span(h.data(), h.size())));
}

void TrajectoryFile::reopen(const std::string& path, const Scenario& sc, std::uint64_t size,
                            std::uint64_t frames, OutputStatus& status) {
  const Layout& l = sc.layout;
  header_bytes_ = kHeaderFixed + 12 * l.obstacles() + 8 * l.targets + 12 * l.uavs;
  frame_bytes_ = 8 + l.uavs * kUavBytes + l.targets * kTargetBytes + l.obstacles() * kObstacleBytes;
  if (size != header_bytes_ + frames * frame_bytes_)
    throw CheckpointError(path + ": the checkpoint records " + std::to_string(frames) +
                          " frames in " + std::to_string(size) +
                          " bytes, which is not this scenario's trajectory");
  f_.reopen(path, size, status);
  frames_ = frames;
}

std::uint64_t TrajectoryFile::checkpoint() {
  if (!f_.is_open()) return 0;
  f_.flush();
  // A run killed after this checkpoint leaves a file whose header counts the frames up to it.
  f_.patch(kFrameCountOffset, std::as_bytes(std::span(&frames_, 1)));
  f_.sync();
  return f_.size();
}

void TrajectoryFile::write_frame(double time, const std::vector<UavFrame>& uavs,
                                 const std::vector<TargetFrame>& targets,
                                 const std::vector<ObstacleFrame>& obstacles) {
  Bytes buf(8 + uavs.size() * kUavBytes + targets.size() * kTargetBytes +
            obstacles.size() * kObstacleBytes);
  buf.put(time);
  for (const UavFrame& u : uavs) {
    buf.put(u.x);
    buf.put(u.y);
    buf.put(u.z);
    buf.put(u.heading);
    buf.put(u.leader);
    buf.put(u.engaged);
    buf.put(static_cast<std::uint8_t>(u.phase));
    buf.put(static_cast<std::uint8_t>(u.role));
    buf.put(std::uint16_t{0});
  }
  for (const TargetFrame& t : targets) {
    buf.put(t.x);
    buf.put(t.y);
    buf.put(t.heading);
    buf.put(t.value);
  }
  for (const ObstacleFrame& o : obstacles) {
    buf.put(o.x);
    buf.put(o.y);
    buf.put(o.z);
    buf.put(o.heading);
  }
  f_.record(std::as_bytes(std::span(buf.data(), buf.size())));
  ++frames_;
}

void TrajectoryFile::close() {
  if (!f_.is_open()) return;
  f_.flush();
  // After a failure the file was cut back to its last whole frame (or to nothing, when the
  // header itself did not fit): the header counts what is there.
  const std::uint64_t size = f_.size();
  if (size >= header_bytes_) {
    const std::uint64_t whole = std::min(frames_, (size - header_bytes_) / frame_bytes_);
    f_.patch(kFrameCountOffset, std::as_bytes(std::span(&whole, 1)));
  }
  f_.close();
}

}  // namespace uavwarp::uav
