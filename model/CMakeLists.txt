add_library(uavwarp_model
  registry.cpp
  phold/phold.cpp
  uav/actors/abs.cpp
  uav/actors/broker.cpp
  uav/actors/gcs.cpp
  uav/actors/obstacle.cpp
  uav/actors/sensor.cpp
  uav/actors/target.cpp
  uav/actors/uav.cpp
  uav/actors/external_vehicle.cpp
  uav/feed/feed_protocol.cpp
  uav/feed/feed_replay.cpp
  uav/feed/feed_server.cpp
  uav/common/messages.cpp
  uav/modules/kinematics.cpp
  uav/modules/knowledge.cpp
  uav/modules/trajectory.cpp
  uav/output/collector.cpp
  uav/output/metrics.cpp
  uav/output/share.cpp
  uav/output/trajectory_file.cpp
  uav/scenario/params.cpp
  uav/scenario/partition.cpp
  uav/scenario/routes.cpp
  uav/scenario/scenario.cpp
  uav/strategies/cooperative.cpp
  uav/strategies/sharing.cpp
  uav/strategies/team.cpp
  uav/uav_model.cpp
)
add_library(uavwarp::model ALIAS uavwarp_model)
target_include_directories(uavwarp_model PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(uavwarp_model PUBLIC uavwarp::kernel Eigen3::Eigen PRIVATE nlohmann_json::nlohmann_json)
