// Config: typed reads, ranges, overrides, unknown keys and the effective-value listing.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>
#include <string>
#include <toml.hpp>
#include <vector>

#include <unistd.h>

#include "uavwarp/config.hpp"

namespace {

using uavwarp::Config;
using uavwarp::ConfigError;

constexpr double kInf = std::numeric_limits<double>::infinity();

Config parse(const std::string& text) {
  return Config::parse(text, "test.toml");
}

// The ConfigError message `f` throws; fails the test if it throws nothing.
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected a ConfigError";
  return {};
}

toml::value reparse(const std::string& listing) {
  std::istringstream is(listing);
  return toml::parse(is, "listing");
}

TEST(ConfigTest, MissingKeysReturnDefaultsAndListThemAsDefaults) {
  Config c = parse("");
  EXPECT_EQ(c.get_int("phold.actors", 64, 1, 1000), 64);
  EXPECT_EQ(c.get_double("phold.remote", 0.25, 0, 1), 0.25);
  EXPECT_TRUE(c.get_bool("phold.trace", true));
  EXPECT_EQ(c.get_string("model", "phold"), "phold");
  const std::string l = c.listing();
  EXPECT_NE(l.find("actors = 64  # default\n"), std::string::npos) << l;
  EXPECT_NE(l.find("remote = 0.25  # default\n"), std::string::npos) << l;
  EXPECT_NE(l.find("trace = true  # default\n"), std::string::npos) << l;
  EXPECT_NE(l.find("model = \"phold\"  # default\n"), std::string::npos) << l;
  EXPECT_NO_THROW(c.check_unknown());
}

TEST(ConfigTest, FileValuesAreReadAndNotMarkedDefault) {
  Config c = parse("model = \"phold\"\n[phold]\nactors = 128\nremote = 0.5\ntrace = false\n");
  EXPECT_EQ(c.get_string("model", "x"), "phold");
  EXPECT_EQ(c.get_int("phold.actors", 64, 1, 1000), 128);
  EXPECT_EQ(c.get_double("phold.remote", 0.25, 0, 1), 0.5);
  EXPECT_FALSE(c.get_bool("phold.trace", true));
  EXPECT_TRUE(c.has("phold.actors"));
  EXPECT_FALSE(c.has("phold.mean"));
  const std::string l = c.listing();
  EXPECT_NE(l.find("actors = 128\n"), std::string::npos) << l;
  EXPECT_EQ(l.find("# default"), std::string::npos) << l;
  EXPECT_EQ(c.path(), "test.toml");
}

TEST(ConfigTest, WrongTypesNameFileLineAndKey) {
  Config c = parse("[phold]\nactors = \"many\"\nremote = \"half\"\ntrace = 1\nname = 3\n");
  EXPECT_EQ(error_of([&] { c.get_int("phold.actors", 1, 1, 10); }),
            "test.toml:2: key 'phold.actors': expected an integer, got a string \"many\"");
  EXPECT_EQ(error_of([&] { c.get_double("phold.remote", 0, 0, 1); }),
            "test.toml:3: key 'phold.remote': expected a number, got a string \"half\"");
  EXPECT_EQ(error_of([&] { c.get_bool("phold.trace", false); }),
            "test.toml:4: key 'phold.trace': expected a boolean (true or false), got an integer 1");
  EXPECT_EQ(error_of([&] { c.get_string("phold.name", ""); }),
            "test.toml:5: key 'phold.name': expected a string, got an integer 3");
}

TEST(ConfigTest, OutOfRangeNamesFileLineKeyAndRange) {
  Config c = parse("[phold]\nremote = 1.5\nactors = 0\nmean = -1\nend = 0\n");
  EXPECT_EQ(error_of([&] { c.get_double("phold.remote", 0, 0, 1); }),
            "test.toml:2: key 'phold.remote': expected a number in [0, 1], got 1.5");
  EXPECT_EQ(error_of([&] { c.get_int("phold.actors", 1, 1, 64); }),
            "test.toml:3: key 'phold.actors': expected an integer in [1, 64], got 0");
  EXPECT_EQ(error_of([&] { c.get_double("phold.mean", 1, 0, kInf); }),
            "test.toml:4: key 'phold.mean': expected a number >= 0, got -1");
  EXPECT_EQ(
      error_of([&] { c.get_int("phold.end", 1, 1, std::numeric_limits<std::int64_t>::max()); }),
      "test.toml:5: key 'phold.end': expected an integer >= 1, got 0");
}

