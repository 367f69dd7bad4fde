// The uavwarp command line (uavwarp/cli.hpp): run or validate a TOML configuration, and hand
// compare, view and any extra subcommand their arguments.
//
// Exit status: 0 ok, 1 an output could not be written, 2 bad usage or configuration,
// 3 the run failed (model error, mode not available). Nothing is created on disk until the
// whole configuration has been read and checked.
#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <new>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <signal.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "checkpoint_dir.hpp"
#include "command_line.hpp"
#include "compare.hpp"
#include "uavwarp/check.hpp"
#include "uavwarp/checkpoint.hpp"
#include "uavwarp/cli.hpp"
#include "uavwarp/config.hpp"
#include "uavwarp/digest.hpp"
#include "uavwarp/interconnect.hpp"
#include "uavwarp/mpi.hpp"
#include "uavwarp/output.hpp"
#include "uavwarp/run.hpp"
#include "uavwarp/string_literal.hpp"
#include "uavwarp/version.hpp"
#include "view.hpp"

namespace {

using uavwarp::Config;
using uavwarp::ConfigError;
using uavwarp::RunError;

// The top-level --help: every subcommand, the extra ones too.
std::string help_text(std::span<const uavwarp::Subcommand> extra) {
  std::string o =
      "usage: uavwarp run CONFIG [options]       run the simulation CONFIG describes\n"
      "       uavwarp validate CONFIG [options]  check CONFIG, print every effective value\n"
      "       uavwarp validate OUTDIR            say whether the run in OUTDIR is complete\n"
      "       uavwarp resume DIR [options]       continue a run from its newest checkpoint\n";
  for (const auto& x : extra) {
    std::string head = "       uavwarp " + x.name + " " + x.arguments;
    head.resize(std::max<std::size_t>(head.size() + 1, 42), ' ');
    o += head + x.summary + "\n";
  }
  o += "       uavwarp compare CONFIG [...]       run CONFIG sequentially, in lock-step and "
       "optimistically,\n"
       "                                          check the fingerprints, tabulate and plot wall "
       "times\n"
       "       uavwarp view OUTDIR [...]          open the Simulation Viewer on a run's output "
       "directory\n"
       "       uavwarp --help | --version\n\n"
       "Each subcommand lists its options with --help, e.g. 'uavwarp run --help' (--mode, "
       "--threads,\n--lps, --seed, --memory-mb, --set KEY=VALUE, --out, --stats-json, --profile, "
       "--message-log,\n--quiet).\n\n"
       "exit status: 0 ok, 1 output error, 2 bad usage or configuration, 3 run error\n";
  return o;
}

constexpr const char* kExitStatus =
    "exit status: 0 ok, 1 output error, 2 bad usage or configuration, 3 run error";

using uwcli::UsageError;

// Under mpirun: this process's link to the others (null in a run of one process), and whether a
// failure is known to every process (each then exits by itself; any other failure ends the
// whole job, since the others would wait for this one forever).
uavwarp::Interconnect* g_ranks = nullptr;
bool g_failed_everywhere = false;

// SIGINT and SIGTERM during a run (in one process or across several): the first asks the run to
// stop cleanly (RunOptions::interrupt), a second exits at once. Lock-free atomics: safe in a
// signal handler.
std::atomic<bool> g_interrupt{false};
std::atomic<int> g_interrupt_signal{0};

extern "C" void on_interrupt(int sig) {
  if (g_interrupt_signal.exchange(sig) != 0) ::_exit(128 + sig);
  g_interrupt.store(true);
}

void catch_interrupts() {
  struct sigaction sa {};
  sa.sa_handler = on_interrupt;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
}

// 130 for SIGINT, 143 for SIGTERM, as a shell reports a process its signal ended. Across
// processes rank 0 may have had none (another process was signalled): 143, SIGTERM being what
// mpirun passes on.
int interrupted_exit_code() {
  const int sig = g_interrupt_signal.load();
  return 128 + (sig != 0 ? sig : SIGTERM);
}
const char* interrupt_name() {
  const int sig = g_interrupt_signal.load();
  return sig == 0         ? "a signal to another process of the run"
         : sig == SIGTERM ? "SIGTERM"
                          : "SIGINT";
}
// The output directory or a file in it could not be set up after the configuration was accepted:
// exit 1.
struct OutputSetupError : std::runtime_error {
  using std::runtime_error::runtime_error;
};
using uavwarp::PendingResultFile;

struct Args {
  std::string command;  // "run" or "validate"
  std::string config;
  std::vector<std::pair<std::string, std::string>> overrides;  // (assignment, origin)
  std::string out_dir, stats_json, profile, message_log;
  bool quiet = false;
  bool check_determinism = false;
  int serve = -1;  // --serve PORT: the live view (0: any free port); -1: none
};

// Flags that stand for one config key: each becomes an override where it stands on the line, so
// that "--mode lockstep --set kernel.mode=optimistic" and the reverse both mean the last word.
struct KeyFlag {
  const char* flag;
  const char* key;
  const char* value_name;
  const char* help;
  bool path = false;  // the value is a path, taken as a string whatever it looks like
};
constexpr KeyFlag kKeyFlags[] = {
    {"--mode", "kernel.mode", "M", "sequential | lockstep | optimistic (kernel.mode)"},
    {"--threads", "kernel.threads", "T",
     "worker threads, 0 = all hardware threads (kernel.threads)"},
    {"--lps", "kernel.lps", "K", "logical processes, 0 = automatic (kernel.lps)"},
    {"--seed", "run.seed", "S", "random seed (run.seed)"},
    {"--memory-mb", "kernel.memory_mb", "M",
     "memory budget for optimism, 0 = unlimited (kernel.memory_mb)"},
    {"--checkpoint-every", "checkpoint.every", "SIMTIME",
     "write a checkpoint every SIMTIME of simulated time, 0 = never (checkpoint.every)"},
    {"--checkpoint-dir", "checkpoint.dir", "DIR",
     "where checkpoints go; default OUT/checkpoints (checkpoint.dir)", true},
    {"--feed", "feed.listen", "HOST:PORT",
     "UAV model: let external vehicles connect here over TCP (docs/feed.md); needs --realtime; "
     "recorded to OUT/feed.jsonl (feed.listen)",
     true},
    {"--replay-feed", "feed.replay", "FILE",
     "UAV model: replay a recorded feed (a run's feed.jsonl) instead of listening (feed.replay)",
     true},
};

// "--stats-json FILE" and the like: each must name a file.
struct PathFlag {
  const char* flag;
  std::string Args::*member;
  const char* value_name;
  const char* help;
};
const PathFlag kPathFlags[] = {
    {"--out", &Args::out_dir, "DIR", "output directory, created if missing; receives stats.json"},
    {"--stats-json", &Args::stats_json, "FILE", "write the run statistics as JSON"},
    {"--profile", &Args::profile, "FILE", "write a profile CSV"},
    {"--message-log", &Args::message_log, "FILE", "write the committed message log"},
};

// A key flag becomes an override where it stands on the line (repeatable: the last one wins).
void add_key_flag(CLI::App& app, Args& a, const KeyFlag& f) {
  app.add_option_function<std::string>(
         f.flag,
         [&a, f](const std::string& v) {
           // A directory named 2026 or true is still a directory, not a number or a bool.
           a.overrides.emplace_back(
               std::string(f.key) + "=" + (f.path ? uavwarp::string_literal(v) : v), f.flag);
         },
         f.help)
      ->type_name(f.value_name)
      ->trigger_on_parse()
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
}

// argv[0] is "run" or "validate". Returns nothing after --help.
std::optional<Args> parse_args(int argc, char** argv) {
  Args a;
  a.command = argv[0];
  CLI::App app(a.command == "run" ? "Run the simulation CONFIG describes."
                                  : "Check CONFIG and print every effective value, defaults "
                                    "included; nothing runs.",
               "uavwarp " + a.command);
  app.footer(kExitStatus);
  app.add_option("CONFIG", a.config, "the scenario's TOML file")->required();
  for (const KeyFlag& f : kKeyFlags) add_key_flag(app, a, f);
  app.add_option_function<std::string>(
         "--set", [&a](const std::string& v) { a.overrides.emplace_back(v, "--set"); },
         "any key, e.g. --set phold.remote=0.5 (repeatable)")
      ->type_name("KEY=VALUE")
      ->trigger_on_parse()
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  // The factor is optional: "--realtime" alone is real time. (A word after it goes to CONFIG
  // while CONFIG is missing, else it is the factor, and run.realtime's check names a bad one.)
  app.add_option_function<std::string>(
         "--realtime",
         [&a](const std::string& v) {
           a.overrides.emplace_back("run.realtime=" + (v.empty() ? std::string("1") : v),
                                    "--realtime");
         },
         "pace the run at FACTOR units of virtual time per wall second (1 when left out; 0 = as "
         "fast as possible) and report the lag (run.realtime)")
      ->type_name("[FACTOR]")
      ->expected(0, 1)
      ->trigger_on_parse()
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  for (const PathFlag& f : kPathFlags)
    app.add_option(f.flag, a.*f.member, f.help)->type_name(f.value_name);
  app.add_flag("--quiet", a.quiet, "no progress line and no summary");
  if (a.command == "run")
    app.add_option("--serve", a.serve,
                   "serve a live view of the run on http://127.0.0.1:PORT/ while it goes on "
                   "(0: any free port, printed on stderr): the committed mission, GVT, lag and "
                   "rollbacks per LP")
        ->type_name("PORT")
        ->check(CLI::Range(0, 65535));
  if (a.command == "run")
    app.add_flag("--check-determinism", a.check_determinism,
                 "for model authors: run sequentially, then optimistically with rollbacks "
                 "provoked, and report the first committed message that differs (exit 3); "
                 "writes no files");
  if (uwcli::parse(app, argc, argv)) return std::nullopt;
  if (a.check_determinism && a.serve >= 0)
    throw UsageError("--check-determinism runs nothing to watch: drop --serve" +
                     uwcli::see_help(app));
  for (const PathFlag& f : kPathFlags) {
    if (app.count(f.flag) == 0) continue;
    uwcli::require_path(a.*f.member, f.flag, app);
    if (a.check_determinism)
      throw UsageError(std::string("--check-determinism writes no files: drop ") + f.flag +
                       uwcli::see_help(app));
  }
  return a;
}

// Everything that can be checked without touching the disk, in the order the contract fixes.
struct Checked {
  Config config;
  uavwarp::RunOptions options;
  std::unique_ptr<uavwarp::Model> model;
  std::string checkpoint_dir;  // checkpoint.dir as given (empty: OUT/checkpoints)
  unsigned checkpoint_keep = 3;
};

Checked check(Config config, const std::vector<std::pair<std::string, std::string>>& overrides,
              std::span<const uavwarp::ModelFactory> models) {
  for (const auto& [assignment, origin] : overrides) config.set(assignment, origin);
  uavwarp::RunOptions options = uavwarp::read_run_options(config);
  auto model = uavwarp::make_model(models, config, options);
  std::string dir = config.get_string("checkpoint.dir", "");
  const auto keep = static_cast<unsigned>(config.get_int("checkpoint.keep", 3, 1, 1 << 20));
  config.check_unknown();
  return {std::move(config), options, std::move(model), std::move(dir), keep};
}

Checked check(const Args& a, std::span<const uavwarp::ModelFactory> models) {
  return check(Config::load(a.config), a.overrides, models);
}

std::filesystem::path normal(const std::string& p) {
  return std::filesystem::absolute(p).lexically_normal();
}

// Whether path lies somewhere below dir (by name: neither needs to exist yet).
bool inside(const std::string& dir, const std::string& path) {
  const auto d = normal(dir), f = normal(path);
  const auto [end, _] = std::mismatch(d.begin(), d.end(), f.begin(), f.end());
  return end == d.end() && f != d;
}

bool same_file(const std::string& a, const std::string& b) {
  return normal(a) == normal(b);
}

void make_out_dir(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir))
    throw OutputSetupError(dir + ": cannot create directory: " +
                           (ec ? ec.message() : std::string("a file of that name exists")));
}

