// The kernel's one spelling of "no time yet" and "never": every executor and part uses these.
#pragma once

#include <limits>

#include "uavwarp/event.hpp"

namespace uavwarp::detail {

inline constexpr Time kInf = std::numeric_limits<Time>::infinity();
inline constexpr EventKey kMinKey{-kInf, 0, 0, 0};  // below every event's key

}  // namespace uavwarp::detail
