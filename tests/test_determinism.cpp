// The kernel's core promise: the same model, seed and end time give the same fingerprint, the same
// committed event count and the same committed output in every mode, on any number of threads
// and LPs, with any checkpoint interval, window or memory budget.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstring>
#include <thread>

#include "test_support.hpp"

namespace uwtest {
namespace {

struct Load {
  const char* name;
  phold::Params params;
  uavwarp::Partitioning partition = uavwarp::Partitioning::block;
  Time end = 30.0;
};

Load reference_like() {
  Load l{"reference-like", {}};
  l.params.actors = 128;
  l.params.remote = 0.25;
  l.params.lookahead = 0.1;
  l.params.mean = 0.9;
  return l;
}
Load high_remote() {
  Load l = reference_like();
  l.name = "high-remote";
  l.params.remote = 1.0;
  return l;
}
Load zero_lookahead() {
  Load l = reference_like();
  l.name = "zero-lookahead";
  l.params.lookahead = 0.0;
  l.params.mean = 1.0;
  l.params.remote = 0.5;
  return l;
}
Load large_state() {
  Load l = reference_like();
  l.name = "large-state";
  l.params.actors = 64;
  l.params.state_bytes = 1024;
  l.params.remote = 0.5;
  l.end = 25.0;
  return l;
}
Load round_robin() {
  Load l = reference_like();
  l.name = "round-robin";
  l.params.remote = 0.5;
  l.partition = uavwarp::Partitioning::round_robin;
  return l;
}

RunOptions load_options(const Load& l, Mode mode, unsigned t, unsigned k, std::uint64_t seed,
                        unsigned chi = 1) {
  RunOptions o = options(mode, t, k, l.end, seed, chi);
  o.partition = l.partition;
  // Odd seeds: the default GVT interval (rounds mostly when idle); even: frequent rounds. Every
  // third seed without the adaptive lead (free-running workers: more rollback).
  if (seed % 2 == 0) o.gvt_interval = 64;
  if (seed % 3 == 0) o.adaptive_window = false;
  // Half the seeds move an LP between workers every few GVT rounds, whatever the load (the
  // balancer's path, exercised far more often than load differences would).
  if (seed % 2 == 1) o.migrate_every = 2 + static_cast<unsigned>(seed % 5);
  return o;
}

// Events ran below the safe horizon wherever the model declares a lookahead, and never where it
// declares none (the horizon is then GVT itself, below every pending event).
void expect_safe_horizon_used(const Load& load, std::uint64_t safe) {
  if (load.params.lookahead > 0)
    EXPECT_GT(safe, 0u) << load.name << ": no event ran below the safe horizon";
  else
    EXPECT_EQ(safe, 0u) << load.name << ": safe events with lookahead 0";
}

class Determinism : public ::testing::TestWithParam<Load (*)()> {};

// Sequential vs lock-step vs optimistic, T in {1, 2, 4}, K in {1, 2, 7, 64}, χ in {1, 4, 0}.
TEST_P(Determinism, EveryModeThreadCountLpCountAndChiAgree) {
  const Load load = GetParam()();
  const unsigned seeds = test_seeds(10);
  const bool lockstep_ok = load.params.lookahead > 0;
  std::uint64_t rollbacks = 0, parallel_runs = 0, migrations = 0, safe = 0;
  for (std::uint64_t seed = 1; seed <= seeds; ++seed) {
    SCOPED_TRACE(std::string(load.name) + " seed " + std::to_string(seed));
    std::uint64_t received = 0;
    const RunStats ref =
        run_phold(load.params, load_options(load, Mode::sequential, 1, 1, seed), {}, &received);
    ASSERT_GT(ref.events_committed, 1000u);
    EXPECT_EQ(received, ref.events_committed);
    for (unsigned t : {1u, 2u, 4u}) {
      for (unsigned k : {1u, 2u, 7u, 64u}) {
        SCOPED_TRACE("T=" + std::to_string(t) + " K=" + std::to_string(k));
        if (lockstep_ok) {
          const RunStats s = run_phold(load.params, load_options(load, Mode::lockstep, t, k, seed));
          EXPECT_EQ(s.fingerprint, ref.fingerprint) << "lockstep";
          EXPECT_EQ(s.events_committed, ref.events_committed) << "lockstep";
        } else if (t == 2 && k == 7) {
          EXPECT_THROW(run_phold(load.params, load_options(load, Mode::lockstep, t, k, seed)),
                       RunError);
        }
        for (unsigned chi : {1u, 4u, 0u}) {
          const RunStats s = run_phold(
              load.params, load_options(load, Mode::optimistic, t, k, seed, chi), {}, &received);
          EXPECT_EQ(s.fingerprint, ref.fingerprint) << "optimistic chi=" << chi;
          EXPECT_EQ(s.events_committed, ref.events_committed) << "optimistic chi=" << chi;
          EXPECT_EQ(received, ref.events_committed);
          EXPECT_EQ(s.gvt_violations, 0u);
          EXPECT_EQ(s.safe_horizon_violations, 0u);
          EXPECT_EQ(s.events_processed, s.events_committed + s.events_rolled_back);
          safe += s.events_safe;
          if (s.threads >= 2) {
            rollbacks += s.rollbacks;
            migrations += s.lp_migrations;
            ++parallel_runs;
          }
        }
      }
    }
  }
  RecordProperty("rollbacks_T2plus", std::to_string(rollbacks));
  RecordProperty("lp_migrations", std::to_string(migrations));
  EXPECT_GT(parallel_runs, 0u);
  EXPECT_GT(migrations, 0u) << load.name << ": no LP moved between workers";
  EXPECT_GT(rollbacks, 0u) << load.name << ": no optimistic run with T >= 2 rolled back";
  expect_safe_horizon_used(load, safe);
}

// The same configurations through the skewed harness: deterministic rollbacks, same answers.
TEST_P(Determinism, SkewedHarnessRollsBackAndAgrees) {
  const Load load = GetParam()();
  const unsigned seeds = test_seeds(10);
  std::uint64_t rollbacks = 0, safe = 0;
  for (std::uint64_t seed = 1; seed <= seeds; ++seed) {
    const RunStats ref = run_phold(load.params, load_options(load, Mode::sequential, 1, 1, seed));
    for (unsigned t : {2u, 4u}) {
      for (unsigned k : {2u, 7u, 64u}) {
        if (k < t) continue;
        for (unsigned chi : {1u, 4u, 0u}) {
          SCOPED_TRACE(std::string(load.name) + " seed " + std::to_string(seed) +
                       " T=" + std::to_string(t) + " K=" + std::to_string(k) +
                       " chi=" + std::to_string(chi));
          const auto r =
              run_phold_skewed(load.params, load_options(load, Mode::optimistic, t, k, seed, chi),
                               {8 + static_cast<unsigned>(seed % 3) * 8, 3});
          ASSERT_TRUE(r.finished);
          EXPECT_EQ(r.fingerprint, ref.fingerprint);
          EXPECT_EQ(r.stats.events_committed, ref.events_committed);
          EXPECT_EQ(r.received, ref.events_committed);
          EXPECT_EQ(r.stats.gvt_violations, 0u);
          EXPECT_EQ(r.stats.safe_horizon_violations, 0u);
          EXPECT_GT(r.stats.rollbacks, 0u);
          rollbacks += r.stats.rollbacks;
          safe += r.stats.events_safe;
        }
      }
    }
  }
  RecordProperty("rollbacks", std::to_string(rollbacks));
  expect_safe_horizon_used(load, safe);
}

// Seeded random interleavings of the workers' steps and GVT actions (the schedules real threads
// produce, reproducibly), with the adaptive lead on or off.
TEST_P(Determinism, RandomInterleavingsAgree) {
  const Load load = GetParam()();
  const unsigned seeds = test_seeds(10);
  std::uint64_t rollbacks = 0, migrations = 0, safe = 0;
  for (std::uint64_t seed = 1; seed <= seeds; ++seed) {
    const RunStats ref = run_phold(load.params, load_options(load, Mode::sequential, 1, 1, seed));
    for (unsigned t : {2u, 3u, 4u}) {
      const unsigned k = seed % 2 ? 7 : 64;
      const unsigned chi = std::array<unsigned, 3>{1, 4, 0}[(seed + t) % 3];
      SCOPED_TRACE(std::string(load.name) + " seed " + std::to_string(seed) + " T=" +
                   std::to_string(t) + " K=" + std::to_string(k) + " chi=" + std::to_string(chi));
      phold::PholdModel model(load.params);
      Harness h(model, load_options(load, Mode::optimistic, t, k, seed, chi), seed % 4 == 0);
      ASSERT_LT(run_interleaved(h.cluster, seed * 10 + t), 20'000'000u) << "livelock";
      ASSERT_FALSE(h.cluster.sh.failure) << *h.cluster.sh.failure;
      const RunStats s = h.stats();
      EXPECT_EQ(h.fingerprint(), ref.fingerprint);
      EXPECT_EQ(s.events_committed, ref.events_committed);
      EXPECT_EQ(model.total_received(), ref.events_committed);
      EXPECT_EQ(s.gvt_violations, 0u);
      EXPECT_EQ(s.safe_horizon_violations, 0u);
      rollbacks += s.rollbacks;
      migrations += s.lp_migrations;
      safe += s.events_safe;
    }
  }
  RecordProperty("rollbacks", std::to_string(rollbacks));
  EXPECT_GT(rollbacks, 0u);
  EXPECT_GT(migrations, 0u);
  expect_safe_horizon_used(load, safe);
}

INSTANTIATE_TEST_SUITE_P(Loads, Determinism,
                         ::testing::Values(&reference_like, &high_remote, &zero_lookahead,
                                           &large_state, &round_robin),
                         [](const auto& info) {
                           std::string n = info.param().name;
                           for (char& c : n)
                             if (c == '-') c = '_';
                           return n;
                         });

TEST(DeterminismZeroLookahead, LockstepRefusesWithRunError) {
  const Load load = zero_lookahead();
  try {
    run_phold(load.params, load_options(load, Mode::lockstep, 2, 4, 1));
    FAIL() << "lock-step ran a zero-lookahead model";
  } catch (const RunError& e) {
    EXPECT_NE(std::string(e.what()).find("lookahead"), std::string::npos) << e.what();
  }
}

// ---- committed-only output ----

TEST(DeterminismOutput, PholdTraceIsByteIdenticalInEveryMode) {
  Load load = high_remote();
  load.params.trace = true;
  load.params.actors = 64;
  load.end = 20.0;
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    TempDir ref_dir;
    const RunStats ref =
        run_phold(load.params, load_options(load, Mode::sequential, 1, 1, seed), ref_dir.str());
    const std::string expect = slurp(ref_dir.path() / "phold-trace.csv");
    ASSERT_GT(std::count(expect.begin(), expect.end(), '\n'), 1000);
    EXPECT_EQ(static_cast<std::uint64_t>(std::count(expect.begin(), expect.end(), '\n')),
              ref.events_committed + 1);
    auto check = [&](const RunOptions& o, const char* what) {
      TempDir d;
      const RunStats s = run_phold(load.params, o, d.str());
      EXPECT_EQ(s.fingerprint, ref.fingerprint) << what;
      EXPECT_TRUE(slurp(d.path() / "phold-trace.csv") == expect)
          << what << " T=" << o.threads << " K=" << o.lps << ": trace differs";
    };
    for (unsigned t : {1u, 2u, 4u})
      for (unsigned k : {2u, 7u, 64u}) {
        check(load_options(load, Mode::lockstep, t, k, seed), "lockstep");
        check(load_options(load, Mode::optimistic, t, k, seed, seed == 2 ? 4 : 1), "optimistic");
      }
    // Through the skewed harness (heavy rollback: tentative output must be dropped).
    TempDir d;
    {
      phold::PholdModel model(load.params);
      model.open_outputs(d.str());
      Harness h(model, load_options(load, Mode::optimistic, 2, 7, seed, 4));
      run_skewed(h.cluster, {16, 3});
      EXPECT_GT(h.stats().rollbacks, 0u);
      EXPECT_EQ(h.fingerprint(), ref.fingerprint);  // finish() closes the trace
    }
    EXPECT_TRUE(slurp(d.path() / "phold-trace.csv") == expect) << "harness: trace differs";
  }
}

// Random interleavings of the workers' and the commit thread's steps (what real threads do, made
// reproducible): fingerprint, trace and message log must all equal the sequential run's.
TEST(DeterminismOutput, OutputIdenticalUnderRandomInterleavings) {
  Load load = high_remote();
  load.params.trace = true;
  load.params.actors = 64;
  load.end = 20.0;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    TempDir ref_dir, d;
    RunOptions ro = load_options(load, Mode::sequential, 1, 1, seed);
    ro.message_log_path = (ref_dir.path() / "messages.csv").string();
    const RunStats ref = run_phold(load.params, ro, ref_dir.str());
    RunOptions o = load_options(load, Mode::optimistic, 2 + seed % 3, 8, seed, seed % 2 ? 1 : 4);
    o.message_log_path = (d.path() / "messages.csv").string();
    {
      phold::PholdModel model(load.params);
      model.open_outputs(d.str());
      Harness h(model, o);
      const std::uint64_t actions = run_interleaved(h.cluster, seed);
      ASSERT_LT(actions, 20'000'000u) << "livelock";
      EXPECT_EQ(h.stats().events_committed, ref.events_committed);
      EXPECT_EQ(h.stats().gvt_violations, 0u);
      EXPECT_EQ(h.stats().safe_horizon_violations, 0u);
      EXPECT_GT(h.stats().rollbacks, 0u);
      EXPECT_EQ(h.fingerprint(), ref.fingerprint);
    }
    const std::string expect = slurp(ref_dir.path() / "phold-trace.csv");
    const std::string got = slurp(d.path() / "phold-trace.csv");
    EXPECT_EQ(std::count(got.begin(), got.end(), '\n'),
              std::count(expect.begin(), expect.end(), '\n'));
    EXPECT_TRUE(got == expect) << "committed trace differs from sequential";
    EXPECT_TRUE(slurp(d.path() / "messages.csv") == slurp(ref_dir.path() / "messages.csv"))
        << "committed message log differs from sequential";
  }
}

