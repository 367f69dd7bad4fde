#include "uavwarp/run.hpp"

#include <sys/resource.h>

#include <algorithm>
#include <cerrno>
#include <cinttypes>
#include <cstring>
#include <optional>
#include <thread>

#include <nlohmann/json.hpp>

#include "comm/progress_thread.hpp"
#include "executor.hpp"
#include "spin_policy.hpp"
#include "uavwarp/context.hpp"
#include "uavwarp/partition.hpp"

namespace uavwarp {

std::string_view to_string(Mode m) {
  switch (m) {
    case Mode::sequential:
      return "sequential";
    case Mode::lockstep:
      return "lockstep";
    case Mode::optimistic:
      return "optimistic";
  }
  return "?";
}

std::string_view to_string(MpiProgress p) {
  return p == MpiProgress::thread ? "thread" : "worker";
}

std::string_view to_string(Partitioning p) {
  switch (p) {
    case Partitioning::block:
      return "block";
    case Partitioning::round_robin:
      return "round-robin";
    case Partitioning::model:
      return "model";
  }
  return "?";
}

std::string to_hex(std::uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016" PRIx64, v);
  return buf;
}

std::vector<LpId> partition_block(std::uint64_t actors, LpId lps) {
  std::vector<LpId> out(actors);
  for (std::uint64_t i = 0; i < actors; ++i) out[i] = static_cast<LpId>(i * lps / actors);
  return out;
}

std::vector<LpId> partition_round_robin(std::uint64_t actors, LpId lps) {
  std::vector<LpId> out(actors);
  for (std::uint64_t i = 0; i < actors; ++i) out[i] = static_cast<LpId>(i % lps);
  return out;
}

void Context::bad_send(ActorId dst, Time delay, MsgType type) {
  std::string why =
      dst >= actor_count_
          ? "to actor " + std::to_string(dst) + ", which does not exist"
          : "with delay " + std::to_string(delay) + " (delays must be finite and >= 0)";
  engine_->fail("actor " + std::to_string(actor_->id()) + " at time " + std::to_string(now()) +
                " sent a message of type " + std::to_string(type) + " " + why);
}

namespace detail {

Setup prepare(Model& model, const RunOptions& options) {
  Interconnect* ic = options.interconnect;
  const unsigned ranks = ic != nullptr ? ic->size() : 1;
  if (ranks > 1 && options.mode != Mode::optimistic)
    throw RunError("a run across " + std::to_string(ranks) + " processes needs optimistic mode ('" +
                   std::string(to_string(options.mode)) +
                   "' runs in one process: start it without mpirun, or with -np 1)");
  // Across processes the actors are partitioned before they are built, so that each process
  // builds only its own (Model::build_only); a model that cannot count them first builds all.
  std::size_t n = ranks > 1 ? model.actor_count() : 0;
  Setup s{model, options, {}, 1, 1, {}, false};
  if (n == 0) {
    s.actors = model.actors();
    n = s.actors.size();
  }
  if (s.options.window < 0) s.options.window = std::max(0.0, model.optimism_window());
  if (n == 0) throw RunError("model '" + std::string(model.name()) + "' has no actors");
  unsigned threads =
      options.threads == 0 ? std::max(1u, std::thread::hardware_concurrency()) : options.threads;
  if (options.mode == Mode::sequential) threads = 1;
  unsigned lps = options.lps;
  if (lps == 0) {
    // Enough LPs per worker that a straggler rolls back a small share of the worker's work.
    lps = options.mode == Mode::sequential ? 1u : threads * ranks * 32u;
  }
  lps = static_cast<unsigned>(std::min<std::uint64_t>(lps, n));
  if (lps < ranks)
    throw RunError("a run across " + std::to_string(ranks) +
                   " processes needs at least one LP per "
                   "process (" +
                   std::to_string(lps) + " LPs)");
  threads = std::min(threads, lps / ranks);
  s.threads = threads;
  s.lps = lps;
  s.ic = ranks > 1 ? ic : nullptr;
  s.rank = ranks > 1 ? ic->rank() : 0;
  s.ranks = ranks;
  s.even_blocks();
  switch (options.partition) {
    case Partitioning::block:
      s.lp_of = partition_block(n, lps);
      break;
    case Partitioning::round_robin:
      s.lp_of = partition_round_robin(n, lps);
      break;
    case Partitioning::model:
      s.lp_of = model.partition(lps);
      if (s.lp_of.empty()) s.lp_of = partition_block(n, lps);
      break;
  }
  if (s.lp_of.size() != n ||
      std::any_of(s.lp_of.begin(), s.lp_of.end(), [&](LpId l) { return l >= lps; }))
    throw RunError("model '" + std::string(model.name()) + "' returned an invalid partition");
  if (s.actors.empty()) {
    model.build_only([&s](ActorId a) { return s.local(a); });
    s.actors = model.actors();
    if (s.actors.size() != n)
      throw RunError("model '" + std::string(model.name()) + "' counted " + std::to_string(n) +
                     " actors but built " + std::to_string(s.actors.size()));
  }
  for (std::size_t i = 0; i < n; ++i) {
    ActorBase* a = s.actors[i];
    if (a == nullptr) {
      if (s.local(static_cast<ActorId>(i)))
        throw RunError("model '" + std::string(model.name()) + "' did not build its actor " +
                       std::to_string(i));
      continue;
    }
    bind_actor(s, *a, static_cast<ActorId>(i));
  }
  s.message_log = !options.message_log_path.empty() || bool(options.on_committed_message);
  s.profile_rows = !options.profile_path.empty() || bool(options.on_live);
  s.run_end = options.end_time;
  return s;
}

void bind_actor(const Setup& s, ActorBase& a, ActorId id) {
  a.id_ = id;
  a.send_seq_ = 0;
  a.rng_ = Rng(s.options.seed, id);
  a.lp_ = s.lp_of[id];
  a.saved_epoch_ = ~std::uint64_t{0};
}

CommitSink::CommitSink(Model& model, const RunOptions& options, const std::uint64_t* resume_at,
                       const Pacer* pacer)
    : model_(model), pacer_(pacer) {
  if (options.on_committed_message) on_message_ = &options.on_committed_message;
  const std::string& path = options.message_log_path;
  // Across processes only rank 0 delivers; the others ship their records to it.
  if (path.empty() || (options.interconnect != nullptr && options.interconnect->rank() != 0))
    return;
  if (resume_at != nullptr) {
    log_.reopen(path, *resume_at, model.output_status());
    return;
  }
  log_.open(path, model.output_status());
  log_.record(std::string_view("time,sender,receiver,type\n"));
}

void CommitSink::deliver(const OutputRecord& r) {
  // A paced run: the executors hold execution back already, but a record that comes out early
  // (lock-step merges a window's, optimistic mode commits up to GVT) waits for its time here,
  // the one place every committed record passes. After a stop or an interrupt, what is left
  // goes at once (Pacer): the run is ending.
  if (pacer_ != nullptr && r.key.time > paced_to_) [[unlikely]] {
    pacer_->wait_until(r.key.time);
    paced_to_ = r.key.time;
  }
  if (r.channel != kMessageLogChannel) {
    model_.on_commit(r);
    return;
  }
  const auto& m = r.as<MessageLogRecord>();
  if (on_message_ != nullptr) (*on_message_)({r.key, m.dst, m.type, m.digest});
  if (!log_.is_open()) return;
  log_.printf("%.17g,%u,%u,%s\n", r.key.time, r.key.src, m.dst,
              model_.message_name(m.type).c_str());
}

std::uint64_t CommitSink::finish_model() {
  log_.close();
  const std::uint64_t digest = model_.finish();
  throw_if_failed();
  return digest;
}

void CommitSink::interrupt_model(Time gvt) {
  log_.close();
  model_.interrupted(gvt);
  throw_if_failed();
}

Progress::Progress(bool print, std::string_view mode, Time end, const Pacer* pacer,
                   const std::function<void(const LiveReport&)>* live)
    : print_(print),
      mode_(mode),
      end_(end),
      pacer_(pacer),
      live_(live != nullptr && *live ? live : nullptr),
      start_(std::chrono::steady_clock::now()),
      last_(start_),
      last_live_(start_) {}

bool Progress::due() const {
  if (!print_ && live_ == nullptr) return false;  // no clock read where nothing is reported
  const auto now = std::chrono::steady_clock::now();
  return (print_ && now - last_ >= std::chrono::seconds(1)) ||
         (live_ != nullptr && now - last_live_ >= std::chrono::milliseconds(500));
}

void Progress::maybe_print(Time gvt, std::uint64_t committed, std::uint64_t processed) {
  const auto now = std::chrono::steady_clock::now();
  if (live_ != nullptr && now - last_live_ >= std::chrono::milliseconds(500)) {
    LiveReport r;
    r.wall_seconds = std::chrono::duration<double>(now - start_).count();
    r.gvt = gvt;
    r.committed = committed;
    r.processed = processed;
    if (pacer_ != nullptr) {
      r.lag = pacer_->lag();
      r.lag_max = pacer_->lag_max();
    }
    r.lp_rollbacks = lp_rollbacks_;
    (*live_)(r);
    last_live_ = now;
  }
  if (!(print_ && now - last_ >= std::chrono::seconds(1))) return;
  const double dt = std::chrono::duration<double>(now - last_).count();
  const double rate = static_cast<double>(committed - last_committed_) / dt;
  const double eff =
      processed ? 100.0 * static_cast<double>(committed) / static_cast<double>(processed) : 100.0;
  std::fprintf(stderr,
               "\r[%s] gvt %.6g / %.6g  committed %" PRIu64 "  %.3g ev/s  efficiency %.1f%%   ",
               mode_.c_str(), gvt, end_, committed, rate, eff);
  if (pacer_ != nullptr)
    std::fprintf(stderr, "lag %.3g (max %.3g)   ", pacer_->lag(), pacer_->lag_max());
  std::fflush(stderr);
  last_ = now;
  last_committed_ = committed;
  printed_ = true;
}

void Progress::finish() {
  if (printed_) std::fputc('\n', stderr);
}

std::string lookahead_violation(std::string_view mode, const Model& model, ActorId src,
                                const Event& e, Time delay, Time lookahead, Time now) {
  const std::string type = model.message_name(e.type_);
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "%.*s mode: actor %u sent a '%s' message with delay %.17g, below the model's "
                "lookahead %.17g (at time %.17g)",
                static_cast<int>(mode.size()), mode.data(), src, type.c_str(), delay, lookahead,
                now);
  return buf;
}

double peak_rss_mb() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_maxrss) / 1024.0;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void finish_stats(RunStats& s, const Setup& setup, std::chrono::steady_clock::time_point t0) {
  s.wall_seconds = seconds_since(t0);
  s.model = std::string(setup.model.name());
  s.mode = setup.options.mode;
  s.threads = setup.threads;
  s.lps = setup.lps;
  s.actors = setup.actors.size();
  s.seed = setup.options.seed;
  s.end_time = setup.options.end_time;
  if (!s.interrupted) s.gvt_reached = s.end_time;
  s.window = setup.options.mode == Mode::optimistic ? setup.options.window : 0.0;
  // Coasting forward re-executes events: work done, like any processed event.
  const std::uint64_t work = s.events_processed + s.events_coasted;
  s.efficiency = work ? static_cast<double>(s.events_committed) / static_cast<double>(work) : 1.0;
  s.committed_events_per_second =
      s.wall_seconds > 0 ? static_cast<double>(s.events_committed) / s.wall_seconds : 0.0;
  s.peak_rss_mb = peak_rss_mb();
}

}  // namespace detail

