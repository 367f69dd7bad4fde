// `uavwarp view OUTDIR`: serves the Simulation Viewer (tools/viewer/) and one run's output files
// on 127.0.0.1 until Ctrl-C.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace uavwarp::view {

// What the viewer knows about one file of the run directory.
struct FileCheck {
  std::string name;  // as served under /run/
  std::filesystem::path path;
  bool required = false;  // the page cannot show its main view without it
  std::string status;     // "ok", "missing", "malformed" or "unreadable" (there, but not a
                          // readable file: a directory, a dangling symlink, no permission)
  std::string message;    // why, for the page and the terminal
  std::uintmax_t size = 0;
};

// Checks every file the viewer reads (summary.json, stats.json, trajectory.bin, the CSVs, the
// profile). A missing or malformed file is reported, not fatal: the page shows what it can.
std::vector<FileCheck> check_run_dir(const std::filesystem::path& dir,
                                     const std::filesystem::path& profile);

// The subcommand; argv[0] is "view". Returns the exit status.
int view_main(int argc, char** argv);

// `uavwarp run --serve PORT`: the live view of a run while it goes on (tools/viewer/src/live.html),
// on 127.0.0.1. The page polls /api/live, which holds the latest report: the kernel's figures
// (GVT, events, efficiency, lag, rollbacks per LP), their history, and the model's picture of
// the committed state (Model::live_state).
class LiveView {
 public:
  // Listens on port (0: any free one). Throws std::runtime_error when it cannot, or when the
  // viewer's files are not found.
  explicit LiveView(int port);
  ~LiveView();
  LiveView(const LiveView&) = delete;
  LiveView& operator=(const LiveView&) = delete;
  int port() const;
  // From any thread: the kernel's figures (a JSON object with "wall_seconds", "gvt", "lag" and
  // "committed") and the model's state (a JSON object's text).
  void update(const nlohmann::json& kernel, std::string model);
  // The run is over ("complete", "interrupted", "failed"): the page stops asking.
  void finish(const std::string& status);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace uavwarp::view