TEST(DeterminismOutput, MessageLogIsByteIdenticalAcrossModes) {
  const Load load = reference_like();
  for (std::uint64_t seed : {4u, 5u}) {
    TempDir dir;
    auto run_logged = [&](RunOptions o, const std::string& name) {
      o.message_log_path = (dir.path() / name).string();
      run_phold(load.params, o);
      return slurp(o.message_log_path);
    };
    const std::string expect = run_logged(load_options(load, Mode::sequential, 1, 1, seed), "seq");
    ASSERT_EQ(expect.rfind("time,sender,receiver,type\n", 0), 0u);
    ASSERT_GT(std::count(expect.begin(), expect.end(), '\n'), 1000);
    EXPECT_TRUE(run_logged(load_options(load, Mode::lockstep, 2, 7, seed), "ls2") == expect);
    EXPECT_TRUE(run_logged(load_options(load, Mode::lockstep, 4, 64, seed), "ls4") == expect);
    for (unsigned t : {1u, 2u, 4u})
      EXPECT_TRUE(run_logged(load_options(load, Mode::optimistic, t, 7, seed, 4),
                             "opt" + std::to_string(t)) == expect)
          << "optimistic T=" << t;
    // Harness: rollbacks must not leak rolled-back messages into the log.
    RunOptions o = load_options(load, Mode::optimistic, 2, 7, seed, 4);
    o.message_log_path = (dir.path() / "harness").string();
    {
      phold::PholdModel model(load.params);
      Harness h(model, o);
      run_skewed(h.cluster, {16, 3});
      EXPECT_GT(h.stats().rollbacks, 0u);
    }  // the Cluster's sink closes the log
    EXPECT_TRUE(slurp(o.message_log_path) == expect) << "harness";
  }
}

