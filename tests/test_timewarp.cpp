// Time Warp cases built on purpose: ScriptModel actors on chosen LPs/workers, the optimistic
// Cluster driven step by step on the test thread. Each case checks the rollback counters the
// scenario implies and that the result equals a sequential run of the same model.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string>

#include "test_support.hpp"

namespace uwtest {
namespace {

using Kind = ScriptModel::StateKind;

// Common end-of-run checks: fingerprint, committed count and committed output equal sequential;
// no GVT violation; every cancelled positive was dropped (when asked: in a random model a twin may
// still sit beyond the end time, deep in the pending set, where it is never looked at).
void expect_like_sequential(Harness& h, ScriptModel& m, const Reference& ref,
                            bool all_cancelled_matched = true) {
  const RunStats s = h.stats();
  EXPECT_EQ(s.gvt_violations, 0u);
  EXPECT_EQ(s.safe_horizon_violations, 0u);
  EXPECT_EQ(s.events_committed, ref.stats.events_committed);
  EXPECT_EQ(s.events_processed, s.events_committed + s.events_rolled_back);
  EXPECT_EQ(h.fingerprint(), ref.stats.fingerprint);
  EXPECT_EQ(m.committed, ref.committed);
  EXPECT_EQ(m.total_count(), ref.stats.events_committed);
  if (all_cancelled_matched) {
    for (LpId l = 0; l < h.setup.lps; ++l) EXPECT_EQ(h.lp(l).cancelled_waiting, 0u) << "LP " << l;
  }
}

// ---- a straggler into processed events ----

std::unique_ptr<ScriptModel> straggler_model(Kind kind) {
  auto m = std::make_unique<ScriptModel>(2, kind);
  m->init(0, {kSelf, 1.0, 1});  // A (LP0, worker 0): t = 1, 2, 3, 4, ...
  m->on(1, {{kSelf, 1.0, 1}});
  m->init(1, {0, 1.5, 2});  // B (LP1, worker 1) -> A at t = 1.5
  return m;
}

TEST(TimeWarp, StragglerRollsBackProcessedEvents) {
  for (Kind kind : {Kind::plain, Kind::cereal}) {
    SCOPED_TRACE(kind == Kind::plain ? "memcpy state" : "cereal state");
    auto rm = straggler_model(kind);
    const Reference ref = run_sequential(*rm, options(Mode::sequential, 1, 2, 3.5));
    ASSERT_EQ(ref.stats.events_committed, 4u);  // A@1, A@1.5, A@2, A@3

    auto m = straggler_model(kind);
    Harness h(*m, options(Mode::optimistic, 2, 2, 3.5));
    ASSERT_EQ(h.setup.lp_of, (std::vector<LpId>{0, 1}));
    ASSERT_EQ(h.cluster.owners(), (std::vector<unsigned>{0, 1}));
    for (int i = 0; i < 3; ++i) ASSERT_TRUE(h.w(0).step());
    EXPECT_FALSE(h.w(0).step());  // t = 4 is not before the end
    EXPECT_EQ(h.lp(0).processed.size(), 3u);
    EXPECT_EQ(h.lp(0).lvt.time, 3.0);
    EXPECT_EQ(m->count(0), 3u);

    h.w(0).drain();  // the straggler at t = 1.5 arrives
    EXPECT_EQ(h.lp(0).lvt.time, 1.0);
    EXPECT_EQ(h.lp(0).processed.size(), 1u);
    EXPECT_EQ(m->count(0), 1u);  // state restored to "after t = 1"
    EXPECT_EQ(h.lp(0).stats.rollbacks, 1u);
    EXPECT_EQ(h.lp(0).stats.rolled_back, 2u);  // A@2, A@3
    RunStats s = h.stats();
    EXPECT_EQ(s.primary_rollbacks, 1u);
    EXPECT_EQ(s.secondary_rollbacks, 0u);
    EXPECT_EQ(s.anti_messages, 2u);  // A@2 -> A@3 and A@3 -> A@4, both to its own LP
    EXPECT_EQ(h.lp(0).cancelled_waiting, 2u);

    h.run_to_end();
    s = h.stats();
    EXPECT_EQ(s.rollbacks, 1u);
    EXPECT_EQ(s.events_rolled_back, 2u);
    EXPECT_EQ(s.primary_rollbacks, 1u);
    EXPECT_EQ(s.events_processed, 6u);
    // What A executed: 1, 2, 3, then 1.5 and the re-executions of 2 and 3.
    std::vector<double> times;
    for (const auto& k : m->executed(0)) times.push_back(k.time);
    EXPECT_EQ(times, (std::vector<double>{1, 2, 3, 1.5, 2, 3}));
    expect_like_sequential(h, *m, ref);
  }
}

// ---- an anti-message before its positive twin ----

// A (LP0/worker 0) runs a self chain at t = 1..6 and sends B an event at t = 1. B (LP1/worker 1)
// has its own event at t = 2 that sends A the positive P at t = 3. When B executes t = 2 before A's
// t = 1 message, B rolls back and cancels P.
std::unique_ptr<ScriptModel> anti_model() {
  auto m = std::make_unique<ScriptModel>(2);
  m->init(0, {kSelf, 1.0, 6});
  m->on(6, {{kSelf, 1.0, 6}});
  m->init(0, {1, 1.0, 3});
  m->init(1, {kSelf, 2.0, 4});
  m->on(4, {{0, 1.0, 5}});
  return m;
}

TEST(TimeWarp, AntiMessageBeforeItsPositiveAnnihilatesIt) {
  auto rm = anti_model();
  const Reference ref = run_sequential(*rm, options(Mode::sequential, 1, 2, 6.5));
  ASSERT_EQ(ref.stats.events_committed, 9u);  // A@1..6, A@3 from B, B@1, B@2

  auto m = anti_model();
  Harness h(*m, options(Mode::optimistic, 2, 2, 6.5));
  ASSERT_TRUE(h.w(1).step());  // B@2 sends P to A
  h.w(1).drain();              // A's t = 1 message: B rolls back, sends anti(P)
  EXPECT_EQ(h.lp(1).stats.rollbacks, 1u);
  for (int i = 0; i < 4; ++i) ASSERT_TRUE(h.w(0).step());  // A@1..4, inbox unread
  EXPECT_EQ(h.lp(0).lvt.time, 4.0);

  std::vector<Event*> in = h.w(0).take_inbox();
  ASSERT_EQ(in.size(), 2u);
  ASSERT_FALSE(in[0]->flags_ & Event::kAnti);  // per-sender FIFO: the positive first
  ASSERT_TRUE(in[1]->flags_ & Event::kAnti);
  ASSERT_EQ(in[1]->twin(), in[0]);
  ASSERT_EQ(in[0]->key_.time, 3.0);

  h.w(0).deliver(in[1]);  // the anti first: its twin was never seen, nothing to roll back
  EXPECT_EQ(h.lp(0).cancelled_waiting, 1u);
  EXPECT_EQ(h.lp(0).stats.rollbacks, 0u);
  EXPECT_EQ(h.lp(0).processed.size(), 4u);
  h.w(0).deliver(in[0]);  // the positive: annihilated, although it is below A's LVT
  EXPECT_EQ(h.lp(0).cancelled_waiting, 0u);
  EXPECT_EQ(h.lp(0).stats.rollbacks, 0u);
  EXPECT_EQ(h.lp(0).lvt.time, 4.0);
  EXPECT_EQ(m->executed(0).size(), 4u);

  // B re-executes and sends P again (same key, new uid): a real straggler for A this time.
  ASSERT_TRUE(h.w(1).step());  // B@1
  ASSERT_TRUE(h.w(1).step());  // B@2 -> P'
  h.w(0).drain();
  EXPECT_EQ(h.lp(0).stats.rollbacks, 1u);
  EXPECT_EQ(h.lp(0).stats.rolled_back, 1u);  // only A@4: A@3 (src 0) orders before P' (src 1)
  RunStats s = h.stats();
  EXPECT_EQ(s.primary_rollbacks, 2u);
  EXPECT_EQ(s.secondary_rollbacks, 0u);
  EXPECT_EQ(s.anti_messages, 2u);  // anti(P) and A@4's child

  h.run_to_end();
  s = h.stats();
  EXPECT_EQ(s.rollbacks, 2u);
  EXPECT_EQ(s.events_rolled_back, 2u);
  // A saw exactly one event from B: P never executed, P' once.
  const auto& ex = m->executed(0);
  EXPECT_EQ(std::count_if(ex.begin(), ex.end(), [](const EventKey& k) { return k.src == 1; }), 1);
  expect_like_sequential(h, *m, ref);
}

// ---- batched sends between workers ----

// A@1 on worker 0 sends B@2 to worker 1 (one LP each); the run ends at 3.5.
std::unique_ptr<ScriptModel> cross_worker_model() {
  auto m = std::make_unique<ScriptModel>(2);
  m->init(0, {kSelf, 1.0, 1});
  m->on(1, {{1, 1.0, 2}});
  return m;
}

TEST(TimeWarp, SendsToAnotherWorkerWaitForAFlushAndAGvtCutFlushesThem) {
  auto rm = cross_worker_model();
  const Reference ref = run_sequential(*rm, options(Mode::sequential, 1, 2, 3.5));
  auto m = cross_worker_model();
  Harness h(*m, options(Mode::optimistic, 2, 2, 3.5));
  h.w(0).set_flush_every(32);
  ASSERT_TRUE(h.w(0).step());
  EXPECT_EQ(h.w(0).unflushed(), 1u);
  EXPECT_TRUE(h.w(1).take_inbox().empty());
  h.w(0).maybe_start_round();
  h.w(0).gvt_step();  // worker 0 cuts: the round could not end while it held the message
  EXPECT_EQ(h.w(0).unflushed(), 0u);
  std::vector<Event*> in = h.w(1).take_inbox();
  ASSERT_EQ(in.size(), 1u);
  EXPECT_EQ(in[0]->key_.time, 2.0);
  for (Event* e : in) h.w(1).deliver(e);
  h.run_to_end();
  EXPECT_EQ(m->executed(1).size(), 1u);
  expect_like_sequential(h, *m, ref);
}

// A@1 sends `n` events to B (worker 1), at 2, 3, ...: a burst for one destination.
std::unique_ptr<ScriptModel> burst_model(unsigned n) {
  auto m = std::make_unique<ScriptModel>(2);
  m->init(0, {kSelf, 1.0, 1});
  std::vector<Send> sends;
  for (unsigned i = 0; i < n; ++i) sends.push_back({1, 1.0 + i, 2});
  m->on(1, sends);
  return m;
}

TEST(TimeWarp, AFullBatchForOneWorkerGoesOutWithoutWaitingForTheFlush) {
  // The default batch, and one set through kernel.tuning.batch.
  for (const unsigned kBatch : {uavwarp::Tuning{}.batch, 5u})
    for (const unsigned n : {kBatch - 1, kBatch, kBatch + 5}) {
      SCOPED_TRACE("batch " + std::to_string(kBatch) + ", " + std::to_string(n) + " messages");
      auto rm = burst_model(n);
      const Reference ref = run_sequential(*rm, options(Mode::sequential, 1, 2, 100.0));
      auto m = burst_model(n);
      RunOptions o = options(Mode::optimistic, 2, 2, 100.0);
      o.tuning.batch = kBatch;
      Harness h(*m, o);
      h.w(0).set_flush_every(1000);               // the event-count bound never comes into it
      ASSERT_TRUE(h.w(0).step());                 // A@1 sends the burst
      EXPECT_EQ(h.w(0).unflushed(), n % kBatch);  // whole batches went out at once
      const std::vector<Event*> in = h.w(1).take_inbox();
      ASSERT_EQ(in.size(), n - n % kBatch);
      for (std::size_t i = 0; i < in.size(); ++i) EXPECT_EQ(in[i]->key_.time, 2.0 + i);  // in order
      for (Event* e : in) h.w(1).deliver(e);
      h.run_to_end();
      EXPECT_EQ(m->executed(1).size(), n);
      expect_like_sequential(h, *m, ref);
    }
}

TEST(TimeWarp, ATakenMessageIsHandledAtTheNextDrainAndHoldsGvtBackUntilThen) {
  auto rm = cross_worker_model();
  const Reference ref = run_sequential(*rm, options(Mode::sequential, 1, 2, 3.5));
  auto m = cross_worker_model();
  Harness h(*m, options(Mode::optimistic, 2, 2, 3.5));
  h.w(0).set_flush_every(32);  // batching, as in a threaded run: worker 1 stages what it takes
  h.w(1).set_flush_every(32);
  ASSERT_TRUE(h.w(0).step());
  h.w(0).maybe_start_round();
  h.w(0).gvt_step();  // cuts: B@2 goes into the ring, counted as sent before the cut
  h.w(1).gvt_step();  // cuts with nothing pending
  h.w(1).drain();     // takes B@2 and asks for its lines; not handled yet
  EXPECT_FALSE(h.w(1).step());
  h.w(0).try_complete(1);
  EXPECT_EQ(h.cluster.sh.rounds.done(), 0u);  // B@2 is still in transit: no GVT yet
  EXPECT_EQ(h.gvt(), -std::numeric_limits<double>::infinity());
  h.w(1).drain();  // handles it: an old-colour receipt after the cut
  h.w(0).try_complete(1);
  EXPECT_EQ(h.cluster.sh.rounds.done(), 1u);
  EXPECT_EQ(h.gvt(), 2.0);
  ASSERT_TRUE(h.w(1).step());
  EXPECT_EQ(m->executed(1).size(), 1u);
  h.run_to_end();
  expect_like_sequential(h, *m, ref);
}

// A --profile CSV's data rows, split into fields.
std::vector<std::vector<std::string>> profile_rows(const std::string& csv) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(slurp(csv));
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::stringstream ls(line);
    auto& f = rows.emplace_back();
    for (std::string c; std::getline(ls, c, ',');) f.push_back(c);
  }
  return rows;
}

