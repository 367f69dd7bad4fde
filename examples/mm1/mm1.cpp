#include "mm1.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "uavwarp/actor.hpp"
#include "uavwarp/context.hpp"
#include "uavwarp/digest.hpp"
#include "uavwarp/output.hpp"

namespace mm1 {

using uavwarp::ActorId;
using uavwarp::Context;
using uavwarp::Event;

// Everything that changes during the run: trivially copyable, so the kernel saves it by memcpy.
struct StationState {
  Time busy_until = 0.0;    // when the server finishes the last job it has accepted
  Time next_arrival = 0.0;  // the next external arrival, drawn but not yet sent
  std::uint64_t served = 0;
  std::uint64_t exits = 0;
};

class Station final : public uavwarp::Actor<StationState> {
 public:
  explicit Station(const Params& p) : p_(&p) {}

  // The external stream starts at `transit`: nothing may be sent sooner than the lookahead.
  void init(Context& ctx) override {
    state.next_arrival = p_->transit + ctx.rng().exponential(1.0 / p_->arrival_rate);
    release_arrivals(ctx);
  }

  void on_event(Context& ctx, const Event& ev) override {
    if (ev.is<Tick>()) {
      release_arrivals(ctx);
      return;
    }
    Job job{ctx.now(), 0};
    if (ev.is<Job>()) job = ev.as<Job>();
    ++job.visits;
    ++state.served;
    // FIFO and one server: the Lindley recursion gives the departure at arrival, so a station
    // needs no departure event and every job it forwards leaves at least `transit` ahead.
    uavwarp::Rng& rng = ctx.rng();
    state.busy_until =
        std::max(ctx.now(), state.busy_until) + rng.exponential(1.0 / p_->service_rate);
    if (rng.bernoulli(p_->exit_prob)) {
      ++state.exits;
      ctx.emit(kExitChannel, ExitRecord{job.entered, state.busy_until, job.visits});
      return;
    }
    const auto next = static_cast<ActorId>(rng.below(ctx.actor_count()));
    ctx.send(next, (state.busy_until - ctx.now()) + p_->transit, job);
  }

 private:
  // A Poisson stream is known in advance, which is what gives it lookahead: send now every
  // arrival of [now + transit, now + transit + tick), then wake again after `tick`.
  void release_arrivals(Context& ctx) {
    const Time horizon = p_->transit + p_->tick;
    while (state.next_arrival - ctx.now() < horizon) {
      // The last tick left next_arrival >= its time + horizon, so the delay is >= transit up to
      // the rounding of now = last + tick; the max keeps every send at the lookahead exactly.
      const Time delay = std::max(state.next_arrival - ctx.now(), p_->transit);
      ctx.send(ctx.self(), delay, Arrival{});
      state.next_arrival += ctx.rng().exponential(1.0 / p_->arrival_rate);
    }
    ctx.send(ctx.self(), p_->tick, Tick{});
  }

  const Params* p_;  // configuration, fixed before the run: not part of the saved state
};

void validate(const Params& p) {
  if (p.stations == 0) throw std::invalid_argument("stations must be > 0");
  if (!(p.arrival_rate > 0) || !(p.service_rate > 0))
    throw std::invalid_argument("arrival_rate and service_rate must be > 0");
  if (!(p.exit_prob > 0 && p.exit_prob <= 1))
    throw std::invalid_argument("exit_prob must be in (0, 1]: otherwise no job ever leaves");
  // Lock-step advances in windows of the lookahead, and the safe horizon rests on it: it must be
  // positive and finite, and the self-sent Tick must keep it too.
  if (!(p.transit > 0) || !std::isfinite(p.transit))
    throw std::invalid_argument("transit (the lookahead) must be > 0");
  if (!(p.tick >= p.transit) || !std::isfinite(p.tick))
    throw std::invalid_argument("tick must be >= transit");
}

Params read_params(uavwarp::Config& c) {
  Params p;
  const double inf = std::numeric_limits<double>::infinity();
  p.stations = static_cast<std::uint32_t>(c.get_int("mm1.stations", p.stations, 1, 1 << 20));
  p.arrival_rate = c.get_double("mm1.arrival_rate", p.arrival_rate, 1e-9, inf);
  p.service_rate = c.get_double("mm1.service_rate", p.service_rate, 1e-9, inf);
  p.exit_prob = c.get_double("mm1.exit_prob", p.exit_prob, 1e-9, 1.0);
  p.transit = c.get_double("mm1.transit", p.transit, 1e-9, 1e9);
  p.tick = c.get_double("mm1.tick", p.tick, 1e-9, 1e9);
  p.warmup = c.get_double("mm1.warmup", p.warmup, 0.0, inf);
  try {
    validate(p);  // what a range alone cannot say: tick >= transit
  } catch (const std::invalid_argument& e) {
    throw uavwarp::ConfigError(c.path() + ": [mm1]: " + e.what());
  }
  return p;
}

Network::Network(const Params& p) : params_(p) {
  validate(params_);
  stations_.reserve(p.stations);
  ptrs_.reserve(p.stations);
  for (std::uint32_t i = 0; i < p.stations; ++i) {
    stations_.push_back(std::make_unique<Station>(params_));
    ptrs_.push_back(stations_.back().get());
  }
}

Network::~Network() = default;

std::string Network::message_name(MsgType type) const {
  switch (type) {
    case Tick::kType:
      return "tick";
    case Arrival::kType:
      return "arrival";
    case Job::kType:
      return "job";
  }
  return Model::message_name(type);
}

void Network::on_commit(const uavwarp::OutputRecord& r) {
  if (r.channel != kExitChannel) return;
  const auto& e = r.as<ExitRecord>();
  if (e.entered < params_.warmup) return;
  ++jobs_;
  time_sum_ += e.left - e.entered;
}

std::uint64_t Network::finish() {
  // The final states and the metric join the fingerprint: a run that agrees on the events but
  // not on what they added up to is caught too.
  uavwarp::Digest d;
  for (const auto& s : stations_)
    d.add(s->state.busy_until).add(s->state.next_arrival).add(s->state.served).add(s->state.exits);
  d.add(jobs_).add(time_sum_);
  return d.value();
}

void Network::after_run(const uavwarp::RunStats&) {
  if (out_dir_.empty()) return;
  std::string text;
  // %.17g: every digit, so files from two runs compare byte for byte.
  uavwarp::append_format(text, "{\n  \"jobs\": %llu,\n  \"mean_time_in_system\": %.17g,\n",
                         static_cast<unsigned long long>(jobs_), mean_time_in_system());
  uavwarp::append_format(text, "  \"jackson\": %.17g\n}\n", theory());
  uavwarp::write_file_atomically(out_dir_ + "/mm1.json", text, output_status());
}

double Network::mean_time_in_system() const {
  return jobs_ ? time_sum_ / static_cast<double>(jobs_) : 0.0;
}

double Network::theory() const {
  const double q = params_.exit_prob;
  const double lambda = params_.arrival_rate / q;
  if (lambda >= params_.service_rate) return std::numeric_limits<double>::infinity();
  return (1.0 / q) / (params_.service_rate - lambda) + (1.0 / q - 1.0) * params_.transit;
}

}  // namespace mm1
