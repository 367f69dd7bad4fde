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
inline constexpr std::size_t kMaxPending = 8;   // a leader's targets not yet offered or awarded
inline constexpr std::size_t kMaxBids = 12;     // bids one call collects
inline constexpr std::size_t kMaxMembers = 16;  // a leader's outstanding (member, target) awards
inline constexpr std::size_t kMaxHeld = 6;      // targets one UAV has committed to serve
inline constexpr std::size_t kMaxCallsIn = 4;   // calls for proposals heard in one slice
inline constexpr std::size_t kMaxAwardsIn = 8;  // awarded targets heard in one slice
inline constexpr std::size_t kMaxRevokesIn = 4;

// What the metrics report of the Contract Net (counted where it happens, so only committed
// events count).
struct TeamCounters {
  std::uint32_t calls = 0, bids = 0, awards = 0, declines = 0, reassignments = 0, decommits = 0,
                secessions = 0;
};

struct TeamState {
  Role role = Role::none;  // as the viewer shows it: leader, member of `leader`'s team, or none
  std::uint32_t leader = 0;
  // ---- as a server: the targets this UAV has committed to, each with the leader that gave it
  // (itself for its own), the number of UAVs sent to it, and when it was taken
  std::uint8_t held_count = 0;
  std::array<std::uint32_t, kMaxHeld> held{}, held_leader{};
  std::array<std::uint8_t, kMaxHeld> held_servers{};
  // ---- heard since the last tick
  std::uint8_t calls_in = 0;
  std::array<std::uint32_t, kMaxCallsIn> call_leader{};
  std::array<std::uint8_t, kMaxCallsIn> call_count{};
  std::array<std::array<TargetInfo, kMaxRadioItems>, kMaxCallsIn> call_items{};
  std::uint8_t awards_in = 0;
  std::array<std::uint32_t, kMaxAwardsIn> award_leader{}, award_target{};
  std::array<std::uint8_t, kMaxAwardsIn> award_servers{};
  std::uint8_t revokes_in = 0;
  std::array<std::uint32_t, kMaxRevokesIn> revoke_leader{}, revoke_target{};
  // ---- as a bidder: the calls answered lately (an award for a call answered longer ago than
  // team.award_timeout is stale and declined)
  std::array<std::uint32_t, kMaxCallsIn> bid_leader{};
  std::array<double, kMaxCallsIn> bid_time{-1.0, -1.0, -1.0, -1.0};
  // ---- as a leader
  bool leading = false;
  bool reopen = false;           // leveled: a member became free; reconsider the assignment
  double cfp_deadline = -1;      // < 0: no call outstanding
  double last_cfp = -1e300;      // the last call with anything up for bids
  double last_refresh = -1e300;  // the last call at all (reservations expire without one)
  std::uint8_t pending_count = 0;
  std::array<std::uint32_t, kMaxPending> pending{};
  // the targets of the outstanding call: who holds each now (kNobody: no one) and when that
  // holder was expected to reach it
  std::uint8_t announced_count = 0;
  std::array<std::uint32_t, kMaxRadioItems> announced{}, announced_holder{};
  std::array<double, kMaxRadioItems> announced_arrival{};
  // bids: where each bidder is, where and when (s after the bid) it is free, its free places,
  // and which of the announced targets it bids on
  std::uint8_t bid_count = 0;
  std::array<std::uint32_t, kMaxBids> bidder{};
  std::array<Vec2, kMaxBids> bid_pos{}, bid_free_pos{};
  std::array<float, kMaxBids> bid_free_time{};
  std::array<std::uint8_t, kMaxBids> bid_slots{};
  std::array<std::uint16_t, kMaxBids> bid_mask{};
  // outstanding awards, with the arrival the award was based on
  std::uint8_t member_count = 0;
  std::array<std::uint32_t, kMaxMembers> member{}, member_target{};
  std::array<double, kMaxMembers> member_arrival{};
  TeamCounters counts;
};

// uav.exchange_on_meeting: the UAVs in the previous radar picture (a UAV not among them is a
// new neighbour) and the new neighbours not yet told.
inline constexpr std::size_t kMaxNeighbours = 16;
struct Neighbours {
  std::uint8_t count = 0, met_count = 0;
  std::array<std::uint32_t, kMaxNeighbours> ids{}, met{};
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
  // External vehicles (feed/): how often this UAV's radar saw one, and radio messages from them.
  std::uint32_t external_sightings = 0, external_heard = 0;
  TeamState team;
  Neighbours neighbours;
  SendCounters sent;
};
static_assert(std::is_trivially_copyable_v<UavState>);

}  // namespace uavwarp::uav