// ---- window, throttling, memory budget ----

TEST(DeterminismKnobs, WindowGivesTheSameFingerprint) {
  for (Load (*make)() : {&reference_like, &zero_lookahead}) {
    const Load load = make();
    for (std::uint64_t seed = 1; seed <= 4; ++seed) {
      const RunStats ref = run_phold(load.params, load_options(load, Mode::sequential, 1, 1, seed));
      for (unsigned t : {2u, 4u}) {
        RunOptions o = load_options(load, Mode::optimistic, t, 16, seed, seed % 2 ? 1 : 4);
        o.window = 0.5;
        const RunStats s = run_phold(load.params, o);
        EXPECT_EQ(s.fingerprint, ref.fingerprint) << load.name << " seed " << seed << " T=" << t;
        EXPECT_EQ(s.events_committed, ref.events_committed);
        EXPECT_EQ(s.gvt_violations, 0u);
        EXPECT_EQ(s.safe_horizon_violations, 0u);
      }
      // Deterministically, with the window keeping worker 0 from running ahead.
      RunOptions o = load_options(load, Mode::optimistic, 2, 7, seed);
      o.window = 0.5;
      const auto r = run_phold_skewed(load.params, o, {16, 3});
      ASSERT_TRUE(r.finished);
      EXPECT_EQ(r.fingerprint, ref.fingerprint) << load.name << " harness seed " << seed;
    }
  }
}

