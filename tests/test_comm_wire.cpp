// What a transport between processes is built from: events as bytes (comm/wire.hpp) and the
// receiver's table that finds the local positive an arriving anti-message names
// (comm/remote_twins.hpp). Checked against plain models of the same thing over random inputs.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <map>
#include <random>
#include <utility>
#include <vector>

#include "comm/remote_twins.hpp"
#include "comm/wire.hpp"
#include "event_pool.hpp"

namespace {

using uavwarp::ActorId;
using uavwarp::Event;
using uavwarp::EventKey;
using uavwarp::detail::EventPool;
using uavwarp::detail::RemoteTwins;
namespace wire = uavwarp::detail::wire;

Event* random_event(EventPool& pool, std::mt19937_64& rng, bool anti) {
  const std::size_t size = anti ? 0 : rng() % 300;
  Event* e = pool.allocate(anti ? sizeof(Event*) : size);
  e->key_ =
      EventKey{static_cast<double>(rng() % 100000) / 7.0, static_cast<std::uint32_t>(rng() % 3),
               static_cast<ActorId>(rng() % 5000), rng() % 1000000};
  e->digest_ = rng();
  e->dst_ = static_cast<ActorId>(rng() % 5000);
  e->type_ = static_cast<uavwarp::MsgType>(rng() % 40);
  e->round_ = static_cast<std::uint32_t>(rng() % 9);
  if (anti) {
    e->flags_ = Event::kAnti;
    e->set_twin(e);  // an address that means nothing in the receiving process
  } else {
    e->size_ = static_cast<std::uint32_t>(size);
    for (std::size_t i = 0; i < size; ++i) e->payload_data()[i] = static_cast<std::byte>(rng());
    if (rng() % 4 == 0) e->flags_ = Event::kCancelled;  // a local mark: must not travel
  }
  return e;
}

TEST(Wire, EveryFieldAndPayloadByteSurvivesTheTrip) {
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937_64 rng(seed);
    EventPool pool;
    std::vector<Event*> sent;
    std::vector<std::byte> bytes;
    std::size_t expected = 0;
    for (int i = 0; i < 200; ++i) {
      sent.push_back(random_event(pool, rng, rng() % 5 == 0));
      expected += wire::record_bytes(*sent.back());
      wire::append(*sent.back(), bytes);
    }
    ASSERT_EQ(bytes.size(), expected);
    std::vector<Event*> got;
    const auto status = wire::decode(
        bytes, [&](std::size_t payload) { return pool.allocate(payload); },
        [&](Event* e) { got.push_back(e); });
    ASSERT_EQ(status, wire::DecodeStatus::ok);
    ASSERT_EQ(got.size(), sent.size());
    for (std::size_t i = 0; i < sent.size(); ++i) {
      const Event& a = *sent[i];
      const Event& b = *got[i];
      const bool anti = (a.flags_ & Event::kAnti) != 0;
      EXPECT_EQ(b.key_, a.key_);
      EXPECT_EQ(b.digest_, a.digest_);
      EXPECT_EQ(b.dst_, a.dst_);
      EXPECT_EQ(b.type_, a.type_);
      EXPECT_EQ(b.round_, a.round_);
      EXPECT_EQ(b.flags_, anti ? Event::kAnti : 0) << "only the anti-message bit travels";
      if (anti) {
        EXPECT_EQ(b.twin(), nullptr) << "the receiver finds the twin itself";
      } else {
        ASSERT_EQ(b.size_, a.size_);
        EXPECT_EQ(std::memcmp(b.payload_data(), a.payload_data(), a.size_), 0);
      }
    }
    for (Event* e : sent) pool.release(e);
    for (Event* e : got) pool.release(e);
  }
}

TEST(Wire, BytesThatEndInsideARecordAreReportedAfterTheWholeOnes) {
  std::mt19937_64 rng(7);
  EventPool pool;
  std::vector<Event*> sent;
  std::vector<std::byte> bytes;
  for (int i = 0; i < 3; ++i) {
    sent.push_back(random_event(pool, rng, false));
    wire::append(*sent.back(), bytes);
  }
  const std::size_t two = wire::record_bytes(*sent[0]) + wire::record_bytes(*sent[1]);
  for (std::size_t cut : {two + 1, two + sizeof(wire::Header), bytes.size() - 1}) {
    std::vector<Event*> got;
    const auto status = wire::decode(
        std::span(bytes).first(cut), [&](std::size_t payload) { return pool.allocate(payload); },
        [&](Event* e) { got.push_back(e); });
    EXPECT_EQ(status, wire::DecodeStatus::truncated) << cut;
    EXPECT_EQ(got.size(), 2u) << cut;
    for (Event* e : got) pool.release(e);
  }
  for (Event* e : sent) pool.release(e);
}

