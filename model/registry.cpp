#include "registry.hpp"

#include "phold/phold.hpp"
#include "uav/scenario/params.hpp"
#include "uav/uav_model.hpp"

namespace uavwarp::models {

std::vector<std::string_view> model_names() {
  return {"phold", "uav"};
}

std::unique_ptr<Model> make_model(Config& config, const RunOptions& options) {
  const std::string name = config.require_string("model", model_names());
  if (name == "phold") return std::make_unique<phold::PholdModel>(phold::read_params(config));
  if (name == "uav") {
    const uav::Params p = uav::read_params(config);
    return std::make_unique<uav::UavModel>(p, options, config.listing(), config.path());
  }
  throw ConfigError(config.path() + ": key 'model': unknown model '" + name + "'");
}

}  // namespace uavwarp::models