phold::Params throttle_params() {
  phold::Params p;
  p.actors = 4096;
  p.remote = 0.5;
  p.lookahead = 0.1;
  p.mean = 0.9;
  return p;
}

// The pending events alone need actors * 64 bytes (one 64-byte block each: 0.25 MB here), and
// annihilated events linger in the pending sets until they surface, so a budget only a little
// above that makes a threaded run give up ("memory budget exhausted") depending on timing. With
// real threads the test uses 4x the live pending memory (throttles at start-up, must finish); the
// deterministic harness, whose worker 0 runs far ahead, uses 1.5x and must throttle.
TEST(DeterminismKnobs, ThrottledRunFinishesWithSequentialFingerprint) {
  const phold::Params p = throttle_params();
  const RunStats ref = run_phold(p, options(Mode::sequential, 1, 1, 10.0, 1));
  RunOptions o = options(Mode::optimistic, 2, 64, 10.0, 1);
  o.memory_mb = 1.0;
  o.gvt_interval = 256;
  const RunStats s = run_phold(p, o);
  EXPECT_EQ(s.fingerprint, ref.fingerprint);
  EXPECT_EQ(s.events_committed, ref.events_committed);
  EXPECT_EQ(s.gvt_violations, 0u);
  EXPECT_EQ(s.safe_horizon_violations, 0u);
  RecordProperty("throttle_rounds", std::to_string(s.throttle_rounds));
  o.memory_mb = 0.375;
  for (unsigned ratio : {8u, 32u}) {
    const auto r = run_phold_skewed(p, o, {ratio, 4});
    ASSERT_TRUE(r.finished) << r.failure;
    EXPECT_GT(r.stats.throttle_rounds, 0u);
    EXPECT_EQ(r.fingerprint, ref.fingerprint);
    EXPECT_EQ(r.stats.events_committed, ref.events_committed);
    EXPECT_EQ(r.stats.gvt_violations, 0u);
    EXPECT_EQ(r.stats.safe_horizon_violations, 0u);
  }
}

