// The worker's side of GVT rounds and what follows a completed one: its cut, completing a round
// (GVT, the memory throttle, a planned LP move), committing and fossil-collecting its LPs, and
// handing an LP to another worker or taking one in. Part of worker.hpp, included only by it.
#pragma once

#include <chrono>
#include <cmath>
#include <mutex>

namespace uavwarp::detail::optimistic {

// A message from another worker, taken in: a message of a newer colour says that round has
// started, and this worker joins it first.
inline void Worker::account_receipt(const Event* e) {
  if (e->round_ > my_round()) cut(e->round_);
  gvt_member_.on_receipt(*e);
}

// This worker's cut: what it holds for others goes out first (the round cannot end while they
// are held here), then its earliest pending time and, for the round's completer, its memory,
// counts and waiting time.
inline void Worker::cut(std::uint64_t r) {
  const double floor = setup_.inputs != nullptr && id_ == 0 ? take_external() : kInf;
  flush_sends();
  double m = std::min(floor, heap_.empty() ? kInf : heap_.top_time());
  for (const Event* d : deferred_) m = std::min(m, d->key_.time);
  gvt_member_.cut(r, m, [&] {
    slot_.mem_bytes.store(memory_in_use(), std::memory_order_relaxed);
    slot_.pending_bytes.store(pending_bytes_, std::memory_order_relaxed);
    slot_.committed.store(committed_, std::memory_order_relaxed);
    slot_.processed.store(processed_, std::memory_order_relaxed);
    slot_.idle_ns.store(idle_ns_ + (idling_ ? idle_episode_ns() : 0), std::memory_order_relaxed);
    slot_.lp_count.store(static_cast<std::uint32_t>(lps_.size()), std::memory_order_relaxed);
  });
}

// Worker 0 at its cut: every external input posted so far goes to its LP's worker before the cut,
// so the round counts it (in transit, or pending here). Returns the bound on the round's GVT
// for those not posted yet: the earliest time one may have, less the lookahead, so that the
// round's safe horizon (GVT + lookahead) stays below every input still to come.
[[gnu::cold, gnu::noinline]] inline double Worker::take_external() {
  const Time next = setup_.inputs->take(kInf, [&](PendingEvent&& p) {
    inputs_taken_ += p.key.time < end_ ? 1 : 0;
    Event* e = make_event(p, [&](std::size_t n) { return pool_.allocate(n); });
    const unsigned w = sh_.worker_of_lp[setup_.lp_of[e->dst_]].load(std::memory_order_acquire);
    if (w == id_)
      deferred_.push_back(e);  // a straggler to its LP, maybe: received between events
    else
      send_remote(e, w);
  });
  return next - lookahead_;
}

inline void Worker::gvt_step() {
  const std::uint64_t r = sh_.rounds.started();
  if (r > my_round()) cut(r);
  if (my_round() > sh_.rounds.done() && (++complete_polls_ & 63) == 0) try_complete(my_round());
  const std::uint64_t done = sh_.rounds.done();
  if (done > seen_round_) {
    throttled_ = sh_.throttle.throttled();
    update_bounded();
    // Every round completed since this worker last looked, oldest first, each with its own GVT
    // from the history: usually just `done`, but on the UAV paper scenario at 2 threads one
    // worker found two at once in 3% of the rounds (its profile lacked their rows when only the
    // latest was collected). Read by round number, a row's GVT is its round's even when a newer
    // round completes meanwhile (the latest GVT, read here before, could already be that one's).
    // A round after a move to this worker waits until the LP has arrived (a few events later:
    // its worker lets it go as soon as it has committed the move's round).
    constexpr std::uint64_t kHistory = GvtRounds::kHistory;
    const std::uint64_t oldest = done >= kHistory ? done - kHistory + 1 : 1;
    const std::uint64_t seen = seen_round_;
    for (std::uint64_t k = std::max(seen_round_ + 1, oldest); k <= done; ++k) {
      if (!take_arrived_lp(k)) break;
      gvt_ = sh_.rounds.gvt_of(k);
      fossil_collect(gvt_, k);
      seen_round_ = k;
    }
    if (seen_round_ == seen) return;
    if (safe_horizon_) {
      safe_ = gvt_ + lookahead_;
      safe_round_ = seen_round_;
    }
    if (adaptive_) lead_.update(gvt_, processed_, rolled_back_, gvt_interval_);
    if (!(gvt_ < end_) || sh_.fail_round.load(std::memory_order_acquire) <= done) {
      finished_ = true;
      // Pending events are never below GVT (cancelled ones included: GVT counts them).
      if (!heap_.empty() && heap_.top_time() < std::min(gvt_, end_)) [[unlikely]]
        broken("an event below GVT was left unrun", sh_.setup.lp_of[heap_.top_event()->dst_],
               heap_.top_time());
    }
  }
}

inline void Worker::try_complete(std::uint64_t r) {
  std::optional<double> claimed;
  if (multi_) {  // the round after the last completed one, once every process agrees
    const std::optional<RankRounds::Completed> c = sh_.rank_rounds.poll(sh_.rounds, *sh_.ic, [&] {
      double m = kInf;
      for (const auto& ws : sh_.slots) m = std::min(m, ws.lvt_hint.load(std::memory_order_relaxed));
      return m;
    });
    if (!c) return;
    r = c->round;
    claimed = c->gvt;
  } else {
    claimed = sh_.rounds.claim(r);
  }
  if (!claimed) return;
  double g = *claimed;
  std::int64_t mem = 0, pending = 0;
  for (const auto& s : sh_.slots) {
    mem += s.mem_bytes.load(std::memory_order_relaxed);
    pending += s.pending_bytes.load(std::memory_order_relaxed);
  }
  const double old = sh_.rounds.gvt();
  if (fault(Fault::gvt_backwards) && std::isfinite(old) && old > 0) g = old - 1;
  if (fault(Fault::gvt_too_high) && std::isfinite(g)) g += 1000;
  if (g < old) [[unlikely]] {  // cannot happen for a correct cut
    broken("GVT went backwards", -1, g, old);
    return;
  }
  if (auto failure = sh_.throttle.update(mem, pending, g)) sh_.fail(std::move(*failure));
  sh_.balancer.plan(
      r,
      [&] {
        return static_cast<std::int64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                             std::chrono::steady_clock::now() - sh_.t0)
                                             .count());
      },
      [&](unsigned w) {
        const WorkerSlot& ws = sh_.slots[w];
        return LoadBalancer::Load{ws.idle_ns.load(std::memory_order_relaxed),
                                  ws.processed.load(std::memory_order_relaxed),
                                  ws.lp_count.load(std::memory_order_relaxed)};
      },
      [&](LpId l) { return sh_.worker_of_lp[l].load(std::memory_order_relaxed); },
      static_cast<LpId>(sh_.lp_store.size()));
  sh_.rounds.publish(r, g);
  // A worker drawn into the next round by another process's message waits for the others here.
  if (multi_ && sh_.rounds.cut_beyond(r)) sh_.rounds.start_next();
}

