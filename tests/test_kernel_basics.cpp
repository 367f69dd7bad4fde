// The kernel's building blocks: event order, pending set, event pool, logs, state
// saving, message digests, partitioners, RNG, PHOLD on hand-computed cases, fingerprint
// stability and committed-only output.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <limits>
#include <mutex>
#include <numeric>
#include <random>
#include <set>
#include <thread>
#include <tuple>
#include <unordered_set>

#include "commit/commit_merge.hpp"
#include "event_pool.hpp"
#include "log.hpp"
#include "pending_set.hpp"
#include "test_support.hpp"
#include "uavwarp/message.hpp"
#include "uavwarp/partition.hpp"
#include "uavwarp/rng.hpp"
#include "uavwarp/state.hpp"

namespace uwtest {
namespace {

using uavwarp::detail::EventPool;
using uavwarp::detail::Log;
using uavwarp::detail::PendingSet;

auto as_tuple(const EventKey& k) {
  return std::make_tuple(k.time, k.gen, k.src, k.seq);
}

// ---- event order ----

TEST(EventOrder, KeyOrderIsLexicographicOnTimeGenSrcSeq) {
  std::mt19937_64 g(7);
  std::vector<EventKey> keys;
  for (int i = 0; i < 2000; ++i)
    keys.push_back({static_cast<double>(g() % 4) * 0.5, static_cast<std::uint32_t>(g() % 3),
                    static_cast<ActorId>(g() % 5), g() % 6});
  for (const auto& a : keys)
    for (std::size_t j = 0; j < 50; ++j) {
      const auto& b = keys[(j * 37) % keys.size()];
      EXPECT_EQ(a < b, as_tuple(a) < as_tuple(b));
      EXPECT_EQ(a > b, as_tuple(a) > as_tuple(b));
      EXPECT_EQ(a <= b, as_tuple(a) <= as_tuple(b));
      EXPECT_EQ(a >= b, as_tuple(a) >= as_tuple(b));
      EXPECT_EQ(a == b, as_tuple(a) == as_tuple(b));
    }
  // Time dominates everything else.
  EXPECT_LT((EventKey{1.0, 9, 9, 9}), (EventKey{1.5, 0, 0, 0}));
  EXPECT_LT((EventKey{1.0, 0, 9, 9}), (EventKey{1.0, 1, 0, 0}));
  EXPECT_LT((EventKey{1.0, 1, 2, 9}), (EventKey{1.0, 1, 3, 0}));
  EXPECT_LT((EventKey{1.0, 1, 2, 3}), (EventKey{1.0, 1, 2, 4}));
}

// A zero-delay chain: each event has the same time as its cause and must order after it.
std::unique_ptr<ScriptModel> zero_delay_chain() {
  auto m = std::make_unique<ScriptModel>(3);
  // Actor 2 (highest src) starts a chain at t=1 that hops 2 -> 0 -> 1 -> 0 with zero delay;
  // actor 1 has an independent event at t=1 from itself.
  m->init(2, {2, 1.0, 10});
  m->init(1, {1, 1.0, 20});
  m->on(10, {{0, 0.0, 11}});
  m->on(11, {{1, 0.0, 12}});
  m->on(12, {{0, 0.0, 13}});
  m->on(13, {{kSelf, 0.0, 14}});
  return m;
}

void check_zero_delay_chain(const std::vector<ScriptModel::Committed>& c) {
  ASSERT_EQ(c.size(), 6u);
  for (std::size_t i = 1; i < c.size(); ++i) EXPECT_LT(c[i - 1].key, c[i].key) << i;
  // The chain's events, in order: gen grows by one per zero-delay hop.
  std::vector<ScriptModel::Committed> chain;
  for (const auto& r : c)
    if (r.tag >= 10 && r.tag < 20) chain.push_back(r);
  ASSERT_EQ(chain.size(), 5u);
  for (std::uint32_t i = 0; i < chain.size(); ++i) {
    EXPECT_EQ(chain[i].tag, 10 + i);
    EXPECT_EQ(chain[i].key.time, 1.0);
    EXPECT_EQ(chain[i].key.gen, i);
  }
  EXPECT_EQ(chain[1].key.src, 2u);  // 2 -> 0
  EXPECT_EQ(chain[2].key.src, 0u);  // 0 -> 1
  // The two gen-0 events at t=1 order by sender: (1, 0, src 1) < (1, 0, src 2); every gen >= 1
  // event of the chain comes after both.
  EXPECT_EQ(c[0].tag, 20u);
  EXPECT_EQ(c[1].tag, 10u);
}

TEST(EventOrder, ZeroDelayChainOrdersEachEventAfterItsCause) {
  auto seq = zero_delay_chain();
  run_sequential(*seq, options(Mode::sequential, 1, 1, 5.0));
  check_zero_delay_chain(seq->committed);
  for (unsigned t : {1u, 2u, 3u}) {
    auto m = zero_delay_chain();
    uavwarp::run(*m, options(Mode::optimistic, t, 3, 5.0));
    check_zero_delay_chain(m->committed);
    EXPECT_EQ(m->committed, seq->committed) << "threads " << t;
  }
}

// Equal-time events from different senders arrive at actor 0 in reverse sender order (higher ids
// send first in virtual time); they must execute in (gen, src, seq) order.
std::unique_ptr<ScriptModel> converging(ActorId n) {
  auto m = std::make_unique<ScriptModel>(n);
  for (ActorId i = 1; i < n; ++i) {
    const Time first = static_cast<double>(n - i) * 0.25;  // exact in binary
    m->init(i, {kSelf, first, 100 + i});
    // On its first event, actor i sends actor 0 two events landing exactly at t = 4.
    m->on(100 + i, {{0, 4.0 - first, 200 + i}, {0, 4.0 - first, 300 + i}});
  }
  return m;
}

void check_converging(const std::vector<ScriptModel::Committed>& c, ActorId n) {
  std::vector<ScriptModel::Committed> at4;
  for (const auto& r : c)
    if (r.actor == 0 && r.key.time == 4.0) at4.push_back(r);
  ASSERT_EQ(at4.size(), 2u * (n - 1));
  for (std::size_t i = 1; i < at4.size(); ++i) {
    EXPECT_LT(at4[i - 1].key, at4[i].key);
    EXPECT_LE(at4[i - 1].key.src, at4[i].key.src);
  }
  for (ActorId i = 1; i < n; ++i) {
    EXPECT_EQ(at4[2 * (i - 1)].tag, 200 + i);  // the sender's first send (lower seq) first
    EXPECT_EQ(at4[2 * (i - 1) + 1].tag, 300 + i);
  }
}

TEST(EventOrder, EqualTimeEventsOrderedBySenderNotArrival) {
  constexpr ActorId n = 12;
  auto seq = converging(n);
  const Reference ref = run_sequential(*seq, options(Mode::sequential, 1, 1, 10.0));
  check_converging(seq->committed, n);
  for (unsigned t : {2u, 4u}) {
    auto m = converging(n);
    uavwarp::run(*m, options(Mode::optimistic, t, n, 10.0));
    check_converging(m->committed, n);
    EXPECT_EQ(m->committed, seq->committed);
  }
  // Through the harness, with actor 0's worker running far ahead so the t=4 events arrive as
  // stragglers in a scrambled order.
  auto m = converging(n);
  {
    Harness h(*m, options(Mode::optimistic, 2, n, 10.0));
    run_skewed(h.cluster, {16, 3});
    EXPECT_EQ(h.stats().gvt_violations, 0u);
    EXPECT_EQ(h.stats().safe_horizon_violations, 0u);
    EXPECT_EQ(h.fingerprint(), ref.stats.fingerprint);
  }
  check_converging(m->committed, n);
}

// ---- pending set ----

// Erases every key of `src` from the reference, as remove_if does from the set; how many.
std::size_t erase_source(std::multiset<EventKey>& ref, ActorId src) {
  return std::erase_if(ref, [src](const EventKey& k) { return k.src == src; });
}

TEST(PendingSet, MatchesMultisetUnderRandomPushPopAndRemoveIf) {
  EventPool pool;
  PendingSet heap;
  std::multiset<EventKey> ref;
  std::mt19937_64 g(42);
  std::uint64_t seq = 0;
  auto push = [&] {
    Event* e = pool.allocate(0);
    // Few distinct times: many duplicates of time, broken by gen/src/seq.
    e->key_ = {static_cast<double>(g() % 8), static_cast<std::uint32_t>(g() % 2),
               static_cast<ActorId>(g() % 4), seq++};
    heap.push(e);
    ref.insert(e->key_);
  };
  for (int round = 0; round < 20000; ++round) {
    const auto op = g() % 100;
    if (op < 55) {
      push();
    } else if (op < 97) {
      if (ref.empty()) continue;
      ASSERT_FALSE(heap.empty());
      ASSERT_EQ(heap.top().key, *ref.begin());
      EXPECT_EQ(heap.top().ev->key_, heap.top().key);
      Event* e = heap.pop();
      ASSERT_EQ(e->key_, *ref.begin());
      ref.erase(ref.begin());
      pool.release(e);
    } else {
      const ActorId victim = static_cast<ActorId>(g() % 4);
      std::vector<Event*> removed;
      heap.remove_if([&](Event* e) {
        if (e->key_.src != victim) return false;
        removed.push_back(e);
        return true;
      });
      EXPECT_EQ(removed.size(), erase_source(ref, victim));
      for (Event* e : removed) pool.release(e);
    }
    ASSERT_EQ(heap.size(), ref.size());
  }
  // Drain in order.
  while (!ref.empty()) {
    Event* e = heap.pop();
    ASSERT_EQ(e->key_, *ref.begin());
    ref.erase(ref.begin());
    pool.release(e);
  }
  EXPECT_TRUE(heap.empty());
}

TEST(PendingSet, RemoveIfKeepsHeapOrderForEveryResidue) {
  for (std::size_t n : {0u, 1u, 2u, 4u, 5u, 16u, 17u, 21u, 100u, 257u}) {
    for (unsigned mod : {2u, 3u, 7u}) {
      EventPool pool;
      PendingSet heap;
      std::vector<Event*> all;
      for (std::size_t i = 0; i < n; ++i) {
        Event* e = pool.allocate(0);
        e->key_ = {static_cast<double>((i * 7919) % 97), 0, 0, i};
        heap.push(e);
        all.push_back(e);
      }
      heap.remove_if([&](Event* e) { return e->key_.seq % mod == 0; });
      std::vector<EventKey> expect;
      for (Event* e : all)
        if (e->key_.seq % mod != 0) expect.push_back(e->key_);
      std::sort(expect.begin(), expect.end());
      std::vector<EventKey> got;
      while (!heap.empty()) got.push_back(heap.pop()->key_);
      EXPECT_EQ(got, expect) << "n=" << n << " mod=" << mod;
      for (Event* e : all) pool.release(e);
    }
  }
}

// A slice that arrives as a few ascending runs, as one slice's sends come in a time-stepped
// model: the refill merges the runs (up to 64 of them; more are sorted). Every run count around
// the merge's pairing (odd, even, one, the limit and past it), runs of one event included, a few
// events at a second time among them, and events pushed below the threshold after the refill.
// With as many events as runs, the dealt runs join into one ascending list: the sorted case.
TEST(PendingSet, RefillMergesAscendingRunsIntoKeyOrder) {
  std::mt19937_64 g(7);
  for (std::size_t runs : {1u, 2u, 3u, 4u, 5u, 7u, 8u, 31u, 63u, 64u, 65u, 66u, 200u}) {
    for (std::size_t n : {runs, runs * 3 + 1, std::size_t{2000}}) {
      EventPool pool;
      PendingSet set(1.0);
      Event* first = pool.allocate(0);
      first->key_ = {0.0, 0, 0, 0};
      set.push(first);  // the threshold is now 1: what follows goes to the far list
      std::vector<EventKey> keys;
      for (std::size_t i = 0; i < n; ++i)
        keys.push_back({i % 50 == 49 ? 5.5 : 5.0, static_cast<std::uint32_t>(g() % 2),
                        static_cast<ActorId>(g() % 1000), i + 1});
      std::sort(keys.begin(), keys.end());
      // Deal the sorted keys to `runs` runs, each keeping their order, every run non-empty.
      std::vector<std::vector<EventKey>> dealt(runs);
      for (std::size_t i = 0; i < n; ++i) dealt[i < runs ? i : g() % runs].push_back(keys[i]);
      for (auto& r : dealt) std::sort(r.begin(), r.end());
      std::vector<Event*> all{first};
      for (const auto& r : dealt)
        for (const EventKey& k : r) {
          Event* e = pool.allocate(0);
          e->key_ = k;
          set.push(e);
          all.push_back(e);
        }
      ASSERT_EQ(set.pop(), first);
      const std::uint64_t sorted_before = set.sorted_refills();
      std::vector<EventKey> got;
      got.push_back(set.pop()->key_);  // the refill
      if (n > 1) {                     // (a single event is one distinct time: the heap takes it)
        EXPECT_EQ(set.sorted_refills(), sorted_before + 1) << runs << " runs, " << n << " events";
      }
      // Two pushed after the refill, below its threshold: the heap holds them, pop interleaves.
      for (const Time t : {5.0, 5.25}) {
        Event* e = pool.allocate(0);
        e->key_ = {t, 1, 999, n + 10 + got.size()};
        set.push(e);
        all.push_back(e);
        keys.push_back(e->key_);
      }
      std::sort(keys.begin(), keys.end());
      while (!set.empty()) got.push_back(set.pop()->key_);
      EXPECT_EQ(got, keys) << runs << " runs, " << n << " events";
      for (Event* e : all) pool.release(e);
    }
  }
}

// A simulation's own traffic: pushes relative to the last popped time, as executors make them.
// Time-stepped (every delay a whole slice: the sorted run), continuous (exponential delays: the
// heap), zero-delay sends, stragglers below the current time (optimistic rollbacks) and removals,
// for widths from none (estimated) to far past the spread, against a multiset.
struct PendingLoad {
  const char* name;
  bool stepped;
  Time width;
};

class PendingSetLoad : public ::testing::TestWithParam<PendingLoad> {};

TEST_P(PendingSetLoad, PopsInKeyOrderAndKeepsTheInvariants) {
  const PendingLoad load = GetParam();
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    EventPool pool;
    PendingSet set(load.width);
    std::multiset<EventKey> ref;
    std::mt19937_64 g(seed);
    std::exponential_distribution<double> exp(1.0);
    std::uint64_t seq = 0;
    Time now = 0;
    auto push = [&](Time t) {
      Event* e = pool.allocate(0);
      e->key_ = {t, static_cast<std::uint32_t>(g() % 2), static_cast<ActorId>(g() % 64), seq++};
      set.push(e);
      ref.insert(e->key_);
    };
    for (int i = 0; i < 500; ++i) push(load.stepped ? 0.0 : exp(g));
    for (int round = 0; round < 30000; ++round) {
      const auto op = g() % 1000;
      if (op < 20) {
        push(now);  // zero delay
      } else if (op < 30) {
        push(std::max(0.0, now - exp(g)));  // a straggler
      } else if (op < 33) {
        const ActorId victim = static_cast<ActorId>(g() % 64);
        std::size_t removed = 0;
        set.remove_if([&](Event* e) {
          if (e->key_.src != victim) return false;
          pool.release(e);
          ++removed;
          return true;
        });
        ASSERT_EQ(removed, erase_source(ref, victim));
      } else if (!ref.empty()) {
        ASSERT_FALSE(set.empty());
        ASSERT_EQ(set.top_time(), ref.begin()->time);
        ASSERT_EQ(set.top().key, *ref.begin());
        ASSERT_EQ(set.top_event()->key_, *ref.begin());
        Event* e = set.pop();
        ASSERT_EQ(e->key_, *ref.begin()) << load.name << " seed " << seed << " round " << round;
        ref.erase(ref.begin());
        now = e->key_.time;
        pool.release(e);
        // Each event sends one on, as a model does (a slice later, or an exponential delay).
        push(now + (load.stepped ? 1.0 + 0.5 * static_cast<double>(g() % 2) : 0.1 + exp(g)));
      }
      ASSERT_EQ(set.size(), ref.size());
      ASSERT_EQ(set.empty(), ref.empty());
    }
    while (!ref.empty()) {
      Event* e = set.pop();
      ASSERT_EQ(e->key_, *ref.begin());
      ref.erase(ref.begin());
      pool.release(e);
    }
    EXPECT_TRUE(set.empty());
    if (load.width < 100) {  // (a width past the spread never needs the far list)
      EXPECT_GT(set.refills(), 0u) << load.name;
      // Few distinct times go through the sorted run, distinct ones through the heap. (The
      // stragglers seed new slice lattices, so a wider width sees more distinct times.)
      if (load.stepped && load.width == 1.0)
        EXPECT_GT(set.sorted_refills(), set.refills() / 2) << load.name;
      else if (load.stepped)
        EXPECT_GT(set.sorted_refills(), set.refills() / 8) << load.name;
      else
        EXPECT_LT(set.sorted_refills(), set.refills() / 10 + 1) << load.name;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Loads, PendingSetLoad,
                         ::testing::Values(PendingLoad{"stepped_lookahead", true, 1.0},
                                           PendingLoad{"stepped_estimated", true, 0.0},
                                           PendingLoad{"stepped_narrow", true, 0.25},
                                           PendingLoad{"stepped_wide", true, 1000.0},
                                           PendingLoad{"continuous_lookahead", false, 0.1},
                                           PendingLoad{"continuous_estimated", false, 0.0},
                                           PendingLoad{"continuous_wide", false, 1000.0}),
                         [](const auto& info) { return std::string(info.param.name); });

// Lock-step's use: a window's sends are pushed after the window has run, take_below moves the
// next window into the near tier, pop_near runs it. Windows of uneven width and sends past the
// next window (leftovers in the near tier at the next take_below) included.
TEST(PendingSet, TakeBelowRunsEachWindowInKeyOrder) {
  for (std::uint64_t seed = 1; seed <= 8; ++seed) {
    EventPool pool;
    PendingSet set(1.0);
    std::multiset<EventKey> ref;
    std::mt19937_64 g(seed);
    std::uint64_t seq = 0;
    std::vector<Event*> outbox;
    auto make = [&](Time t) {
      Event* e = pool.allocate(0);
      e->key_ = {t, 0, static_cast<ActorId>(g() % 16), seq++};
      ref.insert(e->key_);
      return e;
    };
    for (int i = 0; i < 200; ++i) set.push(make(static_cast<double>(g() % 3)));
    std::size_t popped = 0;
    while (!ref.empty()) {
      const Time start = set.min_time();
      ASSERT_EQ(start, ref.begin()->time);
      const Time la = (g() % 2) ? 1.0 : 0.5;  // as if the window's width changed
      const Time end = start + la;
      set.take_below(end);
      while (!set.near_empty() && set.near_top_time() < end) {
        Event* e = set.pop_near();
        ASSERT_EQ(e->key_, *ref.begin()) << "seed " << seed;
        ref.erase(ref.begin());
        if (++popped < 20000) {
          // Sends at least one lookahead on; some far past the next window.
          const Time d = la + ((g() % 4 == 0) ? static_cast<double>(g() % 5) : 0.0);
          outbox.push_back(make(e->key_.time + d));
        }
        pool.release(e);
      }
      for (Event* e : outbox) set.push(e);
      outbox.clear();
      ASSERT_EQ(set.size(), ref.size());
    }
    EXPECT_TRUE(set.empty());
    EXPECT_EQ(set.min_time(), std::numeric_limits<Time>::infinity());
  }
}

TEST(PendingSet, EventsAtInfinityComeLastAndAllComeOut) {
  EventPool pool;
  PendingSet set(1.0);
  const Time inf = std::numeric_limits<Time>::infinity();
  std::vector<EventKey> expect;
  std::uint64_t seq = 0;
  for (Time t : {inf, 3.0, inf, 0.5, 7.0, inf}) {
    Event* e = pool.allocate(0);
    e->key_ = {t, 0, 0, seq++};
    expect.push_back(e->key_);
    set.push(e);
  }
  std::sort(expect.begin(), expect.end());
  std::vector<EventKey> got;
  while (!set.empty()) {
    Event* e = set.pop();
    got.push_back(e->key_);
    pool.release(e);
  }
  EXPECT_EQ(got, expect);
}

// ---- event pool ----

TEST(EventPool, FreedBlockIsHandedOutNextLifo) {
  EventPool pool;
  Event* a = pool.allocate(8);
  Event* b = pool.allocate(8);
  Event* c = pool.allocate(8);
  EXPECT_NE(a, b);
  EXPECT_NE(b, c);
  pool.release(b);
  EXPECT_EQ(pool.allocate(8), b);
  pool.release(a);
  pool.release(c);
  EXPECT_EQ(pool.allocate(16), c);  // same size class (72 and 80 bytes -> 128)
  EXPECT_EQ(pool.allocate(1), a);
  pool.release(a);
  pool.release(b);
  pool.release(c);
  EXPECT_EQ(pool.in_use(), 0);
}

TEST(EventPool, ABlockFreedByAnotherPoolIsReusedThere) {
  EventPool::Depot depot;
  EventPool carver(&depot), other(&depot);
  Event* e = carver.allocate(8);
  other.release(e);  // the releasing worker has it in cache: it stays there
  EXPECT_EQ(other.allocate(8), e);
  EXPECT_EQ(other.reserved_bytes(), 0u);  // no slab of its own was needed
  other.release(e);
  EXPECT_EQ(carver.in_use() + other.in_use(), 0);
}

TEST(EventPool, SurplusGoesThroughTheDepotToAPoolThatRunsDry) {
  EventPool::Depot depot;
  EventPool producer(&depot), consumer(&depot);
  const int cls = EventPool::class_of(8);
  const std::size_t bound = EventPool::surplus_bound(cls);
  std::vector<Event*> blocks;
  for (std::size_t i = 0; i <= bound; ++i) blocks.push_back(producer.allocate(8));
  const std::size_t reserved = producer.reserved_bytes();
  for (Event* b : blocks) consumer.release(b);
  // Past the bound the consumer gave one chain away.
  EXPECT_EQ(consumer.free_blocks(cls), bound + 1 - EventPool::chain_length(cls));
  EXPECT_EQ(depot.blocks(cls), EventPool::chain_length(cls));
  // The producer's own free list is what remains of its last slab; once that is used up, it
  // takes the depot's chain instead of carving a slab.
  const std::size_t own = producer.free_blocks(cls);
  for (std::size_t i = 0; i < own; ++i) blocks.push_back(producer.allocate(8));
  EXPECT_EQ(producer.free_blocks(cls), 0u);
  Event* from_depot = producer.allocate(8);
  EXPECT_EQ(producer.reserved_bytes(), reserved);
  EXPECT_EQ(producer.free_blocks(cls), EventPool::chain_length(cls) - 1);  // one chain, not all
  EXPECT_EQ(depot.blocks(cls), 0u);
  // Every block handed out is distinct, and the accounting still adds up.
  blocks.erase(blocks.begin(), blocks.begin() + static_cast<std::ptrdiff_t>(bound + 1));
  blocks.push_back(from_depot);
  std::sort(blocks.begin(), blocks.end());
  EXPECT_EQ(std::adjacent_find(blocks.begin(), blocks.end()), blocks.end());
  for (Event* b : blocks) producer.release(b);
  EXPECT_EQ(producer.in_use() + consumer.in_use(), 0);
}

// Two pools that each allocate in bursts what the other frees: a pool that runs dry takes one
// chain from the depot, not everything in it (taking everything left the other pool dry, so it
// carved slabs while the first hoarded; the large UAV scenario grew to 700 MB that way).
TEST(EventPool, BurstsBothWaysDoNotGrowMemory) {
  EventPool::Depot depot;
  EventPool x(&depot), y(&depot);
  const int cls = EventPool::class_of(3000);
  constexpr std::size_t kBurst = 20000;
  std::vector<Event*> from_x, from_y;
  std::vector<std::size_t> reserved;
  for (int cycle = 0; cycle < 20; ++cycle) {
    for (std::size_t i = 0; i < kBurst; ++i) from_x.push_back(x.allocate(3000));
    for (std::size_t i = 0; i <= EventPool::surplus_bound(cls); ++i)
      from_y.push_back(y.allocate(3000));
    for (Event* e : from_x) y.release(e);
    for (Event* e : from_y) x.release(e);
    from_x.clear(), from_y.clear();
    reserved.push_back(x.reserved_bytes() + y.reserved_bytes());
  }
  // After the first cycles have filled the lists, no cycle carves more than a few slabs.
  EXPECT_LE(reserved.back(), reserved[2] + 4 * EventPool::kSlabBytes);
  EXPECT_EQ(x.in_use() + y.in_use(), 0);
}

// One-way traffic (one pool allocates, the other frees) must not grow memory: without the depot,
// the allocating pool would carve a new slab every 680 events.
TEST(EventPool, OneWayTrafficBetweenThreadsStaysBounded) {
  EventPool::Depot depot;
  EventPool producer_pool(&depot), consumer_pool(&depot);
  constexpr int kEvents = 400'000;
  std::vector<Event*> handoff, back;  // producer -> consumer, consumer -> producer
  std::mutex m;
  std::condition_variable cv;
  bool done = false;
  std::thread consumer([&] {
    std::vector<Event*> batch;
    for (;;) {
      {
        std::unique_lock lock(m);
        cv.wait(lock, [&] { return done || !handoff.empty(); });
        batch.swap(handoff);
        if (batch.empty() && done) return;
      }
      for (Event* e : batch) {
        EXPECT_EQ(e->payload_data()[0], std::byte{0x5a});
        consumer_pool.release(e);
      }
      batch.clear();
      // A little traffic the other way: the producer frees what the consumer allocated.
      Event* back_event = consumer_pool.allocate(200);
      std::lock_guard lock(m);
      back.push_back(back_event);
    }
  });
  std::vector<Event*> out;
  for (int i = 0; i < kEvents; ++i) {
    Event* e = producer_pool.allocate(8);
    e->payload_data()[0] = std::byte{0x5a};
    out.push_back(e);
    if (out.size() == 256) {
      // Bounded in flight, as the kernel's GVT bounds what is not yet fossil-collected.
      for (;;) {
        std::unique_lock lock(m);
        if (handoff.size() < 4096) break;
        lock.unlock();
        std::this_thread::yield();
      }
      std::vector<Event*> returned;
      {
        std::lock_guard lock(m);
        handoff.insert(handoff.end(), out.begin(), out.end());
        returned.swap(back);
      }
      cv.notify_one();
      out.clear();
      for (Event* e : returned) producer_pool.release(e);
    }
  }
  {
    std::lock_guard lock(m);
    handoff.insert(handoff.end(), out.begin(), out.end());
    done = true;
  }
  cv.notify_one();
  consumer.join();
  for (Event* e : back) producer_pool.release(e);
  // At most ~9,000 128-byte blocks are in flight (handoff, the consumer's batch, the producer's
  // batch) and the consumer keeps at most surplus_bound (8,192) free: about 34 slabs of 64 KiB
  // in all. Without the depot it would be ~780.
  EXPECT_LE(producer_pool.reserved_bytes(), 48 * EventPool::kSlabBytes);
  // The way back (1,562 blocks of 264 bytes) piles up in the producer until its surplus bound
  // (1 MiB of that class); the consumer carves at most that much, and a slab more.
  const int back_cls = EventPool::class_of(200);
  EXPECT_LE(consumer_pool.reserved_bytes(),
            EventPool::surplus_bound(back_cls) * EventPool::block_bytes(back_cls) +
                2 * EventPool::kSlabBytes);
  EXPECT_EQ(producer_pool.in_use() + consumer_pool.in_use(), 0);
}

TEST(EventPool, SizeClassesAlignmentAndAccounting) {
  EXPECT_EQ(EventPool::class_of(0), 0);
  EXPECT_EQ(EventPool::block_bytes(0), 64u);
  EXPECT_EQ(EventPool::class_of(64 - sizeof(Event)), 0);
  EXPECT_EQ(EventPool::class_of(65 - sizeof(Event)), 1);
  EXPECT_EQ(EventPool::block_bytes(1), 128u);  // no 96-byte class: blocks are whole lines
  EXPECT_EQ(EventPool::class_of(128 - sizeof(Event)), 1);
  EXPECT_EQ(EventPool::class_of(129 - sizeof(Event)), 2);
  EXPECT_EQ(EventPool::block_bytes(2), 192u);
  EXPECT_EQ(EventPool::class_of(192 - sizeof(Event)), 2);
  EXPECT_EQ(EventPool::class_of(193 - sizeof(Event)), 3);
  EXPECT_EQ(EventPool::block_bytes(3), 256u);
  EXPECT_EQ(EventPool::block_bytes(4), 384u);
  EXPECT_EQ(EventPool::class_of(4096), 12);  // sizeof(Event) + 4096 -> 6144
  EXPECT_EQ(EventPool::block_bytes(12), 6144u);
  for (int c = 0; c < EventPool::kClasses; ++c) {  // whole cache lines, growing by at most 2x
    EXPECT_EQ(EventPool::block_bytes(c) % 64, 0u) << c;
    if (c > 0) {
      EXPECT_GT(EventPool::block_bytes(c), EventPool::block_bytes(c - 1));
      EXPECT_LE(EventPool::block_bytes(c), 2 * EventPool::block_bytes(c - 1));
    }
  }
  for (std::size_t p = 0; p < 100000; p += 37) {  // the smallest class that fits, 16-aligned
    const int c = EventPool::class_of(p);
    EXPECT_GE(EventPool::block_bytes(c), sizeof(Event) + p);
    if (c > 0) {
      EXPECT_LT(EventPool::block_bytes(c - 1), sizeof(Event) + p);
    }
    EXPECT_EQ(EventPool::block_bytes(c) % uavwarp::kPayloadAlign, 0u);
  }
  EventPool pool;
  Event* small = pool.allocate(0);
  Event* big = pool.allocate(1000);
  EXPECT_EQ(pool.in_use(),
            static_cast<std::int64_t>(EventPool::block_bytes(0) +
                                      EventPool::block_bytes(EventPool::class_of(1000))));
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(big->payload_data()) % uavwarp::kPayloadAlign, 0u);
  std::memset(big->payload_data(), 0x5a, 1000);  // the whole payload is ours (ASan checks)
  pool.release(small);
  // A block of another class is not handed out for this one.
  Event* s2 = pool.allocate(0);
  EXPECT_EQ(s2, small);
  Event* b2 = pool.allocate(0);
  EXPECT_NE(b2, big);
  pool.release(big);
  EXPECT_EQ(pool.allocate(1400), big);  // 1048 and 1448 bytes: both 1536-byte blocks
  // A fresh block is fully reset.
  EXPECT_EQ(big->flags_, 0);
  EXPECT_EQ(big->key_, uavwarp::EventKey{});  // the free-list link overlaid its first bytes
  pool.release(big);
  pool.release(s2);
  pool.release(b2);
  EXPECT_EQ(pool.in_use(), 0);
  // Many blocks: distinct, all reused after release.
  std::set<Event*> seen;
  std::vector<Event*> v;
  for (int i = 0; i < 5000; ++i) {
    v.push_back(pool.allocate(8));
    EXPECT_TRUE(seen.insert(v.back()).second);
  }
  for (Event* e : v) pool.release(e);
  for (int i = 0; i < 5000; ++i) EXPECT_TRUE(seen.count(pool.allocate(8)));
}

// ---- Log ----

TEST(Log, IndicesStayStableAcrossTruncateDropAndCompaction) {
  Log<std::uint64_t> log;
  EXPECT_TRUE(log.empty());
  for (std::uint64_t i = 0; i < 3000; ++i) log.push_back(i * 10);
  EXPECT_EQ(log.begin(), 0u);
  EXPECT_EQ(log.end(), 3000u);
  log.drop_front(100);  // small dead prefix: no compaction
  EXPECT_EQ(log.begin(), 100u);
  EXPECT_EQ(log.size(), 2900u);
  EXPECT_EQ(log[100], 1000u);
  log.drop_front(2000);  // compacts
  EXPECT_EQ(log.begin(), 2000u);
  EXPECT_EQ(log.end(), 3000u);
  for (std::uint64_t i = 2000; i < 3000; ++i) ASSERT_EQ(log[i], i * 10);
  EXPECT_EQ(*log.at_ptr(2500), 25000u);
  log.truncate(2600);
  EXPECT_EQ(log.end(), 2600u);
  EXPECT_EQ(log.back(), 25990u);
  log.push_back(7);
  EXPECT_EQ(log.end(), 2601u);
  EXPECT_EQ(log[2600], 7u);
  log.truncate(2000);
  EXPECT_TRUE(log.empty());
  EXPECT_EQ(log.begin(), 2000u);
  log.push_back(1);
  EXPECT_EQ(log[2000], 1u);
  log.drop_front(2001);
  EXPECT_TRUE(log.empty());
  EXPECT_EQ(log.begin(), 2001u);
  EXPECT_EQ(log.end(), 2001u);
}

TEST(Log, AppendedBlocksKeepTheirBytesThroughGrowthAndCompaction) {
  Log<std::byte> log;
  std::vector<std::byte> ref;  // every byte ever appended, by logical index
  std::uint64_t head = 0;
  std::mt19937 g(5);
  for (int step = 0; step < 20000; ++step) {
    const std::size_t n = g() % 200;
    std::byte* p = log.append(n);
    for (std::size_t i = 0; i < n; ++i) {
      p[i] = static_cast<std::byte>(g());
      ref.push_back(p[i]);
    }
    if (g() % 4 == 0) {  // fossil collection: drop a prefix, which may compact
      head += g() % (ref.size() - head + 1);
      log.drop_front(head);
    }
    if (g() % 8 == 0 && ref.size() > head) {  // rollback: truncate the tail
      const std::uint64_t to = head + g() % (ref.size() - head + 1);
      log.truncate(to);
      ref.resize(to);
    }
    ASSERT_EQ(log.begin(), head);
    ASSERT_EQ(log.end(), ref.size());
  }
  ASSERT_GT(log.size(), 0u);
  for (std::uint64_t i = log.begin(); i < log.end(); ++i) ASSERT_EQ(log[i], ref[i]) << i;
  EXPECT_EQ(std::memcmp(log.at_ptr(log.begin()), ref.data() + log.begin(), log.size()), 0);
}

TEST(Log, RandomOperationsMatchReferenceDeque) {
  Log<std::uint32_t> log;
  std::vector<std::uint32_t> ref;  // ref[i] = value at logical index i (dead prefix kept)
  std::uint64_t head = 0;
  std::mt19937 g(3);
  for (int step = 0; step < 200000; ++step) {
    const auto op = g() % 10;
    if (op < 6) {
      const std::uint32_t v = g();
      log.push_back(v);
      ref.push_back(v);
    } else if (op < 8) {
      if (ref.size() == head) continue;
      const std::uint64_t to = head + g() % (ref.size() - head + 1);
      log.truncate(to);
      ref.resize(to);
    } else {
      const std::uint64_t to = head + g() % (ref.size() - head + 1);
      log.drop_front(to);
      head = to;
    }
    ASSERT_EQ(log.begin(), head);
    ASSERT_EQ(log.end(), ref.size());
    if (!log.empty()) {
      const std::uint64_t i = head + g() % (ref.size() - head);
      ASSERT_EQ(log[i], ref[i]);
      ASSERT_EQ(log[head], ref[head]);
      ASSERT_EQ(log[ref.size() - 1], ref.back());
    }
  }
}

// ---- state saving ----

template <class S>
class Holder final : public uavwarp::Actor<S> {
 public:
  void on_event(Context&, const Event&) override {}
};

TEST(StateSaving, MemcpyStateRoundTrips) {
  static_assert(Holder<PlainState>::kTriviallySaved);
  Holder<PlainState> a, b;
  a.state = {0xdeadbeef, 17, 2.5};
  b.state = {0x42, 3, -1.0};
  std::vector<std::byte> buf;
  uavwarp::StateWriter w(buf);
  a.save_state(w);
  const std::size_t mid = buf.size();
  EXPECT_EQ(mid, sizeof(PlainState));
  b.save_state(w);
  a.state = {1, 1, 1};
  b.state = {2, 2, 2};
  uavwarp::StateReader r;
  r.reset(buf.data() + mid, buf.size() - mid);
  b.restore_state(r);
  EXPECT_EQ(r.consumed(), buf.size() - mid);
  r.reset(buf.data(), mid);
  a.restore_state(r);
  EXPECT_EQ(a.state.h, 0xdeadbeefu);
  EXPECT_EQ(a.state.count, 17u);
  EXPECT_EQ(a.state.acc, 2.5);
  EXPECT_EQ(b.state.h, 0x42u);
  EXPECT_EQ(b.state.count, 3u);
  EXPECT_EQ(b.state.acc, -1.0);
}

TEST(StateSaving, CerealStateWithEigenAndVectorRoundTrips) {
  static_assert(!Holder<CerealState>::kTriviallySaved);
  Holder<CerealState> a, b;
  a.state.h = 99;
  a.state.count = 5;
  a.state.pos = {1.5, -2.25, 3.0};
  a.state.vel = {0.1, 0.2, 0.3};
  a.state.tags = {1, 2, 3, 4, 5, 6, 7};
  b.state.tags.assign(1000, 9);
  b.state.pos = {7, 8, 9};
  const CerealState a0 = a.state, b0 = b.state;
  std::vector<std::byte> buf;
  uavwarp::StateWriter w(buf);
  a.save_state(w);
  const std::size_t mid = buf.size();
  b.save_state(w);
  // Mutate everything, including the vector's length.
  a.state.h = 0;
  a.state.count = 0;
  a.state.pos.setZero();
  a.state.vel *= 100;
  a.state.tags.resize(2);
  b.state.tags.clear();
  b.state.pos.setOnes();
  uavwarp::StateReader r;
  r.reset(buf.data(), mid);
  a.restore_state(r);
  EXPECT_EQ(r.consumed(), mid);
  r.reset(buf.data() + mid, buf.size() - mid);
  b.restore_state(r);
  EXPECT_EQ(a.state.h, a0.h);
  EXPECT_EQ(a.state.count, a0.count);
  EXPECT_EQ(a.state.pos, a0.pos);
  EXPECT_EQ(a.state.vel, a0.vel);
  EXPECT_EQ(a.state.tags, a0.tags);
  EXPECT_EQ(b.state.tags, b0.tags);
  EXPECT_EQ(b.state.pos, b0.pos);
  // Restoring twice from the same bytes gives the same state (the buffer is not consumed).
  a.state.tags.push_back(1);
  r.reset(buf.data(), mid);
  a.restore_state(r);
  EXPECT_EQ(a.state.tags, a0.tags);
}

TEST(StateSaving, CerealStateWithEmptyVectorIsWellDefined) {
  // Cereal writes an empty vector's contents as 0 bytes from its data(), a null pointer here;
  // StateWriter must not hand that pointer to memcpy (undefined behaviour: under the asan preset
  // UBSan reports "null pointer passed as argument 2" in state.hpp and aborts). Release builds
  // show nothing wrong, so this test only fails in the sanitizer build.
  Holder<CerealState> a;
  a.state.tags = std::vector<std::uint32_t>{};
  ASSERT_EQ(a.state.tags.data(), nullptr);
  a.state.count = 3;
  std::vector<std::byte> buf;
  uavwarp::StateWriter w(buf);
  a.save_state(w);
  a.state.tags = {1, 2};
  a.state.count = 4;
  uavwarp::StateReader r;
  r.reset(buf.data(), buf.size());
  a.restore_state(r);
  EXPECT_TRUE(a.state.tags.empty());
  EXPECT_EQ(a.state.count, 3u);
}

// ---- message digests ----

struct PaddedMsg {
  static constexpr uavwarp::MsgType kType = 9;
  std::uint8_t a;  // 7 bytes of padding follow
  double b;
  std::uint16_t c;  // 6 bytes of tail padding
  template <class A>
  void serialize(A& ar) {
    ar(a, b, c);
  }
};
static_assert(sizeof(PaddedMsg) == 24);
static_assert(uavwarp::Message<PaddedMsg>);
static_assert(uavwarp::CerealSavable<PaddedMsg>);

struct PlainMsg {
  static constexpr uavwarp::MsgType kType = 10;
  std::uint32_t x, y;
};
static_assert(std::has_unique_object_representations_v<PlainMsg>);

struct FieldMsg {
  static constexpr uavwarp::MsgType kType = 11;
  double t;
  std::uint32_t id;
  template <class A>
  void serialize(A& ar) {
    ar(t, id);
  }
};

PaddedMsg* make_padded(unsigned char* storage, unsigned char garbage, std::uint8_t a, double b,
                       std::uint16_t c) {
  std::memset(storage, garbage, sizeof(PaddedMsg));
  auto* m = ::new (storage) PaddedMsg;  // default-init: the garbage stays in the padding
  m->a = a;
  m->b = b;
  m->c = c;
  return m;
}

TEST(MessageDigest, IgnoresPaddingBytes) {
  alignas(PaddedMsg) unsigned char s1[sizeof(PaddedMsg)];
  alignas(PaddedMsg) unsigned char s2[sizeof(PaddedMsg)];
  const PaddedMsg* m1 = make_padded(s1, 0xAB, 3, 1.25, 77);
  const PaddedMsg* m2 = make_padded(s2, 0x00, 3, 1.25, 77);
  ASSERT_NE(std::memcmp(s1, s2, sizeof(PaddedMsg)), 0) << "the padding must differ for this test";
  EXPECT_EQ(uavwarp::message_digest(*m1), uavwarp::message_digest(*m2));
  // Each field matters.
  alignas(PaddedMsg) unsigned char s3[sizeof(PaddedMsg)];
  EXPECT_NE(uavwarp::message_digest(*make_padded(s3, 0xAB, 4, 1.25, 77)),
            uavwarp::message_digest(*m1));
  EXPECT_NE(uavwarp::message_digest(*make_padded(s3, 0xAB, 3, 1.5, 77)),
            uavwarp::message_digest(*m1));
  EXPECT_NE(uavwarp::message_digest(*make_padded(s3, 0xAB, 3, 1.25, 78)),
            uavwarp::message_digest(*m1));
  // Byte-wise messages: equal values, equal digests; different, different.
  EXPECT_EQ(uavwarp::message_digest(PlainMsg{1, 2}), uavwarp::message_digest(PlainMsg{1, 2}));
  EXPECT_NE(uavwarp::message_digest(PlainMsg{1, 2}), uavwarp::message_digest(PlainMsg{2, 1}));
  EXPECT_NE(uavwarp::message_digest(FieldMsg{1.0, 2}), uavwarp::message_digest(FieldMsg{1.0, 3}));
}

TEST(MessageDigest, PaddingDoesNotReachTheFingerprint) {
  // Two runs whose messages carry different padding garbage give equal fingerprints: the kernel
  // digests the message at send, field by field.
  struct Sender final : uavwarp::Actor<PlainState> {
    unsigned char garbage = 0;
    void init(Context& ctx) override {
      alignas(PaddedMsg) unsigned char s[sizeof(PaddedMsg)];
      ctx.send(0, 1.0, *make_padded(s, garbage, 1, 2.0, 3));
    }
    void on_event(Context&, const Event& ev) override { state.count += ev.as<PaddedMsg>().c; }
  };
  struct M final : Model {
    Sender a;
    ActorBase* p[1] = {&a};
    std::string_view name() const override { return "padded"; }
    std::span<ActorBase* const> actors() override { return p; }
    Time lookahead() const override { return 1.0; }
    std::uint64_t finish() override { return a.state.count; }
  };
  M m1, m2;
  m1.a.garbage = 0x11;
  m2.a.garbage = 0xEE;
  const auto f1 = uavwarp::run(m1, options(Mode::sequential, 1, 1, 5.0)).fingerprint;
  const auto f2 = uavwarp::run(m2, options(Mode::sequential, 1, 1, 5.0)).fingerprint;
  EXPECT_EQ(f1, f2);
  EXPECT_EQ(m1.a.state.count, 3u);
}

// ---- partitioners ----

TEST(Partition, BlockIsContiguousBalancedAndCoversEveryLp) {
  for (std::uint64_t n : {1ull, 2ull, 3ull, 7ull, 10ull, 64ull, 100ull, 1000ull, 4097ull}) {
    for (LpId k : {1u, 2u, 3u, 7u, 8u, 64u, 100u}) {
      if (k > n) continue;
      const auto p = uavwarp::partition_block(n, k);
      ASSERT_EQ(p.size(), n);
      std::vector<std::uint64_t> count(k, 0);
      for (std::uint64_t i = 0; i < n; ++i) {
        ASSERT_LT(p[i], k);
        ++count[p[i]];
        if (i > 0) {
          ASSERT_LE(p[i - 1], p[i]);       // contiguous: non-decreasing
          ASSERT_LE(p[i] - p[i - 1], 1u);  // no LP skipped
        }
      }
      EXPECT_EQ(p.front(), 0u);
      EXPECT_EQ(p.back(), k - 1);
      const auto [lo, hi] = std::minmax_element(count.begin(), count.end());
      EXPECT_GE(*lo, 1u) << n << " actors, " << k << " lps";
      EXPECT_LE(*hi - *lo, 1u) << n << " actors, " << k << " lps";
    }
  }
}

TEST(Partition, RoundRobinDealsActorsInTurn) {
  for (std::uint64_t n : {1ull, 5ull, 64ull, 1001ull})
    for (LpId k : {1u, 2u, 7u, 64u}) {
      const auto p = uavwarp::partition_round_robin(n, k);
      ASSERT_EQ(p.size(), n);
      for (std::uint64_t i = 0; i < n; ++i) ASSERT_EQ(p[i], i % k);
    }
}

TEST(Partition, PrepareClampsLpsAndThreadsAndRejectsBadModelPartitions) {
  ScriptModel m(5);
  auto o = options(Mode::optimistic, 4, 16, 1.0);
  const auto s1 = uavwarp::detail::prepare(m, o);
  EXPECT_EQ(s1.lps, 5u);
  EXPECT_EQ(s1.threads, 4u);
  o.lps = 2;
  const auto s2 = uavwarp::detail::prepare(m, o);
  EXPECT_EQ(s2.lps, 2u);
  EXPECT_EQ(s2.threads, 2u);
  o.partition = uavwarp::Partitioning::round_robin;
  EXPECT_EQ(uavwarp::detail::prepare(m, o).lp_of, (std::vector<LpId>{0, 1, 0, 1, 0}));
  o.partition = uavwarp::Partitioning::model;  // no model partition: block
  EXPECT_EQ(uavwarp::detail::prepare(m, o).lp_of, (std::vector<LpId>{0, 0, 0, 1, 1}));
  m.set_partition({1, 1, 0, 0, 1});
  EXPECT_EQ(uavwarp::detail::prepare(m, o).lp_of, (std::vector<LpId>{1, 1, 0, 0, 1}));
  m.set_partition({1, 1, 0, 0, 2});  // LP 2 does not exist
  EXPECT_THROW(uavwarp::detail::prepare(m, o), RunError);
  m.set_partition({0, 0});  // wrong size
  EXPECT_THROW(uavwarp::detail::prepare(m, o), RunError);
}

// ---- Rng ----

TEST(Rng, SameSeedAndStreamGiveSameSequenceOthersDiffer) {
  uavwarp::Rng a(5, 3), b(5, 3), c(5, 4), d(6, 3);
  std::vector<std::uint64_t> va, vc, vd;
  for (int i = 0; i < 1000; ++i) {
    va.push_back(a.next_u64());
    EXPECT_EQ(va.back(), b.next_u64());
    vc.push_back(c.next_u64());
    vd.push_back(d.next_u64());
  }
  EXPECT_NE(va, vc);
  EXPECT_NE(va, vd);
  int same = 0;
  for (int i = 0; i < 1000; ++i) same += va[i] == vc[i];
  EXPECT_LT(same, 3);
  EXPECT_EQ(a.counter(), 1000u);
}

TEST(Rng, SetCounterRewinds) {
  uavwarp::Rng a(11, 2);
  for (int i = 0; i < 10; ++i) a.next_u64();
  const auto saved = a.counter();
  const double u1 = a.uniform();
  const double e1 = a.exponential(2.0);
  const double n1 = a.normal(0, 1);
  const auto b1 = a.below(1000);
  a.set_counter(saved);
  EXPECT_EQ(a.uniform(), u1);
  EXPECT_EQ(a.exponential(2.0), e1);
  EXPECT_EQ(a.normal(0, 1), n1);
  EXPECT_EQ(a.below(1000), b1);
  // A copy restored to the same counter continues identically.
  uavwarp::Rng b = a;
  for (int i = 0; i < 100; ++i) EXPECT_EQ(a.next_u64(), b.next_u64());
}

TEST(Rng, DistributionsAreInRangeAndRoughlyRight) {
  uavwarp::Rng r(1, 0);
  constexpr int kN = 100000;
  double sum_u = 0, sum_e = 0, sum_n = 0, sum_n2 = 0;
  std::vector<int> hist(10, 0);
  for (int i = 0; i < kN; ++i) {
    const double u = r.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum_u += u;
    const auto k = r.below(10);
    ASSERT_LT(k, 10u);
    ++hist[k];
    ASSERT_LT(r.below(1), 1u);
    ASSERT_LT(r.below(3), 3u);
    const double e = r.exponential(2.0);
    ASSERT_GE(e, 0.0);
    sum_e += e;
    const double n = r.normal(1.0, 2.0);
    sum_n += n;
    sum_n2 += (n - 1.0) * (n - 1.0);
    const double v = r.uniform(-3.0, -1.0);
    ASSERT_GE(v, -3.0);
    ASSERT_LT(v, -1.0);
  }
  EXPECT_NEAR(sum_u / kN, 0.5, 0.01);
  EXPECT_NEAR(sum_e / kN, 2.0, 0.05);
  EXPECT_NEAR(sum_n / kN, 1.0, 0.05);
  EXPECT_NEAR(std::sqrt(sum_n2 / kN), 2.0, 0.05);
  for (int c : hist) EXPECT_NEAR(c, kN / 10, kN / 50);
  EXPECT_EQ(r.exponential(0.0), 0.0);
  EXPECT_FALSE(r.bernoulli(0.0));
  EXPECT_TRUE(r.bernoulli(1.0));
}

// ---- PHOLD on hand-computed cases ----

phold::Params tiny(std::uint32_t actors, std::uint32_t start = 1) {
  phold::Params p;
  p.actors = actors;
  p.start_events = start;
  p.remote = 0.0;
  p.lookahead = 1.0;
  p.mean = 0.0;
  return p;
}

TEST(Phold, DeterministicChainCountsMatchHandComputation) {
  // remote 0, mean 0: every actor's events fall at t = 1, 2, 3, ...; end_time e runs those < e.
  for (Mode mode : {Mode::sequential, Mode::lockstep, Mode::optimistic}) {
    SCOPED_TRACE(std::string(uavwarp::to_string(mode)));
    std::uint64_t recv = 0;
    auto s = run_phold(tiny(1), options(mode, 1, 1, 10.5), {}, &recv);
    EXPECT_EQ(s.events_committed, 10u);
    EXPECT_EQ(recv, 10u);
    s = run_phold(tiny(1), options(mode, 1, 1, 10.0), {}, &recv);  // t = 10 is not < 10
    EXPECT_EQ(s.events_committed, 9u);
    s = run_phold(tiny(1, 3), options(mode, 1, 1, 10.5), {}, &recv);
    EXPECT_EQ(s.events_committed, 30u);
    EXPECT_EQ(recv, 30u);
    s = run_phold(tiny(5, 2), options(mode, 2, 5, 4.5), {}, &recv);
    EXPECT_EQ(s.events_committed, 5u * 2u * 4u);
    EXPECT_EQ(recv, 40u);
    ASSERT_EQ(s.per_lp.size(), 5u);
    for (const auto& lp : s.per_lp) EXPECT_EQ(lp.committed, 8u);
    s = run_phold(tiny(3), options(mode, 1, 1, 1.0), {}, &recv);  // nothing before t = 1
    EXPECT_EQ(s.events_committed, 0u);
  }
}

TEST(Phold, TotalReceivedEqualsEventsCommitted) {
  phold::Params p;
  p.actors = 100;
  p.remote = 0.5;
  p.lookahead = 0.1;
  p.mean = 0.5;
  for (Mode mode : {Mode::sequential, Mode::lockstep, Mode::optimistic}) {
    std::uint64_t recv = 0;
    const auto s = run_phold(p, options(mode, 2, 8, 10.0, 3), {}, &recv);
    EXPECT_GT(s.events_committed, 1000u);
    EXPECT_EQ(recv, s.events_committed) << uavwarp::to_string(mode);
    std::uint64_t per_lp = 0;
    for (const auto& lp : s.per_lp) per_lp += lp.committed;
    EXPECT_EQ(per_lp, s.events_committed);
  }
}

TEST(Fingerprint, StableForSameSeedDistinctAcrossSeeds) {
  phold::Params p;
  p.actors = 64;
  p.remote = 0.25;
  std::set<std::uint64_t> seen;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const auto o = options(Mode::sequential, 1, 1, 20.0, seed);
    const auto a = run_phold(p, o);
    const auto b = run_phold(p, o);
    EXPECT_EQ(a.fingerprint, b.fingerprint) << seed;
    EXPECT_EQ(a.events_committed, b.events_committed);
    seen.insert(a.fingerprint);
  }
  EXPECT_EQ(seen.size(), 20u);
  // Other parameters change it too.
  p.remote = 0.5;
  EXPECT_EQ(seen.count(run_phold(p, options(Mode::sequential, 1, 1, 20.0, 1)).fingerprint), 0u);
}

// ---- committed-only output ----

TEST(CommittedOutput, PholdTraceIsReproducibleOneLinePerEventSortedByTime) {
  phold::Params p;
  p.actors = 32;
  p.remote = 0.5;
  p.trace = true;
  TempDir d1, d2;
  const auto o = options(Mode::sequential, 1, 1, 15.0, 9);
  const auto s1 = run_phold(p, o, d1.str());
  const auto s2 = run_phold(p, o, d2.str());
  const std::string t1 = slurp(d1.path() / "phold-trace.csv");
  const std::string t2 = slurp(d2.path() / "phold-trace.csv");
  EXPECT_EQ(t1, t2);
  std::istringstream in(t1);
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  EXPECT_EQ(line, "time,actor,hops,next");
  std::uint64_t lines = 0;
  double prev = -1;
  while (std::getline(in, line)) {
    ++lines;
    const double t = std::stod(line.substr(0, line.find(',')));
    EXPECT_LE(prev, t);
    EXPECT_LT(t, 15.0);
    prev = t;
  }
  EXPECT_EQ(lines, s1.events_committed);
  EXPECT_EQ(s1.fingerprint, s2.fingerprint);
  // Without a directory: the same fingerprint (output does not feed it).
  EXPECT_EQ(run_phold(p, o).fingerprint, s1.fingerprint);
}

// ---- commit merger ----

namespace commit {

using uavwarp::detail::append_record;
using uavwarp::detail::CommitMerger;
using uavwarp::detail::CommitSink;
using uavwarp::detail::RecordBatch;
using uavwarp::detail::RecordHeader;

// A batch the way a worker's fossil collection builds one: records appended LP by LP (each LP's in
// key order), then the order index sorted by key, so data offsets are NOT increasing in key order.
RecordBatch make_batch(const std::vector<std::vector<double>>& lps_times) {
  RecordBatch b;
  for (std::size_t lp = 0; lp < lps_times.size(); ++lp)
    for (double t : lps_times[lp]) {
      const ScriptRecord rec{static_cast<std::uint32_t>(t * 1000), static_cast<std::uint32_t>(lp)};
      const RecordHeader h{EventKey{t, 0, static_cast<ActorId>(lp), 0}, 0, 0, 0, sizeof rec};
      b.order.push_back(b.data.size());
      append_record(b.data, h, reinterpret_cast<const std::byte*>(&rec));
    }
  std::stable_sort(b.order.begin(), b.order.end(), [&](std::uint64_t x, std::uint64_t y) {
    return reinterpret_cast<const RecordHeader*>(b.data.data() + x)->key <
           reinterpret_cast<const RecordHeader*>(b.data.data() + y)->key;
  });
  return b;
}

std::vector<double> delivered_times(const ScriptModel& m) {
  std::vector<double> v;
  for (const auto& c : m.committed) v.push_back(c.key.time);
  return v;
}

TEST(CommitMerger, PartialDeliveryOfABatchFromSeveralLpsLosesNothing) {
  // One worker, two LPs: LP0 committed t = 1 and 4, LP1 t = 2 and 3. The batch's data holds them
  // as 1, 4, 2, 3; its order index as 1, 2, 3, 4. Another worker has reported GVT 2.5 only, so
  // the merger may deliver 1 and 2 now and must keep 3 and 4 for later.
  ScriptModel m(1);
  CommitSink sink(m, uavwarp::RunOptions{});
  CommitMerger merger(1);
  merger.add(0, make_batch({{1.0, 4.0}, {2.0, 3.0}}));
  merger.deliver_below(2.5, sink);
  EXPECT_EQ(delivered_times(m), (std::vector<double>{1, 2}));
  merger.deliver_below(INFINITY, sink);
  EXPECT_EQ(delivered_times(m), (std::vector<double>{1, 2, 3, 4}));
  ASSERT_EQ(m.committed.size(), 4u);
  EXPECT_EQ(m.committed[3].tag, 4000u);  // the record's bytes, not garbage
  EXPECT_EQ(m.committed[3].hops, 0u);    // from LP0
}

TEST(CommitMerger, RandomBatchesAndBoundsDeliverEachRecordOnceInKeyOrder) {
  std::mt19937_64 g(11);
  for (int trial = 0; trial < 200; ++trial) {
    const std::size_t sources = 1 + g() % 3;
    ScriptModel m(1);
    CommitSink sink(m, uavwarp::RunOptions{});
    CommitMerger merger(sources);
    std::vector<double> all;
    std::vector<double> next_t(sources * 4, 0.0);
    double bound = 0;
    for (int round = 0; round < 8; ++round) {
      const double gvt = (round + 1) * 10.0;
      for (std::size_t s = 0; s < sources; ++s) {
        std::vector<std::vector<double>> lps(1 + g() % 4);
        for (std::size_t lp = 0; lp < lps.size(); ++lp) {
          double& t = next_t[s * 4 + lp];
          t = std::max(t, gvt - 10.0);
          while ((t += 0.25 * (1 + g() % 8)) < gvt) lps[lp].push_back(t + 1e-6 * (s * 4 + lp));
          for (double x : lps[lp]) all.push_back(x);
        }
        merger.add(s, make_batch(lps));
      }
      bound = std::max(bound, gvt - 10.0 * static_cast<double>(g() % 3));  // a lagging reporter
      merger.deliver_below(bound, sink);
    }
    merger.deliver_below(INFINITY, sink);
    std::sort(all.begin(), all.end());
    ASSERT_EQ(delivered_times(m), all) << "trial " << trial;
  }
}

}  // namespace commit
}  // namespace
}  // namespace uwtest

