// The run's results (all of them identical in every mode, thread and LP count and for every
// sensor/broker split) and their JSON forms: metrics.json holds only these; summary.json adds
// the seed, the effective configuration and the kernel statistics.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "uavwarp/run.hpp"

namespace uavwarp::uav {

using Counts = std::vector<std::pair<std::string, std::uint64_t>>;

struct Metrics {
  std::string strategy;
  bool count_uavs = true;
  std::uint32_t uavs = 0, targets = 0, uavs_landed = 0;
  double mnt = 0;  // mean navigation time of the target-free twin
  bool mnt_measured = false;
  double nt_mean = 0;  // mean NT_i of this run (a UAV still flying counts until the run end)
  double asc = 0;      // sum_i (NT_i - MNT) / n
  double mission_end = 0;
  std::uint32_t targets_found = 0, targets_emptied = 0;
  double utility_total = 0;
  std::uint64_t collisions = 0, collision_slices = 0;
  std::uint64_t services = 0;
  // The paper's goal is "to maximize the accumulated utility value within as short a time as
  // possible": when half and nine tenths of all targets' initial value had been consumed
  // (< 0: never).
  double time_to_50pct_utility = -1, time_to_90pct_utility = -1;
  double mean_uavs_per_target = 0;  // distinct UAVs that consumed a target, over those consumed
  Counts contract_net;              // calls, bids, awards, declines, reassignments, ...
  std::uint64_t contacts_dropped = 0, knowledge_evicted = 0;
  std::uint64_t trajectory_frames = 0;
  // feed.vehicles > 0: slots, then what ActorTotals counts of the external vehicles.
  std::uint32_t external_slots = 0;
  Counts external_vehicles;
  Counts messages_by_type;  // logical: a fan-out to several cells counts once
  Counts radio_messages_by_kind;
  Counts kernel_messages_by_type;  // every kernel message (depends on the split)
  std::uint64_t result_fingerprint = 0;
};

// The split-independent part: the text of metrics.json.
std::string metrics_json(const Metrics& m);
// metrics + seed + config + kernel statistics (stats may be null: the run's statistics are
// not known yet).
std::string summary_json(const Metrics& m, std::uint64_t seed, const std::string& config_listing,
                         const RunStats* stats);

}  // namespace uavwarp::uav
