// Checkpoints: a run's committed state at a time g, taken where every event below g is committed
// and none at or above it has run, and how one is written to and read from a file.
//
// A run with RunOptions::checkpoint_every runs in segments that end at multiples of it; at each
// end the kernel builds a Checkpoint and hands it to RunOptions::on_checkpoint (the CLI writes it
// with write_checkpoint). A run given RunOptions::resume starts from one instead of from init():
// the same committed events follow, in any mode, thread and LP count, so the fingerprint and every
// output file come out as those of a run never stopped.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "uavwarp/event.hpp"
#include "uavwarp/run.hpp"

namespace uavwarp {

// One pending event: everything an executor needs to put it back in a pending set.
struct PendingEvent {
  EventKey key;
  ActorId dst = 0;
  MsgType type = 0;
  std::uint64_t digest = 0;  // of the payload, taken at send (fingerprint input)
  std::vector<std::byte> payload;
};

struct Checkpoint {
  Time time = 0;  // every event below it committed, none at or above it run
  // By actor id: the kernel-owned counters and the state as Actor<State>::save_state writes it.
  struct ActorState {
    std::uint64_t send_seq = 0;
    std::uint64_t rng_counter = 0;
    std::vector<std::byte> state;
  };
  std::vector<ActorState> actors;
  std::vector<std::uint64_t> fingerprint;  // per actor: the digest and count of its commits
  std::vector<PendingEvent> pending;       // in key order (then destination)
  RunStats stats;                          // the counters so far (wall_seconds: summed)
  std::vector<std::byte> model_outputs;    // Model::checkpoint_outputs()
  std::uint64_t message_log_bytes = 0;     // of the kernel's own files, as delivered up to time
  std::uint64_t profile_bytes = 0;
};

// What a checkpoint file says about the run it belongs to, checked before its body is read.
struct CheckpointHeader {
  std::uint32_t format = 0;  // kCheckpointFormat when written by this build
  std::string version;       // uavwarp's, e.g. "0.9.0"
  std::string model;         // Model::name()
  std::uint64_t config_digest = 0;
  std::uint64_t sequence = 0;  // 1, 2, ... in the order the run wrote them
  Time time = 0;
  Time end_time = 0;
};

inline constexpr std::uint32_t kCheckpointFormat = 2;

// A checkpoint file that cannot be used: unreadable, truncated, corrupt (its checksum), of another
// format or uavwarp version, model or configuration. what() names the file and the reason. The
// CLI exits with code 2.
class CheckpointError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Writes `cp` under `header` to `path` atomically (a temporary file beside it, fsync, rename):
// a process killed meanwhile leaves the previous file or none, never a half-written one. Throws
// OutputError (naming the file) on failure.
void write_checkpoint(const std::string& path, const CheckpointHeader& header,
                      const Checkpoint& cp);

// Reads the header only (cheap: listing a directory's checkpoints). Throws CheckpointError.
CheckpointHeader read_checkpoint_header(const std::string& path);

// Reads and verifies a whole checkpoint: format, uavwarp version, checksum over the body.
// Throws CheckpointError.
std::pair<CheckpointHeader, Checkpoint> read_checkpoint(const std::string& path);

}  // namespace uavwarp
