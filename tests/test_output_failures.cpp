// Output failures caught where they happen: a file-size limit placed so that each output file in
// turn is the first to fail, an output directory made read-only or removed during a run, and the
// writers themselves (OutputStream, write_file_atomically). After a failure the directory must be
// consistent: streams cut back to whole records (a prefix of what an unlimited run writes),
// small result files complete or absent, no temporary file left, and nothing claiming success.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "uavwarp/output.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::string kSmall = std::string(UAVWARP_SOURCE_DIR) + "/configs/small.toml";
const std::string kPaper = std::string(UAVWARP_SOURCE_DIR) + "/configs/paper.toml";
const std::string kPhold = std::string(UAVWARP_SOURCE_DIR) + "/configs/phold.toml";

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A fresh directory under the system's temporary one, removed with everything in it (made
// writable again first: a test may have made it read-only).
struct TempDir {
  fs::path path;
  TempDir() {
    std::string tmpl = (fs::temp_directory_path() / "uavwarp-output-XXXXXX").string();
    if (::mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path = tmpl;
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  ~TempDir() {
    std::error_code ec;
    for (const auto& e : fs::recursive_directory_iterator(path, ec))
      if (e.is_directory(ec)) fs::permissions(e.path(), fs::perms::owner_all, ec);
    fs::remove_all(path, ec);
  }
};

struct Child {
  int code = -1;
  std::string out, err;
};

struct Limits {
  std::optional<std::uint64_t> file_size;  // RLIMIT_FSIZE in bytes
  std::optional<uid_t> user;               // run as this user (root ignores directory modes)
};

struct Spawned {
  pid_t pid = -1;
  int out = -1, err = -1;  // pipes: a file-size limit must not cut what the child says
};

// Starts `uavwarp args...` under `lim`.
Spawned spawn(const std::vector<std::string>& args, const Limits& lim) {
  int out[2], err[2];
  if (::pipe(out) != 0 || ::pipe(err) != 0) return {};
  std::vector<char*> argv;
  static char bin[] = UAVWARP_BIN;
  argv.push_back(bin);
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid != 0) {
    ::close(out[1]);
    ::close(err[1]);
    return {pid, out[0], err[0]};
  }
  // The child: only async-signal-safe calls until exec.
  ::dup2(out[1], 1);
  ::dup2(err[1], 2);
  const int n = ::open("/dev/null", O_RDONLY);
  ::dup2(n, 0);
  if (lim.file_size) {
    // SIGXFSZ ignored, as the user had it: writes past the limit fail with EFBIG.
    ::signal(SIGXFSZ, SIG_IGN);
    const rlimit r{static_cast<rlim_t>(*lim.file_size), static_cast<rlim_t>(*lim.file_size)};
    if (::setrlimit(RLIMIT_FSIZE, &r) != 0) ::_exit(120);
  }
  if (lim.user) {
    if (::setgid(*lim.user) != 0 || ::setuid(*lim.user) != 0) ::_exit(121);
  }
  ::execv(bin, argv.data());
  ::_exit(127);
}

std::string drain(int fd) {
  std::string s;
  char buf[4096];
  for (ssize_t n; (n = ::read(fd, buf, sizeof buf)) != 0;) {
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) break;
    s.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fd);
  return s;
}

Child wait_for(const Spawned& p) {
  Child c;
  // What the child prints is small, except its progress line; reading stdout to its end first
  // is safe because stderr's pipe holds far more than a run prints there before it exits.
  c.out = drain(p.out);
  c.err = drain(p.err);
  int status = 0;
  ::waitpid(p.pid, &status, 0);
  c.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return c;
}

