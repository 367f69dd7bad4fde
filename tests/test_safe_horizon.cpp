// The optimistic executor's safe horizon: events below GVT + lookahead run without saving state
// and are never rolled back or cancelled, across seeds, interleavings, LP moves and lookaheads
// from none to larger than the run; a send below the lookahead is a model error, as in lock-step.
#include <gtest/gtest.h>

#include <string>

#include "test_support.hpp"

namespace uwtest {
namespace {

phold::Params phold_with_lookahead(Time lookahead) {
  phold::Params p;
  p.actors = 96;
  p.remote = 0.5;
  p.lookahead = lookahead;
  p.mean = 0.5;
  return p;
}

RunOptions optimistic(unsigned t, unsigned k, std::uint64_t seed, Time end) {
  RunOptions o = options(Mode::optimistic, t, k, end, seed);
  if (seed % 2 == 1) o.migrate_every = 2 + static_cast<unsigned>(seed % 4);  // LPs on the move
  if (seed % 3 == 0) o.gvt_interval = 64;
  return o;
}

// Lookaheads from a small share of the mean delay to one far beyond the run's length: the same
// results as sequential, safe events wherever the lookahead leaves room, none ever undone.
TEST(SafeHorizon, SafeEventsAreNeverRolledBackAtAnyLookahead) {
  const unsigned seeds = test_seeds(6);
  // Events committed early by a safe event after them, in the seeded interleavings: with real
  // threads whether any happens depends on timing, so only these are counted.
  std::uint64_t early = 0;
  for (const Time la : {0.05, 0.5, 2.0, 100.0}) {
    std::uint64_t safe = 0, processed = 0, rollbacks = 0;
    for (std::uint64_t seed = 1; seed <= seeds; ++seed) {
      SCOPED_TRACE("lookahead " + std::to_string(la) + " seed " + std::to_string(seed));
      const auto p = phold_with_lookahead(la);
      const Time end = la > 10 ? 2000.0 : 40.0;
      const RunStats ref = run_phold(p, options(Mode::sequential, 1, 1, end, seed));
      ASSERT_GT(ref.events_committed, 500u);
      for (unsigned t : {1u, 2u, 3u}) {
        const RunStats s = run_phold(p, optimistic(t, 7, seed, end));
        EXPECT_EQ(s.fingerprint, ref.fingerprint) << "T=" << t;
        EXPECT_EQ(s.events_committed, ref.events_committed) << "T=" << t;
        EXPECT_EQ(s.safe_horizon_violations, 0u) << "T=" << t;
        EXPECT_EQ(s.gvt_violations, 0u) << "T=" << t;
        EXPECT_LE(s.events_safe, s.events_committed);
        EXPECT_LE(s.events_committed_early, s.events_committed);
        safe += s.events_safe;
        processed += s.events_processed;
        if (t >= 2) rollbacks += s.rollbacks;
      }
      // The same interleaving machinery that the GVT oracle uses, with seeded schedules.
      phold::PholdModel model(p);
      Harness h(model, optimistic(3, 7, seed, end));
      ASSERT_LT(run_interleaved(h.cluster, seed * 7 + 1), 20'000'000u) << "livelock";
      const RunStats s = h.stats();
      EXPECT_EQ(h.fingerprint(), ref.fingerprint);
      EXPECT_EQ(s.safe_horizon_violations, 0u);
      safe += s.events_safe;
      rollbacks += s.rollbacks;
      early += s.events_committed_early;
    }
    EXPECT_GT(safe, 0u) << "lookahead " << la << ": no event ran below the horizon";
    EXPECT_LE(safe, processed);
    if (la < 1.0) {
      EXPECT_GT(rollbacks, 0u) << "lookahead " << la << ": nothing rolled back";
    }
  }
  // Safe events that followed speculative ones in their LP committed those early (the seeded
  // schedules do at lookahead 100, seeds 1 and 3), and the results above matched sequential's.
  EXPECT_GT(early, 0u) << "nothing was committed ahead of GVT";
}

// With no lookahead the horizon is GVT itself: nothing is below it.
TEST(SafeHorizon, ZeroLookaheadRunsNothingSafe) {
  auto p = phold_with_lookahead(0.0);
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const RunStats ref = run_phold(p, options(Mode::sequential, 1, 1, 30.0, seed));
    const RunStats s = run_phold(p, optimistic(2, 7, seed, 30.0));
    EXPECT_EQ(s.fingerprint, ref.fingerprint);
    EXPECT_EQ(s.events_safe, 0u);
    EXPECT_EQ(s.safe_horizon_violations, 0u);
  }
}

// kernel.safe_horizon = false: every event saves its state as before, with the same results.
TEST(SafeHorizon, TurnedOffRunsNothingSafeAndAgrees) {
  const auto p = phold_with_lookahead(0.5);
  const RunStats ref = run_phold(p, options(Mode::sequential, 1, 1, 40.0, 5));
  RunOptions o = optimistic(2, 7, 5, 40.0);
  // A window as wide as the lookahead: every event that runs past the first GVT round is below
  // the horizon of the round it runs in, however the threads are scheduled.
  o.window = p.lookahead;
  o.adaptive_window = false;
  const RunStats on = run_phold(p, o);
  o.safe_horizon = false;
  const RunStats off = run_phold(p, o);
  EXPECT_GT(on.events_safe, 0u);
  EXPECT_EQ(off.events_safe, 0u);
  EXPECT_EQ(on.fingerprint, ref.fingerprint);
  EXPECT_EQ(off.fingerprint, ref.fingerprint);
}

// The horizon rests on the declared lookahead: a committed send below it stops an optimistic run
// with the message lock-step gives, naming the mode, actor, message and delay.
TEST(SafeHorizon, ASendBelowTheLookaheadIsAModelError) {
  for (const Mode mode : {Mode::optimistic, Mode::lockstep}) {
    ScriptModel m(4, ScriptModel::StateKind::plain, 1.0);
    for (ActorId a = 0; a < 4; ++a) m.init(a, {kSelf, 1.0 + a, 1});
    m.on(1, {{kSelf, 1.5, 2}});
    m.on(2, {{1, 0.25, 3}});  // below the lookahead of 1.0
    RunOptions o = options(mode, 2, 4, 50.0);
    try {
      (void)uavwarp::run(m, o);
      FAIL() << "no error for a send below the lookahead";
    } catch (const RunError& e) {
      const std::string what = e.what();
      const std::string prefix = mode == Mode::optimistic ? "optimistic" : "lock-step";
      EXPECT_EQ(what.rfind(prefix + " mode: actor ", 0), 0u) << what;
      EXPECT_NE(what.find("with delay 0.25, below the model's lookahead 1"), std::string::npos)
          << what;
    }
  }
}

}  // namespace
}  // namespace uwtest