// Worker 1 cuts round 2 on receiving a round-2 message before it has seen round 1 complete,
// and round 2 completes too: it finds two rounds done at once, and must still commit round by
// round, so that the profile has its rows for both.
TEST(TimeWarp, AWorkerThatFindsTwoRoundsDoneAtOnceWritesProfileRowsForBoth) {
  TempDir dir;
  const std::string csv = (dir.path() / "profile.csv").string();
  auto m = cross_worker_model();
  RunOptions o = options(Mode::optimistic, 2, 2, 3.5);
  o.profile_path = csv;
  {
    Harness h(*m, o);
    h.w(0).maybe_start_round();
    h.w(0).gvt_step();  // both cut round 1
    h.w(1).gvt_step();
    h.w(0).try_complete(1);
    ASSERT_EQ(h.cluster.sh.rounds.done(), 1u);
    h.w(0).gvt_step();  // worker 0 sees round 1 done and starts round 2; worker 1 has not looked
    h.w(0).maybe_start_round();
    h.w(0).gvt_step();
    ASSERT_EQ(h.w(0).my_round(), 2u);
    ASSERT_TRUE(h.w(0).step());  // A@1 sends B@2 in round 2's colour
    h.w(1).drain();              // worker 1 cuts round 2 on receipt
    ASSERT_EQ(h.w(1).my_round(), 2u);
    h.w(0).try_complete(2);
    ASSERT_EQ(h.cluster.sh.rounds.done(), 2u);
    h.w(1).gvt_step();  // finds rounds 1 and 2 done
    h.run_to_end();
  }
  std::vector<std::vector<std::uint64_t>> rounds(2);  // per worker, from its "worker" rows
  for (const auto& f : profile_rows(csv)) {
    ASSERT_EQ(f.size(), 11u);
    if (f[3] == "worker") rounds.at(std::stoul(f[5])).push_back(std::stoull(f[0]));
  }
  for (unsigned w = 0; w < 2; ++w) {
    SCOPED_TRACE(w);
    ASSERT_GE(rounds[w].size(), 2u);
    for (std::size_t i = 0; i < rounds[w].size(); ++i) EXPECT_EQ(rounds[w][i], i + 1);
  }
}

