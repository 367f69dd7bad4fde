// A run's checkpoint directory (--checkpoint-dir, checkpoint.dir): run.json, the manifest that
// says what run the checkpoints belong to (its effective configuration, where it wrote its
// output), and checkpoint-NNNNNN.uwc, numbered in the order the run wrote them. Used by
// `uavwarp run` (writing), `uavwarp resume` (reading) and `uavwarp validate OUTDIR`.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "uavwarp/checkpoint.hpp"

namespace uwckpt {

inline constexpr int kManifestFormat = 1;

struct Manifest {
  std::string version;  // uavwarp's
  std::string model;
  std::string config;  // the effective configuration, as `uavwarp validate` lists it
  std::uint64_t config_digest = 0;
  // Where the run wrote (absolute; empty: not asked for).
  std::string out_dir, stats_json, profile, message_log;
};

// The digest a checkpoint's header carries: of the effective configuration's listing.
std::uint64_t config_digest(const std::string& listing);

std::string manifest_path(const std::string& dir);
// Null when there is none; CheckpointError when it is unreadable, malformed or corrupt.
std::optional<Manifest> read_manifest(const std::string& dir);
// Atomically; throws OutputError.
void write_manifest(const std::string& dir, const Manifest& m);

// The directory's checkpoints as (sequence, path), oldest first.
std::vector<std::pair<std::uint64_t, std::string>> list_checkpoints(const std::string& dir);

// The newest checkpoint that reads whole and belongs to the manifest's run. Each newer one that
// does not is named in `skipped` with the reason. Throws CheckpointError (every reason) when none
// does.
struct Found {
  uavwarp::CheckpointHeader header;
  uavwarp::Checkpoint checkpoint;
  std::string path;
  std::vector<std::string> skipped;  // paths
  std::vector<std::string> reasons;  // one per skipped path
};
Found newest_good(const std::string& dir, const Manifest& m);

// Writes the run's checkpoints (RunOptions::on_checkpoint) and keeps the newest `keep`.
class Writer {
 public:
  Writer(std::string dir, uavwarp::CheckpointHeader header, unsigned keep,
         std::uint64_t next_sequence);
  void operator()(const uavwarp::Checkpoint& cp);
  const std::string& last_path() const { return last_; }
  uavwarp::Time last_time() const { return last_time_; }

 private:
  std::string dir_;
  uavwarp::CheckpointHeader header_;
  unsigned keep_;
  std::uint64_t next_;
  std::string last_;
  uavwarp::Time last_time_ = -1;
};

}  // namespace uwckpt
