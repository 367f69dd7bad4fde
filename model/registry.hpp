// The models this build knows, by the name in a config's `model = "..."` key.
#pragma once

#include <memory>
#include <vector>

#include "uavwarp/config.hpp"
#include "uavwarp/model.hpp"
#include "uavwarp/model_factory.hpp"
#include "uavwarp/run.hpp"

namespace uavwarp::models {

// PHOLD and the UAV model, for uavwarp::cli_main and make_model.
std::vector<ModelFactory> builtin();

// Reads `model` and the model's own section from `config` and builds it (throws ConfigError).
std::unique_ptr<Model> make_model(Config& config, const RunOptions& options);

}  // namespace uavwarp::models
