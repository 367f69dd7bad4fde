// The promise the kernel makes to a model that keeps its rules: one result in every mode. Here
// "result" is both the kernel's fingerprint and the model's own metric, computed from committed
// output; the runs vary the mode, the thread count, the LP count and the partition.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "mm1.hpp"
#include "uavwarp/run.hpp"

namespace {

using uavwarp::Mode;
using uavwarp::RunOptions;
using uavwarp::RunStats;

struct Result {
  RunStats stats;
  std::uint64_t jobs = 0;
  double mean = 0.0;
};

// A model holds the state a run leaves behind, so every run gets a fresh one.
Result run_network(const mm1::Params& p, const RunOptions& o) {
  mm1::Network model(p);
  Result r{uavwarp::run(model, o)};
  r.jobs = model.jobs();
  r.mean = model.mean_time_in_system();
  return r;
}

RunOptions options(Mode mode, unsigned threads, unsigned lps, std::uint64_t seed, double end) {
  RunOptions o;
  o.mode = mode;
  o.threads = threads;
  o.lps = lps;
  o.seed = seed;
  o.end_time = end;
  // Vary what changes the schedule, never the result: the partition, how often GVT is
  // computed, and whether the adaptive lead holds the workers together (off: more rollback).
  if (seed % 2 == 0) o.partition = uavwarp::Partitioning::round_robin;
  if (seed % 2 == 0) o.gvt_interval = 64;
  if (seed % 3 == 0) o.adaptive_window = false;
  return o;
}

// A small lookahead (transit) against mean service 0.5: plenty of stragglers when optimistic.
mm1::Params small_network() {
  mm1::Params p;
  p.stations = 16;
  p.transit = 0.02;
  p.warmup = 20.0;
  return p;
}

TEST(Mm1, EveryModeThreadCountAndLpCountAgree) {
  const mm1::Params p = small_network();
  constexpr double kEnd = 500.0;
  constexpr std::uint64_t kSeeds = 8;
  std::uint64_t rollbacks = 0, parallel_runs = 0;
  for (std::uint64_t seed = 1; seed <= kSeeds; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const Result ref = run_network(p, options(Mode::sequential, 1, 1, seed, kEnd));
    ASSERT_GT(ref.jobs, 1000u);
    ASSERT_GT(ref.stats.events_committed, 5000u);
    for (Mode mode : {Mode::lockstep, Mode::optimistic}) {
      for (unsigned t : {1u, 2u}) {
        for (unsigned k : {1u, 3u, 16u}) {
          SCOPED_TRACE(std::string(uavwarp::to_string(mode)) + " T=" + std::to_string(t) +
                       " K=" + std::to_string(k));
          const Result r = run_network(p, options(mode, t, k, seed, kEnd));
          EXPECT_EQ(r.stats.fingerprint, ref.stats.fingerprint);
          EXPECT_EQ(r.stats.events_committed, ref.stats.events_committed);
          EXPECT_EQ(r.jobs, ref.jobs);
          // Exact: the sum is taken in commit order, which is the same in every mode.
          EXPECT_EQ(r.mean, ref.mean);
          EXPECT_EQ(r.stats.gvt_violations, 0u);
          if (mode == Mode::optimistic && r.stats.threads >= 2) {
            EXPECT_EQ(r.stats.events_processed,
                      r.stats.events_committed + r.stats.events_rolled_back);
            rollbacks += r.stats.rollbacks;
            ++parallel_runs;
          }
        }
      }
    }
  }
  RecordProperty("rollbacks", std::to_string(rollbacks));
  ASSERT_GT(parallel_runs, 0u);
  // Without rollbacks the optimistic runs would have tested nothing lock-step did not.
  EXPECT_GT(rollbacks, 0u) << "no optimistic run with 2 threads rolled back";
}

// The answer is also the right one: Jackson's theorem for the same network.
TEST(Mm1, MeanTimeInSystemMatchesJackson) {
  mm1::Params p = small_network();
  p.warmup = 100.0;
  mm1::Network model(p);
  uavwarp::run(model, options(Mode::sequential, 1, 1, 1, 3000.0));
  ASSERT_GT(model.jobs(), 20000u);
  EXPECT_NEAR(model.mean_time_in_system(), model.theory(), 0.05 * model.theory());
}

// The kernel refuses a send below the lookahead; the model refuses parameters that would make one.
TEST(Mm1, ParametersThatBreakTheLookaheadAreRefused) {
  mm1::Params p = small_network();
  p.tick = p.transit / 2;
  EXPECT_THROW(mm1::Network{p}, std::invalid_argument);
  p = small_network();
  p.transit = 0;
  EXPECT_THROW(mm1::Network{p}, std::invalid_argument);
}

// The same model behind the uavwarp command line (main.cpp): the config, its keys, --set, the
// modes and --out work as for uavwarp's own models, and the files agree across modes.
std::string read(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string fingerprint_in(const std::string& stats) {
  const auto at = stats.find("\"fingerprint\": \"");
  return at == std::string::npos ? "" : stats.substr(at + 16, 16);
}

TEST(Mm1, TheCommandLineRunsItInEveryModeWithTheSameFiles) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("mm1-cli-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::string reference_metric, reference_fp;
  for (const char* mode : {"sequential", "lockstep", "optimistic"}) {
    const auto out = dir / mode;
    const std::string cmd = std::string(MM1_BIN) + " run " + MM1_CONFIG + " --mode " + mode +
                            " --threads 2 --lps 4 --set mm1.transit=0.02 --set run.end_time=300" +
                            " --quiet --out " + out.string();
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    const std::string metric = read(out / "mm1.json");
    const std::string fp = fingerprint_in(read(out / "stats.json"));
    ASSERT_NE(metric.find("\"mean_time_in_system\""), std::string::npos) << metric;
    ASSERT_EQ(fp.size(), 16u);
    if (reference_metric.empty()) {
      reference_metric = metric;
      reference_fp = fp;
    }
    EXPECT_EQ(metric, reference_metric) << mode;
    EXPECT_EQ(fp, reference_fp) << mode;
  }
  // A misspelled key is an error naming it, with the exit status of a bad configuration.
  const std::string bad = std::string(MM1_BIN) + " validate " + MM1_CONFIG +
                          " --set mm1.transitt=0.1 2>" + (dir / "err").string();
  EXPECT_EQ(WEXITSTATUS(std::system(bad.c_str())), 2);
  EXPECT_NE(read(dir / "err").find("mm1.transitt"), std::string::npos) << read(dir / "err");
  std::filesystem::remove_all(dir);
}

}  // namespace