// stats.json of a run stopped by an output failure: nothing in it claims success.
std::string output_error_json(const Checked& c, const uavwarp::OutputFailure& f) {
  const nlohmann::json j = {
      {"status", "output_error"},
      {"model", std::string(c.model->name())},
      {"mode", std::string(uavwarp::to_string(c.options.mode))},
      {"seed", c.options.seed},
      {"end_time", c.options.end_time},
      {"error", {{"file", f.file}, {"offset", f.offset}, {"message", f.message()}}},
  };
  return j.dump(2) + "\n";
}

void print_summary(const uavwarp::RunStats& s) {
  std::printf("%s: %llu events committed in %.3f s (%.0f committed events/s)\n", s.model.c_str(),
              static_cast<unsigned long long>(s.events_committed), s.wall_seconds,
              s.committed_events_per_second);
  std::printf("  mode %s, %u thread%s, %u LP%s, efficiency %.4f\n",
              std::string(uavwarp::to_string(s.mode)).c_str(), s.threads, s.threads == 1 ? "" : "s",
              s.lps, s.lps == 1 ? "" : "s", s.efficiency);
  if (s.realtime > 0)
    std::printf(
        "  paced at %g x real time: committed time behind the clock by %.3g at most, "
        "%.3g on average\n",
        s.realtime, s.lag_max, s.lag_mean);
  std::printf("  fingerprint %s\n", uavwarp::to_hex(s.fingerprint).c_str());
}

