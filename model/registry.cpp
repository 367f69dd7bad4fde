#include "registry.hpp"

#include "phold/phold.hpp"

namespace uavwarp::models {

std::vector<std::string_view> model_names() { return {"phold"}; }

std::unique_ptr<Model> make_model(Config& config, const RunOptions& options) {
  (void)options;
  const std::string name = config.require_string("model", model_names());
  if (name == "phold") return std::make_unique<phold::PholdModel>(phold::read_params(config));
  throw ConfigError(config.path() + ": key 'model': unknown model '" + name + "'");
}

}  // namespace uavwarp::models
