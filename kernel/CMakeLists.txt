add_library(uavwarp_kernel
  src/run.cpp
  src/config.cpp
  src/config_text.cpp
  src/read_run_options.cpp
  src/string_literal.cpp
  src/output.cpp
  src/sequential.cpp
  src/lockstep.cpp
  src/optimistic.cpp
)
add_library(uavwarp::kernel ALIAS uavwarp_kernel)
target_include_directories(uavwarp_kernel
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(uavwarp_kernel
  PUBLIC cereal::cereal Threads::Threads
  PRIVATE toml11::toml11 nlohmann_json::nlohmann_json)
