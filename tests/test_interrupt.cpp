// An interrupted run (RunOptions::interrupt; SIGINT or SIGTERM to the CLI) stops cleanly: every
// record of an event below the GVT it reached is delivered and none above, so its streaming files
// are a prefix of the whole run's (whole rows and frames), it writes no result files, and the CLI
// says so in stats.json ("status": "interrupted", "gvt_reached") and exits 130 or 143.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cli_support.hpp"
#include "test_support.hpp"
#include "test_uav_support.hpp"

namespace uwtest {
namespace {

namespace fs = std::filesystem;
using uavtest::run_config;
using uavtest::RunOutput;
using uavtest::small_config;

using uavtest::Exec;
using uavtest::kExecs;

std::size_t lines(const std::string& s) {
  return static_cast<std::size_t>(std::count(s.begin(), s.end(), '\n'));
}

// configs/small.toml run whole (sequentially: every mode writes the same files), then interrupted
// from its commit path once a message half way through the mission is committed (so the interrupt
// lands at a point that depends on the mode and the interleaving, as a Ctrl-C does): the cut
// run's streams are a non-trivial prefix of the whole run's, cut where its GVT says. Sanitizer
// builds (UAVWARP_TEST_SEEDS set) run one seed: this was their slowest test with four.
TEST(InterruptedRun, StreamsArePrefixesOfTheWholeRunUpToTheGvtReached) {
  const std::uint64_t seeds = std::getenv("UAVWARP_TEST_SEEDS") ? 1 : 3;
  for (std::uint64_t seed = 1; seed <= seeds; ++seed) {
    const std::string s = "run.seed=" + std::to_string(seed);
    const RunOutput whole = run_config(small_config({s, "metrics.mnt=1000"}));
    const Time end = whole.stats.end_time;
    EXPECT_FALSE(whole.stats.interrupted);
    EXPECT_EQ(whole.stats.gvt_reached, end);
    // Half way through what happens: the mission ends (the last UAV lands) well before the end
    // time, and the rest of the run goes by in a few GVT rounds.
    const double active = static_cast<double>(lines(whole.files.at("utility.csv")) - 1);
    const Time half = std::floor(active / 2);
    for (const Exec& e : kExecs) {
      const std::string what = std::string(e.mode) + " T=" + std::to_string(e.threads) +
                               " K=" + std::to_string(e.lps) + " seed " + std::to_string(seed);
      const std::vector<std::string> keys = {s,
                                             std::string("kernel.mode=") + e.mode,
                                             "kernel.threads=" + std::to_string(e.threads),
                                             "kernel.lps=" + std::to_string(e.lps),
                                             "kernel.window=5",
                                             "metrics.mnt=1000"};
      auto flag = std::make_shared<std::atomic<bool>>(false);
      const RunOutput cut = run_config(small_config(keys), true, [&](RunOptions& o) {
        o.interrupt = flag.get();
        o.on_committed_message = [flag, at = half](const uavwarp::CommittedMessage& m) {
          if (m.key.time >= at) flag->store(true);
        };
      });
      ASSERT_TRUE(cut.stats.interrupted) << what;
      const Time g = cut.stats.gvt_reached;
      EXPECT_GE(g, half) << what;  // the message that asked was committed, so below it
      EXPECT_LT(g, end) << what;
      EXPECT_LT(cut.stats.events_committed, whole.stats.events_committed) << what;
      // Result files describe a whole run: none.
      for (const char* f : {"metrics.json", "summary.json", "uavs.csv", "targets.csv"})
        EXPECT_EQ(cut.files.count(f), 0u) << what << ": " << f;
      for (const char* f : {"utility.csv", "collisions.csv"}) {
        ASSERT_TRUE(cut.files.count(f)) << what << ": no " << f;
        const std::string& a = cut.files.at(f);
        const std::string& b = whole.files.at(f);
        EXPECT_TRUE(b.compare(0, a.size(), a) == 0) << what << ": " << f << " is not a prefix";
        EXPECT_TRUE(a.empty() || a.back() == '\n') << what << ": " << f << " ends mid-row";
      }
      // utility.csv has a header and a row per whole second: a row for second s is written once
      // a record at s + 1 or later is delivered, and every delivered record lies below g.
      const std::size_t rows = lines(cut.files.at("utility.csv")) - 1;
      EXPECT_LE(static_cast<double>(rows), std::ceil(g)) << what;
      EXPECT_GE(static_cast<double>(rows), std::floor(g) - 2) << what;
      EXPECT_LT(rows, lines(whole.files.at("utility.csv")) - 1) << what;
      // trajectory.bin: whole frames, the whole run's but for the frame count in the header.
      const std::string& ta = cut.files.at("trajectory.bin");
      const std::string& tb = whole.files.at("trajectory.bin");
      ASSERT_LT(ta.size(), tb.size()) << what;
      std::size_t first = ta.size(), last = 0;
      for (std::size_t i = 0; i < ta.size(); ++i)
        if (ta[i] != tb[i]) {
          first = std::min(first, i);
          last = i;
        }
      if (first < ta.size()) {
        EXPECT_LT(last, 64u) << what << ": frames differ, not only the header";
        EXPECT_LT(last - first, 8u) << what;
      }
      EXPECT_GT(ta.size(), 64u) << what;
    }
  }
}

// PHOLD's trace too, and an interrupt asked for before the first event: nothing committed is
// lost and nothing uncommitted is written in any mode.
TEST(InterruptedRun, PholdTraceIsAPrefixAndAnEarlyInterruptCommitsAPrefix) {
  for (const Exec& e : kExecs) {
    const std::string what = std::string(e.mode) + " T=" + std::to_string(e.threads);
    auto run_traced = [&](const std::atomic<bool>* interrupt, std::string& trace) {
      phold::Params p;
      p.actors = 64;
      p.lookahead = 0.5;
      p.trace = true;
      RunOptions o = options(e.mode[0] == 's'   ? Mode::sequential
                             : e.mode[0] == 'l' ? Mode::lockstep
                                                : Mode::optimistic,
                             e.threads, e.lps, 200.0, 5);
      o.interrupt = interrupt;
      TempDir dir;
      const RunStats s = run_phold(p, o, dir.str());
      trace = slurp(dir.path() / "phold-trace.csv");
      return s;
    };
    std::string whole_trace, cut_trace;
    const RunStats whole = run_traced(nullptr, whole_trace);
    const std::atomic<bool> now{true};
    const RunStats cut = run_traced(&now, cut_trace);
    ASSERT_TRUE(cut.interrupted) << what;
    EXPECT_LT(cut.gvt_reached, 200.0) << what;
    EXPECT_LT(cut_trace.size(), whole_trace.size()) << what;
    // The trace is in commit (key) order: the cut must be exactly the whole trace's rows below
    // the GVT reached, everything committed below it and nothing at or above it.
    std::istringstream rows(whole_trace);
    std::string line, below;
    std::getline(rows, line);
    below = line + "\n";
    while (std::getline(rows, line) && std::stod(line) < cut.gvt_reached) below += line + "\n";
    // Sequential runs 1024 events and lock-step a window before they look; the commit thread may
    // look before anything is committed, and then stops at once with nothing.
    if (std::string(e.mode) != "optimistic") {
      EXPECT_GT(lines(below), 1u) << what;
    }
    EXPECT_TRUE(cut_trace == below)
        << what << ": the trace is not the rows below GVT " << cut.gvt_reached;
  }
}

// ---- the CLI: signals ----

using uwcli::Started;
using uwcli::wait_code;

Started start(const std::vector<std::string>& args, const fs::path& dir) {
  return uwcli::start_process(UAVWARP_BIN, args, dir);
}

// Waits until the run is under way: its streams exist (they are opened just before the run).
bool wait_started(const fs::path& out) {
  for (int i = 0; i < 6000; ++i) {
    if (fs::exists(out / "utility.csv")) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

// large.toml to its full end time runs for minutes: a signal a moment after the start always
// lands mid-run.
std::vector<std::string> long_run(const char* mode, const fs::path& out) {
  return {"run",       std::string(UAVWARP_SOURCE_DIR) + "/configs/large.toml",
          "--mode",    mode,
          "--threads", "2",
          "--set",     "metrics.mnt=1000",
          "--quiet",   "--out",
          out.string()};
}

// That long run, under way: started, its streams open, and a moment into it. Null: it did not
// start.
std::optional<Started> under_way(const char* mode, const fs::path& out, const fs::path& dir) {
  const Started p = start(long_run(mode, out), dir);
  if (!wait_started(out)) return std::nullopt;
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  return p;
}

TEST(InterruptedRun, SigintAndSigtermStopTheRunCleanlyInEveryMode) {
  for (const char* mode : {"sequential", "lockstep", "optimistic"}) {
    for (const int sig : {SIGINT, SIGTERM}) {
      const std::string what = std::string(mode) + (sig == SIGINT ? " SIGINT" : " SIGTERM");
      TempDir dir;
      const fs::path out = dir.path() / "out";
      const auto p = under_way(mode, out, dir.path());
      ASSERT_TRUE(p) << what;
      ::kill(p->pid, sig);
      EXPECT_EQ(wait_code(p->pid), 128 + sig) << what;
      const std::string err = slurp(dir.path() / "stderr");
      EXPECT_NE(err.find(sig == SIGINT ? "interrupted (SIGINT)" : "interrupted (SIGTERM)"),
                std::string::npos)
          << what << ": " << err;
      ASSERT_TRUE(fs::exists(out / "stats.json")) << what;
      const auto j = nlohmann::json::parse(slurp(out / "stats.json"));
      EXPECT_EQ(j["status"], "interrupted") << what;
      EXPECT_LT(j["gvt_reached"].get<double>(), j["end_time"].get<double>()) << what;
      EXPECT_GE(j["gvt_reached"].get<double>(), 0.0) << what;
      EXPECT_FALSE(fs::exists(out / "metrics.json")) << what;
      const std::string utility = slurp(out / "utility.csv");
      EXPECT_TRUE(!utility.empty() && utility.back() == '\n') << what;
      for (const auto& f : fs::directory_iterator(out))  // no temporary file left behind
        EXPECT_EQ(f.path().filename().string().find(".tmp"), std::string::npos)
            << what << ": " << f.path();
    }
  }
}

// The viewer says which run it shows: an interrupted one, whose result files are missing for that
// reason (it prints what it found on the terminal before it serves).
TEST(InterruptedRun, TheViewerSaysTheRunWasInterrupted) {
  TempDir dir;
  const fs::path out = dir.path() / "out";
  const auto p = under_way("optimistic", out, dir.path());
  ASSERT_TRUE(p);
  ::kill(p->pid, SIGINT);
  ASSERT_EQ(wait_code(p->pid), 130);
  const fs::path vdir = dir.path() / "view";
  fs::create_directories(vdir);
  const Started v = start({"view", out.string(), "--port", "0"}, vdir);
  std::string err;
  for (int i = 0; i < 1000 && err.find("http://") == std::string::npos; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    err = slurp(vdir / "stderr") + slurp(vdir / "stdout");
  }
  ::kill(v.pid, SIGINT);
  EXPECT_EQ(wait_code(v.pid), 0) << err;
  EXPECT_NE(err.find("stats.json: ok: the run was interrupted at simulated time"),
            std::string::npos)
      << err;
  EXPECT_EQ(err.find("summary.json: missing"), std::string::npos) << err;
}

// A second Ctrl-C exits at once: still 130, and whatever is there is whole (a stats.json, if the
// first had got as far as writing it, says interrupted).
TEST(InterruptedRun, ASecondSigintExitsAtOnce) {
  TempDir dir;
  const fs::path out = dir.path() / "out";
  const auto p = under_way("optimistic", out, dir.path());
  ASSERT_TRUE(p);
  ::kill(p->pid, SIGINT);
  ::kill(p->pid, SIGINT);
  EXPECT_EQ(wait_code(p->pid), 130);
  if (fs::exists(out / "stats.json")) {
    const auto j = nlohmann::json::parse(slurp(out / "stats.json"));
    EXPECT_EQ(j["status"], "interrupted");
  }
  const std::string utility = slurp(out / "utility.csv");
  EXPECT_TRUE(utility.empty() || utility.back() == '\n');
}

// A complete run says so.
TEST(InterruptedRun, ACompleteRunSaysComplete) {
  TempDir dir;
  const fs::path out = dir.path() / "out";
  const Started p = start({"run", std::string(UAVWARP_SOURCE_DIR) + "/configs/small.toml", "--set",
                           "metrics.mnt=1000", "--quiet", "--out", out.string()},
                          dir.path());
  EXPECT_EQ(wait_code(p.pid), 0);
  const auto j = nlohmann::json::parse(slurp(out / "stats.json"));
  EXPECT_EQ(j["status"], "complete");
  EXPECT_EQ(j["gvt_reached"], j["end_time"]);
}

}  // namespace
}  // namespace uwtest
