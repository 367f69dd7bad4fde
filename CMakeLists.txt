cmake_minimum_required(VERSION 3.25)
project(uavwarp VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(UAVWARP_BUILD_TESTS "Build the GoogleTest suite" ON)
option(UAVWARP_BUILD_BENCH "Build the Google Benchmark drivers" ON)
# The viewer test drives Debian's Chromium; the TSan preset turns it off (httplib and Chromium are
# not built with TSan, so its reports there would be about them, not us).
option(UAVWARP_BROWSER_TESTS "Run the viewer's browser test (needs node, npm ci, chromium)" ON)
set(UAVWARP_SANITIZE "" CACHE STRING "Sanitizers: empty, 'address' (ASan+UBSan) or 'thread'")

# The executable lands at the root of the build directory (build/uavwarp).
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

add_compile_options(-Wall -Wextra -Wpedantic -Wno-interference-size)
if(UAVWARP_SANITIZE STREQUAL "address")
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
elseif(UAVWARP_SANITIZE STREQUAL "thread")
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()

find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Boost 1.74 REQUIRED COMPONENTS fiber context)
find_package(cereal REQUIRED)
find_package(toml11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
# Runs across processes (mpirun): on by default when CMake finds MPI; the one-process build
# works without it.
find_package(MPI COMPONENTS CXX QUIET)
option(UAVWARP_MPI "Build runs across processes with MPI (mpirun)" ${MPI_CXX_FOUND})
if(UAVWARP_MPI)
  find_package(MPI REQUIRED COMPONENTS CXX)
endif()

include(GNUInstallDirs)
add_subdirectory(kernel)
add_subdirectory(model)
add_subdirectory(tools)

if(UAVWARP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(UAVWARP_BUILD_BENCH)
  add_subdirectory(bench)
endif()
