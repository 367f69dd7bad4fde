#include "uavwarp/external.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "time_limits.hpp"
#include "uavwarp/run.hpp"

namespace uavwarp {

ExternalInputs::ExternalInputs(Time delay, std::vector<PendingEvent> recorded)
    : delay_(delay), replay_(true), queue_(std::move(recorded)) {
  std::stable_sort(queue_.begin(), queue_.end(),
                   [](const PendingEvent& a, const PendingEvent& b) { return a.key < b.key; });
  seq_ = queue_.size();
  waiting_.store(queue_.size(), std::memory_order_release);
}

PendingEvent ExternalInputs::post(ActorId dst, MsgType type, std::vector<std::byte> payload,
                                  std::uint64_t digest) {
  if (replay_) throw std::logic_error("a replay of external inputs takes no new ones");
  std::lock_guard lock(mu_);
  if (dst >= actors_)
    throw std::out_of_range("an external input for actor " + std::to_string(dst) +
                            ", and the run has " + std::to_string(actors_));
  // Never below an input given before: the inputs' order is their posting order.
  const Time t = std::max(clock_locked() + delay_, last_);
  last_ = t;
  PendingEvent e{EventKey{t, 0, kExternalSender, seq_++}, dst, type, digest, std::move(payload)};
  queue_.push_back(e);
  waiting_.store(queue_.size(), std::memory_order_release);
  return e;
}

std::uint64_t ExternalInputs::posted() const {
  std::lock_guard lock(mu_);
  return seq_;
}

void ExternalInputs::start(ActorId actors, std::function<Time()> clock) {
  std::lock_guard lock(mu_);
  for (const PendingEvent& e : queue_)
    if (e.dst >= actors)
      throw RunError("an external input (number " + std::to_string(e.key.seq) + ", time " +
                     std::to_string(e.key.time) + ") is for actor " + std::to_string(e.dst) +
                     ", and the run has " + std::to_string(actors));
  actors_ = actors;
  clock_ = std::move(clock);
}

void ExternalInputs::stop() {
  std::lock_guard lock(mu_);
  const Time now = clock_locked();
  clock_ = [now] { return now; };
}

Time ExternalInputs::next_locked() const {
  Time t = queue_.empty() ? detail::kInf : queue_.front().key.time;
  if (!replay_) t = std::min(t, clock_locked() + delay_);
  return t;
}

}  // namespace uavwarp