// --check-determinism: the same config built afresh for each of the check's runs.
int check_determinism(const Args& a, std::span<const uavwarp::ModelFactory> models) {
  Checked c = check(a, models);
  const auto report = uavwarp::check_determinism(
      [&] { return uavwarp::make_model(models, c.config, c.options); }, c.options);
  std::fputs(report.describe().c_str(), stdout);
  return report.passed() ? 0 : 3;
}

// Across processes every one must run the same thing: the effective configuration (every key,
// the flags included, as `validate` lists it) and the options it gave, compared at start-up.
void check_same_everywhere(uavwarp::Interconnect& ranks, const Checked& c) {
  const auto& o = c.options;
  uavwarp::Digest d;
  const std::string listing = c.config.listing();
  d.add_bytes(std::as_bytes(std::span(listing)))
      .add(static_cast<std::uint64_t>(o.mode))
      .add(std::uint64_t{o.threads})
      .add(std::uint64_t{o.lps})
      .add(o.seed)
      .add(o.end_time);
  if (ranks.agree(d.value())) return;
  g_failed_everywhere = true;
  throw ConfigError("the " + std::to_string(ranks.size()) +
                    " processes of this run do not agree on the configuration (this one's digest "
                    "is " +
                    uavwarp::to_hex(d.value()) +
                    "): every process must read the same file with the same options");
}

