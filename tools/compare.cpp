// `uavwarp compare CONFIG`: "compare against lock-step" in one command.
//
// Every repetition is a child process running `uavwarp run` (this binary, /proc/self/exe) with
// --stats-json, so that its peak RSS is its own. Repetitions are interleaved by round, sequential
// first in each round, as the bench drivers do: a drift in the machine's speed then hits every
// configuration alike, and each round's sequential run is the baseline of that round's ratios.
//
// The parent itself never builds a model: a forked child starts with the parent's resident memory
// as its peak (Linux carries the larger peak across exec), which would inflate every run's RSS.
// So the configuration check and the model's auxiliary simulations (Model::prepare: the UAV
// model's target-free twin) run in a forked helper, which hands back the model's name, its
// lookahead and Model::auxiliary_results(); every run then gets those as --set overrides (the UAV
// model: metrics.mnt, as `uavwarp sweep` and bench_uav do; the twin sets metrics only, never the
// committed events or the fingerprint), instead of running the twin once per repetition.
#include "compare.hpp"

#include <fcntl.h>
#include <stdlib.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "command_line.hpp"

#include "uavwarp/config.hpp"
#include "uavwarp/model_factory.hpp"
#include "uavwarp/output.hpp"
#include "uavwarp/run.hpp"

#ifndef UAVWARP_TOOLS_DIR
#define UAVWARP_TOOLS_DIR "tools"
#endif

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using uavwarp::Mode;

using uwcli::UsageError;

// Ends the command with this exit status and message.
struct Failure : std::runtime_error {
  Failure(int status, const std::string& what) : std::runtime_error(what), status(status) {}
  int status;
};

struct Args {
  std::string config;
  unsigned threads = 2;
  std::vector<unsigned> lps{0};
  unsigned reps = 3;
  std::string out = "out/compare";
  std::vector<std::string> sets;
};

// A plain decimal count >= lo: no sign, space or suffix, which strtoul would let through.
unsigned parse_count(const std::string& flag, const std::string& text, unsigned lo) {
  const bool digits = !text.empty() && text.find_first_not_of("0123456789") == std::string::npos;
  if (!digits || text.size() > 9 || std::stoul(text) < lo)
    throw UsageError("option '" + flag + "': expected an integer >= " + std::to_string(lo) +
                     ", got '" + text + "'");
  return static_cast<unsigned>(std::stoul(text));
}

std::vector<unsigned> parse_lps(const std::string& text) {
  if (text.empty())
    throw UsageError("option '--lps': expected a comma-separated list of LP counts, got ''");
  std::vector<unsigned> out;
  for (std::size_t at = 0; at <= text.size();) {
    const std::size_t comma = std::min(text.find(',', at), text.size());
    const unsigned k = parse_count("--lps", text.substr(at, comma - at), 0);
    if (std::find(out.begin(), out.end(), k) != out.end())
      throw UsageError("option '--lps': K " + std::to_string(k) + " is listed twice");
    out.push_back(k);
    at = comma + 1;
  }
  return out;
}

// argv[0] is "compare". Nothing after --help. The counts are read as text and checked here:
// plain decimals only, which a numeric conversion would not insist on.
std::optional<Args> parse(int argc, char** argv) {
  Args a;
  std::string threads, lps, reps;
  CLI::App app(
      "Run CONFIG sequentially, in lock-step and optimistically (lock-step and optimistic once "
      "per K), R rounds of one repetition of each, every repetition in its own process; check "
      "that every fingerprint is the same, print a table and write DIR/compare.csv and "
      "DIR/compare.png.",
      "uavwarp compare");
  app.footer(
      "exit status: 0 ok, 1 output error, 2 bad usage or configuration, 3 a run failed or the "
      "fingerprints differ");
  app.add_option("CONFIG", a.config, "the scenario's TOML file")->required();
  app.add_option("--threads", threads,
                 "worker threads of the parallel runs, 0 = all hardware threads (default 2)")
      ->type_name("T");
  app.add_option("--lps", lps,
                 "LP counts, one lock-step and one optimistic configuration each, 0 = automatic "
                 "(default 0)")
      ->type_name("K1,K2,...");
  app.add_option("--reps", reps, "repetitions of every configuration, R >= 1 (default 3)")
      ->type_name("R");
  app.add_option("--out", a.out, "output directory, created if missing (default out/compare)")
      ->type_name("DIR");
  app.add_option("--set", a.sets, "a config override for every run (repeatable)")
      ->type_name("KEY=VALUE")
      ->allow_extra_args(false);
  if (uwcli::parse(app, argc, argv)) return std::nullopt;
  try {
    if (app.count("--threads") != 0) a.threads = parse_count("--threads", threads, 0);
    if (app.count("--lps") != 0) a.lps = parse_lps(lps);
    if (app.count("--reps") != 0) a.reps = parse_count("--reps", reps, 1);
  } catch (const UsageError& e) {
    throw UsageError(e.what() + uwcli::see_help(app));
  }
  if (app.count("--out") != 0) uwcli::require_path(a.out, "--out", app);
  return a;
}

