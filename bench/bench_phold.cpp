// PHOLD bench driver: runs named PHOLD loads in each mode, thread count, LP count and checkpoint
// interval, and prints median throughput against the sequential run of the same load.
// Not Google Benchmark: one run takes seconds, and the figure of merit is a ratio between runs.
//
// Every repetition runs in a forked child, for two reasons: peak RSS (getrusage's high-water mark,
// which never goes down in a process) is then that run's own, and a run that crashes or hangs
// (--timeout) becomes a FAILED row instead of ending the whole bench.

#include <algorithm>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <string>
#include <vector>

#include "driver.hpp"
#include "phold/phold.hpp"
#include "uavwarp/run.hpp"

namespace {

using namespace uavwarp;
using bench::median;
using bench::parse_modes;
using bench::parse_uints;

struct Load {
  std::string name;
  phold::Params params;
  Time end_time = 400.0;
};

// The loads of the performance issue: the reference load and one-knob variations of it.
std::vector<Load> all_loads() {
  const phold::Params ref{};  // 16384 actors, 1 start event, remote 0.25, lookahead 0.1, mean 0.9
  auto with = [&](std::string name, auto edit) {
    Load l{std::move(name), ref};
    edit(l.params);
    return l;
  };
  return {
      {"reference", ref},
      with("remote0.1", [](auto& p) { p.remote = 0.1; }),
      with("remote0.5", [](auto& p) { p.remote = 0.5; }),
      with("remote1.0", [](auto& p) { p.remote = 1.0; }),
      with("la0", [](auto& p) { p.lookahead = 0.0; }),
      with("la0.01", [](auto& p) { p.lookahead = 0.01; }),
      with("la0.5", [](auto& p) { p.lookahead = 0.5; }),
      with("actors1k", [](auto& p) { p.actors = 1024; }),
      with("actors256k", [](auto& p) { p.actors = 262144; }),
      with("state1k", [](auto& p) { p.state_bytes = 1024; }),
  };
}

struct Options {
  std::vector<Load> loads;
  std::vector<unsigned> threads{1, 2}, lps{0}, chi{1};
  std::vector<Mode> modes{Mode::sequential, Mode::lockstep, Mode::optimistic};
  int reps = 5;
  std::string csv;
  unsigned timeout = 0;  // seconds per run; 0 = none
};

// One repetition's result, passed through a pipe from the child (hence plain data).
struct Sample {
  bool ok = false;
  unsigned threads = 0, lps = 0;
  std::uint64_t committed = 0, rollbacks = 0, fingerprint = 0, gvt_violations = 0;
  double evps = 0, wall = 0, efficiency = 0, rss_mb = 0;
  char error[240] = {};
};

// One table row: the medians over the repetitions of one configuration.
struct Row {
  std::string load, mode, note;
  unsigned threads = 0, lps = 0, lps_asked = 0;
  std::string chi = "-";  // "-": not optimistic; "auto": adaptive (χ = 0)
  double evps = 0, wall = 0, efficiency = 0, rollbacks = 0, rss_mb = 0;
  double ratio = 0, mem_ratio = 0;               // vs sequential; 0 = no baseline
  std::uint64_t committed = 0, fingerprint = 0;  // committed 0: the configuration failed
};

[[noreturn]] void usage(const std::string& why) {
  std::fprintf(stderr,
               "bench_phold: %s\nusage: bench_phold [--load NAME]... [--threads LIST] "
               "[--lps LIST] [--chi LIST] [--modes LIST]\n  [--reps R] [--end-time X] "
               "[--csv FILE] [--timeout S] [--quick]\nloads:",
               why.c_str());
  for (const Load& l : all_loads()) std::fprintf(stderr, " %s", l.name.c_str());
  std::fputc('\n', stderr);
  std::exit(2);
}

Load find_load(const std::string& name) {
  for (const Load& l : all_loads())
    if (l.name == name) return l;
  usage("unknown load: " + name);
}

Options parse(int argc, char** argv) {
  Options o;
  std::vector<std::string> loads;
  std::optional<int> reps;
  std::optional<double> end_time;
  bool quick = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage(a + " needs a value");
      return argv[++i];
    };
    if (a == "--load")
      loads.push_back(value());
    else if (a == "--threads")
      o.threads = parse_uints(value(), usage);
    else if (a == "--lps")
      o.lps = parse_uints(value(), usage);
    else if (a == "--chi")
      o.chi = parse_uints(value(), usage);
    else if (a == "--modes")
      o.modes = parse_modes(value(), usage);
    else if (a == "--reps")
      reps = static_cast<int>(parse_uints(value(), usage).at(0));
    else if (a == "--end-time")
      end_time = std::strtod(value().c_str(), nullptr);
    else if (a == "--csv")
      o.csv = value();
    else if (a == "--timeout")
      o.timeout = parse_uints(value(), usage).at(0);
    else if (a == "--quick")
      quick = true;
    else
      usage("unknown argument: " + a);
  }
  // --quick supplies defaults only: an explicit --reps or --end-time wins whatever the order.
  o.reps = reps.value_or(quick ? 1 : 5);
  if (quick && !end_time) end_time = 50.0;
  if (o.reps < 1 || (end_time && !(*end_time > 0))) usage("--reps and --end-time must be > 0");
  // Every load is resolved before the first run, so a typo fails at once, not minutes in.
  for (const std::string& name : loads.empty() ? std::vector<std::string>{"reference"} : loads) {
    o.loads.push_back(find_load(name));
    if (end_time) o.loads.back().end_time = *end_time;
  }
  return o;
}

