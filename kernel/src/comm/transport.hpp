// The seam between workers: how batches of events and anti-messages get from one worker to
// another. The optimistic executor talks to other workers only through this interface (its
// outboxes call send(), its drain calls receive()); rollback, cancellation and GVT never see how
// the events travel. RingTransport (in-process rings) is the first implementation; one between
// processes (MPI) is meant to be the second.
//
// What every transport guarantees, and the kernel relies on:
// - Order: from one sender to one receiver, events arrive in the order they were sent. The
//   anti-message protocol needs it (a positive always arrives before its anti-message from the
//   same sender), and so does GVT's colouring (Event::round_ travels with the event).
// - No loss, no duplicates; nothing is ever blocked: send() takes what fits and the caller keeps
//   the rest, in order, for its next try.
// - Addressing of cancellation: an anti-message delivered to a worker names its positive twin by
//   Event::twin(), an address valid in the receiver's process. In process the positive itself
//   travels and the sender keeps its address (lp/lp.hpp, SentRecord), so nothing is translated.
//   A transport between processes sends copies: it must give each positive an id (sender,
//   sequence, destination, time), map an arriving anti-message's id to the local positive before
//   delivering it, and hold an anti-message whose positive has not arrived yet.
// - GVT: an event counts as in transit from send() until the receiver has taken it from
//   receive() (and its worker handles it); the cut's message counts (gvt/) cover it.
#pragma once

#include <cstddef>
#include <span>

#include "uavwarp/event.hpp"

namespace uavwarp::detail {

class Transport {
 public:
  virtual ~Transport() = default;

  // Sends the front of `batch` from worker `from` to worker `to`, in order, and returns how many
  // it took (fewer than all when the link is full). What it took is visible to `to` on return.
  virtual std::size_t send(unsigned from, unsigned to, std::span<Event* const> batch) = 0;

  // Moves up to out.size() events that have arrived for worker `at` into `out`, oldest first per
  // sender, and returns how many (0: none waiting).
  virtual std::size_t receive(unsigned at, std::span<Event*> out) = 0;
};

}  // namespace uavwarp::detail
