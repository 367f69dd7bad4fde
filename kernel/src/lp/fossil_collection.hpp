// Fossil collection of one LP, after its events below GVT have been committed: frees everything
// before the newest checkpoint at or below the commit point (no rollback can need it any more),
// and the checkpoint interval chosen from how much of its work rolls back.
#pragma once

#include <algorithm>
#include <cmath>

#include "event_pool.hpp"
#include "lp/lp.hpp"

namespace uavwarp::detail::optimistic {

// Frees the sender's copies of what went to other processes among records [begin, end).
inline void free_shadows(Lp& lp, Index end, EventPool& pool) {
  for (Index i = lp.sent.begin(); i < end; ++i)
    if (is_shadow(lp.sent[i])) pool.release(sent_event(lp.sent[i]));
}

// shadows: the run spans processes, so some send records hold copies to free; before_release
// sees each event before it is freed (the table of positives from other processes forgets them).
template <class BeforeRelease>
void free_committed(Lp& lp, EventPool& pool, bool shadows, BeforeRelease&& before_release) {
  const Index begin = lp.processed.begin();
  const Index end = lp.processed.end();
  const Index ci = lp.commit_idx;
  Index keep;
  if (ci == end) {
    keep = end;
    lp.force_ckpt = true;  // the next event starts a fresh checkpoint
  } else {
    keep = ci;
    // At or before the newest safe entry nothing rolls back; past it, the entries start with a
    // checkpoint, so the walk back ends there at the latest.
    if (ci > lp.safe_end)
      while (!lp.processed[keep].checkpoint) --keep;
  }
  if (keep == begin) return;
  // Read before the release: a released block may at once be reused by the worker that owns it.
  lp.freed_key = lp.processed[keep - 1].ev->key_;
  const ProcessedEntry* const pe = lp.processed.at_ptr(begin);
  for (Index j = 0, n = keep - begin; j < n; ++j) {
    before_release(pe[j].ev);
    pool.release(pe[j].ev);
  }
  if (keep < end) {
    const ProcessedEntry& k = lp.processed[keep];
    if (shadows) free_shadows(lp, k.sent_begin, pool);
    lp.sent.drop_front(k.sent_begin);
    lp.state_bytes.drop_front(k.bytes_begin);
  } else {
    if (shadows) free_shadows(lp, lp.sent.end(), pool);
    lp.sent.drop_front(lp.sent.end());
    lp.state_bytes.drop_front(lp.state_bytes.end());
  }
  lp.processed.drop_front(keep);
}

inline void free_committed(Lp& lp, EventPool& pool, bool shadows = false) {
  free_committed(lp, pool, shadows, [](const Event*) {});
}

// The square-root rule of Lin et al.: χ ≈ sqrt(2 · events per rolled-back event), with the
// cost of a checkpoint taken as that of an event.
inline void adapt_checkpoint_interval(Lp& lp) {
  const double good = static_cast<double>(lp.stats.processed - lp.stats.rolled_back);
  const double bad = static_cast<double>(lp.stats.rolled_back) + 1.0;
  const double chi = std::sqrt(2.0 * good / bad);
  lp.chi = static_cast<std::uint32_t>(std::clamp(chi, 1.0, 64.0));
}

}  // namespace uavwarp::detail::optimistic
