// The uavwarp binary end to end: exit codes, messages, and that rejected input creates nothing.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include "cli_support.hpp"
#include "uavwarp/version.hpp"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <toml.hpp>
#include <vector>

namespace {

namespace fs = std::filesystem;
using uwcli::append_word;
using uwcli::read_file;
using uwcli::Result;

// The value of "key": "..." or "key": 123 in stats JSON; empty when absent.
std::string json_value(const std::string& json, const std::string& key) {
  const auto at = json.find("\"" + key + "\": ");
  if (at == std::string::npos) return {};
  auto b = at + key.size() + 4;
  if (json[b] == '"') return json.substr(b + 1, json.find('"', b + 1) - b - 1);
  return json.substr(b, json.find_first_of(",\n", b) - b);
}

class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string tmpl = (fs::temp_directory_path() / "uavwarp-cli-XXXXXX").string();
    ASSERT_NE(::mkdtemp(tmpl.data()), nullptr);
    dir_ = tmpl;
    write("tiny.toml", "model = \"phold\"\n[run]\nend_time = 20\n[phold]\nactors = 64\n");
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path path(const std::string& name) const { return dir_ / name; }
  std::string p(const std::string& name) const { return path(name).string(); }
  void write(const std::string& name, const std::string& text) const {
    std::ofstream(path(name)) << text;
  }

  Result run(const std::vector<std::string>& args) const {
    std::string bin;
    append_word(bin, UAVWARP_BIN);
    return uwcli::run_command(bin, args, dir_);
  }

  // A rejected command: exit 2, one "uavwarp: error:" message naming `needles`, nothing created.
  void expect_rejected(std::vector<std::string> args, std::initializer_list<std::string> needles) {
    args.insert(args.end(), {"--out", p("outdir"), "--stats-json", p("stats.json")});
    const Result r = run(args);
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_EQ(r.err.rfind("uavwarp: error: ", 0), 0u) << r.err;
    for (const auto& n : needles) EXPECT_NE(r.err.find(n), std::string::npos) << n << "\n" << r.err;
    EXPECT_EQ(r.err.find("std::"), std::string::npos) << r.err;
    EXPECT_EQ(r.out, "");
    EXPECT_FALSE(fs::exists(path("outdir")));
    EXPECT_FALSE(fs::exists(path("stats.json")));
  }

  // Runs the tiny config quietly and returns its stats JSON.
  std::string tiny_stats(std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {"run", p("tiny.toml"), "--quiet", "--stats-json", p("s.json")};
    args.insert(args.end(), extra.begin(), extra.end());
    const Result r = run(args);
    EXPECT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(r.out, "");
    return read_file(path("s.json"));
  }

  fs::path dir_;
};

const std::string kPhold = std::string(UAVWARP_SOURCE_DIR) + "/configs/phold.toml";

TEST_F(CliTest, MissingConfigFile) {
  expect_rejected({"run", p("nope.toml")}, {p("nope.toml") + ": cannot open"});
}

TEST_F(CliTest, SyntaxErrorNamesLine) {
  write("bad.toml", "model = \"phold\"\n[phold]\nactors = = 3\n");
  expect_rejected({"run", p("bad.toml")}, {p("bad.toml") + ":3: TOML syntax error"});
}

TEST_F(CliTest, UnknownKeyInFile) {
  write("bad.toml", "model = \"phold\"\n[phold]\nactors = 64\nactorz = 3\n");
  expect_rejected({"run", p("bad.toml")}, {p("bad.toml") + ":4: unknown key 'phold.actorz'"});
}

TEST_F(CliTest, WrongType) {
  write("bad.toml", "model = \"phold\"\n[phold]\nremote = \"half\"\n");
  expect_rejected({"run", p("bad.toml")},
                  {p("bad.toml") + ":3: key 'phold.remote': expected a number, got a string"});
}

TEST_F(CliTest, OutOfRange) {
  write("bad.toml", "model = \"phold\"\n[phold]\nremote = 1.5\n");
  expect_rejected({"run", p("bad.toml")},
                  {p("bad.toml") + ":3: key 'phold.remote': expected a number in [0, 1], got 1.5"});
}

