# Every tests/test_*.cpp joins one GoogleTest binary; CTest sees each test case.
find_package(GTest REQUIRED)
include(GoogleTest)
file(GLOB UAVWARP_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(uavwarp_tests ${UAVWARP_TEST_SOURCES})
target_link_libraries(uavwarp_tests PRIVATE uavwarp::model uavwarp::kernel GTest::gtest GTest::gtest_main
  Boost::fiber Boost::context toml11::toml11 nlohmann_json::nlohmann_json)
# Tests may use kernel internals (pending set, pool) to test them directly.
target_include_directories(uavwarp_tests PRIVATE ${PROJECT_SOURCE_DIR}/kernel/src ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(uavwarp_tests PRIVATE
  UAVWARP_BIN="$<TARGET_FILE:uavwarp>"
  UAVWARP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(uavwarp_tests uavwarp)
gtest_discover_tests(uavwarp_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
# The plotting scripts in tools/ (Python, run by CTest).
add_subdirectory(plots)
# External vehicles over the feed, and replays of its recording (Python, run by CTest).
add_subdirectory(feed)
# Runs across processes, under mpirun.
add_subdirectory(mpi)
# The Simulation Viewer in headless Chromium.
add_subdirectory(viewer)
# The installed package, used by an outside project (examples/). Not under the sanitizers: the
# example is built as a plain outside project would be, and could not link a sanitized kernel.
if(UAVWARP_SANITIZE STREQUAL "")
  add_subdirectory(package)
endif()
