// An Interconnect whose events between processes go through a thread of their own
// (`kernel.mpi_progress = "thread"`): the workers hand their sends to it and take what it has
// received, through single-producer single-consumer rings, and only it calls the wrapped
// interconnect's send() and receive(). Everything else (the GVT reductions, the output to rank 0,
// the collectives) goes straight through.
//
// Why both exist: a worker that polls MPI itself (the default) pays for every probe on its own
// core and, with MPI_THREAD_MULTIPLE, for the library's locking; a progress thread takes that off
// the workers but needs a core of its own, and its hand-offs add a cache-line transfer each way.
// bench/README.md has what each costs.
//
// For GVT nothing changes: a worker counts a message as sent when it hands it over and as received
// when it takes it, so a message held here is in transit like one inside MPI.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "comm/spsc_ring.hpp"
#include "uavwarp/interconnect.hpp"

namespace uavwarp::detail {

class ProgressThread final : public Interconnect {
 public:
  // Starts the thread, which spins `spin` times when idle before it gives its core back
  // (spin_policy.hpp); `inner` must outlive this object.
  ProgressThread(Interconnect& inner, unsigned spin);
  // Stops the thread. Call finish() first if anything sent must leave.
  ~ProgressThread() override;
  ProgressThread(const ProgressThread&) = delete;
  ProgressThread& operator=(const ProgressThread&) = delete;

  unsigned rank() const override { return inner_.rank(); }
  unsigned size() const override { return inner_.size(); }

  void send(unsigned from, unsigned rank, unsigned to, std::span<const std::byte> bytes) override;
  bool receive(unsigned at, std::vector<std::byte>& out) override;

  void start_reduction(const Reduction& mine) override { inner_.start_reduction(mine); }
  bool test_reduction(Reduction& out) override { return inner_.test_reduction(out); }
  void to_root(std::span<const std::byte> bytes) override { inner_.to_root(bytes); }
  bool at_root(unsigned& from, std::vector<std::byte>& out) override {
    return inner_.at_root(from, out);
  }
  std::vector<std::vector<std::byte>> gather(std::span<const std::byte> mine) override {
    return inner_.gather(mine);
  }
  bool agree(std::uint64_t value) override { return inner_.agree(value); }
  void broadcast(std::vector<std::byte>& bytes) override { inner_.broadcast(bytes); }
  double all_max(double value) override { return inner_.all_max(value); }
  // Waits until the thread has passed on everything handed to it, then for the wrapped one.
  void finish() override;
  [[noreturn]] void abort(int status) override;

 private:
  // Bytes on their way out (with where to) or in.
  struct Parcel {
    unsigned rank = 0, to = 0;
    std::vector<std::byte> bytes;
  };
  using Ring = BasicSpscRing<Parcel*>;
  static constexpr std::size_t kSlots = 1024;
  static constexpr unsigned kMaxWorkers = 1024;

  // One local worker's traffic. The worker (or, with no worker running, the caller's thread)
  // produces `out` and `in_spare` and consumes `in` and `out_spare`; the progress thread the
  // other way round. Each side owns the parcels it made.
  struct Channel {
    Ring out{kSlots}, out_spare{kSlots}, in{kSlots}, in_spare{kSlots};
    // The worker's side: parcels a full `out` could not take yet, and how many it handed over.
    std::vector<Parcel*> out_waiting;
    std::uint64_t handed = 0;
    std::vector<std::unique_ptr<Parcel>> worker_owned;
    // The thread's side: received parcels a full `in` could not take yet, and the one it
    // receives into next.
    std::vector<Parcel*> in_waiting;
    Parcel* in_hand = nullptr;
    std::vector<std::unique_ptr<Parcel>> thread_owned;
    alignas(64) std::atomic<std::uint64_t> passed{0};  // handed to the wrapped interconnect
  };

  Channel& channel(unsigned w);
  void hand_waiting(Channel& c);
  bool pass_on(unsigned w, Channel& c);
  void loop();

  Interconnect& inner_;
  const unsigned spin_;
  std::array<std::atomic<Channel*>, kMaxWorkers> channels_{};
  std::atomic<unsigned> count_{0};  // channels_[0, count_) may be set
  std::mutex make_mu_;              // making a channel: a worker's first message only
  std::vector<std::unique_ptr<Channel>> owned_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace uavwarp::detail
