#include "uav/uav_model.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>
#include <thread>
#include <type_traits>

#include "uav/actors/abs.hpp"
#include "uav/actors/broker.hpp"
#include "uav/actors/external_vehicle.hpp"
#include "uav/actors/gcs.hpp"
#include "uav/actors/obstacle.hpp"
#include "uav/actors/sensor.hpp"
#include "uav/actors/target.hpp"
#include "uav/actors/uav.hpp"
#include "uav/feed/feed_protocol.hpp"
#include "uav/feed/feed_replay.hpp"
#include "uav/feed/feed_server.hpp"
#include "uav/scenario/partition.hpp"
#include "uavwarp/string_literal.hpp"

#include <nlohmann/json.hpp>

namespace uavwarp::uav {
namespace {

// Adds actor `id` (of kind A; nullptr: not built here) to the totals.
template <class A>
void count(ActorTotals& t, ActorId id, const ActorBase* actor) {
  if (actor == nullptr) return;
  const auto& s = static_cast<const A&>(*actor).state;
  t.add(id, s.sent);
  if constexpr (std::is_same_v<A, UavActor>) {
    t.contacts_dropped += s.contacts_dropped;
    t.knowledge_evicted += s.known.evicted;
    const TeamCounters& c = s.team.counts;
    t.calls += c.calls;
    t.bids += c.bids;
    t.awards += c.awards;
    t.declines += c.declines;
    t.reassignments += c.reassignments;
    t.decommits += c.decommits;
    t.secessions += c.secessions;
    t.external_sightings += s.external_sightings;
    t.external_heard += s.external_heard;
  }
  if constexpr (std::is_same_v<A, AbsActor>) {
    t.external_failed_at_abs += s.failed;
    t.external_slots_released += s.slots_released;
  }
  if constexpr (std::is_same_v<A, ExternalVehicleActor>) {
    t.external_connected += s.link != Link::waiting;  // a hello came
    t.external_lost += s.link == Link::lost;
    t.external_states += s.states;
    t.external_radios += s.radios;
    t.external_reports += s.reports;
    t.external_deliveries += s.deliveries;
  }
}

// The twin on its own: one thread, one LP.
RunOptions sequential(RunOptions o) {
  o.mode = Mode::sequential;
  o.threads = o.lps = 1;
  return o;
}

}  // namespace

UavModel::UavModel(const Params& p, const RunOptions& options, std::string listing,
                   const std::string& origin)
    : sc_(make_scenario(p, options.seed, origin)), options_(options), listing_(std::move(listing)) {
  collector_ = std::make_unique<Collector>(sc_);
  external_frames_.assign(sc_.layout.externals,
                          UavFrame{kBroadcast, Phase::landed, Role::none, 0, -1, -1, 0, 0, 0, 0});
  metrics_.strategy = to_string(p.uav.strategy);
  metrics_.count_uavs = p.targets.count_uavs;
  if (p.mnt > 0) {
    metrics_.mnt = p.mnt;
    mnt_known_ = true;
  }
  const FeedParams& f = p.feed;
  if (!f.listen.empty()) {
    if (!(options.realtime > 0))
      throw ConfigError(origin +
                        ": key 'feed.listen': a live feed needs a paced run (run.realtime "
                        "> 0, or --realtime): the vehicles' inputs are timed by the "
                        "wall clock");
    inputs_ = std::make_unique<ExternalInputs>(sc_.dt());
  } else if (!f.replay.empty()) {
    inputs_ = std::make_unique<ExternalInputs>(sc_.dt(), feed::read_recording(f.replay, sc_));
  }
  if (inputs_ && (options.checkpoint_every > 0 || options.resume != nullptr))
    throw ConfigError(origin + ": key '" +
                      std::string(f.listen.empty() ? "feed.replay" : "feed.listen") +
                      "': a run with a feed cannot be checkpointed or resumed (yet)");
}

// Ids as in Layout: UAVs, targets, obstacles, GCS, ABS, sensor cells, broker cells.
void UavModel::build(const std::function<bool(ActorId)>& local) {
  const Layout& l = sc_.layout;
  owned_.resize(l.actors());
  // Builds an actor wanted and not built yet, destroys one built and no longer wanted (a rebuild:
  // rebuild_only).
  auto place = [&](ActorId id, auto&& make) {
    if (local && !local(id))
      owned_[id].reset();
    else if (!owned_[id])
      owned_[id] = make();
  };
  for (std::uint32_t i = 0; i < l.uavs; ++i)
    place(l.uav(i), [&] { return std::make_unique<UavActor>(sc_, i); });
  for (std::uint32_t j = 0; j < l.targets; ++j)
    place(l.target(j), [&] { return std::make_unique<TargetActor>(sc_, j); });
  for (std::uint32_t k = 0; k < l.obstacles(); ++k)
    place(l.obstacle(k), [&] { return std::make_unique<ObstacleActor>(sc_, k); });
  place(l.gcs(), [&] { return std::make_unique<GcsActor>(sc_); });
  place(l.abs(), [&] { return std::make_unique<AbsActor>(sc_); });
  for (std::uint32_t c = 0; c < l.sensor_cells; ++c)
    place(l.sensor(c), [&] { return std::make_unique<SensorCellActor>(sc_, c); });
  for (std::uint32_t c = 0; c < l.broker_cells; ++c)
    place(l.broker(c), [&] { return std::make_unique<BrokerCellActor>(sc_, c); });
  for (std::uint32_t k = 0; k < l.externals; ++k)
    place(l.external(k), [&] { return std::make_unique<ExternalVehicleActor>(sc_, k); });
  ptrs_.clear();
  for (auto& a : owned_) ptrs_.push_back(a.get());
  built_ = true;
}

std::span<ActorBase* const> UavModel::actors() {
  if (!built_) build({});
  return ptrs_;
}

void UavModel::build_only(const std::function<bool(ActorId)>& local) {
  if (built_) throw std::logic_error("uav: build_only() after the actors were built");
  build(local);
}

void UavModel::rebuild_only(const std::function<bool(ActorId)>& local) {
  build(local);
}

ActorTotals UavModel::built_totals() const {
  const Layout& l = sc_.layout;
  auto at = [&](ActorId id) { return id < owned_.size() ? owned_[id].get() : nullptr; };
  ActorTotals t;
  for (std::uint32_t i = 0; i < l.uavs; ++i) count<UavActor>(t, l.uav(i), at(l.uav(i)));
  for (std::uint32_t j = 0; j < l.targets; ++j) count<TargetActor>(t, l.target(j), at(l.target(j)));
  for (std::uint32_t k = 0; k < l.obstacles(); ++k)
    count<ObstacleActor>(t, l.obstacle(k), at(l.obstacle(k)));
  count<GcsActor>(t, l.gcs(), at(l.gcs()));
  count<AbsActor>(t, l.abs(), at(l.abs()));
  for (std::uint32_t c = 0; c < l.sensor_cells; ++c)
    count<SensorCellActor>(t, l.sensor(c), at(l.sensor(c)));
  for (std::uint32_t c = 0; c < l.broker_cells; ++c)
    count<BrokerCellActor>(t, l.broker(c), at(l.broker(c)));
  for (std::uint32_t k = 0; k < l.externals; ++k)
    count<ExternalVehicleActor>(t, l.external(k), at(l.external(k)));
  return t;
}

std::vector<std::byte> UavModel::final_share() const {
  return built_totals().to_bytes();
}

void UavModel::absorb_share(std::span<const std::byte> share) {
  const ActorTotals t = ActorTotals::from_bytes(share);
  if (!absorbed_) absorbed_.emplace();
  absorbed_->add(t);
}

std::string UavModel::message_name(MsgType type) const {
  const std::string_view n = message_kind_name(type);
  return n.empty() ? Model::message_name(type) : std::string(n);
}

std::vector<LpId> UavModel::partition(LpId lps) const {
  return spatial_partition(sc_, lps);
}

void UavModel::open_outputs(const std::string& out_dir) {
  out_dir_ = out_dir;
  if (!sc_.p.feed.listen.empty()) {
    // Vehicles may connect from here on; what they send before the run starts enters at its
    // first slice.
    if (out_dir.empty())
      std::fprintf(stderr,
                   "uavwarp: feed: no output directory (--out), so the feed is not recorded\n");
    try {
      server_ = std::make_unique<feed::FeedServer>(sc_, sc_.p.feed, *inputs_,
                                                   out_dir.empty() ? "" : out_dir + "/feed.jsonl");
    } catch (const std::runtime_error& e) {
      throw ConfigError(e.what());  // names feed.listen (the address is taken, say)
    }
    std::fprintf(stderr, "uavwarp: feed: listening on %s:%u for %u vehicle(s)\n",
                 sc_.p.feed.host.c_str(), server_->port(), sc_.p.feed.vehicles);
  }
  collector_->open(out_dir, output_status());
}

void UavModel::resume_outputs(const std::string& out_dir, std::span<const std::byte> saved) {
  out_dir_ = out_dir;
  collector_->resume(out_dir, saved, output_status());
}

double UavModel::measure_mnt(const Params& p, const RunOptions& options) {
  Params twin = p;
  twin.targets.count = 0;
  twin.targets.positions.clear();
  twin.output.trajectory = false;
  twin.mnt = 0;
  twin.feed = {};  // the twin flies the scenario's own UAVs only
  RunOptions o = options;
  o.progress = false;
  o.profile_path.clear();
  o.message_log_path.clear();
  o.on_committed_message = nullptr;  // the twin's messages are not the reported run's
  o.interconnect = nullptr;          // nor is it spread over the processes of the main run
  o.checkpoint_every = 0;            // nor checkpointed or resumed with it
  o.on_checkpoint = nullptr;
  o.resume = nullptr;
  o.realtime = 0;  // nor paced: it is a measurement, and its outputs go nowhere
  // An interrupt during the twin stops it (a partial twin has no mean navigation time).
  if (o.stop == nullptr) o.stop = o.interrupt;
  o.interrupt = nullptr;
  UavModel model(twin, o);
  run(model, o);
  return model.metrics().nt_mean;
}

// The twin's result does not depend on how it runs (the kernel's determinism), only its time does.
// Asked to, and with a core to spare, it runs sequentially beside the main run; otherwise it runs
// now, in the main run's own mode and threads (on 2 cores, large.toml to 400 s: 2.5 s
// sequentially, as long as the main run itself at T=2).
void UavModel::prepare(const RunOptions& options, Auxiliary how) {
  if (mnt_known_ || sc_.layout.targets == 0) return;
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  const unsigned busy = options.mode == Mode::sequential ? 1u
                        : options.threads == 0           ? cores
                                                         : options.threads;
  if (how == Auxiliary::beside && cores > busy) {
    RunOptions o = sequential(options);
    o.stop = &twin_stop_;  // (set by the destructor, after an interrupted run too)
    twin_ = std::async(std::launch::async, [this, p = sc_.p, o] {
      const auto t0 = std::chrono::steady_clock::now();
      const double mnt = measure_mnt(p, o);
      twin_wall_seconds_ =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      return mnt;
    });
    return;
  }
  const auto t0 = std::chrono::steady_clock::now();
  metrics_.mnt = measure_mnt(sc_.p, options);
  twin_wall_seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  metrics_.mnt_measured = true;
  mnt_known_ = true;
}

std::vector<std::string> UavModel::auxiliary_results() const {
  if (!(metrics_.mnt > 0)) return {};
  return {"metrics.mnt=" + float_literal(metrics_.mnt)};
}

UavModel::~UavModel() {
  // A run that ended early (an error) does not wait for the twin to reach its end time.
  twin_stop_.store(true, std::memory_order_relaxed);
}

std::string UavModel::live_state() const {
  nlohmann::json j;
  const Vec3 size = sc_.p.area.size;
  const Rect& m = sc_.p.area.mission;
  j["area"] = {size.x, size.y};
  j["mission"] = {m.x0, m.y0, m.x1, m.y1};
  j["base"] = {sc_.bases[0].x, sc_.bases[0].y};
  auto& uavs = j["uavs"] = nlohmann::json::array();
  for (const UavFrame& f : collector_->uav_frames())
    uavs.push_back({f.x, f.y, f.heading, static_cast<int>(f.phase), static_cast<int>(f.role)});
  auto& ext = j["externals"] = nlohmann::json::array();
  for (std::size_t k = 0; k < external_frames_.size(); ++k) {
    const UavFrame& f = external_frames_[k];
    if (f.uav != kBroadcast)  // it has been somewhere
      ext.push_back({f.x, f.y, f.heading, f.phase == Phase::mission ? 1 : 0, k});
  }
  auto& targets = j["targets"] = nlohmann::json::array();
  for (const TargetFrame& f : collector_->target_frames()) targets.push_back({f.x, f.y, f.value});
  auto& obstacles = j["obstacles"] = nlohmann::json::array();
  for (const ObstacleFrame& f : collector_->obstacle_frames()) obstacles.push_back({f.x, f.y});
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

void UavModel::on_commit(const OutputRecord& record) {
  if (record.channel == kExternalFrameChannel) {
    const UavFrame& f = record.as<UavFrame>();
    const std::uint32_t k = f.uav - sc_.layout.uavs;
    if (k < external_frames_.size()) external_frames_[k] = f;
    return;
  }
  if (record.channel == kFeedChannel) {  // to an external vehicle, live; a replay has none
    if (server_ && record.bytes.size() >= sizeof(FeedOutHeader)) {
      FeedOutHeader h;
      std::memcpy(&h, record.bytes.data(), sizeof h);
      server_->send(h.vehicle, feed::format_record(record.key.time, h,
                                                   record.bytes.subspan(sizeof(FeedOutHeader))));
    }
    return;
  }
  collector_->on_record(record);
}

void UavModel::compute_metrics() {
  Metrics& m = metrics_;
  const Layout& l = sc_.layout;
  // The message counters: summed from the actors, or from every process's share. Each actor
  // must count once.
  const ActorTotals total = absorbed_ ? *absorbed_ : built_totals();
  const std::uint64_t all = l.actors();
  if (total.actors != all || total.id_sum != all * (all - 1) / 2)
    throw RunError("uav: the message counters cover " + std::to_string(total.actors) + " of the " +
                   std::to_string(all) + " actors (" +
                   (absorbed_ ? "a share missing or absorbed twice" : "not all built here") + ")");
  m.uavs = l.uavs;
  m.targets = l.targets;
  double nt_sum = 0;
  m.uavs_landed = 0;
  m.services = 0;
  for (const UavResult& u : collector_->uavs()) {
    const double start = u.t_request >= 0 ? u.t_request : 0.0;
    const double end = u.t_landed >= 0 ? u.t_landed : options_.end_time;
    nt_sum += end - start;
    m.uavs_landed += u.t_landed >= 0;
    m.mission_end = std::max(m.mission_end, u.t_landed);
    m.services += u.served;
  }
  m.nt_mean = l.uavs ? nt_sum / l.uavs : 0.0;
  if (twin_.valid()) {  // the twin running beside the main run (prepare): its error is the run's
    m.mnt = twin_.get();
    m.mnt_measured = true;
    mnt_known_ = true;
  }
  if (!mnt_known_) {
    // The target-free twin: measured here when no one called prepare() (or this is the twin).
    if (l.targets == 0) {
      m.mnt = m.nt_mean;
    } else {
      m.mnt = measure_mnt(sc_.p, sequential(options_));
    }
    m.mnt_measured = true;
    mnt_known_ = true;
  }
  m.asc = m.nt_mean - m.mnt;
  m.targets_found = m.targets_emptied = 0;
  for (const TargetResult& t : collector_->targets()) {
    m.targets_found += t.found >= 0;
    m.targets_emptied += t.emptied >= 0;
  }
  m.utility_total = collector_->utility_total();
  m.time_to_50pct_utility = collector_->time_to_utility(50);
  m.time_to_90pct_utility = collector_->time_to_utility(90);
  std::uint64_t consumed = 0, servers = 0;
  for (const TargetResult& t : collector_->targets())
    if (!t.servers.empty()) {
      ++consumed;
      servers += t.servers.size();
    }
  m.mean_uavs_per_target =
      consumed ? static_cast<double>(servers) / static_cast<double>(consumed) : 0.0;
  m.collisions = collector_->collisions();
  m.collision_slices = collector_->collision_slices();
  m.trajectory_frames = collector_->trajectory_frames();

  m.contacts_dropped = total.contacts_dropped;
  m.knowledge_evicted = total.knowledge_evicted;
  const ActorTotals& cnp = total;
  m.messages_by_type.clear();
  m.kernel_messages_by_type.clear();
  m.radio_messages_by_kind.clear();
  for (MsgType t = 1; t < kMsgKinds; ++t) {
    // Cell clocks and registration copies depend on the split: kernel counts only.
    const bool split_dependent = t == kFlushMsg || t == kMissionCompleteMsg;
    if (!split_dependent) m.messages_by_type.emplace_back(message_kind_name(t), total.logical[t]);
    m.kernel_messages_by_type.emplace_back(message_kind_name(t), total.physical[t]);
  }
  for (std::size_t k = 1; k < total.radio.size(); ++k)
    m.radio_messages_by_kind.emplace_back(radio_kind_name(static_cast<RadioKind>(k)),
                                          total.radio[k]);

  m.external_slots = l.externals;
  m.external_vehicles = {{"connected", total.external_connected},
                         {"lost", total.external_lost},
                         {"failed_at_abs", total.external_failed_at_abs},
                         {"runway_slots_released", total.external_slots_released},
                         {"states", total.external_states},
                         {"radio_sent", total.external_radios},
                         {"reports", total.external_reports},
                         {"radio_received", total.external_deliveries},
                         {"sightings_by_uavs", total.external_sightings},
                         {"radio_heard_by_uavs", total.external_heard}};
  m.contract_net = {{"calls", cnp.calls},
                    {"bids", cnp.bids},
                    {"awards", cnp.awards},
                    {"declines", cnp.declines},
                    {"reassignments", cnp.reassignments},
                    {"decommits", cnp.decommits},
                    {"secessions", cnp.secessions}};

  Digest d(collector_->digest());
  d.add(m.mnt).add(m.asc).add(std::uint64_t{m.uavs_landed});
  for (const auto& [name, n] : m.messages_by_type) d.add(n);
  for (const auto& [name, n] : m.radio_messages_by_kind) d.add(n);
  for (const auto& [name, n] : m.contract_net) d.add(n);
  m.result_fingerprint = d.value();
}

void UavModel::write_tables() {
  // Written only when every stream got all its records: a table never sits beside a cut stream
  // as if the run had succeeded.
  if (out_dir_.empty() || output_status().failed()) return;
  const Layout& l = sc_.layout;
  std::string t = "uav,base,takeoff_request,takeoff,landing_request,landed,nt_seconds,services\n";
  for (std::uint32_t i = 0; i < l.uavs; ++i) {
    const UavResult& u = collector_->uavs()[i];
    const double start = u.t_request >= 0 ? u.t_request : 0.0;
    const double end = u.t_landed >= 0 ? u.t_landed : options_.end_time;
    append_format(t, "%u,%u,%.10g,%.10g,%.10g,%.10g,%.10g,%u\n", i, sc_.uav_base[i], u.t_request,
                  u.t_takeoff, u.t_land_request, u.t_landed, end - start, u.served);
  }
  if (!write_file_atomically(out_dir_ + "/uavs.csv", t, output_status())) return;
  t = "target,mobile,x0,y0,initial_value,found_time,found_by,emptied_time,value_left,served_by\n";
  for (std::uint32_t j = 0; j < l.targets; ++j) {
    const TargetResult& r = collector_->targets()[j];
    const TargetSpec& s = sc_.targets[j];
    std::string served;
    for (std::uint32_t u : r.servers) {
      if (!served.empty()) served += ';';
      served += std::to_string(u);
    }
    append_format(t, "%u,%d,%.3f,%.3f,%.10g,%.10g,%lld,%.10g,%.10g,", j, s.mobile ? 1 : 0, s.pos.x,
                  s.pos.y, sc_.p.targets.value, r.found, static_cast<long long>(r.finder),
                  r.emptied, r.value);
    t += served + "\n";
  }
  if (!write_file_atomically(out_dir_ + "/targets.csv", t, output_status())) return;
  write_file_atomically(out_dir_ + "/metrics.json", metrics_json(metrics_), output_status());
}

void UavModel::write_summary(const RunStats* stats) {
  if (out_dir_.empty() || output_status().failed()) return;
  const std::string path = out_dir_ + "/summary.json";
  // The summary finish() wrote lacks the kernel's statistics: it must not outlive a failure to
  // write the whole one.
  if (!write_file_atomically(path, summary_json(metrics_, options_.seed, listing_, stats),
                             output_status()) &&
      stats != nullptr)
    std::remove(path.c_str());
}

std::uint64_t UavModel::finish() {
  if (server_) server_->finish("complete");
  collector_->finish();
  compute_metrics();
  write_tables();
  write_summary(nullptr);  // completed by after_run() with the kernel statistics
  return metrics_.result_fingerprint;
}

void UavModel::interrupted(Time) {
  if (server_) server_->finish("interrupted");
  collector_->close_interrupted();
}

void UavModel::after_run(const RunStats& stats) {
  write_summary(&stats);
}

}  // namespace uavwarp::uav
