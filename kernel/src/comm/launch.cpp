// The launcher's environment (uavwarp/mpi.hpp): read without MPI, in every build, so that a build
// without MPI can refuse copies an MPI launcher started.
#include <algorithm>
#include <cstdlib>
#include <utility>

#include "uavwarp/mpi.hpp"

namespace uavwarp::mpi {

Launch launched() {
  const auto number = [](const char* name) -> long {
    const char* v = std::getenv(name);
    if (v == nullptr || *v == '\0') return -1;
    char* end = nullptr;
    const long n = std::strtol(v, &end, 10);
    return *end == '\0' ? n : -1;
  };
  for (const auto& [size, rank] : {std::pair{"OMPI_COMM_WORLD_SIZE", "OMPI_COMM_WORLD_RANK"},
                                   std::pair{"PMI_SIZE", "PMI_RANK"}})
    if (const long n = number(size); n > 0) return {n, std::max(0L, number(rank))};
  return {};
}

}  // namespace uavwarp::mpi
