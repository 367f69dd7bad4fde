// An open Jackson network of M/M/1 queues, written against the installed uavwarp kernel only.
//
// `stations` single-server FIFO queues. Jobs arrive at each station from outside as a Poisson
// stream of rate `arrival_rate`; service times are exponential with rate `service_rate`. After
// service a job leaves the network with probability `exit_prob`, otherwise it travels for
// `transit` time units to a uniformly chosen station (itself included). The travel time is the
// model's lookahead: no job can reach another station sooner.
//
// The metric is the mean time in system (entry to final departure, travel included) of the jobs
// that left, computed in on_commit() from committed records only, so it is the same number in
// every mode.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "uavwarp/config.hpp"
#include "uavwarp/model.hpp"
#include "uavwarp/run.hpp"

namespace mm1 {

using uavwarp::ActorBase;
using uavwarp::MsgType;
using uavwarp::Time;

struct Params {
  std::uint32_t stations = 16;
  double arrival_rate = 0.5;  // external arrivals per station and time unit
  double service_rate = 2.0;
  double exit_prob = 0.5;
  Time transit = 0.05;  // travel time between stations: the lookahead
  // How far ahead each station's arrival stream is released at a time (>= transit). Longer
  // means fewer Tick events, at the cost of sending more arrivals before they are due.
  Time tick = 1.0;
  Time warmup = 0.0;  // jobs that entered before this are not counted in the metric
};

// Throws std::invalid_argument for parameters the kernel or the model cannot run with.
void validate(const Params& p);

// The [mm1] section of a config (keys as in Params), for uavwarp::cli_main; a bad value is a
// ConfigError naming the file, the line and the key.
Params read_params(uavwarp::Config& config);

// ---- messages ----
// A station's reminder to itself to release the next stretch of its external arrival stream.
struct Tick {
  static constexpr MsgType kType = 1;
};
// A job arriving from outside the network; it enters at the receive time.
struct Arrival {
  static constexpr MsgType kType = 2;
};
// A job moving between stations. Its tail padding must not reach the fingerprint, hence
// serialize(): the kernel digests the fields, not the bytes.
struct Job {
  static constexpr MsgType kType = 3;
  Time entered;          // when it entered the network
  std::uint32_t visits;  // stations served so far
  template <class A>
  void serialize(A& a) {
    a(entered, visits);
  }
};

// ---- committed output ----
inline constexpr uavwarp::ChannelId kExitChannel = 0;
struct ExitRecord {
  Time entered;
  Time left;
  std::uint32_t visits;
  std::uint32_t pad = 0;
};

class Station;

class Network final : public uavwarp::Model {
 public:
  explicit Network(const Params& p);
  ~Network() override;

  std::string_view name() const override { return "mm1"; }
  std::span<ActorBase* const> actors() override { return ptrs_; }
  Time lookahead() const override { return params_.transit; }
  std::string message_name(MsgType type) const override;
  void on_commit(const uavwarp::OutputRecord& record) override;
  std::uint64_t finish() override;
  // With --out DIR, the metric goes to DIR/mm1.json after the run.
  void open_outputs(const std::string& out_dir) override { out_dir_ = out_dir; }
  void after_run(const uavwarp::RunStats& stats) override;

  // Jobs that left after entering at or after warmup, and their mean time in system.
  std::uint64_t jobs() const { return jobs_; }
  double mean_time_in_system() const;
  // The same quantity from Jackson's theorem (stations are M/M/1, travel is a pure delay):
  // (1/q) / (mu - lambda) + (1/q - 1) * transit with lambda = arrival_rate / q; infinite when a
  // station is unstable.
  double theory() const;

 private:
  Params params_;
  std::vector<std::unique_ptr<Station>> stations_;
  std::vector<ActorBase*> ptrs_;
  // Sums in commit order, which is the same in every mode: so is the floating-point result.
  std::uint64_t jobs_ = 0;
  double time_sum_ = 0.0;
  std::string out_dir_;
};

}  // namespace mm1