TEST(ConfigTest, NanIsOutOfEveryRange) {
  Config c = parse("[a]\nx = nan\n");
  EXPECT_NE(error_of([&] { c.get_double("a.x", 0, -kInf, kInf); }).find("got nan"),
            std::string::npos);
}

TEST(ConfigTest, IntegersAreAcceptedAsNumbersButNotTheReverse) {
  Config c = parse("[phold]\nremote = 1\nactors = 3.0\n");
  EXPECT_EQ(c.get_double("phold.remote", 0.25, 0, 1), 1.0);
  EXPECT_NE(c.listing().find("remote = 1.0\n"), std::string::npos) << c.listing();
  EXPECT_EQ(error_of([&] { c.get_int("phold.actors", 1, 1, 10); }),
            "test.toml:3: key 'phold.actors': expected an integer, got a floating-point number 3");
}

TEST(ConfigTest, ArraysCheckLengthElementTypeAndRange) {
  Config c = parse(
      "[sensor]\ncells = [3, 3]\nthree = [1, 2, 3]\nbad = [1, 0]\nmixed = [1, \"x\"]\n"
      "weights = [1, 0.5]\nscalar = 4\nlong = [\n  1,\n  2,\n  -7,\n]\n");
  EXPECT_EQ(c.get_int_array("sensor.cells", {1, 1}, 2, 1, 100), (std::vector<std::int64_t>{3, 3}));
  EXPECT_EQ(c.get_int_array("sensor.three", {}, 0, 0, 10), (std::vector<std::int64_t>{1, 2, 3}));
  EXPECT_EQ(c.get_double_array("sensor.weights", {}, 2, 0, 1), (std::vector<double>{1.0, 0.5}));
  EXPECT_EQ(error_of([&] { c.get_int_array("sensor.three", {}, 2, 0, 10); }),
            "test.toml:3: key 'sensor.three': expected an array of 2 integers, got 3 elements");
  EXPECT_EQ(error_of([&] { c.get_int_array("sensor.bad", {}, 2, 1, 100); }),
            "test.toml:4: key 'sensor.bad[1]': expected an integer in [1, 100], got 0");
  EXPECT_EQ(error_of([&] { c.get_int_array("sensor.mixed", {}, 0, 0, 10); }),
            "test.toml:5: key 'sensor.mixed[1]': expected an integer, got a string \"x\"");
  EXPECT_EQ(error_of([&] { c.get_double_array("sensor.scalar", {}, 0, 0, 10); }),
            "test.toml:7: key 'sensor.scalar': expected an array of numbers, got an integer 4");
  // An element on its own line is reported at that line.
  EXPECT_EQ(error_of([&] { c.get_int_array("sensor.long", {}, 0, 0, 10); }),
            "test.toml:11: key 'sensor.long[2]': expected an integer in [0, 10], got -7");
}

TEST(ConfigTest, MissingArrayGivesDefault) {
  Config c = parse("");
  EXPECT_EQ(c.get_int_array("sensor.cells", {4, 5}, 2, 1, 100), (std::vector<std::int64_t>{4, 5}));
  EXPECT_EQ(c.get_double_array("sensor.w", {0.5}, 0, 0, 1), (std::vector<double>{0.5}));
  EXPECT_NE(c.listing().find("cells = [4, 5]  # default\n"), std::string::npos) << c.listing();
}

TEST(ConfigTest, AllowedStringsAreEnforcedAndListed) {
  Config c = parse("[uav]\nstrategy = \"team\"\nother = \"solo\"\n");
  EXPECT_EQ(c.get_string("uav.strategy", "greedy", {"greedy", "team"}), "team");
  EXPECT_EQ(error_of([&] {
              c.get_string("uav.other", "greedy", {"greedy", "team"});
            }),
            "test.toml:3: key 'uav.other': expected one of \"greedy\", \"team\", got \"solo\"");
}