Child run_child(const std::vector<std::string>& args, const Limits& lim = {}) {
  return wait_for(spawn(args, lim));
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::map<std::string, std::string> files_of(const fs::path& dir) {
  std::map<std::string, std::string> m;
  if (!fs::exists(dir)) return m;
  for (const auto& e : fs::directory_iterator(dir))
    m[e.path().filename().string()] = slurp(e.path());
  return m;
}

// The order in which a UAV run's files can first exceed a limit: the streams during the run (in
// any order), then the small files its end writes, one after another.
const std::vector<std::string> kEndFiles = {"uavs.csv", "targets.csv", "metrics.json",
                                            "summary.json", "stats.json"};
const std::vector<std::string> kStreams = {"trajectory.bin", "utility.csv", "collisions.csv",
                                           "messages.csv",   "profile.csv", "phold-trace.csv"};

bool is_stream(const std::string& f) {
  return std::find(kStreams.begin(), kStreams.end(), f) != kStreams.end();
}
int end_rank(const std::string& f) {
  const auto it = std::find(kEndFiles.begin(), kEndFiles.end(), f);
  return it == kEndFiles.end() ? -1 : static_cast<int>(it - kEndFiles.begin());
}

// A stream cut back to whole records: for a CSV, complete lines, each with the header's field
// count; for the trajectory, a header whose frame count accounts for every byte.
void expect_whole_records(const std::string& name, const std::string& text) {
  if (text.empty()) return;  // cut back to nothing: the header itself did not fit
  if (name == "trajectory.bin") {
    ASSERT_GE(text.size(), 64u) << name;
    std::uint32_t header = 0, frame = 0;
    std::uint64_t frames = 0;
    std::memcpy(&header, text.data() + 12, 4);
    std::memcpy(&frame, text.data() + 28, 4);
    std::memcpy(&frames, text.data() + 48, 8);
    EXPECT_EQ(text.size(), header + frames * frame) << name << ": a cut frame";
    return;
  }
  ASSERT_EQ(text.back(), '\n') << name << ": a cut line";
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);
  const auto fields = std::count(line.begin(), line.end(), ',');
  for (std::size_t n = 2; std::getline(in, line); ++n)
    ASSERT_EQ(std::count(line.begin(), line.end(), ','), fields) << name << " line " << n;
}

// What an unlimited run of the same command left against what the limited run left.
void expect_consistent(const std::string& target, const std::map<std::string, std::string>& full,
                       const std::map<std::string, std::string>& cut, bool deterministic_streams) {
  for (const auto& [name, text] : cut) {
    EXPECT_EQ(name.find(".tmp."), std::string::npos) << "a temporary file was left: " << name;
    SCOPED_TRACE(name);
    if (is_stream(name)) {
      expect_whole_records(name, text);
      ASSERT_TRUE(full.count(name));
      ASSERT_LE(text.size(), full.at(name).size());
      // The same bytes as the full run up to the cut (the trajectory's frame count aside).
      if (deterministic_streams && name != "profile.csv") {
        std::string a = text, b = full.at(name).substr(0, text.size());
        if (name == "trajectory.bin" && a.size() >= 56) {
          std::fill(a.begin() + 48, a.begin() + 56, '\0');
          std::fill(b.begin() + 48, b.begin() + 56, '\0');
        }
        EXPECT_TRUE(a == b) << "not a prefix of the unlimited run's file";
      }
      continue;
    }
    if (name == "stats.json") {
      const json j = json::parse(text);  // throws on a half-written file
      EXPECT_EQ(j.at("status"), "output_error");
      EXPECT_TRUE(ends_with(j.at("error").at("file").get<std::string>(), "/" + target)) << j.dump();
      continue;
    }
    const int rank = end_rank(name);
    ASSERT_GE(rank, 0) << "unexpected file";
    // A small result file is complete (written before the one that failed) or absent.
    EXPECT_LT(rank, end_rank(target)) << "written after (or as) the file that failed";
    if (name == "summary.json")
      EXPECT_TRUE(json::accept(text));  // wall times differ from the full run's
    else
      EXPECT_EQ(text, full.at(name));
  }
}

struct Case {
  std::string target;             // the file that must fail first
  std::vector<std::string> args;  // after "run", before --out
  bool uav = true;
};

void PrintTo(const Case& c, std::ostream* os) {
  *os << c.target;
}