TEST_F(CliTest, OutOfRangeOverride) {
  expect_rejected({"run", p("tiny.toml"), "--set", "phold.remote=2"},
                  {"--set phold.remote=2: key 'phold.remote': expected a number in [0, 1], got 2"});
}

TEST_F(CliTest, UnknownSetKey) {
  expect_rejected({"run", p("tiny.toml"), "--set", "phold.actorz=3"},
                  {"--set phold.actorz=3: unknown key 'phold.actorz'"});
}

TEST_F(CliTest, BadThreads) {
  expect_rejected({"run", p("tiny.toml"), "--threads", "abc"},
                  {"--threads abc: key 'kernel.threads': expected an integer"});
  expect_rejected({"run", p("tiny.toml"), "--threads=-1"}, {"--threads -1: key 'kernel.threads'"});
}

TEST_F(CliTest, RealtimePacesTheRunAndReportsTheLag) {
  // 2 units of virtual time at 20 per wall second: at least 0.1 s.
  const auto t0 = std::chrono::steady_clock::now();
  const std::string json = tiny_stats(
      {"--set", "run.end_time=2", "--realtime", "20", "--mode", "optimistic", "--threads", "2"});
  EXPECT_GE(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 0.095);
  EXPECT_EQ(json_value(json, "realtime"), "20.0");
  EXPECT_NE(json_value(json, "lag_max"), "");
  EXPECT_NE(json_value(json, "lag_mean"), "");
  // Alone, the flag means real time; the summary says so.
  const Result r = run({"run", p("tiny.toml"), "--set", "run.end_time=0.2", "--realtime"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("paced at 1 x real time"), std::string::npos) << r.out;
  // Unpaced, the fields say 0.
  EXPECT_EQ(json_value(tiny_stats(), "realtime"), "0.0");
}

TEST_F(CliTest, BadRealtime) {
  expect_rejected({"run", p("tiny.toml"), "--realtime", "fast"},
                  {"--realtime fast: key 'run.realtime': expected a number, got a string"});
  expect_rejected({"run", p("tiny.toml"), "--realtime=-1"},
                  {"--realtime -1: key 'run.realtime': expected a number in [0, 1e+12], got -1"});
}

TEST_F(CliTest, BadMode) {
  expect_rejected({"validate", p("tiny.toml"), "--mode", "fast"},
                  {"--mode fast: key 'kernel.mode'", "\"optimistic\""});
}

TEST_F(CliTest, UnknownFlag) {
  expect_rejected({"run", p("tiny.toml"), "--thread", "4"},
                  {"unknown option '--thread' (see 'uavwarp run --help')"});
}

TEST_F(CliTest, FlagMissingValue) {
  const Result r = run({"run", p("tiny.toml"), "--threads"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("option '--threads' needs a value"), std::string::npos) << r.err;
}

TEST_F(CliTest, MissingSubcommand) {
  expect_rejected({}, {"missing subcommand"});
  const Result r = run({});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("missing subcommand"), std::string::npos) << r.err;
}

TEST_F(CliTest, UnknownSubcommand) {
  expect_rejected({"walk", p("tiny.toml")}, {"unknown subcommand 'walk'"});
}

TEST_F(CliTest, MissingConfigArgument) {
  expect_rejected({"run"}, {"missing CONFIG"});
}

TEST_F(CliTest, UnknownModel) {
  write("bad.toml", "model = \"pong\"\n");
  expect_rejected({"run", p("bad.toml")}, {"key 'model'", "\"pong\"", "\"phold\""});
}

TEST_F(CliTest, HelpExitsZero) {
  for (auto args : {std::vector<std::string>{"--help"}, {"help"}}) {
    const Result r = run(args);
    EXPECT_EQ(r.code, 0) << args[0];
    for (const char* sub : {"uavwarp run CONFIG", "uavwarp validate", "uavwarp sweep",
                            "uavwarp compare", "uavwarp view", "'uavwarp run --help'"})
      EXPECT_NE(r.out.find(sub), std::string::npos) << sub << "\n" << r.out;
  }
  // Each subcommand's own help: its usage line and every option it takes.
  const std::map<std::string, std::vector<std::string>> own = {
      {"run",
       {"uavwarp run [OPTIONS] CONFIG", "--mode", "--threads", "--lps", "--seed", "--memory-mb",
        "--set", "--out", "--stats-json", "--profile", "--message-log", "--quiet", "exit status"}},
      {"validate", {"uavwarp validate [OPTIONS] CONFIG", "--set", "--mode"}},
      {"sweep", {"uavwarp sweep [OPTIONS] SWEEP.toml", "--jobs", "--out", "--quiet"}},
      {"compare",
       {"uavwarp compare [OPTIONS] CONFIG", "--threads", "--lps", "--reps", "--out", "--set"}},
      {"view", {"uavwarp view [OPTIONS] OUTDIR", "--port", "--profile", "--assets"}}};
  for (const auto& [sub, needles] : own) {
    for (const char* flag : {"--help", "-h"}) {
      const Result r = run({sub, flag});
      EXPECT_EQ(r.code, 0) << sub << " " << flag << ": " << r.err;
      EXPECT_EQ(r.err, "") << sub;
      for (const auto& n : needles)
        EXPECT_NE(r.out.find(n), std::string::npos) << n << "\n" << r.out;
    }
  }
}

// The version comes from project() in CMakeLists.txt, through the generated uavwarp/version.hpp.
TEST_F(CliTest, VersionIsTheProjects) {
  const Result r = run({"--version"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out, std::string("uavwarp ") + uavwarp::kVersion + "\n");
  EXPECT_EQ(std::string(uavwarp::kVersion), std::to_string(uavwarp::kVersionMajor) + "." +
                                                std::to_string(uavwarp::kVersionMinor) + "." +
                                                std::to_string(uavwarp::kVersionPatch));
}

// Runs across processes themselves: tests/mpi (under a real mpirun). Here, copies that an MPI
// launcher's environment says are several processes, where MPI (a singleton) sees one, or a
// subcommand that runs in one process: every copy refuses before it reads or creates anything.
// A build without MPI refuses every subcommand.
TEST_F(CliTest, CopiesStartedByAnMpiLauncherAreRefused) {
  for (const char* env :
       {"OMPI_COMM_WORLD_SIZE=2 OMPI_COMM_WORLD_RANK=1", "PMI_SIZE=3 PMI_RANK=0"}) {
    for (const char* sub : {"run", "validate", "sweep", "compare"}) {
      // A copy that starts MPI here starts it as a singleton: Open MPI's own allocations and
      // threads are not this test's subject under the sanitizers.
      std::string cmd =
          std::string("env ASAN_OPTIONS=detect_leaks=0 TSAN_OPTIONS=report_bugs=0 ") + env + " ";
      append_word(cmd, UAVWARP_BIN);
      const Result r = uwcli::run_command(
          cmd, {sub, p("tiny.toml"), "--out", p("outdir"), "--stats-json", p("stats.json")}, dir_);
      const bool run_cmd = std::string_view(sub) == "run";
      if (uavwarp::kHaveMpi && !run_cmd) {
        EXPECT_EQ(r.code, 2) << env << " " << sub << ": " << r.err;
        EXPECT_NE(r.err.find("under an MPI launcher only 'uavwarp run CONFIG ...' and 'uavwarp "
                             "resume DIR' are available"),
                  std::string::npos)
            << r.err;
      } else {
        EXPECT_EQ(r.code, 3) << env << " " << sub << ": " << r.err;
        EXPECT_NE(r.err.find("uavwarp: error: started as rank"), std::string::npos) << r.err;
        EXPECT_NE(r.err.find(uavwarp::kHaveMpi ? "but MPI sees 1 process" : "by an MPI launcher"),
                  std::string::npos)
            << r.err;
      }
      EXPECT_EQ(r.out, "");
      EXPECT_FALSE(fs::exists(path("outdir")));
      EXPECT_FALSE(fs::exists(path("stats.json")));
    }
  }
  // One rank is a single process like any other.
  std::string cmd = "env OMPI_COMM_WORLD_SIZE=1 OMPI_COMM_WORLD_RANK=0 ";
  append_word(cmd, UAVWARP_BIN);
  EXPECT_EQ(uwcli::run_command(cmd, {"run", p("tiny.toml"), "--quiet"}, dir_).code, 0);
}

// The model author's check from the command line (the check itself: test_check_determinism.cpp).
TEST_F(CliTest, CheckDeterminismRunsBothModesAndWritesNothing) {
  const Result r = run({"run", p("tiny.toml"), "--check-determinism", "--set", "phold.actors=256"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("determinism check: "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("passed: every committed message and the fingerprint"), std::string::npos)
      << r.out;
  expect_rejected({"run", p("tiny.toml"), "--check-determinism"},
                  {"--check-determinism writes no files: drop --out"});
}

// Every subcommand words the common mistakes alike, naming the flag, with exit status 2.
TEST_F(CliTest, EverySubcommandNamesTheBadFlag) {
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{"validate", p("tiny.toml"), "--bogus"},
       "uavwarp: error: unknown option '--bogus' (see 'uavwarp validate --help')"},
      {{"run", p("tiny.toml"), "--out"}, "option '--out' needs a value"},
      {{"run", p("tiny.toml"), "--stats-json", ""}, "option '--stats-json' needs a non-empty path"},
      {{"sweep"}, "uavwarp sweep: error: missing SWEEP.toml (see 'uavwarp sweep --help')"},
      {{"sweep", p("s.toml"), "--jobs", "many"}, "--jobs"},
      {{"sweep", p("s.toml"), "--bogus"}, "unknown option '--bogus' (see 'uavwarp sweep --help')"},
      {{"view"}, "uavwarp view: missing OUTDIR (see 'uavwarp view --help')"},
      {{"view", p("."), "--port", "70000"}, "--port"},
      {{"view", p("."), "a", "b"}, "unexpected argument 'a'"},
  };
  for (const Case& c : cases) {
    const Result r = run(c.args);
    EXPECT_EQ(r.code, 2) << c.args[0] << ": " << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << c.message << "\n" << r.err;
    EXPECT_EQ(r.out, "");
  }
}

TEST_F(CliTest, ValidateListsEffectiveValuesWithDefaults) {
  const Result r = run({"validate", kPhold, "--set", "phold.work=2", "--out", p("outdir")});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  for (const char* line :
       {"model = \"phold\"\n", "end_time = 400.0\n", "actors = 16384\n", "remote = 0.25\n",
        "work = 2\n", "checkpoint_interval = 1  # default\n", "gvt_interval = 1024  # default\n",
        "trace = false  # default\n", "[kernel]\n", "[phold]\n"})
    EXPECT_NE(r.out.find(line), std::string::npos) << line << "\n" << r.out;
  std::istringstream is(r.out);
  const toml::value t = toml::parse(is, "listing");
  EXPECT_EQ(toml::find<std::int64_t>(t, "phold", "actors"), 16384);
  EXPECT_FALSE(fs::exists(path("outdir")));
}

TEST_F(CliTest, TinyRunWritesStats) {
  const Result r = run({"run", p("tiny.toml"), "--out", p("out/nested"), "--stats-json",
                        p("stats.json"), "--quiet"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out, "");
  const std::string json = read_file(path("stats.json"));
  for (const char* key : {"model",
                          "mode",
                          "threads",
                          "lps",
                          "actors",
                          "seed",
                          "end_time",
                          "events_committed",
                          "events_processed",
                          "events_rolled_back",
                          "rollbacks",
                          "primary_rollbacks",
                          "secondary_rollbacks",
                          "anti_messages",
                          "gvt_rounds",
                          "efficiency",
                          "wall_seconds",
                          "committed_events_per_second",
                          "peak_rss_mb",
                          "fingerprint",
                          "per_lp"})
    EXPECT_NE(json.find(std::string("\"") + key + "\":"), std::string::npos) << key << "\n" << json;
  EXPECT_EQ(json_value(json, "model"), "phold");
  EXPECT_EQ(json_value(json, "mode"), "sequential");
  EXPECT_EQ(json_value(json, "actors"), "64");
  EXPECT_EQ(std::stod(json_value(json, "end_time")), 20.0);
  EXPECT_GT(std::stoull(json_value(json, "events_committed")), 64u);
  EXPECT_EQ(json_value(json, "fingerprint").size(), 16u);
  EXPECT_EQ(read_file(path("out/nested/stats.json")), json);
}

// The README's main job writes --stats-json into the --out directory it creates: the order of
// creation must allow that (and the same file is written once).
TEST_F(CliTest, StatsJsonInsideANewOutDirectory) {
  const Result r = run({"run", p("tiny.toml"), "--out", p("fresh/run"), "--stats-json",
                        p("fresh/run/stats.json"), "--quiet"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_FALSE(json_value(read_file(path("fresh/run/stats.json")), "fingerprint").empty());
  const Result r2 = run({"run", p("tiny.toml"), "--out", p("fresh2"), "--stats-json",
                         p("fresh2/kernel.json"), "--quiet"});
  ASSERT_EQ(r2.code, 0) << r2.err;
  EXPECT_EQ(read_file(path("fresh2/kernel.json")), read_file(path("fresh2/stats.json")));
}

TEST_F(CliTest, SummaryOnStdoutUnlessQuiet) {
  const Result r = run({"run", p("tiny.toml"), "--stats-json", p("s.json")});
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string fp = json_value(read_file(path("s.json")), "fingerprint");
  ASSERT_FALSE(fp.empty());
  EXPECT_NE(r.out.find("phold"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("sequential"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("fingerprint " + fp), std::string::npos) << r.out;
}

TEST_F(CliTest, SameRunSameFingerprint) {
  const std::string a = json_value(tiny_stats(), "fingerprint");
  const std::string b = json_value(tiny_stats(), "fingerprint");
  ASSERT_EQ(a.size(), 16u);
  EXPECT_EQ(a, b);
}

TEST_F(CliTest, SeedAndOverridesChangeFingerprint) {
  const std::string base = json_value(tiny_stats(), "fingerprint");
  const std::string seed2 = tiny_stats({"--seed", "2"});
  EXPECT_EQ(json_value(seed2, "seed"), "2");
  EXPECT_NE(json_value(seed2, "fingerprint"), base);
  EXPECT_NE(json_value(tiny_stats({"--set", "phold.remote=0.5"}), "fingerprint"), base);
}

TEST_F(CliTest, FlagsOverrideFile) {
  const std::string base = json_value(tiny_stats(), "fingerprint");
  write("tiny.toml", "model = \"phold\"\n[run]\nend_time = 20\nseed = 9\n[phold]\nactors = 64\n");
  const std::string nine = tiny_stats();
  EXPECT_EQ(json_value(nine, "seed"), "9");
  EXPECT_NE(json_value(nine, "fingerprint"), base);
  const std::string back = tiny_stats({"--seed=1"});
  EXPECT_EQ(json_value(back, "seed"), "1");
  EXPECT_EQ(json_value(back, "fingerprint"), base);
}

// A complete run says so; optimistic runs report each worker's waiting; the UAV model's twin
// (run before the kernel's clock starts) has its own time.
TEST_F(CliTest, StatsJsonHasStatusIdleTimesAndTheTwinsTime) {
  const std::string opt = tiny_stats({"--mode", "optimistic", "--threads", "2", "--lps", "4"});
  EXPECT_EQ(json_value(opt, "status"), "complete");
  const auto idle = opt.find("\"idle_seconds\": [");
  ASSERT_NE(idle, std::string::npos) << opt;
  const std::string list = opt.substr(idle, opt.find(']', idle) - idle);
  EXPECT_EQ(std::count(list.begin(), list.end(), ','), 1) << "one figure per worker: " << list;
  EXPECT_EQ(json_value(opt, "safe_horizon_violations"), "0");
  EXPECT_EQ(std::stod(json_value(opt, "twin_wall_seconds")), 0.0) << "PHOLD has no twin";
  const std::string small = std::string(UAVWARP_SOURCE_DIR) + "/configs/small.toml";
  const Result r =
      run({"run", small, "--quiet", "--stats-json", p("u.json"), "--set", "run.end_time=200"});
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string uav = read_file(path("u.json"));
  EXPECT_GT(std::stod(json_value(uav, "twin_wall_seconds")), 0.0) << uav;
  EXPECT_EQ(json_value(uav, "idle_seconds"), "[]") << "sequential: no workers to wait";
}

// One JSON writer: summary.json embeds stats.json and metrics.json as the kernel and the model
// write them, and every file parses (the config listing, with its quotes, is a JSON string).
TEST_F(CliTest, SummaryEmbedsTheStatsAndMetricsFilesUnchanged) {
  const std::string small = std::string(UAVWARP_SOURCE_DIR) + "/configs/small.toml";
  const Result r = run({"run", small, "--quiet", "--mode", "optimistic", "--threads", "2", "--out",
                        p("u"), "--set", "run.end_time=200"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto parse = [&](const char* name) {
    return nlohmann::json::parse(read_file(path("u") / name));
  };
  const auto summary = parse("summary.json");
  EXPECT_EQ(summary.at("kernel"), parse("stats.json"));
  EXPECT_EQ(summary.at("metrics"), parse("metrics.json"));
  EXPECT_EQ(summary.at("fingerprint"), summary.at("kernel").at("fingerprint"));
  const std::string listing = summary.at("config").get<std::string>();
  EXPECT_NE(listing.find("model = \"uav\""), std::string::npos) << listing;
  EXPECT_NE(listing.find("end_time = 200"), std::string::npos) << listing;
}

// The target-free twin runs beside a sequential main run when a core is free, and before a
// parallel one in that run's own mode and threads: the same MNT, hence the same metrics.json, in
// every mode (and its time is reported either way).
TEST_F(CliTest, TheTwinGivesTheSameMntWhereverItRuns) {
  const std::string small = std::string(UAVWARP_SOURCE_DIR) + "/configs/small.toml";
  std::string first;
  for (const std::vector<std::string>& mode :
       {std::vector<std::string>{"--mode", "sequential"},
        std::vector<std::string>{"--mode", "lockstep", "--threads", "2"},
        std::vector<std::string>{"--mode", "optimistic", "--threads", "2"}}) {
    SCOPED_TRACE(mode[1]);
    const std::string out = p("twin_" + mode[1]);
    std::vector<std::string> args = {"run", small,   "--quiet",         "--out",
                                     out,   "--set", "run.end_time=400"};
    args.insert(args.end(), mode.begin(), mode.end());
    const Result r = run(args);
    ASSERT_EQ(r.code, 0) << r.err;
    const std::string metrics = read_file(fs::path(out) / "metrics.json");
    EXPECT_NE(metrics.find("\"mnt_source\": \"target-free twin\""), std::string::npos) << metrics;
    EXPECT_GT(std::stod(json_value(read_file(fs::path(out) / "stats.json"), "twin_wall_seconds")),
              0.0);
    if (first.empty())
      first = metrics;
    else
      EXPECT_EQ(metrics, first);
  }
}

// kernel.window "auto" is the model's choice: one time slice for the UAV model (every event safe
// but those before the first GVT round), unbounded for PHOLD; a number in the config or --set wins.
TEST_F(CliTest, TheAutomaticWindowIsTheModelsAndAnExplicitOneWins) {
  EXPECT_EQ(std::stod(json_value(tiny_stats({"--mode", "optimistic", "--threads", "2"}), "window")),
            0.0);
  EXPECT_EQ(std::stod(json_value(tiny_stats({"--mode", "optimistic", "--threads", "2", "--set",
                                             "kernel.window=0.5"}),
                                 "window")),
            0.5);
  const std::string small = std::string(UAVWARP_SOURCE_DIR) + "/configs/small.toml";
  for (const char* slice : {"1.0", "0.5"}) {
    SCOPED_TRACE(slice);
    const Result r = run({"run", small, "--quiet", "--mode", "optimistic", "--threads", "2",
                          "--stats-json", p("w.json"), "--set", "run.end_time=300", "--set",
                          std::string("uav.time_slice=") + slice, "--set", "metrics.mnt=100"});
    ASSERT_EQ(r.code, 0) << r.err;
    const std::string uav = read_file(path("w.json"));
    EXPECT_EQ(std::stod(json_value(uav, "window")), std::stod(slice)) << uav;
    const double safe = std::stod(json_value(uav, "events_safe"));
    const double committed = std::stod(json_value(uav, "events_committed"));
    EXPECT_GT(safe, 0.5 * committed) << uav;
    EXPECT_EQ(json_value(uav, "rollbacks"), "0") << uav;
  }
  const Result v = run({"validate", small});
  ASSERT_EQ(v.code, 0) << v.err;
  EXPECT_NE(v.out.find("window = \"auto\"  # default"), std::string::npos) << v.out;
}

}  // namespace
