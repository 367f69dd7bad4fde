// configs/small.toml, for each strategy: the same fingerprint, ASC and output files in
// sequential, lock-step and optimistic modes, for T in {1, 2} and K in {1, 3, 16}, and the same
// output files (and ASC) for sensor/broker splits 1x1 and 3x3. The kernel fingerprint covers
// every committed event of every actor, so it is compared between runs of the same split (a
// split has other cell actors); the output files and metrics are compared across splits too.
// The optimistic runs with two workers must really roll back, or this would prove little: they
// run with a 5 s optimism window, which rolls back thousands of times in this scenario on two
// cores (unbounded optimism rolls back even more, but runs about ten times slower here).
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <ostream>
#include <string>
#include <vector>

#include "test_uav_support.hpp"

namespace {

using namespace uavtest;

const std::vector<std::string> kCompared = {"metrics.json", "utility.csv",    "targets.csv",
                                            "uavs.csv",     "collisions.csv", "trajectory.bin"};

struct Exec {
  const char* mode;
  unsigned threads, lps;
  bool split_too;  // also run with the 3x3 split (the split matrix is kept small)
};
const std::vector<Exec> kExecs = {
    {"sequential", 1, 1, true},  {"lockstep", 1, 1, false},  {"lockstep", 1, 3, false},
    {"lockstep", 2, 3, false},   {"lockstep", 2, 16, true},  {"optimistic", 1, 3, false},
    {"optimistic", 2, 1, false}, {"optimistic", 2, 3, true}, {"optimistic", 2, 16, true}};

// metrics.json less the line saying where MNT came from (the twin, or metrics.mnt).
std::string comparable(const std::string& name, const std::string& text) {
  if (name != "metrics.json") return text;
  const auto at = text.find("\"mnt_source\"");
  return at == std::string::npos ? text : text.substr(0, at) + text.substr(text.find('\n', at) + 1);
}

// The safe horizon on the paper scenario, with real threads and an LP moved every two GVT rounds: a
// moved LP's pending events travel as messages of the round of the move and can lie below the next
// rounds' horizon, so its new worker must not run its events as safe until they have arrived
// (without that rule, runs of the paper scenario undid safe events and crashed).
TEST(UavSafeHorizon, HoldsWhileLpsMoveBetweenWorkers) {
  auto paper = [](const std::vector<std::string>& overrides) {
    Config c = Config::load(std::string(UAVWARP_SOURCE_DIR) + "/configs/paper.toml");
    for (const auto& o : overrides) c.set(o);
    return c;
  };
  // Sanitizer builds (which set UAVWARP_TEST_SEEDS lower) run one seed: this is among the slowest
  // tests under TSan, and the release build has swept three.
  const std::uint64_t seeds = std::getenv("UAVWARP_TEST_SEEDS") ? 1 : 3;
  std::uint64_t safe = 0, migrations = 0;
  for (std::uint64_t seed = 1; seed <= seeds; ++seed) {
    const std::string s = "run.seed=" + std::to_string(seed);
    const RunOutput ref = run_config(paper({s, "metrics.mnt=1000"}), false);
    const RunOutput r =
        run_config(paper({s, "metrics.mnt=1000", "kernel.mode=optimistic", "kernel.threads=2"}),
                   false, [](RunOptions& o) { o.migrate_every = 2; });
    EXPECT_EQ(r.stats.fingerprint, ref.stats.fingerprint) << "seed " << seed;
    EXPECT_EQ(r.stats.safe_horizon_violations, 0u) << "seed " << seed;
    EXPECT_EQ(r.stats.gvt_violations, 0u) << "seed " << seed;
    safe += r.stats.events_safe;
    migrations += r.stats.lp_migrations;
  }
  EXPECT_GT(safe, 0u);
  EXPECT_GT(migrations, 0u);
}

// A strategy and its variant's keys. The three strategies as configured by default run the
// whole matrix; the team variants and the information exchange run sequential, lock-step and
// optimistic with two workers (the 3x3 split with K=3).
struct Variant {
  const char* name;
  std::vector<std::string> keys;
  bool all_execs;
};
void PrintTo(const Variant& v, std::ostream* os) {
  *os << v.name;
}

const std::vector<Exec> kVariantExecs = {{"sequential", 1, 1, true},
                                         {"lockstep", 2, 3, false},
                                         {"optimistic", 2, 3, true},
                                         {"optimistic", 2, 16, false}};

class UavDeterminism : public ::testing::TestWithParam<Variant> {};

TEST_P(UavDeterminism, SameResultsInEveryModeThreadCountLpCountAndSplit) {
  const Variant& v = GetParam();
  const std::string strategy = v.name;
  auto config = [&](std::vector<std::string> more) {
    more.insert(more.begin(), v.keys.begin(), v.keys.end());
    return small_config(more);
  };
  // The reference measures MNT with the target-free twin; the others reuse it.
  const RunOutput ref = run_config(config({}));
  ASSERT_TRUE(ref.metrics.mnt_measured);
  ASSERT_GT(ref.metrics.mnt, 0.0);
  char mnt[64];
  std::snprintf(mnt, sizeof mnt, "metrics.mnt=%.17g", ref.metrics.mnt);
  // Sanitizer builds (UAVWARP_TEST_SEEDS set, ten times slower) leave out the parallel modes run
  // with one worker: they share no memory between threads, and the release build runs them.
  // ThreadSanitizer's also leaves out the 3x3 split of the cells: it changes the model's actors,
  // not how the kernel's threads share memory (ASan and the release build run it).
  const bool sanitized = std::getenv("UAVWARP_TEST_SEEDS") != nullptr;
#if defined(__SANITIZE_THREAD__)
  const std::vector<const char*> splits = {"[1,1]"};
#else
  const std::vector<const char*> splits = {"[1,1]", "[3,3]"};
#endif
  std::uint64_t rollbacks = 0, early = 0;
  for (const char* cells : splits) {
    std::uint64_t split_fp = 0;
    for (const Exec& e : v.all_execs ? kExecs : kVariantExecs) {
      if (std::string(cells) != "[1,1]" && !e.split_too) continue;
      if (sanitized && e.threads == 1 && std::string(e.mode) != "sequential") continue;
      const std::string what = strategy + " cells " + cells + " " + e.mode +
                               " T=" + std::to_string(e.threads) + " K=" + std::to_string(e.lps);
      const RunOutput r = run_config(config(
          {std::string("sensor.cells=") + cells, std::string("broker.cells=") + cells,
           std::string("kernel.mode=") + e.mode, "kernel.threads=" + std::to_string(e.threads),
           "kernel.lps=" + std::to_string(e.lps), "kernel.window=5", mnt}));
      if (split_fp == 0) split_fp = r.stats.fingerprint;
      EXPECT_EQ(r.stats.fingerprint, split_fp) << what;
      EXPECT_EQ(r.stats.gvt_violations, 0u) << what;
      EXPECT_EQ(r.stats.safe_horizon_violations, 0u) << what;
      EXPECT_EQ(r.metrics.asc, ref.metrics.asc) << what;
      EXPECT_EQ(r.metrics.result_fingerprint, ref.metrics.result_fingerprint) << what;
      for (const auto& f : kCompared) {
        ASSERT_TRUE(r.files.count(f)) << what << ": no " << f;
        EXPECT_TRUE(comparable(f, r.files.at(f)) == comparable(f, ref.files.at(f)))
            << what << ": " << f << " differs";
      }
      if (std::string(e.mode) == "optimistic" && e.threads > 1) rollbacks += r.stats.rollbacks;
      early += r.stats.events_committed_early;
    }
  }
  EXPECT_GT(rollbacks, 0u) << "no optimistic run with two workers rolled back";
  // Speculative events committed early, with their output records, by a safe event after them.
  EXPECT_GT(early, 0u) << "no optimistic run committed ahead of GVT";
  // The scenario is not trivial: every component did its part.
  EXPECT_EQ(ref.metrics.uavs_landed, ref.metrics.uavs);
  EXPECT_GT(ref.metrics.targets_emptied, 0u);
  EXPECT_GT(ref.metrics.asc, 0.0);
}

INSTANTIATE_TEST_SUITE_P(
    Strategies, UavDeterminism,
    ::testing::Values(
        Variant{"self_interested", {"uav.strategy=self-interested"}, true},
        Variant{"sharing", {"uav.strategy=sharing"}, true},
        Variant{"team", {"uav.strategy=team"}, true},
        Variant{"team_distance", {"uav.strategy=team", "team.award=\"distance\""}, false},
        Variant{"team_leader_bids", {"uav.strategy=team", "team.leader_bids=true"}, false},
        // Worth sending several UAVs (3,000 s for one), and a member decommits.
        Variant{"team_k3_leveled",
                {"uav.strategy=team", "team.max_uavs_per_target=3", "team.commitment=\"leveled\"",
                 "targets.value=3000", "uav.exchange_on_meeting=true"},
                false},
        Variant{"team_leveled_exchange",
                {"uav.strategy=team", "team.commitment=\"leveled\"", "team.decommit_penalty=0",
                 "uav.exchange_on_meeting=true"},
                false},
        Variant{
            "sharing_exchange", {"uav.strategy=sharing", "uav.exchange_on_meeting=true"}, false},
        Variant{"self_interested_exchange",
                {"uav.strategy=self-interested", "uav.exchange_on_meeting=true"},
                false}),
    [](const auto& info) { return std::string(info.param.name); });

TEST(UavDeterminismLog, CommittedMessageLogIsTheSameInEveryMode) {
  std::string logs[2];
  int i = 0;
  for (const char* mode : {"sequential", "optimistic"}) {
    const std::string path =
        (fs::temp_directory_path() / ("uav-msglog-" + std::string(mode))).string();
    Config c = small_config({"uav.strategy=team", "metrics.mnt=1", "output.trajectory=false",
                             std::string("kernel.mode=") + mode, "kernel.threads=2",
                             "kernel.lps=16", "kernel.window=5"});
    RunOptions o = read_run_options(c);
    o.message_log_path = path;
    auto model = models::make_model(c, o);
    run(*model, o);
    logs[i++] = read_text(path);
    fs::remove(path);
  }
  EXPECT_GT(logs[0].size(), 1000u);
  EXPECT_TRUE(logs[0] == logs[1]);
}

// Every strategy sends its own protocol's messages in the small scenario.
TEST(UavDeterminismLog, SmallScenarioExercisesEveryProtocolMessage) {
  auto radio = [](const Metrics& m, const std::string& kind) {
    for (const auto& [k, n] : m.radio_messages_by_kind)
      if (k == kind) return n;
    return std::uint64_t{0};
  };
  const Metrics sharing =
      run_config(small_config({"uav.strategy=sharing", "metrics.mnt=1"}), false).metrics;
  for (const char* k : {"found", "resolve"}) EXPECT_GT(radio(sharing, k), 0u) << k;
  const Metrics team =
      run_config(small_config({"uav.strategy=team", "metrics.mnt=1"}), false).metrics;
  for (const char* k : {"cfp", "bid", "award", "reject", "report", "secede"})
    EXPECT_GT(radio(team, k), 0u) << k;
  auto cnp = [](const Metrics& m, const std::string& what) {
    for (const auto& [k, n] : m.contract_net)
      if (k == what) return n;
    return std::uint64_t{0};
  };
  // Awards really happen (the old protocol made 2 in 145 calls on the paper scenario).
  for (const char* k : {"calls", "bids", "awards", "secessions"}) EXPECT_GT(cnp(team, k), 0u) << k;
  const Metrics several =
      run_config(small_config({"uav.strategy=team", "metrics.mnt=1", "team.max_uavs_per_target=3",
                               "team.commitment=\"leveled\"", "targets.value=3000",
                               "uav.exchange_on_meeting=true"}),
                 false)
          .metrics;
  EXPECT_GT(several.mean_uavs_per_target, 1.2);
  EXPECT_GT(cnp(several, "decommits"), 0u);
  EXPECT_GT(radio(several, "exchange"), 0u);
  const Metrics self =
      run_config(small_config({"uav.strategy=self-interested", "metrics.mnt=1"}), false).metrics;
  for (const auto& [k, n] : self.radio_messages_by_kind) EXPECT_EQ(n, 0u) << k;
}

}  // namespace