namespace uwtest {

// RunOptions::stop: set from another thread, every executor ends the run early with RunError;
// unset, the same run completes.
TEST(RunStop, EveryModeStopsWhenAskedAndOnlyThen) {
  phold::Params p;
  p.actors = 256;
  p.lookahead = 0.1;
  for (Mode m : {Mode::sequential, Mode::lockstep, Mode::optimistic}) {
    SCOPED_TRACE(std::string(uavwarp::to_string(m)));
    std::atomic<bool> stop{false};
    RunOptions o = options(m, m == Mode::sequential ? 1 : 2, 8, 1e9, 3);
    o.stop = &stop;
    std::thread stopper([&] {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      stop.store(true);
    });
    std::string what;
    try {
      run_phold(p, o);
    } catch (const uavwarp::RunError& e) {
      what = e.what();
    }
    stopper.join();
    EXPECT_NE(what.find("stopped"), std::string::npos) << what;
    // Not set: runs to its end time.
    std::atomic<bool> never{false};
    o.stop = &never;
    o.end_time = 5.0;
    EXPECT_GT(run_phold(p, o).events_committed, 256u);
  }
}

}  // namespace uwtest

// Where LPs go between processes (rank_balance.cpp): each process's share of the events in
// proportion to its speed, blocks of at least min_lps, no move that gains too little.
TEST(RankBalance, BlocksFollowTheSpeeds) {
  using uavwarp::LpId;
  using uavwarp::detail::balanced_blocks;
  const std::vector<std::uint64_t> even(8, 100);  // 8 LPs of 100 events each
  // Two processes of 4 LPs; the first took twice as long: it gets a third of the events.
  EXPECT_EQ(
      balanced_blocks(std::vector<LpId>{0, 4, 8}, std::vector<double>{2.0, 1.0}, even, 1, 0.03),
      (std::vector<LpId>{0, 3, 8}));
  // Equally fast: nothing moves.
  EXPECT_EQ(
      balanced_blocks(std::vector<LpId>{0, 4, 8}, std::vector<double>{1.0, 1.0}, even, 1, 0.03),
      (std::vector<LpId>{0, 4, 8}));
  // A move that gains less than asked is not made: 5 LPs against 3 on equal speeds would save
  // 20% of the slower one's time, which a gain of 0.25 refuses and 0.1 takes.
  EXPECT_EQ(
      balanced_blocks(std::vector<LpId>{0, 5, 8}, std::vector<double>{5.0, 3.0}, even, 1, 0.25),
      (std::vector<LpId>{0, 5, 8}));
  EXPECT_EQ(
      balanced_blocks(std::vector<LpId>{0, 5, 8}, std::vector<double>{5.0, 3.0}, even, 1, 0.1),
      (std::vector<LpId>{0, 4, 8}));
  // Each block keeps min_lps (a process's workers each need an LP), however slow it is.
  EXPECT_EQ(
      balanced_blocks(std::vector<LpId>{0, 4, 8}, std::vector<double>{100.0, 1.0}, even, 2, 0.03),
      (std::vector<LpId>{0, 2, 8}));
  // Three processes, uneven LPs: the bounds fall where the prefix of events meets each target.
  const std::vector<std::uint64_t> uneven{400, 100, 100, 100, 100, 100, 100, 400};
  // Process 2 (LPs 4-7, 700 events) took 4 s, the others (LP 0, 400; LPs 1-3, 300) 1 s: speeds
  // 400, 300 and 175 events/s, all would take 1400 / 875 = 1.6 s with 640, 480 and 280 events;
  // the prefixes nearest 640 and 1120 end at LPs 3 and 7.
  EXPECT_EQ(balanced_blocks(std::vector<LpId>{0, 1, 4, 8}, std::vector<double>{1.0, 1.0, 4.0},
                            uneven, 1, 0.03),
            (std::vector<LpId>{0, 3, 7, 8}));
  // The slowest process holds a single LP it cannot give away: no bounds would help it.
  EXPECT_EQ(balanced_blocks(std::vector<LpId>{0, 1, 7, 8}, std::vector<double>{4.0, 1.0, 1.0},
                            uneven, 1, 0.03),
            (std::vector<LpId>{0, 1, 7, 8}));
  // No speed to go by (a process committed nothing, or was never busy): nothing moves.
  EXPECT_EQ(
      balanced_blocks(std::vector<LpId>{0, 4, 8}, std::vector<double>{0.0, 1.0}, even, 1, 0.03),
      (std::vector<LpId>{0, 4, 8}));
}

