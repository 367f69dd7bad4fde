// Every message of the UAV model. All are trivially copyable (copied into pooled event storage);
// those with doubles or padding have a Cereal serialize() so the fingerprint digests fields, not
// padding, and only the used part of fixed-capacity arrays.
#pragma once

#include <array>
#include <cereal/types/common.hpp>
#include <cstdint>
#include <string_view>

#include "uav/common/geometry.hpp"
#include "uavwarp/event.hpp"

namespace uavwarp::uav {

enum MsgKind : MsgType {
  kTickMsg = 1,
  kRouteRequestMsg,
  kRouteReplyMsg,
  kTakeoffRequestMsg,
  kTakeoffClearMsg,
  kLandingRequestMsg,
  kLandingClearMsg,
  kSensorRegisterMsg,
  kSensorReportMsg,
  kTargetUpdateMsg,
  kBrokerRegisterMsg,
  kRadioSendMsg,
  kRadioDeliverMsg,
  kFlushMsg,
  kMissionCompleteMsg,
  kMsgKinds
};

std::string_view message_kind_name(MsgType type);

// An actor's own time-slice clock.
struct Tick {
  static constexpr MsgType kType = kTickMsg;
  std::uint32_t unused = 0;
};
// A Sensor Simulator or Active Broker cell's clock, half a slice after the movers'.
struct Flush {
  static constexpr MsgType kType = kFlushMsg;
  std::uint32_t unused = 0;
};

struct RouteRequest {
  static constexpr MsgType kType = kRouteRequestMsg;
  std::uint32_t uav = 0;
};

inline constexpr std::size_t kRouteChunk = 16;
// One part of a UAV's global waypoints (a route longer than a chunk comes in several parts).
struct RouteReply {
  static constexpr MsgType kType = kRouteReplyMsg;
  std::uint32_t uav = 0;
  std::uint16_t total = 0, offset = 0, count = 0;
  std::array<Vec2, kRouteChunk> waypoints{};
  template <class A>
  void serialize(A& a) {
    a(uav, total, offset, count);
    for (std::uint16_t i = 0; i < count; ++i) a(waypoints[i]);
  }
};

struct TakeoffRequest {
  static constexpr MsgType kType = kTakeoffRequestMsg;
  std::uint32_t uav = 0, base = 0;
};
struct TakeoffClear {
  static constexpr MsgType kType = kTakeoffClearMsg;
  std::uint32_t uav = 0;
};
struct LandingRequest {
  static constexpr MsgType kType = kLandingRequestMsg;
  std::uint32_t uav = 0, base = 0;
};
struct LandingClear {
  static constexpr MsgType kType = kLandingClearMsg;
  std::uint32_t uav = 0;
};

enum class ObjectKind : std::uint8_t { uav = 0, target = 1, tower = 2, aircraft = 3 };

// A position registration with a Sensor Simulator cell (one per cell within radar range).
struct Registration {
  static constexpr MsgType kType = kSensorRegisterMsg;
  enum Flags : std::uint8_t { kHome = 1, kPersistent = 2, kFound = 4 };
  ObjectKind kind = ObjectKind::uav;
  std::uint8_t flags = 0;
  std::uint32_t id = 0;  // index within its kind
  Vec3 pos;
  float vx = 0, vy = 0, vz = 0;
  float heading = 0;
  float value = 0;  // target: current value; obstacle: radius
  float aux = 0;    // tower: height; aircraft: half height
  template <class A>
  void serialize(A& a) {
    a(kind, flags, id, pos, vx, vy, vz, heading, value, aux);
  }
};

// One object in a sensor report.
struct Contact {
  ObjectKind kind = ObjectKind::uav;
  std::uint32_t id = 0;
  float x = 0, y = 0, z = 0, vx = 0, vy = 0;
  float value = 0, aux = 0;
  template <class A>
  void serialize(A& a) {
    a(kind, id, x, y, z, vx, vy, value, aux);
  }
};

// What a UAV's radar sees: the objects within radar range at obs_time, nearest first within
// each priority class (obstacles, then targets, then UAVs), at most kMaxContacts; `dropped`
// counts those left out.
inline constexpr std::size_t kMaxContacts = 64;
struct SensorReport {
  static constexpr MsgType kType = kSensorReportMsg;
  double obs_time = 0;
  std::uint16_t count = 0, dropped = 0;
  std::array<Contact, kMaxContacts> contacts{};
  template <class A>
  void serialize(A& a) {
    a(obs_time, count, dropped);
    for (std::uint16_t i = 0; i < count; ++i) a(contacts[i]);
  }
};

// The Sensor Simulator's verdict for one target: how many UAVs are within consumption range
// (n_j(t)), which ones (the lowest ids), and whether any radar sees it.
inline constexpr std::size_t kMaxServers = 8;
struct TargetUpdate {
  static constexpr MsgType kType = kTargetUpdateMsg;
  double obs_time = 0;
  std::uint32_t in_range = 0;
  std::uint32_t finder = 0;  // the UAV nearest to the target among those whose radar sees it
  std::uint8_t detected = 0;
  std::uint8_t server_count = 0;
  std::array<std::uint32_t, kMaxServers> servers{};
  template <class A>
  void serialize(A& a) {
    a(obs_time, in_range, finder, detected, server_count);
    for (std::uint8_t i = 0; i < server_count; ++i) a(servers[i]);
  }
};

struct BrokerRegistration {
  static constexpr MsgType kType = kBrokerRegisterMsg;
  std::uint32_t uav = 0;
  // Named, so that the bytes a broker cell keeps of it (and a checkpoint saves) are all set.
  std::uint32_t unused = 0;
  Vec3 pos;
  template <class A>
  void serialize(A& a) {
    a(uav, pos);
  }
};

// ---- radio content (carried by the Active Broker) ----

enum class RadioKind : std::uint8_t {
  found = 1,  // sharing: "I found and claim these targets"
  resolve,    // sharing: the lower-id claimant's decision on a doubly claimed target
  cfp,        // team: call for proposals
  bid,        // team: a member's costs for the announced targets
  award,      // team: the leader gives a target to a bidder
  reject,     // team: the leader turns a bidder down
  report,     // team: a member tells its leader of a new target
  secede,     // team: a member leaves (target consumed, or award declined or decommitted)
  revoke,     // team, leveled commitment: the leader takes an awarded target back
  exchange,   // uav.exchange_on_meeting: what a UAV knows, to a UAV it has just met
  kinds
};
std::string_view radio_kind_name(RadioKind k);

struct TargetInfo {
  std::uint32_t id = 0;
  float x = 0, y = 0, vx = 0, vy = 0;
  float value = 0;
  // found: the claimant's distance; cfp: kKept / kReopened / 0 (up for bids); award: the
  // number of UAVs sent; exchange: the claimant's id, or -1 (a float holds ids below 2^24)
  float cost = 0;
  template <class A>
  void serialize(A& a) {
    a(id, x, y, vx, vy, value, cost);
  }
};

inline constexpr std::uint32_t kBroadcast = 0xFFFFFFFFu;
inline constexpr std::size_t kMaxRadioItems = 8;
struct RadioPayload {
  RadioKind kind = RadioKind::found;
  std::uint8_t count = 0;
  std::uint32_t sender = 0;
  std::uint32_t seq = 0;            // sender's radio counter: the canonical order
  std::uint32_t dest = kBroadcast;  // one UAV, or every UAV in range
  std::uint32_t subject = 0;        // leader (team) / winner (resolve)
  std::array<TargetInfo, kMaxRadioItems> items{};
  template <class A>
  void serialize(A& a) {
    a(kind, count, sender, seq, dest, subject);
    for (std::uint8_t i = 0; i < count; ++i) a(items[i]);
  }
};

// A radio message reaches its receivers this long after it was sent: one slice to the broker
// cell, half a slice to its flush, one slice to the receiver.
inline constexpr double kRadioLatencySlices = 2.5;

struct RadioSend {
  static constexpr MsgType kType = kRadioSendMsg;
  Vec3 sender_pos;
  double range = 0;
  RadioPayload payload;
  template <class A>
  void serialize(A& a) {
    a(sender_pos, range, payload);
  }
};

struct RadioDeliver {
  static constexpr MsgType kType = kRadioDeliverMsg;
  RadioPayload payload;
  template <class A>
  void serialize(A& a) {
    a(payload);
  }
};

// ---- an external vehicle's inputs (feed/, actors/external_vehicle.hpp) ----
// Outside kMsgKinds: the actors' send counters (and so the summaries) are those of a run without
// a feed; inputs come from the feed (kernel: kExternalSender), never from an actor.
enum FeedMsgKind : MsgType {
  kFeedHelloMsg = 64,
  kFeedStateMsg,
  kFeedRadioMsg,
  kFeedLeaveMsg,
  kFeedRequestMsg,
  kVehicleLostMsg,  // from an external vehicle's actor to the ABS
};

// A vehicle connected and took this slot.
struct FeedHello {
  static constexpr MsgType kType = kFeedHelloMsg;
  std::uint32_t vehicle = 0;  // slot, 0..feed.vehicles-1
  std::uint32_t unused = 0;
};

enum class VehicleMode : std::uint8_t { mission = 0, holding = 1, landed = 2 };

// Where the vehicle says it is (its own clock's time, for the record only).
struct FeedState {
  static constexpr MsgType kType = kFeedStateMsg;
  double time = 0;
  Vec3 pos;
  float vx = 0, vy = 0, heading = 0;
  VehicleMode mode = VehicleMode::mission;
  template <class A>
  void serialize(A& a) {
    a(time, pos, vx, vy, heading, mode);
  }
};

// A message the vehicle broadcasts (or sends to one UAV) through the Active Broker. Its sender
// and seq are the vehicle's (set by its actor).
struct FeedRadio {
  static constexpr MsgType kType = kFeedRadioMsg;
  RadioPayload payload;
  template <class A>
  void serialize(A& a) {
    a(payload);
  }
};

// The vehicle asks the GCS for its route, or the ABS for a take-off or landing slot.
enum class FeedAsk : std::uint32_t { route = 1, takeoff = 2, landing = 3 };
struct FeedRequest {
  static constexpr MsgType kType = kFeedRequestMsg;
  FeedAsk what = FeedAsk::route;
  std::uint32_t unused = 0;
};

// The vehicle left: said bye, or was lost (its connection broke, or it broke the protocol).
struct FeedLeave {
  static constexpr MsgType kType = kFeedLeaveMsg;
  std::uint32_t lost = 0;  // 0: bye, 1: lost
  std::uint32_t unused = 0;
};

// An external vehicle was lost (its feed broke): the ABS handles it as a failed UAV.
struct VehicleLost {
  static constexpr MsgType kType = kVehicleLostMsg;
  std::uint32_t uav = 0;
  std::uint32_t unused = 0;
};

// The Air Base System tells every clocked actor that the last UAV has landed.
struct MissionComplete {
  static constexpr MsgType kType = kMissionCompleteMsg;
  std::uint32_t unused = 0;
};

}  // namespace uavwarp::uav
