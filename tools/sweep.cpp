// The sweep driver. A sweep file:
//
//   [sweep]
//   config = "paper.toml"  # the base scenario, relative to the sweep file
//   seeds = 10             # seeds 1..10, or a list such as [3, 7]
//   jobs = 0               # runs at a time; 0 = one per hardware thread
//   out = "out/figure6"    # output directory (relative to the working directory)
//   [grid]                 # every combination of these values (keys in alphabetical order)
//   "uav.count" = [10, 20, 30]
//   "uav.strategy" = ["self-interested", "sharing", "team"]
//   [set]                  # the same overrides for every run
//   "targets.count_uavs" = false
//
// First the target-free twins run (one per combination of the grid keys that are not about
// targets or strategy, and seed): each gives the MNT of its scenario, and mnt.csv its mean per
// point. Then every grid point and seed runs with metrics.mnt set to its own twin's MNT.
// Every run is sequential (the parallelism is across runs). Output: runs.csv (one row per run,
// twins included), aggregate.csv (per grid point: n, mean and 95% CI of each metric), mnt.csv.
// Each run that completes leaves its results in runs/<digest>.json, keyed by its kind and its
// whole effective configuration: a sweep started again into the same directory (after it was
// killed, or with more seeds or grid values) takes those instead of running them again.
#include "sweep.hpp"

#include <signal.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <thread>
#include <toml.hpp>
#include <type_traits>
#include <utility>
#include <vector>

#include "command_line.hpp"
#include "registry.hpp"
#include "uav/uav_model.hpp"
#include "uavwarp/config.hpp"
#include "uavwarp/digest.hpp"
#include "uavwarp/output.hpp"
#include "uavwarp/run.hpp"
#include "uavwarp/string_literal.hpp"

