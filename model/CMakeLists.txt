add_library(uavwarp_model
  registry.cpp
  phold/phold.cpp
  uav/abs.cpp
  uav/broker.cpp
  uav/collector.cpp
  uav/cooperative.cpp
  uav/gcs.cpp
  uav/kinematics.cpp
  uav/knowledge.cpp
  uav/messages.cpp
  uav/metrics.cpp
  uav/obstacle.cpp
  uav/params.cpp
  uav/partition.cpp
  uav/routes.cpp
  uav/scenario.cpp
  uav/sensor.cpp
  uav/sharing.cpp
  uav/target.cpp
  uav/team.cpp
  uav/trajectory.cpp
  uav/trajectory_file.cpp
  uav/uav.cpp
  uav/uav_model.cpp
)
add_library(uavwarp::model ALIAS uavwarp_model)
target_include_directories(uavwarp_model PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(uavwarp_model PUBLIC uavwarp::kernel Eigen3::Eigen PRIVATE nlohmann_json::nlohmann_json)
