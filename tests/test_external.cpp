// External inputs (uavwarp/external.hpp): inputs posted from another thread while a paced run
// goes on enter at a time the run has not passed, and a replay of the inputs as they were given
// has the live run's results in every mode. A live optimistic run that let one in below GVT or
// below the safe horizon would stop with an internal error (a straggler below a committed event,
// an event below GVT left unrun) or differ from its replay.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>
#include <vector>

#include "test_support.hpp"
#include "uavwarp/external.hpp"

namespace {

using namespace uwtest;
using uavwarp::ExternalInputs;
using uavwarp::PendingEvent;

constexpr Time kLookahead = 0.1;
constexpr std::uint32_t kChain = 1;  // the actors' own traffic
constexpr std::uint32_t kInput = 2;  // what an input starts

// 16 actors sending to each other; an input starts a chain of its own.
std::unique_ptr<ScriptModel> make_model(bool with_traffic) {
  auto m = std::make_unique<ScriptModel>(16, ScriptModel::StateKind::plain, kLookahead);
  m->random(kChain, {0.5, kLookahead, 0.2}).random(kInput, {0.7, kLookahead, 0.3});
  if (with_traffic)
    for (ActorId a = 0; a < 16; ++a) m->init(a, {kSelf, kLookahead, kChain});
  return m;
}

struct Mode3 {
  const char* name;
  Mode mode;
  unsigned threads, lps;
};
const Mode3 kModes[] = {
    {"sequential", Mode::sequential, 1, 1},
    {"lockstep 2x4", Mode::lockstep, 2, 4},
    {"optimistic 2x4", Mode::optimistic, 2, 4},
    {"optimistic 2x16", Mode::optimistic, 2, 16},
};

struct Outcome {
  RunStats stats;
  std::vector<ScriptModel::Committed> committed;
};

// A live run at `factor` x real time with a thread posting an input every `every` of wall time
// to actors in turn, from before the run starts until after it ends. Returns the run and what
// the inputs were given (the recording).
// `window`: the optimism window (so, paced, how far past the clock a worker may run).
Outcome run_live(const Mode3& m, bool with_traffic, double factor, Time end,
                 std::vector<PendingEvent>& recording, std::uint64_t seed = 1,
                 double window = RunOptions::kAutoWindow) {
  auto model = make_model(with_traffic);
  ExternalInputs inputs(kLookahead);
  RunOptions o = options(m.mode, m.threads, m.lps, end, seed);
  o.realtime = factor;
  o.window = window;
  o.inputs = &inputs;
  std::atomic<bool> done{false};
  std::thread poster([&] {
    for (std::uint32_t k = 0; !done.load(); ++k) {
      recording.push_back(inputs.post(k % 16, ScriptMsg{kInput, 1000 + k}));
      std::this_thread::sleep_for(std::chrono::milliseconds(3));
    }
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(5));  // a few before the start
  Outcome out;
  try {
    out.stats = uavwarp::run(*model, o);
  } catch (...) {
    done = true;
    poster.join();
    throw;
  }
  done = true;
  poster.join();
  out.committed = model->committed;
  return out;
}

Outcome run_replay(const Mode3& m, bool with_traffic, Time end,
                   const std::vector<PendingEvent>& recording, std::uint64_t seed = 1) {
  auto model = make_model(with_traffic);
  ExternalInputs inputs(kLookahead, recording);
  RunOptions o = options(m.mode, m.threads, m.lps, end, seed);
  o.inputs = &inputs;
  Outcome out;
  out.stats = uavwarp::run(*model, o);
  out.committed = model->committed;
  return out;
}

std::uint64_t below(const std::vector<PendingEvent>& v, Time end) {
  std::uint64_t n = 0;
  for (const PendingEvent& p : v) n += p.key.time < end ? 1 : 0;
  return n;
}

TEST(ExternalInputs, ALiveRunHasTheResultsOfItsReplayInEveryMode) {
  constexpr Time kEnd = 4.0;      // 0.2 s of wall time at 20x
  constexpr double kFactor = 20;  // an input every 3 ms: every 0.06 time units
  for (const Mode3& live : kModes) {
    SCOPED_TRACE(live.name);
    std::vector<PendingEvent> recording;
    const Outcome a = run_live(live, true, kFactor, kEnd, recording);
    EXPECT_EQ(a.stats.gvt_violations, 0u);
    EXPECT_EQ(a.stats.safe_horizon_violations, 0u);
    // Inputs came in while the run went on, not only before it started.
    const std::uint64_t taken = below(recording, kEnd);
    ASSERT_GT(taken, 20u);
    EXPECT_EQ(a.stats.external_inputs, taken);
    ASSERT_GT(recording.back().key.time, kEnd / 2);
    // Each one later than the one before, from the reserved sender, numbered in posting order.
    for (std::size_t i = 0; i < recording.size(); ++i) {
      EXPECT_EQ(recording[i].key.src, uavwarp::kExternalSender);
      EXPECT_EQ(recording[i].key.seq, i);
      EXPECT_GE(recording[i].key.time, kLookahead);
      if (i > 0) {
        EXPECT_GE(recording[i].key.time, recording[i - 1].key.time);
      }
    }
    for (const Mode3& again : kModes) {
      SCOPED_TRACE(std::string("replayed in ") + again.name);
      const Outcome b = run_replay(again, true, kEnd, recording);
      EXPECT_EQ(b.stats.fingerprint, a.stats.fingerprint);
      EXPECT_EQ(b.stats.events_committed, a.stats.events_committed);
      EXPECT_EQ(b.stats.external_inputs, taken);
      EXPECT_TRUE(b.committed == a.committed);
    }
  }
}

// The same across seeds, live optimistic against a sequential replay: the seeds change the
// actors' own traffic, so the inputs meet it at other places. A window of 1 lets the workers run
// 10 lookaheads past the clock, so the inputs (one lookahead past it) arrive as stragglers and
// roll back what ran speculatively.
TEST(ExternalInputs, LiveOptimisticMatchesItsReplayAcrossSeeds) {
  const unsigned seeds = test_seeds(6);
  const Mode3 opt{"optimistic 2x8", Mode::optimistic, 2, 8};
  const Mode3 seq{"sequential", Mode::sequential, 1, 1};
  std::uint64_t rolled_back = 0;
  for (unsigned seed = 1; seed <= seeds; ++seed) {
    SCOPED_TRACE(seed);
    std::vector<PendingEvent> recording;
    const Outcome a = run_live(opt, true, 40, 4.0, recording, seed, 1.0);
    EXPECT_EQ(a.stats.safe_horizon_violations, 0u);
    rolled_back += a.stats.events_rolled_back;
    const Outcome b = run_replay(seq, true, 4.0, recording, seed);
    EXPECT_EQ(b.stats.fingerprint, a.stats.fingerprint);
    EXPECT_TRUE(b.committed == a.committed);
  }
  // Inputs rolled speculation back: the runs were optimistic in more than name.
  EXPECT_GT(rolled_back, 0u);
}

// A model with no events of its own runs only what its inputs start, in every mode, and ends at
// its end time (nothing pending does not end a live run early).
TEST(ExternalInputs, ARunWithNothingButInputsWaitsForThem) {
  constexpr Time kEnd = 2.0;
  for (const Mode3& live : kModes) {
    SCOPED_TRACE(live.name);
    std::vector<PendingEvent> recording;
    const Outcome a = run_live(live, false, 20, kEnd, recording);
    const std::uint64_t taken = below(recording, kEnd);
    ASSERT_GT(taken, 10u);
    EXPECT_EQ(a.stats.external_inputs, taken);
    EXPECT_GE(a.stats.events_committed, taken);
    const Outcome b =
        run_replay(Mode3{"sequential", Mode::sequential, 1, 1}, false, kEnd, recording);
    EXPECT_EQ(b.stats.fingerprint, a.stats.fingerprint);
  }
}

TEST(ExternalInputs, WhatARunCannotTakeIsRefused) {
  auto model = make_model(true);
  {
    ExternalInputs live(kLookahead);
    RunOptions o = options(Mode::optimistic, 2, 4, 1.0);
    o.inputs = &live;  // not paced
    EXPECT_THROW(uavwarp::run(*model, o), uavwarp::RunError);
  }
  {
    ExternalInputs soon(kLookahead / 2, {});  // enters within the lookahead
    RunOptions o = options(Mode::sequential, 1, 1, 1.0);
    o.inputs = &soon;
    EXPECT_THROW(uavwarp::run(*model, o), uavwarp::RunError);
  }
  {
    PendingEvent p{{0.5, 0, uavwarp::kExternalSender, 0}, 99, ScriptMsg::kType, 0, {}};
    ExternalInputs nobody(kLookahead, {p});  // actor 99 of 16
    RunOptions o = options(Mode::sequential, 1, 1, 1.0);
    o.inputs = &nobody;
    EXPECT_THROW(uavwarp::run(*model, o), uavwarp::RunError);
    EXPECT_THROW(nobody.post(0, ScriptMsg{kInput, 0}), std::logic_error);  // a replay
  }
  {
    ExternalInputs live(kLookahead);
    RunOptions o = options(Mode::sequential, 1, 1, 1.0);
    o.inputs = &live;
    o.realtime = 100;
    o.checkpoint_every = 0.5;
    o.on_checkpoint = [](const uavwarp::Checkpoint&) {};
    EXPECT_THROW(uavwarp::run(*model, o), uavwarp::RunError);
  }
  {
    auto m = make_model(true);
    ExternalInputs live(kLookahead);
    RunOptions o = options(Mode::sequential, 1, 1, 0.5);
    o.inputs = &live;
    o.realtime = 100;
    uavwarp::run(*m, o);
    EXPECT_THROW(live.post(16, ScriptMsg{kInput, 0}), std::out_of_range);  // 16 actors
  }
}

}  // namespace
