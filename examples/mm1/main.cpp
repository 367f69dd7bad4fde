// mm1: the Jackson network behind the uavwarp command line (uavwarp/cli.hpp): `mm1 run
// mm1.toml [--mode M] [--threads T] [--lps K] [--set mm1.transit=0.02] [--out DIR] ...`, and
// `validate`, `compare` and `view`, exactly as `uavwarp` offers them for its own models.
#include <memory>

#include "mm1.hpp"
#include "uavwarp/cli.hpp"

int main(int argc, char** argv) {
  const uavwarp::ModelFactory mm1{"mm1", [](uavwarp::Config& config, const uavwarp::RunOptions&) {
                                    return std::unique_ptr<uavwarp::Model>(
                                        std::make_unique<mm1::Network>(mm1::read_params(config)));
                                  }};
  return uavwarp::cli_main(argc, argv, {&mm1, 1});
}