// Positives and anti-messages for many ids arrive in random order (an anti-message sometimes
// first); each anti-message must meet its own positive exactly once, whichever came first, and
// nothing else may ever be paired.
TEST(RemoteTwins, EveryAntiMessageMeetsItsOwnPositiveInAnyArrivalOrder) {
  for (std::uint64_t seed = 1; seed <= 30; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937_64 rng(seed);
    EventPool pool;
    RemoteTwins twins(16);  // small, so that it grows and shifts entries on deletion
    const int ids = 3000;
    struct Arrival {
      Event* e;
      int id;
    };
    std::vector<Event*> positive(ids), anti(ids, nullptr);
    std::vector<Arrival> order;
    for (int i = 0; i < ids; ++i) {
      Event* p = pool.allocate(8);
      // Few sources and destinations and a narrow time range: colliding hashes are common.
      p->key_ = EventKey{static_cast<double>(i % 50), 0, static_cast<ActorId>(i % 7),
                         static_cast<std::uint64_t>(i / 7)};
      p->dst_ = static_cast<ActorId>(i % 3);
      positive[i] = p;
      order.push_back({p, i});
      if (rng() % 2 == 0) {
        Event* a = pool.allocate(sizeof(Event*));
        a->key_ = p->key_;
        a->dst_ = p->dst_;
        a->flags_ = Event::kAnti;
        anti[i] = a;
        order.push_back({a, i});
      }
    }
    std::shuffle(order.begin(), order.end(), rng);
    std::vector<int> met(ids, 0);
    std::size_t held_at_most = 0;
    for (const Arrival& x : order) {
      const bool is_anti = (x.e->flags_ & Event::kAnti) != 0;
      const RemoteTwins::Result r = is_anti ? twins.arrive_anti(x.e) : twins.arrive_positive(x.e);
      ASSERT_NE(r.outcome, RemoteTwins::Outcome::duplicate_id);
      if (r.outcome == RemoteTwins::Outcome::cancelled) {
        ++met[x.id];
        EXPECT_EQ(r.twin, is_anti ? positive[x.id] : anti[x.id]);
      }
      held_at_most = std::max(held_at_most, twins.held());
    }
    std::size_t uncancelled = 0;
    for (int i = 0; i < ids; ++i) {
      EXPECT_EQ(met[i], anti[i] ? 1 : 0) << i;
      uncancelled += anti[i] ? 0 : 1;
    }
    EXPECT_EQ(twins.live(), uncancelled);
    EXPECT_EQ(twins.held(), 0u);
    EXPECT_GT(held_at_most, 0u) << "some anti-messages came first";
    // The positives below time 25 are committed and freed (forgotten one by one, as the worker
    // does); the others stay findable.
    std::size_t below = 0;
    for (int i = 0; i < ids; ++i) {
      if (anti[i] || !(positive[i]->key_.time < 25.0)) continue;
      twins.forget(positive[i]);
      ++below;
    }
    EXPECT_GT(below, 0u);
    EXPECT_EQ(twins.live(), uncancelled - below);
    for (int i = 0; i < ids; ++i) {
      if (anti[i] || positive[i]->key_.time < 25.0) continue;
      Event late;
      late.key_ = positive[i]->key_;
      late.dst_ = positive[i]->dst_;
      late.flags_ = Event::kAnti;
      const RemoteTwins::Result r = twins.arrive_anti(&late);
      ASSERT_EQ(r.outcome, RemoteTwins::Outcome::cancelled) << i;
      EXPECT_EQ(r.twin, positive[i]);
    }
    EXPECT_EQ(twins.live(), 0u);
    for (Event* e : positive) pool.release(e);
    for (Event* e : anti)
      if (e) pool.release(e);
  }
}

// A sender that rolls back re-sends with the same key; its anti-message for the first copy
// travels ahead of the second, so the second is a new live positive, not a duplicate.
TEST(RemoteTwins, AReSentPositiveAfterItsCancellationIsLiveAgain) {
  Event p1, a1, p2, p3;
  p1.key_ = p2.key_ = p3.key_ = a1.key_ = EventKey{3.0, 0, 4, 9};
  p1.dst_ = p2.dst_ = p3.dst_ = a1.dst_ = 2;
  a1.flags_ = Event::kAnti;
  RemoteTwins twins;
  EXPECT_EQ(twins.arrive_positive(&p1).outcome, RemoteTwins::Outcome::remembered);
  EXPECT_EQ(twins.arrive_anti(&a1).twin, &p1);
  EXPECT_EQ(twins.arrive_positive(&p2).outcome, RemoteTwins::Outcome::remembered);
  EXPECT_EQ(twins.arrive_positive(&p3).outcome, RemoteTwins::Outcome::duplicate_id)
      << "two live copies of one id: the order on the link was broken";
}

}  // namespace
