// How the processes of one run reach each other when the run is spread over several (MPI ranks).
// RunOptions::interconnect points at one; uavwarp/mpi.hpp gives the MPI implementation, and a
// test may give its own. Models never see it.
//
// Who calls what, which is what an implementation may rely on: send() and receive() for local
// worker w only from worker w's thread (each worker talks to the others on its own channel); the
// reductions from one thread at a time (the kernel hands the GVT driver from worker to worker
// under a flag); to_root()/at_root() and all_max() from the commit thread; gather(), agree(),
// broadcast() and finish() on the caller's thread, with no worker running. Between the segments
// of a checkpointed run, with no worker running, the caller's thread also receives for every
// worker and drives reductions (draining what is still in transit).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace uavwarp {

class Interconnect {
 public:
  virtual ~Interconnect() = default;

  virtual unsigned rank() const = 0;  // this process, 0..size()-1
  virtual unsigned size() const = 0;

  // Events: `bytes` (copied before return) from local worker `from` to worker `to` of process
  // `rank`. Never blocks. Messages from one worker to another arrive in the order sent.
  virtual void send(unsigned from, unsigned rank, unsigned to,
                    std::span<const std::byte> bytes) = 0;
  // The oldest message waiting for local worker `at` into `out`; false when none.
  virtual bool receive(unsigned at, std::vector<std::byte>& out) = 0;

  // GVT: one non-blocking all-reduce at a time; every process starts the same sequence of them.
  // sums[i] are added over the processes, mins[i] take the smallest.
  struct Reduction {
    std::uint64_t sums[3] = {0, 0, 0};
    double mins[2] = {0, 0};
  };
  virtual void start_reduction(const Reduction& mine) = 0;
  // True once the reduction started last has completed everywhere; its result is then in `out`.
  virtual bool test_reduction(Reduction& out) = 0;

  // Committed output on its way to rank 0, which merges it: never blocks; in order per sender.
  virtual void to_root(std::span<const std::byte> bytes) = 0;
  // At rank 0: the oldest message from any other process, and who sent it; false when none.
  virtual bool at_root(unsigned& from, std::vector<std::byte>& out) = 0;

  // Blocking, every process: each one's bytes, in rank order, at rank 0 (empty elsewhere).
  virtual std::vector<std::vector<std::byte>> gather(std::span<const std::byte> mine) = 0;
  // Blocking, every process: true when every process passed the same value.
  virtual bool agree(std::uint64_t value) = 0;
  // Blocking, every process: rank 0's `bytes` replace every other process's.
  virtual void broadcast(std::vector<std::byte>& bytes) = 0;
  // Blocking, every process: the largest of the values passed. From the commit thread while the
  // workers wait (an interrupted run's cut), on traffic of its own.
  virtual double all_max(double value) = 0;
  // Blocking: waits until everything this process sent has left it (the end of a run).
  virtual void finish() = 0;
  // Ends every process of the run with this exit status, now (the caller has printed why).
  [[noreturn]] virtual void abort(int status) = 0;
};

}  // namespace uavwarp
