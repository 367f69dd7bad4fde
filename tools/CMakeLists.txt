add_executable(uavwarp uavwarp.cpp sweep.cpp)
target_link_libraries(uavwarp PRIVATE uavwarp::model uavwarp::kernel)
