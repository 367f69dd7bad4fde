// What the concurrency primitives cost: the inter-worker inbox (an SPSC ring per worker pair,
// batches of 32 as the workers send them) against a Boost.Fiber buffered channel, and the
// lock-step barrier (Boost.Fiber) against std::barrier.
// These figures back the choices written down in docs/decisions.md ("Boost.Fiber").
#include <benchmark/benchmark.h>

#include <algorithm>
#include <barrier>
#include <boost/fiber/barrier.hpp>
#include <boost/fiber/buffered_channel.hpp>
#include <thread>
#include <vector>

#include "comm/spsc_ring.hpp"

namespace {

using uavwarp::Event;

constexpr int kMessages = 1 << 16;

// One producer thread sends kMessages events; the benchmark thread receives them all.
void BM_RingInbox(benchmark::State& state) {
  std::vector<Event> events(kMessages);
  for (auto _ : state) {
    uavwarp::detail::SpscRing ring;
    std::jthread producer([&] {
      for (int i = 0; i < kMessages;) {
        const int end = std::min(i + 32, kMessages);
        for (; i < end;) {
          if (ring.push(&events[static_cast<std::size_t>(i)]))
            ++i;
          else
            break;  // full: publish what is staged and retry
        }
        ring.publish();
      }
    });
    int received = 0;
    Event* batch[32];
    while (received < kMessages) received += static_cast<int>(ring.pop(batch, 32));
    benchmark::DoNotOptimize(received);
  }
  state.SetItemsProcessed(state.iterations() * kMessages);
}
BENCHMARK(BM_RingInbox)->UseRealTime();

void BM_FiberChannel(benchmark::State& state) {
  std::vector<Event> events(kMessages);
  for (auto _ : state) {
    boost::fibers::buffered_channel<Event*> ch(1024);
    std::jthread producer([&] {
      for (auto& e : events) ch.push(&e);
    });
    int received = 0;
    Event* e = nullptr;
    while (received < kMessages)
      if (ch.try_pop(e) == boost::fibers::channel_op_status::success) ++received;
    benchmark::DoNotOptimize(received);
  }
  state.SetItemsProcessed(state.iterations() * kMessages);
}
BENCHMARK(BM_FiberChannel)->UseRealTime();

constexpr int kRounds = 10000;

template <class Barrier>
void barrier_rounds(benchmark::State& state, int threads) {
  for (auto _ : state) {
    Barrier b(threads);
    std::vector<std::jthread> others;
    for (int t = 1; t < threads; ++t)
      others.emplace_back([&] {
        for (int i = 0; i < kRounds; ++i) {
          if constexpr (requires { b.arrive_and_wait(); })
            b.arrive_and_wait();
          else
            b.wait();
        }
      });
    for (int i = 0; i < kRounds; ++i) {
      if constexpr (requires { b.arrive_and_wait(); })
        b.arrive_and_wait();
      else
        b.wait();
    }
  }
  state.SetItemsProcessed(state.iterations() * kRounds);
}

void BM_FiberBarrier(benchmark::State& state) {
  barrier_rounds<boost::fibers::barrier>(state, static_cast<int>(state.range(0)));
}
void BM_StdBarrier(benchmark::State& state) {
  barrier_rounds<std::barrier<>>(state, static_cast<int>(state.range(0)));
}
BENCHMARK(BM_FiberBarrier)->Arg(2)->Arg(4)->UseRealTime();
BENCHMARK(BM_StdBarrier)->Arg(2)->Arg(4)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
