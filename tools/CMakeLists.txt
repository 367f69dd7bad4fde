find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

find_package(CLI11 2 REQUIRED CONFIG)

add_executable(uavwarp uavwarp.cpp cli.cpp sweep.cpp view.cpp compare.cpp)
target_link_libraries(uavwarp PRIVATE uavwarp::model uavwarp::kernel PkgConfig::HTTPLIB
                                      nlohmann_json::nlohmann_json CLI11::CLI11)
# The viewer's assets are served from the source tree (tools/viewer), where 'npm ci' vendors its
# npm packages; --assets or UAVWARP_VIEWER_DIR points elsewhere.
target_compile_definitions(uavwarp PRIVATE UAVWARP_VIEWER_DIR="${CMAKE_CURRENT_SOURCE_DIR}/viewer")
# 'uavwarp compare' draws its figure with tools/plot_compare.py from the source tree.
target_compile_definitions(uavwarp PRIVATE UAVWARP_TOOLS_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
install(TARGETS uavwarp RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