namespace detail {

RunStats run_mode(Setup& setup) {
  switch (setup.options.mode) {
    case Mode::sequential:
      return run_sequential(setup);
    case Mode::lockstep:
      return run_lockstep(setup);
    case Mode::optimistic:
      return run_optimistic(setup);
  }
  throw RunError("unknown mode");
}

void add_rollback_cause(std::vector<RollbackCause>& causes, RollbackCause c) {
  auto it = std::find_if(causes.begin(), causes.end(),
                         [&](const RollbackCause& k) { return k.type == c.type; });
  if (it == causes.end()) {
    causes.push_back(std::move(c));
  } else {
    it->primary += c.primary;
    it->secondary += c.secondary;
  }
}

// External inputs (external.hpp): the run must be able to take them where they are promised.
void check_inputs(const ExternalInputs& in, const Setup& setup) {
  const Time la = std::max(0.0, setup.model.lookahead());
  if (!(in.delay() > 0) || in.delay() < la)
    throw RunError("external inputs enter " + std::to_string(in.delay()) +
                   " after the clock, which must be > 0 and at least the model's lookahead (" +
                   std::to_string(la) + ")");
  if (!in.replay() && !(setup.options.realtime > 0))
    throw RunError(
        "live external inputs need a paced run (run.realtime > 0): they are timed by the wall "
        "clock");
  if (setup.ranks > 1) throw RunError("external inputs are taken by a run of one process only");
  if (setup.options.checkpoint_every > 0 || setup.options.resume != nullptr)
    throw RunError("external inputs cannot be combined with checkpoints (yet)");
}

}  // namespace detail

