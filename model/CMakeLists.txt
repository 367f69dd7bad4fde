add_library(uavwarp_model
  registry.cpp
  phold/phold.cpp
)
add_library(uavwarp::model ALIAS uavwarp_model)
target_include_directories(uavwarp_model PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(uavwarp_model PUBLIC uavwarp::kernel Eigen3::Eigen)