// LPs moved between workers every few GVT rounds, under seeded random interleavings of the
// workers' steps (so that a worker often reaches the round after a move before the LP has left
// its old worker): the run commits what the sequential run commits, and the profile has exactly
// one row per LP and round, written by whichever worker held the LP when it committed that round.
TEST(TimeWarp, MovedLpsKeepTheResultAndOneProfileRowPerRound) {
  phold::Params p;
  p.actors = 96;
  p.remote = 0.5;
  const RunStats ref = run_phold(p, options(Mode::sequential, 1, 1, 20.0));
  std::size_t moved = 0;
  for (std::uint64_t seed = 1; seed <= 12; ++seed) {
    SCOPED_TRACE("interleaving seed " + std::to_string(seed));
    TempDir dir;
    const std::string csv = (dir.path() / "profile.csv").string();
    RunOptions o = options(Mode::optimistic, 2 + static_cast<unsigned>(seed % 2), 8, 20.0);
    o.gvt_interval = 32;
    o.migrate_every = 2;
    o.profile_path = csv;
    std::uint64_t migrations = 0;
    {
      phold::PholdModel model(p);
      Harness h(model, o);
      ASSERT_LT(run_interleaved(h.cluster, seed), 20'000'000u) << "livelock";
      ASSERT_FALSE(h.cluster.sh.failure) << *h.cluster.sh.failure;
      const RunStats s = h.stats();
      EXPECT_EQ(h.fingerprint(), ref.fingerprint);
      EXPECT_EQ(s.events_committed, ref.events_committed);
      EXPECT_EQ(s.gvt_violations, 0u);
      EXPECT_EQ(s.safe_horizon_violations, 0u);
      migrations = s.lp_migrations;
    }
    ASSERT_GT(migrations, 0u);
    std::map<std::uint64_t, std::map<std::uint64_t, int>> rows;  // round -> LP -> rows
    std::map<std::uint64_t, std::set<unsigned>> workers_of;      // LP -> workers in its rows
    for (const auto& f : profile_rows(csv)) {
      ASSERT_EQ(f.size(), 11u);
      if (f[3] != "lp") continue;
      ++rows[std::stoull(f[0])][std::stoull(f[4])];
      workers_of[std::stoull(f[4])].insert(static_cast<unsigned>(std::stoul(f[5])));
    }
    ASSERT_GE(rows.size(), 4u);
    for (const auto& [round, lps] : rows) {
      EXPECT_EQ(lps.size(), 8u) << "round " << round;
      for (const auto& [lp, n] : lps) EXPECT_EQ(n, 1) << "round " << round << " LP " << lp;
    }
    for (const auto& [lp, ws] : workers_of) moved += ws.size() > 1;
  }
  EXPECT_GT(moved, 0u) << "no LP has rows from two workers";
}