// ---------------------------------------------------------------- child processes

// A child's exit status, or 128 + the signal that ended it, as a shell reports it.
int wait_for(pid_t pid) {
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) return 127;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

std::string describe_status(int status) {
  if (status > 128) return std::string("killed by signal ") + ::strsignal(status - 128);
  return "exit status " + std::to_string(status);
}

// Runs argv[0] with argv, stdin from /dev/null, stdout to `out` and stderr to `err` (empty:
// inherited; "/dev/null" discards). Returns its exit status.
int spawn(const std::vector<std::string>& args, const std::string& exe, const std::string& out,
          const std::string& err) {
  std::vector<char*> argv;
  for (const std::string& s : args) argv.push_back(const_cast<char*>(s.c_str()));
  argv.push_back(nullptr);
  std::fflush(nullptr);  // the child must not inherit unflushed output
  const pid_t pid = ::fork();
  if (pid < 0) throw Failure(1, std::string("fork: ") + std::strerror(errno));
  if (pid == 0) {
    auto redirect = [](const std::string& path, int to) {
      if (path.empty()) return;
      const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
      if (fd >= 0) ::dup2(fd, to);
    };
    const int in = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
    if (in >= 0) ::dup2(in, 0);
    redirect(out, 1);
    if (err == out && !out.empty())
      ::dup2(1, 2);
    else
      redirect(err, 2);
    ::execv(exe.c_str(), argv.data());
    const std::string why = exe + ": cannot run: " + std::strerror(errno) + "\n";
    (void)!::write(2, why.data(), why.size());
    ::_exit(127);
  }
  return wait_for(pid);
}

// What the forked helper learns about the configuration.
struct Probe {
  std::string model;
  double lookahead = 0;
  std::vector<std::string> auxiliary;  // Model::auxiliary_results(), for every run
};

// In the helper: the configuration read exactly as `uavwarp run` reads it with the flags the
// runs will get, so that a bad key or value fails here, before anything exists on disk.
json probe_here(const Args& a, std::span<const uavwarp::ModelFactory> models) {
  using namespace uavwarp;
  try {
    Config config = Config::load(a.config);
    for (const std::string& s : a.sets) config.set(s, "--set");
    config.set("kernel.threads=" + std::to_string(a.threads), "--threads");
    for (unsigned k : a.lps) {
      config.set("kernel.lps=" + std::to_string(k), "--lps");
      (void)read_run_options(config);
    }
    config.set("kernel.mode=sequential", "--mode");
    RunOptions o = read_run_options(config);
    o.progress = false;
    auto model = make_model(models, config, o);
    config.check_unknown();
    json j = {{"model", std::string(model->name())}, {"lookahead", model->lookahead()}};
    // The model's auxiliary simulations (the UAV model's target-free twin) run once, here; every
    // repetition is handed what they found.
    model->prepare(o);
    j["auxiliary"] = model->auxiliary_results();
    return j;
  } catch (const ConfigError& e) {
    return {{"status", 2}, {"error", e.what()}};
  } catch (const RunError& e) {
    return {{"status", 3}, {"error", e.what()}};
  } catch (const std::exception& e) {
    return {{"status", 1}, {"error", e.what()}};
  }
}

Probe probe(const Args& a, std::span<const uavwarp::ModelFactory> models) {
  int fd[2];
  if (::pipe(fd) != 0) throw Failure(1, std::string("pipe: ") + std::strerror(errno));
  std::fflush(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) throw Failure(1, std::string("fork: ") + std::strerror(errno));
  if (pid == 0) {
    ::close(fd[0]);
    // A config path or value need not be UTF-8: replaced rather than thrown on.
    const std::string text =
        probe_here(a, models).dump(-1, ' ', false, json::error_handler_t::replace);
    for (std::size_t put = 0; put < text.size();) {
      const ssize_t n = ::write(fd[1], text.data() + put, text.size() - put);
      if (n <= 0) break;
      put += static_cast<std::size_t>(n);
    }
    ::_exit(0);
  }
  ::close(fd[1]);
  std::string text;
  char buf[4096];
  for (ssize_t n; (n = ::read(fd[0], buf, sizeof buf)) != 0;) {
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) break;
    text.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fd[0]);
  const int status = wait_for(pid);
  const json j = json::parse(text, nullptr, false);
  if (status != 0 || j.is_discarded() || !j.is_object())
    throw Failure(3, "checking " + a.config + " failed: " + describe_status(status));
  if (j.contains("error"))
    throw Failure(j.at("status").get<int>(), j.at("error").get<std::string>());
  Probe p;
  p.model = j.at("model").get<std::string>();
  p.lookahead = j.at("lookahead").get<double>();
  p.auxiliary = j.at("auxiliary").get<std::vector<std::string>>();
  return p;
}

