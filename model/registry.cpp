#include "registry.hpp"

#include "phold/phold.hpp"
#include "uav/scenario/params.hpp"
#include "uav/uav_model.hpp"

namespace uavwarp::models {

std::vector<ModelFactory> builtin() {
  return {
      {"phold",
       [](Config& config, const RunOptions&) -> std::unique_ptr<Model> {
         return std::make_unique<phold::PholdModel>(phold::read_params(config));
       }},
      {"uav",
       [](Config& config, const RunOptions& options) -> std::unique_ptr<Model> {
         const uav::Params p = uav::read_params(config);
         return std::make_unique<uav::UavModel>(p, options, config.listing(), config.path());
       }},
  };
}

std::unique_ptr<Model> make_model(Config& config, const RunOptions& options) {
  return uavwarp::make_model(builtin(), config, options);
}

}  // namespace uavwarp::models