TEST(TimeWarp, AntiMessageAfterItsPendingPositiveCancelsIt) {
  // The usual order: P arrives (pending, not yet executed), then its anti; P must never run.
  auto make = [] {
    auto m = std::make_unique<ScriptModel>(2);
    m->init(0, {1, 1.0, 3});
    m->init(1, {kSelf, 2.0, 4});
    m->on(4, {{0, 1.0, 5}});
    return m;
  };
  auto rm = make();
  const Reference ref = run_sequential(*rm, options(Mode::sequential, 1, 2, 10.0));
  auto m = make();
  Harness h(*m, options(Mode::optimistic, 2, 2, 10.0));
  ASSERT_TRUE(h.w(1).step());  // B@2 -> P
  h.w(1).drain();              // straggler: anti(P)
  h.w(0).drain();              // P then anti(P)
  EXPECT_EQ(h.lp(0).cancelled_waiting, 1u);
  EXPECT_FALSE(h.w(0).step());  // P surfaces and is dropped: nothing to execute
  EXPECT_EQ(h.lp(0).cancelled_waiting, 0u);
  EXPECT_EQ(h.lp(0).stats.processed, 0u);
  EXPECT_TRUE(m->executed(0).empty());
  h.run_to_end();
  const RunStats s = h.stats();
  EXPECT_EQ(s.rollbacks, 1u);
  EXPECT_EQ(s.primary_rollbacks, 1u);
  EXPECT_EQ(s.anti_messages, 1u);
  EXPECT_EQ(m->executed(0).size(), 1u);  // only P'
  expect_like_sequential(h, *m, ref);
}

// ---- cascading secondary rollbacks ----

// A -> B -> C -> D, one LP and one worker each; S sends A a straggler. A's rollback cancels what
// B processed, B's cancels C's, C's cancels D's.
std::unique_ptr<ScriptModel> cascade_model() {
  auto m = std::make_unique<ScriptModel>(5);
  m->init(0, {kSelf, 1.0, 1});
  m->on(1, {{1, 1.0, 2}});  // A@1 -> B@2
  m->on(2, {{2, 1.0, 3}});  // B@2 -> C@3
  m->on(3, {{3, 1.0, 4}});  // C@3 -> D@4
  m->init(4, {0, 0.5, 9});  // S -> A@0.5
  return m;
}