namespace {

namespace fs = std::filesystem;
using uavwarp::append_format;
using uavwarp::Config;
using uavwarp::ConfigError;
using TomlValue = toml::basic_value<toml::discard_comments, std::map, std::vector>;

using uwcli::UsageError;

// A TOML value as the text `Config::set` parses back.
std::string render(const TomlValue& v) {
  switch (v.type()) {
    case toml::value_t::boolean:
      return v.as_boolean() ? "true" : "false";
    case toml::value_t::integer:
      return std::to_string(v.as_integer());
    case toml::value_t::floating:
      return uavwarp::float_literal(v.as_floating());
    case toml::value_t::string:
      return uavwarp::string_literal(v.as_string().str);
    case toml::value_t::array: {
      std::string s = "[";
      for (const auto& x : v.as_array()) {
        if (s.size() > 1) s += ", ";
        s += render(x);
      }
      return s + "]";
    }
    default:
      throw ConfigError("unsupported value in a sweep grid: " + toml::format(v));
  }
}

// A CSV field (RFC 4180): quoted, with quotes doubled, when it holds a comma, quote or newline.
std::string csv_field(std::string_view raw) {
  if (raw.find_first_of(",\"\r\n") == std::string_view::npos) return std::string(raw);
  std::string o = "\"";
  for (char c : raw) o += c == '"' ? std::string("\"\"") : std::string(1, c);
  return o + "\"";
}

// A rendered grid value as a CSV cell: strings without their TOML quotes (a value the config
// accepts is one of a key's names, so it holds nothing the literal had to escape).
std::string cell(const std::string& rendered) {
  if (rendered.size() >= 2 && rendered.front() == '"')
    return csv_field(std::string_view(rendered).substr(1, rendered.size() - 2));
  return csv_field(rendered);
}

struct Sweep {
  fs::path file, base_config, out;
  std::vector<std::uint64_t> seeds;
  unsigned jobs = 0;
  std::vector<std::pair<std::string, std::vector<std::string>>> grid;  // key -> rendered values
  std::vector<std::pair<std::string, std::string>> fixed;              // [set]
};

Sweep read_sweep(const std::string& path) {
  Sweep s;
  s.file = path;
  TomlValue root;
  try {
    root = toml::parse<toml::discard_comments, std::map, std::vector>(path);
  } catch (const std::exception& e) {
    throw ConfigError(path + ": " + e.what());
  }
  auto fail = [&](const std::string& why) -> void { throw ConfigError(path + ": " + why); };
  if (!root.contains("sweep") || !root.at("sweep").is_table()) fail("missing [sweep] section");
  for (const auto& [k, v] : root.as_table())
    if (k != "sweep" && k != "grid" && k != "set") fail("unknown section [" + k + "]");
  const auto& sw = root.at("sweep");
  for (const auto& [k, v] : sw.as_table())
    if (k != "config" && k != "seeds" && k != "jobs" && k != "out")
      fail("unknown key 'sweep." + k + "'");
  if (!sw.contains("config") || !sw.at("config").is_string())
    fail("key 'sweep.config': expected a path");
  s.base_config = fs::path(path).parent_path() / sw.at("config").as_string().str;
  if (sw.contains("seeds")) {
    const auto& v = sw.at("seeds");
    if (v.is_integer() && v.as_integer() >= 1) {
      for (std::int64_t i = 1; i <= v.as_integer(); ++i)
        s.seeds.push_back(static_cast<std::uint64_t>(i));
    } else if (v.is_array()) {
      for (const auto& x : v.as_array()) {
        if (!x.is_integer() || x.as_integer() < 0) fail("key 'sweep.seeds': expected seeds >= 0");
        s.seeds.push_back(static_cast<std::uint64_t>(x.as_integer()));
      }
    } else {
      fail("key 'sweep.seeds': expected a count >= 1 or a list of seeds");
    }
  } else {
    s.seeds = {1};
  }
  if (sw.contains("jobs")) {
    if (!sw.at("jobs").is_integer() || sw.at("jobs").as_integer() < 0)
      fail("key 'sweep.jobs': expected an integer >= 0");
    s.jobs = static_cast<unsigned>(sw.at("jobs").as_integer());
  }
  s.out = sw.contains("out") && sw.at("out").is_string()
              ? fs::path(sw.at("out").as_string().str)
              : fs::path("sweep-" + fs::path(path).stem().string());
  if (root.contains("grid")) {
    for (const auto& [k, v] : root.at("grid").as_table()) {
      if (!v.is_array() || v.as_array().empty())
        fail("key 'grid." + k + "': expected a non-empty list");
      std::vector<std::string> vals;
      for (const auto& x : v.as_array()) vals.push_back(render(x));
      s.grid.emplace_back(k, std::move(vals));
    }
  }
  if (root.contains("set"))
    for (const auto& [k, v] : root.at("set").as_table()) s.fixed.emplace_back(k, render(v));
  return s;
}

// The metrics a sweep reports, with how to read one from a run's Metrics and put it back (a run
// taken from an earlier sweep).
struct MetricColumn {
  const char* name;
  double (*get)(const uavwarp::uav::Metrics&);
  void (*set)(uavwarp::uav::Metrics&, double);
};
template <auto Field>
MetricColumn column(const char* name) {
  using Value = std::remove_reference_t<decltype(std::declval<uavwarp::uav::Metrics&>().*Field)>;
  return {name, [](const uavwarp::uav::Metrics& m) { return static_cast<double>(m.*Field); },
          [](uavwarp::uav::Metrics& m, double v) { m.*Field = static_cast<Value>(v); }};
}
using uavwarp::uav::Metrics;
const std::vector<MetricColumn> kMetrics = {
    column<&Metrics::asc>("asc_seconds"),
    column<&Metrics::mnt>("mnt_seconds"),
    column<&Metrics::nt_mean>("nt_mean_seconds"),
    column<&Metrics::mission_end>("mission_end_seconds"),
    column<&Metrics::targets_found>("targets_found"),
    column<&Metrics::targets_emptied>("targets_emptied"),
    column<&Metrics::utility_total>("utility_total"),
    column<&Metrics::services>("services"),
    column<&Metrics::collisions>("collisions"),
    column<&Metrics::uavs_landed>("uavs_landed"),
};

// One run: the overrides on top of the base config.
struct Job {
  bool twin = false;
  std::size_t point = 0;  // index into the grid points (runs) or twin keys (twins)
  std::uint64_t seed = 1;
  std::vector<std::pair<std::string, std::string>> overrides;
  // results
  bool ok = false;
  std::string error;
  uavwarp::uav::Metrics m;
  double wall = 0;
  std::uint64_t events = 0;
  bool reused = false;  // its results came from an earlier sweep's runs/ file
};

// Where a completed run's results are kept: runs/<digest of its key>.json under the sweep's
// directory. The key (the kind and the effective configuration, every key with its value, as
// `uavwarp validate` lists it) is stored too, so a digest that collides is not taken for it.
fs::path result_path(const Sweep& s, const std::string& key) {
  const uavwarp::Digest d =
      uavwarp::Digest().add_bytes(std::as_bytes(std::span(key.data(), key.size())));
  return s.out / "runs" / (uavwarp::to_hex(d.value()) + ".json");
}

// An earlier sweep's results for this key, if a whole and matching file holds them.
bool load_result(const fs::path& p, const std::string& key, Job& j) {
  std::error_code ec;
  if (!fs::is_regular_file(p, ec)) return false;
  std::ifstream in(p, std::ios::binary);
  const nlohmann::json r = nlohmann::json::parse(in, nullptr, false);
  if (!r.is_object() || !r.contains("key") || !r["key"].is_string() || r["key"] != key ||
      !r.contains("metrics") || !r["metrics"].is_object() || !r.contains("events") ||
      !r["events"].is_number_unsigned() || !r.contains("wall_seconds") ||
      !r["wall_seconds"].is_number())
    return false;
  uavwarp::uav::Metrics m;
  for (const auto& c : kMetrics) {
    const auto v = r["metrics"].find(c.name);
    if (v == r["metrics"].end() || !v->is_number()) return false;
    c.set(m, v->get<double>());
  }
  j.m = m;
  j.events = r["events"].get<std::uint64_t>();
  j.wall = r["wall_seconds"].get<double>();
  j.ok = j.reused = true;
  return true;
}

// Written whole (temporary file, fsync, rename), so a killed sweep leaves none half-written. One
// that cannot be written costs only a rerun of that run in a later sweep: said, not fatal.
void save_result(const fs::path& p, const std::string& key, const Job& j) {
  nlohmann::ordered_json r;
  r["key"] = key;
  r["events"] = j.events;
  r["wall_seconds"] = j.wall;
  auto& m = r["metrics"] = nlohmann::ordered_json::object();
  for (const auto& c : kMetrics) m[c.name] = c.get(j.m);
  uavwarp::OutputStatus status;
  if (!uavwarp::write_file_atomically(p.string(), r.dump(2) + "\n", status))
    std::fprintf(stderr,
                 "uavwarp sweep: warning: %s: the run's results are kept in memory only (a "
                 "sweep started again would run it again)\n",
                 status.first() ? status.first()->message().c_str() : p.string().c_str());
}

// Keys that do not change the target-free twin.
bool twin_independent(const std::string& key) {
  return key.rfind("targets.", 0) == 0 || key == "uav.strategy" || key.rfind("team.", 0) == 0 ||
         key.rfind("output.", 0) == 0 || key == "metrics.mnt";
}

// persist: take the results from an earlier sweep when they are there, keep them when not.
void run_job(const Sweep& s, Job& j, bool persist = true) {
  try {
    Config c = Config::load(s.base_config.string());
    for (const auto& [k, v] : s.fixed) c.set(k + "=" + v, "sweep [set]");
    for (const auto& [k, v] : j.overrides) c.set(k + "=" + v, "sweep");
    c.set("run.seed=" + std::to_string(j.seed), "sweep");
    c.set("kernel.mode=\"sequential\"", "sweep");
    c.set("output.trajectory=false", "sweep");
    uavwarp::RunOptions o = uavwarp::read_run_options(c);
    auto model = uavwarp::models::make_model(c, o);
    c.check_unknown();
    auto* uav = dynamic_cast<uavwarp::uav::UavModel*>(model.get());
    if (uav == nullptr)
      throw ConfigError(s.base_config.string() + ": a sweep needs model = \"uav\"");
    const std::string key = std::string(j.twin ? "twin\n" : "run\n") + c.listing();
    const fs::path done = result_path(s, key);
    if (persist && load_result(done, key, j)) return;
    uav->open_outputs("");
    uav->prepare(o);
    const uavwarp::RunStats st = uavwarp::run(*uav, o);
    j.m = uav->metrics();
    j.wall = st.wall_seconds;
    j.events = st.events_committed;
    j.ok = true;
    if (persist) save_result(done, key, j);
  } catch (const std::exception& e) {
    j.error = e.what();
  }
}

class ProgressBar {
 public:
  ProgressBar(std::size_t total, bool on)
      : total_(total), on_(on), t0_(std::chrono::steady_clock::now()) {}
  void update(std::size_t done, const char* phase) {
    if (!on_) return;
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
    const double eta = done > 0 ? el / done * (total_ - done) : 0.0;
    constexpr int kWidth = 30;
    const int fill = total_ ? static_cast<int>(kWidth * done / total_) : kWidth;
    std::fprintf(stderr, "\r[%.*s%*s] %zu/%zu runs (%s)  %.0fs elapsed, ~%.0fs left   ", fill,
                 "##############################", kWidth - fill, "", done, total_, phase, el, eta);
    std::fflush(stderr);
  }
  void finish() {
    if (on_) std::fputc('\n', stderr);
  }