// A run to resume (uavwarp resume): its checkpoint directory, manifest and checkpoint.
struct ResumeFrom {
  std::string dir;
  uwckpt::Manifest manifest;
  uwckpt::Found found;
};

// Where the checkpoints of this run go (empty: it writes none). A fresh run refuses a directory
// that holds another run's checkpoints, or this run's (resume those instead): both checked before
// anything is created.
std::string checkpoint_dir(const Args& a, const Checked& c, const ResumeFrom* from) {
  if (from != nullptr) return from->dir;
  if (!(c.options.checkpoint_every > 0)) return {};
  std::string dir = c.checkpoint_dir;
  if (dir.empty()) {
    if (a.out_dir.empty())
      throw ConfigError(
          "checkpoint.every: needs --checkpoint-dir DIR (checkpoint.dir), or --out DIR for "
          "DIR/checkpoints");
    dir = a.out_dir + "/checkpoints";
  }
  const auto m = uwckpt::read_manifest(dir);
  if (!m) return dir;
  const std::uint64_t digest = uwckpt::config_digest(c.config.listing());
  if (m->config_digest != digest)
    throw ConfigError(dir + " holds the checkpoints of another run (" + uwckpt::manifest_path(dir) +
                      "): choose another --checkpoint-dir, or remove it");
  if (!uwckpt::list_checkpoints(dir).empty())
    throw ConfigError(dir +
                      " holds checkpoints of this run already: continue it with 'uavwarp "
                      "resume " +
                      dir + "', or remove them to start over");
  return dir;
}

