// Whole missions: the paper's scenario completes without collisions, and a tower on a UAV's
// route is flown around.
#include <gtest/gtest.h>

#include "test_uav_support.hpp"

namespace {

using namespace uavtest;

TEST(UavScenario, PaperScenarioCompletesWithoutCollisions) {
  Config c = Config::load(std::string(UAVWARP_SOURCE_DIR) + "/configs/paper.toml");
  c.set("output.trajectory=false");
  const RunOutput r = run_config(std::move(c), false);
  const Metrics& m = r.metrics;
  EXPECT_EQ(m.uavs, 50u);
  EXPECT_EQ(m.targets, 50u);
  EXPECT_EQ(m.uavs_landed, 50u);
  EXPECT_EQ(m.targets_emptied, 50u);
  EXPECT_DOUBLE_EQ(m.utility_total, 50 * 100.0);
  EXPECT_EQ(m.collisions, 0u);
  EXPECT_EQ(m.contacts_dropped, 0u);
  EXPECT_TRUE(m.mnt_measured);
  EXPECT_GT(m.asc, 0.0);
  // The trajectory at one frame per second stays far below 100 MB.
  const double frame = 8 + 50 * 28 + 50 * 16 + 14 * 16;
  EXPECT_LT(frame * (m.mission_end + 1), 100e6);
}

TEST(UavScenario, ATowerOnTheRouteIsFlownAround) {
  // One UAV, nothing else, and then a 10,000 ft tower of 2,000 ft radius on its first leg.
  const std::vector<std::string> base = {"uav.count=1",        "targets.count=0",
                                         "obstacles.towers=0", "obstacles.aircraft=0",
                                         "metrics.mnt=1",      "output.trajectory=false"};
  const RunOutput clear = run_config(small_config(base), false);
  const Scenario sc = make_scenario(small_params(base), 7, "test");
  const Vec2 from = sc.bases[0], to = sc.routes[0][0];
  std::vector<std::string> with = base;
  char tower[128];
  std::snprintf(tower, sizeof tower, "obstacles.tower_list=[%.1f, %.1f, 2000.0, 10000.0]",
                (from.x + to.x) / 2, (from.y + to.y) / 2);
  with.push_back(tower);
  const RunOutput blocked = run_config(small_config(with), false);
  EXPECT_EQ(clear.metrics.collisions, 0u);
  EXPECT_EQ(blocked.metrics.collisions, 0u);
  EXPECT_EQ(blocked.metrics.uavs_landed, 1u);
  EXPECT_GT(blocked.metrics.nt_mean, clear.metrics.nt_mean);  // the detour costs time
  EXPECT_LT(blocked.metrics.nt_mean, clear.metrics.nt_mean + 120.0);
}

}  // namespace

namespace {

// A paced run (run.realtime) commits what an unpaced one does (fingerprint, metrics), and its
// target-free twin (Model::prepare) is a measurement that is not paced: paced, it would take at
// least its span / factor of wall time, 3 s here.
TEST(UavScenario, APacedRunGivesTheUnpacedResultsAndItsTwinIsNotPaced) {
  constexpr double kFactor = 10.0, kSpan = 30.0;
  const std::vector<std::string> keys = {"run.end_time=30", "kernel.mode=\"optimistic\"",
                                         "kernel.threads=2"};
  const RunOutput unpaced = run_config(small_config(keys), false);
  Config c = small_config(keys);
  c.set("run.realtime=10");
  RunOptions o = read_run_options(c);
  ASSERT_EQ(o.realtime, kFactor);
  auto made = models::make_model(c, o);
  auto& model = dynamic_cast<UavModel&>(*made);
  model.prepare(o);
  EXPECT_LT(model.auxiliary_wall_seconds(), kSpan / kFactor);
  const RunStats s = run(model, o);
  EXPECT_EQ(s.fingerprint, unpaced.stats.fingerprint);
  EXPECT_EQ(s.realtime, kFactor);
  EXPECT_GE(s.wall_seconds, 0.9 * kSpan / kFactor);  // the last slice may end just before 30
  EXPECT_EQ(metrics_json(model.metrics()), metrics_json(unpaced.metrics));
}

}  // namespace