class OutputFailure : public ::testing::TestWithParam<Case> {
 protected:
  TempDir tmp_;
  const fs::path& root_ = tmp_.path;
};

// Replaces "@name" in the arguments with a path inside `out` (the message log and profile are
// flags of their own).
std::vector<std::string> resolve(std::vector<std::string> args, const fs::path& out) {
  for (auto& a : args)
    if (!a.empty() && a[0] == '@') a = (out / a.substr(1)).string();
  return args;
}

TEST_P(OutputFailure, FirstFailingFileStopsTheRunAndLeavesAConsistentDirectory) {
  const Case& c = GetParam();
  const fs::path full_dir = root_ / "full", cut_dir = root_ / "cut";
  auto args = [&](const fs::path& out) {
    std::vector<std::string> a = {"run"};
    const auto rest = resolve(c.args, out);
    a.insert(a.end(), rest.begin(), rest.end());
    a.insert(a.end(), {"--out", out.string(), "--quiet"});
    return a;
  };
  const Child ok = run_child(args(full_dir));
  ASSERT_EQ(ok.code, 0) << ok.err;
  const auto full = files_of(full_dir);
  ASSERT_TRUE(full.count(c.target)) << "the case does not write " << c.target;

  // The limit: every file that could fail before the target stays within it; the target not.
  std::uint64_t limit = 0;
  for (const auto& [name, text] : full) {
    if (name == c.target) continue;
    const bool earlier = is_stream(c.target)
                             ? is_stream(name)
                             : is_stream(name) || end_rank(name) < end_rank(c.target);
    if (earlier) limit = std::max<std::uint64_t>(limit, text.size());
  }
  ASSERT_GT(full.at(c.target).size(), limit) << "the case cannot make " << c.target << " first";

  const Child r = run_child(args(cut_dir), {limit, {}});
  EXPECT_EQ(r.code, 1) << r.err;
  const std::string expect =
      std::string("uavwarp: error: ").append((cut_dir / c.target).string()) + ": ";
  EXPECT_EQ(r.err.rfind(expect, 0), 0u) << r.err;
  EXPECT_NE(r.err.find("failed: File too large"), std::string::npos) << r.err;
  if (is_stream(c.target)) {
    EXPECT_NE(r.err.find(": write at byte "), std::string::npos) << r.err;
  }
  EXPECT_EQ(r.out, "");

  const auto cut = files_of(cut_dir);
  expect_consistent(c.target, full, cut, true);
  // The failure is recorded wherever the limit leaves room for it.
  if (limit >= 1024) {
    EXPECT_TRUE(cut.count("stats.json")) << "no stats.json saying what failed";
  }
  if (is_stream(c.target)) {
    EXPECT_LT(cut.at(c.target).size(), full.at(c.target).size());
  }
}

INSTANTIATE_TEST_SUITE_P(
    EachFileFirst, OutputFailure,
    ::testing::Values(
        Case{"trajectory.bin", {kSmall}},
        Case{"utility.csv", {kSmall, "--set", "output.trajectory=false"}},
        Case{"collisions.csv",
             {kSmall, "--set", "output.trajectory=false", "--set", "obstacles.aircraft_radius=1e6",
              "--set", "obstacles.aircraft_half_height=1e5"}},
        Case{"messages.csv",
             {kSmall, "--set", "output.trajectory=false", "--message-log", "@messages.csv"}},
        Case{"profile.csv",
             {kSmall, "--set", "output.trajectory=false", "--mode", "optimistic", "--threads", "2",
              "--profile", "@profile.csv"}},
        Case{"uavs.csv", {kSmall, "--set", "run.end_time=5.0", "--set", "output.trajectory=false"}},
        Case{"targets.csv",
             {kSmall, "--set", "run.end_time=5.0", "--set", "output.trajectory=false"}},
        Case{"metrics.json",
             {kSmall, "--set", "run.end_time=5.0", "--set", "output.trajectory=false"}},
        Case{"summary.json",
             {kSmall, "--set", "run.end_time=5.0", "--set", "output.trajectory=false", "--mode",
              "lockstep", "--threads", "2"}},
        Case{"stats.json", {kPhold, "--set", "run.end_time=5.0"}, false},
        Case{"phold-trace.csv",
             {kPhold, "--set", "run.end_time=20.0", "--set", "phold.trace=true", "--mode",
              "optimistic", "--threads", "2"},
             false}),
    [](const ::testing::TestParamInfo<Case>& i) {
      std::string n = i.param.target;
      for (char& ch : n)
        if (ch == '.' || ch == '-') ch = '_';
      return n;
    });