TEST(ConfigTest, RequiredStringMustBePresent) {
  Config empty = parse("");
  EXPECT_EQ(error_of([&] { empty.require_string("model", {"phold"}); }),
            "test.toml: missing key 'model' (one of \"phold\")");
  Config c = parse("model = \"phold\"\n");
  EXPECT_EQ(c.require_string("model", {"phold"}), "phold");
  EXPECT_EQ(c.listing(), "model = \"phold\"\n");
}

TEST(ConfigTest, OverridesReplaceFileValues) {
  Config c = parse("[phold]\nremote = 0.25\n");
  c.set("phold.remote=0.5");
  c.set("uav.strategy=team");
  c.set("uav.name=\"quoted # not a comment\"");
  c.set("sensor.cells=[3,3]");
  c.set("phold.trace = true");
  c.set("model=phold");
  EXPECT_EQ(c.get_double("phold.remote", 0.1, 0, 1), 0.5);
  EXPECT_EQ(c.get_string("uav.strategy", "greedy"), "team");
  EXPECT_EQ(c.get_string("uav.name", ""), "quoted # not a comment");
  EXPECT_EQ(c.get_int_array("sensor.cells", {}, 2, 1, 9), (std::vector<std::int64_t>{3, 3}));
  EXPECT_TRUE(c.get_bool("phold.trace", false));
  EXPECT_EQ(c.get_string("model", ""), "phold");
  EXPECT_NO_THROW(c.check_unknown());
}

TEST(ConfigTest, LaterOverrideWins) {
  Config c = parse("");
  c.set("run.seed=3", "--seed");
  c.set("run.seed=4");
  EXPECT_EQ(c.get_int("run.seed", 1, 0, 100), 4);
}

TEST(ConfigTest, OverrideErrorsNameTheOrigin) {
  Config c = parse("");
  c.set("phold.remote=2");
  c.set("kernel.threads=abc", "--threads");
  EXPECT_EQ(error_of([&] { c.get_double("phold.remote", 0, 0, 1); }),
            "--set phold.remote=2: key 'phold.remote': expected a number in [0, 1], got 2");
  EXPECT_EQ(error_of([&] { c.get_int("kernel.threads", 1, 0, 1024); }),
            "--threads abc: key 'kernel.threads': expected an integer, got a string \"abc\"");
}

TEST(ConfigTest, MalformedAssignmentsAreRejected) {
  Config c = parse("");
  EXPECT_EQ(error_of([&] { c.set("phold.remote"); }),
            "--set phold.remote: expected key=value (e.g. phold.remote=0.5)");
  EXPECT_EQ(error_of([&] { c.set("=3"); }),
            "--set =3: malformed key '' (expected 'key', 'section.key' or "
            "'section.subsection.key')");
  EXPECT_EQ(error_of([&] { c.set("a.b.c.d=1"); }),
            "--set a.b.c.d=1: malformed key 'a.b.c.d' (expected 'key', 'section.key' or "
            "'section.subsection.key')");
  EXPECT_NE(error_of([&] { c.set("a..b=1"); }).find("malformed key 'a..b'"), std::string::npos);
  EXPECT_NE(error_of([&] { c.set("phold={actors=3}"); }).find("cannot be a table"),
            std::string::npos);
}

TEST(ConfigTest, UnknownFileKeyNamesFileLineAndKey) {
  Config c = parse("[phold]\nactors = 4\nactorz = 3\n");
  c.get_int("phold.actors", 1, 1, 10);
  EXPECT_EQ(error_of([&] { c.check_unknown(); }),
            "test.toml:3: unknown key 'phold.actorz' (did you mean 'phold.actors'?)");
}

TEST(ConfigTest, UnknownKeysAreListedInFileOrderThenOverrides) {
  Config c = parse("zzz = 1\n[phold]\nqqq = 2\n[aaa]\nx = 3\n");
  c.set("phold.actorz=3");
  const std::string m = error_of([&] { c.check_unknown(); });
  EXPECT_EQ(m,
            "test.toml:1: unknown key 'zzz'\n"
            "test.toml:3: unknown key 'phold.qqq'\n"
            "test.toml:5: unknown key 'aaa.x'\n"
            "--set phold.actorz=3: unknown key 'phold.actorz'");
}

