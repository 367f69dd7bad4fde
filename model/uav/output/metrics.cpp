#include "uav/output/metrics.hpp"

#include <nlohmann/json.hpp>

#include "uavwarp/digest.hpp"
#include "uavwarp/run.hpp"

namespace uavwarp::uav {
namespace {

using nlohmann::ordered_json;

ordered_json counts(const Counts& c) {
  ordered_json o = ordered_json::object();
  for (const auto& [name, n] : c) o[name] = n;
  return o;
}

ordered_json seconds_or_null(double s) {
  return s < 0 ? ordered_json(nullptr) : ordered_json(s);
}

ordered_json metrics_object(const Metrics& m) {
  ordered_json j = {
      {"strategy", m.strategy},
      {"count_uavs", m.count_uavs},
      {"uavs", m.uavs},
      {"targets", m.targets},
      {"uavs_landed", m.uavs_landed},
      {"mnt_seconds", m.mnt},
      {"mnt_source", m.mnt_measured ? "target-free twin" : "metrics.mnt"},
      {"nt_mean_seconds", m.nt_mean},
      {"asc_seconds", m.asc},
      {"mission_end_seconds", m.mission_end},
      {"targets_found", m.targets_found},
      {"targets_emptied", m.targets_emptied},
      {"utility_total", m.utility_total},
      {"collisions", m.collisions},
      {"collision_slices", m.collision_slices},
      {"services", m.services},
      {"time_to_50pct_utility", seconds_or_null(m.time_to_50pct_utility)},
      {"time_to_90pct_utility", seconds_or_null(m.time_to_90pct_utility)},
      {"mean_uavs_per_target", m.mean_uavs_per_target},
      {"contract_net", counts(m.contract_net)},
      {"contacts_dropped", m.contacts_dropped},
      {"knowledge_evicted", m.knowledge_evicted},
      {"trajectory_frames", m.trajectory_frames},
      {"messages_by_type", counts(m.messages_by_type)},
      {"radio_messages_by_kind", counts(m.radio_messages_by_kind)},
      {"result_fingerprint", to_hex(m.result_fingerprint)},
  };
  if (m.external_slots > 0) {  // only with a feed: other runs' files are as they were
    ordered_json e = {{"slots", m.external_slots}};
    for (const auto& [name, n] : m.external_vehicles) e[name] = n;
    j["external_vehicles"] = std::move(e);
  }
  return j;
}

// Strings come from the config (paths, names): bytes that are not UTF-8 become U+FFFD.
std::string text(const ordered_json& j) {
  return j.dump(2, ' ', false, ordered_json::error_handler_t::replace) + "\n";
}

}  // namespace

std::string metrics_json(const Metrics& m) {
  return text(metrics_object(m));
}

std::string summary_json(const Metrics& m, std::uint64_t seed, const std::string& listing,
                         const RunStats* stats) {
  ordered_json j;
  j["model"] = "uav";
  j["seed"] = seed;
  // The headline numbers at the top level, as the issue names them.
  j["asc_seconds"] = m.asc;
  j["mnt_seconds"] = m.mnt;
  j["uavs"] = m.uavs;
  j["targets"] = m.targets;
  j["targets_emptied"] = m.targets_emptied;
  j["utility_total"] = m.utility_total;
  j["collisions"] = m.collisions;
  j["messages_by_type"] = counts(m.messages_by_type);
  j["fingerprint"] = stats ? ordered_json(to_hex(stats->fingerprint)) : ordered_json(nullptr);
  j["result_fingerprint"] = to_hex(m.result_fingerprint);
  j["metrics"] = metrics_object(m);
  j["kernel_messages_by_type"] = counts(m.kernel_messages_by_type);
  j["config"] = listing;
  // The kernel's statistics as the kernel writes them to stats.json, not a second writer.
  j["kernel"] = stats ? ordered_json::parse(stats_json(*stats)) : ordered_json(nullptr);
  return text(j);
}

}  // namespace uavwarp::uav