// Runs f in a child process; returns its exit status, or -1 if it did not finish in time.
int run_in_child(const std::function<int()>& f, std::chrono::seconds limit) {
  const pid_t pid = ::fork();
  if (pid < 0) return -2;
  if (pid == 0) ::_exit(f());
  const auto deadline = std::chrono::steady_clock::now() + limit;
  for (;;) {
    int status = 0;
    const pid_t r = ::waitpid(pid, &status, WNOHANG);
    if (r == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    if (std::chrono::steady_clock::now() > deadline) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      return -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

TEST(DeterminismKnobs, ImpossibleMemoryBudgetFailsFastWithRunError) {
  phold::Params p = throttle_params();
  p.actors = 16384;
  bool child_ok = true;
  for (unsigned t : {2u, 1u}) {
    RunOptions o = options(Mode::optimistic, t, 64, 50.0, 1);
    o.memory_mb = 0.01;
    // In a child, so that a hang fails this test instead of the whole suite.
    const int code = run_in_child(
        [&] {
          try {
            run_phold(p, o);
            return 2;  // finished: the budget was not enforced
          } catch (const RunError& e) {
            return std::string(e.what()).find("memory budget") != std::string::npos ? 0 : 3;
          } catch (...) {
            return 4;
          }
        },
        std::chrono::seconds(60));
    EXPECT_EQ(code, 0) << "T=" << t << ": -1 = hung, 2 = no error, 3 = wrong message";
    child_ok &= code == 0;
  }
  if (!child_ok) return;  // in-process it could hang the suite
  // And in-process, for the message itself.
  RunOptions o = options(Mode::optimistic, 2, 64, 50.0, 1);
  o.memory_mb = 0.01;
  try {
    run_phold(p, o);
    FAIL() << "no RunError";
  } catch (const RunError& e) {
    EXPECT_NE(std::string(e.what()).find("memory budget"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace uwtest