TEST(ConfigTest, UnknownOverrideKeyNamesSet) {
  Config c = parse("");
  c.set("phold.actorz=3");
  EXPECT_EQ(error_of([&] { c.check_unknown(); }),
            "--set phold.actorz=3: unknown key 'phold.actorz'");
}

TEST(ConfigTest, SectionThatIsNotATableIsAnError) {
  Config c = parse("model = \"phold\"\nphold = 3\n");
  EXPECT_EQ(error_of([&] { c.get_int("phold.actors", 1, 1, 10); }),
            "test.toml:2: key 'phold': expected a [phold] section (a table), got an integer 3");
}

TEST(ConfigTest, TablesDeeperThanASubsectionAreRejected) {
  EXPECT_EQ(error_of([] { parse("[a]\nx = 1\n[a.b.c]\ny = 2\n"); }),
            "test.toml:3: key 'a.b.c': nested tables are not supported (at most "
            "[section.subsection])");
}

TEST(ConfigTest, SubsectionsAreReadListedAndChecked) {
  Config c = parse("[a]\nx = 1\n[a.b]\ny = 2\n");
  EXPECT_EQ(c.get_int("a.x", 0, 0, 10), 1);
  EXPECT_EQ(c.get_int("a.b.y", 0, 0, 10), 2);
  EXPECT_EQ(c.get_int("a.b.z", 5, 0, 10), 5);
  EXPECT_EQ(c.listing(), "[a]\nx = 1\n\n[a.b]\ny = 2\nz = 5  # default\n");
  c.set("a.b.w=3");
  EXPECT_EQ(error_of([&] { c.check_unknown(); }),
            "--set a.b.w=3: unknown key 'a.b.w' (did you mean 'a.b.y'?)");
  // A subsection whose name is taken by a plain value: as for a section.
  Config d = parse("[a]\nb = 3\n");
  EXPECT_EQ(error_of([&] { d.get_int("a.b.y", 1, 1, 10); }),
            "test.toml:2: key 'a.b': expected a [a.b] section (a table), got an integer 3");
}

TEST(ConfigTest, SyntaxErrorNamesOriginAndLine) {
  const std::string m = error_of([] { parse("a = 1\n\nb = = 2\n"); });
  EXPECT_EQ(m.rfind("test.toml:3: TOML syntax error", 0), 0u) << m;
  const std::string dup = error_of([] { parse("a = 1\na = 2\n"); });
  EXPECT_EQ(dup.rfind("test.toml:2: TOML syntax error", 0), 0u) << dup;
}

TEST(ConfigTest, LoadNamesMissingFile) {
  const std::string m = error_of([] { Config::load("/nonexistent/dir/x.toml"); });
  EXPECT_EQ(m, "/nonexistent/dir/x.toml: cannot open: No such file or directory");
}

TEST(ConfigTest, LoadReadsFileAndNamesItInErrors) {
  const auto path = std::filesystem::temp_directory_path() /
                    ("uavwarp-config-test-" + std::to_string(::getpid()) + ".toml");
  std::ofstream(path) << "[phold]\nactors = 2\nremote = 7\n";
  Config c = Config::load(path.string());
  EXPECT_EQ(c.get_int("phold.actors", 1, 1, 10), 2);
  EXPECT_EQ(error_of([&] { c.get_double("phold.remote", 0, 0, 1); }),
            path.string() + ":3: key 'phold.remote': expected a number in [0, 1], got 7");
  std::ofstream(path) << "[phold\n";
  const std::string m = error_of([&] { Config::load(path.string()); });
  EXPECT_EQ(m.rfind(path.string() + ":1: TOML syntax error", 0), 0u) << m;
  std::filesystem::remove(path);
}

