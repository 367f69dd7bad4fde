// Partitioners: which LP holds which actor.
#pragma once

#include <cstdint>
#include <vector>

#include "uavwarp/event.hpp"

namespace uavwarp {

// Contiguous blocks of actor ids of (nearly) equal size.
std::vector<LpId> partition_block(std::uint64_t actors, LpId lps);
// Actor i goes to LP i % lps.
std::vector<LpId> partition_round_robin(std::uint64_t actors, LpId lps);

}  // namespace uavwarp