TEST(TimeWarp, CascadingSecondaryRollbacksAcrossLps) {
  auto rm = cascade_model();
  const Reference ref = run_sequential(*rm, options(Mode::sequential, 1, 5, 10.0));
  ASSERT_EQ(ref.stats.events_committed, 5u);

  auto m = cascade_model();
  Harness h(*m, options(Mode::optimistic, 5, 5, 10.0));
  for (unsigned w = 0; w < 5; ++w) ASSERT_EQ(h.cluster.owners()[w], w);
  ASSERT_TRUE(h.w(0).step());  // A@1 (the straggler sits unread in worker 0's inbox)
  for (unsigned w = 1; w <= 3; ++w) {
    h.w(w).drain();
    ASSERT_TRUE(h.w(w).step()) << w;  // B@2, C@3, D@4
  }
  h.w(0).drain();  // primary rollback of A@1 -> anti to B
  EXPECT_EQ(h.lp(0).stats.rollbacks, 1u);
  for (unsigned w = 1; w <= 3; ++w) {
    h.w(w).drain();  // secondary rollback -> anti to the next
    EXPECT_EQ(h.lp(w).stats.rollbacks, 1u) << w;
    EXPECT_EQ(h.lp(w).stats.rolled_back, 1u) << w;
    EXPECT_TRUE(h.lp(w).processed.empty()) << w;
  }
  RunStats s = h.stats();
  EXPECT_EQ(s.primary_rollbacks, 1u);
  EXPECT_EQ(s.secondary_rollbacks, 3u);
  EXPECT_EQ(s.anti_messages, 3u);
  EXPECT_EQ(s.events_rolled_back, 4u);

  h.run_to_end();
  s = h.stats();
  EXPECT_EQ(s.rollbacks, 4u);
  EXPECT_EQ(s.secondary_rollbacks, 3u);
  EXPECT_EQ(s.events_rolled_back, 4u);
  for (ActorId a = 1; a <= 3; ++a) EXPECT_EQ(m->executed(a).size(), 2u) << a;
  expect_like_sequential(h, *m, ref);
}

// ---- rollback into the middle of a checkpoint interval ----

// A (LP0) runs a self chain at t = 1..10 and sends B a note at t + 0.25 from every event; B sends
// A a straggler at time `at`. With χ = 4 the checkpoints are at A's events 0, 4, 8.
std::unique_ptr<ScriptModel> chain_model(Kind kind, Time at) {
  auto m = std::make_unique<ScriptModel>(2, kind);
  m->init(0, {kSelf, 1.0, 1});
  m->on(1, {{kSelf, 1.0, 1}, {1, 0.25, 2}});
  m->init(1, {0, at, 3});
  return m;
}

TEST(TimeWarp, RollbackAcrossCheckpointIntervalCoastsForward) {
  for (Kind kind : {Kind::plain, Kind::cereal}) {
    for (Time at : {6.5, 4.5, 7.5, 0.5, 9.5}) {
      SCOPED_TRACE(std::string(kind == Kind::plain ? "memcpy" : "cereal") + " straggler at " +
                   std::to_string(at));
      auto rm = chain_model(kind, at);
      const Reference ref = run_sequential(*rm, options(Mode::sequential, 1, 2, 10.5));
      ASSERT_EQ(ref.stats.events_committed, 10u + 10u + 1u);

      auto m = chain_model(kind, at);
      Harness h(*m, options(Mode::optimistic, 2, 2, 10.5, 1, /*chi=*/4));
      for (int i = 0; i < 10; ++i) ASSERT_TRUE(h.w(0).step());
      ASSERT_FALSE(h.w(0).step());
      opt::Lp& lp = h.lp(0);
      for (opt::Index i = 0; i < 10; ++i) EXPECT_EQ(lp.processed[i].checkpoint, i % 4 == 0) << i;
      for (opt::Index i = 0; i < 10; ++i)  // one actor: one snapshot per checkpoint
        EXPECT_EQ(lp.processed[i].saved, i % 4 == 0) << i;

      h.w(0).drain();
      const std::uint64_t first = static_cast<std::uint64_t>(std::floor(at));  // A's events < at
      const std::uint64_t ckpt = first - first % 4;
      ActorBase& a = m->actor(0);
      EXPECT_EQ(lp.processed.size(), first);
      EXPECT_EQ(lp.stats.rollbacks, 1u);
      EXPECT_EQ(lp.stats.rolled_back, 10u - first);
      EXPECT_EQ(m->count(0), first);
      EXPECT_EQ(a.rng_.counter(), first);     // one draw per event
      EXPECT_EQ(a.send_seq_, 1 + 2 * first);  // init's send, then two per event
      if (first > 0) {
        EXPECT_EQ(lp.lvt.time, static_cast<double>(first));
      }
      // Coast-forward re-ran the events between the checkpoint and the straggler, silently.
      EXPECT_EQ(m->executed(0).size(), 10u + (first - ckpt));
      const RunStats s = h.stats();
      EXPECT_EQ(s.anti_messages, 2 * (10u - first));
      EXPECT_EQ(s.primary_rollbacks, 1u);

      h.run_to_end();
      const RunStats e = h.stats();
      EXPECT_EQ(e.rollbacks, 1u);
      EXPECT_EQ(e.events_rolled_back, 10u - first);
      expect_like_sequential(h, *m, ref);
    }
  }
}

// ---- rollback of an event that sent to its own LP ----

// Actors 0 and 1 on LP0 (worker 0), S = actor 2 on LP1. A0@1 sends A1 an event at t = 1 + delay;
// S's straggler at t = 0.5 rolls A0@1 back, which must cancel the child on its own LP.
std::unique_ptr<ScriptModel> self_lp_model(Time delay) {
  auto m = std::make_unique<ScriptModel>(3);
  m->init(0, {kSelf, 1.0, 1});
  m->on(1, {{1, delay, 2}});
  m->init(2, {0, 0.5, 3});
  return m;
}