int execute(const Args& a, Checked& c, const ResumeFrom* from) {
  c.options.progress = !a.quiet;
  c.options.profile_path = a.profile;
  c.options.message_log_path = a.message_log;
  // Across processes rank 0 delivers every committed record and writes every file; the others
  // run their share and create nothing.
  const bool root = g_ranks == nullptr || g_ranks->rank() == 0;
  const std::string ckpt_dir = checkpoint_dir(a, c, from);
  if (g_ranks != nullptr) {
    // Across processes the twin runs on rank 0 before anything else: beside the run it would take
    // a core from another rank, and after the start-up check the other ranks would wait for it
    // inside the run, where the GVT watchdog counts. Here they wait in the check's collective.
    if (root) c.model->prepare(c.options, uavwarp::Model::Auxiliary::before);
    check_same_everywhere(*g_ranks, c);
    if (c.options.mode != uavwarp::Mode::optimistic) {  // before any output exists
      g_failed_everywhere = true;                       // every process has the same mode
      throw RunError("a run across " + std::to_string(g_ranks->size()) +
                     " processes needs optimistic mode ('" +
                     std::string(uavwarp::to_string(c.options.mode)) +
                     "' runs in one process: start it without mpirun, or with -np 1)");
    }
    c.options.interconnect = g_ranks;
  }

  // SIGINT or SIGTERM stops a run cleanly; across processes, to any of them: the processes agree
  // on a cut through the GVT rounds (and write a checkpoint there, with checkpoints on).
  catch_interrupts();
  c.options.interrupt = &g_interrupt;

  // Auxiliary runs (the UAV model's target-free twin) before any output exists, so that their
  // failure leaves nothing behind; or, with a core free, beside the run (a failure then ends the
  // run as a model error does).
  if (g_ranks == nullptr) {
    try {
      c.model->prepare(c.options, uavwarp::Model::Auxiliary::beside);
    } catch (const RunError&) {
      if (!g_interrupt.load()) throw;
      std::fprintf(stderr, "uavwarp: interrupted (%s) before the run started: nothing written\n",
                   interrupt_name());
      return interrupted_exit_code();
    }
  }
  if (!root) {
    // Interrupted, this process says nothing and ends with 0: rank 0 reports, and a non-zero exit
    // here would have mpirun end rank 0 while it writes the results.
    uavwarp::run(*c.model, c.options);
    return 0;
  }

  std::vector<std::unique_ptr<PendingResultFile>> stats_files;
  try {
    // A --stats-json outside the output directory first: if the directory then fails, the file
    // is removed and nothing is left. One inside it (e.g. OUT/stats.json) can only be created once
    // the directory exists.
    const bool in_out =
        !a.stats_json.empty() && !a.out_dir.empty() && inside(a.out_dir, a.stats_json);
    if (!a.stats_json.empty() && !in_out)
      stats_files.push_back(std::make_unique<PendingResultFile>(a.stats_json));
    if (!a.out_dir.empty()) {
      make_out_dir(a.out_dir);
      const std::string own = a.out_dir + "/stats.json";
      stats_files.push_back(std::make_unique<PendingResultFile>(own));
      if (in_out && !same_file(a.stats_json, own))
        stats_files.push_back(std::make_unique<PendingResultFile>(a.stats_json));
    }
    if (!ckpt_dir.empty() && from == nullptr) {
      make_out_dir(ckpt_dir);
      uwckpt::Manifest m;
      m.version = uavwarp::kVersion;
      m.model = std::string(c.model->name());
      m.config = c.config.listing();
      m.config_digest = uwckpt::config_digest(m.config);
      const auto abs = [](const std::string& p) { return p.empty() ? p : normal(p).string(); };
      m.out_dir = abs(a.out_dir);
      m.stats_json = abs(a.stats_json);
      m.profile = abs(a.profile);
      m.message_log = abs(a.message_log);
      uwckpt::write_manifest(ckpt_dir, m);
    }
  } catch (const OutputSetupError&) {
    throw;
  } catch (const uavwarp::OutputError&) {
    throw;
  } catch (const std::exception& e) {
    throw OutputSetupError(e.what());
  }

  std::optional<uwckpt::Writer> writer;
  if (!ckpt_dir.empty()) {
    uavwarp::CheckpointHeader h;
    h.format = uavwarp::kCheckpointFormat;
    h.version = uavwarp::kVersion;
    h.model = std::string(c.model->name());
    h.config_digest =
        from != nullptr ? from->manifest.config_digest : uwckpt::config_digest(c.config.listing());
    h.end_time = c.options.end_time;
    writer.emplace(ckpt_dir, h, c.checkpoint_keep,
                   from != nullptr ? from->found.header.sequence + 1 : 1);
    c.options.on_checkpoint = [w = &*writer](const uavwarp::Checkpoint& cp) { (*w)(cp); };
  }
  if (from != nullptr) c.options.resume = &from->found.checkpoint;

  // The live view: the kernel's figures and the model's committed picture, twice a second, from
  // the thread that delivers committed output (so the picture is of what is committed).
  std::unique_ptr<uavwarp::view::LiveView> live;
  if (a.serve >= 0) {
    try {
      live = std::make_unique<uavwarp::view::LiveView>(a.serve);
    } catch (const std::runtime_error& e) {
      throw OutputSetupError(e.what());
    }
    std::fprintf(stderr, "uavwarp: live view at http://127.0.0.1:%d/\n", live->port());
    const uavwarp::RunOptions& o = c.options;
    c.options.on_live = [&live, &c, &o](const uavwarp::LiveReport& r) {
      nlohmann::json k = {{"model", std::string(c.model->name())},
                          {"mode", std::string(uavwarp::to_string(o.mode))},
                          {"threads", o.threads},
                          {"end_time", o.end_time},
                          {"realtime", o.realtime},
                          {"wall_seconds", r.wall_seconds},
                          {"gvt", r.gvt},
                          {"committed", r.committed},
                          {"processed", r.processed},
                          {"lag", r.lag},
                          {"lag_max", r.lag_max}};
      k["lp_rollbacks"] =
          r.lp_rollbacks != nullptr ? nlohmann::json(*r.lp_rollbacks) : nlohmann::json::array();
      live->update(k, c.model->live_state());
    };
  }

  try {
    try {
      // A file it cannot create: OutputError, handled below. Resuming, each file is cut back to
      // the checkpoint's position (CheckpointError when it is not the file the checkpoint knew).
      if (from != nullptr)
        c.model->resume_outputs(a.out_dir, from->found.checkpoint.model_outputs);
      else
        c.model->open_outputs(a.out_dir);
    } catch (const uavwarp::OutputError&) {
      throw;
    } catch (const uavwarp::CheckpointError&) {
      throw;
    } catch (const std::exception& e) {
      throw OutputSetupError(e.what());
    }
    uavwarp::RunStats stats = uavwarp::run(*c.model, c.options);
    stats.twin_wall_seconds = c.model->auxiliary_wall_seconds();
    const std::string json = uavwarp::stats_json(stats);
    if (live) {  // the end, as the run's statistics say it
      nlohmann::json k = nlohmann::json::parse(json);
      k["gvt"] = stats.interrupted ? stats.gvt_reached : stats.end_time;
      k["committed"] = stats.events_committed;
      k["processed"] = stats.events_processed;
      k["lag"] = 0.0;
      nlohmann::json per = nlohmann::json::array();
      for (const auto& l : stats.per_lp) per.push_back(l.rollbacks);
      k["lp_rollbacks"] = per;
      k.erase("per_lp");
      live->update(k, c.model->live_state());
      live->finish(stats.interrupted ? "interrupted" : "complete");
    }
    if (!stats.interrupted) c.model->after_run(stats);  // (its summary is of a whole run)
    c.model->output_status().throw_if_failed();
    for (auto& f : stats_files) f->commit(json);
    if (!a.quiet) print_summary(stats);
    if (stats.interrupted) {
      if (writer && !writer->last_path().empty())
        std::fprintf(stderr,
                     "uavwarp: interrupted (%s) at simulated time %.17g of %.17g: checkpoint "
                     "written to %s; the output files hold every event committed before it, and "
                     "stats.json says \"status\": \"interrupted\"; continue with: uavwarp resume "
                     "%s\n",
                     interrupt_name(), stats.gvt_reached, stats.end_time,
                     writer->last_path().c_str(), ckpt_dir.c_str());
      else
        std::fprintf(stderr,
                     "uavwarp: interrupted (%s) at simulated time %.17g of %.17g: the output "
                     "files hold every event committed before it, and stats.json says "
                     "\"status\": \"interrupted\"; no checkpoint was written (--checkpoint-every "
                     "makes a run resumable), so to finish, run it again\n",
                     interrupt_name(), stats.gvt_reached, stats.end_time);
      g_failed_everywhere = true;  // every process knows: no MPI_Abort for this exit status
      return interrupted_exit_code();
    }
  } catch (const uavwarp::OutputError& e) {
    // Say what happened where there is room; a stats file that cannot be written either is left
    // absent, never half-written.
    const std::string json = output_error_json(c, e.failure());
    for (auto& f : stats_files) {
      try {
        f->commit(json);
      } catch (const uavwarp::OutputError&) {
      }
    }
    throw;
  }
  return 0;
}

