#include "phold/phold.hpp"

#include "uavwarp/checkpoint.hpp"

#include <cereal/types/vector.hpp>
#include <cerrno>
#include <cstring>
#include <limits>

#include "uavwarp/context.hpp"
#include "uavwarp/digest.hpp"
#include "uavwarp/run.hpp"

namespace uavwarp::phold {
namespace {

// The same handler for both state layouts: `work` rounds of floating-point work folded into the
// state, then one new event.
template <class State>
void handle(const Params& p, Context& ctx, const Event& ev, State& st) {
  const Ping& in = ev.as<Ping>();
  ++st.received;
  if (p.work > 0) {
    double x = static_cast<double>(in.hops) + 1.0;
    for (std::uint32_t i = 0; i < p.work; ++i) x = x * 1.0000001 + 1e-9;
    st.acc += x;
  }
  Rng& rng = ctx.rng();
  ActorId dst = ctx.self();
  if (rng.uniform() < p.remote) dst = static_cast<ActorId>(rng.below(p.actors));
  ctx.send(dst, p.lookahead + rng.exponential(p.mean), Ping{in.hops + 1});
  if (p.trace) ctx.emit(0, TraceRecord{in.hops, dst});
}

void start(const Params& p, Context& ctx) {
  for (std::uint32_t i = 0; i < p.start_events; ++i)
    ctx.send(ctx.self(), p.lookahead + ctx.rng().exponential(p.mean), Ping{0});
}

struct SmallState {
  std::uint64_t received = 0;
  double acc = 0.0;
};

class SmallActor final : public Actor<SmallState> {
 public:
  explicit SmallActor(const Params& p) : p_(p) {}
  void init(Context& ctx) override { start(p_, ctx); }
  void on_event(Context& ctx, const Event& ev) override { handle(p_, ctx, ev, state); }

 private:
  const Params& p_;
};

// A state that is not trivially copyable: saved through Cereal, padded to state_bytes.
struct BigState {
  std::uint64_t received = 0;
  double acc = 0.0;
  std::vector<std::uint8_t> pad;
  template <class A>
  void serialize(A& a) {
    a(received, acc, pad);
  }
};

class BigActor final : public Actor<BigState> {
 public:
  explicit BigActor(const Params& p) : p_(p) {}
  void init(Context& ctx) override {
    state.pad.assign(p_.state_bytes, static_cast<std::uint8_t>(id() * 31u));
    start(p_, ctx);
  }
  void on_event(Context& ctx, const Event& ev) override {
    handle(p_, ctx, ev, state);
    // Touch the padding so a wrong restore shows up in the final digest.
    state.pad[state.received % state.pad.size()] ^= static_cast<std::uint8_t>(ev.as<Ping>().hops);
  }

