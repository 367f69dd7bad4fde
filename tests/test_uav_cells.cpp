// The Active Broker's range delivery, the Sensor Simulator's reports across cell boundaries,
// consumption by several UAVs, and the ABS's runway sequencing.
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <set>
#include <vector>

#include "test_uav_support.hpp"
#include "uav/actors/abs.hpp"
#include "uav/actors/broker.hpp"
#include "uav/actors/sensor.hpp"
#include "uav/actors/target.hpp"

namespace {

using namespace uavtest;

struct Delivered : DeliverOutputs {
  void deliver(std::uint32_t uav, const RadioPayload& p) override { got.push_back({uav, p.seq}); }
  std::vector<std::pair<std::uint32_t, std::uint32_t>> got;  // (receiver, sender's seq)
};

RadioSend request(std::uint32_t sender, std::uint32_t seq, Vec3 at,
                  std::uint32_t dest = kBroadcast) {
  RadioSend r;
  r.sender_pos = at;
  r.range = 50'000.0;
  r.payload.sender = sender;
  r.payload.seq = seq;
  r.payload.dest = dest;
  return r;
}

TEST(UavBroker, DeliversToTheUavsInRadioRangeOnly) {
  std::vector<BrokerRegistration> homes = {
      {3, 0, {49'700.0, 0.0, 10'000.0}},  // 49,700 ft away horizontally but 50,060 ft in 3D: out
      {1, 0, {30'000.0, 0.0, 4'000.0}},   // in
      {2, 0, {60'000.0, 0.0, 4'000.0}},   // out
      {4, 0, {0.0, -49'900.0, 4'000.0}},  // in, just
      {0, 0, {0.0, 0.0, 4'000.0}},        // the sender itself: never
  };
  // Requests arrive in any order; they are handled by (sender, seq).
  std::vector<RadioSend> reqs = {request(0, 7, {0, 0, 4'000.0}, 2), request(0, 6, {0, 0, 4'000.0}),
                                 request(0, 8, {0, 0, 4'000.0}, 4)};
  DeliverScratch scratch;
  Delivered out;
  deliver(homes, reqs, 50'000.0, scratch, out);
  const std::vector<std::pair<std::uint32_t, std::uint32_t>> want = {{1, 6}, {4, 6}, {4, 8}};
  EXPECT_EQ(out.got, want);  // the unicast to 2 (out of range) is lost
}

// A whole flush of the Sensor Simulator, split into cells or not: for every UAV, its report.
struct Reports : SenseOutputs {
  void report(std::uint32_t uav, const SensorReport& r) override {
    auto& v = by_uav[uav];
    ++count[uav];
    for (std::uint16_t i = 0; i < r.count; ++i) v.push_back({r.contacts[i].kind, r.contacts[i].id});
    dropped[uav] += r.dropped;
  }
  void target(std::uint32_t t, const TargetUpdate& u) override { updates[t] = u; }
  void collision(const CollisionRecord& c) override { collisions.push_back(c); }
  std::map<std::uint32_t, std::vector<std::pair<ObjectKind, std::uint32_t>>> by_uav;
  std::map<std::uint32_t, int> count, dropped;
  std::map<std::uint32_t, TargetUpdate> updates;
  std::vector<CollisionRecord> collisions;
};

Registration reg(ObjectKind kind, std::uint32_t id, Vec3 pos) {
  Registration r;
  r.kind = kind;
  r.id = id;
  r.pos = pos;
  r.value = kind == ObjectKind::target ? 100.0f : 0.0f;
  return r;
}

Reports flush_all(const Scenario& sc, const std::vector<Registration>& objects) {
  std::vector<std::vector<Registration>> per_cell(sc.sensor_grid.count());
  for (Registration r : objects)
    for_each_cell_and_home(sc.sensor_grid, xy(r.pos), sc.p.sensor.radar_range,
                           [&](std::uint32_t c, bool home) {
                             r.flags = home ? Registration::kHome : 0;
                             per_cell[c].push_back(r);
                           });
  Reports out;
  SenseScratch scratch;
  for (const auto& regs : per_cell) sense(sc, {}, regs, 10.0, scratch, out);
  return out;
}

TEST(UavSensor, ReportsObjectsInRangeAcrossCellBoundaries) {
  const Params one = small_params();
  const Params four = small_params({"sensor.cells=[2,2]"});
  const Scenario sc1 = make_scenario(one, 1, "test"), sc4 = make_scenario(four, 1, "test");
  // The 2x2 grid over 200,000 x 160,000 ft meets at (100,000, 80,000). UAV 0 sits just left of
  // the vertical boundary; the targets lie around it, some across the boundaries.
  const double x = 99'000.0, y = 79'000.0;
  const std::vector<Registration> objects = {
      reg(ObjectKind::uav, 0, {x, y, 4'000.0}),
      reg(ObjectKind::target, 1, {x + 20'000.0, y, 0.0}),           // other cell, in range
      reg(ObjectKind::target, 2, {x + 1'000.0, y + 2'000.0, 0.0}),  // diagonal cell, in range
      reg(ObjectKind::target, 3, {x + 24'600.0, y, 0.0}),           // 24,924 ft (3D): in
      reg(ObjectKind::target, 4, {x + 24'800.0, y, 0.0}),           // 25,121 ft (3D): out
      reg(ObjectKind::target, 5, {x - 10'000.0, y, 0.0}),           // own cell
      reg(ObjectKind::uav, 6, {x + 3'000.0, y + 3'000.0, 4'000.0}),
  };
  const Reports r1 = flush_all(sc1, objects), r4 = flush_all(sc4, objects);
  EXPECT_EQ(r1.count.at(0), 1);
  EXPECT_EQ(r4.count.at(0), 1);  // one report per UAV: from its own cell only
  const std::vector<std::pair<ObjectKind, std::uint32_t>> want = {{ObjectKind::target, 2},
                                                                  {ObjectKind::target, 5},
                                                                  {ObjectKind::target, 1},
                                                                  {ObjectKind::target, 3},
                                                                  {ObjectKind::uav, 6}};
  EXPECT_EQ(r1.by_uav.at(0), want);  // targets by distance, UAVs after them
  EXPECT_EQ(r4.by_uav.at(0), want);
  EXPECT_EQ(r4.by_uav.at(6), r1.by_uav.at(6));
}

TEST(UavSensor, CapsAReportAndCountsWhatItDropped) {
  const Scenario sc = make_scenario(small_params(), 1, "test");
  std::vector<Registration> objects = {reg(ObjectKind::uav, 0, {100'000.0, 80'000.0, 4'000.0})};
  for (std::uint32_t i = 1; i <= 70; ++i)
    objects.push_back(reg(ObjectKind::uav, i, {100'000.0 + 100.0 * i, 80'000.0, 4'000.0}));
  objects.push_back(reg(ObjectKind::target, 0, {110'000.0, 85'000.0, 0.0}));
  const Reports r = flush_all(sc, objects);
  ASSERT_EQ(r.by_uav.at(0).size(), kMaxContacts);
  EXPECT_EQ(r.dropped.at(0), 71 - static_cast<int>(kMaxContacts));
  EXPECT_EQ(r.by_uav.at(0).front().first, ObjectKind::target);  // far, but before any UAV
}

TEST(UavSensor, CountsEveryUavInConsumptionRange) {
  const Scenario sc = make_scenario(small_params(), 1, "test");
  const Vec3 t{100'000.0, 80'000.0, 0.0};
  Registration target = reg(ObjectKind::target, 3, t);
  const std::vector<Registration> objects = {
      target,
      reg(ObjectKind::uav, 4, {t.x + 900.0, t.y, 4'000.0}),  // horizontal distance counts
      reg(ObjectKind::uav, 2, {t.x - 500.0, t.y + 500.0, 4'000.0}),
      reg(ObjectKind::uav, 7, {t.x, t.y - 999.0, 4'000.0}),
      reg(ObjectKind::uav, 1, {t.x + 1'500.0, t.y, 4'000.0}),  // near, not in range
  };
  const Reports r = flush_all(sc, objects);
  const TargetUpdate& u = r.updates.at(3);
  EXPECT_EQ(u.in_range, 3u);
  ASSERT_EQ(u.server_count, 3);
  EXPECT_EQ((std::vector<std::uint32_t>{u.servers[0], u.servers[1], u.servers[2]}),
            (std::vector<std::uint32_t>{2, 4, 7}));
  EXPECT_TRUE(u.detected);
  EXPECT_EQ(u.finder, 2u);  // the nearest radar that sees it

  // The target applies Pi(t+1) = max{Pi(t) - d n(t), 0}: 3 UAVs take 15 a second...
  for (bool count_uavs : {true, false}) {
    const Scenario s = make_scenario(
        small_params({std::string("targets.count_uavs=") + (count_uavs ? "true" : "false")}), 1,
        "test");
    TargetActor actor(s, 3);
    actor.id_ = s.layout.target(3);
    Driver d(actor, s.layout.actors());
    d.init();
    d.deliver(11.5, s.layout.sensor(0), u);
    EXPECT_DOUBLE_EQ(actor.state.value, count_uavs ? 85.0 : 95.0);
    d.deliver(12.5, s.layout.sensor(0), u);
    EXPECT_DOUBLE_EQ(actor.state.value, count_uavs ? 70.0 : 90.0);
    EXPECT_TRUE(actor.state.found);
  }
}

TEST(UavAbs, SequencesTakeoffsAndLandingsOnOneRunway) {
  EXPECT_DOUBLE_EQ(runway_slot(3.0, 0.0, 1.0), 3.0);
  EXPECT_DOUBLE_EQ(runway_slot(3.0, 13.0, 1.0), 13.0);
  EXPECT_DOUBLE_EQ(runway_slot(3.0, 12.4, 1.0), 13.0);  // slots fall on whole slices
  const Scenario sc = make_scenario(small_params(), 1, "test");
  AbsActor abs(sc);
  abs.id_ = sc.layout.abs();
  Driver d(abs, sc.layout.actors());
  for (std::uint32_t i = 0; i < 3; ++i) d.deliver(3.0, sc.layout.uav(i), TakeoffRequest{i, 0});
  d.deliver(15.0, sc.layout.uav(5), LandingRequest{5, 0});
  d.deliver(50.0, sc.layout.uav(6), LandingRequest{6, 0});
  const auto& sent = d.engine().sent;
  ASSERT_EQ(sent.size(), 5u);
  // Clearances arrive one slice after the slot: slots 3, 13, 23 for the take-offs, then the
  // landing waits for the runway (33), and a later one gets it at once.
  const std::vector<double> arrive = {4.0, 14.0, 24.0, 34.0, 51.0};
  const std::vector<double> at = {3.0, 3.0, 3.0, 15.0, 50.0};
  for (std::size_t i = 0; i < sent.size(); ++i) EXPECT_DOUBLE_EQ(at[i] + sent[i].delay, arrive[i]);
  EXPECT_EQ(sent[3].type, kLandingClearMsg);
}

TEST(UavAbs, UavsTakeOffSeparatedAndTheirWaitCounts) {
  const RunOutput r = run_config(small_config({"metrics.mnt=1", "output.trajectory=false"}));
  std::istringstream csv(r.files.at("uavs.csv"));
  std::string line;
  std::getline(csv, line);
  std::vector<double> takeoff;
  while (std::getline(csv, line)) {
    std::vector<std::string> f;
    std::stringstream ls(line);
    for (std::string x; std::getline(ls, x, ',');) f.push_back(x);
    const double request = std::stod(f[2]), off = std::stod(f[3]), landed = std::stod(f[5]);
    EXPECT_DOUBLE_EQ(std::stod(f[6]), landed - request);  // NT runs from the clearance request
    takeoff.push_back(off);
  }
  ASSERT_EQ(takeoff.size(), 10u);
  std::sort(takeoff.begin(), takeoff.end());
  for (std::size_t i = 1; i < takeoff.size(); ++i)
    EXPECT_DOUBLE_EQ(takeoff[i] - takeoff[i - 1], 10.0);
}

}  // namespace
