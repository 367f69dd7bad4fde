// Inputs from outside the simulation: a live feed (real vehicles, another program) or the
// recording of one. An outside thread posts an input; the kernel gives it a time no event of the
// run can still be below, and hands it to its actor as an event from kExternalSender.
//
// Why an input never has to be undone: it enters at T = the run's clock + delay (at least the
// model's lookahead), and the kernel never lets GVT pass T - lookahead while an input might still
// be posted at T. So T is at or above GVT + lookahead whenever it arrives, the safe horizon below
// which events run without saving state stays sound, and only speculative work above it can roll
// back. Such inputs need the wall clock: a live run must be paced (RunOptions::realtime > 0).
//
// A replay holds a fixed list of inputs, with the times and sequence numbers they were given
// live; its run, in any mode, has the same results as the live run (the same events in the same
// order), and it needs no clock.
#pragma once

#include <atomic>
#include <cstdint>
#include <cstring>
#include <functional>
#include <limits>
#include <mutex>
#include <span>
#include <vector>

#include "uavwarp/checkpoint.hpp"
#include "uavwarp/message.hpp"

namespace uavwarp {

// The sender of every external input (no actor has this id): inputs order after the actors' own
// events of the same time and generation, by the order they were posted in (their seq).
inline constexpr ActorId kExternalSender = std::numeric_limits<ActorId>::max();

class ExternalInputs {
 public:
  // Live: inputs enter `delay` after the run's clock (delay > 0 and at least the model's
  // lookahead, checked by run()).
  explicit ExternalInputs(Time delay) : delay_(delay) {}
  // A replay of these inputs (PendingEvent: key, destination, type, digest and payload as
  // post() gave them); post() refuses more.
  ExternalInputs(Time delay, std::vector<PendingEvent> recorded);

  ExternalInputs(const ExternalInputs&) = delete;
  ExternalInputs& operator=(const ExternalInputs&) = delete;

  // From any thread: `msg` for actor `dst`, at the next time it can enter. Returns the event as
  // it enters the run (its key holds that time), which is what a recording keeps. Before the run
  // starts the clock stands at its start (0). A replay throws std::logic_error, a `dst` past the
  // run's actors std::out_of_range.
  template <Message M>
  PendingEvent post(ActorId dst, const M& msg) {
    std::vector<std::byte> bytes(sizeof(M));
    std::memcpy(bytes.data(), &msg, sizeof(M));
    return post(dst, M::kType, std::move(bytes), message_digest(msg));
  }
  PendingEvent post(ActorId dst, MsgType type, std::vector<std::byte> payload,
                    std::uint64_t digest);

  bool replay() const noexcept { return replay_; }
  Time delay() const noexcept { return delay_; }
  // Inputs posted (or recorded) so far.
  std::uint64_t posted() const;

  // ---- kernel side (run() and the executors) ----
  // At the run's start: its actor count (an input for no actor throws RunError here, or
  // std::out_of_range from a later post()) and, live, its clock (virtual time now).
  void start(ActorId actors, std::function<Time()> clock);
  // At the run's end: the clock stands still from here (an outside thread may post on, not knowing
  // yet; such inputs are never taken).
  void stop();
  // Whether any input waits to be taken: one relaxed load, so that executors may ask often.
  bool waiting() const noexcept { return waiting_.load(std::memory_order_acquire) != 0; }
  // Hands every waiting input with time below `below` to f(PendingEvent&&), in posting order.
  // Returns the earliest time an input not handed over may have: the earliest still waiting,
  // or, live, the clock now + delay (kInf for a replay with nothing left).
  template <class F>
  Time take(Time below, F&& f) {
    std::lock_guard lock(mu_);
    std::size_t i = 0;
    for (; i < queue_.size() && queue_[i].key.time < below; ++i) f(std::move(queue_[i]));
    queue_.erase(queue_.begin(), queue_.begin() + static_cast<std::ptrdiff_t>(i));
    waiting_.store(queue_.size(), std::memory_order_release);
    return next_locked();
  }
  // The earliest time an input not yet taken may have (as take() returns).
  Time next() const {
    std::lock_guard lock(mu_);
    return next_locked();
  }

 private:
  Time next_locked() const;
  Time clock_locked() const { return clock_ ? clock_() : 0.0; }

  const Time delay_;
  bool replay_ = false;
  mutable std::mutex mu_;
  std::function<Time()> clock_;
  ActorId actors_ = kExternalSender;  // known once the run starts
  std::vector<PendingEvent> queue_;   // waiting, in key order (times never decrease)
  std::atomic<std::size_t> waiting_{0};
  std::uint64_t seq_ = 0;
  Time last_ = 0;  // the latest time given
};

}  // namespace uavwarp
