// How a front end (the `uavwarp` command line, uavwarp::cli_main, a bench driver) builds a model
// from a configuration: by the name in the config's `model = "..."` key.
#pragma once

#include <functional>
#include <memory>
#include <span>
#include <string>

#include "uavwarp/config.hpp"
#include "uavwarp/model.hpp"
#include "uavwarp/run.hpp"

namespace uavwarp {

struct ModelFactory {
  std::string name;  // as in `model = "..."`
  // Reads the model's own keys from config (throwing ConfigError for a bad one) and builds it.
  std::function<std::unique_ptr<Model>(Config& config, const RunOptions& options)> make;
};

// Reads `model` from config and builds that model. A name that is none of models' is a
// ConfigError naming the file, the line, the key and the known names.
std::unique_ptr<Model> make_model(std::span<const ModelFactory> models, Config& config,
                                  const RunOptions& options);

}  // namespace uavwarp
