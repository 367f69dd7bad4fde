// LPs that move between processes (RunOptions::rank_balance_every).
//
// Within a process the load balancer (balance/) hands an LP from one worker to another by
// pointer. Between processes an LP's actors, their pending events and their fingerprint words
// would have to travel while other processes may still send to them, so the move waits for a
// clean cut: the end of a segment of a run in segments, where everything below the segment's end
// is committed and nothing above it has run. There rank 0 sees how fast each process went over
// the segment and cuts the blocks of LPs anew; the actors that change process go, as their
// saved states, fingerprint words and pending events, through rank 0 to their new process,
// which builds them (Model::rebuild_only) and restores them; the old one drops them. Nothing the
// next segment does depends on where an LP ran before, so results are those of a run without moves.
#include <algorithm>
#include <cstdlib>
#include <cstring>

#include "executor.hpp"
#include "uavwarp/state.hpp"

namespace uavwarp::detail {

void Setup::even_blocks() {
  lp_worker.resize(lps);
  for (LpId l = 0; l < lps; ++l)
    lp_worker[l] = static_cast<unsigned>(std::uint64_t{l} * ranks * threads / lps);
  rank_first.assign(ranks + 1, lps);
  for (LpId l = lps; l-- > 0;) rank_first[rank_of_lp(l)] = l;
  rank_first[ranks] = lps;
}

void Setup::set_blocks(std::vector<LpId> first) {
  rank_first = std::move(first);
  for (unsigned r = 0; r < ranks; ++r) {
    const LpId b = rank_first[r], n = rank_first[r + 1] - b;
    for (LpId l = b; l < rank_first[r + 1]; ++l)
      lp_worker[l] = r * threads + static_cast<unsigned>(std::uint64_t{l - b} * threads / n);
  }
}

std::vector<LpId> balanced_blocks(std::span<const LpId> first, std::span<const double> busy,
                                  std::span<const std::uint64_t> lp_events, LpId min_lps,
                                  double gain) {
  const std::size_t ranks = busy.size();
  const LpId lps = first[ranks];
  std::vector<LpId> out(first.begin(), first.end());
  std::vector<double> cum(lps + 1, 0.0);  // events of the LPs before l
  for (LpId l = 0; l < lps; ++l) cum[l + 1] = cum[l] + static_cast<double>(lp_events[l]);
  std::vector<double> speed(ranks);
  double before = 0, speeds = 0;
  for (std::size_t r = 0; r < ranks; ++r) {
    const double w = cum[first[r + 1]] - cum[first[r]];
    if (!(busy[r] > 0) || !(w > 0)) return out;  // nothing to measure a speed by
    speed[r] = w / busy[r];
    speeds += speed[r];
    before = std::max(before, busy[r]);
  }
  // Each process's share of the events in proportion to its speed: all would then take tau.
  const double tau = cum[lps] / speeds;
  double target = 0;
  for (std::size_t r = 0; r + 1 < ranks; ++r) {
    target += speed[r] * tau;
    const LpId lo = out[r] + min_lps;
    const LpId hi = lps - static_cast<LpId>(ranks - 1 - r) * min_lps;
    // The bound whose prefix of events comes nearest the target.
    LpId b = static_cast<LpId>(std::lower_bound(cum.begin(), cum.end(), target) - cum.begin());
    if (b > 0 && b <= lps && target - cum[b - 1] < cum[std::min(b, lps)] - target) --b;
    out[r + 1] = std::clamp(std::min(b, lps), lo, hi);
  }
  double after = 0;
  for (std::size_t r = 0; r < ranks; ++r)
    after = std::max(after, (cum[out[r + 1]] - cum[out[r]]) / speed[r]);
  if (!(after < before * (1.0 - gain))) return std::vector<LpId>(first.begin(), first.end());
  return out;
}

// A single segment's speeds are noisy: on the development VM a process was held up for 50 ms
// now and then (its core lent elsewhere), which made it look half as fast for one segment, and
// moving LPs on that moved them back after the next. So a bound moves only when two segments in
// a row asked for it to move the same way, and then only as far as the nearer of the two asked.
std::vector<LpId> confirmed_blocks(std::span<const LpId> now, std::span<const LpId> before,
                                   std::span<const LpId> proposed) {
  std::vector<LpId> next(now.begin(), now.end());
  if (before.size() != now.size()) return next;
  for (std::size_t b = 1; b + 1 < now.size(); ++b) {
    const auto want = [&](LpId p) { return static_cast<std::int64_t>(p) - now[b]; };
    const std::int64_t x = want(before[b]), y = want(proposed[b]);
    if ((x > 0 && y > 0) || (x < 0 && y < 0))
      next[b] = static_cast<LpId>(now[b] + (std::abs(x) < std::abs(y) ? x : y));
  }
  // Each bound moved within what one proposal allowed, and proposals keep every block at least
  // min_lps wide; bounds taken from two proposals could still cross: then none moves.
  for (std::size_t b = 0; b + 1 < next.size(); ++b)
    if (!(next[b] < next[b + 1])) return std::vector<LpId>(now.begin(), now.end());
  return next;
}

namespace {

// Tests' moves (Tuning::rank_forced_moves): segment end s moves `count` LPs across bound
// 1 + s % (ranks - 1), towards the higher rank on even passes over the bounds and back on odd
// ones, as far as each block keeps `threads` LPs.
std::vector<LpId> forced_blocks(const Setup& setup, unsigned count) {
  std::vector<LpId> next = setup.rank_first;
  const std::uint64_t s = setup.segments_ended;
  const unsigned b = 1 + static_cast<unsigned>(s % (setup.ranks - 1));
  const bool up = (s / (setup.ranks - 1)) % 2 == 1;  // the bound goes up: rank b gives LPs
  const LpId lo = next[b - 1] + setup.threads, hi = next[b + 1] - setup.threads;
  next[b] =
      up ? std::min<LpId>(hi, next[b] + count) : (next[b] > lo + count ? next[b] - count : lo);
  return next;
}

}  // namespace

Time rank_balance_period(const Setup& setup) {
  const RunOptions& o = setup.options;
  if (setup.ranks < 2 || o.mode != Mode::optimistic || !setup.model.relocatable() ||
      !setup.model.resumable() || setup.inputs != nullptr)
    return 0;
  return o.rank_balance_every;
}

void balance_ranks(Setup& setup, const RunStats& part, SegmentOut& out) {
  Interconnect& ic = *setup.ic;
  const bool root = setup.rank == 0;
  // Rank 0 decides; every process learns the new bounds from it.
  std::vector<std::byte> bounds;
  if (root && part.per_rank.size() == setup.ranks && part.per_lp.size() == setup.lps) {
    std::vector<double> busy(setup.ranks);
    for (unsigned r = 0; r < setup.ranks; ++r)
      busy[r] = part.per_rank[r].wall_seconds * setup.threads - part.per_rank[r].idle_seconds;
    std::vector<std::uint64_t> events(setup.lps);
    for (LpId l = 0; l < setup.lps; ++l) events[l] = part.per_lp[l].committed;
    const Tuning& tuning = setup.options.tuning;
    const std::vector<LpId> proposed =
        balanced_blocks(setup.rank_first, busy, events, setup.threads, tuning.rank_balance_gain);
    std::vector<LpId> next = tuning.rank_forced_moves > 0
                                 ? forced_blocks(setup, tuning.rank_forced_moves)
                                 : confirmed_blocks(setup.rank_first, setup.proposed, proposed);
    setup.proposed = proposed;
    if (next != setup.rank_first) {
      const auto b = std::as_bytes(std::span(next));
      bounds.assign(b.begin(), b.end());
    }
  }
  ++setup.segments_ended;
  ic.broadcast(bounds);
  if (bounds.empty()) return;
  std::vector<LpId> next(setup.ranks + 1);
  std::memcpy(next.data(), bounds.data(), std::min(bounds.size(), next.size() * sizeof(LpId)));

  // Which actors move: every process works it out from the bounds before and after.
  const std::vector<unsigned> before = setup.lp_worker;
  setup.set_blocks(next);
  const std::size_t n = setup.lp_of.size();
  auto rank_before = [&](ActorId a) { return before[setup.lp_of[a]] / setup.threads; };
  std::uint64_t moved_lps = 0;
  for (LpId l = 0; l < setup.lps; ++l)
    moved_lps += before[l] / setup.threads != setup.lp_worker[l] / setup.threads ? 1 : 0;
  setup.rank_moves += moved_lps;

  // Each process hands rank 0 what it lets go of (the states, fingerprint words and pending
  // events of its actors that move), and rank 0 hands all of it to every process.
  auto moves_from_here = [&](ActorId a) { return rank_before(a) == setup.rank && !setup.local(a); };
  Checkpoint leaving;
  leaving.actors.resize(n);
  leaving.fingerprint.assign(2 * n, 0);
  for (ActorId a = 0; a < n; ++a) {
    if (!moves_from_here(a)) continue;
    save_actor(*setup.actors[a], leaving.actors[a]);
    leaving.fingerprint[2 * a] = out.fingerprint[2 * a];
    leaving.fingerprint[2 * a + 1] = out.fingerprint[2 * a + 1];
  }
  for (const PendingEvent& p : out.pending)
    if (moves_from_here(p.dst)) leaving.pending.push_back(p);
  const std::vector<std::vector<std::byte>> all = ic.gather(encode_checkpoint(leaving));
  std::vector<std::byte> bundle;
  if (root) {
    Checkpoint moved;
    moved.actors.resize(n);
    moved.fingerprint.assign(2 * n, 0);
    for (unsigned r = 0; r < setup.ranks; ++r) {
      Checkpoint part_r = decode_checkpoint(all[r]);
      if (part_r.actors.size() != n || part_r.fingerprint.size() != 2 * n)
        throw InternalError("internal error: a process's moving actors");
      for (ActorId a = 0; a < n; ++a) {
        if (rank_before(a) != r || setup.rank_of_lp(setup.lp_of[a]) == r) continue;
        moved.actors[a] = std::move(part_r.actors[a]);
        moved.fingerprint[2 * a] = part_r.fingerprint[2 * a];
        moved.fingerprint[2 * a + 1] = part_r.fingerprint[2 * a + 1];
      }
      for (PendingEvent& p : part_r.pending) moved.pending.push_back(std::move(p));
    }
    bundle = encode_checkpoint(moved);
  }
  ic.broadcast(bundle);
  const Checkpoint in = decode_checkpoint(bundle);

  setup.model.rebuild_only([&setup](ActorId a) { return setup.local(a); });
  setup.actors = setup.model.actors();
  if (setup.actors.size() != n)
    throw InternalError("internal error: model '" + std::string(setup.model.name()) + "' rebuilt " +
                        std::to_string(setup.actors.size()) + " actors of " + std::to_string(n));
  StateReader reader;
  for (ActorId a = 0; a < n; ++a) {
    const bool here = setup.local(a);
    ActorBase* actor = setup.actors[a];
    if (here != (actor != nullptr))
      throw InternalError("internal error: model '" + std::string(setup.model.name()) +
                          "' did not rebuild actor " + std::to_string(a) + " where it runs");
    if (!here || rank_before(a) == setup.rank) continue;
    const Checkpoint::ActorState& s = in.actors[a];
    bind_actor(setup, *actor, a);
    if (restore_actor(*actor, s, reader) != s.state.size())
      throw InternalError("internal error: actor " + std::to_string(a) + " of model '" +
                          std::string(setup.model.name()) + "' read " +
                          std::to_string(reader.consumed()) + " bytes of its " +
                          std::to_string(s.state.size()) + " when it moved between processes");
    out.fingerprint[2 * a] = in.fingerprint[2 * a];
    out.fingerprint[2 * a + 1] = in.fingerprint[2 * a + 1];
  }
  // After a gather rank 0 holds every pending event already.
  if (!(root && out.gathered)) {
    for (const PendingEvent& p : in.pending)
      if (setup.local(p.dst)) out.pending.push_back(p);
    sort_pending(out.pending);
  }
}

}  // namespace uavwarp::detail