inline std::int64_t Worker::memory_in_use() const {
  std::int64_t m = pool_.in_use();
  for (const Lp* lp : lps_)
    m += static_cast<std::int64_t>(lp->processed.live_bytes() + lp->sent.live_bytes() +
                                   lp->state_bytes.live_bytes() + lp->out.live_bytes());
  return m;
}

// Commits every processed event below GVT (fingerprint, output, errors), then frees what no
// rollback can need any more: everything before the newest checkpoint at or below the commit
// point.
inline void Worker::fossil_collect(double g, std::uint64_t round) {
  Handoff h = take_spare();
  take_eager_records(g, h.records);
  const double wall = seconds_since(sh_.t0);
  LpStats wsum;
  for (Lp* lpp : lps_) {
    Lp& lp = *lpp;
    if (round <= lp.collected_round) continue;  // done by the worker it came from
    lp.collected_round = round;
    commit(lp, g, round, h.records);
    release_committed(lp);
    if (adaptive_chi_) adapt_checkpoint_interval(lp);
    if (setup_.profile_rows) {
      const LpStats d{lp.stats.committed - lp.reported.committed,
                      lp.stats.processed - lp.reported.processed,
                      lp.stats.rolled_back - lp.reported.rolled_back,
                      lp.stats.rollbacks - lp.reported.rollbacks};
      h.rows.push_back({round, wall, g, lp.id, profile_worker(), lp.lvt.time, d});
      wsum.committed += d.committed;
      wsum.processed += d.processed;
      wsum.rolled_back += d.rolled_back;
      wsum.rollbacks += d.rollbacks;
      lp.reported = lp.stats;
    }
  }
  if (setup_.profile_rows)
    h.rows.push_back(
        {round, wall, g, -1, profile_worker(), heap_.empty() ? kInf : heap_.top_time(), wsum});
  if (!h.records.order.empty() || !h.rows.empty()) {
    const auto by_key = [&](std::uint64_t a, std::uint64_t b) {
      return reinterpret_cast<const RecordHeader*>(h.records.data.data() + a)->key <
             reinterpret_cast<const RecordHeader*>(h.records.data.data() + b)->key;
    };
    // Usually in order already: safe events commit as they run, in key order (the merge sort cost
    // 1% of optimistic T=1 on large.toml when it ran anyway).
    if (!std::is_sorted(h.records.order.begin(), h.records.order.end(), by_key))
      std::stable_sort(h.records.order.begin(), h.records.order.end(), by_key);
    std::lock_guard lock(slot_.handoff_mu);
    slot_.handoffs.push_back(std::move(h));
  } else {
    spare_ = std::move(h);  // nothing to hand off (a model without output, no profile)
  }
  slot_.committed_round.store(round, std::memory_order_release);
  slot_.committed_gvt.store(g, std::memory_order_release);
  if (const auto m = sh_.balancer.current();
      m && m->from == id_ && round >= m->round && sh_.worker_of_lp[m->lp].load() == id_)
    give_away(*sh_.lp_store[m->lp], m->to);
}