// ---------------------------------------------------------------- runs

struct Sample {
  unsigned threads = 0, lps = 0;  // as the run reports them (automatic K resolved)
  double wall = 0, efficiency = 0, rss_mb = 0;
  std::uint64_t committed = 0, rollbacks = 0;
  std::string fingerprint;
};

struct Configuration {
  Mode mode;
  unsigned threads, lps;  // as requested; lps 0: automatic
  std::vector<Sample> samples;

  std::string label() const {
    std::string s(uavwarp::to_string(mode));
    if (mode == Mode::sequential) return s;
    const unsigned t = samples.empty() ? threads : samples.back().threads;
    const unsigned k = samples.empty() ? lps : samples.back().lps;
    s += " T=" + std::to_string(t) + " K=" + (k ? std::to_string(k) : std::string("auto"));
    if (lps == 0 && k != 0) s += " (automatic)";
    return s;
  }
};

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The last few lines a failed child printed: its own error message.
std::string tail(std::string text) {
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
  std::size_t at = text.size();
  for (int lines = 0; lines < 5 && at != std::string::npos && at > 0; ++lines)
    at = text.rfind('\n', at - 1);
  if (at != std::string::npos && at < text.size()) text.erase(0, at + 1);
  return text.empty() ? "(no message)" : text;
}

Sample run_once(const Args& a, const Probe& p, const Configuration& c, unsigned round,
                const fs::path& tmp) {
  const fs::path stats = tmp / "stats.json", log = tmp / "run.log";
  std::error_code ec;
  fs::remove(stats, ec);
  std::vector<std::string> args = {"uavwarp", "run", a.config};
  for (const std::string& s : a.sets) args.insert(args.end(), {"--set", s});
  for (const std::string& r : p.auxiliary) args.insert(args.end(), {"--set", r});
  // After the --sets: in `run`, later overrides win, and these are what the row says it ran.
  args.insert(args.end(), {"--mode", std::string(uavwarp::to_string(c.mode)), "--threads",
                           std::to_string(c.threads), "--lps", std::to_string(c.lps), "--quiet",
                           "--stats-json", stats.string()});
  const int status = spawn(args, "/proc/self/exe", log.string(), log.string());
  const std::string what = c.label() + " rep " + std::to_string(round + 1);
  if (status != 0)
    throw Failure(status == 1 ? 1 : 3,
                  what + " failed (" + describe_status(status) + "): " + tail(read_text(log)));
  const json j = json::parse(read_text(stats), nullptr, false);
  if (j.is_discarded() || !j.is_object() || j.value("status", "") != "complete")
    throw Failure(3, what + ": " + stats.string() + " is not a complete run's statistics");
  try {
    Sample s;
    s.threads = j.at("threads").get<unsigned>();
    s.lps = j.at("lps").get<unsigned>();
    s.wall = j.at("wall_seconds").get<double>();
    s.efficiency = j.at("efficiency").get<double>();
    s.rss_mb = j.at("peak_rss_mb").get<double>();
    s.committed = j.at("events_committed").get<std::uint64_t>();
    s.rollbacks = j.at("rollbacks").get<std::uint64_t>();
    s.fingerprint = j.at("fingerprint").get<std::string>();
    return s;
  } catch (const json::exception& e) {
    throw Failure(3, what + ": " + stats.string() + ": " + e.what());
  }
}

// Whether stderr's last line is an unfinished progress line, which a message must first end.
bool g_progress_shown = false;

class Progress {
 public:
  explicit Progress(std::size_t total) : total_(total), t0_(std::chrono::steady_clock::now()) {}
  void show(std::size_t done, const std::string& next) const {
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
    std::fprintf(stderr, "\rcompare: %zu/%zu runs, %.0f s elapsed; running %-44s", done, total_, el,
                 next.c_str());
    std::fflush(stderr);
    g_progress_shown = true;
  }
  void finish(std::size_t done) const {
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
    std::fprintf(stderr, "\rcompare: %zu/%zu runs in %.1f s%-60s\n", done, total_, el, "");
    g_progress_shown = false;
  }

