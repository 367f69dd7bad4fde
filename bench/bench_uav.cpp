// UAV bench driver: runs the scenarios of configs/ (paper, large) in each mode, thread count and
// LP count, and prints median throughput against the sequential run of the same scenario, with
// where the optimistic runs' rollbacks come from. Not Google Benchmark, for bench_phold's reasons:
// a run takes seconds, and the figures of merit are ratios between runs.
//
// A scenario is built exactly as `uavwarp run configs/NAME.toml` builds it: the config reader,
// the --set overrides, read_run_options, the model registry, prepare(), open_outputs(), run().
// No output directory is given, so the model writes no files. The target-free twin (the MNT of
// the scenario) runs once per scenario in its own child, and every run gets its result as
// metrics.mnt, as `uavwarp sweep` does: the committed events and the fingerprint are the same
// (the twin only sets the metrics), the kernel's wall time never included prepare() anyway, and
// this keeps the twin out of every run's peak RSS and off the bench's clock.
//
// Every repetition runs in a forked child, as in bench_phold: peak RSS is then that run's own,
// and a crash or a --timeout becomes a FAILED row instead of ending the bench.

#include <algorithm>
#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "driver.hpp"
#include "registry.hpp"
#include "uav/uav_model.hpp"
#include "uavwarp/config.hpp"
#include "uavwarp/digest.hpp"
#include "uavwarp/run.hpp"

namespace {

using namespace uavwarp;
using bench::median;
using bench::parse_modes;
using bench::parse_uints;

using Overrides = std::vector<std::pair<std::string, std::string>>;  // (assignment, origin)

struct Options {
  std::vector<std::string> scenarios;
  std::string configs;
  std::vector<unsigned> threads{2}, lps{2, 8, 32, 128};
  std::vector<Mode> modes{Mode::sequential, Mode::lockstep, Mode::optimistic};
  int reps = 3;
  std::optional<double> end_time;
  Overrides sets;
  std::string csv;
  unsigned timeout = 0;  // seconds per run; 0 = none
};

// Rollbacks of one message type, as the child reports them (plain data: it goes through a pipe).
struct Cause {
  char type[40];
  std::uint64_t primary, secondary;
};
constexpr std::size_t kMaxCauses = 64;

// One child's result.
struct Sample {
  bool ok = false;
  unsigned threads = 0, lps = 0, chi = 0;
  std::uint64_t committed = 0, processed = 0, rolled_back = 0, rollbacks = 0;
  std::uint64_t fingerprint = 0, gvt_violations = 0;
  double evps = 0, wall = 0, efficiency = 0, rss_mb = 0;
  double lp_rb_median = 0, lp_rb_mean = 0, lp_rb_max = 0;  // per-LP rollbacks
  double mnt = 0;                                          // the twin's MNT (twin jobs only)
  unsigned n_causes = 0;
  bool causes_truncated = false;
  Cause causes[kMaxCauses] = {};
  char error[240] = {};
};

// One table row: medians over the repetitions of one configuration.
struct Row {
  std::string scenario, mode, note;
  std::string chi = "-";  // "-": not optimistic; "auto": adaptive (χ = 0)
  unsigned threads = 0, lps = 0;
  double evps = 0, wall = 0, efficiency = 0, rollbacks = 0, rolled_back = 0, processed = 0;
  double rb_share = 0, rb_per_kev = 0, rss_mb = 0;
  double lp_rb_median = 0, lp_rb_mean = 0, lp_rb_max = 0;
  double lp_spread = 0;                          // max / median; 0: no median to divide by
  double ratio = 0, mem_ratio = 0;               // vs sequential; 0 = no baseline
  std::uint64_t committed = 0, fingerprint = 0;  // committed 0: the configuration failed
  std::vector<std::pair<std::string, std::pair<double, double>>> causes;  // type, (prim, sec)
};

[[noreturn]] void usage(const std::string& why) {
  std::fprintf(stderr,
               "bench_uav: %s\nusage: bench_uav [--scenario NAME]... [--configs DIR] "
               "[--modes LIST] [--threads LIST]\n  [--lps LIST] [--reps R] [--end-time X] "
               "[--set KEY=VALUE]... [--csv FILE] [--timeout S] [--quick]\n",
               why.c_str());
  std::exit(2);
}

// The source tree's configs/, found from this file's own path (the bench runs from anywhere).
std::string default_configs() {
  return (std::filesystem::path(__FILE__).parent_path().parent_path() / "configs").string();
}

std::string config_path(const Options& o, const std::string& scenario) {
  return o.configs + "/" + scenario + ".toml";
}

Options parse(int argc, char** argv) {
  Options o;
  o.configs = default_configs();
  std::optional<int> reps;
  bool quick = false, lps_given = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage(a + " needs a value");
      return argv[++i];
    };
    if (a == "--scenario")
      o.scenarios.push_back(value());
    else if (a == "--configs")
      o.configs = value();
    else if (a == "--threads")
      o.threads = parse_uints(value(), usage);
    else if (a == "--lps")
      o.lps = parse_uints(value(), usage), lps_given = true;
    else if (a == "--modes")
      o.modes = parse_modes(value(), usage);
    else if (a == "--reps")
      reps = static_cast<int>(parse_uints(value(), usage).at(0));
    else if (a == "--end-time")
      o.end_time = std::strtod(value().c_str(), nullptr);
    else if (a == "--set")
      o.sets.emplace_back(value(), "--set");
    else if (a == "--csv")
      o.csv = value();
    else if (a == "--timeout")
      o.timeout = parse_uints(value(), usage).at(0);
    else if (a == "--quick")
      quick = true;
    else
      usage("unknown argument: " + a);
  }
  // --quick supplies defaults only: explicit --reps, --end-time or --lps win whatever the order.
  o.reps = reps.value_or(quick ? 1 : 3);
  if (quick && !o.end_time) o.end_time = 1000.0;
  if (quick && !lps_given) o.lps = {2, 8};
  if (o.reps < 1 || (o.end_time && !(*o.end_time > 0))) usage("--reps and --end-time must be > 0");
  if (o.scenarios.empty()) o.scenarios = {"paper"};
  // Every scenario and override is checked before the first run, so that a typo fails at once,
  // not minutes in.
  for (const std::string& s : o.scenarios) {
    const std::string path = config_path(o, s);
    if (!std::filesystem::is_regular_file(path))
      usage("no scenario '" + s + "': " + path + " not found (see --configs)");
  }
  return o;
}