TEST(ConfigTest, ListingReparsesToTheEffectiveValues) {
  Config c =
      parse("[phold]\nremote = 0.1\nname = \"a \\\"q\\\" \\\\ b\"\n[sensor]\ncells = [3, 4]\n");
  const double third = c.get_double("phold.third", 1.0 / 3.0, 0, 1);
  const double remote = c.get_double("phold.remote", 0.25, 0, 1);
  const std::string name = c.get_string("phold.name", "");
  const auto cells = c.get_int_array("sensor.cells", {}, 2, 0, 10);
  const auto weights = c.get_double_array("sensor.weights", {2.0, 1e-300}, 2, 0, kInf);
  const bool flag = c.get_bool("sensor.flag", false);
  const double big = c.get_double("sensor.big", 1e300, 0, kInf);
  const std::int64_t neg = c.get_int("sensor.neg", -5, -10, 10);
  // Read after the sections, yet TOML needs it before the first header.
  const std::string model = c.get_string("model", "phold");

  const std::string l = c.listing();
  EXPECT_EQ(l.rfind("model = \"phold\"  # default\n\n[phold]\n", 0), 0u) << l;
  EXPECT_LT(l.find("[phold]"), l.find("[sensor]")) << l;
  const toml::value t = reparse(l);
  EXPECT_EQ(toml::find<std::string>(t, "model"), model);
  EXPECT_EQ(toml::find<double>(t, "phold", "third"), third);
  EXPECT_EQ(toml::find<double>(t, "phold", "remote"), remote);
  EXPECT_EQ(toml::find<std::string>(t, "phold", "name"), name);
  EXPECT_EQ(toml::find<std::vector<std::int64_t>>(t, "sensor", "cells"), cells);
  EXPECT_EQ(toml::find<std::vector<double>>(t, "sensor", "weights"), weights);
  EXPECT_EQ(toml::find<bool>(t, "sensor", "flag"), flag);
  EXPECT_EQ(toml::find<double>(t, "sensor", "big"), big);
  EXPECT_EQ(toml::find<std::int64_t>(t, "sensor", "neg"), neg);
  // Doubles stay doubles even when integral.
  EXPECT_TRUE(toml::find(t, "sensor", "weights").as_array()[0].is_floating());
}

TEST(ConfigTest, ListingOfEmptyConfigIsEmpty) {
  EXPECT_EQ(parse("").listing(), "");
}

TEST(ConfigTest, RunOptionsDefaults) {
  Config c = parse("");
  const uavwarp::RunOptions o = uavwarp::read_run_options(c);
  EXPECT_EQ(o.end_time, 100.0);
  EXPECT_EQ(o.seed, 1u);
  EXPECT_EQ(o.mode, uavwarp::Mode::sequential);
  EXPECT_EQ(o.threads, 1u);
  EXPECT_EQ(o.lps, 0u);
  EXPECT_EQ(o.partition, uavwarp::Partitioning::block);
  EXPECT_EQ(o.checkpoint_interval, 1u);
  EXPECT_EQ(o.window, uavwarp::RunOptions::kAutoWindow);
  EXPECT_EQ(o.memory_mb, 0.0);
  EXPECT_EQ(o.gvt_interval, 1024u);
  EXPECT_TRUE(o.balance);
  EXPECT_EQ(o.rank_balance_every, 0.0);
  const std::string l = c.listing();
  for (const char* line :
       {"end_time = 100.0  # default", "seed = 1  # default", "mode = \"sequential\"  # default",
        "threads = 1  # default", "lps = 0  # default", "partition = \"block\"  # default",
        "checkpoint_interval = 1  # default", "window = \"auto\"  # default",
        "memory_mb = 0.0  # default", "gvt_interval = 1024  # default", "balance = true  # default",
        "rank_balance_every = 0.0  # default"})
    EXPECT_NE(l.find(line), std::string::npos) << line << "\n" << l;
  EXPECT_NE(l.find("[run]\nend_time"), std::string::npos) << l;
  EXPECT_NE(l.find("[kernel]\nmode"), std::string::npos) << l;
  EXPECT_NO_THROW(c.check_unknown());
}