int run(const Args& a, std::span<const uavwarp::ModelFactory> models) {
  if (a.check_determinism) {
    if (g_ranks != nullptr)
      throw UsageError("--check-determinism runs in one process: start it without mpirun");
    return check_determinism(a, models);
  }
  Checked c = check(a, models);
  return execute(a, c, nullptr);
}

// uavwarp resume DIR [--threads T] [--lps K] [--mode M] [--quiet]
int resume(int argc, char** argv, std::span<const uavwarp::ModelFactory> models) {
  std::string dir;
  Args a;
  a.command = "resume";
  CLI::App app(
      "Continue a run from the newest good checkpoint in DIR (its --checkpoint-dir, or the "
      "output directory holding checkpoints/): the output files are cut back to the "
      "checkpoint's positions and appended to, and come out as those of a run never stopped.",
      "uavwarp resume");
  app.footer(kExitStatus);
  app.add_option("DIR", dir, "the checkpoint directory, or the run's output directory")->required();
  for (const KeyFlag& f : kKeyFlags) {
    const std::string flag = f.flag;
    if (flag == "--mode" || flag == "--threads" || flag == "--lps") add_key_flag(app, a, f);
  }
  app.add_flag("--quiet", a.quiet, "no progress line and no summary");
  if (uwcli::parse(app, argc, argv)) return 0;
  uwcli::require_path(dir, "DIR", app);

  ResumeFrom from;
  from.dir = dir;
  auto m = uwckpt::read_manifest(dir);
  if (!m) {
    const std::string inner = (std::filesystem::path(dir) / "checkpoints").string();
    m = uwckpt::read_manifest(inner);
    if (!m)
      throw uavwarp::CheckpointError(dir +
                                     ": not a checkpoint directory (no run.json here or in "
                                     "checkpoints/): a run writes one with --checkpoint-every");
    from.dir = inner;
  }
  from.manifest = std::move(*m);
  Checked c = check(Config::parse(from.manifest.config, uwckpt::manifest_path(from.dir)),
                    a.overrides, models);
  if (c.model->name() != from.manifest.model)
    throw uavwarp::CheckpointError(uwckpt::manifest_path(from.dir) + ": a run of model '" +
                                   from.manifest.model + "', and its configuration builds '" +
                                   std::string(c.model->name()) + "'");
  // Across processes rank 0 reads the checkpoint and hands it to the others (the kernel does):
  // only it looks at the checkpoint files, sets damaged ones aside and writes new ones.
  if (g_ranks != nullptr && g_ranks->rank() != 0) {
    a.out_dir = from.manifest.out_dir;
    a.stats_json = from.manifest.stats_json;
    a.profile = from.manifest.profile;
    a.message_log = from.manifest.message_log;
    return execute(a, c, &from);
  }
  from.found = uwckpt::newest_good(from.dir, from.manifest);
  for (std::size_t i = 0; i < from.found.skipped.size(); ++i) {
    // Set aside, so that the checkpoints this run writes are the newest.
    const std::string& bad = from.found.skipped[i];
    std::error_code ec;
    std::filesystem::rename(bad, bad + ".bad", ec);
    std::fprintf(stderr, "uavwarp: warning: %s; set aside as %s.bad\n",
                 from.found.reasons[i].c_str(), bad.c_str());
  }
  // What a killed run was writing when it died (NAME.tmp.PID) is never read: cleared away.
  uavwarp::remove_stale_temporaries(from.dir);
  if (!from.manifest.out_dir.empty()) uavwarp::remove_stale_temporaries(from.manifest.out_dir);
  a.out_dir = from.manifest.out_dir;
  a.stats_json = from.manifest.stats_json;
  a.profile = from.manifest.profile;
  a.message_log = from.manifest.message_log;
  if (!a.quiet)
    std::fprintf(stderr, "uavwarp: resuming from %s (simulated time %.17g of %.17g)\n",
                 from.found.path.c_str(), from.found.header.time, c.options.end_time);
  return execute(a, c, &from);
}

