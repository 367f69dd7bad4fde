// State saving: an actor's snapshot into its LP's state log and back. A trivially copyable state
// is one memcpy each way; a Cereal state goes through a scratch buffer, kept here so that saving
// allocates nothing once warm.
#pragma once

#include <cstddef>
#include <cstring>
#include <vector>

#include "lp/lp.hpp"
#include "uavwarp/actor.hpp"
#include "uavwarp/state.hpp"

namespace uavwarp::detail::optimistic {

class StateSaver {
 public:
  StateSaver() = default;
  StateSaver(const StateSaver&) = delete;
  StateSaver& operator=(const StateSaver&) = delete;

  // Saves a's state, send sequence and RNG counter as of before the event of pe, at the end of
  // lp's state log, and marks a saved in the LP's current epoch.
  void save(Lp& lp, ActorBase& a, ProcessedEntry& pe) {
    pe.send_seq = a.send_seq_;
    pe.rng_counter = a.rng_.counter();
    if (a.trivial_bytes_ != 0) {
      std::memcpy(lp.state_bytes.append(a.trivial_bytes_),
                  reinterpret_cast<const std::byte*>(&a) + a.trivial_offset_, a.trivial_bytes_);
    } else {  // Cereal writes to a stream over a vector; the snapshot is copied from there
      scratch_.clear();
      a.save_state(writer_);
      if (!scratch_.empty())
        std::memcpy(lp.state_bytes.append(scratch_.size()), scratch_.data(), scratch_.size());
    }
    pe.state_len = static_cast<std::uint32_t>(lp.state_bytes.end() - pe.bytes_begin);
    pe.saved = true;
    a.saved_epoch_ = lp.epoch;
  }

  // Puts back what save() saved for the entry r (a is r's actor).
  void restore(Lp& lp, ActorBase& a, const ProcessedEntry& r) {
    if (a.trivial_bytes_ != 0) {
      std::memcpy(reinterpret_cast<std::byte*>(&a) + a.trivial_offset_,
                  lp.state_bytes.at_ptr(r.bytes_begin), a.trivial_bytes_);
    } else {
      reader_.reset(lp.state_bytes.at_ptr(r.bytes_begin), r.state_len);
      a.restore_state(reader_);
    }
    a.send_seq_ = r.send_seq;
    a.rng_.set_counter(r.rng_counter);
  }

 private:
  StateReader reader_;
  std::vector<std::byte> scratch_;  // a Cereal snapshot on its way into an LP's state log
  StateWriter writer_{scratch_};
};

}  // namespace uavwarp::detail::optimistic
