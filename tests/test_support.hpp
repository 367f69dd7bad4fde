// Shared helpers for the kernel tests: PHOLD runners, a scriptable test model whose actors send
// pre-planned messages (exact Time Warp scenarios), and drivers for the optimistic executor's
// Cluster that run it on the calling thread (deterministic rollbacks).
#pragma once

#include <gtest/gtest.h>
#include <stdlib.h>

#include <Eigen/Core>
#include <bit>
#include <cereal/types/vector.hpp>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "executor.hpp"
#include "optimistic/cluster.hpp"
#include "phold/phold.hpp"
#include "uavwarp/cereal_eigen.hpp"
#include "uavwarp/context.hpp"
#include "uavwarp/digest.hpp"
#include "uavwarp/model.hpp"
#include "uavwarp/run.hpp"

namespace uwtest {

using uavwarp::ActorBase;
using uavwarp::ActorId;
using uavwarp::Context;
using uavwarp::Event;
using uavwarp::EventKey;
using uavwarp::LpId;
using uavwarp::Mode;
using uavwarp::Model;
using uavwarp::RunError;
using uavwarp::RunOptions;
using uavwarp::RunStats;
using uavwarp::Time;
namespace phold = uavwarp::phold;
namespace opt = uavwarp::detail::optimistic;

// ---- small utilities ----

// Seeds per load in the long loops: UAVWARP_TEST_SEEDS overrides the default (sanitizer builds
// set it lower).
inline unsigned test_seeds(unsigned def) {
  if (const char* s = std::getenv("UAVWARP_TEST_SEEDS")) {
    const long v = std::strtol(s, nullptr, 10);
    if (v > 0) return static_cast<unsigned>(v);
  }
  return def;
}

inline RunOptions options(Mode mode, unsigned threads = 1, unsigned lps = 1, Time end = 20.0,
                          std::uint64_t seed = 1, unsigned chi = 1) {
  RunOptions o;
  o.mode = mode;
  o.threads = threads;
  o.lps = lps;
  o.end_time = end;
  o.seed = seed;
  o.checkpoint_interval = chi;
  return o;
}

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A fresh directory under the test temp dir, removed on destruction.
class TempDir {
 public:
  TempDir() {
    std::string tmpl = ::testing::TempDir() + "uavwarp-test-XXXXXX";
    if (::mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::string str() const { return path_.string(); }

 private:
  std::filesystem::path path_;
};

// Runs a fresh PHOLD model (opening its outputs in out_dir when given).
inline RunStats run_phold(const phold::Params& p, const RunOptions& o,
                          const std::string& out_dir = {}, std::uint64_t* received = nullptr) {
  phold::PholdModel model(p);
  if (!out_dir.empty()) model.open_outputs(out_dir);
  RunStats s = uavwarp::run(model, o);
  if (received) *received = model.total_received();
  return s;
}

// ---- ScriptModel ----

struct ScriptMsg {
  static constexpr uavwarp::MsgType kType = 7;
  std::uint32_t tag;
  std::uint32_t hops;
};

// The record every handled event emits (committed-only output).
struct ScriptRecord {
  std::uint32_t tag;
  std::uint32_t hops;
};

inline constexpr ActorId kSelf = ~ActorId{0};

// One planned send: to dst (kSelf: the handling actor) after delay, carrying tag.
struct Send {
  ActorId dst;
  Time delay;
  std::uint32_t tag;
};

// A PHOLD-like rule: on `tag`, send one event to self (or, with probability remote, to a random
// actor) at now + lookahead + Exp(mean), carrying the same tag.
struct RandomRule {
  double remote = 0.5;
  Time lookahead = 0.0;
  double mean = 1.0;
};

// Trivially copyable state: saved by memcpy.
struct PlainState {
  std::uint64_t h = 0x1234;
  std::uint64_t count = 0;
  double acc = 0.0;
};

// A state that is not trivially copyable: saved through Cereal (Eigen members, a vector).
struct CerealState {
  std::uint64_t h = 0x1234;
  std::uint64_t count = 0;
  Eigen::Vector3d pos = Eigen::Vector3d::Zero();
  Eigen::Vector3d vel = Eigen::Vector3d::Zero();
  // Never empty: an empty vector trips the StateWriter bug that
  // StateSaving.CerealStateWithEmptyVectorIsWellDefined isolates (UBSan aborts the whole test).
  std::vector<std::uint32_t> tags = {7};
  template <class A>
  void serialize(A& a) {
    a(h, count, pos, vel, tags);
  }
};

// Actors send pre-planned messages: init sends per actor, and per-tag rules for what an actor
// does on receiving a tag. Every event draws from the actor's RNG and folds its full key (time,
// gen, src, seq), its tag and the draw into the actor's state, so a wrong restore, a wrong RNG
// counter or a wrong send_seq after a rollback shows up in the final digest.
class ScriptModel final : public Model {
 public:
  enum class StateKind { plain, cereal };

  // What one committed record said (delivered through on_commit).
  struct Committed {
    EventKey key;
    ActorId actor;
    std::uint32_t tag;
    std::uint32_t hops;
    friend bool operator==(const Committed&, const Committed&) = default;
  };

  explicit ScriptModel(ActorId actors, StateKind kind = StateKind::plain, Time lookahead = 0.0)
      : lookahead_(lookahead), kind_(kind), init_(actors), executed_(actors) {
    for (ActorId a = 0; a < actors; ++a) {
      if (kind == StateKind::plain)
        owned_.push_back(std::make_unique<Act<PlainState>>(*this));
      else
        owned_.push_back(std::make_unique<Act<CerealState>>(*this));
      ptrs_.push_back(owned_.back().get());
    }
  }

  ScriptModel& init(ActorId a, Send s) {
    init_[a].push_back(s);
    return *this;
  }
  ScriptModel& on(std::uint32_t tag, std::vector<Send> sends) {
    rules_[tag] = std::move(sends);
    return *this;
  }
  ScriptModel& random(std::uint32_t tag, RandomRule r) {
    random_[tag] = r;
    return *this;
  }
  // On `tag`, the handler calls ctx.fail() when the actor's event count (this event included)
  // equals `at_count` (0: always). The message names the actor, time and count.
  ScriptModel& fail_on(std::uint32_t tag, std::uint64_t at_count = 0) {
    fail_[tag] = at_count;
    return *this;
  }
  // No committed-output records (tests that must not depend on the output path).
  ScriptModel& no_output() {
    emit_ = false;
    return *this;
  }
  ScriptModel& set_partition(std::vector<LpId> p) {
    partition_ = std::move(p);
    return *this;
  }

  std::string_view name() const override { return "script"; }
  std::span<ActorBase* const> actors() override { return ptrs_; }
  Time lookahead() const override { return lookahead_; }
  std::vector<LpId> partition(LpId lps) const override {
    (void)lps;
    return partition_;
  }
  void on_commit(const uavwarp::OutputRecord& r) override {
    const auto& rec = r.as<ScriptRecord>();
    committed.push_back({r.key, r.actor, rec.tag, rec.hops});
  }
  std::uint64_t finish() override {
    uavwarp::Digest d;
    for (ActorId a = 0; a < ptrs_.size(); ++a) d.add(state_digest(a));
    return d.value();
  }

  // The actor's state folded into one number.
  std::uint64_t state_digest(ActorId a) const {
    uavwarp::Digest d;
    if (kind_ == StateKind::plain) {
      const auto& s = static_cast<const Act<PlainState>&>(*owned_[a]).state;
      d.add(s.h).add(s.count).add(s.acc);
    } else {
      const auto& s = static_cast<const Act<CerealState>&>(*owned_[a]).state;
      d.add(s.h).add(s.count);
      for (int i = 0; i < 3; ++i) d.add(s.pos[i]).add(s.vel[i]);
      for (auto t : s.tags) d.add(std::uint64_t{t});
    }
    return d.value();
  }
  // Events the actor's state has seen (restored on rollback).
  std::uint64_t count(ActorId a) const {
    if (kind_ == StateKind::plain)
      return static_cast<const Act<PlainState>&>(*owned_[a]).state.count;
    return static_cast<const Act<CerealState>&>(*owned_[a]).state.count;
  }
  std::uint64_t total_count() const {
    std::uint64_t n = 0;
    for (ActorId a = 0; a < ptrs_.size(); ++a) n += count(a);
    return n;
  }
  // Every on_event call on the actor, rolled back and coast-forward ones included (observation
  // only, not state). Written only by the thread that owns the actor.
  const std::vector<EventKey>& executed(ActorId a) const { return executed_[a]; }
  ActorBase& actor(ActorId a) { return *owned_[a]; }

  std::vector<Committed> committed;

 private:
  template <class S>
  class Act final : public uavwarp::Actor<S> {
   public:
    explicit Act(ScriptModel& m) : m_(m) {}
    void init(Context& ctx) override {
      for (const Send& s : m_.init_[ctx.self()])
        ctx.send(s.dst == kSelf ? ctx.self() : s.dst, s.delay, ScriptMsg{s.tag, 0});
    }
    void on_event(Context& ctx, const Event& ev) override {
      m_.executed_[ctx.self()].push_back(ev.key());
      const ScriptMsg& m = ev.as<ScriptMsg>();
      const EventKey& k = ctx.current_key();
      const double u = ctx.rng().uniform();
      S& st = this->state;
      std::uint64_t h = st.h;
      h = uavwarp::mix64(h ^ std::bit_cast<std::uint64_t>(k.time));
      h = uavwarp::mix64(h ^ (std::uint64_t{k.gen} << 32 | k.src));
      h = uavwarp::mix64(h ^ k.seq);
      h = uavwarp::mix64(h ^ (std::uint64_t{m.hops} << 32 | m.tag));
      h = uavwarp::mix64(h ^ std::bit_cast<std::uint64_t>(u));
      st.h = h;
      ++st.count;
      if constexpr (std::is_same_v<S, PlainState>) {
        st.acc += u * k.time;
      } else {
        st.pos += Eigen::Vector3d(u, k.time, static_cast<double>(m.hops));
        st.vel = 0.5 * st.vel + Eigen::Vector3d(1.0, u, -u);
        st.tags.push_back(m.tag);
      }
      if (auto it = m_.rules_.find(m.tag); it != m_.rules_.end())
        for (const Send& s : it->second)
          ctx.send(s.dst == kSelf ? ctx.self() : s.dst, s.delay, ScriptMsg{s.tag, m.hops + 1});
      if (auto it = m_.random_.find(m.tag); it != m_.random_.end()) {
        const RandomRule& r = it->second;
        auto& rng = ctx.rng();
        ActorId dst = ctx.self();
        if (rng.uniform() < r.remote) dst = static_cast<ActorId>(rng.below(ctx.actor_count()));
        ctx.send(dst, r.lookahead + rng.exponential(r.mean), ScriptMsg{m.tag, m.hops + 1});
      }
      if (m_.emit_) ctx.emit(0, ScriptRecord{m.tag, m.hops});
      if (auto it = m_.fail_.find(m.tag);
          it != m_.fail_.end() && (it->second == 0 || it->second == st.count))
        ctx.fail("actor " + std::to_string(ctx.self()) + " failed at t=" + std::to_string(k.time) +
                 " count " + std::to_string(st.count));
    }

   private:
    ScriptModel& m_;
  };

  Time lookahead_;
  StateKind kind_;
  std::vector<std::unique_ptr<ActorBase>> owned_;
  std::vector<ActorBase*> ptrs_;
  std::vector<std::vector<Send>> init_;
  std::map<std::uint32_t, std::vector<Send>> rules_;
  std::map<std::uint32_t, RandomRule> random_;
  std::map<std::uint32_t, std::uint64_t> fail_;
  bool emit_ = true;
  std::vector<LpId> partition_;
  std::vector<std::vector<EventKey>> executed_;
};

// Reference result of a model: a sequential run.
struct Reference {
  RunStats stats;
  std::vector<ScriptModel::Committed> committed;
};

inline Reference run_sequential(ScriptModel& m, RunOptions o) {
  o.mode = Mode::sequential;
  o.threads = 1;
  Reference r;
  r.stats = uavwarp::run(m, o);
  r.committed = m.committed;
  return r;
}

// ---- the optimistic executor on the calling thread ----

// A Cluster (workers, LPs, initial sends done) that a test drives step by step. The adaptive
// lead over the slowest worker is off unless asked for: it would undo the skew a test builds on
// purpose (and it reads worker hints a single-threaded driver refreshes only now and then).
class Harness {
 public:
  Harness(Model& m, RunOptions o, bool adaptive_window = false)
      : model(m),
        setup(uavwarp::detail::prepare(m, with_mode(o, adaptive_window))),
        cluster(setup) {
    // Every send lands in the destination's inbox at once: the cases follow messages one by one.
    for (auto& w : cluster.workers) w->set_flush_every(1);
  }

  opt::Worker& w(unsigned i) { return *cluster.workers.at(i); }
  opt::Lp& lp(LpId l) { return cluster.lp(l); }
  RunStats stats() { return cluster.stats(); }
  double gvt() const { return cluster.sh.rounds.gvt(); }
  // Call once, after the run (the model's finish() closes its outputs).
  std::uint64_t fingerprint() { return cluster.sh.fp.combine(model.finish()); }
  void run_to_end(unsigned gvt_every = 16) { opt::run_to_end(cluster, gvt_every); }

  Model& model;
  uavwarp::detail::Setup setup;
  opt::Cluster cluster;

 private:
  static RunOptions with_mode(RunOptions o, bool adaptive_window) {
    o.mode = Mode::optimistic;
    o.adaptive_window = adaptive_window;
    return o;
  }
};

// Skewed round-robin: worker 0 executes `ratio` events (without reading its inbox) for every one
// event of each other worker; a full GVT round every `gvt_every` passes, after which
// `after_round` (if any) inspects the cluster. Deterministic: the same model and options always
// give the same rollbacks. Committed output reaches the model's on_commit.
struct SkewOptions {
  unsigned ratio = 8;
  unsigned gvt_every = 4;
  std::uint64_t max_passes = 10'000'000;  // a livelock guard
};

inline std::uint64_t run_skewed(opt::Cluster& c, SkewOptions so = {},
                                const std::function<void(opt::Cluster&)>& after_round = {}) {
  opt::CommitThread commit(c.sh, c.sink);
  std::uint64_t n = 0;
  for (; !c.sh.stop.load() && n < so.max_passes; ++n) {
    bool all_finished = true;
    for (std::size_t i = 0; i < c.workers.size(); ++i) {
      auto& wk = *c.workers[i];
      wk.drain();
      wk.gvt_step();
      if (wk.finished()) continue;
      all_finished = false;
      const unsigned steps = i == 0 ? so.ratio : 1;
      for (unsigned s = 0; s < steps; ++s)
        if (!wk.step()) break;
    }
    if (all_finished) break;
    if (n % so.gvt_every == so.gvt_every - 1) {
      opt::run_gvt_round(c);
      if (after_round) after_round(c);
    }
    commit.collect(false);
  }
  commit.collect(true);
  return n;
}

// A seeded random interleaving of what worker threads do (run events, drain the inbox, take part
// in GVT rounds, start and complete rounds) and of the commit thread's passes: the schedules real
// threads produce (a worker skipping a round, the commit thread running between two workers'
// fossil collections), reproducibly, on one thread.
// `on_gvt` (if any) runs whenever a round completes. flush_every > 0: the workers batch their
// sends (set_flush_every(flush_every)), and the harness flushes a worker's outboxes as the
// worker loop does: after the burst that reaches flush_every events, and when it finds nothing
// to run; *held_back (if given) counts the flushes after which events still waited in an
// outbox (a full ring).
inline std::uint64_t run_interleaved(opt::Cluster& c, std::uint64_t seed,
                                     const std::function<void(opt::Cluster&)>& on_gvt = {},
                                     std::uint64_t max_actions = 20'000'000,
                                     unsigned flush_every = 0, std::uint64_t* held_back = nullptr) {
  std::vector<unsigned> since_flush(c.workers.size(), 0);
  if (flush_every > 0)
    for (auto& w : c.workers) w->set_flush_every(flush_every);
  opt::CommitThread commit(c.sh, c.sink);
  uavwarp::Rng rng(seed, 0xC0FFEE);
  std::uint64_t n = 0;
  std::uint64_t seen_round = 0;
  for (; !c.sh.stop.load() && n < max_actions; ++n) {
    if (on_gvt && c.sh.rounds.done() != seen_round) {
      seen_round = c.sh.rounds.done();
      on_gvt(c);
    }
    if ((n & 63) == 0) {
      bool all = true;
      for (auto& w : c.workers) all &= w->finished();
      if (all) break;
    }
    const std::size_t wi = rng.below(c.workers.size());
    auto& w = *c.workers[wi];
    const auto action = rng.below(100);
    if (action < 70) {  // run a burst of events
      const auto k = 1 + rng.below(16);
      bool idle = false;
      for (std::uint64_t i = 0; i < k && !w.finished(); ++i, ++since_flush[wi])
        if (!w.step()) {
          idle = true;
          break;
        }
      if (flush_every > 0 && (idle || since_flush[wi] >= flush_every)) {
        w.flush_sends();
        since_flush[wi] = 0;
        if (held_back && w.unflushed() > 0) ++*held_back;
      }
    } else if (action < 82) {
      w.drain();
    } else if (action < 90) {
      w.gvt_step();
    } else if (action < 92) {
      w.maybe_start_round();
    } else if (action < 96) {
      if (w.my_round() > c.sh.rounds.done()) w.try_complete(w.my_round());
    } else {
      commit.collect(false);
    }
  }
  commit.collect(true);
  return n;
}

// A PHOLD run through the skewed harness: stats and fingerprint.
struct HarnessResult {
  RunStats stats;
  std::uint64_t fingerprint = 0;
  std::uint64_t received = 0;
  bool finished = false;
  std::string failure;  // the run's error, if it stopped with one
};

inline HarnessResult run_phold_skewed(const phold::Params& p, RunOptions o, SkewOptions so = {},
                                      bool adaptive_window = false) {
  phold::PholdModel model(p);
  HarnessResult r;
  {
    Harness h(model, o, adaptive_window);
    const std::uint64_t passes = run_skewed(h.cluster, so);
    r.finished = passes < so.max_passes && !h.cluster.sh.stop.load();
    if (h.cluster.sh.failure) r.failure = *h.cluster.sh.failure;
    r.stats = h.stats();
    r.fingerprint = h.fingerprint();
  }
  r.received = model.total_received();
  return r;
}

}  // namespace uwtest
