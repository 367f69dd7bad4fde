// The model's spatial partitioner (kernel.partition = "model"): actors are ordered along a
// Hilbert curve through the places they spend the run (a UAV its sweep route, a cell its
// region) and cut into LPs of about equal expected load, so neighbours that message each other
// every slice mostly share an LP, and LP blocks per worker are spatially compact.
#pragma once

#include <vector>

#include "uav/scenario/scenario.hpp"
#include "uavwarp/event.hpp"

namespace uavwarp::uav {

std::vector<LpId> spatial_partition(const Scenario& sc, LpId lps);

}  // namespace uavwarp::uav