TEST(ConfigTest, RunOptionsReadsEveryKey) {
  Config c = parse(
      "[run]\nend_time = 20\nseed = 7\nrealtime = 12.5\n"
      "[kernel]\nmode = \"optimistic\"\nthreads = 4\nlps = 16\npartition = \"round-robin\"\n"
      "checkpoint_interval = 0\nwindow = 2.5\nadaptive_window = false\nmemory_mb = 512\n"
      "gvt_interval = 100\nbalance = false\nsafe_horizon = false\nwatchdog_seconds = 5\n"
      "mpi_progress = \"thread\"\nrank_balance_every = 12.5\n"
      "[kernel.tuning]\nburst = 3\nbatch = 7\nflush_every = 99\nhint_every = 64\nprobe_every = 8\n"
      "ring_slots = 16\nspin = 10\nbarrier_spin = 20\nlead_decrease = 0.75\n"
      "lead_increase = 0.5\nlead_min = 0.5\nlead_max = 8\nbalance_rounds = 32\n"
      "balance_threshold = 0.2\nrank_balance_gain = 0.05\nrank_forced_moves = 2\n"
      "[checkpoint]\nevery = 250\n");
  const uavwarp::RunOptions o = uavwarp::read_run_options(c);
  const uavwarp::Tuning& t = o.tuning;
  EXPECT_EQ(t.burst, 3u);
  EXPECT_EQ(t.batch, 7u);
  EXPECT_EQ(t.flush_every, 99u);
  EXPECT_EQ(t.hint_every, 64u);
  EXPECT_EQ(t.probe_every, 8u);
  EXPECT_EQ(t.ring_slots, 16u);
  EXPECT_EQ(t.spin, 10u);
  EXPECT_EQ(t.barrier_spin, 20u);
  EXPECT_EQ(t.lead_decrease, 0.75);
  EXPECT_EQ(t.lead_increase, 0.5);
  EXPECT_EQ(t.lead_min, 0.5);
  EXPECT_EQ(t.lead_max, 8.0);
  EXPECT_EQ(t.balance_rounds, 32u);
  EXPECT_EQ(t.balance_threshold, 0.2);
  EXPECT_EQ(t.rank_balance_gain, 0.05);
  EXPECT_EQ(t.rank_forced_moves, 2u);
  EXPECT_EQ(o.rank_balance_every, 12.5);
  EXPECT_EQ(o.end_time, 20.0);
  EXPECT_EQ(o.seed, 7u);
  EXPECT_EQ(o.realtime, 12.5);
  EXPECT_EQ(o.mode, uavwarp::Mode::optimistic);
  EXPECT_EQ(o.threads, 4u);
  EXPECT_EQ(o.lps, 16u);
  EXPECT_EQ(o.partition, uavwarp::Partitioning::round_robin);
  EXPECT_EQ(o.mpi_progress, uavwarp::MpiProgress::thread);
  EXPECT_EQ(o.checkpoint_interval, 0u);
  EXPECT_EQ(o.window, 2.5);
  EXPECT_FALSE(o.adaptive_window);
  EXPECT_EQ(o.memory_mb, 512.0);
  EXPECT_EQ(o.gvt_interval, 100u);
  EXPECT_FALSE(o.balance);
  EXPECT_FALSE(o.safe_horizon);
  EXPECT_EQ(o.watchdog_seconds, 5.0);
  EXPECT_EQ(o.checkpoint_every, 250.0);
  EXPECT_NO_THROW(c.check_unknown());
  EXPECT_EQ(c.listing().find("# default"), std::string::npos) << c.listing();
}

TEST(ConfigTest, TuningKeysAreValidated) {
  const auto error = [](const std::string& text) {
    return error_of([&] {
      Config c = parse(text);
      uavwarp::read_run_options(c);
    });
  };
  EXPECT_EQ(error("[kernel.tuning]\nring_slots = 1000\n"),
            "test.toml:2: key 'kernel.tuning.ring_slots': expected a power of two, got 1000");
  EXPECT_EQ(error("[kernel.tuning]\nhint_every = 0\n"),
            "test.toml:2: key 'kernel.tuning.hint_every': expected an integer in [1, 1048576], got "
            "0");
  EXPECT_EQ(error("[kernel]\nmode = \"optimistic\"\n[kernel.tuning]\nlead_decrease = 2\n"),
            "test.toml:4: key 'kernel.tuning.lead_decrease': expected a number in (0, 1], got 2");
  Config c = parse("[kernel.tuning]\nburts = 4\n");
  uavwarp::read_run_options(c);
  EXPECT_EQ(error_of([&] { c.check_unknown(); }),
            "test.toml:2: unknown key 'kernel.tuning.burts' (did you mean 'kernel.tuning.burst'?)");
  // The default listing names every tuning key, marked as defaults.
  Config d = parse("");
  uavwarp::read_run_options(d);
  EXPECT_NE(d.listing().find("[kernel.tuning]\nburst = 8  # default\n"), std::string::npos)
      << d.listing();
}

