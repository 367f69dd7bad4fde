// Each strategy's protocol on hand-built tiny scenarios: UAVs are driven one event at a time,
// radio messages carried between them by hand, so every step of the protocol is visible.
#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "test_uav_support.hpp"
#include "uav/actors/uav.hpp"

namespace {

using namespace uavtest;

// A UAV already flying at `at`, driven by hand.
struct Flying {
  std::unique_ptr<UavActor> uav;
  std::unique_ptr<Driver> d;
  std::uint32_t id;

  UavState& st() { return uav->state; }
  void tick(double t) { d->deliver(t, id, Tick{}); }
  // What it broadcast or unicast since `mark`, of radio kind k.
  std::vector<RadioPayload> radio(std::size_t mark, RadioKind k) const {
    std::vector<RadioPayload> out;
    for (const RadioSend& s : d->sent_since<RadioSend>(mark))
      if (s.payload.kind == k && (out.empty() || out.back().seq != s.payload.seq))
        out.push_back(s.payload);
    return out;
  }
  void hear(double t, const RadioPayload& p) { d->deliver(t, p.sender, RadioDeliver{p}); }
};

Flying fly(const Scenario& sc, std::uint32_t i, Vec3 at, double heading) {
  Flying f{std::make_unique<UavActor>(sc, i), nullptr, i};
  f.uav->id_ = sc.layout.uav(i);
  f.d = std::make_unique<Driver>(*f.uav, sc.layout.actors());
  f.d->init();
  const auto& route = sc.routes[i];
  RouteReply r;
  r.uav = i;
  r.total = static_cast<std::uint16_t>(route.size());
  r.count = r.total;
  std::copy(route.begin(), route.end(), r.waypoints.begin());
  f.d->deliver(2.0, sc.layout.gcs(), r);
  f.d->deliver(4.0, sc.layout.abs(), TakeoffClear{i});
  f.st().pose = {at, heading};
  return f;
}

struct Seen {
  std::uint32_t id;
  double x, y, value;
};

SensorReport report(double obs, const std::vector<Seen>& targets) {
  SensorReport r;
  r.obs_time = obs;
  for (const Seen& s : targets) {
    Contact& c = r.contacts[r.count++];
    c.kind = ObjectKind::target;
    c.id = s.id;
    c.x = static_cast<float>(s.x);
    c.y = static_cast<float>(s.y);
    c.value = static_cast<float>(s.value);
  }
  return r;
}

TEST(UavSharing, TheLowerIdDecidesADoubleClaimByDistance) {
  const Scenario sc =
      make_scenario(small_params({"uav.strategy=sharing", "uav.count=2"}), 1, "test");
  Flying a = fly(sc, 0, {100'000.0, 60'000.0, 4'000.0}, 0.0);
  Flying b = fly(sc, 1, {104'000.0, 60'000.0, 4'000.0}, 0.0);
  const ActorId sensor = sc.layout.sensor(0);
  // Both radars see target 3 in the same slice; UAV 1 is the nearer.
  const std::size_t ma = a.d->mark(), mb = b.d->mark();
  a.d->deliver(10.5, sensor, report(10.0, {{3, 102'500.0, 75'000.0, 100.0}}));
  b.d->deliver(10.5, sensor, report(10.0, {{3, 102'500.0, 75'000.0, 100.0}}));
  a.tick(11.0);
  b.tick(11.0);
  const auto fa = a.radio(ma, RadioKind::found), fb = b.radio(mb, RadioKind::found);
  ASSERT_EQ(fa.size(), 1u);
  ASSERT_EQ(fb.size(), 1u);
  EXPECT_EQ(fa[0].items[0].id, 3u);
  EXPECT_LT(fb[0].items[0].cost, fa[0].items[0].cost);  // each says how far it is
  EXPECT_EQ(a.st().engaged, 3);
  EXPECT_EQ(b.st().engaged, 3);

  // Each hears the other's claim.
  const std::size_t ma2 = a.d->mark(), mb2 = b.d->mark();
  a.hear(13.5, fb[0]);
  b.hear(13.5, fa[0]);
  a.tick(14.0);
  b.tick(14.0);
  const auto ra = a.radio(ma2, RadioKind::resolve);
  ASSERT_EQ(ra.size(), 1u);                               // UAV 0 decides ...
  EXPECT_EQ(ra[0].subject, 1u);                           // ... for the nearer UAV 1
  EXPECT_TRUE(b.radio(mb2, RadioKind::resolve).empty());  // UAV 1 waits for the decision
  EXPECT_NE(a.st().engaged, 3);
  EXPECT_EQ(b.st().engaged, 3);

  b.hear(16.5, ra[0]);
  b.tick(17.0);
  EXPECT_EQ(b.st().engaged, 3);
  const KnownTarget* k = b.st().known.find(3);
  ASSERT_NE(k, nullptr);
  EXPECT_TRUE(k->has(KnownTarget::kMine));
  EXPECT_FALSE(k->has(KnownTarget::kConflict));
}

TEST(UavSharing, OfManyClaimantsOnlyTheNearestKeepsTheTarget) {
  // Five UAVs claim target 3 within two slices, before hearing each other (it happened in the
  // paper scenario); UAV 3 is the nearest. Whatever order the claims and decisions arrive in,
  // exactly UAV 3 keeps it.
  const Scenario sc =
      make_scenario(small_params({"uav.strategy=sharing", "uav.count=5"}), 1, "test");
  const std::vector<double> xs = {96'000.0, 99'000.0, 101'000.0, 102'400.0, 105'000.0};
  std::vector<Flying> f;
  for (std::uint32_t i = 0; i < 5; ++i) f.push_back(fly(sc, i, {xs[i], 60'000.0, 4'000.0}, 0.0));
  const ActorId sensor = sc.layout.sensor(0);
  std::vector<RadioPayload> sent;
  auto claim = [&](std::uint32_t i, double t) {
    const std::size_t m = f[i].d->mark();
    f[i].d->deliver(t - 0.5, sensor, report(t - 1.0, {{3, 102'500.0, 75'000.0, 100.0}}));
    f[i].tick(t);
    const auto c = f[i].radio(m, RadioKind::found);
    ASSERT_EQ(c.size(), 1u);
    sent.push_back(c[0]);
  };
  // UAVs 4 and 0 claim first; the others a slice later, before the first claims arrive.
  claim(4, 11.0);
  claim(0, 11.0);
  for (std::uint32_t i : {1u, 2u, 3u}) claim(i, 12.0);
  // Every message reaches everyone 2.5 slices after it was sent; all tick every slice.
  std::vector<std::pair<double, RadioPayload>> air;
  for (std::size_t k = 0; k < sent.size(); ++k)
    air.push_back({(k < 2 ? 11.0 : 12.0) + 2.5, sent[k]});
  for (double t = 13.0; t <= 22.0; t += 1.0) {
    for (const auto& [when, p] : air)
      if (when == t - 0.5)
        for (std::uint32_t i = 0; i < 5; ++i)
          if (i != p.sender) f[i].hear(when, p);
    for (std::uint32_t i = 0; i < 5; ++i) {
      const std::size_t m = f[i].d->mark();
      f[i].tick(t);
      for (const auto& p : f[i].radio(m, RadioKind::resolve)) air.push_back({t + 2.5, p});
    }
  }
  for (std::uint32_t i = 0; i < 5; ++i) {
    const KnownTarget* k = f[i].st().known.find(3);
    ASSERT_NE(k, nullptr);
    EXPECT_EQ(k->has(KnownTarget::kMine), i == 3) << "UAV " << i;
    EXPECT_EQ(f[i].st().engaged == 3, i == 3) << "UAV " << i;
  }
  // Decisions are announced by the lower id of the claimants each has heard, on what it knew
  // then (UAV 0 first names UAV 4, nearer than itself); they inform, they cannot make the
  // nearest claimant drop, and the last one names it.
  std::vector<RadioPayload> decisions;
  for (const auto& [when, p] : air)
    if (p.kind == RadioKind::resolve) decisions.push_back(p);
  ASSERT_GE(decisions.size(), 2u);
  EXPECT_EQ(decisions.front().sender, 0u);
  EXPECT_EQ(decisions.front().subject, 4u);
  EXPECT_EQ(decisions.back().subject, 3u);
}

TEST(UavSharing, AnAdvertisedTargetIsPurged) {
  const Scenario sc =
      make_scenario(small_params({"uav.strategy=sharing", "uav.count=2"}), 1, "test");
  Flying a = fly(sc, 0, {100'000.0, 60'000.0, 4'000.0}, 0.0);
  Flying b = fly(sc, 1, {104'000.0, 60'000.0, 4'000.0}, 0.0);
  const std::size_t ma = a.d->mark();
  a.d->deliver(10.5, sc.layout.sensor(0), report(10.0, {{3, 102'500.0, 75'000.0, 100.0}}));
  a.tick(11.0);
  b.hear(13.5, a.radio(ma, RadioKind::found).at(0));
  // UAV 1's radar sees it only now: it is someone else's.
  b.d->deliver(13.5, sc.layout.sensor(0), report(13.0, {{3, 102'500.0, 75'000.0, 100.0}}));
  const std::size_t mb = b.d->mark();
  b.tick(14.0);
  EXPECT_EQ(b.st().engaged, -1);
  EXPECT_TRUE(b.radio(mb, RadioKind::found).empty());
  EXPECT_TRUE(b.st().known.find(3)->has(KnownTarget::kPurged));
}

// Leader 0 sees targets 5 (near it) and 6; UAV 1 is much nearer to 6, UAV 2 far from both.
struct UavTeamCnp : ::testing::Test {
  std::vector<std::string> overrides;
  Scenario sc;
  Flying lead, near, far;
  ActorId sensor = 0;
  RadioPayload cfp;
  double value5 = 100.0, value6 = 100.0;

  explicit UavTeamCnp(std::vector<std::string> extra = {})
      : overrides(with_team(std::move(extra))),
        sc(make_scenario(small_params(overrides), 1, "test")),
        lead(fly(sc, 0, {100'000.0, 60'000.0, 4'000.0}, 0.0)),
        near(fly(sc, 1, {86'000.0, 80'000.0, 4'000.0}, 0.0)),
        far(fly(sc, 2, {130'000.0, 60'000.0, 4'000.0}, 0.0)),
        sensor(sc.layout.sensor(0)) {}
  static std::vector<std::string> with_team(std::vector<std::string> extra) {
    extra.insert(extra.begin(), {"uav.strategy=team", "uav.count=4"});
    return extra;
  }

  void SetUp() override {
    const std::size_t m = lead.d->mark();
    lead.d->deliver(
        10.5, sensor,
        report(10.0, {{5, 110'000.0, 60'000.0, value5}, {6, 88'000.0, 75'000.0, value6}}));
    lead.tick(11.0);
    const auto calls = lead.radio(m, RadioKind::cfp);
    ASSERT_EQ(calls.size(), 1u);
    cfp = calls[0];
  }
  // A bid as UAV `from` would send it: where it is, when (s from now) and where it is free.
  RadioPayload bid_from(std::uint32_t from, Vec2 at, double free_in, Vec2 free_at,
                        std::vector<std::uint32_t> targets) const {
    RadioPayload p;
    p.kind = RadioKind::bid;
    p.sender = from;
    p.dest = p.subject = 0;
    TargetInfo& me = p.items[p.count++];
    me.id = 0xFFFFFFFFu;
    me.x = static_cast<float>(at.x);
    me.y = static_cast<float>(at.y);
    me.vx = static_cast<float>(free_at.x);
    me.vy = static_cast<float>(free_at.y);
    me.cost = static_cast<float>(free_in);
    me.value = 4;
    for (std::uint32_t t : targets) p.items[p.count++].id = t;
    return p;
  }
  // The leader's awards after it heard `bids` and its bid window closed.
  std::vector<RadioPayload> awards_after(const std::vector<RadioPayload>& bids,
                                         RadioKind kind = RadioKind::award) {
    const std::size_t ml = lead.d->mark();
    for (const RadioPayload& b : bids) lead.hear(16.5, b);
    for (double t = 12.0; t <= 17.0; t += 1.0) lead.tick(t);  // bid window: 6 s
    return lead.radio(ml, kind);
  }
};

TEST_F(UavTeamCnp, TheLeaderAnnouncesBidsAreAwardedAndTheMemberSecedes) {
  EXPECT_EQ(lead.st().team.role, Role::leader);
  EXPECT_EQ(lead.st().engaged, 5);  // 100/10,000 beats 100/19,209: the leader keeps 5
  ASSERT_EQ(cfp.count, 2);          // 5 goes along as kept, 6 is up for bids
  EXPECT_EQ(cfp.items[0].id, 5u);
  EXPECT_LT(cfp.items[0].cost, 0.0f);
  EXPECT_EQ(cfp.items[1].id, 6u);
  EXPECT_EQ(cfp.items[1].cost, 0.0f);

  const std::size_t mn = near.d->mark(), mf = far.d->mark();
  near.hear(13.5, cfp);
  far.hear(13.5, cfp);
  near.tick(14.0);
  far.tick(14.0);
  const auto bn = near.radio(mn, RadioKind::bid), bf = far.radio(mf, RadioKind::bid);
  ASSERT_EQ(bn.size(), 1u);
  ASSERT_EQ(bf.size(), 1u);
  EXPECT_EQ(bn[0].dest, 0u);
  ASSERT_EQ(bn[0].count, 2);  // itself, then 6 (the kept target is not bid on)
  EXPECT_EQ(bn[0].items[0].id, 0xFFFFFFFFu);
  EXPECT_EQ(bn[0].items[0].cost, 0.0f);  // free now
  EXPECT_EQ(bn[0].items[1].id, 6u);
  EXPECT_EQ(near.st().engaged, -1);  // reserved for the leader's team meanwhile

  const auto awards = awards_after({bn[0], bf[0]});
  const auto rejects = lead.radio(0, RadioKind::reject);
  ASSERT_EQ(awards.size(), 1u);
  EXPECT_EQ(awards[0].dest, 1u);
  ASSERT_EQ(awards[0].count, 1);
  EXPECT_EQ(awards[0].items[0].id, 6u);
  EXPECT_EQ(awards[0].items[0].cost, 1.0f);  // one UAV sent
  ASSERT_EQ(rejects.size(), 1u);
  EXPECT_EQ(rejects[0].dest, 2u);
  EXPECT_EQ(lead.st().team.member_count, 1);
  EXPECT_EQ(lead.st().team.counts.awards, 1u);
  EXPECT_EQ(lead.st().team.counts.calls, 1u);

  // UAV 1 never saw 6 with its own radar: it serves it on the leader's word.
  near.hear(19.5, awards[0]);
  near.tick(20.0);
  EXPECT_EQ(near.st().team.role, Role::member);
  EXPECT_EQ(near.st().team.leader, 0u);
  EXPECT_EQ(near.st().engaged, 6);

  // The member finds another target on its way and reports it to its leader.
  std::size_t m = near.d->mark();
  near.d->deliver(20.5, sensor,
                  report(20.0, {{6, 88'000.0, 75'000.0, 100.0}, {7, 80'000.0, 90'000.0, 100.0}}));
  near.tick(21.0);
  const auto reports = near.radio(m, RadioKind::report);
  ASSERT_EQ(reports.size(), 1u);
  EXPECT_EQ(reports[0].dest, 0u);
  ASSERT_EQ(reports[0].count, 1);
  EXPECT_EQ(reports[0].items[0].id, 7u);
  EXPECT_EQ(near.st().engaged, 6);  // full commitment: it keeps its target
  lead.hear(23.5, reports[0]);
  const TeamState& t = lead.st().team;
  EXPECT_NE(std::find(t.pending.begin(), t.pending.begin() + t.pending_count, 7u),
            t.pending.begin() + t.pending_count);

  // Target 6 emptied: the member secedes.
  m = near.d->mark();
  near.d->deliver(21.5, sensor, report(21.0, {{6, 88'000.0, 75'000.0, 0.0}}));
  near.tick(22.0);
  const auto secedes = near.radio(m, RadioKind::secede);
  ASSERT_EQ(secedes.size(), 1u);
  EXPECT_EQ(secedes[0].dest, 0u);
  EXPECT_EQ(secedes[0].subject, 0u);  // done, not given back
  EXPECT_EQ(near.st().team.role, Role::none);
  EXPECT_EQ(near.st().engaged, -1);
  EXPECT_EQ(near.st().served, 1u);
  EXPECT_EQ(near.st().team.counts.secessions, 1u);
  lead.hear(24.5, secedes[0]);
  EXPECT_EQ(lead.st().team.member_count, 0);
}

// A busy UAV bids what it holds: the flight to its target and Pi/(d n) to consume it.
TEST_F(UavTeamCnp, ABusyUavBidsTheTimeUntilItIsFree) {
  // UAV 2 serves target 9 (12,000 ft ahead) as a team of one.
  far.d->deliver(11.5, sensor, report(11.0, {{9, 142'000.0, 60'000.0, 100.0}}));
  far.tick(12.0);
  ASSERT_EQ(far.st().engaged, 9);
  const std::size_t m = far.d->mark();
  far.hear(13.5, cfp);
  far.tick(14.0);
  const auto b = far.radio(m, RadioKind::bid);
  ASSERT_EQ(b.size(), 1u);  // busy UAVs bid too
  const TargetInfo& me = b[0].items[0];
  EXPECT_NEAR(me.cost, 12'000.0 / 150.0 + 100.0 / 5.0, 1.0);
  EXPECT_NEAR(me.vx, 142'000.0, 1.0);
  EXPECT_NEAR(me.vy, 60'000.0, 1.0);
  EXPECT_NEAR(me.x, 130'000.0, 200.0);
}

// UAV 1 is nearest to 6 but busy for 500 s; UAV 2 is free, 280 s away.
TEST_F(UavTeamCnp, TheQueueAwareAwardWeighsWhatABidderHolds) {
  const auto a =
      awards_after({bid_from(1, {88'000.0, 70'000.0}, 500.0, {88'000.0, 70'000.0}, {6}),
                    bid_from(2, {88'000.0, 117'000.0}, 0.0, {88'000.0, 117'000.0}, {6})});
  ASSERT_EQ(a.size(), 1u);
  EXPECT_EQ(a[0].dest, 2u);
}

struct UavTeamCnpDistance : UavTeamCnp {
  UavTeamCnpDistance() : UavTeamCnp({"team.award=\"distance\""}) {}
};
TEST_F(UavTeamCnpDistance, TheDistanceAwardGoesToTheNearest) {
  const auto a =
      awards_after({bid_from(1, {88'000.0, 70'000.0}, 500.0, {88'000.0, 70'000.0}, {6}),
                    bid_from(2, {88'000.0, 117'000.0}, 0.0, {88'000.0, 117'000.0}, {6})});
  ASSERT_EQ(a.size(), 1u);
  EXPECT_EQ(a[0].dest, 1u);
}

TEST_F(UavTeamCnp, ALeaderWithNoBidsServesItsTargetsItself) {
  for (double t = 12.0; t <= 17.0; t += 1.0) lead.tick(t);
  EXPECT_EQ(lead.st().team.cfp_deadline, -1.0);  // the call closed with no bids
  EXPECT_EQ(lead.st().team.held_count, 2);       // 6 stays with the leader
  // Its own target done, it takes the other.
  lead.d->deliver(17.5, sensor,
                  report(17.0, {{5, 110'000.0, 60'000.0, 0.0}, {6, 88'000.0, 75'000.0, 100.0}}));
  lead.tick(18.0);
  EXPECT_EQ(lead.st().engaged, 6);
  EXPECT_EQ(lead.st().team.role, Role::leader);
}

// By default the leader does not compete for what it offers; with team.leader_bids it does, at
// its queue-aware cost (its own target first).
struct UavTeamCnpLeaderBids : UavTeamCnp {
  UavTeamCnpLeaderBids() : UavTeamCnp({"team.leader_bids=true"}) {}
};
TEST_F(UavTeamCnpLeaderBids, TheLeaderCompetesAtItsQueueAwareCost) {
  // The leader: 10,000 ft to 5 (67 s) + 20 s + 19,209 ft from 5 to 6 (128 s) = 215 s.
  // UAV 1 (150 s) beats it; UAV 3 (300 s) does not.
  auto a = awards_after({bid_from(1, {88'000.0, 97'500.0}, 0.0, {88'000.0, 97'500.0}, {6})});
  ASSERT_EQ(a.size(), 1u);
  EXPECT_EQ(a[0].dest, 1u);
}
TEST_F(UavTeamCnpLeaderBids, TheLeaderKeepsWhatItReachesFirst) {
  auto a = awards_after({bid_from(3, {88'000.0, 120'000.0}, 0.0, {88'000.0, 120'000.0}, {6})});
  EXPECT_TRUE(a.empty());
  EXPECT_EQ(lead.st().team.held_count, 2);
  EXPECT_EQ(lead.radio(0, RadioKind::reject).size(), 1u);
}

// A target of value 10,000 (2,000 s for one UAV): a second UAV 40 s away halves that; a third,
// 300 s away, would save less than its flight.
struct UavTeamCnpSeveral : UavTeamCnp {
  UavTeamCnpSeveral() : UavTeamCnp({"team.max_uavs_per_target=3"}) {
    value5 = 1e6;  // still the leader's own
    value6 = 10'000.0;
  }
};
TEST_F(UavTeamCnpSeveral, TheLeaderSendsAsManyUavsAsPayForTheirFlight) {
  const auto a =
      awards_after({bid_from(1, {88'000.0, 80'400.0}, 0.0, {88'000.0, 80'400.0}, {6}),
                    bid_from(2, {88'000.0, 81'000.0}, 0.0, {88'000.0, 81'000.0}, {6}),
                    bid_from(3, {88'000.0, 120'000.0}, 0.0, {88'000.0, 120'000.0}, {6})});
  ASSERT_EQ(a.size(), 2u);
  EXPECT_EQ(a[0].dest, 1u);
  EXPECT_EQ(a[1].dest, 2u);
  for (const auto& p : a) EXPECT_EQ(p.items[0].cost, 2.0f);  // each knows two go
  EXPECT_EQ(lead.st().team.member_count, 2);
  // The same bids, one UAV per target (the default): only the nearest goes.
}
struct UavTeamCnpSeveralNoCount : UavTeamCnp {
  UavTeamCnpSeveralNoCount()
      : UavTeamCnp({"team.max_uavs_per_target=3", "targets.count_uavs=false"}) {
    value5 = 1e6;
    value6 = 10'000.0;
  }
};
TEST_F(UavTeamCnpSeveralNoCount, WithoutNjASecondUavSavesNothing) {
  const auto a = awards_after({bid_from(1, {88'000.0, 80'400.0}, 0.0, {88'000.0, 80'400.0}, {6}),
                               bid_from(2, {88'000.0, 81'000.0}, 0.0, {88'000.0, 81'000.0}, {6})});
  ASSERT_EQ(a.size(), 1u);
}

// Leveled commitment: 6 goes to UAV 2 (the only bidder, 297 s away); when a member becomes free
// the leader calls again with 6 reopened, and UAV 1 (36 s away) takes it over if it gains more
// than the penalty.
struct UavTeamCnpLeveled : UavTeamCnp {
  explicit UavTeamCnpLeveled(const char* penalty = "team.decommit_penalty=30")
      : UavTeamCnp({"team.commitment=\"leveled\"", penalty}) {}
  std::vector<RadioPayload> reopen_and_rebid(bool reopens = true) {
    const auto a =
        awards_after({bid_from(2, {130'000.0, 60'000.0}, 0.0, {130'000.0, 60'000.0}, {6})});
    EXPECT_EQ(a.size(), 1u);
    // Some member is free again (its target consumed).
    RadioPayload done;
    done.kind = RadioKind::secede;
    done.sender = 3;
    done.dest = 0;
    done.count = 1;
    done.items[0].id = 8;
    lead.hear(25.5, done);
    std::size_t m = lead.d->mark();
    for (double t = 26.0; t <= 27.0; t += 1.0) lead.tick(t);
    const auto calls = lead.radio(m, RadioKind::cfp);
    bool reopened = false;
    for (const auto& c : calls)
      for (std::uint8_t i = 0; i < c.count; ++i)
        reopened |= c.items[i].id == 6u && c.items[i].cost == -2.0f;
    // Not when no one could beat the holder by the penalty: 297 s away is less than 1,000 s.
    EXPECT_EQ(reopened, reopens);
    m = lead.d->mark();
    lead.hear(31.5, bid_from(1, {86'000.0, 80'000.0}, 0.0, {86'000.0, 80'000.0}, {6}));
    for (double t = 28.0; t <= 33.0; t += 1.0) lead.tick(t);
    return lead.radio(m, RadioKind::award);
  }
};
TEST_F(UavTeamCnpLeveled, AFreedMemberTriggersAReassignment) {
  const std::size_t m = lead.d->mark();
  const auto a = reopen_and_rebid();
  ASSERT_EQ(a.size(), 1u);
  EXPECT_EQ(a[0].dest, 1u);
  const auto revokes = lead.radio(m, RadioKind::revoke);
  ASSERT_EQ(revokes.size(), 1u);
  EXPECT_EQ(revokes[0].dest, 2u);
  EXPECT_EQ(lead.st().team.counts.reassignments, 1u);
  // The old holder drops it.
  far.hear(13.5, cfp);
  far.tick(14.0);
  far.hear(19.5, lead.radio(0, RadioKind::award)[0]);
  far.tick(20.0);
  ASSERT_EQ(far.st().engaged, 6);
  far.hear(35.5, revokes[0]);
  far.tick(36.0);
  EXPECT_EQ(far.st().engaged, -1);
  EXPECT_EQ(far.st().team.held_count, 0);
}
struct UavTeamCnpLeveledDear : UavTeamCnpLeveled {
  UavTeamCnpLeveledDear() : UavTeamCnpLeveled("team.decommit_penalty=1000") {}
};
TEST_F(UavTeamCnpLeveledDear, NoReassignmentWhenTheGainIsBelowThePenalty) {
  EXPECT_TRUE(reopen_and_rebid(false).empty());
  EXPECT_EQ(lead.st().team.counts.reassignments, 0u);
}

// A member holding 6 (44,600 ft away) finds 9 next to it: with leveled commitment it leaves 6
// to the team and serves 9; with full commitment it reports 9 and keeps 6.
void member_finds_better(UavTeamCnp& f) {
  const std::size_t mf = f.far.d->mark();
  f.far.hear(13.5, f.cfp);
  f.far.tick(14.0);
  const auto b = f.far.radio(mf, RadioKind::bid);
  ASSERT_EQ(b.size(), 1u);
  const auto a = f.awards_after({b[0]});
  ASSERT_EQ(a.size(), 1u);
  f.far.hear(19.5, a[0]);
  f.far.tick(20.0);
  ASSERT_EQ(f.far.st().engaged, 6);
  f.far.d->deliver(20.5, f.sensor, report(20.0, {{9, 131'000.0, 61'000.0, 100.0}}));
  f.far.tick(21.0);
}
TEST_F(UavTeamCnpLeveled, AMemberDecommitsForABetterTarget) {
  const std::size_t m = far.d->mark();
  member_finds_better(*this);
  EXPECT_EQ(far.st().engaged, 9);
  EXPECT_EQ(far.st().team.counts.decommits, 1u);
  const auto s = far.radio(m, RadioKind::secede);
  ASSERT_EQ(s.size(), 1u);
  EXPECT_EQ(s[0].subject, 1u);  // given back to the team
  EXPECT_EQ(s[0].items[0].id, 6u);
  lead.hear(23.5, s[0]);
  const TeamState& t = lead.st().team;
  EXPECT_EQ(t.member_count, 0);
  EXPECT_NE(std::find(t.pending.begin(), t.pending.begin() + t.pending_count, 6u),
            t.pending.begin() + t.pending_count);
}
TEST_F(UavTeamCnp, UnderFullCommitmentAMemberKeepsItsTarget) {
  const std::size_t m = far.d->mark();
  member_finds_better(*this);
  EXPECT_EQ(far.st().engaged, 6);
  EXPECT_EQ(far.st().team.counts.decommits, 0u);
  EXPECT_TRUE(far.radio(m, RadioKind::secede).empty());
  EXPECT_EQ(far.radio(m, RadioKind::report).size(), 1u);
}

// A reservation lasts team.managed_timeout (300 s) unless the leader renews it: a lost leader
// holds its targets no longer than that.
TEST_F(UavTeamCnp, ALostLeadersReservationsExpire) {
  far.hear(13.5, cfp);
  far.tick(14.0);
  for (double t : {100.0, 313.0}) {
    far.d->deliver(t - 0.5, sensor, report(t - 1.0, {{5, 110'000.0, 60'000.0, 100.0}}));
    far.tick(t);
    EXPECT_EQ(far.st().engaged, -1) << t;  // reserved for UAV 0's team
  }
  far.d->deliver(314.5, sensor, report(314.0, {{5, 110'000.0, 60'000.0, 100.0}}));
  far.tick(315.0);
  EXPECT_EQ(far.st().engaged, 5);
  EXPECT_EQ(far.st().team.role, Role::leader);  // a team of one
}

TEST_F(UavTeamCnp, ALateAwardIsDeclined) {
  far.hear(13.5, cfp);
  far.tick(14.0);
  RadioPayload award;
  award.kind = RadioKind::award;
  award.sender = 0;
  award.dest = 2;
  award.count = 1;
  award.items[0] = {6, 88'000.0f, 75'000.0f, 0.0f, 0.0f, 100.0f, 1.0f};
  const std::size_t m = far.d->mark();
  far.hear(30.5, award);  // award_timeout (8 s) after the bid
  far.tick(31.0);
  EXPECT_EQ(far.st().engaged, -1);
  EXPECT_EQ(far.st().team.counts.declines, 1u);
  ASSERT_EQ(far.radio(m, RadioKind::secede).size(), 1u);
}

TEST(UavTeamConfig, BadValuesNameTheKey) {
  for (const char* o : {"team.award=\"nearest\"", "team.commitment=\"partial\"",
                        "team.max_uavs_per_target=9", "team.decommit_penalty=-1"}) {
    const std::string key = std::string(o).substr(0, std::string(o).find('='));
    try {
      small_params({o});
      ADD_FAILURE() << o << " was accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  }
}

// Section 3.2.2.1: a UAV that meets another tells it what it knows.
TEST(UavExchange, NewNeighboursLearnEachOthersClaims) {
  const Scenario sc = make_scenario(
      small_params({"uav.strategy=sharing", "uav.count=2", "uav.exchange_on_meeting=true"}), 1,
      "test");
  Flying a = fly(sc, 0, {100'000.0, 60'000.0, 4'000.0}, 0.0);
  Flying b = fly(sc, 1, {120'000.0, 60'000.0, 4'000.0}, 0.0);
  const ActorId sensor = sc.layout.sensor(0);
  auto with_uav = [](SensorReport r, std::uint32_t uav, double x) {
    Contact& c = r.contacts[r.count++];
    c.kind = ObjectKind::uav;
    c.id = uav;
    c.x = static_cast<float>(x);
    c.y = 60'000.0f;
    return r;
  };
  // A claims 3 (B is far away); later its radar shows B for the first time.
  a.d->deliver(10.5, sensor, report(10.0, {{3, 95'000.0, 70'000.0, 100.0}}));
  a.tick(11.0);
  std::size_t m = a.d->mark();
  a.d->deliver(11.5, sensor,
               with_uav(report(11.0, {{3, 95'000.0, 70'000.0, 100.0}}), 1, 120'000.0));
  a.tick(12.0);
  const auto ex = a.radio(m, RadioKind::exchange);
  ASSERT_EQ(ex.size(), 1u);
  EXPECT_EQ(ex[0].dest, 1u);
  ASSERT_EQ(ex[0].count, 1);
  EXPECT_EQ(ex[0].items[0].id, 3u);
  EXPECT_EQ(ex[0].items[0].cost, 0.0f);  // claimed by UAV 0
  // B still in the next picture: not new, nothing more to say.
  m = a.d->mark();
  a.d->deliver(12.5, sensor,
               with_uav(report(12.0, {{3, 95'000.0, 70'000.0, 100.0}}), 1, 119'000.0));
  a.tick(13.0);
  EXPECT_TRUE(a.radio(m, RadioKind::exchange).empty());
  // B had never heard of 3; now it knows 3 is A's, and will not claim it when it sees it.
  b.hear(14.5, ex[0]);
  const KnownTarget* k = b.st().known.find(3);
  ASSERT_NE(k, nullptr);
  EXPECT_TRUE(k->has(KnownTarget::kPurged));
  const std::size_t mb = b.d->mark();
  b.d->deliver(15.5, sensor, report(15.0, {{3, 95'000.0, 70'000.0, 100.0}}));
  b.tick(16.0);
  EXPECT_TRUE(b.radio(mb, RadioKind::found).empty());
  EXPECT_EQ(b.st().engaged, -1);
}

TEST(UavExchange, OffByDefault) {
  const Scenario sc =
      make_scenario(small_params({"uav.strategy=sharing", "uav.count=2"}), 1, "test");
  Flying a = fly(sc, 0, {100'000.0, 60'000.0, 4'000.0}, 0.0);
  SensorReport r = report(10.0, {{3, 95'000.0, 70'000.0, 100.0}});
  Contact& c = r.contacts[r.count++];
  c.kind = ObjectKind::uav;
  c.id = 1;
  a.d->deliver(10.5, sc.layout.sensor(0), r);
  a.tick(11.0);
  EXPECT_TRUE(a.radio(0, RadioKind::exchange).empty());
}

TEST(UavSelfInterested, SeveralUavsPileOnOneTarget) {
  const Scenario sc =
      make_scenario(small_params({"uav.strategy=self-interested", "uav.count=2"}), 1, "test");
  Flying a = fly(sc, 0, {100'000.0, 60'000.0, 4'000.0}, 0.0);
  Flying b = fly(sc, 1, {104'000.0, 60'000.0, 4'000.0}, 0.0);
  for (Flying* f : {&a, &b}) {
    f->d->deliver(
        10.5, sc.layout.sensor(0),
        report(10.0, {{3, 102'500.0, 75'000.0, 100.0}, {4, 150'000.0, 150'000.0, 100.0}}));
    f->tick(11.0);
    EXPECT_EQ(f->st().engaged, 3);
    EXPECT_TRUE(f->d->sent_since<RadioSend>(0).empty());  // it tells no one
  }
}

}  // namespace
