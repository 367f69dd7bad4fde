# The plotting scripts (tools/plot_sweep.py, tools/profile_report.py) on output of the real
# binary: a tiny sweep of configs/small.toml and a short optimistic PHOLD run with --profile.
# Debian's python3-matplotlib lives in /usr/bin/python3, whatever python3 is first on PATH.
# Not in the sanitizer builds: the scripts are Python, and the runs they make are the release
# build's (the binary's own paths are covered by the other tests there).
if(UAVWARP_SANITIZE)
  return()
endif()
add_test(NAME plots
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_plots.py
          --uavwarp $<TARGET_FILE:uavwarp> --source ${PROJECT_SOURCE_DIR})
set_tests_properties(plots PROPERTIES LABELS "plots;python" TIMEOUT 300)