TEST(ConfigTest, RunOptionsModesAndPartitions) {
  for (auto [word, mode] : {std::pair{"sequential", uavwarp::Mode::sequential},
                            std::pair{"lockstep", uavwarp::Mode::lockstep}}) {
    Config c = parse("");
    c.set(std::string("kernel.mode=") + word, "--mode");
    EXPECT_EQ(uavwarp::read_run_options(c).mode, mode) << word;
  }
  Config c = parse("[kernel]\npartition = \"model\"\n");
  EXPECT_EQ(uavwarp::read_run_options(c).partition, uavwarp::Partitioning::model);
}

TEST(ConfigTest, RunOptionsRejectsBadValues) {
  const auto msg = [](const std::string& text) {
    return error_of([&] {
      Config c = parse(text);
      uavwarp::read_run_options(c);
    });
  };
  EXPECT_EQ(msg("[run]\nend_time = 0\n"),
            "test.toml:2: key 'run.end_time': expected a number in (0, 1e+300], got 0");
  EXPECT_EQ(msg("[run]\nrealtime = -2\n"),
            "test.toml:2: key 'run.realtime': expected a number in [0, 1e+12], got -2");
  EXPECT_EQ(msg("[run]\nrealtime = \"fast\"\n"),
            "test.toml:2: key 'run.realtime': expected a number, got a string \"fast\"");
  EXPECT_EQ(msg("[run]\nseed = -1\n"),
            "test.toml:2: key 'run.seed': expected an integer >= 0, got -1");
  EXPECT_EQ(msg("[kernel]\nmode = \"fast\"\n"),
            "test.toml:2: key 'kernel.mode': expected one of \"sequential\", \"lockstep\", "
            "\"optimistic\", got \"fast\"");
  EXPECT_EQ(msg("[kernel]\nthreads = 1025\n"),
            "test.toml:2: key 'kernel.threads': expected an integer in [0, 1024], got 1025");
  EXPECT_EQ(msg("[kernel]\nlps = 16777217\n"),
            "test.toml:2: key 'kernel.lps': expected an integer in [0, 16777216], got 16777217");
  EXPECT_NE(msg("[kernel]\npartition = \"random\"\n").find("\"round-robin\""), std::string::npos);
  EXPECT_EQ(msg("[kernel]\nmpi_progress = \"threads\"\n"),
            "test.toml:2: key 'kernel.mpi_progress': expected one of \"worker\", \"thread\", got "
            "\"threads\"");
  EXPECT_NE(msg("[kernel]\ncheckpoint_interval = -1\n").find("[0, 1048576]"), std::string::npos);
  EXPECT_NE(msg("[kernel]\nwindow = -0.5\n").find("'kernel.window'"), std::string::npos);
  // The window is a number or "auto", nothing else.
  const std::string bad_word = msg("[kernel]\nwindow = \"fast\"\n");
  EXPECT_NE(bad_word.find("'kernel.window'"), std::string::npos) << bad_word;
  EXPECT_NE(bad_word.find("\"auto\" or a number"), std::string::npos) << bad_word;
  EXPECT_NE(bad_word.find(":2:"), std::string::npos) << bad_word;
  EXPECT_NE(msg("[kernel]\nmemory_mb = -1\n").find("'kernel.memory_mb'"), std::string::npos);
  EXPECT_NE(msg("[kernel]\ngvt_interval = 0\n").find("[1, 1073741824]"), std::string::npos);
}

}  // namespace