// The overrides of one run, in the order the CLI applies its flags: the user's, then the bench's.
Overrides overrides_for(const Options& o, const Overrides& extra) {
  Overrides out = o.sets;
  if (o.end_time) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "run.end_time=%.17g", *o.end_time);
    out.emplace_back(buf, "--end-time");
  }
  out.insert(out.end(), extra.begin(), extra.end());
  return out;
}

// What the child does: build the scenario as the CLI does and run it, or only its twin.
void child_work(const std::string& path, const Overrides& ov, bool twin, Sample& s) {
  Config config = Config::load(path);
  for (const auto& [assignment, origin] : ov) config.set(assignment, origin);
  RunOptions opt = read_run_options(config);
  opt.progress = false;
  auto model = models::make_model(config, opt);
  config.check_unknown();
  model->prepare(opt);  // the twin; a no-op in a run, which has metrics.mnt
  if (twin) {
    if (auto* uav = dynamic_cast<uav::UavModel*>(model.get())) s.mnt = uav->metrics().mnt;
    s.ok = true;
    return;
  }
  model->open_outputs("");  // no directory: the model writes nothing
  const RunStats st = run(*model, opt);
  model->after_run(st);
  s.ok = true;
  s.threads = st.threads, s.lps = st.lps, s.chi = opt.checkpoint_interval;
  s.committed = st.events_committed, s.processed = st.events_processed;
  s.rolled_back = st.events_rolled_back, s.rollbacks = st.rollbacks;
  s.fingerprint = st.fingerprint, s.gvt_violations = st.gvt_violations;
  s.evps = st.committed_events_per_second, s.wall = st.wall_seconds;
  s.efficiency = st.efficiency, s.rss_mb = st.peak_rss_mb;
  std::vector<double> per_lp;
  for (const LpStats& l : st.per_lp) per_lp.push_back(static_cast<double>(l.rollbacks));
  if (!per_lp.empty()) {
    std::sort(per_lp.begin(), per_lp.end());
    const std::size_t n = per_lp.size();
    s.lp_rb_median = n % 2 ? per_lp[n / 2] : 0.5 * (per_lp[n / 2 - 1] + per_lp[n / 2]);
    s.lp_rb_max = per_lp.back();
    double sum = 0;
    for (double v : per_lp) sum += v;
    s.lp_rb_mean = sum / static_cast<double>(n);
  }
  for (const RollbackCause& c : st.rollback_causes) {
    if (s.n_causes == kMaxCauses) {
      s.causes_truncated = true;
      break;
    }
    Cause& d = s.causes[s.n_causes++];
    std::snprintf(d.type, sizeof d.type, "%s", c.type.c_str());
    d.primary = c.primary, d.secondary = c.secondary;
  }
}