TEST(TimeWarp, RollbackCancelsChildOnOwnLpAlreadyProcessed) {
  auto rm = self_lp_model(1.0);
  const Reference ref = run_sequential(*rm, options(Mode::sequential, 1, 2, 10.0));
  auto m = self_lp_model(1.0);
  Harness h(*m, options(Mode::optimistic, 2, 2, 10.0));
  ASSERT_EQ(h.setup.lp_of, (std::vector<LpId>{0, 0, 1}));
  ASSERT_TRUE(h.w(0).step());  // A0@1 -> A1@2 on the same LP
  ASSERT_TRUE(h.w(0).step());  // A1@2
  EXPECT_EQ(m->count(1), 1u);
  h.w(0).drain();
  EXPECT_EQ(m->count(1), 0u);
  EXPECT_EQ(h.lp(0).stats.rollbacks, 1u);
  EXPECT_EQ(h.lp(0).stats.rolled_back, 2u);
  EXPECT_EQ(h.lp(0).cancelled_waiting, 1u);  // the child waits in the pending set to be dropped
  RunStats s = h.stats();
  EXPECT_EQ(s.primary_rollbacks, 1u);
  EXPECT_EQ(s.secondary_rollbacks, 0u);
  EXPECT_EQ(s.anti_messages, 1u);
  h.run_to_end();
  s = h.stats();
  EXPECT_EQ(s.rollbacks, 1u);
  EXPECT_EQ(m->executed(1).size(), 2u);  // the cancelled original and the re-sent child
  expect_like_sequential(h, *m, ref);
}

TEST(TimeWarp, RollbackCancelsPendingChildOnOwnLp) {
  auto rm = self_lp_model(4.0);
  const Reference ref = run_sequential(*rm, options(Mode::sequential, 1, 2, 10.0));
  auto m = self_lp_model(4.0);
  Harness h(*m, options(Mode::optimistic, 2, 2, 10.0));
  ASSERT_TRUE(h.w(0).step());  // A0@1 -> A1@5, pending
  h.w(0).drain();
  EXPECT_EQ(h.lp(0).stats.rolled_back, 1u);
  EXPECT_EQ(h.lp(0).cancelled_waiting, 1u);
  EXPECT_EQ(h.stats().anti_messages, 1u);
  h.run_to_end();
  const RunStats s = h.stats();
  EXPECT_EQ(s.rollbacks, 1u);
  ASSERT_EQ(m->executed(1).size(), 1u);  // the original child never ran
  EXPECT_EQ(m->executed(1)[0].time, 5.0);
  expect_like_sequential(h, *m, ref);
}

// ---- model errors ----

// A speculative error (in an event that rolls back) is no error: A's t = 2 event fails only when it
// runs before B's straggler at t = 1.5 (A's count is then 2; in the real order it is 3).
std::unique_ptr<ScriptModel> speculative_error_model() {
  auto m = straggler_model(Kind::plain);
  m->fail_on(1, 2);
  return m;
}

TEST(TimeWarp, SpeculativeErrorIsDroppedOnRollback) {
  auto rm = speculative_error_model();
  const Reference ref = run_sequential(*rm, options(Mode::sequential, 1, 2, 3.5));  // no throw
  auto m = speculative_error_model();
  Harness h(*m, options(Mode::optimistic, 2, 2, 3.5));
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(h.w(0).step());
  EXPECT_TRUE(h.lp(0).error.has_value()) << "the speculative A@2 should have failed";
  h.w(0).drain();
  EXPECT_FALSE(h.lp(0).error.has_value()) << "rolled back with its event";
  h.run_to_end();
  EXPECT_FALSE(h.cluster.sh.failure.has_value());
  expect_like_sequential(h, *m, ref);
  // And with real threads.
  for (unsigned t : {1u, 2u}) {
    auto m2 = speculative_error_model();
    EXPECT_NO_THROW(uavwarp::run(*m2, options(Mode::optimistic, t, 2, 3.5)));
  }
}

// Two committed errors: B's at t = 2 (LP1, worker 1) and A's at t = 3 (LP0, worker 0). The run
// stops with the earliest event's error in every mode: sequential stops at B@2.
std::unique_ptr<ScriptModel> two_errors_model() {
  auto m = std::make_unique<ScriptModel>(2, Kind::plain, 0.5);
  m->init(0, {kSelf, 3.0, 5});
  m->init(1, {kSelf, 2.0, 5});
  m->fail_on(5);
  return m;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const RunError& e) {
    return e.what();
  }
  return "(no RunError)";
}

TEST(TimeWarp, CommittedErrorIsTheEarliestInEveryMode) {
  const std::string expect = error_of([] {
    auto m = two_errors_model();
    uavwarp::run(*m, options(Mode::sequential, 1, 2, 10.0));
  });
  ASSERT_NE(expect.find("actor 1 failed at t=2"), std::string::npos) << expect;
  EXPECT_EQ(error_of([] {
              auto m = two_errors_model();
              uavwarp::run(*m, options(Mode::lockstep, 2, 2, 10.0));
            }),
            expect)
      << "lockstep";
  for (unsigned t : {1u, 2u})
    EXPECT_EQ(error_of([t] {
                auto m = two_errors_model();
                uavwarp::run(*m, options(Mode::optimistic, t, 2, 10.0));
              }),
              expect)
        << "optimistic T=" << t;
  // Deterministically: both events run, then one GVT round commits both (worker 0, holding the
  // later error, fossil-collects first).
  auto m = two_errors_model();
  Harness h(*m, options(Mode::optimistic, 2, 2, 10.0));
  ASSERT_TRUE(h.w(0).step());
  ASSERT_TRUE(h.w(1).step());
  opt::run_gvt_round(h.cluster);
  ASSERT_TRUE(h.cluster.sh.failure.has_value());
  EXPECT_EQ(*h.cluster.sh.failure, expect) << "harness";
}

// ---- GVT ----

