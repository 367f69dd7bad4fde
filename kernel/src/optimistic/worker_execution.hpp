// The worker's execution: running an event (safe ones without state saving, committed as soon
// as they run when nothing before them is pending commit), rolling an LP back (anti-messages,
// state restored from the checkpoint, coast forward). Part of
// worker.hpp, included only by it.
#pragma once

namespace uavwarp::detail::optimistic {

inline void Worker::process(Event* e) {
  if (e->key_.time < gvt_) [[unlikely]]  // GVT promised nothing below it would run again
    broken("an event below GVT ran", sh_.setup.lp_of[e->dst_], e->key_.time);
  ActorBase& a = *actors_[e->dst_];
  Lp& lp = *sh_.lp_store[a.lp_];
  high_water_ = std::max(high_water_, e->key_.time);
  ProcessedEntry pe{e, lp.sent.end(), lp.state_bytes.end(), lp.out.end(), 0, 0, 0, 0, false, false};
  cur_safe_ = e->key_.time < safe_ && safe_round_ >= lp.safe_from_round;
  // A safe event makes everything its LP ran before it final: those entries order before it, so
  // below the safe horizon too, and no straggler or anti-message can reach them. Commit them now,
  // while GVT may still be below them (fossil collection would wait for it), and this one as soon
  // as it has run. An LP with an error keeps to the ordinary path, which stops at the earliest.
  if (cur_safe_ && lp.commit_idx != lp.processed.end() && !lp.error) commit_final(lp);
  const bool eager = cur_safe_ && lp.commit_idx == lp.processed.end();
  cur_eager_ = eager;
  const std::size_t eager_mark = eager_.order.size();
  if (cur_safe_) {
    // Nothing can undo it: no snapshot, no send records. The next event that is not safe
    // starts a checkpoint epoch, so no rollback restores a state from before this one.
    pe.safe = true;
    lp.force_ckpt = true;
    ++events_safe_;
  } else {
    if (lp.force_ckpt || lp.since_ckpt >= lp.chi) {
      pe.checkpoint = true;
      lp.epoch = lp.processed.end();
      lp.since_ckpt = 0;
      lp.force_ckpt = false;
    }
    ++lp.since_ckpt;
    if (a.saved_epoch_ != lp.epoch) saver_.save(lp, a, pe);
  }
  cur_lp_ = &lp;
  cur_key_ = &e->key_;
  cur_actor_ = e->dst_;
  ctx_.bind(a, e->key_);
  a.on_event(ctx_, *e);
  if (!heap_.empty()) prefetch_actor(*heap_.top_event(), actors_);
  if (message_log_) {
    const MessageLogRecord rec{e->digest_, e->dst_, e->type_};
    emit(kMessageLogChannel, {reinterpret_cast<const std::byte*>(&rec), sizeof rec});
  }
  cur_safe_ = cur_eager_ = false;
  ++lp.stats.processed;
  ++processed_;
  lp.lvt = e->key_;
  if (eager) {
    if (!(lp.error && lp.error->first == e->key_)) {
      commit_now(lp, e);
      return;
    }
    // An event that failed keeps to the ordinary path, where the run stops on the earliest
    // error: its records go back to the LP's tentative output.
    for (std::size_t i = eager_mark; i < eager_.order.size(); ++i) {
      const auto* hdr = reinterpret_cast<const RecordHeader*>(eager_.data.data() + eager_.order[i]);
      write_record(lp.out.append(record_span(hdr->len)), *hdr,
                   reinterpret_cast<const std::byte*>(hdr) + sizeof(RecordHeader));
    }
    if (eager_mark < eager_.order.size()) eager_.data.resize(eager_.order[eager_mark]);
    eager_.order.resize(eager_mark);
  }
  if (pe.safe) lp.safe_end = lp.processed.end() + 1;  // one past the entry pushed now
  lp.processed.push_back(pe);
}

// Commits a safe event of an LP with nothing uncommitted, right after it ran: its fingerprint
// and statistics now, its output records (emit() wrote them to eager_) when GVT passes them (a
// worker's batches to the commit thread stay sorted and increasing), the event back to the pool
// while its lines are still in cache.
inline void Worker::commit_now(Lp& lp, Event* e) {
  sh_.fp.commit(*e);
  ++lp.stats.committed;
  ++committed_;
  lp.freed_key = e->key_;
  if (e->flags_ & Event::kTwinned) twins_.forget(e);
  pool_.release(e);
}

// Commits every entry of lp (a safe event is about to run in it, so none can roll back) and frees
// them: their output joins the eagerly committed records, which go out once GVT passes them.
inline void Worker::commit_final(Lp& lp) {
  committed_early_ += lp.processed.end() - lp.commit_idx;
  commit(lp, kInf, seen_round_, eager_);
  release_committed(lp);
}

// Moves the eagerly committed records below g into a round's batch.
inline void Worker::take_eager_records(double g, RecordBatch& batch) {
  std::size_t below = 0;
  for (std::size_t i = 0; i < eager_.order.size(); ++i) below += eager_.header(i).key.time < g;
  // A round that finds GVT where it was (the slice still running somewhere) takes none: the
  // records wait where they are. (Copied to eager_rest_ and back at every such round, as before,
  // they cost 2% of optimistic T=1's instructions on large.toml, 4.6 rounds per slice there.)
  if (below == 0) return;
  if (below == eager_.order.size() && batch.order.empty()) {  // GVT has passed all of them
    std::swap(eager_, batch);
    eager_.clear();
    return;
  }
  eager_rest_.clear();
  for (const std::uint64_t off : eager_.order) {
    const auto* hdr = reinterpret_cast<const RecordHeader*>(eager_.data.data() + off);
    RecordBatch& to = hdr->key.time < g ? batch : eager_rest_;
    to.order.push_back(to.data.size());
    append_record(to.data, *hdr, eager_.data.data() + off + sizeof(RecordHeader));
  }
  std::swap(eager_, eager_rest_);
}

// Undoes processed entries [first, end): cancels what they sent, puts their events back in the
// pending set, restores state from the last checkpoint at or before `first` and coasts forward
// to `first` without re-sending.
inline void Worker::rollback(Lp& lp, Index first) {
  const Index end = lp.processed.end();
  if (first >= end) return;
  if (first < lp.commit_idx || lp.processed[first].ev->key_.time < gvt_) [[unlikely]] {
    broken("a rollback below the commit point", lp.id, lp.processed[first].ev->key_.time);
    return;
  }
  if (fault(Fault::safe_event_rolled_back)) lp.processed[end - 1].safe = true;
  // Where the coast forward starts, found before anything is undone: a rollback stopped by a
  // broken invariant leaves the LP as it was, for the cleanup.
  const bool no_ckpt = fault(Fault::coast_without_checkpoint);  // as if none were marked
  Index c = first;
  while (c > lp.processed.begin() && (no_ckpt || !lp.processed[c].checkpoint)) --c;
  if (no_ckpt || !lp.processed[c].checkpoint) [[unlikely]] {  // the first live entry is one
    broken("a coast-forward without a checkpoint to start from", lp.id,
           lp.processed[first].ev->key_.time);
    return;
  }
  ++lp.stats.rollbacks;
  rolled_back_since_flush_ = true;
  Index sent_end = lp.sent.end();
  for (Index i = end; i-- > first;) {
    ProcessedEntry& pe = lp.processed[i];
    for (Index s = pe.sent_begin; s < sent_end; ++s) send_anti(sent_event(lp.sent[s]));
    sent_end = pe.sent_begin;
    push_pending(pe.ev);
    if (pe.safe) [[unlikely]] {  // the horizon promised that this could not happen
      ++safe_violations_;
      broken("an event below the safe horizon was rolled back", lp.id, pe.ev->key_.time);
    }
    ++lp.stats.rolled_back;
    ++rolled_back_;
  }
  const ProcessedEntry& f = lp.processed[first];
  lp.sent.truncate(f.sent_begin);
  lp.out.truncate(f.out_begin);

  // Newest first, so that each actor ends with its earliest snapshot since the checkpoint; an
  // actor whose snapshot is undone must be saved again.
  for (Index i = end; i-- > c;) {
    const ProcessedEntry& pe = lp.processed[i];
    if (!pe.saved) continue;
    saver_.restore(lp, *actors_[pe.ev->dst_], pe);
    if (i >= first) actors_[pe.ev->dst_]->saved_epoch_ = kNoEpoch;
  }
  lp.state_bytes.truncate(f.bytes_begin);
  if (lp.error && !(lp.error->first < f.ev->key_)) lp.error.reset();
  lp.processed.truncate(first);

  lp.epoch = c;
  lp.since_ckpt = static_cast<std::uint32_t>(first - c);
  lp.force_ckpt = (c == first);
  coasted_ += first - c;
  for (Index i = c; i < first; ++i) {  // coast forward
    const Event* ev = lp.processed[i].ev;
    ctx_.bind(*actors_[ev->dst_], ev->key_, /*silent=*/true);
    actors_[ev->dst_]->on_event(ctx_, *ev);
  }
  lp.lvt = first > lp.processed.begin() ? lp.processed[first - 1].ev->key_ : lp.freed_key;
}

inline void Worker::send_anti(Event* twin) {
  Event* a = pool_.allocate(sizeof(Event*));
  a->key_ = twin->key_;
  if (fault(Fault::anti_mismatch)) ++a->key_.seq;
  a->dst_ = twin->dst_;
  a->set_twin(twin);
  a->flags_ = Event::kAnti;
  ++anti_messages_;
  route(a);
}

}  // namespace uavwarp::detail::optimistic
