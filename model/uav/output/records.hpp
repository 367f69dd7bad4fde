// Committed-only output records: what actors emit through ctx.emit and the model turns into
// files in on_commit (in committed-event order, on one thread).
#pragma once

#include <array>
#include <cstdint>

#include "uav/common/messages.hpp"
#include "uavwarp/event.hpp"

namespace uavwarp::uav {

enum Channel : ChannelId {
  kUavFrameChannel = 1,
  kUavEventChannel,
  kTargetFrameChannel,
  kTargetEventChannel,
  kObstacleFrameChannel,
  kCollisionChannel,
  kExternalFrameChannel,  // an external vehicle's position (UavFrame, uav = its UAV index)
  kFeedChannel,  // to an external vehicle: FeedOutHeader, then its body (feed/feed_protocol.hpp)
};

// What the simulation hands an external vehicle once it has committed: a sensor report
// (SensorReport follows), a radio message
// (RadioPayload follows), one part of its route (RouteReply follows) or an ABS clearance
// (FeedClearance follows).
enum class FeedOutKind : std::uint16_t { report = 1, radio = 2, route = 3, clearance = 4 };
struct FeedClearance {
  FeedAsk what;  // takeoff or landing
  std::uint32_t uav;
};
struct FeedOutHeader {
  std::uint32_t vehicle;
  FeedOutKind kind;
  std::uint16_t pad = 0;
};

enum class Phase : std::uint8_t { await_route, await_takeoff, mission, holding, landed };
enum class Role : std::uint8_t { none, leader, member };

struct UavFrame {
  std::uint32_t uav;
  Phase phase;
  Role role;
  std::uint16_t pad = 0;
  std::int32_t leader;   // team leader's UAV index, or -1
  std::int32_t engaged;  // target being approached or consumed, or -1
  float x, y, z, heading;
};

enum class UavEventKind : std::uint8_t {
  takeoff_request,
  takeoff,
  landing_request,
  landed,
  served
};
struct UavEvent {
  std::uint32_t uav;
  UavEventKind kind;
  std::uint8_t pad[3] = {};
  std::int32_t target;  // served: the target whose service ended
};

struct TargetFrame {
  std::uint32_t target;
  float x, y, heading, value;
};

enum class TargetEventKind : std::uint8_t { found, consumed, emptied };
struct TargetEvent {
  std::uint32_t target;
  TargetEventKind kind;
  std::uint8_t server_count;
  std::uint16_t pad = 0;
  std::uint32_t in_range;
  std::uint32_t finder;
  double amount;  // value consumed in this step
  double value_after;
  std::array<std::uint32_t, kMaxServers> servers;
};

struct ObstacleFrame {
  std::uint32_t obstacle;
  float x, y, z, heading;
};

struct CollisionRecord {
  std::uint32_t uav;
  std::uint32_t obstacle;
  double distance;  // horizontal distance at the closest point of the last second
};

}  // namespace uavwarp::uav