// Runs one repetition in a child process (a fresh model each time) and returns what it reported.
Sample run_once(const phold::Params& params, const RunOptions& opt, unsigned timeout) {
  return bench::run_in_child<Sample>(timeout, [&](Sample& s) {
    phold::PholdModel model(params);
    const RunStats st = run(model, opt);
    s = {true,
         st.threads,
         st.lps,
         st.events_committed,
         st.rollbacks,
         st.fingerprint,
         st.gvt_violations,
         st.committed_events_per_second,
         st.wall_seconds,
         st.efficiency,
         st.peak_rss_mb};
  });
}

// The repetitions of one configuration so far. Repetitions of all the configurations of a load
// are interleaved (rep 1 of each, then rep 2 of each, ...), so that a machine whose speed drifts
// slows every configuration alike instead of whichever ran during the slow spell; ratios are then
// the median of per-repetition ratios against the sequential run of the same round.
struct Series {
  Row row;
  RunOptions opt;
  bool failed = false;
  std::vector<double> evps, wall, eff, rb;
};

Series start_series(const Load& load, const RunOptions& opt) {
  Series s;
  Row& r = s.row;
  r.load = load.name, r.mode = to_string(opt.mode);
  r.threads = opt.threads, r.lps = r.lps_asked = opt.lps;  // effective values once a rep ran
  if (opt.mode == Mode::optimistic)
    r.chi = opt.checkpoint_interval ? std::to_string(opt.checkpoint_interval) : "auto";
  s.opt = opt;
  return s;
}

// Runs one more repetition; the first failure ends the series (the rest would fail too).
void run_rep(Series& se, const Load& load, const Options& o) {
  if (se.failed) return;
  Row& r = se.row;
  const Sample s = run_once(load.params, se.opt, o.timeout);
  if (!s.ok) {
    r.note = s.error, r.committed = 0, se.failed = true;
    return;
  }
  if (!se.evps.empty() && s.fingerprint != r.fingerprint)
    r.note += "fingerprint differs between reps; ";
  if (s.gvt_violations > 0) r.note += "gvt_violations " + std::to_string(s.gvt_violations) + "; ";
  r.threads = s.threads, r.lps = s.lps, r.committed = s.committed, r.fingerprint = s.fingerprint;
  se.evps.push_back(s.evps), se.wall.push_back(s.wall), se.eff.push_back(s.efficiency);
  se.rb.push_back(static_cast<double>(s.rollbacks));
  r.rss_mb = std::max(r.rss_mb, s.rss_mb);  // a peak: the worst repetition's
}

void finish_series(Series& se) {
  Row& r = se.row;
  if (se.failed) return;
  r.evps = median(se.evps), r.wall = median(se.wall);
  r.efficiency = median(se.eff), r.rollbacks = median(se.rb);
}

// One row on stdout, and in the CSV file if there is one.
void report(const Row& r, std::FILE* csv, int reps) {
  if (csv) {
    std::fprintf(csv, "%s,%s,%u,%u,%s,%d,%" PRIu64 ",%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,\"%s\"\n",
                 r.load.c_str(), r.mode.c_str(), r.threads, r.lps, r.chi.c_str(), reps, r.committed,
                 r.evps, r.wall, r.efficiency, r.rollbacks, r.rss_mb, r.ratio, r.mem_ratio,
                 r.note.c_str());
    std::fflush(csv);
  }
  if (r.committed == 0) {
    std::printf("%-11s %-10s %3u %5u %4s FAILED: %s\n", r.load.c_str(), r.mode.c_str(), r.threads,
                r.lps, r.chi.c_str(), r.note.c_str());
    return;
  }
  char ratio[16] = "-", mem[16] = "-";
  if (r.ratio > 0) std::snprintf(ratio, sizeof ratio, "%.3f", r.ratio);
  if (r.mem_ratio > 0) std::snprintf(mem, sizeof mem, "%.2f", r.mem_ratio);
  std::printf("%-11s %-10s %3u %5u %4s %10.3f %8.3f %8.3f %10.0f %8.1f %6s %5s  %s\n",
              r.load.c_str(), r.mode.c_str(), r.threads, r.lps, r.chi.c_str(), r.evps / 1e6, r.wall,
              100.0 * r.efficiency, r.rollbacks, r.rss_mb, ratio, mem, r.note.c_str());
  std::fflush(stdout);
}

