// A feed's recording (feed.jsonl, written by FeedServer) read back as the inputs it gave, so that
// feed.replay re-runs a run with external vehicles without them (docs/feed.md).
#pragma once

#include <string>
#include <vector>

#include "uav/scenario/scenario.hpp"
#include "uavwarp/checkpoint.hpp"

namespace uavwarp::uav::feed {

// Every input of the recording at `path`, with its time and number. Throws ConfigError naming
// the file and line for a line that is not one FeedServer writes, a vehicle past feed.vehicles,
// or numbers out of order.
std::vector<PendingEvent> read_recording(const std::string& path, const Scenario& sc);

}  // namespace uavwarp::uav::feed