// Runs one job in a child process and returns what it reported.
Sample run_once(const std::string& path, const Overrides& ov, bool twin, unsigned timeout) {
  return bench::run_in_child<Sample>(timeout, [&](Sample& s) { child_work(path, ov, twin, s); });
}

// One configuration of a scenario, and the samples of its repetitions so far.
struct Config {
  Mode mode;
  unsigned threads, lps;
  Overrides ov;
  std::vector<Sample> samples;
  std::string error;  // the first failure ends a configuration (the rest would fail too)
};

// Runs R rounds of every configuration, one repetition of each per round (as bench_phold does),
// so that a drift in the machine's speed hits every configuration alike instead of the ones that
// happened to run during it.
void run_interleaved(const std::string& scenario, std::vector<Config>& configs, const Options& o) {
  for (int i = 0; i < o.reps; ++i)
    for (Config& c : configs) {
      if (!c.error.empty()) continue;
      const Sample s = run_once(config_path(o, scenario), c.ov, false, o.timeout);
      if (!s.ok)
        c.error = s.error;
      else
        c.samples.push_back(s);
    }
}

std::vector<double> evps_of(const Config& c) {
  std::vector<double> v;
  for (const Sample& s : c.samples) v.push_back(s.evps);
  return v;
}

// The medians of one configuration's repetitions.
Row summarize(const std::string& scenario, const Config& cfg) {
  Row r;
  r.scenario = scenario, r.mode = to_string(cfg.mode), r.threads = cfg.threads, r.lps = cfg.lps;
  if (!cfg.error.empty()) {
    r.note = cfg.error, r.committed = 0;
    return r;
  }
  const std::size_t reps = cfg.samples.size();
  std::vector<double> evps, wall, eff, rb, rolled, processed, share, per_kev, lp_med, lp_mean,
      lp_max, spread;
  // Per type (in the kernel's order, type id; a type first seen in a later repetition comes last),
  // its counts in each repetition; a type missing from a repetition had no rollbacks in it.
  std::vector<std::pair<std::string, std::vector<std::pair<double, double>>>> causes;
  for (std::size_t i = 0; i < reps; ++i) {
    const Sample& s = cfg.samples[i];
    if (i > 0 && s.fingerprint != r.fingerprint) r.note += "fingerprint differs between reps; ";
    if (s.gvt_violations > 0) r.note += "gvt_violations " + std::to_string(s.gvt_violations) + "; ";
    if (s.causes_truncated && i == 0) r.note += "more than 64 rollback causes; ";
    r.threads = s.threads, r.lps = s.lps, r.committed = s.committed, r.fingerprint = s.fingerprint;
    if (cfg.mode == Mode::optimistic) r.chi = s.chi ? std::to_string(s.chi) : "auto";
    const double p = static_cast<double>(s.processed), c = static_cast<double>(s.committed);
    evps.push_back(s.evps), wall.push_back(s.wall), eff.push_back(s.efficiency);
    rb.push_back(static_cast<double>(s.rollbacks));
    rolled.push_back(static_cast<double>(s.rolled_back)), processed.push_back(p);
    share.push_back(p > 0 ? static_cast<double>(s.rolled_back) / p : 0.0);
    per_kev.push_back(c > 0 ? 1000.0 * static_cast<double>(s.rollbacks) / c : 0.0);
    lp_med.push_back(s.lp_rb_median), lp_mean.push_back(s.lp_rb_mean);
    lp_max.push_back(s.lp_rb_max);
    if (s.lp_rb_median > 0) spread.push_back(s.lp_rb_max / s.lp_rb_median);
    for (unsigned k = 0; k < s.n_causes; ++k) {
      const Cause& cause = s.causes[k];
      auto it = std::find_if(causes.begin(), causes.end(),
                             [&](const auto& e) { return e.first == cause.type; });
      if (it == causes.end()) it = causes.insert(causes.end(), {cause.type, {}});
      it->second.resize(reps, {0.0, 0.0});
      it->second[i] = {static_cast<double>(cause.primary), static_cast<double>(cause.secondary)};
    }
    r.rss_mb = std::max(r.rss_mb, s.rss_mb);  // a peak: the worst repetition's
  }
  r.evps = median(evps), r.wall = median(wall), r.efficiency = median(eff);
  r.rollbacks = median(rb), r.rolled_back = median(rolled), r.processed = median(processed);
  r.rb_share = median(share), r.rb_per_kev = median(per_kev);
  r.lp_rb_median = median(lp_med), r.lp_rb_mean = median(lp_mean), r.lp_rb_max = median(lp_max);
  // max/median is defined only if the median LP rolled back in every repetition.
  r.lp_spread = spread.size() == reps ? median(spread) : 0.0;
  for (const auto& [type, v] : causes) {
    std::vector<double> prim, sec;
    for (const auto& [a, b] : v) prim.push_back(a), sec.push_back(b);
    r.causes.push_back({type, {median(prim), median(sec)}});
  }
  return r;
}

