#include "uav/common/messages.hpp"

namespace uavwarp::uav {

std::string_view message_kind_name(MsgType type) {
  switch (type) {
    case kTickMsg:
      return "tick";
    case kRouteRequestMsg:
      return "route_request";
    case kRouteReplyMsg:
      return "route_reply";
    case kTakeoffRequestMsg:
      return "takeoff_request";
    case kTakeoffClearMsg:
      return "takeoff_clear";
    case kLandingRequestMsg:
      return "landing_request";
    case kLandingClearMsg:
      return "landing_clear";
    case kSensorRegisterMsg:
      return "sensor_register";
    case kSensorReportMsg:
      return "sensor_report";
    case kTargetUpdateMsg:
      return "target_update";
    case kBrokerRegisterMsg:
      return "broker_register";
    case kRadioSendMsg:
      return "radio_send";
    case kRadioDeliverMsg:
      return "radio_deliver";
    case kFlushMsg:
      return "flush";
    case kMissionCompleteMsg:
      return "mission_complete";
    case kFeedHelloMsg:
      return "feed_hello";
    case kFeedStateMsg:
      return "feed_state";
    case kFeedRadioMsg:
      return "feed_radio";
    case kFeedLeaveMsg:
      return "feed_leave";
    case kFeedRequestMsg:
      return "feed_request";
    case kVehicleLostMsg:
      return "vehicle_lost";
    default:
      return {};
  }
}

std::string_view radio_kind_name(RadioKind k) {
  switch (k) {
    case RadioKind::found:
      return "found";
    case RadioKind::resolve:
      return "resolve";
    case RadioKind::cfp:
      return "cfp";
    case RadioKind::bid:
      return "bid";
    case RadioKind::award:
      return "award";
    case RadioKind::reject:
      return "reject";
    case RadioKind::report:
      return "report";
    case RadioKind::secede:
      return "secede";
    case RadioKind::revoke:
      return "revoke";
    case RadioKind::exchange:
      return "exchange";
    default:
      return {};
  }
}

}  // namespace uavwarp::uav
