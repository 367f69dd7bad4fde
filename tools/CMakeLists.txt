find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

find_package(CLI11 2 REQUIRED CONFIG)

# The command line as a library (public header include/uavwarp/cli.hpp): run, validate, compare
# and view over whatever models a main() registers. Installed as uavwarp::cli.
add_library(uavwarp_cli cli_main.cpp checkpoint_dir.cpp command_line.cpp compare.cpp view.cpp)
add_library(uavwarp::cli ALIAS uavwarp_cli)
set_target_properties(uavwarp_cli PROPERTIES EXPORT_NAME cli OUTPUT_NAME uavwarp_cli)
target_include_directories(uavwarp_cli
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(uavwarp_cli PUBLIC uavwarp::kernel
  PRIVATE PkgConfig::HTTPLIB nlohmann_json::nlohmann_json CLI11::CLI11)
# The viewer's assets and compare's plotting script: in the source tree (where 'npm ci' vendors
# the viewer's npm packages) for this build; an installed program looks in PREFIX/share/uavwarp
# when the source tree is not there. --assets or UAVWARP_VIEWER_DIR points elsewhere.
target_compile_definitions(uavwarp_cli PRIVATE
  UAVWARP_VIEWER_DIR="${CMAKE_CURRENT_SOURCE_DIR}/viewer"
  UAVWARP_TOOLS_DIR="${CMAKE_CURRENT_SOURCE_DIR}")

add_executable(uavwarp main.cpp sweep.cpp)
target_link_libraries(uavwarp PRIVATE uavwarp::cli uavwarp::model uavwarp::kernel
                                      nlohmann_json::nlohmann_json CLI11::CLI11)

install(TARGETS uavwarp RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS uavwarp_cli EXPORT uavwarpTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(FILES include/uavwarp/cli.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/uavwarp)
install(FILES plot_compare.py DESTINATION ${CMAKE_INSTALL_DATADIR}/uavwarp)
install(DIRECTORY viewer/src DESTINATION ${CMAKE_INSTALL_DATADIR}/uavwarp/viewer)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/viewer/node_modules/uplot/dist)
  install(DIRECTORY viewer/node_modules/uplot/dist
          DESTINATION ${CMAKE_INSTALL_DATADIR}/uavwarp/viewer/node_modules/uplot)
endif()
