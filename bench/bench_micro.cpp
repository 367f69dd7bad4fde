// Micro-benchmarks of the kernel's hot paths: the pending-event set, the event pool, a send
// through Context, one actor's snapshot save + restore, and the per-actor random stream.
// Each reports items/s so the figures compare directly with committed events/s.
#include <benchmark/benchmark.h>

#include <Eigen/Core>
#include <array>
#include <cereal/types/vector.hpp>
#include <cstdint>
#include <memory>
#include <random>
#include <vector>

#include "event_heap.hpp"
#include "event_pool.hpp"
#include "pending_set.hpp"
#include "phold/phold.hpp"
#include "uavwarp/actor.hpp"
#include "uavwarp/cereal_eigen.hpp"
#include "uavwarp/context.hpp"
#include "uavwarp/run.hpp"

namespace {

using namespace uavwarp;
using detail::EventHeap;
using detail::EventPool;
using detail::PendingSet;

// Pre-drawn Exp(1) increments, so the pending-set figures measure the heap, not log1p().
const std::vector<double>& exp_table() {
  static const std::vector<double> t = [] {
    std::vector<double> v(1 << 16);
    Rng rng(42, 0);
    for (double& x : v) x = rng.exponential(1.0);
    return v;
  }();
  return t;
}

// N distinct events with random times: (src, seq) makes every key unique, as in a real run.
std::vector<Event> make_events(std::size_t n) {
  std::vector<Event> evs(n);
  const auto& t = exp_table();
  for (std::size_t i = 0; i < n; ++i) {
    evs[i].key_ = EventKey{t[i % t.size()] * 10.0, 0, static_cast<ActorId>(i % 4096), i};
  }
  return evs;
}

// Hold model: N pending; pop the minimum, push it back at its time + Exp(1). The classic
// steady-state workload of a discrete-event simulator's future-event list. BM_PendingHold is the
// kernel's PendingSet (the heap under a far list), BM_EventHeapHold the heap alone.
template <class Set>
void hold(benchmark::State& state, Set& ps) {
  const auto n = static_cast<std::size_t>(state.range(0));
  std::vector<Event> evs = make_events(n);
  ps.reserve(n);
  for (Event& e : evs) ps.push(&e);
  const auto& t = exp_table();
  std::size_t k = 0;
  std::uint64_t seq = n;
  for (auto _ : state) {
    Event* e = ps.pop();
    e->key_.time += t[k++ & (t.size() - 1)];
    e->key_.seq = seq++;
    ps.push(e);
    benchmark::DoNotOptimize(e);
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["pending"] = static_cast<double>(n);
}
void BM_PendingHold(benchmark::State& state) {
  PendingSet ps;
  hold(state, ps);
}
void BM_EventHeapHold(benchmark::State& state) {
  EventHeap h;
  hold(state, h);
}
BENCHMARK(BM_PendingHold)->Arg(1 << 10)->Arg(1 << 14)->Arg(1 << 18)->Arg(1 << 20);
BENCHMARK(BM_EventHeapHold)->Arg(1 << 10)->Arg(1 << 14)->Arg(1 << 18)->Arg(1 << 20);

// A time-stepped model (the UAV scenarios): N actors, every event at a whole time slice, every
// event sends one to a random actor exactly one slice (the lookahead) later, so all pending events
// share two times and the order among them comes from the keys. PendingSet gets the lookahead as
// its width, as the executors give it.
template <class Set>
void slices(benchmark::State& state, Set& ps) {
  const auto n = static_cast<std::size_t>(state.range(0));
  std::vector<Event> evs(n);
  std::uint64_t seq = 0;
  std::mt19937_64 g(11);
  for (std::size_t i = 0; i < n; ++i) {
    evs[i].key_ = EventKey{0.0, 0, static_cast<ActorId>(g() % n), seq++};
    ps.push(&evs[i]);
  }
  for (auto _ : state) {
    Event* e = ps.pop();
    e->key_.time += 1.0;
    e->key_.src = static_cast<ActorId>(g() % n);
    e->key_.seq = seq++;
    ps.push(e);
    benchmark::DoNotOptimize(e);
  }
  state.SetItemsProcessed(state.iterations());
}
void BM_PendingSlices(benchmark::State& state) {
  PendingSet ps(1.0);
  slices(state, ps);
}
void BM_EventHeapSlices(benchmark::State& state) {
  EventHeap h;
  slices(state, h);
}
BENCHMARK(BM_PendingSlices)->Arg(1 << 10)->Arg(1 << 14)->Arg(1 << 17);
BENCHMARK(BM_EventHeapSlices)->Arg(1 << 10)->Arg(1 << 14)->Arg(1 << 17);

// Raw throughput: push N, then pop N (items = push+pop pairs). Covers the growth phase that the
// hold model never sees, e.g. after init() fills the set.
void BM_PendingPushPop(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  std::vector<Event> evs = make_events(n);
  PendingSet ps;
  ps.reserve(n);
  for (auto _ : state) {
    for (Event& e : evs) ps.push(&e);
    while (!ps.empty()) benchmark::DoNotOptimize(ps.pop());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(n));
}
BENCHMARK(BM_PendingPushPop)->Arg(1 << 10)->Arg(1 << 14)->Arg(1 << 18)->Arg(1 << 20);

// allocate + release of one block: the steady state of a run (LIFO reuse of a cache-warm block).
void BM_PoolAllocRelease(benchmark::State& state) {
  const auto payload = static_cast<std::size_t>(state.range(0));
  EventPool pool;
  pool.release(pool.allocate(payload));  // first slab outside the timing
  for (auto _ : state) {
    Event* e = pool.allocate(payload);
    benchmark::DoNotOptimize(e);
    pool.release(e);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PoolAllocRelease)->Arg(8)->Arg(1024);

// 4096 live blocks allocated, then released: walks the free list across slabs like a burst of
// sends followed by a burst of fossil collection.
void BM_PoolBatch(benchmark::State& state) {
  const auto payload = static_cast<std::size_t>(state.range(0));
  constexpr std::size_t kBatch = 4096;
  EventPool pool;
  std::vector<Event*> live(kBatch);
  for (auto _ : state) {
    for (Event*& e : live) e = pool.allocate(payload);
    benchmark::DoNotOptimize(live.data());
    for (Event* e : live) pool.release(e);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(kBatch));
}
BENCHMARK(BM_PoolBatch)->Arg(8)->Arg(1024);

// ---- send ----

struct NullState {
  std::uint64_t n = 0;
};
class NullActor final : public Actor<NullState> {
 public:
  void on_event(Context&, const Event&) override {}
};

// The smallest Engine: the sequential executor's allocate/send path without the run loop.
class BenchEngine final : public Engine {
 public:
  Event* allocate(std::size_t payload) override { return pool.allocate(payload); }
  void send(Event* e, Time) override { pending.push(e); }
  void emit(ChannelId, std::span<const std::byte>) override {}
  void fail(std::string) override {}
  EventPool pool;
  PendingSet pending;
};

// Context::send (allocate, key, copy, digest, push) plus the pop + release that retire the event,
// so the pending set stays at one entry and the figure is the per-send overhead.
void BM_ContextSend(benchmark::State& state) {
  BenchEngine engine;
  NullActor actor;
  Context ctx(engine, 1);
  const EventKey key{1.0, 0, 0, 0};
  ctx.bind(actor, key);
  std::uint64_t hops = 0;
  for (auto _ : state) {
    ctx.send(0, 0.5, phold::Ping{hops++});
    Event* e = engine.pending.pop();
    benchmark::DoNotOptimize(e);
    engine.pool.release(e);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_ContextSend);

// The whole sequential event loop for one PHOLD actor (pop, bind, handler, send, fingerprint,
// release): the floor under the reference load's per-event cost, without cache misses.
void BM_SequentialOneActor(benchmark::State& state) {
  phold::Params p;
  p.actors = 1;
  RunOptions opt;
  opt.end_time = 100000.0;  // about 100k events (lookahead 0.1 + Exp(0.9) per hop)
  std::uint64_t events = 0;
  for (auto _ : state) {
    phold::PholdModel model(p);
    events += run(model, opt).events_committed;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(events));
}
BENCHMARK(BM_SequentialOneActor)->Unit(benchmark::kMillisecond);

// ---- snapshot save + restore ----

struct State32 {
  std::array<std::uint64_t, 4> v{};
};
struct State1K {
  std::array<std::uint64_t, 128> v{};
};
// A typical UAV-like state that is not trivially copyable: saved through Cereal.
struct CerealState {
  Eigen::Vector3d pos = Eigen::Vector3d::Zero(), vel = Eigen::Vector3d::Zero();
  Eigen::Vector3d acc = Eigen::Vector3d::Zero(), goal = Eigen::Vector3d::Zero();
  std::vector<double> samples = std::vector<double>(16, 1.0);
  template <class A>
  void serialize(A& a) {
    a(pos, vel, acc, goal, samples);
  }
};

template <class S>
class SnapActor final : public Actor<S> {
 public:
  void on_event(Context&, const Event&) override {}
};

// One save followed by one restore, as the optimistic worker does them: a StateWriter that lives
// with the LP (so the Cereal ostream is not rebuilt per save) and a reused StateReader.
template <class S>
void BM_Snapshot(benchmark::State& state) {
  SnapActor<S> actor;
  std::vector<std::byte> buf;
  buf.reserve(4096);
  StateWriter writer(buf);
  StateReader reader;
  for (auto _ : state) {
    buf.clear();
    actor.save_state(writer);
    reader.reset(buf.data(), buf.size());
    actor.restore_state(reader);
    benchmark::DoNotOptimize(actor.state);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations());
  state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(buf.size()));
}
BENCHMARK(BM_Snapshot<State32>)->Name("BM_Snapshot/memcpy32");
BENCHMARK(BM_Snapshot<State1K>)->Name("BM_Snapshot/memcpy1K");
BENCHMARK(BM_Snapshot<CerealState>)->Name("BM_Snapshot/cereal_eigen");

// ---- random numbers ----

void BM_RngNext(benchmark::State& state) {
  Rng rng(1, 7);
  for (auto _ : state) benchmark::DoNotOptimize(rng.next_u64());
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RngNext);

void BM_RngExponential(benchmark::State& state) {
  Rng rng(1, 7);
  for (auto _ : state) benchmark::DoNotOptimize(rng.exponential(0.9));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RngExponential);

}  // namespace

BENCHMARK_MAIN();