// uavwarp validate OUTDIR: whether the run that wrote OUTDIR is complete. 0 when it is, 1 when
// it is not (interrupted, killed, or stopped by an output failure).
int describe_run_dir(const std::string& dir) {
  const std::string stats = (std::filesystem::path(dir) / "stats.json").string();
  const std::string ckpt = (std::filesystem::path(dir) / "checkpoints").string();
  std::optional<uwckpt::Manifest> manifest;
  try {
    manifest = uwckpt::read_manifest(ckpt);
  } catch (const uavwarp::CheckpointError&) {
  }
  const bool resumable = manifest && !uwckpt::list_checkpoints(ckpt).empty();
  const std::string how = resumable ? "; continue it with: uavwarp resume " + ckpt : std::string();
  std::error_code ec;
  if (!std::filesystem::exists(stats, ec)) {
    if (!resumable && !manifest)
      throw ConfigError(dir +
                        ": neither a configuration file nor a run's output directory (no "
                        "stats.json)");
    std::printf("%s: an unfinished run (no stats.json: still running, or killed)%s\n", dir.c_str(),
                how.c_str());
    return 1;
  }
  nlohmann::json j;
  try {
    std::ifstream in(stats);
    j = nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    throw ConfigError(stats + ": not readable as JSON (" + e.what() + ")");
  }
  const std::string status = j.value("status", std::string());
  if (status == "complete") {
    std::printf("%s: a complete run (model %s, mode %s, end time %.17g, fingerprint %s)\n",
                dir.c_str(), j.value("model", std::string("?")).c_str(),
                j.value("mode", std::string("?")).c_str(), j.value("end_time", 0.0),
                j.value("fingerprint", std::string("?")).c_str());
    return 0;
  }
  if (status == "interrupted") {
    std::printf(
        "%s: an interrupted run, stopped at simulated time %.17g of %.17g: its files hold "
        "every event committed before then%s\n",
        dir.c_str(), j.value("gvt_reached", 0.0), j.value("end_time", 0.0),
        how.empty() ? "; it wrote no checkpoint, so run it again to finish" : how.c_str());
    return 1;
  }
  if (status == "output_error") {
    std::printf("%s: a run stopped by an output failure: %s%s\n", dir.c_str(),
                j.contains("error") ? j["error"].value("message", std::string("?")).c_str() : "?",
                how.c_str());
    return 1;
  }
  throw ConfigError(stats + ": unknown status '" + status + "'");
}

int dispatch(int argc, char** argv, std::span<const uavwarp::ModelFactory> models,
             std::span<const uavwarp::Subcommand> extra) {
  std::string expected = "expected 'run', 'validate', 'resume', ";
  for (const auto& x : extra) expected += "'" + x.name + "', ";
  expected += "'compare' or 'view' (see 'uavwarp --help')";
  if (argc < 2) throw UsageError("missing subcommand: " + expected);
  const std::string_view command = argv[1];
  if (command == "--help" || command == "-h" || command == "help") {
    std::fputs(help_text(extra).c_str(), stdout);
    return 0;
  }
  if (command == "--version") {
    std::printf("uavwarp %s\n", uavwarp::kVersion);
    return 0;
  }
  if (command[0] == '-')
    throw UsageError("missing subcommand before '" + std::string(command) + "': " + expected);
  if (command == "resume") return resume(argc - 1, argv + 1, models);
  if (command != "run" && command != "validate")
    throw UsageError("unknown subcommand '" + std::string(command) + "' (see 'uavwarp --help')");
  const auto a = parse_args(argc - 1, argv + 1);
  if (!a) return 0;
  if (a->command == "validate") {
    std::error_code ec;
    if (std::filesystem::is_directory(a->config, ec)) return describe_run_dir(a->config);
    const Checked c = check(*a, models);
    std::fputs(c.config.listing().c_str(), stdout);
    return 0;
  }
  return run(*a, models);
}