std::string causes_csv(const Row& r) {
  std::string out;
  for (const auto& [type, ps] : r.causes) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "%s%s:%.6g:%.6g", out.empty() ? "" : ";", type.c_str(), ps.first,
                  ps.second);
    out += buf;
  }
  return out;
}

// One row on stdout, and in the CSV file if there is one.
void report(const Row& r, std::FILE* csv, int reps) {
  if (csv) {
    std::fprintf(csv,
                 "%s,%s,%u,%u,%s,%d,%" PRIu64
                 ",%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,\"%s\",%.6g,%.6g,\"%s\"\n",
                 r.scenario.c_str(), r.mode.c_str(), r.threads, r.lps, r.chi.c_str(), reps,
                 r.committed, r.evps, r.wall, r.efficiency, r.rollbacks, r.rss_mb, r.ratio,
                 r.mem_ratio, r.note.c_str(), r.rolled_back, r.processed, causes_csv(r).c_str());
    std::fflush(csv);
  }
  if (r.committed == 0) {
    std::printf("%-8s %-10s %3u %4u %4s FAILED: %s\n", r.scenario.c_str(), r.mode.c_str(),
                r.threads, r.lps, r.chi.c_str(), r.note.c_str());
    return;
  }
  char ratio[16] = "-", mem[16] = "-";
  if (r.ratio > 0) std::snprintf(ratio, sizeof ratio, "%.3f", r.ratio);
  if (r.mem_ratio > 0) std::snprintf(mem, sizeof mem, "%.2f", r.mem_ratio);
  std::printf("%-8s %-10s %3u %4u %4s %8.3f %8.3f %7.2f %6.2f %7.2f %8.1f %6s %5s  %s\n",
              r.scenario.c_str(), r.mode.c_str(), r.threads, r.lps, r.chi.c_str(), r.wall,
              r.evps / 1e6, 100.0 * r.efficiency, 100.0 * r.rb_share, r.rb_per_kev, r.rss_mb, ratio,
              mem, r.note.c_str());
  std::fflush(stdout);
}

// Where each optimistic configuration's rollbacks come from, and how unevenly the LPs share them.
void print_causes(const Row& r) {
  if (r.committed == 0) return;
  std::printf("\nrollback causes: %s optimistic T=%u K=%u chi=%s (median over reps)\n",
              r.scenario.c_str(), r.threads, r.lps, r.chi.c_str());
  double total = 0;
  for (const auto& [type, ps] : r.causes) total += ps.first + ps.second;
  if (r.causes.empty()) {
    std::printf("  no rollbacks\n");
  } else {
    std::printf("  %-18s %12s %12s %7s\n", "type", "primary", "secondary", "share");
    for (const auto& [type, ps] : r.causes)
      std::printf("  %-18s %12.0f %12.0f %6.1f%%\n", type.c_str(), ps.first, ps.second,
                  total > 0 ? 100.0 * (ps.first + ps.second) / total : 0.0);
  }
  char spread[16] = "-";
  if (r.lp_spread > 0) std::snprintf(spread, sizeof spread, "%.2f", r.lp_spread);
  std::printf("  per-LP rollbacks: median %.0f, mean %.1f, max %.0f, max/median %s\n",
              r.lp_rb_median, r.lp_rb_mean, r.lp_rb_max, spread);
}

Overrides kernel_overrides(Mode mode, unsigned threads, unsigned lps) {
  Overrides ov{{"kernel.mode=" + std::string(to_string(mode)), "--mode"},
               {"kernel.threads=" + std::to_string(threads), "--threads"}};
  if (mode != Mode::sequential) ov.emplace_back("kernel.lps=" + std::to_string(lps), "--lps");
  return ov;
}

