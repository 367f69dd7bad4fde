// `uavwarp view OUTDIR`: serves the Simulation Viewer (tools/viewer/) and one run's output files
// on 127.0.0.1 until Ctrl-C.
#pragma once

#include <cstdint>
#include <filesystem>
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

}  // namespace uavwarp::view
