// `uavwarp compare` end to end: the rows and fingerprints of compare.csv, the figure, lock-step
// skipped at lookahead 0, and that rejected flags or configurations create nothing.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include "cli_support.hpp"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace {

namespace fs = std::filesystem;
using uwcli::append_word;
using uwcli::read_file;
using uwcli::Result;

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream in(s);
  while (std::getline(in, cur, sep)) out.push_back(cur);
  return out;
}

const std::string kHeader =
    "mode,threads,lps,rep,wall_seconds,events_committed,efficiency,rollbacks,peak_rss_mb,"
    "fingerprint";

// compare.csv's data rows as column -> value.
std::vector<std::map<std::string, std::string>> csv_rows(const std::string& text) {
  const std::vector<std::string> lines = split(text, '\n');
  std::vector<std::map<std::string, std::string>> rows;
  if (lines.empty()) return rows;
  const std::vector<std::string> header = split(lines[0], ',');
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const std::vector<std::string> cells = split(lines[i], ',');
    EXPECT_EQ(cells.size(), header.size()) << lines[i];
    std::map<std::string, std::string> row;
    for (std::size_t c = 0; c < header.size() && c < cells.size(); ++c) row[header[c]] = cells[c];
    rows.push_back(std::move(row));
  }
  return rows;
}

bool have_matplotlib() {
  return std::system("/usr/bin/python3 -c 'import matplotlib' >/dev/null 2>&1") == 0;
}

class CompareTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string tmpl = (fs::temp_directory_path() / "uavwarp-compare-test-XXXXXX").string();
    ASSERT_NE(::mkdtemp(tmpl.data()), nullptr);
    dir_ = tmpl;
    fs::create_directory(dir_ / "tmp");
    std::ofstream(dir_ / "tiny.toml")
        << "model = \"phold\"\n[run]\nend_time = 20\n[phold]\nactors = 64\n";
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string p(const std::string& name) const { return (dir_ / name).string(); }

  // Runs `uavwarp compare ARGS` with TMPDIR inside the test directory, so that what the command
  // leaves in its temporary directory shows.
  Result compare(const std::vector<std::string>& args, const std::string& env = "") const {
    std::string cmd = "env";
    append_word(cmd, "TMPDIR=" + p("tmp"));
    if (!env.empty()) append_word(cmd, env);
    append_word(cmd, UAVWARP_BIN);
    append_word(cmd, "compare");
    return uwcli::run_command(cmd, args, dir_);
  }

  bool tmp_empty() const { return fs::is_empty(dir_ / "tmp"); }

  // Exit 2, one "uavwarp compare: error:" message naming `needle`, nothing created.
  void expect_rejected(std::vector<std::string> args, const std::string& needle) {
    // --out first: a flag under test that lacks its value must be the last argument.
    args.insert(args.begin(), {"--out", p("out")});
    const Result r = compare(args);
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_EQ(r.err.rfind("uavwarp compare: error: ", 0), 0u) << r.err;
    EXPECT_NE(r.err.find(needle), std::string::npos) << needle << "\n" << r.err;
    EXPECT_EQ(r.out, "");
    EXPECT_FALSE(fs::exists(p("out")));
    EXPECT_TRUE(tmp_empty());
  }

  fs::path dir_;
};

const std::string kSmall = std::string(UAVWARP_SOURCE_DIR) + "/configs/small.toml";

TEST_F(CompareTest, SmallUavEveryModeSameFingerprint) {
  const Result r = compare({kSmall, "--reps", "2", "--lps", "2,4", "--threads", "2", "--out",
                            p("out"), "--set", "run.end_time=300"});
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string csv = read_file(p("out/compare.csv"));
  EXPECT_EQ(csv.substr(0, csv.find('\n')), kHeader);
  const auto rows = csv_rows(csv);
  ASSERT_EQ(rows.size(), 10u) << csv;  // sequential x 2, (lock-step, optimistic) x 2 K x 2 reps
  std::map<std::pair<std::string, std::string>, std::set<std::string>> reps;
  std::set<std::string> fingerprints;
  for (const auto& row : rows) {
    reps[{row.at("mode"), row.at("lps")}].insert(row.at("rep"));
    fingerprints.insert(row.at("fingerprint"));
    EXPECT_NE(row.at("events_committed"), "0");
    if (row.at("mode") != "sequential") {
      EXPECT_EQ(row.at("threads"), "2");
    }
  }
  const std::set<std::string> both = {"1", "2"};
  EXPECT_EQ(reps.size(), 5u);
  EXPECT_EQ((reps[{"sequential", "1"}]), both);
  for (const char* mode : {"lockstep", "optimistic"})
    for (const char* k : {"2", "4"}) EXPECT_EQ((reps[{mode, k}]), both) << mode << " K=" << k;
  ASSERT_EQ(fingerprints.size(), 1u) << csv;
  EXPECT_EQ(fingerprints.begin()->size(), 16u);
  EXPECT_NE(r.out.find("fingerprint " + *fingerprints.begin() + " in all 10 runs"),
            std::string::npos)
      << r.out;
  for (const char* word : {"x_seq", "efficiency", "rollbacks", "RSS_MB", "lockstep", "optimistic"})
    EXPECT_NE(r.out.find(word), std::string::npos) << word << "\n" << r.out;
  EXPECT_NE(r.err.find("10/10 runs"), std::string::npos) << r.err;
  if (have_matplotlib()) {
    const std::string png = read_file(p("out/compare.png"));
    EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  }
  EXPECT_TRUE(tmp_empty());
}

