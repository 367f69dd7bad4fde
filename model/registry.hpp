// The models this build knows, by the name in a config's `model = "..."` key.
#pragma once

#include <memory>
#include <string_view>
#include <vector>

#include "uavwarp/config.hpp"
#include "uavwarp/model.hpp"
#include "uavwarp/run.hpp"

namespace uavwarp::models {

// Reads `model` and the model's own section from `config` and builds it (throws ConfigError).
std::unique_ptr<Model> make_model(Config& config, const RunOptions& options);
std::vector<std::string_view> model_names();

}  // namespace uavwarp::models