 private:
  std::size_t total_;
  std::chrono::steady_clock::time_point t0_;
};

// A temporary directory for the runs' statistics, removed however the command ends.
struct TempDir {
  fs::path path;
  TempDir() {
    std::string tmpl = (fs::temp_directory_path() / "uavwarp-compare-XXXXXX").string();
    if (::mkdtemp(tmpl.data()) == nullptr)
      throw Failure(1, tmpl + ": cannot create a temporary directory: " + std::strerror(errno));
    path = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
};

// ---------------------------------------------------------------- results

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

template <class F>
double median_of(const Configuration& c, F f) {
  std::vector<double> v;
  for (const Sample& s : c.samples) v.push_back(f(s));
  return median(v);
}

std::string csv_text(const std::vector<Configuration>& configs) {
  std::string f =
      "mode,threads,lps,rep,wall_seconds,events_committed,efficiency,rollbacks,peak_rss_mb,"
      "fingerprint\n";
  for (const Configuration& c : configs)
    for (std::size_t r = 0; r < c.samples.size(); ++r) {
      const Sample& s = c.samples[r];
      uavwarp::append_format(f, "%s,%u,%u,%zu,%.6f,%llu,%.6f,%llu,%.3f,%s\n",
                             std::string(uavwarp::to_string(c.mode)).c_str(), s.threads, s.lps,
                             r + 1, s.wall, static_cast<unsigned long long>(s.committed),
                             s.efficiency, static_cast<unsigned long long>(s.rollbacks), s.rss_mb,
                             s.fingerprint.c_str());
    }
  return f;
}

void print_table(const std::vector<Configuration>& configs, bool lockstep_skipped, const Probe& p) {
  const Configuration& seq = configs.front();
  std::printf("%-11s %4s %5s %9s %7s %10s %10s %8s  %s\n", "mode", "T", "K", "wall_s", "x_seq",
              "efficiency", "rollbacks", "RSS_MB", "note");
  for (const Configuration& c : configs) {
    std::vector<double> ratio;
    for (std::size_t r = 0; r < c.samples.size() && r < seq.samples.size(); ++r)
      ratio.push_back(seq.samples[r].wall / c.samples[r].wall);
    double rss = 0;
    for (const Sample& s : c.samples) rss = std::max(rss, s.rss_mb);
    const Sample& last = c.samples.back();
    std::printf("%-11s %4u %5u %9.3f %7.2f %10.4f %10.0f %8.1f%s\n",
                std::string(uavwarp::to_string(c.mode)).c_str(), last.threads, last.lps,
                median_of(c, [](const Sample& s) { return s.wall; }), median(ratio),
                median_of(c, [](const Sample& s) { return s.efficiency; }),
                median_of(c, [](const Sample& s) { return static_cast<double>(s.rollbacks); }), rss,
                c.mode != Mode::sequential && c.lps == 0 ? "  K automatic" : "");
    if (c.mode == Mode::sequential && lockstep_skipped)
      std::printf(
          "%-11s %4s %5s %9s %7s %10s %10s %8s  skipped: the model's lookahead is %g "
          "(lock-step needs one > 0)\n",
          "lockstep", "-", "-", "-", "-", "-", "-", "-", p.lookahead);
  }
}

// A result table, whole or not at all.
void write_result(const fs::path& path, const std::string& text) {
  uavwarp::OutputStatus status;
  uavwarp::write_file_atomically(path.string(), text, status);
  status.throw_if_failed();
}

// compare.png from compare.csv; false (after a warning) if it could not be made.
bool plot(const fs::path& csv, const fs::path& png) {
  std::error_code ec;
  fs::remove(png, ec);  // a figure of an earlier comparison must not pass for this one's
  const char* env = std::getenv("UAVWARP_PYTHON");
  const std::string python = env && *env ? env : "/usr/bin/python3";
  const std::string script =
      uwcli::data_path(std::string(UAVWARP_TOOLS_DIR) + "/plot_compare.py", "plot_compare.py")
          .string();
  const int status =
      spawn({python, script, csv.string(), "--out", png.string()}, python, "/dev/null", "");
  if (status == 0 && fs::is_regular_file(png, ec)) return true;
  std::fprintf(stderr, "uavwarp compare: warning: %s not written (%s %s: %s); %s is complete\n",
               png.string().c_str(), python.c_str(), script.c_str(),
               describe_status(status).c_str(), csv.string().c_str());
  return false;
}

int compare(const Args& a, std::span<const uavwarp::ModelFactory> models) {
  // On a terminal only: the line is erased once the check is done, so that a message on stderr
  // starts its own line in a log either way.
  const bool tty = ::isatty(2);
  if (tty) std::fprintf(stderr, "compare: checking %s ...", a.config.c_str());
  const Probe p = [&] {
    struct Erase {
      bool on;
      ~Erase() {
        if (on) std::fputs("\r\033[K", stderr);
      }
    } erase{tty};
    return probe(a, models);
  }();
  const bool lockstep_skipped = !(p.lookahead > 0);

  std::vector<Configuration> configs;
  configs.push_back({Mode::sequential, 1, 1, {}});
  for (Mode m : {Mode::lockstep, Mode::optimistic}) {
    if (m == Mode::lockstep && lockstep_skipped) continue;
    for (unsigned k : a.lps) configs.push_back({m, a.threads, k, {}});
  }

  // The output directory before the first run, so that one that cannot be written fails now
  // rather than after the last run.
  const fs::path out = a.out, csv = out / "compare.csv", png = out / "compare.png";
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec || !fs::is_directory(out))
    throw Failure(1, a.out + ": cannot create directory: " +
                         (ec ? ec.message() : std::string("a file of that name exists")));
  { uavwarp::PendingResultFile check(csv.string()); }
  TempDir tmp;