class OutputDirectory : public ::testing::Test {
 protected:
  void SetUp() override {
    fs::permissions(root_, fs::perms::all);  // the unprivileged child writes in here
    fs::create_directories(root_ / "out");
  }
  // Root writes into a read-only directory regardless: as root, the child runs as nobody, who
  // owns the directories.
  Limits unprivileged() {
    Limits lim;
    if (::geteuid() == 0) {
      lim.user = 65534;
      EXPECT_EQ(::chown((root_ / "out").c_str(), 65534, 65534), 0);
      EXPECT_EQ(::chown(root_.c_str(), 65534, 65534), 0);
    }
    return lim;
  }
  void make_out_read_only() {
    using fs::perms;
    fs::permissions(root_ / "out", perms::owner_read | perms::owner_exec | perms::group_read |
                                       perms::group_exec | perms::others_read | perms::others_exec);
  }
  TempDir tmp_;
  const fs::path& root_ = tmp_.path;
  // Waits until the run has opened its streams (trajectory.bin, the last, exists), so that what
  // follows happens during the run; fails the test if the run ends first.
  void wait_for_streams(pid_t pid) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (!fs::exists(root_ / "out" / "trajectory.bin")) {
      int status = 0;
      ASSERT_EQ(::waitpid(pid, &status, WNOHANG), 0) << "the run ended before opening its files";
      ASSERT_LT(std::chrono::steady_clock::now(), deadline);
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
  // paper.toml runs for seconds: long enough to act on its directory while it runs.
  std::vector<std::string> args() const {
    return {"run",          kPaper,
            "--out",        (root_ / "out").string(),
            "--stats-json", (root_ / "stats-outside.json").string(),
            "--quiet"};
  }
};

TEST_F(OutputDirectory, MadeReadOnlyDuringARun) {
  const Spawned child = spawn(args(), unprivileged());
  wait_for_streams(child.pid);
  make_out_read_only();
  const Child r = wait_for(child);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_EQ(r.err.rfind(std::string("uavwarp: error: ").append((root_ / "out").string()) + "/", 0),
            0u)
      << r.err;
  EXPECT_NE(r.err.find("Permission denied"), std::string::npos) << r.err;
  // The streams are whole; no result file was created in the read-only directory; the
  // statistics outside it say what failed.
  for (const auto& [name, text] : files_of(root_ / "out")) {
    EXPECT_TRUE(is_stream(name)) << name;
    expect_whole_records(name, text);
  }
  const json j = json::parse(slurp(root_ / "stats-outside.json"));
  EXPECT_EQ(j.at("status"), "output_error");
}

// Read-only before the run: the check before any simulation fails on the first file it would
// create, and nothing is left anywhere (the statistics outside the directory included).
TEST_F(OutputDirectory, ReadOnlyBeforeTheRunFailsAtOnceAndLeavesNothing) {
  const Limits lim = unprivileged();
  make_out_read_only();
  const Child r = run_child(args(), lim);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_EQ(r.err, std::string("uavwarp: error: ").append((root_ / "out").string()) +
                       "/stats.json: create failed: Permission denied\n");
  EXPECT_TRUE(fs::is_empty(root_ / "out"));
  EXPECT_FALSE(fs::exists(root_ / "stats-outside.json"));
}

TEST_F(OutputDirectory, RemovedDuringARun) {
  const Spawned child = spawn(args(), {});
  wait_for_streams(child.pid);
  fs::remove_all(root_ / "out");
  const Child r = wait_for(child);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_EQ(r.err.rfind(std::string("uavwarp: error: ").append((root_ / "out").string()) + "/", 0),
            0u)
      << r.err;
  EXPECT_NE(r.err.find("removed"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(root_ / "out"));
  const json j = json::parse(slurp(root_ / "stats-outside.json"));
  EXPECT_EQ(j.at("status"), "output_error");
  EXPECT_EQ(j.at("error").at("message"), r.err.substr(16, r.err.size() - 17));
}

// The progress line and --quiet report a failure the same way: the same last line on stderr,
// on a line of its own after the progress line. The limit falls near the end of the paper
// scenario's trajectory, so that on most machines a progress line has been printed by then.
TEST(OutputFailureReport, QuietAndProgressSayTheSame) {
  const TempDir tmp;
  const fs::path& root = tmp.path;
  const std::vector<std::string> base = {"run", kPaper, "--out", (root / "o").string()};
  auto with = [&](std::vector<std::string> a, const char* flag) {
    a.push_back(flag);
    return a;
  };
  const Child full = run_child(with(base, "--quiet"));
  ASSERT_EQ(full.code, 0) << full.err;
  const std::uint64_t limit = fs::file_size(root / "o" / "trajectory.bin") * 95 / 100;
  fs::remove_all(root / "o");
  std::string last[2];
  for (int quiet = 0; quiet < 2; ++quiet) {
    const Child r = run_child(quiet ? with(base, "--quiet") : base, {limit, {}});
    EXPECT_EQ(r.code, 1) << r.err;
    const auto at = r.err.rfind("uavwarp: error: ");
    ASSERT_NE(at, std::string::npos) << r.err;
    EXPECT_TRUE(at == 0 || r.err[at - 1] == '\n') << "the error shares a line with progress";
    if (quiet) {
      EXPECT_EQ(at, 0u) << "a quiet run printed more: " << r.err;
    }
    last[quiet] = r.err.substr(at);
    fs::remove_all(root / "o");
  }
  EXPECT_EQ(last[0], last[1]);
  EXPECT_NE(last[1].find("trajectory.bin: write at byte " + std::to_string(limit) +
                         " failed: File too large"),
            std::string::npos)
      << last[1];
}

TEST(OutputFailureReport, SweepTableFailureExitsOneAndLeavesNoPartialTable) {
  const TempDir tmp;
  const fs::path& root = tmp.path;
  std::ofstream(root / "sweep.toml") << "[sweep]\nconfig = \"" << kSmall
                                     << "\"\nseeds = 2\njobs = 1\nout = \"" << (root / "o").string()
                                     << "\"\n[grid]\n\"uav.count\" = [2, 3]\n[set]\n"
                                        "\"run.end_time\" = 30.0\n";
  const Child full = run_child({"sweep", (root / "sweep.toml").string(), "--quiet"});
  ASSERT_EQ(full.code, 0) << full.err;
  const std::uint64_t runs_size = fs::file_size(root / "o" / "runs.csv");
  fs::remove_all(root / "o");
  const Child r =
      run_child({"sweep", (root / "sweep.toml").string(), "--quiet"}, {runs_size / 2, {}});
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find((root / "o" / "runs.csv").string() + ": write at byte"), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("File too large"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(root / "o" / "runs.csv"));
  for (const auto& [name, text] : files_of(root / "o"))
    EXPECT_EQ(name.find(".tmp."), std::string::npos) << name;
}

// Rows of a sweep's runs.csv without the wall-time column (the only one that differs between two
// runs of the same sweep), sorted.
std::vector<std::string> runs_rows(const fs::path& csv) {
  std::ifstream in(csv);
  std::string line, header;
  std::getline(in, header);
  std::size_t wall = 0;
  {
    std::stringstream h(header);
    std::string col;
    for (std::size_t i = 0; std::getline(h, col, ','); ++i)
      if (col == "wall_seconds") wall = i;
  }
  std::vector<std::string> rows;
  while (std::getline(in, line)) {
    std::stringstream l(line);
    std::string col, kept;
    for (std::size_t i = 0; std::getline(l, col, ','); ++i)
      if (i != wall) kept += col + ",";
    rows.push_back(kept);
  }
  std::sort(rows.begin(), rows.end());
  return rows;
}

// A sweep started again into its own directory takes every run that completed there instead of
// running it again: after a whole sweep, all of them (runs.csv byte-identical, wall times
// included, since they come from the runs/ files); after a sweep killed part way, or with
// results lost or corrupted, the rest run and the rows (less wall time) are the whole sweep's.
TEST(SweepResume, ASweepStartedAgainContinuesWhereTheLastStopped) {
  const TempDir tmp;
  const fs::path& root = tmp.path;
  auto sweep_file = [&](const fs::path& out) {
    const fs::path f = root / (out.filename().string() + ".toml");
    std::ofstream(f) << "[sweep]\nconfig = \"" << kSmall << "\"\nseeds = 2\njobs = 2\nout = \""
                     << out.string()
                     << "\"\n[grid]\n\"uav.count\" = [2, 3, 4]\n[set]\n\"run.end_time\" = 60.0\n";
    return f.string();
  };
  const std::string all = sweep_file(root / "all");
  const Child first = run_child({"sweep", all});
  ASSERT_EQ(first.code, 0) << first.err;
  EXPECT_EQ(first.out.find("from an earlier sweep"), std::string::npos) << first.out;
  const std::string table = slurp(root / "all" / "runs.csv");
  const auto rows = runs_rows(root / "all" / "runs.csv");
  std::size_t kept = 0;
  for (const auto& e : fs::directory_iterator(root / "all" / "runs")) {
    kept += 1;
    EXPECT_EQ(e.path().extension(), ".json") << e.path();
  }
  EXPECT_EQ(kept, 12u);  // 6 twins (a uav.count and a seed each) and 6 runs

  const Child again = run_child({"sweep", all});
  ASSERT_EQ(again.code, 0) << again.err;
  EXPECT_NE(again.out.find("12 of them complete from an earlier sweep"), std::string::npos)
      << again.out;
  EXPECT_TRUE(slurp(root / "all" / "runs.csv") == table);

  // Lost and corrupted results: those run again, and only those.
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(root / "all" / "runs")) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  fs::remove(files[0]);
  fs::remove(files[1]);
  std::ofstream(files[2], std::ios::trunc) << "{\"key\": \"tw";  // cut mid-write
  std::ofstream(files[3], std::ios::trunc) << "{\"key\": \"another run\", \"events\": 1}";
  const Child mended = run_child({"sweep", all});
  ASSERT_EQ(mended.code, 0) << mended.err;
  EXPECT_NE(mended.out.find("8 of them complete from an earlier sweep"), std::string::npos)
      << mended.out;
  EXPECT_EQ(runs_rows(root / "all" / "runs.csv"), rows);

  // Killed at a random moment (once some runs are kept), then started again.
  for (const int wait_ms : {0, 150, 400}) {
    const fs::path out = root / ("killed" + std::to_string(wait_ms));
    const std::string killed = sweep_file(out);
    const Spawned p = spawn({"sweep", killed, "--quiet"}, {});
    for (int i = 0; i < 3000 && !(fs::exists(out / "runs") && !fs::is_empty(out / "runs")); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    std::this_thread::sleep_for(std::chrono::milliseconds(wait_ms));
    ::kill(p.pid, SIGKILL);
    wait_for(p);
    const Child resumed = run_child({"sweep", killed});
    ASSERT_EQ(resumed.code, 0) << resumed.err;
    EXPECT_EQ(runs_rows(out / "runs.csv"), rows) << "killed after " << wait_ms << " ms";
    // Whole files only: a temporary file the killed sweep left is removed by the next one.
    for (const auto& e : fs::directory_iterator(out / "runs"))
      EXPECT_EQ(e.path().extension(), ".json") << e.path();
  }
}

TEST(SweepShards, TheShardsOfASweepRunEveryPointOnceAndGiveTheWholeSweepsRows) {
  const TempDir tmp;
  const fs::path& root = tmp.path;
  std::ofstream(root / "sweep.toml")
      << "[sweep]\nconfig = \"" << kSmall << "\"\nseeds = 1\njobs = 1\nout = \""
      << (root / "all").string()
      << "\"\n[grid]\n\"uav.count\" = [2, 3, 4]\n[set]\n"
         "\"run.end_time\" = 20.0\n";
  const std::string sweep = (root / "sweep.toml").string();
  ASSERT_EQ(run_child({"sweep", sweep, "--quiet"}).code, 0);
  const Child one =
      run_child({"sweep", sweep, "--quiet", "--shard", "1/2", "--out", (root / "s1").string()});
  const Child two =
      run_child({"sweep", sweep, "--quiet", "--shard", "2/2", "--out", (root / "s2").string()});
  ASSERT_EQ(one.code, 0) << one.err;
  ASSERT_EQ(two.code, 0) << two.err;
  const auto all = runs_rows(root / "all" / "runs.csv");
  auto s1 = runs_rows(root / "s1" / "runs.csv"), s2 = runs_rows(root / "s2" / "runs.csv");
  // Points 0 and 2 in the first shard, point 1 in the second: every run row exactly once. (Twin
  // rows: each shard runs the twins its points need, which here are all different.)
  std::vector<std::string> runs_of_shards, runs_of_all;
  for (const auto* rows : {&s1, &s2})
    for (const auto& r : *rows)
      if (r.rfind("run,", 0) == 0) runs_of_shards.push_back(r);
  for (const auto& r : all)
    if (r.rfind("run,", 0) == 0) runs_of_all.push_back(r);
  std::sort(runs_of_shards.begin(), runs_of_shards.end());
  EXPECT_EQ(runs_of_all.size(), 3u);
  EXPECT_EQ(runs_of_shards, runs_of_all);
  EXPECT_EQ(std::count_if(s1.begin(), s1.end(),
                          [](const std::string& r) { return r.rfind("run,", 0) == 0; }),
            2);
  for (const char* bad : {"3/2", "0/2", "1/0", "x", "1/2/3"}) {
    const Child r =
        run_child({"sweep", sweep, "--quiet", "--shard", bad, "--out", (root / "bad").string()});
    EXPECT_EQ(r.code, 2) << bad;
    EXPECT_NE(r.err.find("--shard expects I/N"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(root / "bad"));
  }
  const Child empty =
      run_child({"sweep", sweep, "--quiet", "--shard", "4/5", "--out", (root / "bad").string()});
  EXPECT_EQ(empty.code, 2);
  EXPECT_NE(empty.err.find("the grid has only 3 point(s)"), std::string::npos) << empty.err;
}

// ---- the writers themselves ----------------------------------------------------------------

class OutputWriter : public ::testing::Test {
 protected:
  TempDir tmp_;
  const fs::path& root_ = tmp_.path;
  // Runs `body` in a child under a file-size limit; the child's exit code is body's result.
  int in_child(std::uint64_t limit, int (*body)(const fs::path&)) {
    const pid_t pid = ::fork();
    if (pid == 0) {
      ::signal(SIGXFSZ, SIG_IGN);
      const rlimit r{limit, limit};
      ::setrlimit(RLIMIT_FSIZE, &r);
      ::_exit(body(root_));
    }
    int status = 0;
    ::waitpid(pid, &status, 0);
    return WIFEXITED(status) ? WEXITSTATUS(status) : 100 + WTERMSIG(status);
  }
};

TEST_F(OutputWriter, AStreamIsCutBackToItsLastWholeRecord) {
  // 30-byte records under a 100-byte limit: three fit whole, the fourth is cut, so the file
  // keeps 90 bytes and the message names byte 100, where the write failed.
  const int code = in_child(100, [](const fs::path& root) {
    uavwarp::OutputStatus status;
    uavwarp::OutputStream s;
    s.open((root / "s.csv").string(), status);
    for (int i = 0; i < 10; ++i) s.printf("%029d\n", i);
    s.close();
    const auto f = status.first();
    if (!f) return 1;
    if (f->offset != 100 || f->error != EFBIG) return 2;
    if (f->message() != (root / "s.csv").string() + ": write at byte 100 failed: File too large")
      return 3;
    return 0;
  });
  EXPECT_EQ(code, 0);
  EXPECT_EQ(fs::file_size(root_ / "s.csv"), 90u);
  const std::string text = slurp(root_ / "s.csv");
  EXPECT_EQ(text.substr(60), std::string(28, '0') + "2\n");
}

TEST_F(OutputWriter, AFailedStreamWritesNothingMoreAndReportsOnce) {
  uavwarp::OutputStatus status;
  uavwarp::OutputStream s;
  s.open("/dev/full", status);  // every write fails with ENOSPC
  EXPECT_FALSE(status.failed());
  s.record(std::string_view("header\n"));
  EXPECT_FALSE(s.flush());
  EXPECT_TRUE(s.failed());
  EXPECT_TRUE(status.failed());
  const auto first = status.first();
  ASSERT_TRUE(first);
  EXPECT_EQ(first->error, ENOSPC);
  EXPECT_EQ(first->offset, 0u);
  s.record(std::string_view("more\n"));
  EXPECT_EQ(s.size(), 0u);
  EXPECT_THROW(status.throw_if_failed(), uavwarp::OutputError);
}

TEST_F(OutputWriter, AStreamWhoseFileWasRemovedFails) {
  uavwarp::OutputStatus status;
  uavwarp::OutputStream s;
  s.open((root_ / "gone.csv").string(), status);
  s.record(std::string_view("a,b\n"));
  fs::remove(root_ / "gone.csv");
  s.close();
  ASSERT_TRUE(status.failed());
  EXPECT_NE(status.first()->message().find("gone.csv: write at byte 0 (the file was removed)"),
            std::string::npos)
      << status.first()->message();
}

TEST_F(OutputWriter, CannotCreateThrowsNamingTheFile) {
  uavwarp::OutputStatus status;
  uavwarp::OutputStream s;
  try {
    s.open((root_ / "no" / "such" / "dir.csv").string(), status);
    FAIL() << "opened a file in a missing directory";
  } catch (const uavwarp::OutputError& e) {
    EXPECT_EQ(std::string(e.what()),
              (root_ / "no/such/dir.csv").string() + ": create failed: No such file or directory");
  }
}

TEST_F(OutputWriter, AnAtomicWriteThatFailsLeavesTheOldFileAndNoTemporary) {
  std::ofstream(root_ / "r.json") << "{\"old\": true}\n";
  const int code = in_child(64, [](const fs::path& root) {
    uavwarp::OutputStatus status;
    const std::string big(1000, 'x');
    if (uavwarp::write_file_atomically((root / "r.json").string(), big, status)) return 1;
    if (!status.failed() || status.first()->error != EFBIG) return 2;
    if (!uavwarp::write_file_atomically((root / "small.json").string(), "{}\n", status)) return 3;
    return 0;
  });
  EXPECT_EQ(code, 0);
  EXPECT_EQ(slurp(root_ / "r.json"), "{\"old\": true}\n");
  EXPECT_EQ(slurp(root_ / "small.json"), "{}\n");
  for (const auto& e : fs::directory_iterator(root_))
    EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();
}

TEST_F(OutputWriter, APendingResultFileLeavesNothingUncommitted) {
  {
    uavwarp::PendingResultFile f((root_ / "stats.json").string());
    EXPECT_FALSE(fs::exists(root_ / "stats.json"));
  }
  EXPECT_TRUE(fs::is_empty(root_));
  {
    uavwarp::PendingResultFile f((root_ / "stats.json").string());
    f.commit("{}\n");
  }
  EXPECT_EQ(slurp(root_ / "stats.json"), "{}\n");
  EXPECT_EQ(std::distance(fs::directory_iterator(root_), fs::directory_iterator()), 1);
}

}  // namespace
