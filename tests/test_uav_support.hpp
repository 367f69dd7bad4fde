// Shared by the UAV model's tests: configs built from configs/small.toml, whole runs with their
// output files, and a driver that feeds hand-made events to one actor and records what it sends.
#pragma once

#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <new>
#include <sstream>
#include <string>
#include <vector>

#include "registry.hpp"
#include "uav/common/messages.hpp"
#include "uav/scenario/params.hpp"
#include "uav/scenario/scenario.hpp"
#include "uav/uav_model.hpp"
#include "uavwarp/config.hpp"
#include "uavwarp/context.hpp"
#include "uavwarp/run.hpp"

namespace uavtest {

namespace fs = std::filesystem;
using namespace uavwarp;
using namespace uavwarp::uav;

inline std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// One execution of a scenario: the mode, threads and LPs. kExecs: the four the interrupt and
// checkpoint tests run each case in (optimistic with many LPs and a wide window rolls back).
struct Exec {
  const char* mode;
  unsigned threads, lps;
};
inline const std::vector<Exec> kExecs = {
    {"sequential", 1, 1}, {"lockstep", 2, 3}, {"optimistic", 2, 3}, {"optimistic", 2, 16}};

// configs/small.toml with `overrides` ("key=value") applied.
inline Config small_config(const std::vector<std::string>& overrides = {}) {
  Config c = Config::load(std::string(UAVWARP_SOURCE_DIR) + "/configs/small.toml");
  for (const auto& o : overrides) c.set(o);
  return c;
}

// The parameters of configs/small.toml (with overrides), for hand-built scenarios.
inline Params small_params(const std::vector<std::string>& overrides = {}) {
  Config c = small_config(overrides);
  read_run_options(c);
  c.require_string("model");
  return read_params(c);
}

struct RunOutput {
  RunStats stats;
  Metrics metrics;
  std::map<std::string, std::string> files;  // output file name -> contents
};

// One whole run: the model from `config`, options from its [run]/[kernel] sections (then
// `tweak`, for options no config key reaches), output files read back from a fresh temporary
// directory.
inline RunOutput run_config(Config config, bool with_files = true,
                            const std::function<void(RunOptions&)>& tweak = {}) {
  RunOptions o = read_run_options(config);
  if (tweak) tweak(o);
  auto made = models::make_model(config, o);
  config.check_unknown();
  auto& model = dynamic_cast<UavModel&>(*made);
  fs::path dir;
  if (with_files) {
    std::string tmpl = (fs::temp_directory_path() / "uavwarp-uav-XXXXXX").string();
    if (::mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    dir = tmpl;
  }
  model.open_outputs(dir.string());
  model.prepare(o);
  RunOutput r;
  r.stats = run(model, o);
  if (!r.stats.interrupted) model.after_run(r.stats);  // as the CLI: a summary of a whole run
  r.metrics = model.metrics();
  if (with_files) {
    for (const auto& e : fs::directory_iterator(dir))
      r.files[e.path().filename()] = read_text(e.path());
    fs::remove_all(dir);
  }
  return r;
}

// ---- one actor, hand-fed ----

struct Sent {
  ActorId dst;
  Time delay;
  MsgType type;
  std::vector<std::byte> payload;
  template <class M>
  const M& as() const {
    return *reinterpret_cast<const M*>(payload.data());
  }
};

class FakeEngine final : public Engine {
 public:
  Event* allocate(std::size_t payload_bytes) override {
    blocks_.emplace_back(static_cast<std::byte*>(
        ::operator new (sizeof(Event) + payload_bytes, std::align_val_t{kPayloadAlign})));
    return ::new (blocks_.back().get()) Event{};
  }
  void send(Event* ev, Time delay) override {
    const auto* p = ev->payload_data();
    sent.push_back({ev->dst_, delay, ev->type_, std::vector<std::byte>(p, p + ev->size_)});
  }
  void emit(ChannelId, std::span<const std::byte>) override {}
  void fail(std::string message) override { failures.push_back(std::move(message)); }

  std::vector<Sent> sent;
  std::vector<std::string> failures;

 private:
  struct Free {
    void operator()(std::byte* p) const { ::operator delete (p, std::align_val_t{kPayloadAlign}); }
  };
  std::vector<std::unique_ptr<std::byte, Free>> blocks_;
};

// Delivers messages to one actor at given times, as the kernel would.
class Driver {
 public:
  Driver(ActorBase& actor, ActorId actors) : actor_(actor), ctx_(engine_, actors) {}

  void init() {
    ctx_.bind(actor_, EventKey{0.0, 0, actor_.id(), 0});
    actor_.init(ctx_);
  }
  template <class M>
  void deliver(Time t, ActorId src, const M& m) {
    std::unique_ptr<std::byte, Free> block(static_cast<std::byte*>(
        ::operator new (sizeof(Event) + sizeof(M), std::align_val_t{kPayloadAlign})));
    Event* e = ::new (block.get()) Event{};
    e->key_ = EventKey{t, 0, src, seq_++};
    e->dst_ = actor_.id();
    e->type_ = M::kType;
    e->size_ = sizeof(M);
    std::memcpy(e->payload_data(), &m, sizeof(M));
    ctx_.bind(actor_, e->key_);
    actor_.on_event(ctx_, *e);
    e->~Event();
  }
  // What the actor sent, from the i-th send on, of message type M.
  template <class M>
  std::vector<M> sent_since(std::size_t from) const {
    std::vector<M> out;
    for (std::size_t i = from; i < engine_.sent.size(); ++i)
      if (engine_.sent[i].type == M::kType) out.push_back(engine_.sent[i].template as<M>());
    return out;
  }
  std::size_t mark() const { return engine_.sent.size(); }
  const FakeEngine& engine() const { return engine_; }

 private:
  struct Free {
    void operator()(std::byte* p) const { ::operator delete (p, std::align_val_t{kPayloadAlign}); }
  };
  ActorBase& actor_;
  FakeEngine engine_;
  Context ctx_;
  std::uint64_t seq_ = 1;
};

}  // namespace uavtest
