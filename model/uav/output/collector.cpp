#include "uav/output/collector.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <sstream>
#include <stdexcept>

#include <cereal/archives/portable_binary.hpp>
#include <cereal/types/map.hpp>
#include <cereal/types/set.hpp>
#include <cereal/types/utility.hpp>

#include "uavwarp/checkpoint.hpp"

namespace uavwarp::uav {
Collector::Collector(const Scenario& sc)
    : sc_(sc),
      uavs_(sc.layout.uavs),
      targets_(sc.layout.targets),
      interval_(sc.p.output.trajectory_interval) {
  for (std::uint32_t i = 0; i < sc.layout.uavs; ++i) {
    const Vec2 b = sc.bases[sc.uav_base[i]];
    uav_frames_.push_back(UavFrame{i, Phase::await_route, Role::none, 0, -1, -1,
                                   static_cast<float>(b.x), static_cast<float>(b.y), 0.0f, 0.0f});
  }
  for (std::uint32_t j = 0; j < sc.layout.targets; ++j) {
    const TargetSpec& t = sc.targets[j];
    targets_[j].value = sc.p.targets.value;
    target_frames_.push_back(TargetFrame{j, static_cast<float>(t.pos.x),
                                         static_cast<float>(t.pos.y), static_cast<float>(t.heading),
                                         static_cast<float>(sc.p.targets.value)});
  }
  for (std::uint32_t k = 0; k < sc.layout.obstacles(); ++k) {
    if (k < sc.layout.towers) {
      const TowerSpec& t = sc.towers[k];
      obstacle_frames_.push_back(
          ObstacleFrame{k, static_cast<float>(t.pos.x), static_cast<float>(t.pos.y), 0.0f, 0.0f});
    } else {
      const AircraftSpec& a = sc.aircraft[k - sc.layout.towers];
      obstacle_frames_.push_back(
          ObstacleFrame{k, static_cast<float>(a.start.x), static_cast<float>(a.start.y),
                        static_cast<float>(a.start.z), static_cast<float>(a.heading)});
    }
  }
}

void Collector::open(const std::string& dir, OutputStatus& status) {
  if (dir.empty()) return;
  writing_ = true;
  utility_.open(dir + "/utility.csv", status);
  utility_.record(
      std::string_view("time,utility,targets_found,targets_emptied,uavs_airborne,uavs_landed\n"));
  collisions_.open(dir + "/collisions.csv", status);
  collisions_.record(std::string_view("time,uav,obstacle,kind,distance_ft,new_episode\n"));
  if (sc_.p.output.trajectory) traj_.open(dir + "/trajectory.bin", sc_, interval_, status);
}

double Collector::utility_total() const {
  double u = 0;
  for (const TargetResult& t : targets_) u += sc_.p.targets.value - t.value;
  return u;
}

void Collector::write_row(double second) {
  std::uint32_t found = 0, emptied = 0, airborne = 0, landed = 0;
  for (const TargetResult& t : targets_) {
    found += t.found >= 0;
    emptied += t.emptied >= 0;
  }
  for (const UavFrame& f : uav_frames_) {
    airborne += f.phase == Phase::mission || f.phase == Phase::holding;
    landed += f.phase == Phase::landed;
  }
  const double u = utility_total();
  const double total = sc_.p.targets.value * static_cast<double>(targets_.size());
  // Rows, not records: a row sums the targets in index order, so the crossing does not depend
  // on the order of records within a time.
  if (t50_ < 0 && total > 0 && u >= 0.5 * total) t50_ = second;
  if (t90_ < 0 && total > 0 && u >= 0.9 * total) t90_ = second;
  digest_.add(second).add(u).add(std::uint64_t{found}).add(std::uint64_t{emptied});
  utility_.printf("%.10g,%.10g,%u,%u,%u,%u\n", second, u, found, emptied, airborne, landed);
}

void Collector::flush_collisions() {
  std::sort(pending_collisions_.begin(), pending_collisions_.end(),
            [](const CollisionRecord& a, const CollisionRecord& b) {
              return a.uav != b.uav ? a.uav < b.uav : a.obstacle < b.obstacle;
            });
  for (const CollisionRecord& c : pending_collisions_) {
    auto [it, fresh] = last_collision_.try_emplace({c.uav, c.obstacle}, pending_time_);
    const bool episode = fresh || pending_time_ - it->second > sc_.dt() * 1.5;
    it->second = pending_time_;
    episodes_ += episode;
    ++collision_slices_;
    digest_.add(pending_time_).add(std::uint64_t{c.uav}).add(std::uint64_t{c.obstacle});
    collisions_.printf("%.10g,%u,%u,%s,%.3f,%d\n", pending_time_, c.uav, c.obstacle,
                       c.obstacle < sc_.layout.towers ? "tower" : "aircraft", c.distance,
                       episode ? 1 : 0);
  }
  pending_collisions_.clear();
}

// Rows and frames whose time window has closed before `t`.
void Collector::advance(double t) {
  if (pending_time_ >= 0 && t > pending_time_) flush_collisions();
  while (static_cast<double>(next_row_) + 1.0 <= t) write_row(static_cast<double>(next_row_++));
  while (static_cast<double>(next_frame_) * interval_ + sc_.dt() <= t) {
    if (traj_.is_open())
      traj_.write_frame(next_frame_ * interval_, uav_frames_, target_frames_, obstacle_frames_);
    ++next_frame_;
  }
}

void Collector::on_record(const OutputRecord& r) {
  const double t = r.key.time;
  advance(t);
  last_time_ = std::max(last_time_, t);
  switch (r.channel) {
    case kUavFrameChannel: {
      const auto& f = r.as<UavFrame>();
      uav_frames_[f.uav] = f;
      break;
    }
    case kUavEventChannel: {
      const auto& e = r.as<UavEvent>();
      UavResult& u = uavs_[e.uav];
      switch (e.kind) {
        case UavEventKind::takeoff_request:
          u.t_request = t;
          break;
        case UavEventKind::takeoff:
          u.t_takeoff = t;
          break;
        case UavEventKind::landing_request:
          u.t_land_request = t;
          break;
        case UavEventKind::landed:
          u.t_landed = t;
          break;
        case UavEventKind::served:
          ++u.served;
          break;
      }
      break;
    }
    case kTargetFrameChannel: {
      const auto& f = r.as<TargetFrame>();
      target_frames_[f.target] = f;
      break;
    }
    case kTargetEventChannel: {
      const auto& e = r.as<TargetEvent>();
      TargetResult& tr = targets_[e.target];
      if (e.kind == TargetEventKind::found && tr.found < 0) {
        tr.found = t;
        tr.finder = e.finder;
      } else if (e.kind == TargetEventKind::consumed) {
        tr.value = e.value_after;
        tr.servers.insert(e.servers.begin(), e.servers.begin() + e.server_count);
      } else if (e.kind == TargetEventKind::emptied && tr.emptied < 0) {
        tr.emptied = t;
      }
      break;
    }
    case kObstacleFrameChannel: {
      const auto& f = r.as<ObstacleFrame>();
      obstacle_frames_[f.obstacle] = f;
      break;
    }
    case kCollisionChannel:
      pending_time_ = t;
      pending_collisions_.push_back(r.as<CollisionRecord>());
      break;
    default:
      break;
  }
}

void Collector::close_interrupted() {
  utility_.close();
  collisions_.close();
  traj_.close();
}

void Collector::finish() {
  advance(std::floor(last_time_) + 1.0);
  flush_collisions();
  for (const UavResult& u : uavs_)
    digest_.add(u.t_request).add(u.t_takeoff).add(u.t_landed).add(std::uint64_t{u.served});
  for (const TargetResult& t : targets_) {
    digest_.add(t.found).add(t.emptied).add(t.value).add(static_cast<std::uint64_t>(t.finder));
    for (std::uint32_t s : t.servers) digest_.add(std::uint64_t{s});
  }
  utility_.close();
  collisions_.close();
  traj_.close();
}

}  // namespace uavwarp::uav