// Frees what no rollback of lp can need any more (lp/fossil_collection.hpp).
inline void Worker::release_committed(Lp& lp) {
  if (multi_)  // a committed positive from another process leaves the table as it is freed
    free_committed(lp, pool_, true, [&](const Event* e) {
      if (e->flags_ & Event::kTwinned) twins_.forget(e);
    });
  else
    free_committed(lp, pool_);
}

inline void Worker::commit(Lp& lp, double g, std::uint64_t round, RecordBatch& batch) {
  Index i = lp.commit_idx;
  const Index end = lp.processed.end();
  // Locals: the fingerprint's stores could alias the log's indices, which would otherwise be
  // reloaded for every event.
  const ProcessedEntry* const pe = lp.processed.at_ptr(i);
  const Index n = end - i;
  Fingerprint& fp = sh_.fp;
  Index k = 0;
  if (!lp.error) {
    // The events were processed long ago and are out of cache: ask for them a few ahead.
    constexpr Index kAhead = 8;
    for (Index j = 0; j < std::min(n, kAhead); ++j) __builtin_prefetch(pe[j].ev);
    for (; k < n && pe[k].ev->key_.time < g; ++k) {
      if (k + kAhead < n) __builtin_prefetch(pe[k + kAhead].ev);
      fp.commit(*pe[k].ev);
    }
  } else {
    for (; k < n && pe[k].ev->key_.time < g; ++k) {
      const Event& ev = *pe[k].ev;
      if (lp.error->first == ev.key_) {
        sh_.fail_committed(ev.key_, lp.error->second, round);
        return;  // nothing after a failed event commits
      }
      fp.commit(ev);
    }
  }
  i += k;
  lp.stats.committed += i - lp.commit_idx;
  committed_ += i - lp.commit_idx;
  // Move the committed output into the batch.
  const Index out_end = i < end ? lp.processed[i].out_begin : lp.out.end();
  for (Index o = lp.out.begin(); o < out_end;) {
    const auto* hdr = reinterpret_cast<const RecordHeader*>(lp.out.at_ptr(o));
    batch.order.push_back(batch.data.size());
    append_record(batch.data, *hdr, lp.out.at_ptr(o) + sizeof(RecordHeader));
    o += record_span(hdr->len);
  }
  lp.out.drop_front(out_end);
  lp.commit_idx = i;
}

inline Handoff Worker::take_spare() {
  if (spare_) {
    Handoff h = std::move(*spare_);
    spare_.reset();
    return h;
  }
  std::lock_guard lock(slot_.handoff_mu);
  if (slot_.spare.empty()) return {};
  Handoff h = std::move(slot_.spare.back());
  slot_.spare.pop_back();
  h.records.clear();
  h.rows.clear();
  return h;
}

// Lets an LP go, after committing the move's round: its pending events leave the pending set
// (cancelled ones are dropped) and go to the new worker as messages, counted for GVT like any
// other; events for it that are in transit here arrive later and are passed on (receive()).
inline void Worker::give_away(Lp& lp, unsigned to) {
  lps_.erase(std::find(lps_.begin(), lps_.end(), &lp));
  moving_.clear();
  lp.safe_from_round = my_round() + 1;  // the moving events are counted in that round
  heap_.remove_if([&](Event* e) {
    if (&lp_of(e) != &lp) return false;
    pending_bytes_ -= static_cast<std::int64_t>(EventPool::block_bytes(e->size_class_));
    if (e->flags_ & Event::kCancelled)
      drop_cancelled(e);
    else
      moving_.push_back(e);
    return true;
  });
  // This worker is done with the LP. Whoever sees the new owner (and sends the LP an event)
  // then sees everything this worker wrote to it; the new owner takes the LP into its set only
  // after the owner has changed, so a move planned after that finds every owner current.
  sh_.worker_of_lp[lp.id].store(to, std::memory_order_release);
  sh_.balancer.hand_over(&lp);
  for (Event* e : moving_) send_remote(e, to);
  outbox_.flush(to);
}

// Before committing round k: false while an LP announced for this worker at a round before k
// has not arrived yet; takes it into this worker's set once it has.
inline bool Worker::take_arrived_lp(std::uint64_t k) {
  const auto m = sh_.balancer.current();
  if (!m || m->to != id_ || k <= m->round) return true;
  Lp* lp = sh_.balancer.take_handed();
  if (lp == nullptr) return false;
  lps_.push_back(lp);
  return true;
}

}  // namespace uavwarp::detail::optimistic
