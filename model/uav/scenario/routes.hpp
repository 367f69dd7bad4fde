// The Ground Control System's route generator: default air routes (global waypoints) that
// together sweep the mission area.
//   segments - one boustrophedon over the whole mission area (lanes `lane_spacing` apart, along
//              y), cut into n consecutive pieces of equal length; UAV i flies piece i.
//   strips   - the mission area cut into n strips along x; UAV i sweeps strip i with its own
//              boustrophedon (lanes no more than `lane_spacing` apart).
// Every route ends at the UAV's air base.
#pragma once

#include <cstdint>
#include <vector>

#include "uav/common/geometry.hpp"
#include "uav/scenario/params.hpp"

namespace uavwarp::uav {

inline constexpr std::size_t kMaxRoute = 48;

// The sweep part of each UAV's route (without the return to base), in UAV order.
std::vector<std::vector<Vec2>> sweep_routes(const Rect& mission, RouteKind kind,
                                            double lane_spacing, std::uint32_t uavs);

}  // namespace uavwarp::uav