namespace uavwarp::uav {
namespace {

// A vector of trivially copyable records whose length the scenario fixes (frames) or that grows
// (the collisions of the time in progress), as its count and bytes.
template <class Archive, class T>
void records(Archive& ar, std::vector<T>& v, bool fixed) {
  static_assert(std::is_trivially_copyable_v<T>);
  std::uint64_t n = v.size();
  ar(n);
  if constexpr (Archive::is_loading::value) {
    if (fixed && n != v.size())
      throw CheckpointError("the checkpoint's output state holds " + std::to_string(n) +
                            " records where this scenario has " + std::to_string(v.size()));
    if (n > (std::uint64_t{1} << 32)) throw CheckpointError("corrupt output state");
    v.resize(n);
  }
  if (n != 0) ar(cereal::binary_data(v.data(), n * sizeof(T)));
}

}  // namespace

template <class Archive>
void Collector::state_fields(Archive& ar) {
  std::uint64_t n = uavs_.size();
  ar(n);
  if (n != uavs_.size()) throw CheckpointError("the checkpoint's output state is of another fleet");
  for (UavResult& u : uavs_) ar(u.t_request, u.t_takeoff, u.t_land_request, u.t_landed, u.served);
  n = targets_.size();
  ar(n);
  if (n != targets_.size())
    throw CheckpointError("the checkpoint's output state is of other targets");
  for (TargetResult& t : targets_) ar(t.found, t.finder, t.emptied, t.value, t.servers);
  records(ar, uav_frames_, true);
  records(ar, target_frames_, true);
  records(ar, obstacle_frames_, true);
  records(ar, pending_collisions_, false);
  ar(pending_time_, last_collision_, episodes_, collision_slices_, last_time_, t50_, t90_,
     next_row_, next_frame_);
}

std::vector<std::byte> Collector::checkpoint() {
  std::ostringstream out;
  {
    cereal::PortableBinaryOutputArchive ar(out);
    state_fields(ar);
    std::uint64_t digest = digest_.value(), frames = traj_.frames();
    std::uint64_t utility = 0, collisions = 0, trajectory = 0;
    if (writing_) {
      utility_.sync();
      collisions_.sync();
      utility = utility_.size();
      collisions = collisions_.size();
      trajectory = traj_.checkpoint();
    }
    ar(digest, writing_, utility, collisions, trajectory, frames);
  }
  const std::string s = out.str();
  const auto* p = reinterpret_cast<const std::byte*>(s.data());
  return {p, p + s.size()};
}

void Collector::resume(const std::string& dir, std::span<const std::byte> saved,
                       OutputStatus& status) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(saved.data()), saved.size()));
  std::uint64_t digest = 0, frames = 0, utility = 0, collisions = 0, trajectory = 0;
  bool wrote = false;
  try {
    cereal::PortableBinaryInputArchive ar(in);
    state_fields(ar);
    ar(digest, wrote, utility, collisions, trajectory, frames);
  } catch (const CheckpointError&) {
    throw;
  } catch (const std::exception&) {
    throw CheckpointError("the checkpoint's output state is cut short");
  }
  digest_ = Digest::resume(digest);
  if (dir.empty()) return;
  if (!wrote)
    throw CheckpointError("the checkpoint was taken of a run that wrote no output directory");
  writing_ = true;
  utility_.reopen(dir + "/utility.csv", utility, status);
  collisions_.reopen(dir + "/collisions.csv", collisions, status);
  if (sc_.p.output.trajectory)
    traj_.reopen(dir + "/trajectory.bin", sc_, trajectory, frames, status);
}

}  // namespace uavwarp::uav