TEST_F(CompareTest, ZeroLookaheadSkipsLockstep) {
  const Result r = compare({p("tiny.toml"), "--reps", "2", "--lps", "2,4", "--out", p("out"),
                            "--set", "phold.lookahead=0"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("skipped: the model's lookahead is 0"), std::string::npos) << r.out;
  const auto rows = csv_rows(read_file(p("out/compare.csv")));
  ASSERT_EQ(rows.size(), 6u);  // sequential x 2, optimistic x 2 K x 2 reps
  std::map<std::string, int> modes;
  std::set<std::string> fingerprints;
  for (const auto& row : rows) ++modes[row.at("mode")], fingerprints.insert(row.at("fingerprint"));
  EXPECT_EQ(modes["sequential"], 2);
  EXPECT_EQ(modes["optimistic"], 4);
  EXPECT_EQ(modes.count("lockstep"), 0u);
  EXPECT_EQ(fingerprints.size(), 1u);
  EXPECT_TRUE(tmp_empty());
}

TEST_F(CompareTest, BadFlagsCreateNothing) {
  expect_rejected({p("tiny.toml"), "--bogus", "1"}, "unknown option '--bogus'");
  expect_rejected({p("tiny.toml"), "--reps", "0"}, "'--reps': expected an integer >= 1, got '0'");
  expect_rejected({p("tiny.toml"), "--reps", "x"}, "'--reps': expected an integer >= 1, got 'x'");
  expect_rejected({p("tiny.toml"), "--lps", ""}, "'--lps': expected a comma-separated list");
  expect_rejected({p("tiny.toml"), "--lps", "2,,4"}, "'--lps': expected an integer >= 0, got ''");
  expect_rejected({p("tiny.toml"), "--threads", "two"}, "'--threads': expected an integer");
  expect_rejected({p("tiny.toml"), "--reps"}, "option '--reps' needs a value");
  expect_rejected({p("tiny.toml"), "--set"}, "option '--set' needs a value");
  expect_rejected({}, "missing CONFIG");
}

TEST_F(CompareTest, BadConfigCreatesNothing) {
  expect_rejected({p("tiny.toml"), "--set", "phold.actorz=3"},
                  "--set phold.actorz=3: unknown key 'phold.actorz'");
  std::ofstream(p("bad.toml")) << "model = \"phold\"\n[phold]\nactors = 64\nactorz = 3\n";
  expect_rejected({p("bad.toml")}, p("bad.toml") + ":4: unknown key 'phold.actorz'");
  expect_rejected({p("nope.toml")}, p("nope.toml") + ": cannot open");
}

TEST_F(CompareTest, FailedPlotIsAWarning) {
  const Result r = compare({p("tiny.toml"), "--reps", "1", "--lps", "2", "--out", p("out")},
                           "UAVWARP_PYTHON=/bin/false");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("uavwarp compare: warning: " + p("out/compare.png") + " not written"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(csv_rows(read_file(p("out/compare.csv"))).size(), 3u);  // one per mode
  EXPECT_FALSE(fs::exists(p("out/compare.png")));
}

TEST_F(CompareTest, Help) {
  const Result r = compare({"--help"});
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("Usage: uavwarp compare [OPTIONS] CONFIG"), std::string::npos) << r.out;
  for (const char* flag : {"--threads", "--lps", "--reps", "--out", "--set"})
    EXPECT_NE(r.out.find(flag), std::string::npos) << flag << "\n" << r.out;
}

}  // namespace