// A bound between two processes' blocks moves only when two segments in a row asked for it to
// move the same way, and only as far as the nearer of the two asked.
TEST(RankBalance, BoundsMoveOnlyWhenTwoSegmentsAgree) {
  using uavwarp::LpId;
  using uavwarp::detail::confirmed_blocks;
  using V = std::vector<LpId>;
  // No earlier proposal (the first segment): nothing moves.
  EXPECT_EQ(confirmed_blocks(V{0, 32, 64}, V{}, V{0, 27, 64}), (V{0, 32, 64}));
  // Both ask down: as far as the nearer (30, not 27).
  EXPECT_EQ(confirmed_blocks(V{0, 32, 64}, V{0, 30, 64}, V{0, 27, 64}), (V{0, 30, 64}));
  // Both ask up.
  EXPECT_EQ(confirmed_blocks(V{0, 32, 64}, V{0, 40, 64}, V{0, 36, 64}), (V{0, 36, 64}));
  // One segment's spike asks one way, the next the other: nothing moves.
  EXPECT_EQ(confirmed_blocks(V{0, 32, 64}, V{0, 27, 64}, V{0, 38, 64}), (V{0, 32, 64}));
  // One asks to stay: nothing moves.
  EXPECT_EQ(confirmed_blocks(V{0, 32, 64}, V{0, 32, 64}, V{0, 38, 64}), (V{0, 32, 64}));
  // Three processes: each bound on its own.
  EXPECT_EQ(confirmed_blocks(V{0, 10, 20, 30}, V{0, 8, 24, 30}, V{0, 12, 22, 30}),
            (V{0, 10, 22, 30}));
}