RunStats run(Model& model, const RunOptions& options) {
  detail::Setup setup = detail::prepare(model, options);
  // For the whole run, segments included: what it holds between them is still in transit.
  std::optional<detail::ProgressThread> progress;
  if (setup.ic != nullptr && options.mpi_progress == MpiProgress::thread) {
    progress.emplace(*setup.ic, detail::spin_limit(setup.spinning_threads(), options.tuning.spin));
    setup.ic = &*progress;
  }
  std::optional<detail::Pacer> pacer;
  if (options.realtime > 0) {
    pacer.emplace(options.realtime, options.resume != nullptr ? options.resume->time : 0.0,
                  options.stop, options.interrupt);
    setup.pacer = &*pacer;
  }
  if (ExternalInputs* in = options.inputs != nullptr ? options.inputs : model.external_inputs()) {
    check_inputs(*in, setup);
    setup.inputs = in;
    std::function<Time()> clock;
    if (pacer) clock = [p = &*pacer] { return p->now(); };
    in->start(static_cast<ActorId>(setup.actors.size()), std::move(clock));
  }
  // The clock stops with the run, whatever ends it: the Pacer goes with this frame.
  struct StopInputs {
    ExternalInputs* in;
    ~StopInputs() {
      if (in != nullptr) in->stop();
    }
  } stop_inputs{setup.inputs};
  RunStats s = options.checkpoint_every > 0 || options.resume != nullptr ||
                       detail::rank_balance_period(setup) > 0
                   ? detail::run_segmented(setup)
                   : detail::run_mode(setup);
  if (setup.ranks > 1) s.mpi_progress = options.mpi_progress;
  if (pacer) {
    pacer->observe(detail::kInf);  // the lag up to the end
    s.realtime = options.realtime;
    s.lag_max = pacer->lag_max();
    s.lag_mean = pacer->lag_mean();
  }
  return s;
}

