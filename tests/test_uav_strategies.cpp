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
  Scenario sc = make_scenario(small_params({"uav.strategy=team", "uav.count=3"}), 1, "test");
  Flying lead = fly(sc, 0, {100'000.0, 60'000.0, 4'000.0}, 0.0);
  Flying near = fly(sc, 1, {86'000.0, 80'000.0, 4'000.0}, 0.0);
  Flying far = fly(sc, 2, {130'000.0, 60'000.0, 4'000.0}, 0.0);
  ActorId sensor = sc.layout.sensor(0);
  RadioPayload cfp;

  void SetUp() override {
    const std::size_t m = lead.d->mark();
    lead.d->deliver(
        10.5, sensor,
        report(10.0, {{5, 110'000.0, 60'000.0, 100.0}, {6, 88'000.0, 75'000.0, 100.0}}));
    lead.tick(11.0);
    const auto calls = lead.radio(m, RadioKind::cfp);
    ASSERT_EQ(calls.size(), 1u);
    cfp = calls[0];
  }
};

TEST_F(UavTeamCnp, TheLeaderAnnouncesBidsAreAwardedAndTheMemberSecedes) {
  EXPECT_EQ(lead.st().team.role, Role::leader);
  EXPECT_EQ(lead.st().engaged, 5);  // 100/10,000 beats 100/19,209: the leader keeps 5
  ASSERT_EQ(cfp.count, 2);          // 5 goes along as kept, 6 is up for bids
  EXPECT_EQ(cfp.items[0].id, 5u);
  EXPECT_LT(cfp.items[0].cost, 0.0f);
  EXPECT_EQ(cfp.items[1].id, 6u);

  const std::size_t mn = near.d->mark(), mf = far.d->mark();
  near.hear(13.5, cfp);
  far.hear(13.5, cfp);
  near.tick(14.0);
  far.tick(14.0);
  const auto bn = near.radio(mn, RadioKind::bid), bf = far.radio(mf, RadioKind::bid);
  ASSERT_EQ(bn.size(), 1u);
  ASSERT_EQ(bf.size(), 1u);
  EXPECT_EQ(bn[0].dest, 0u);
  ASSERT_EQ(bn[0].count, 1);  // the kept target is not bid on
  EXPECT_EQ(bn[0].items[0].id, 6u);
  EXPECT_NEAR(bn[0].items[0].cost, 5'385.0 / 150.0, 2.0);  // the flight time there
  EXPECT_EQ(near.st().engaged, -1);  // reserved for the leader's team meanwhile

  const std::size_t ml = lead.d->mark();
  lead.hear(16.5, bn[0]);
  lead.hear(16.5, bf[0]);
  for (double t = 12.0; t <= 17.0; t += 1.0) lead.tick(t);  // bid window: 6 s
  const auto awards = lead.radio(ml, RadioKind::award);
  const auto rejects = lead.radio(ml, RadioKind::reject);
  ASSERT_EQ(awards.size(), 1u);
  EXPECT_EQ(awards[0].dest, 1u);
  EXPECT_EQ(awards[0].items[0].id, 6u);
  ASSERT_EQ(rejects.size(), 1u);
  EXPECT_EQ(rejects[0].dest, 2u);
  EXPECT_EQ(lead.st().team.member_count, 1);

  near.hear(19.5, awards[0]);
  near.tick(20.0);
  EXPECT_EQ(near.st().team.role, Role::member);
  EXPECT_EQ(near.st().team.leader, 0u);
  EXPECT_EQ(near.st().engaged, 6);
  far.hear(19.5, rejects[0]);
  far.tick(20.0);
  EXPECT_FALSE(far.st().team.bid_pending);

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
  EXPECT_EQ(near.st().team.role, Role::none);
  EXPECT_EQ(near.st().engaged, -1);
  EXPECT_EQ(near.st().served, 1u);
  lead.hear(24.5, secedes[0]);
  EXPECT_EQ(lead.st().team.member_count, 0);
}

TEST_F(UavTeamCnp, ABidderWhoseLeaderIsOutOfRangeTimesOut) {
  const std::size_t m = far.d->mark();
  far.hear(13.5, cfp);
  far.tick(14.0);
  ASSERT_EQ(far.radio(m, RadioKind::bid).size(), 1u);
  EXPECT_TRUE(far.st().team.bid_pending);
  // No award, no reject ever comes; award_timeout (8 s) after the bid it is free again.
  for (double t = 15.0; t <= 22.0; t += 1.0) far.tick(t);
  EXPECT_TRUE(far.st().team.bid_pending);
  far.tick(23.0);
  EXPECT_FALSE(far.st().team.bid_pending);
  // ... and serves what it finds itself (a team of one).
  far.d->deliver(23.5, sensor, report(23.0, {{9, 140'000.0, 62'000.0, 100.0}}));
  far.tick(24.0);
  EXPECT_EQ(far.st().engaged, 9);
}

TEST_F(UavTeamCnp, ALeaderWithNoBidsServesItsTargetsItself) {
  for (double t = 12.0; t <= 17.0; t += 1.0) lead.tick(t);
  EXPECT_EQ(lead.st().team.cfp_deadline, -1.0);  // the call closed with no bids
  // Its own target done, it takes the pending one.
  lead.d->deliver(17.5, sensor,
                  report(17.0, {{5, 110'000.0, 60'000.0, 0.0}, {6, 88'000.0, 75'000.0, 100.0}}));
  lead.tick(18.0);
  EXPECT_EQ(lead.st().engaged, 6);
  EXPECT_EQ(lead.st().team.role, Role::leader);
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