std::unique_ptr<ScriptModel> random_model(ActorId n, Kind kind, Time lookahead, double remote) {
  auto m = std::make_unique<ScriptModel>(n, kind, lookahead);
  for (ActorId a = 0; a < n; ++a) m->init(a, {kSelf, lookahead + 0.1 * a, 1});
  m->random(1, {remote, lookahead, 1.0});
  return m;
}

// After every GVT round: the round completed, GVT never decreased, and it never exceeded the true
// minimum: every event below GVT (per the sequential run) has been executed for good and
// committed, no more and no less.
TEST(TimeWarp, GvtNeverExceedsTheTrueMinimumUnderSkew) {
  for (Time la : {0.0, 0.25}) {
    for (std::uint64_t seed = 1; seed <= 6; ++seed) {
      SCOPED_TRACE("lookahead " + std::to_string(la) + " seed " + std::to_string(seed));
      const Time end = 25.0;
      auto rm = random_model(16, Kind::plain, la, 0.5);
      const Reference ref = run_sequential(*rm, options(Mode::sequential, 1, 1, end, seed));
      std::vector<double> times;
      for (const auto& c : ref.committed) times.push_back(c.key.time);
      ASSERT_TRUE(std::is_sorted(times.begin(), times.end()));

      auto m = random_model(16, Kind::plain, la, 0.5);
      Harness h(*m, options(Mode::optimistic, 2, 8, end, seed, seed % 2 ? 1 : 3));
      double prev = -INFINITY;
      unsigned rounds = 0, bad_rounds = 0;
      run_skewed(h.cluster, {6, 3}, [&](opt::Cluster& c) {
        ++rounds;
        if (c.sh.rounds.done() != c.sh.rounds.started()) ++bad_rounds;
        const double g = c.sh.rounds.gvt();
        EXPECT_GE(g, prev);
        prev = g;
        std::uint64_t committed = 0;
        for (LpId l = 0; l < h.setup.lps; ++l) committed += c.lp(l).stats.committed;
        const auto below = [&](double t) {
          return static_cast<std::uint64_t>(std::lower_bound(times.begin(), times.end(), t) -
                                            times.begin());
        };
        // Every event below GVT has run for good, and none at or past the safe horizon (GVT +
        // lookahead) has committed: events between the two commit as soon as they run when
        // their LP has nothing uncommitted.
        EXPECT_GE(committed, below(g)) << "GVT " << g << " after round " << rounds;
        EXPECT_LE(committed, below(g + la)) << "GVT " << g << " after round " << rounds;
      });
      EXPECT_EQ(bad_rounds, 0u) << "run_gvt_round left a round incomplete";
      EXPECT_GT(rounds, 3u);
      EXPECT_GE(h.gvt(), end);
      const RunStats s = h.stats();
      EXPECT_GT(s.rollbacks, 0u) << "the skew must provoke rollbacks";
      expect_like_sequential(h, *m, ref, false);
    }
  }
}

// The same under random interleavings (workers cut, complete and observe rounds at different
// moments): whenever a round completes, every event below the new GVT has run for good, i.e. the
// LPs hold exactly the sequential run's events below GVT (committed or not yet).
// One run of the GVT oracle: after every round, each LP's events below GVT must be exactly those
// of the sequential run below it, and GVT must never go back. An LP's committed events are the
// first of its sequential ones (a safe event commits as soon as it runs, possibly above the new
// GVT), and its uncommitted processed events below GVT must make up the rest. flush_every > 0
// takes the production send path (batched sends, taken messages held one drain; 0 sends every
// message at once, as the step-by-step cases do), and a small ring_slots fills the rings so that
// events wait in the outboxes (*held_back counts the flushes that left some). Returns how many
// rounds were checked.
unsigned check_gvt_oracle(Time la, std::uint64_t seed, unsigned flush_every, unsigned ring_slots,
                          std::uint64_t* held_back = nullptr) {
  const Time end = 25.0;
  auto rm = random_model(24, Kind::plain, la, 0.7);
  const Reference ref = run_sequential(*rm, options(Mode::sequential, 1, 1, end, seed));
  auto m = random_model(24, Kind::cereal, la, 0.7);
  m->no_output();  // keep this test off the committed-output path (CommitMerger tests)
  RunOptions o = options(Mode::optimistic, 2 + seed % 3, 12, end, seed, seed % 3);
  o.tuning.ring_slots = ring_slots;
  Harness h(*m, o);
  std::vector<std::vector<double>> times(h.setup.lps);  // by LP, in commit (key) order
  for (const auto& c : ref.committed) times[h.setup.lp_of[c.actor]].push_back(c.key.time);
  double prev = -INFINITY;
  unsigned rounds = 0;
  const std::uint64_t actions = run_interleaved(
      h.cluster, seed,
      [&](opt::Cluster& c) {
        ++rounds;
        const double g = c.sh.rounds.gvt();
        EXPECT_GE(g, prev);
        prev = g;
        for (LpId l = 0; l < h.setup.lps; ++l) {
          opt::Lp& lp = c.lp(l);
          const std::vector<double>& t = times[l];
          ASSERT_LE(lp.stats.committed, t.size()) << "LP " << l;
          std::uint64_t below_gvt = static_cast<std::uint64_t>(
              std::count_if(t.begin(), t.begin() + static_cast<std::ptrdiff_t>(lp.stats.committed),
                            [&](double x) { return x < g; }));
          for (opt::Index i = lp.commit_idx; i < lp.processed.end(); ++i)
            below_gvt += lp.processed[i].ev->key_.time < g;
          const auto expect =
              static_cast<std::uint64_t>(std::lower_bound(t.begin(), t.end(), g) - t.begin());
          EXPECT_EQ(below_gvt, expect) << "LP " << l << ", GVT " << g << " after round " << rounds;
        }
      },
      20'000'000, flush_every, held_back);
  EXPECT_LT(actions, 20'000'000u) << "livelock";
  EXPECT_GE(rounds, 2u);  // a random interleaving may finish in few rounds
  EXPECT_GE(h.gvt(), end);
  EXPECT_GT(h.stats().rollbacks, 0u);
  // The cereal-state model has the same event sequence (its final digest differs): compare
  // counts. (Committed output under interleavings: DeterminismOutput.*Interleavings.)
  EXPECT_EQ(h.stats().events_committed, ref.stats.events_committed);
  EXPECT_EQ(m->total_count(), ref.stats.events_committed);
  EXPECT_EQ(h.stats().gvt_violations, 0u);
  EXPECT_EQ(h.stats().safe_horizon_violations, 0u);
  return rounds;
}

