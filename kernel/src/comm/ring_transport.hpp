// The in-process transport: one SpscRing per ordered pair of workers, so that no index is
// written by two threads and a batch costs one published store (comm/spsc_ring.hpp says why
// rings and not linked queues).
#pragma once

#include <cstddef>
#include <memory>
#include <span>
#include <vector>

#include "comm/spsc_ring.hpp"
#include "comm/transport.hpp"

namespace uavwarp::detail {

class RingTransport final : public Transport {
 public:
  // slots: each ring's capacity, a power of two.
  RingTransport(unsigned workers, std::size_t slots)
      : n_(workers), rings_(std::size_t{workers} * workers) {
    for (unsigned from = 0; from < n_; ++from)
      for (unsigned to = 0; to < n_; ++to)
        if (from != to) rings_[index(from, to)] = std::make_unique<SpscRing>(slots);
  }

  std::size_t send(unsigned from, unsigned to, std::span<Event* const> batch) override {
    SpscRing& r = *rings_[index(from, to)];
    std::size_t k = 0;
    while (k < batch.size() && r.push(batch[k])) ++k;
    r.publish();
    return k;
  }

  std::size_t receive(unsigned at, std::span<Event*> out) override {
    for (unsigned from = 0; from < n_; ++from) {
      if (from == at) continue;
      if (const std::size_t n = rings_[index(from, at)]->pop(out.data(), out.size())) return n;
    }
    return 0;
  }

 private:
  std::size_t index(unsigned from, unsigned to) const { return std::size_t{to} * n_ + from; }

  unsigned n_;
  // By receiver, then sender: a receiver's rings are adjacent. Null on the diagonal.
  std::vector<std::unique_ptr<SpscRing>> rings_;
};

}  // namespace uavwarp::detail