int fail(int code, const char* message) {
  std::fflush(stdout);
  if (g_ranks != nullptr)
    std::fprintf(stderr, "uavwarp: error: [rank %u of %u] %s\n", g_ranks->rank(), g_ranks->size(),
                 message);
  else
    std::fprintf(stderr, "uavwarp: error: %s\n", message);
  std::fflush(stderr);
  return code;
}

}  // namespace

namespace {

int one_process(int argc, char** argv, std::span<const uavwarp::ModelFactory> models,
                std::span<const uavwarp::Subcommand> extra);

// `mpirun -np R uavwarp run ...`: MPI for the whole run, and a failure on one process ends
// every one with its exit status (MPI_Abort), unless every process knows of it already.
int across_processes(const uavwarp::mpi::Launch& l, int argc, char** argv,
                     std::span<const uavwarp::ModelFactory> models,
                     std::span<const uavwarp::Subcommand> extra) {
#if UAVWARP_HAVE_MPI
  if (argc < 2 || (std::string_view(argv[1]) != "run" && std::string_view(argv[1]) != "resume"))
    return fail(2,
                "under an MPI launcher only 'uavwarp run CONFIG ...' and 'uavwarp resume DIR' are "
                "available (the other subcommands run in one process: start them without "
                "mpirun)");
  std::optional<uavwarp::mpi::Session> session;
  try {
    session.emplace(argc, argv);
  } catch (const std::exception& e) {
    return fail(3, e.what());
  }
  if (const unsigned n = session->interconnect().size(); n != static_cast<unsigned>(l.size)) {
    const std::string msg = "started as rank " + std::to_string(l.rank) + " of " +
                            std::to_string(l.size) + " by an MPI launcher, but MPI sees " +
                            std::to_string(n) +
                            " process(es): start it with the mpirun of the MPI it was built with";
    fail(3, msg.c_str());
    if (n > 1) session->interconnect().abort(3);
    return 3;
  }
  g_ranks = &session->interconnect();
  const int status = one_process(argc, argv, models, extra);
  if (status != 0 && !g_failed_everywhere) g_ranks->abort(status);
  g_ranks = nullptr;
  return status;
#else
  (void)argv;
  (void)models;
  (void)extra;
  if (argc < 0) return 2;
  const std::string msg = "started as rank " + std::to_string(l.rank) + " of " +
                          std::to_string(l.size) +
                          " by an MPI launcher, but this build has no MPI (configure with "
                          "-DUAVWARP_MPI=ON, libopenmpi-dev installed); start it without mpirun, "
                          "or with -np 1";
  return fail(3, msg.c_str());
#endif
}

}  // namespace

int uavwarp::cli_main(int argc, char** argv, std::span<const ModelFactory> models,
                      std::span<const Subcommand> extra) {
  if (const uavwarp::mpi::Launch l = uavwarp::mpi::launched(); l.size > 1)
    return across_processes(l, argc, argv, models, extra);
  return one_process(argc, argv, models, extra);
}

namespace {

int one_process(int argc, char** argv, std::span<const uavwarp::ModelFactory> models,
                std::span<const uavwarp::Subcommand> extra) {
  // Past a file-size limit a write then fails with EFBIG, which is reported and leaves the files
  // consistent, instead of the signal killing the process mid-record.
  ::signal(SIGXFSZ, SIG_IGN);
  if (argc >= 2) {
    const std::string_view command = argv[1];
    for (const auto& x : extra)
      if (command == x.name) return x.main(argc - 1, argv + 1);
    if (command == "compare") return compare_main(argc - 1, argv + 1, models);
    if (command == "view") return uavwarp::view::view_main(argc - 1, argv + 1);
  }
  try {
    return dispatch(argc, argv, models, extra);
  } catch (const UsageError& e) {
    return fail(2, e.what());
  } catch (const ConfigError& e) {
    return fail(2, e.what());
  } catch (const uavwarp::CheckpointError& e) {
    return fail(2, e.what());
  } catch (const RunError& e) {
    return fail(3, e.what());
  } catch (const OutputSetupError& e) {
    return fail(1, e.what());
  } catch (const uavwarp::OutputError& e) {
    return fail(1, e.what());
  } catch (const std::bad_alloc&) {
    return fail(1, "out of memory");
  } catch (const std::exception& e) {
    return fail(1, e.what());
  } catch (...) {
    return fail(1, "unexpected failure");
  }
}

}  // namespace