TEST(TimeWarp, GvtNeverExceedsTheTrueMinimumUnderRandomInterleavings) {
  unsigned all_rounds = 0;  // how often the oracle was consulted, over every run
  for (Time la : {0.0, 0.25}) {
    for (std::uint64_t seed = 1; seed <= 8; ++seed) {
      SCOPED_TRACE("lookahead " + std::to_string(la) + " seed " + std::to_string(seed));
      all_rounds += check_gvt_oracle(la, seed, 0, uavwarp::Tuning{}.ring_slots);
    }
  }
  EXPECT_GE(all_rounds, 64u);  // 16 runs: on average more than 4 rounds checked each
}

// The same oracle on the send path of a threaded run: sends batched per destination, messages
// taken from the transport handled one drain later, and (ring_slots 8) rings that fill, so that
// events wait in the outboxes across cuts.
TEST(TimeWarp, GvtNeverExceedsTheTrueMinimumOnTheProductionSendPath) {
  // Single-threaded (the harness interleaves the workers): sanitizer builds, which set
  // UAVWARP_TEST_SEEDS lower, run half the seeds, since each costs them ten times as much.
  const std::uint64_t seeds = std::getenv("UAVWARP_TEST_SEEDS") ? 2 : 4;
  unsigned all_rounds = 0;
  for (Time la : {0.0, 0.25}) {
    for (const unsigned flush_every : {7u, 256u}) {
      for (const unsigned ring_slots : {8u, 4096u}) {
        for (std::uint64_t seed = 1; seed <= seeds; ++seed) {
          SCOPED_TRACE("lookahead " + std::to_string(la) + ", flush every " +
                       std::to_string(flush_every) + ", ring " + std::to_string(ring_slots) +
                       ", seed " + std::to_string(seed));
          std::uint64_t held_back = 0;
          all_rounds += check_gvt_oracle(la, seed, flush_every, ring_slots, &held_back);
          if (ring_slots == 8) {
            EXPECT_GT(held_back, 0u);  // the ring did fill
          }
        }
      }
    }
  }
  EXPECT_GE(all_rounds, 32u * seeds);  // 8 runs per seed
}

TEST(TimeWarp, GvtRoundsOnAFreshClusterAreMonotone) {
  auto m = random_model(8, Kind::cereal, 0.5, 1.0);
  Harness h(*m, options(Mode::optimistic, 2, 4, 10.0, 3));
  EXPECT_EQ(h.gvt(), -INFINITY);
  opt::run_gvt_round(h.cluster);
  // Nothing executed yet: GVT is the earliest initial event (actor 0's, at the lookahead).
  EXPECT_EQ(h.gvt(), 0.5);
  EXPECT_EQ(h.stats().events_committed, 0u);
  double prev = h.gvt();
  for (int i = 0; i < 200 && h.gvt() < 10.0; ++i) {
    for (auto& w : h.cluster.workers) {
      w->drain();
      w->step();
    }
    opt::run_gvt_round(h.cluster);
    EXPECT_GE(h.gvt(), prev);
    prev = h.gvt();
  }
  EXPECT_GE(h.gvt(), 10.0);
  EXPECT_EQ(h.stats().gvt_violations, 0u);
  EXPECT_EQ(h.stats().safe_horizon_violations, 0u);
}

TEST(TimeWarp, NoGvtViolationsUnderRealThreads) {
  phold::Params p;
  p.actors = 64;
  p.remote = 1.0;
  p.lookahead = 0.0;
  p.mean = 1.0;
  const unsigned seeds = test_seeds(15);
  std::uint64_t rollbacks = 0;
  for (unsigned t : {2u, 4u}) {
    for (std::uint64_t seed = 1; seed <= seeds; ++seed) {
      SCOPED_TRACE("threads " + std::to_string(t) + " seed " + std::to_string(seed));
      const auto ref = run_phold(p, options(Mode::sequential, 1, 1, 20.0, seed));
      auto o = options(Mode::optimistic, t, 16, 20.0, seed);
      o.gvt_interval = 64;
      const auto s = run_phold(p, o);
      EXPECT_EQ(s.gvt_violations, 0u);
      EXPECT_EQ(s.safe_horizon_violations, 0u);
      EXPECT_EQ(s.fingerprint, ref.fingerprint);
      EXPECT_EQ(s.events_committed, ref.events_committed);
      rollbacks += s.rollbacks;
    }
  }
  RecordProperty("rollbacks", std::to_string(rollbacks));
}

}  // namespace
}  // namespace uwtest
