// MPI for a run spread over processes: `mpirun -np R uavwarp run ...`. Built when CMake finds
// MPI (UAVWARP_MPI, on by default then); uavwarp::kHaveMpi says whether this build has it.
#pragma once

#include <memory>

#include "uavwarp/interconnect.hpp"

namespace uavwarp::mpi {

// The process count an MPI launcher (Open MPI's mpirun, or a PMI one such as srun) gave this
// process, read from its environment without starting MPI: 1 when not launched by one.
struct Launch {
  long size = 1, rank = 0;
};
Launch launched();

// MPI for this object's lifetime: MPI_Init_thread asking for MPI_THREAD_MULTIPLE (each worker
// sends and receives its own events; throws std::runtime_error when the library cannot), errors
// fatal to the whole job, and MPI_Finalize at the end. One per process.
class Session {
 public:
  Session(int& argc, char**& argv);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  Interconnect& interconnect() { return *ic_; }

 private:
  std::unique_ptr<Interconnect> ic_;
};

}  // namespace uavwarp::mpi
