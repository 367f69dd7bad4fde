// The trajectory planning module: picks this slice's steering point from the local waypoints
// (a tower detour, the engaged target's orbit, the point where the route was left) and the
// global ones, changes altitude to pass mobile obstacles, and hands the result to the physical
// process.
#pragma once

#include "uav/modules/uav_context.hpp"

namespace uavwarp::uav {

// Moves the UAV one slice. Returns true when it has just reached its air base at the end of
// its route with nothing left to serve (time to ask the ABS for landing).
bool plan_and_move(UavCtx& u);

// The steering point that passes the most pressing tower on the current leg P -> S (tangent to
// a circle of radius + 2 margins around it), or S when no known tower blocks the leg.
// `id` is set to the tower avoided, if any.
Vec2 avoid_towers(const Vec2& p, const Vec2& s, double altitude, const ObstaclePicture& seen,
                  double margin, std::int64_t& id);

}  // namespace uavwarp::uav
