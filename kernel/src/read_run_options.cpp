// Reading [run] and [kernel] (with [kernel.tuning]) into RunOptions: each key's default, range
// and type. The generic reading and checking of keys is config.cpp's.
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "config_text.hpp"
#include "time_limits.hpp"
#include "uavwarp/config.hpp"

namespace uavwarp {

namespace {

using detail::kInf;
using detail::kPositive;
constexpr std::int64_t kIntMax = std::numeric_limits<std::int64_t>::max();

// Reads one of `values` by its to_string() name, so config words and the kernel's names agree.
template <class Enum>
Enum read_enum(Config& c, std::string_view key, Enum def, std::initializer_list<Enum> values) {
  std::vector<std::string_view> names;
  for (Enum v : values) names.push_back(to_string(v));
  const std::string word = c.get_string(key, to_string(def), names);
  for (Enum v : values)
    if (to_string(v) == word) return v;
  return def;  // unreachable: get_string accepts only the names
}

// [kernel.tuning]: what each constant is for is in uavwarp/tuning.hpp.
void read_tuning(Config& c, Tuning& t) {
  const auto count = [&](std::string_view key, unsigned def, std::int64_t lo, std::int64_t hi) {
    return static_cast<unsigned>(c.get_int(key, def, lo, hi));
  };
  t.burst = count("kernel.tuning.burst", t.burst, 1, 1 << 20);
  t.batch = count("kernel.tuning.batch", t.batch, 1, 1 << 20);
  t.flush_every = count("kernel.tuning.flush_every", t.flush_every, 1, 1 << 30);
  t.hint_every = static_cast<unsigned>(
      c.get_power_of_two("kernel.tuning.hint_every", t.hint_every, 1, 1 << 20));
  t.probe_every = static_cast<unsigned>(
      c.get_power_of_two("kernel.tuning.probe_every", t.probe_every, 1, 1 << 20));
  t.ring_slots = static_cast<unsigned>(
      c.get_power_of_two("kernel.tuning.ring_slots", t.ring_slots, 2, 1 << 24));
  t.spin = count("kernel.tuning.spin", t.spin, 0, 1 << 30);
  t.barrier_spin = count("kernel.tuning.barrier_spin", t.barrier_spin, 0, 1 << 30);
  t.lead_decrease = c.get_double("kernel.tuning.lead_decrease", t.lead_decrease, kPositive, 1.0);
  t.lead_increase = c.get_double("kernel.tuning.lead_increase", t.lead_increase, 0.0, 64.0);
  t.lead_min = c.get_double("kernel.tuning.lead_min", t.lead_min, kPositive, 1.0);
  t.lead_max = c.get_double("kernel.tuning.lead_max", t.lead_max, 1.0, 1e6);
  t.balance_rounds = count("kernel.tuning.balance_rounds", t.balance_rounds, 1, 1 << 30);
  t.balance_threshold =
      c.get_double("kernel.tuning.balance_threshold", t.balance_threshold, 0.0, 1.0);
  t.rank_balance_gain =
      c.get_double("kernel.tuning.rank_balance_gain", t.rank_balance_gain, 0.0, 1.0);
  t.rank_forced_moves = count("kernel.tuning.rank_forced_moves", t.rank_forced_moves, 0, 1 << 20);
}

}  // namespace

RunOptions read_run_options(Config& c) {
  RunOptions o;
  o.end_time = c.get_double("run.end_time", o.end_time, kPositive, 1e300);
  o.seed = static_cast<std::uint64_t>(
      c.get_int("run.seed", static_cast<std::int64_t>(o.seed), 0, kIntMax));
  o.realtime = c.get_double("run.realtime", o.realtime, 0.0, 1e12);
  o.mode =
      read_enum(c, "kernel.mode", o.mode, {Mode::sequential, Mode::lockstep, Mode::optimistic});
  o.threads = static_cast<unsigned>(c.get_int("kernel.threads", o.threads, 0, 1024));
  o.lps = static_cast<unsigned>(c.get_int("kernel.lps", o.lps, 0, 1 << 24));
  o.partition = read_enum(c, "kernel.partition", o.partition,
                          {Partitioning::block, Partitioning::round_robin, Partitioning::model});
  o.checkpoint_interval = static_cast<unsigned>(
      c.get_int("kernel.checkpoint_interval", o.checkpoint_interval, 0, 1 << 20));
  // "auto" (the default): the model's Model::optimism_window().
  const std::optional<double> window = c.get_double_or_word("kernel.window", "auto", 0.0, kInf);
  o.window = window ? *window : RunOptions::kAutoWindow;
  o.adaptive_window = c.get_bool("kernel.adaptive_window", o.adaptive_window);
  o.memory_mb = c.get_double("kernel.memory_mb", o.memory_mb, 0.0, kInf);
  o.gvt_interval =
      static_cast<unsigned>(c.get_int("kernel.gvt_interval", o.gvt_interval, 1, 1 << 30));
  o.watchdog_seconds = c.get_double("kernel.watchdog_seconds", o.watchdog_seconds, 0.0, 1e9);
  o.mpi_progress = read_enum(c, "kernel.mpi_progress", o.mpi_progress,
                             {MpiProgress::worker, MpiProgress::thread});
  o.balance = c.get_bool("kernel.balance", o.balance);
  o.rank_balance_every =
      c.get_double("kernel.rank_balance_every", o.rank_balance_every, 0.0, 1e300);
  o.safe_horizon = c.get_bool("kernel.safe_horizon", o.safe_horizon);
  read_tuning(c, o.tuning);
  // [checkpoint]: the interval here; where they go (dir) and how many are kept (keep) are the
  // front end's.
  o.checkpoint_every = c.get_double("checkpoint.every", 0.0, 0.0, 1e300);
  return o;
}

}  // namespace uavwarp
