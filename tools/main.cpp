// `uavwarp`: the command line of uavwarp/cli.hpp over this build's models (PHOLD and the UAV
// mission), plus `sweep`, which knows the UAV model.
#include "registry.hpp"
#include "sweep.hpp"
#include "uavwarp/cli.hpp"

int main(int argc, char** argv) {
  const auto models = uavwarp::models::builtin();
  const uavwarp::Subcommand sweep{"sweep", "SWEEP.toml [...]", "run a grid of UAV scenarios",
                                  sweep_main};
  return uavwarp::cli_main(argc, argv, models, {&sweep, 1});
}