std::string stats_json(const RunStats& s) {
  // ordered_json keeps the fields in the order a reader scans them: identity, counts, times.
  nlohmann::ordered_json j;
  j["status"] = s.interrupted ? "interrupted" : "complete";
  j["model"] = s.model;
  j["mode"] = to_string(s.mode);
  j["threads"] = s.threads;
  j["lps"] = s.lps;
  j["actors"] = s.actors;
  j["seed"] = s.seed;
  j["end_time"] = s.end_time;
  j["gvt_reached"] = s.gvt_reached;
  j["events_committed"] = s.events_committed;
  j["events_processed"] = s.events_processed;
  j["events_rolled_back"] = s.events_rolled_back;
  j["rollbacks"] = s.rollbacks;
  j["primary_rollbacks"] = s.primary_rollbacks;
  j["secondary_rollbacks"] = s.secondary_rollbacks;
  j["anti_messages"] = s.anti_messages;
  j["window"] = s.window;
  j["gvt_rounds"] = s.gvt_rounds;
  j["lp_migrations"] = s.lp_migrations;
  if (s.ranks > 1) j["rank_lp_moves"] = s.rank_lp_moves;
  j["throttle_rounds"] = s.throttle_rounds;
  j["gvt_violations"] = s.gvt_violations;
  j["events_coasted"] = s.events_coasted;
  j["events_safe"] = s.events_safe;
  j["safe_horizon_violations"] = s.safe_horizon_violations;
  j["events_committed_early"] = s.events_committed_early;
  j["efficiency"] = s.efficiency;
  j["wall_seconds"] = s.wall_seconds;
  j["committed_events_per_second"] = s.committed_events_per_second;
  j["peak_rss_mb"] = s.peak_rss_mb;
  j["twin_wall_seconds"] = s.twin_wall_seconds;
  j["fingerprint"] = to_hex(s.fingerprint);
  j["realtime"] = s.realtime;
  j["lag_max"] = s.lag_max;
  j["lag_mean"] = s.lag_mean;
  j["external_inputs"] = s.external_inputs;
  j["idle_seconds"] = s.idle_seconds;
  j["ranks"] = s.ranks;
  if (s.ranks > 1) j["mpi_progress"] = to_string(s.mpi_progress);
  if (!s.per_rank.empty()) {
    auto& ranks = j["per_rank"] = nlohmann::ordered_json::array();
    for (std::size_t i = 0; i < s.per_rank.size(); ++i) {
      const RankStats& r = s.per_rank[i];
      ranks.push_back({{"rank", i},
                       {"events_committed", r.events_committed},
                       {"events_processed", r.events_processed},
                       {"events_rolled_back", r.events_rolled_back},
                       {"rollbacks", r.rollbacks},
                       {"anti_messages", r.anti_messages},
                       {"messages_sent", r.messages_sent},
                       {"anti_messages_sent", r.anti_messages_sent},
                       {"messages_received", r.messages_received},
                       {"bytes_sent", r.bytes_sent},
                       {"bytes_received", r.bytes_received},
                       {"idle_seconds", r.idle_seconds},
                       {"wall_seconds", r.wall_seconds},
                       {"peak_rss_mb", r.peak_rss_mb}});
    }
  }
  auto& per_lp = j["per_lp"] = nlohmann::ordered_json::array();
  for (std::size_t i = 0; i < s.per_lp.size(); ++i) {
    const auto& l = s.per_lp[i];
    per_lp.push_back({{"lp", i},
                      {"committed", l.committed},
                      {"processed", l.processed},
                      {"rolled_back", l.rolled_back},
                      {"rollbacks", l.rollbacks}});
  }
  auto& causes = j["rollback_causes"] = nlohmann::ordered_json::array();
  for (const auto& c : s.rollback_causes)
    causes.push_back({{"type", c.type}, {"primary", c.primary}, {"secondary", c.secondary}});
  // Names come from models: bytes that are not UTF-8 become U+FFFD rather than a throw.
  return j.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace) + "\n";
}

}  // namespace uavwarp
