add_library(uavwarp_kernel
  src/run.cpp
  src/config.cpp
  src/model_factory.cpp
  src/check.cpp
  src/config_text.cpp
  src/read_run_options.cpp
  src/string_literal.cpp
  src/output.cpp
  src/sequential.cpp
  src/lockstep.cpp
  src/optimistic.cpp
  src/segmented.cpp
  src/rank_balance.cpp
  src/checkpoint.cpp
  src/external.cpp
  src/comm/launch.cpp
  src/comm/progress_thread.cpp
)
add_library(uavwarp::kernel ALIAS uavwarp_kernel)
set_target_properties(uavwarp_kernel PROPERTIES EXPORT_NAME kernel OUTPUT_NAME uavwarp_kernel)
# Its headers are C++20: an outside project gets the standard with the target.
target_compile_features(uavwarp_kernel PUBLIC cxx_std_20)

if(UAVWARP_MPI)
  target_sources(uavwarp_kernel PRIVATE src/comm/mpi_interconnect.cpp)
  target_link_libraries(uavwarp_kernel PUBLIC MPI::MPI_CXX)
  set(UAVWARP_HAVE_MPI 1)
else()
  set(UAVWARP_HAVE_MPI 0)
endif()

# The version, from project() in the top CMakeLists.txt only: uavwarp/version.hpp is generated.
configure_file(version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/include/uavwarp/version.hpp @ONLY)

target_include_directories(uavwarp_kernel
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
         $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(uavwarp_kernel
  PUBLIC cereal::cereal Threads::Threads
  PRIVATE toml11::toml11 nlohmann_json::nlohmann_json)

# `cmake --install build --prefix P`: the library, the public headers (kernel/include only:
# nothing under kernel/src is public) and the CMake package that find_package(uavwarp) reads.
include(CMakePackageConfigHelpers)
install(TARGETS uavwarp_kernel EXPORT uavwarpTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/uavwarp ${CMAKE_CURRENT_BINARY_DIR}/include/uavwarp
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
set(UAVWARP_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/uavwarp)
install(EXPORT uavwarpTargets NAMESPACE uavwarp:: DESTINATION ${UAVWARP_CMAKE_DIR})
configure_package_config_file(uavwarpConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/uavwarpConfig.cmake INSTALL_DESTINATION ${UAVWARP_CMAKE_DIR})
# 0.x: a minor version may break the API, so only the same 0.minor is compatible.
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/uavwarpConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/uavwarpConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/uavwarpConfigVersion.cmake
        DESTINATION ${UAVWARP_CMAKE_DIR})
