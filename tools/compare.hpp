// `uavwarp compare CONFIG`: one scenario sequentially, in lock-step and optimistically, each
// repetition in its own child process, with the fingerprints checked against each other, a
// table, DIR/compare.csv and DIR/compare.png.
#pragma once

// argv[0] is the subcommand ("compare"); CONFIG and the options follow. Returns the exit status
// (0 ok, 1 output error, 2 bad usage or configuration, 3 a run failed or a fingerprint differs).
#include <span>

#include "uavwarp/model_factory.hpp"

// `uavwarp compare`: argv[0] is "compare"; the config's model is one of `models`.
int compare_main(int argc, char** argv, std::span<const uavwarp::ModelFactory> models);
