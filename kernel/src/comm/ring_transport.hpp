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
      : n_(workers), rings_(std::size_t{workers} * workers), cursors_(workers) {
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

  // Round robin over the senders, from the one after the sender of the last batch: a sender
  // that keeps publishing cannot hold the others' messages back (late, they arrive as
  // stragglers), and a call starts past the rings the call before found empty instead of
  // looking at them again first. Each ring is still FIFO, so the order per sender holds.
  std::size_t receive(unsigned at, std::span<Event*> out) override {
    unsigned& next = cursors_[at].next;
    unsigned from = next;
    for (unsigned tried = 0; tried < n_; ++tried, from = from + 1 == n_ ? 0 : from + 1) {
      if (from == at) continue;
      if (const std::size_t n = rings_[index(from, at)]->pop(out.data(), out.size())) {
        next = from + 1 == n_ ? 0 : from + 1;
        return n;
      }
    }
    return 0;
  }

 private:
  std::size_t index(unsigned from, unsigned to) const { return std::size_t{to} * n_ + from; }

  unsigned n_;
  // By receiver, then sender: a receiver's rings are adjacent. Null on the diagonal.
  std::vector<std::unique_ptr<SpscRing>> rings_;
  // Each receiver's own, on a line of its own: only the receiver's thread touches it.
  struct alignas(64) Cursor {
    unsigned next = 0;  // the sender whose ring is tried first
  };
  std::vector<Cursor> cursors_;
};

}  // namespace uavwarp::detail
