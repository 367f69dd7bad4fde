// The worker's delivery: what it sends (to its own pending set, its deferred queue or another
// worker's outbox) and what it takes in (from the transport, then the deferred queue), including
// anti-messages and events for LPs that have moved on. Part of worker.hpp, included only by it.
#pragma once

namespace uavwarp::detail::optimistic {

inline void Worker::drain() {
  // A probe of MPI costs about as much as a PHOLD event: a busy worker looks every few drains,
  // a waiting one every time.
  if (multi_ && ((++drains_ & probe_mask_) == 0 || idling_ || flush_every_ == 1))
    receive_from_processes();
  // What the other workers sent is handled one drain after it is taken from the transport: taking
  // it asks for the events' lines (the other core wrote them), and by the next drain, a burst
  // of events later, they have arrived; handled at once, the first of them stalled.
  // Until handled they count as in transit, as in the transport: neither received (so no GVT round
  // can complete without them) nor pending. The step-by-step harness (flush_every_ == 1)
  // handles them at once.
  for (Event* e : staged_) take_in(e);
  staged_.clear();
  for_each_received([&](Event* const* batch, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) {
      __builtin_prefetch(batch[i]);
      __builtin_prefetch(reinterpret_cast<const std::byte*>(batch[i]) + 64);
    }
    if (flush_every_ > 1) {
      staged_.insert(staged_.end(), batch, batch + n);
      return;
    }
    for (std::size_t i = 0; i < n; ++i) take_in(batch[i]);
  });
  // Handling one deferred event may defer more (anti-messages of a rollback); index loop.
  for (std::size_t i = 0; i < deferred_.size(); ++i) receive(deferred_[i]);
  deferred_.clear();
  if (lazy_cancelled_ > 1024 && lazy_cancelled_ * 4 > heap_.size()) purge_cancelled();
  if (rolled_back_since_flush_) {  // anti-messages: the sooner they land, the less they undo
    rolled_back_since_flush_ = false;
    flush_sends();
  }
}

// Calls f(batch, n) for every batch waiting for this worker, oldest first per sender.
template <class F>
void Worker::for_each_received(F&& f) {
  Event* batch[kReceiveBatch];
  while (const std::size_t n = sh_.transport.receive(id_, batch)) f(batch, n);
}

inline std::vector<Event*> Worker::take_inbox() {
  std::vector<Event*> out;
  for_each_received(
      [&](Event* const* batch, std::size_t n) { out.insert(out.end(), batch, batch + n); });
  return out;
}

// A message from another worker. One whose LP has moved on since it was sent is passed on to
// the LP's worker as it is: its colour kept and neither its receipt nor a send counted, so
// that for GVT it is still in transit from its sender. (Counted here and sent again in this
// worker's colour, a message of the old colour could still be on its way when the round it
// belongs to completes, below the round's GVT + lookahead: the safe horizon would not hold.)
inline void Worker::take_in(Event* e) {
  const unsigned owner = sh_.worker_of_lp[setup_.lp_of[e->dst_]].load(std::memory_order_acquire);
  if (owner != id_) [[unlikely]] {
    if (outbox_.add(owner, e) || flush_every_ == 1) outbox_.flush(owner);
    return;
  }
  account_receipt(e);
  receive(e);
}

inline void Worker::route(Event* e) {
  if (e->dst_ == cur_actor_ && !in_init_ && !(e->flags_ & Event::kAnti)) {
    push_pending(e);  // to the actor being run: later than anything its LP has processed
    return;
  }
  const LpId l = setup_.lp_of[e->dst_];
  const unsigned w = sh_.worker_of_lp[l].load(std::memory_order_acquire);
  if (w == id_) {
    const Lp& d = *sh_.lp_store[l];
    // Safe to enqueue at once unless it rolls the LP back or is an anti-message: those go
    // through the deferred queue, handled between events.
    if (!(e->flags_ & Event::kAnti) && d.lvt < e->key_)
      push_pending(e);
    else
      deferred_.push_back(e);
    return;
  }
  send_remote(e, w);
}