// The twin first (its MNT goes to every run), then sequential: every other row of the scenario is
// a ratio to it, and a fingerprint check against it.
void bench_scenario(const std::string& scenario, const Options& o, std::FILE* csv,
                    std::vector<Row>& optimistic_rows) {
  Overrides extra;
  const auto t0 = std::chrono::steady_clock::now();
  const Sample twin = run_once(config_path(o, scenario), overrides_for(o, {}), true, o.timeout);
  const double twin_wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!twin.ok) {
    std::printf("%-8s twin FAILED: %s\n", scenario.c_str(), twin.error);
    return;
  }
  if (twin.mnt > 0) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "metrics.mnt=%.17g", twin.mnt);
    extra.emplace_back(buf, "bench_uav twin");
    std::printf("# %s: %s, target-free twin MNT %.6g s (%.2f s, not timed)\n", scenario.c_str(),
                config_path(o, scenario).c_str(), twin.mnt, twin_wall);
  }
  auto wants = [&](Mode m) { return std::count(o.modes.begin(), o.modes.end(), m) > 0; };
  std::vector<Config> configs;
  auto add = [&](Mode mode, unsigned t, unsigned lps) {
    Overrides ov = extra;
    for (auto& k : kernel_overrides(mode, t, lps)) ov.push_back(k);
    configs.push_back({mode, t, lps, overrides_for(o, ov), {}, {}});
  };
  if (wants(Mode::sequential)) add(Mode::sequential, 1, 0);
  for (Mode mode : {Mode::lockstep, Mode::optimistic}) {
    if (!wants(mode)) continue;
    for (unsigned lps : o.lps)
      for (unsigned t : o.threads) add(mode, t, lps);
  }
  run_interleaved(scenario, configs, o);

  std::optional<Row> seq;
  const Config* seq_cfg = nullptr;
  for (const Config& c : configs) {
    Row r = summarize(scenario, c);
    if (c.mode == Mode::sequential) {
      r.lps = 1;
      report(r, csv, o.reps);
      if (r.committed > 0) seq = r, seq_cfg = &c;
      continue;
    }
    if (seq && r.committed > 0) {
      r.ratio = bench::paired_median(evps_of(c), evps_of(*seq_cfg));
      r.mem_ratio = r.rss_mb / seq->rss_mb;
      if (r.fingerprint != seq->fingerprint) r.note += "FINGERPRINT DIFFERS FROM SEQUENTIAL";
    }
    report(r, csv, o.reps);
    if (c.mode == Mode::optimistic) optimistic_rows.push_back(r);
  }
  // What `uavwarp run configs/NAME.toml --stats-json F` must report too: the same scenario.
  if (seq)
    std::printf("# %s: sequential fingerprint %s\n", scenario.c_str(),
                to_hex(seq->fingerprint).c_str());
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse(argc, argv);
  std::FILE* csv = o.csv.empty() ? nullptr : std::fopen(o.csv.c_str(), "w");
  if (!o.csv.empty() && csv == nullptr) std::perror(o.csv.c_str()), std::exit(2);
  if (csv)
    std::fputs(
        "load,mode,threads,lps,chi,reps,events_committed,committed_events_per_second,"
        "wall_seconds,efficiency,rollbacks,peak_rss_mb,ratio_vs_sequential,"
        "mem_vs_sequential,note,rolled_back,processed,rollback_causes\n",
        csv);
  std::printf(
      "bench_uav: median of %d reps; RSS_MB: worst rep; x_seq, mem_x: vs sequential; rb%%: "
      "rolled-back / processed events; rb/kev: rollbacks per 1000 committed events\n",
      o.reps);
  std::printf("%-8s %-10s %3s %4s %4s %8s %8s %7s %6s %7s %8s %6s %5s  %s\n", "scenario", "mode",
              "T", "K", "chi", "wall_s", "Mev/s", "eff%", "rb%", "rb/kev", "RSS_MB", "x_seq",
              "mem_x", "note");
  std::vector<Row> optimistic_rows;
  bench::print_core_speeds("before");
  for (const std::string& s : o.scenarios) bench_scenario(s, o, csv, optimistic_rows);
  bench::print_core_speeds("after");
  for (const Row& r : optimistic_rows) print_causes(r);
  if (csv) std::fclose(csv);
  return 0;
}
