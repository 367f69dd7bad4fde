// One worker's side of the GVT rounds (gvt/gvt_rounds.hpp): the colour of what it sends, how
// many messages it has sent and received of each colour, and its cut.
#pragma once

#include <atomic>
#include <cstdint>

#include "gvt/gvt_rounds.hpp"
#include "uavwarp/event.hpp"

namespace uavwarp::detail {

class GvtMember {
 public:
  explicit GvtMember(CutReport& report) : report_(report) {}

  // The latest round this worker has cut: the colour of what it sends now.
  std::uint64_t round() const { return round_; }

  // A message to another worker, sent now.
  void on_send(Event& e) {
    e.round_ = static_cast<std::uint32_t>(round_);
    ++sent_;
  }

  // A message from another worker, taken in after the worker has cut e's round if it was newer
  // than its own (it must: a message of the new colour says the round has started).
  void on_receipt(const Event& e) {
    if (e.round_ < round_) {
      const double t = e.key_.time;
      if (t < report_.late_min.load(std::memory_order_relaxed))
        report_.late_min.store(t, std::memory_order_relaxed);
      report_.recv_old.store(++recv_old_, std::memory_order_release);
    } else {
      ++recv_new_;
    }
  }

  // The worker's cut of round r, with the earliest time it holds (it has flushed its outboxes).
  // before_visible writes whatever else the round's completer reads of this worker; the cut
  // becomes visible after it.
  template <class F>
  void cut(std::uint64_t r, double local_min, F&& before_visible) {
    recv_old_ += recv_new_;
    recv_new_ = 0;
    report_.late_min.store(kInf, std::memory_order_relaxed);
    report_.local_min.store(local_min, std::memory_order_relaxed);
    report_.sent_before_cut.store(sent_, std::memory_order_relaxed);
    report_.recv_old.store(recv_old_, std::memory_order_relaxed);
    before_visible();
    round_ = r;
    report_.reported.store(r, std::memory_order_release);
  }

 private:
  CutReport& report_;
  std::uint64_t round_ = 0;
  std::uint64_t sent_ = 0;      // messages sent to other workers, all rounds
  std::uint64_t recv_old_ = 0;  // received, counted as of the cut they belong before
  std::uint64_t recv_new_ = 0;  // received of the current colour, counted at the next cut
};

}  // namespace uavwarp::detail
