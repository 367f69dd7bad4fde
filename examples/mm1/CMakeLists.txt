# A model built against an installed uavwarp, outside its source tree:
#   cmake -S examples/mm1 -B build-mm1 -DCMAKE_PREFIX_PATH=/path/to/prefix
cmake_minimum_required(VERSION 3.25)
project(uavwarp_example_mm1 CXX)

# The public headers use concepts and requires-clauses.
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(uavwarp 0.1 REQUIRED)
find_package(GTest REQUIRED)

# The model once, for the program and the test.
add_library(mm1_model STATIC mm1.cpp)
target_compile_options(mm1_model PRIVATE -Wall -Wextra -Wpedantic)
target_link_libraries(mm1_model PUBLIC uavwarp::kernel)

# The uavwarp command line over this model (uavwarp::cli).
add_executable(mm1 main.cpp)
target_compile_options(mm1 PRIVATE -Wall -Wextra -Wpedantic)
target_link_libraries(mm1 PRIVATE mm1_model uavwarp::cli)

enable_testing()
add_executable(mm1_tests test_mm1.cpp)
target_compile_options(mm1_tests PRIVATE -Wall -Wextra -Wpedantic)
target_link_libraries(mm1_tests PRIVATE mm1_model GTest::gtest_main)
target_compile_definitions(mm1_tests PRIVATE MM1_BIN="$<TARGET_FILE:mm1>"
                                             MM1_CONFIG="${CMAKE_CURRENT_SOURCE_DIR}/mm1.toml")
add_dependencies(mm1_tests mm1)
include(GoogleTest)
gtest_discover_tests(mm1_tests DISCOVERY_TIMEOUT 30)
