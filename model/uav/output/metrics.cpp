#include "uav/output/metrics.hpp"

#include <cstdio>

#include "uavwarp/digest.hpp"
#include "uavwarp/string_literal.hpp"

namespace uavwarp::uav {
namespace {

std::string num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}
std::string num(std::uint64_t v) {
  return std::to_string(v);
}

// Written as appends: g++ 12 warns falsely on "literal" + std::string.
std::string counts(const Counts& c, const std::string& indent) {
  std::string o = "{";
  for (std::size_t i = 0; i < c.size(); ++i)
    o += (i ? ",\n" : "\n") + indent + "  " + string_literal(c[i].first) + ": " + num(c[i].second);
  return o + "\n" + indent + "}";
}

}  // namespace

std::string metrics_json(const Metrics& m, const std::string& in) {
  std::string o = "{\n";
  auto field = [&](const char* k, const std::string& v, bool last = false) {
    o += in + "  \"" + k + "\": " + v + (last ? "\n" : ",\n");
  };
  field("strategy", string_literal(m.strategy));
  field("count_uavs", m.count_uavs ? "true" : "false");
  field("uavs", num(std::uint64_t{m.uavs}));
  field("targets", num(std::uint64_t{m.targets}));
  field("uavs_landed", num(std::uint64_t{m.uavs_landed}));
  field("mnt_seconds", num(m.mnt));
  field("mnt_source", m.mnt_measured ? "\"target-free twin\"" : "\"metrics.mnt\"");
  field("nt_mean_seconds", num(m.nt_mean));
  field("asc_seconds", num(m.asc));
  field("mission_end_seconds", num(m.mission_end));
  field("targets_found", num(std::uint64_t{m.targets_found}));
  field("targets_emptied", num(std::uint64_t{m.targets_emptied}));
  field("utility_total", num(m.utility_total));
  field("collisions", num(m.collisions));
  field("collision_slices", num(m.collision_slices));
  field("services", num(m.services));
  field("contacts_dropped", num(m.contacts_dropped));
  field("knowledge_evicted", num(m.knowledge_evicted));
  field("trajectory_frames", num(m.trajectory_frames));
  field("messages_by_type", counts(m.messages_by_type, in + "  "));
  field("radio_messages_by_kind", counts(m.radio_messages_by_kind, in + "  "));
  field("result_fingerprint", string_literal(to_hex(m.result_fingerprint)), true);
  return o + in + "}";
}

std::string summary_json(const Metrics& m, std::uint64_t seed, const std::string& listing,
                         const RunStats* stats) {
  std::string o = "{\n";
  o += "  \"model\": \"uav\",\n";
  o += "  \"seed\": " + num(seed) + ",\n";
  // The headline numbers at the top level, as the issue names them.
  o += "  \"asc_seconds\": " + num(m.asc) + ",\n";
  o += "  \"mnt_seconds\": " + num(m.mnt) + ",\n";
  o += "  \"uavs\": " + num(std::uint64_t{m.uavs}) + ",\n";
  o += "  \"targets\": " + num(std::uint64_t{m.targets}) + ",\n";
  o += "  \"targets_emptied\": " + num(std::uint64_t{m.targets_emptied}) + ",\n";
  o += "  \"utility_total\": " + num(m.utility_total) + ",\n";
  o += "  \"collisions\": " + num(m.collisions) + ",\n";
  o += "  \"messages_by_type\": " + counts(m.messages_by_type, "  ") + ",\n";
  o += "  \"fingerprint\": " +
       (stats ? string_literal(to_hex(stats->fingerprint)) : std::string("null")) + ",\n";
  o += "  \"result_fingerprint\": \"" + to_hex(m.result_fingerprint) + "\",\n";
  o += "  \"metrics\": " + metrics_json(m, "  ") + ",\n";
  o += "  \"kernel_messages_by_type\": " + counts(m.kernel_messages_by_type, "  ") + ",\n";
  o += "  \"config\": " + string_literal(listing) + ",\n";
  if (stats != nullptr) {
    std::string k = stats_json(*stats);
    while (!k.empty() && k.back() == '\n') k.pop_back();
    std::string indented;
    for (char c : k) {
      indented += c;
      if (c == '\n') indented += "  ";
    }
    o += "  \"kernel\": " + indented + "\n";
  } else {
    o += "  \"kernel\": null\n";
  }
  return o + "}\n";
}

}  // namespace uavwarp::uav