namespace uwtest {
namespace {

// Coasting forward re-executes events: work, counted in efficiency with the processed events.
TEST(OptimisticStats, CoastedEventsAreCountedAsWork) {
  auto p = phold_with_lookahead(0.05);
  p.remote = 1.0;
  RunOptions o = options(Mode::optimistic, 2, 7, 30.0, 3, /*chi=*/4);
  const auto r = run_phold_skewed(p, o, {16, 3});
  ASSERT_TRUE(r.finished);
  EXPECT_GT(r.stats.rollbacks, 0u);
  EXPECT_GT(r.stats.events_coasted, 0u) << "a rollback inside a 4-event epoch coasts forward";
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    o.seed = seed;
    const RunStats s = run_phold(p, o);
    const double work = static_cast<double>(s.events_processed + s.events_coasted);
    EXPECT_DOUBLE_EQ(s.efficiency, static_cast<double>(s.events_committed) / work);
    ASSERT_EQ(s.idle_seconds.size(), 2u) << "one figure per worker";
    for (double i : s.idle_seconds) EXPECT_GE(i, 0.0);
  }
  const RunStats seq = run_phold(p, options(Mode::sequential, 1, 1, 30.0, 1));
  EXPECT_TRUE(seq.idle_seconds.empty());
  EXPECT_EQ(seq.events_coasted, 0u);
}

}  // namespace
}  // namespace uwtest