 private:
  std::size_t total_;
  bool on_;
  std::chrono::steady_clock::time_point t0_;
};

void run_all(const Sweep& s, std::vector<Job>& jobs, unsigned workers, ProgressBar& bar,
             std::size_t& done, const char* phase) {
  std::atomic<std::size_t> next{0};
  std::mutex mu;
  auto work = [&] {
    for (std::size_t i; (i = next.fetch_add(1)) < jobs.size();) {
      run_job(s, jobs[i]);
      std::lock_guard lock(mu);
      bar.update(++done, phase);
    }
  };
  std::vector<std::thread> pool;
  for (unsigned w = 0; w < std::max(1u, workers); ++w) pool.emplace_back(work);
  for (auto& t : pool) t.join();
}

struct Stat {
  std::size_t n = 0;
  double mean = 0, ci95 = 0;
};

// Student's t for a two-sided 95% interval.
double t95(std::size_t df) {
  static constexpr double kT[] = {12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306,
                                  2.262,  2.228, 2.201, 2.179, 2.160, 2.145, 2.131, 2.120,
                                  2.110,  2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
                                  2.060,  2.056, 2.052, 2.048, 2.045, 2.042};
  if (df == 0) return 0;
  if (df <= 30) return kT[df - 1];
  return 1.96 + 2.4 / df;  // close to the table beyond 30
}

Stat stat(const std::vector<double>& x) {
  Stat s;
  s.n = x.size();
  if (x.empty()) return s;
  for (double v : x) s.mean += v / x.size();
  if (x.size() > 1) {
    double ss = 0;
    for (double v : x) ss += (v - s.mean) * (v - s.mean);
    s.ci95 = t95(x.size() - 1) * std::sqrt(ss / (x.size() - 1)) /
             std::sqrt(static_cast<double>(x.size()));
  }
  return s;
}

// A result table, whole or not at all; throws OutputError (exit 1) naming the file.
void write_result(const fs::path& p, const std::string& text) {
  uavwarp::OutputStatus status;
  uavwarp::write_file_atomically(p.string(), text, status);
  status.throw_if_failed();
}

struct Args {
  std::string file;
  int jobs = -1;
  std::string out;
  bool quiet = false;
  // --shard I/N: this process runs grid points I-1, I-1+N, ... (all their seeds), so that N
  // array jobs of a cluster scheduler share one sweep.
  unsigned shard = 1, shards = 1;
};

// argv[0] is "sweep". Nothing after --help.
std::optional<Args> parse(int argc, char** argv) {
  Args a;
  CLI::App app(
      "Run the grid of UAV scenarios SWEEP.toml describes: a [sweep] table (config, seeds, jobs, "
      "out), a [grid] of values and a [set] of fixed overrides (see tools/sweep.cpp).",
      "uavwarp sweep");
  app.footer("exit status: 0 ok, 1 output error, 2 bad usage or sweep file, 3 a run failed");
  app.add_option("SWEEP.toml", a.file, "the sweep file")->required();
  app.add_option("--jobs", a.jobs, "runs at a time, 0 = one per hardware thread (sweep.jobs)")
      ->type_name("N")
      ->check(CLI::Range(0, 4096));
  app.add_option("--out", a.out, "output directory (sweep.out)")->type_name("DIR");
  app.add_flag("--quiet", a.quiet, "no progress line and no summary");
  std::string shard;
  app.add_option("--shard", shard,
                 "run only every N-th grid point from the I-th (all its seeds): one of N array "
                 "jobs; each writes its own --out")
      ->type_name("I/N");
  if (uwcli::parse(app, argc, argv)) return std::nullopt;
  if (app.count("--out") != 0) uwcli::require_path(a.out, "--out", app);
  if (app.count("--shard") != 0) {
    unsigned i = 0, n = 0;
    char tail = 0;
    if (std::sscanf(shard.c_str(), "%u/%u%c", &i, &n, &tail) != 2 || n == 0 || i == 0 || i > n)
      throw UsageError("--shard expects I/N with 1 <= I <= N (e.g. --shard 3/8), got '" + shard +
                       "'" + uwcli::see_help(app));
    a.shard = i;
    a.shards = n;
  }
  return a;
}

int sweep(const Args& a) {
  Sweep s = read_sweep(a.file);
  if (a.jobs >= 0) s.jobs = static_cast<unsigned>(a.jobs);
  if (!a.out.empty()) s.out = a.out;
  const unsigned workers = s.jobs ? s.jobs : std::max(1u, std::thread::hardware_concurrency());

  // The grid points, and for each its twin key (the point without target/strategy keys).
  std::vector<std::vector<std::pair<std::string, std::string>>> points(1);
  for (const auto& [key, vals] : s.grid) {
    std::vector<std::vector<std::pair<std::string, std::string>>> next;
    for (const auto& p : points)
      for (const auto& v : vals) {
        auto q = p;
        q.emplace_back(key, v);
        next.push_back(std::move(q));
      }
    points = std::move(next);
  }
  if (a.shards > 1) {
    const std::size_t all = points.size();
    std::vector<std::vector<std::pair<std::string, std::string>>> mine;
    for (std::size_t p = a.shard - 1; p < all; p += a.shards) mine.push_back(std::move(points[p]));
    points = std::move(mine);
    if (points.empty())
      throw UsageError("--shard " + std::to_string(a.shard) + "/" + std::to_string(a.shards) +
                       ": the grid has only " + std::to_string(all) +
                       " point(s), so this shard would run nothing");
  }
  std::vector<std::vector<std::pair<std::string, std::string>>> twin_keys;
  std::vector<std::size_t> twin_of(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    std::vector<std::pair<std::string, std::string>> k;
    for (const auto& kv : points[i])
      if (!twin_independent(kv.first)) k.push_back(kv);
    auto it = std::find(twin_keys.begin(), twin_keys.end(), k);
    twin_of[i] = static_cast<std::size_t>(it - twin_keys.begin());
    if (it == twin_keys.end()) twin_keys.push_back(k);
  }
  // Check the configuration once before spending hours.
  {
    Job probe;
    probe.overrides = points[0];
    probe.overrides.emplace_back("run.end_time", "1.0");
    run_job(s, probe, false);
    if (!probe.ok) throw ConfigError(probe.error);
  }
  std::error_code ec;
  fs::create_directories(s.out / "runs", ec);
  if (ec) throw std::runtime_error(s.out.string() + ": cannot create directory: " + ec.message());
  // A sweep killed while it wrote a result leaves its temporary file.
  uavwarp::remove_stale_temporaries((s.out / "runs").string());

  std::vector<Job> twins, runs;
  for (std::size_t k = 0; k < twin_keys.size(); ++k)
    for (std::uint64_t seed : s.seeds) {
      Job j;
      j.twin = true;
      j.point = k;
      j.seed = seed;
      j.overrides = twin_keys[k];
      j.overrides.emplace_back("targets.count", "0");
      twins.push_back(std::move(j));
    }
  ProgressBar bar(twins.size() + points.size() * s.seeds.size(), !a.quiet);
  std::size_t done = 0;
  run_all(s, twins, workers, bar, done, "target-free twins");
  std::map<std::pair<std::size_t, std::uint64_t>, double> mnt;
  for (const Job& j : twins)
    if (j.ok) mnt[{j.point, j.seed}] = j.m.nt_mean;
  for (std::size_t p = 0; p < points.size(); ++p)
    for (std::uint64_t seed : s.seeds) {
      Job j;
      j.point = p;
      j.seed = seed;
      j.overrides = points[p];
      const auto it = mnt.find({twin_of[p], seed});
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.17g", it != mnt.end() ? it->second : 0.0);
      j.overrides.emplace_back("metrics.mnt", buf);
      if (it == mnt.end()) j.error = "its target-free twin failed";
      runs.push_back(std::move(j));
    }
  run_all(s, runs, workers, bar, done, "scenarios");
  bar.finish();

  // runs.csv
  std::string f;
  f += "kind";
  for (const auto& [key, vals] : s.grid) append_format(f, ",%s", key.c_str());
  f += ",seed";
  for (const auto& c : kMetrics) append_format(f, ",%s", c.name);
  f += ",events,wall_seconds,error\n";
  int failed = 0;
  auto row = [&](const Job& j) {
    f += j.twin ? "twin" : "run";
    for (const auto& [key, vals] : s.grid) {
      std::string v;
      for (const auto& kv : j.overrides)
        if (kv.first == key) v = cell(kv.second);
      append_format(f, ",%s", v.c_str());
    }
    append_format(f, ",%llu", static_cast<unsigned long long>(j.seed));
    for (const auto& c : kMetrics)
      if (j.ok)
        append_format(f, ",%.10g", c.get(j.m));
      else
        f += ",";
    append_format(f, ",%llu,%.3f,%s\n", static_cast<unsigned long long>(j.events), j.wall,
                  j.ok ? "" : csv_field(j.error).c_str());
    failed += !j.ok;
  };
  for (const Job& j : twins) row(j);
  for (const Job& j : runs) row(j);

  write_result(s.out / "runs.csv", f);

  // aggregate.csv: per grid point, every metric's mean and 95% CI over the seeds.
  f.clear();
  for (const auto& [key, vals] : s.grid) append_format(f, "%s,", key.c_str());
  f += "n";
  for (const auto& c : kMetrics) append_format(f, ",%s_mean,%s_ci95", c.name, c.name);
  f += '\n';
  for (std::size_t p = 0; p < points.size(); ++p) {
    for (const auto& kv : points[p]) append_format(f, "%s,", cell(kv.second).c_str());
    std::vector<const Job*> mine;
    for (const Job& j : runs)
      if (j.point == p && j.ok) mine.push_back(&j);
    append_format(f, "%zu", mine.size());
    for (const auto& c : kMetrics) {
      std::vector<double> x;
      for (const Job* j : mine) x.push_back(c.get(j->m));
      const Stat st = stat(x);
      append_format(f, ",%.10g,%.10g", st.mean, st.ci95);
    }
    f += '\n';
  }

  write_result(s.out / "aggregate.csv", f);

  // mnt.csv: MNT per twin key (e.g. per UAV count), over the seeds.
  f.clear();
  if (!twin_keys.empty() && !twin_keys[0].empty())
    for (const auto& kv : twin_keys[0]) append_format(f, "%s,", kv.first.c_str());
  f += "n,mnt_mean_seconds,mnt_ci95_seconds\n";
  for (std::size_t k = 0; k < twin_keys.size(); ++k) {
    for (const auto& kv : twin_keys[k]) append_format(f, "%s,", cell(kv.second).c_str());
    std::vector<double> x;
    for (const Job& j : twins)
      if (j.point == k && j.ok) x.push_back(j.m.nt_mean);
    const Stat st = stat(x);
    append_format(f, "%zu,%.10g,%.10g\n", st.n, st.mean, st.ci95);
  }
  write_result(s.out / "mnt.csv", f);
  std::size_t reused = 0;
  for (const auto* jobs : {&twins, &runs})
    for (const Job& j : *jobs) reused += j.reused;
  if (!a.quiet) {
    std::printf(
        "sweep: %zu runs and %zu twins in %s (runs.csv, aggregate.csv, mnt.csv), %d failed\n",
        runs.size(), twins.size(), s.out.string().c_str(), failed);
    if (reused > 0)
      std::printf("  %zu of them complete from an earlier sweep into %s (runs/), not run again\n",
                  reused, s.out.string().c_str());
    std::printf("plot it: tools/plot_sweep.py %s\n", s.out.string().c_str());
  }
  return failed ? 3 : 0;
}

}  // namespace

int sweep_main(int argc, char** argv) {
  try {
    const auto a = parse(argc, argv);
    return a ? sweep(*a) : 0;
  } catch (const UsageError& e) {
    std::fprintf(stderr, "uavwarp sweep: error: %s\n", e.what());
    return 2;
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "uavwarp sweep: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "uavwarp sweep: error: %s\n", e.what());
    return 1;
  }
}