  std::printf("uavwarp compare: %s (model %s, lookahead %g", a.config.c_str(), p.model.c_str(),
              p.lookahead);
  for (const std::string& r : p.auxiliary) std::printf(", %s from its auxiliary runs", r.c_str());
  std::printf("), %u rep%s in interleaved rounds\n", a.reps, a.reps == 1 ? "" : "s");
  std::fflush(stdout);

  const std::size_t total = configs.size() * a.reps;
  std::size_t done = 0;
  Progress progress(total);
  for (unsigned r = 0; r < a.reps; ++r)
    for (Configuration& c : configs) {
      progress.show(done, c.label() + " (round " + std::to_string(r + 1) + "/" +
                              std::to_string(a.reps) + ")");
      c.samples.push_back(run_once(a, p, c, r, tmp.path));
      ++done;
    }
  progress.finish(done);

  std::printf(
      "wall_s, efficiency, rollbacks: median over reps; x_seq: median over rounds of that "
      "round's sequential wall_s / wall_s; RSS_MB: peak, worst rep\n");
  print_table(configs, lockstep_skipped, p);

  // Every run against the first sequential one: the same committed events in every mode.
  const Sample& ref = configs.front().samples.front();
  std::vector<std::string> mismatches;
  for (const Configuration& c : configs)
    for (std::size_t r = 0; r < c.samples.size(); ++r)
      if (c.samples[r].fingerprint != ref.fingerprint)
        mismatches.push_back(c.label() + " rep " + std::to_string(r + 1) + ": fingerprint " +
                             c.samples[r].fingerprint + ", sequential rep 1: " + ref.fingerprint);
  if (mismatches.empty())
    std::printf("fingerprint %s in all %zu runs\n", ref.fingerprint.c_str(), total);

  // The CSV and the figure even when fingerprints differ: they are the evidence.
  write_result(csv, csv_text(configs));
  const bool plotted = plot(csv, png);
  std::printf("wrote %s%s%s\n", csv.string().c_str(), plotted ? " and " : "",
              plotted ? png.string().c_str() : "");
  if (!mismatches.empty()) {
    std::fflush(stdout);
    for (const std::string& m : mismatches)
      std::fprintf(stderr, "uavwarp compare: error: fingerprint differs: %s\n", m.c_str());
    return 3;
  }
  return 0;
}

}  // namespace

int compare_main(int argc, char** argv, std::span<const uavwarp::ModelFactory> models) {
  auto fail = [](int status, const char* message) {
    std::fflush(stdout);
    if (g_progress_shown) std::fputc('\n', stderr);
    std::fprintf(stderr, "uavwarp compare: error: %s\n", message);
    return status;
  };
  try {
    const auto a = parse(argc, argv);
    if (!a) return 0;
    return compare(*a, models);
  } catch (const UsageError& e) {
    return fail(2, e.what());
  } catch (const Failure& e) {
    return fail(e.status, e.what());
  } catch (const uavwarp::OutputError& e) {
    return fail(1, e.what());
  } catch (const std::exception& e) {
    return fail(1, e.what());
  }
}
