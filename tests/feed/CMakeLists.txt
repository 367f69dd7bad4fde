# End to end: a run of configs/feed.toml paced at 20x real time, two reference vehicles
# (tools/feed_vehicle.py) flying in it over the feed, and replays of its recording in every mode.
# Debian's python3 in /usr/bin, whatever python3 is first on PATH (the test needs only its
# standard library).
# Unlike the plots, also in the sanitizer builds: this is the binary's own feed server and
# replay under test, and the run is paced, so a slower build takes the same wall time.
add_test(NAME feed.vehicles
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_feed_vehicles.py
          --uavwarp $<TARGET_FILE:uavwarp> --source ${PROJECT_SOURCE_DIR})
set_tests_properties(feed.vehicles PROPERTIES LABELS "feed;python" TIMEOUT 300)