// To another worker, through the outbox. Writes only the event's colour and reads nothing of
// it: an event forwarded after its LP moved may at that moment be marked cancelled (flags_) by
// the LP's new worker, which received the anti-message first.
inline void Worker::send_remote(Event* e, unsigned w) {
  gvt_member_.on_send(*e);
  if (w >= setup_.threads) [[unlikely]] {  // another process's (Cluster)
    send_to_process(e, w - setup_.threads);
    return;
  }
  if (outbox_.add(w, e) || flush_every_ == 1) outbox_.flush(w);
}

// A cancelled positive leaves the pending set (or never enters it).
inline void Worker::drop_cancelled(Event* e) {
  --lp_of(e).cancelled_waiting;
  pool_.release(e);
}

// Cancelled events wait in the heap until they surface; when they become a large share of it
// (long rollback storms), sweep them out so they neither hold memory nor count as pending.
inline void Worker::purge_cancelled() {
  heap_.remove_if([&](Event* e) {
    const bool dead = (e->flags_ & Event::kCancelled) != 0;
    if (dead) {
      pending_bytes_ -= static_cast<std::int64_t>(EventPool::block_bytes(e->size_class_));
      drop_cancelled(e);
    }
    return dead;
  });
  lazy_cancelled_ = 0;
}

inline void Worker::receive(Event* e) {
  const LpId l = setup_.lp_of[e->dst_];
  const unsigned owner = sh_.worker_of_lp[l].load(std::memory_order_acquire);
  if (owner != id_) [[unlikely]] {  // its LP has moved to another worker: pass it on unread
    send_remote(e, owner);
    return;
  }
  Lp& lp = *sh_.lp_store[l];
  if (e->flags_ & Event::kAnti) {
    receive_anti(lp, e);
    return;
  }
  if (e->flags_ & Event::kCancelled) [[unlikely]] {  // its anti-message came first
    drop_cancelled(e);
    return;
  }
  if (e->key_ < lp.lvt) {
    // Below an event already committed (a safe one commits as soon as it runs): nothing can
    // undo that one, and the horizon promised that this could not happen.
    if (e->key_ < lp.freed_key) [[unlikely]] {
      ++safe_violations_;
      broken("a straggler below an event already committed", lp.id, e->key_.time);
    }
    ++primary_;
    ++causes_[e->type_].primary;
    rollback(lp, first_after(lp, e->key_));
  }
  push_pending(e);
}

// The anti-message names its twin: processed (roll back to it), pending, or not yet received.
// In the last two cases it is only marked, and dropped where it is next met, so neither the
// pending set nor the inbox is searched and no set of waiting anti-messages is kept.
//
// The twin is found by address among the processed events of its key: there may be two. An
// event forwarded after its LP moved overtakes nothing, but the sender's next messages go to
// the new worker directly, so a rolled-back sender's re-sent positive (the same key) can arrive
// and run before the anti-message of the first one, which took the longer way.
inline void Worker::receive_anti(Lp& lp, Event* anti) {
  Event* twin = anti->twin();
  if (!(twin->key_ == anti->key_) || twin->dst_ != anti->dst_) [[unlikely]] {
    broken("an anti-message that does not match its twin", lp.id, anti->key_.time);
    pool_.release(anti);
    return;
  }
  if (anti->key_ <= lp.lvt) {
    Index i = first_at_or_after(lp, anti->key_);
    const Index end = lp.processed.end();
    while (i < end && lp.processed[i].ev != twin && lp.processed[i].ev->key_ == anti->key_) ++i;
    if (i < end && lp.processed[i].ev == twin) {
      ++secondary_;
      ++causes_[twin->type_].secondary;
      rollback(lp, i);  // back in the pending set now
    }
  }
  twin->flags_ |= Event::kCancelled;
  ++lp.cancelled_waiting;
  ++lazy_cancelled_;
  pool_.release(anti);
}

inline void Worker::release_all() {
  while (!heap_.empty()) pool_.release(heap_.pop());
  for (Event* e : deferred_) pool_.release(e);
  deferred_.clear();
  for (Event* e : staged_) pool_.release(e);
  staged_.clear();
  for (Event* e : take_inbox()) pool_.release(e);
  outbox_.release_all([&](Event* e) { pool_.release(e); });
}

}  // namespace uavwarp::detail::optimistic
