// Everything about one UAV that changes during the run, by module. Trivially copyable, so the
// kernel saves it by memcpy.
#pragma once

#include <array>
#include <cstdint>
#include <type_traits>

#include "uav/common/counters.hpp"
#include "uav/common/messages.hpp"
#include "uav/modules/kinematics.hpp"
#include "uav/modules/knowledge.hpp"
#include "uav/output/records.hpp"
#include "uav/scenario/routes.hpp"

namespace uavwarp::uav {

// Global control: the waypoints the GCS gave, and where we are along them.
struct GlobalControl {
  std::uint16_t route_len = 0, route_received = 0, next = 0;
  std::array<Vec2, kMaxRoute> route{};
};

// Trajectory planning: local waypoints inserted in front of the global ones.
struct LocalPlan {
  bool resume_set = false;  // where the route was left to serve a target
  Vec2 resume;
  bool avoid_set = false;  // a detour around a tower
  Vec2 avoid;
  std::uint32_t avoid_tower = 0;
  double alt_override = 0;  // an altitude change to pass a mobile obstacle
  double alt_until = -1;
};

// The latest radar picture of obstacles (targets go to the knowledge table).
inline constexpr std::size_t kMaxObstaclesSeen = 16;
struct ObstaclePicture {
  double obs_time = -1;
  std::uint32_t count = 0;
  std::array<Contact, kMaxObstaclesSeen> items{};
};

// The team (Contract Net) strategy's protocol state.
inline constexpr std::size_t kMaxPending = 8;
inline constexpr std::size_t kMaxBids = 12;
inline constexpr std::size_t kMaxMembers = 16;
inline constexpr std::size_t kMaxAwardsIn = 4;
struct TeamState {
  Role role = Role::none;
  std::uint32_t leader = 0;
  // as a bidder
  bool bid_pending = false;
  std::uint32_t bid_leader = 0;
  double bid_deadline = 0;
  bool rejected = false;
  // the call for proposals heard since the last tick (lowest leader id wins)
  bool cfp_heard = false;
  std::uint32_t cfp_leader = 0;
  std::uint8_t cfp_count = 0;
  std::array<TargetInfo, kMaxRadioItems> cfp_items{};
  std::uint8_t awards_in = 0;
  std::array<std::uint32_t, kMaxAwardsIn> award_leader{}, award_target{};
  // as a leader
  double cfp_deadline = -1;  // < 0: no call outstanding
  double last_cfp = -1e300;
  std::uint8_t pending_count = 0;  // targets the team still has to assign
  std::array<std::uint32_t, kMaxPending> pending{};
  std::uint8_t announced_count = 0;  // the targets of the outstanding call
  std::array<std::uint32_t, kMaxPending> announced{};
  std::uint8_t bid_count = 0;
  std::array<std::uint32_t, kMaxBids> bidder{};
  std::array<std::array<float, kMaxPending>, kMaxBids> bid_cost{};
  std::uint8_t member_count = 0;
  std::array<std::uint32_t, kMaxMembers> member{}, member_target{};
};

struct UavState {
  Phase phase = Phase::await_route;
  Pose pose;
  double t_request = -1, t_takeoff = -1, t_land_request = -1, t_landed = -1;
  GlobalControl global;
  LocalPlan plan;
  ObstaclePicture obstacles;
  Knowledge known;
  double last_report = -1;  // observation time of the newest sensor report
  std::int32_t engaged = -1;
  double engaged_since = 0;
  std::uint32_t served = 0;  // services completed
  std::uint32_t radio_seq = 0;
  std::uint32_t contacts_dropped = 0;
  TeamState team;
  SendCounters sent;
};
static_assert(std::is_trivially_copyable_v<UavState>);

}  // namespace uavwarp::uav