 private:
  const Params& p_;
};

}  // namespace

Params read_params(Config& c) {
  Params p;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  p.actors = static_cast<std::uint32_t>(c.get_int("phold.actors", p.actors, 1, 1 << 28));
  p.start_events =
      static_cast<std::uint32_t>(c.get_int("phold.start_events", p.start_events, 1, 1 << 20));
  p.remote = c.get_double("phold.remote", p.remote, 0.0, 1.0);
  p.lookahead = c.get_double("phold.lookahead", p.lookahead, 0.0, 1e9);
  p.mean = c.get_double("phold.mean", p.mean, 0.0, kInf);
  p.work = static_cast<std::uint32_t>(c.get_int("phold.work", p.work, 0, 1 << 30));
  p.state_bytes =
      static_cast<std::uint32_t>(c.get_int("phold.state_bytes", p.state_bytes, 0, 1 << 24));
  p.trace = c.get_bool("phold.trace", p.trace);
  if (p.lookahead == 0.0 && p.mean == 0.0)
    throw ConfigError(c.path() +
                      ": keys 'phold.lookahead' and 'phold.mean' are both 0: "
                      "virtual time could never advance");
  return p;
}

PholdModel::PholdModel(const Params& p) : params_(p) {}

// Builds the actors wanted and not built yet; on a rebuild (rebuild_only) first destroys the ones
// built and no longer wanted.
void PholdModel::build(const std::function<bool(ActorId)>& local) {
  if (!built_) ptrs_.assign(params_.actors, nullptr);
  built_ = true;
  if (local)
    std::erase_if(owned_, [&](const std::unique_ptr<ActorBase>& a) {
      if (local(a->id())) return false;
      ptrs_[a->id()] = nullptr;
      return true;
    });
  for (std::uint32_t i = 0; i < params_.actors; ++i) {
    if (ptrs_[i] != nullptr || (local && !local(i))) continue;
    if (params_.state_bytes > 0)
      owned_.push_back(std::make_unique<BigActor>(params_));
    else
      owned_.push_back(std::make_unique<SmallActor>(params_));
    ptrs_[i] = owned_.back().get();
  }
}

std::span<ActorBase* const> PholdModel::actors() {
  if (!built_) build({});
  return ptrs_;
}

void PholdModel::build_only(const std::function<bool(ActorId)>& local) {
  if (!built_) build(local);
}

// An actor's constructor sets nothing but its state, which the kernel restores.
void PholdModel::rebuild_only(const std::function<bool(ActorId)>& local) {
  build(local);
}

// Each built actor's id and final state (what finish() digests).
std::vector<std::byte> PholdModel::final_share() const {
  std::vector<std::byte> out;
  const auto put = [&](const void* p, std::size_t n) {
    const auto* b = static_cast<const std::byte*>(p);
    out.insert(out.end(), b, b + n);
  };
  for (const auto& a : owned_) {
    const ActorId id = a->id();
    std::uint64_t received = 0, pad = 0;
    double acc = 0;
    const std::uint8_t* pad_data = nullptr;
    if (params_.state_bytes > 0) {
      const auto& st = static_cast<const BigActor&>(*a).state;
      received = st.received;
      acc = st.acc;
      pad = st.pad.size();
      pad_data = st.pad.data();
    } else {
      const auto& st = static_cast<const SmallActor&>(*a).state;
      received = st.received;
      acc = st.acc;
    }
    put(&id, sizeof id);
    put(&received, sizeof received);
    put(&acc, sizeof acc);
    put(&pad, sizeof pad);
    if (pad) put(pad_data, pad);
  }
  return out;
}

void PholdModel::absorb_share(std::span<const std::byte> share) {
  if (!absorbed_) finals_.assign(params_.actors, {});
  absorbed_ = true;
  std::size_t at = 0;
  const auto get = [&](void* p, std::size_t n) {
    if (at + n > share.size()) throw RunError("phold: a final share ends inside a record");
    std::memcpy(p, share.data() + at, n);
    at += n;
  };
  while (at < share.size()) {
    ActorId id = 0;
    std::uint64_t pad = 0;
    Final f;
    get(&id, sizeof id);
    get(&f.received, sizeof f.received);
    get(&f.acc, sizeof f.acc);
    get(&pad, sizeof pad);
    if (id >= params_.actors) throw RunError("phold: a final share names a missing actor");
    f.pad.resize(pad);
    if (pad) get(f.pad.data(), pad);
    finals_[id] = std::move(f);
  }
}

PholdModel::~PholdModel() = default;

std::string PholdModel::message_name(MsgType t) const {
  return t == Ping::kType ? "ping" : Model::message_name(t);
}

void PholdModel::open_outputs(const std::string& out_dir) {
  if (!params_.trace || out_dir.empty()) return;
  const std::string path = out_dir + "/phold-trace.csv";
  trace_.open(path, output_status());
  trace_.record(std::string_view("time,actor,hops,next\n"));
}

std::vector<std::byte> PholdModel::checkpoint_outputs() {
  trace_.sync();
  const std::uint64_t size = trace_.is_open() ? trace_.size() : 0;
  const auto* p = reinterpret_cast<const std::byte*>(&size);
  return {p, p + sizeof size};
}

void PholdModel::resume_outputs(const std::string& out_dir, std::span<const std::byte> saved) {
  std::uint64_t size = 0;
  if (saved.size() != sizeof size) throw CheckpointError("the checkpoint's PHOLD state is corrupt");
  std::memcpy(&size, saved.data(), sizeof size);
  if (!params_.trace || out_dir.empty()) return;
  trace_.reopen(out_dir + "/phold-trace.csv", size, output_status());
}

void PholdModel::on_commit(const OutputRecord& r) {
  if (!trace_.is_open() || r.channel != 0) return;
  const auto& t = r.as<TraceRecord>();
  trace_.printf("%.17g,%u,%llu,%u\n", r.key.time, r.actor, static_cast<unsigned long long>(t.hops),
                t.next);
}

std::uint64_t PholdModel::total_received() const {
  std::uint64_t n = 0;
  for (const auto& a : owned_) {
    if (params_.state_bytes > 0)
      n += static_cast<const BigActor&>(*a).state.received;
    else
      n += static_cast<const SmallActor&>(*a).state.received;
  }
  return n;
}

std::uint64_t PholdModel::finish() {
  trace_.close();
  Digest d;
  if (absorbed_) {  // across processes: every actor's state from the shares, in id order
    for (const Final& f : finals_) {
      d.add(f.received).add(f.acc);
      if (params_.state_bytes > 0) d.add_bytes(std::as_bytes(std::span(f.pad)));
    }
    return d.value();
  }
  for (const auto& a : owned_) {
    if (params_.state_bytes > 0) {
      const auto& s = static_cast<const BigActor&>(*a).state;
      d.add(s.received).add(s.acc).add_bytes(std::as_bytes(std::span(s.pad)));
    } else {
      const auto& s = static_cast<const SmallActor&>(*a).state;
      d.add(s.received).add(s.acc);
    }
  }
  return d.value();
}

}  // namespace uavwarp::phold
