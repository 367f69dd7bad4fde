// The `uavwarp` command line as a library: an outside model gets the same front end as ours (a
// TOML config, --set, every mode, --profile, --stats-json, --out, `compare` and `view`) from a
// main() of its own:
//
//   int main(int argc, char** argv) {
//     const uavwarp::ModelFactory mine{"mm1", [](uavwarp::Config& c, const uavwarp::RunOptions&) {
//       return std::make_unique<Mm1Model>(read_params(c));
//     }};
//     return uavwarp::cli_main(argc, argv, {&mine, 1});
//   }
//
// Messages name the program `uavwarp` whatever the executable is called.
#pragma once

#include <span>
#include <string>

#include "uavwarp/model_factory.hpp"

namespace uavwarp {

// A subcommand beyond run, validate, compare and view (ours: `sweep`, which knows the UAV model).
struct Subcommand {
  std::string name;
  std::string arguments;               // for the top-level --help, e.g. "SWEEP.toml [...]"
  std::string summary;                 // one line for the top-level --help
  int (*main)(int argc, char** argv);  // argv[0] is the subcommand's name
};

// Runs the command line over `models` and returns the exit status: 0 ok, 1 an output could not
// be written, 2 bad usage or configuration, 3 the run failed.
int cli_main(int argc, char** argv, std::span<const ModelFactory> models,
             std::span<const Subcommand> extra = {});

}  // namespace uavwarp
