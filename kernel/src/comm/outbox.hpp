// A worker's messages to the other workers, waiting to go out through the transport in batches.
//
// Why batches: every publish moves the ring's tail line and its last, partly written, slot line
// to the other core and back (about 200 ns each way on the development machine). Published every
// 32 events, a batch on the PHOLD reference load at 2 threads held 4 messages and cost about two
// such transfers per four messages. A batch of Tuning::batch (32) fills four slot lines; the
// worker's own bound (a flush every Tuning::flush_every events, at every cut, after a rollback
// and whenever it waits) keeps a sparse destination's messages from waiting long, since waiting
// raises the chance that they arrive as stragglers.
#pragma once

#include <cstddef>
#include <span>
#include <vector>

#include "comm/transport.hpp"

namespace uavwarp::detail {

class Outboxes {
 public:
  // batch: messages to one destination that make a batch.
  Outboxes(Transport& transport, unsigned self, unsigned workers, std::size_t batch)
      : transport_(transport), self_(self), batch_(batch), boxes_(workers) {}

  // Queues e for worker `to`; true when `to` has a full batch waiting (time to flush it).
  bool add(unsigned to, Event* e) {
    Box& b = boxes_[to];
    b.events.push_back(e);
    return b.events.size() - b.head >= batch_;
  }

  // Hands what waits for `to` to the transport; what it cannot take yet stays, in order.
  void flush(unsigned to) {
    Box& b = boxes_[to];
    if (b.head == b.events.size()) return;
    b.head += transport_.send(self_, to, std::span<Event* const>(b.events).subspan(b.head));
    if (b.head == b.events.size()) {
      b.events.clear();  // keeps its capacity: no allocation once warm
      b.head = 0;
    }
  }
  void flush_all() {
    for (unsigned w = 0; w < boxes_.size(); ++w) flush(w);
  }

  // Events queued and not yet taken by the transport.
  std::size_t waiting() const {
    std::size_t n = 0;
    for (const Box& b : boxes_) n += b.events.size() - b.head;
    return n;
  }

  // Empties every box, passing each waiting event to release (the end of a run).
  template <class F>
  void release_all(F&& release) {
    for (Box& b : boxes_) {
      for (std::size_t i = b.head; i < b.events.size(); ++i) release(b.events[i]);
      b.events.clear();
      b.head = 0;
    }
  }

 private:
  struct Box {  // oldest first
    std::vector<Event*> events;
    std::size_t head = 0;  // events before it have gone out
  };
  Transport& transport_;
  unsigned self_;
  std::size_t batch_;
  std::vector<Box> boxes_;
};

}  // namespace uavwarp::detail