// Ratio vs sequential for each thread count: one line per (load, mode, K asked, chi).
void print_scaling(const std::vector<Row>& rows, const std::vector<unsigned>& threads) {
  std::printf("\nscaling (committed events/s over sequential):\n%-11s %-10s %5s %4s", "load",
              "mode", "K", "chi");
  for (unsigned t : threads) std::printf(" %7s", ("T=" + std::to_string(t)).c_str());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const Row& r = rows[i];
    if (i % threads.size() == 0)
      std::printf("\n%-11s %-10s %5s %4s", r.load.c_str(), r.mode.c_str(),
                  r.lps_asked ? std::to_string(r.lps_asked).c_str() : "auto", r.chi.c_str());
    if (r.ratio > 0)
      std::printf(" %7.3f", r.ratio);
    else
      std::printf(" %7s", "-");
  }
  std::printf("\n");
}

// Every configuration of one load, repetitions interleaved. Every other row is a ratio to the
// sequential run (and a fingerprint check against it: every mode must commit exactly the
// sequential run's events).
void bench_load(const Load& load, const Options& o, std::FILE* csv, std::vector<Row>& scaled) {
  auto wants = [&](Mode m) { return std::count(o.modes.begin(), o.modes.end(), m) > 0; };
  RunOptions base;
  base.end_time = load.end_time;
  std::vector<Series> series;
  const bool with_seq = wants(Mode::sequential);
  if (with_seq) series.push_back(start_series(load, base));
  for (Mode mode : {Mode::lockstep, Mode::optimistic}) {
    if (!wants(mode)) continue;
    if (mode == Mode::lockstep && load.params.lookahead == 0.0) {
      std::printf("%-11s lockstep    skipped: lock-step needs a lookahead > 0\n",
                  load.name.c_str());
      continue;
    }
    // Threads innermost, so that print_scaling finds each thread list in one run of rows.
    const auto chis = mode == Mode::optimistic ? o.chi : std::vector{1u};
    for (unsigned lps : o.lps)
      for (unsigned chi : chis)
        for (unsigned t : o.threads) {
          RunOptions opt = base;
          opt.mode = mode, opt.threads = t, opt.lps = lps, opt.checkpoint_interval = chi;
          series.push_back(start_series(load, opt));
        }
  }
  for (int i = 0; i < o.reps; ++i)
    for (Series& se : series) run_rep(se, load, o);
  for (Series& se : series) finish_series(se);
  const Series* seq = with_seq && !series.front().failed ? &series.front() : nullptr;
  for (std::size_t k = 0; k < series.size(); ++k) {
    Series& se = series[k];
    Row& r = se.row;
    if (k > 0 && seq && r.committed > 0) {
      r.ratio = bench::paired_median(se.evps, seq->evps), r.mem_ratio = r.rss_mb / seq->row.rss_mb;
      if (r.fingerprint != seq->row.fingerprint) r.note += "FINGERPRINT DIFFERS FROM SEQUENTIAL";
    }
    report(r, csv, o.reps);
    if (k > 0 || !with_seq) scaled.push_back(r);
  }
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
        "mem_vs_sequential,note\n",
        csv);
  std::printf("bench_phold: median of %d reps; RSS_MB: worst rep; x_seq, mem_x: vs sequential\n",
              o.reps);
  std::printf("%-11s %-10s %3s %5s %4s %10s %8s %8s %10s %8s %6s %5s  %s\n", "load", "mode", "T",
              "K", "chi", "Mev/s", "wall_s", "eff%", "rollbacks", "RSS_MB", "x_seq", "mem_x",
              "note");
  bench::print_core_speeds("before");
  std::vector<Row> scaled;  // the parallel rows, for the scaling table
  for (const Load& load : o.loads) bench_load(load, o, csv, scaled);
  bench::print_core_speeds("after");
  if (o.threads.size() > 1 && !scaled.empty()) print_scaling(scaled, o.threads);
  if (csv) std::fclose(csv);
  return 0;
}
