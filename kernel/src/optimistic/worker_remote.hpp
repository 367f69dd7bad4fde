// The worker's traffic with other processes: events and anti-messages as wire records
// (comm/wire.hpp), batched per receiving worker and handed to the Interconnect; what arrives is
// matched by id (comm/remote_twins.hpp) and then handled like a message from a worker of this
// process. Part of worker.hpp, included only by it.
//
// A positive leaves as a copy. The sender keeps its own (lp/lp.hpp, shadow_record) while its
// send record may still need it, for the key and destination its anti-message carries: until a
// rollback sends that anti-message, or fossil collection drops the record
// (lp/fossil_collection.hpp). A safe or initial send keeps no record, so its copy is freed at once.
#pragma once

namespace uavwarp::detail::optimistic {

inline void Worker::send_to_process(Event* e, unsigned g) {
  ToProcess& to = to_process_[g];
  wire::append(*e, to.bytes);
  ++to.records;
  ++remote_sent_;
  if (e->flags_ & Event::kAnti) {
    Event* shadow = e->twin();  // the sender's copy: nothing names it any more
    ++remote_antis_sent_;
    pool_.release(e);
    pool_.release(shadow);
  } else if (!send_recorded_) {
    pool_.release(e);
  }
  if (to.records >= setup_.options.tuning.batch || flush_every_ == 1) flush_process(g);
}

inline void Worker::flush_process(unsigned g) {
  ToProcess& to = to_process_[g];
  if (to.records == 0) return;
  const unsigned t = setup_.threads;
  sh_.ic->send(id_, g / t, g % t, to.bytes);
  remote_bytes_sent_ += to.bytes.size();
  to.bytes.clear();
  to.records = 0;
}

inline void Worker::receive_from_processes() {
  while (sh_.ic->receive(id_, from_process_)) {
    remote_bytes_received_ += from_process_.size();
    const auto status = wire::decode(
        from_process_, [&](std::size_t n) { return pool_.allocate(n); },
        [&](Event* e) { arrive_from_process(e); });
    if (status != wire::DecodeStatus::ok) [[unlikely]]
      broken("a message from another process ends inside a record", -1, gvt_);
  }
}

// A positive is remembered by its id until it is freed (committed) or its anti-message comes; an
// anti-message finds its positive by that id, or waits for it (counted as received: the positive
// it waits for is still in transit, and holds GVT at or below its time).
inline void Worker::arrive_from_process(Event* e) {
  ++remote_received_;
  if (e->round_ > my_round()) sh_.rounds.join(e->round_);
  if (e->flags_ & Event::kAnti) {
    const RemoteTwins::Result r = twins_.arrive_anti(e);
    if (r.outcome == RemoteTwins::Outcome::cancelled) {
      r.twin->flags_ &= static_cast<std::uint8_t>(~Event::kTwinned);
      e->set_twin(r.twin);
      take_in(e);
    } else {
      account_receipt(e);
    }
    return;
  }
  const RemoteTwins::Result r = twins_.arrive_positive(e);
  switch (r.outcome) {
    case RemoteTwins::Outcome::remembered:
      e->flags_ |= Event::kTwinned;
      take_in(e);
      return;
    case RemoteTwins::Outcome::cancelled:  // its anti-message came first: neither is delivered
      account_receipt(e);
      pool_.release(e);
      pool_.release(r.twin);
      return;
    default:
      broken("two live positives with one id from another process", sh_.setup.lp_of[e->dst_],
             e->key_.time);
      pool_.release(e);
      return;
  }
}

}  // namespace uavwarp::detail::optimistic
