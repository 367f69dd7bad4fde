#include "uavwarp/model_factory.hpp"

#include <string_view>
#include <vector>

namespace uavwarp {

std::unique_ptr<Model> make_model(std::span<const ModelFactory> models, Config& config,
                                  const RunOptions& options) {
  std::vector<std::string_view> names;
  for (const ModelFactory& f : models) names.push_back(f.name);
  const std::string name = config.require_string("model", names);
  for (const ModelFactory& f : models)
    if (f.name == name) return f.make(config, options);
  throw ConfigError(config.path() + ": key 'model': unknown model '" + name + "'");
}

}  // namespace uavwarp
