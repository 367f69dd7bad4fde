// What a worker hands the commit thread for one GVT round: the output records its LPs committed
// (sorted by key) and its profile rows. Which round, and up to which GVT, the commit thread reads
// from the worker's slot.
#pragma once

#include <vector>

#include "commit/commit_merge.hpp"
#include "commit/profile_writer.hpp"

namespace uavwarp::detail {

struct Handoff {
  RecordBatch records;
  std::vector<ProfileRow> rows;
};

}  // namespace uavwarp::detail
