// The UAV model's building blocks: the paper's value functions, the kinematics, the routes.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "uav/common/value.hpp"
#include "uav/modules/kinematics.hpp"
#include "uav/scenario/routes.hpp"

namespace {

using namespace uavwarp::uav;

TEST(UavValue, TargetValueFallsByDTimesUavsInRange) {
  EXPECT_DOUBLE_EQ(next_value(100.0, 5.0, 3, true, 1.0), 85.0);
  EXPECT_DOUBLE_EQ(next_value(100.0, 5.0, 1, true, 1.0), 95.0);
  EXPECT_DOUBLE_EQ(next_value(100.0, 5.0, 0, true, 1.0), 100.0);
  EXPECT_DOUBLE_EQ(next_value(3.0, 5.0, 1, true, 1.0), 0.0);  // never below 0
  EXPECT_DOUBLE_EQ(next_value(100.0, 5.0, 2, true, 0.5), 95.0);
  EXPECT_DOUBLE_EQ(utility(100.0, 85.0), 15.0);
}

TEST(UavValue, WithoutNjAnyNumberOfUavsConsumesAsOne) {
  EXPECT_DOUBLE_EQ(next_value(100.0, 5.0, 3, false, 1.0), 95.0);
  EXPECT_DOUBLE_EQ(next_value(100.0, 5.0, 1, false, 1.0), 95.0);
  EXPECT_DOUBLE_EQ(next_value(100.0, 5.0, 0, false, 1.0), 100.0);
}

TEST(UavValue, AttractiveForceChoosesValueOverDistance) {
  // 100/10000 = 0.010 < 50/4000 = 0.0125: the nearer, poorer target wins.
  const std::vector<Candidate> c = {{1, 100.0, 10'000.0}, {2, 50.0, 4'000.0}, {3, 0.0, 1.0}};
  EXPECT_EQ(select_target(c), 1);
  // An emptied target never wins, however close.
  const std::vector<Candidate> empty = {{3, 0.0, 1.0}};
  EXPECT_EQ(select_target(empty), -1);
  // Ties go to the lower id, whatever the order.
  const std::vector<Candidate> tie = {{9, 100.0, 5'000.0}, {4, 100.0, 5'000.0}};
  EXPECT_EQ(tie[static_cast<std::size_t>(select_target(tie))].id, 4u);
  // On top of a target: the distance is floored, no division by zero.
  const std::vector<Candidate> on_top = {{1, 10.0, 0.0}, {2, 100.0, 50.0}};
  EXPECT_EQ(select_target(on_top), 0);
}

Limits uav_limits() {
  return {150.0, 15.0 * std::numbers::pi / 180.0, 30.0, 1'000.0, 8'000.0};
}

TEST(UavKinematics, TurnRateAndSpeedAreBounded) {
  const Limits lim = uav_limits();
  Pose p{{0.0, 0.0, 4'000.0}, 0.0};
  for (int i = 0; i < 40; ++i) {
    const Pose before = p;
    step_toward(p, {-50'000.0, 1.0}, 4'000.0, lim, 1.0);  // a waypoint behind: turn around
    EXPECT_LE(std::abs(wrap_angle(p.heading - before.heading)), lim.turn_rate + 1e-12);
    EXPECT_LE(dist2d(p.pos, before.pos), lim.speed + 1e-9);
    EXPECT_GE(dist2d(p.pos, before.pos), lim.speed * 0.99);
  }
  // 180 degrees at 15 deg/s takes 12 s; after 40 s it flies toward the waypoint.
  EXPECT_NEAR(std::abs(wrap_angle(p.heading - std::atan2(1.0 - p.pos.y, -50'000.0 - p.pos.x))), 0.0,
              1e-3);
}

TEST(UavKinematics, ArrivesAtAWaypointAndClimbsAtTheClimbRate) {
  const Limits lim = uav_limits();
  Pose p{{0.0, 0.0, 0.0}, std::numbers::pi / 2};  // on the runway, pointing north
  const Vec2 wp{30'000.0, 20'000.0};
  int steps = 0;
  double prev_z = 0.0;
  while (!arrived(p, wp, 1'500.0) && steps < 1'000) {
    step_toward(p, wp, 4'000.0, lim, 1.0);
    EXPECT_LE(p.pos.z - prev_z, lim.climb_rate + 1e-9);
    EXPECT_LE(p.pos.z, 4'000.0);
    prev_z = p.pos.z;
    ++steps;
  }
  const double straight = (std::hypot(30'000.0, 20'000.0) - 1'500.0) / lim.speed;
  EXPECT_GE(steps, straight - 1);
  EXPECT_LE(steps, straight + 10);  // the initial turn costs a few seconds
  EXPECT_DOUBLE_EQ(p.pos.z, 4'000.0);
}

TEST(UavKinematics, OrbitStaysWithinConsumptionRange) {
  const Limits lim = uav_limits();
  Pose p{{20'000.0, -15'000.0, 4'000.0}, 0.0};
  const Vec2 target{0.0, 0.0};
  for (int i = 0; i < 300; ++i) step_toward(p, orbit_steer(p, target, 700.0), 4'000.0, lim, 1.0);
  for (int i = 0; i < 300; ++i) {
    step_toward(p, orbit_steer(p, target, 700.0), 4'000.0, lim, 1.0);
    EXPECT_LE(dist2d(xy(p.pos), target), 1'000.0) << "step " << i;
  }
}

TEST(UavRoutes, SegmentsSplitOneSweepEvenly) {
  const Rect mission{300'000.0, 150'000.0, 700'000.0, 650'000.0};
  const auto routes = sweep_routes(mission, RouteKind::segments, 40'000.0, 7);
  ASSERT_EQ(routes.size(), 7u);
  std::vector<double> lengths;
  for (std::size_t i = 0; i < routes.size(); ++i) {
    double len = 0;
    for (std::size_t k = 0; k + 1 < routes[i].size(); ++k)
      len += dist2d(routes[i][k], routes[i][k + 1]);
    lengths.push_back(len);
    if (i > 0) {
      EXPECT_LT(dist2d(routes[i - 1].back(), routes[i].front()), 1e-6);
    }
    for (const Vec2& q : routes[i]) EXPECT_TRUE(mission.contains(q));
  }
  for (double len : lengths) EXPECT_NEAR(len, lengths[0], 1.0);
  // 10 lanes of 500,000 ft and 9 turns of 40,000 ft.
  EXPECT_NEAR(lengths[0] * 7, 10 * 500'000.0 + 9 * 40'000.0, 10.0);
}

TEST(UavRoutes, StripsGiveEachUavItsOwnBoustrophedon) {
  const Rect mission{0.0, 0.0, 160'000.0, 100'000.0};
  const auto routes = sweep_routes(mission, RouteKind::strips, 40'000.0, 2);
  ASSERT_EQ(routes.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(routes[i].size(), 4u);  // two lanes of 40,000 ft in an 80,000 ft strip
    for (const Vec2& q : routes[i]) {
      EXPECT_GE(q.x, i * 80'000.0);
      EXPECT_LE(q.x, (i + 1) * 80'000.0);
    }
  }
}

}  // namespace
