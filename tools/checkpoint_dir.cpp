#include "checkpoint_dir.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "uavwarp/digest.hpp"
#include "uavwarp/output.hpp"
#include "uavwarp/version.hpp"

namespace uwckpt {

namespace fs = std::filesystem;
using uavwarp::CheckpointError;

std::uint64_t config_digest(const std::string& listing) {
  return uavwarp::Digest().add_bytes(std::as_bytes(std::span(listing))).value();
}

std::string manifest_path(const std::string& dir) {
  return (fs::path(dir) / "run.json").string();
}

std::optional<Manifest> read_manifest(const std::string& dir) {
  const std::string path = manifest_path(dir);
  std::error_code ec;
  if (!fs::exists(path, ec)) return std::nullopt;
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  if (!in) throw CheckpointError(path + ": cannot read");
  Manifest m;
  try {
    const auto j = nlohmann::json::parse(text.str());
    if (j.at("format").get<int>() != kManifestFormat)
      throw CheckpointError(path + ": manifest format " + j.at("format").dump() +
                            ", this build reads format " + std::to_string(kManifestFormat));
    m.version = j.at("uavwarp").get<std::string>();
    m.model = j.at("model").get<std::string>();
    m.config = j.at("config").get<std::string>();
    m.config_digest = std::stoull(j.at("config_digest").get<std::string>(), nullptr, 16);
    m.out_dir = j.at("out_dir").get<std::string>();
    m.stats_json = j.at("stats_json").get<std::string>();
    m.profile = j.at("profile").get<std::string>();
    m.message_log = j.at("message_log").get<std::string>();
  } catch (const CheckpointError&) {
    throw;
  } catch (const std::exception& e) {
    throw CheckpointError(path + ": not a readable run manifest (" + e.what() + ")");
  }
  if (config_digest(m.config) != m.config_digest)
    throw CheckpointError(path +
                          ": corrupt manifest (its configuration does not match its digest)");
  return m;
}

void write_manifest(const std::string& dir, const Manifest& m) {
  const nlohmann::ordered_json j = {
      {"format", kManifestFormat}, {"uavwarp", m.version},
      {"model", m.model},          {"config_digest", uavwarp::to_hex(m.config_digest)},
      {"out_dir", m.out_dir},      {"stats_json", m.stats_json},
      {"profile", m.profile},      {"message_log", m.message_log},
      {"config", m.config}};
  uavwarp::OutputStatus status;
  if (!uavwarp::write_file_atomically(manifest_path(dir), j.dump(2) + "\n", status))
    throw uavwarp::OutputError(*status.first());
}

std::vector<std::pair<std::uint64_t, std::string>> list_checkpoints(const std::string& dir) {
  std::vector<std::pair<std::uint64_t, std::string>> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    unsigned long long seq = 0;
    int used = 0;
    if (std::sscanf(name.c_str(), "checkpoint-%llu.uwc%n", &seq, &used) == 1 &&
        static_cast<std::size_t>(used) == name.size())
      out.emplace_back(seq, e.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

Found newest_good(const std::string& dir, const Manifest& m) {
  Found f;
  const auto all = list_checkpoints(dir);
  for (auto it = all.rbegin(); it != all.rend(); ++it) {
    const std::string& path = it->second;
    try {
      auto [h, cp] = uavwarp::read_checkpoint(path);
      if (h.model != m.model)
        throw CheckpointError(path + ": a checkpoint of model '" + h.model + "', and this run (" +
                              manifest_path(dir) + ") is of model '" + m.model + "'");
      if (h.config_digest != m.config_digest)
        throw CheckpointError(path + ": taken by a run of another configuration (digest " +
                              uavwarp::to_hex(h.config_digest) + ", this run's " +
                              uavwarp::to_hex(m.config_digest) + " in " + manifest_path(dir) + ")");
      f.header = std::move(h);
      f.checkpoint = std::move(cp);
      f.path = path;
      return f;
    } catch (const CheckpointError& e) {
      f.skipped.push_back(path);
      f.reasons.push_back(e.what());
    }
  }
  std::string msg = all.empty() ? dir + ": no checkpoint to resume from (the run wrote none yet)"
                                : dir + ": no usable checkpoint:";
  for (const auto& r : f.reasons) msg += "\n  " + r;
  throw CheckpointError(msg);
}

Writer::Writer(std::string dir, uavwarp::CheckpointHeader header, unsigned keep,
               std::uint64_t next_sequence)
    : dir_(std::move(dir)),
      header_(std::move(header)),
      keep_(std::max(1u, keep)),
      next_(next_sequence) {}

void Writer::operator()(const uavwarp::Checkpoint& cp) {
  char name[48];
  std::snprintf(name, sizeof name, "checkpoint-%06llu.uwc", static_cast<unsigned long long>(next_));
  const std::string path = (fs::path(dir_) / name).string();
  uavwarp::CheckpointHeader h = header_;
  h.sequence = next_;
  h.time = cp.time;
  uavwarp::write_checkpoint(path, h, cp);
  ++next_;
  last_ = path;
  last_time_ = cp.time;
  // Only once the new one is in place: a kill at any moment leaves at least one whole checkpoint.
  const auto all = list_checkpoints(dir_);
  for (std::size_t i = 0; i + keep_ < all.size(); ++i) {
    std::error_code ec;
    fs::remove(all[i].second, ec);
  }
}

}  // namespace uwckpt
