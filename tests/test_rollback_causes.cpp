// RunStats::rollback_causes: every primary and secondary rollback is attributed to exactly one
// message type, named by the model. The skewed harness makes the rollbacks deterministic, so the
// checks cannot pass vacuously on a machine where real threads happen not to roll back.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <set>
#include <string>

#include "test_support.hpp"
#include "test_uav_support.hpp"

namespace uwtest {
namespace {

struct Sums {
  std::uint64_t primary = 0, secondary = 0;
};

Sums sum(const RunStats& s) {
  Sums t;
  for (const auto& c : s.rollback_causes) {
    t.primary += c.primary;
    t.secondary += c.secondary;
  }
  return t;
}

TEST(RollbackCauses, PholdSumsMatchTheRollbackCountersAndNameThePing) {
  phold::Params p;
  p.actors = 64;
  p.remote = 0.5;
  p.lookahead = 0.1;
  std::uint64_t primary = 0, secondary = 0;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    for (unsigned chi : {1u, 4u}) {
      SCOPED_TRACE("seed " + std::to_string(seed) + " chi " + std::to_string(chi));
      const auto r = run_phold_skewed(p, options(Mode::optimistic, 2, 8, 20.0, seed, chi), {16, 3});
      ASSERT_TRUE(r.finished);
      const RunStats& s = r.stats;
      ASSERT_GT(s.rollbacks, 0u);
      const Sums t = sum(s);
      EXPECT_EQ(t.primary, s.primary_rollbacks);
      EXPECT_EQ(t.secondary, s.secondary_rollbacks);
      ASSERT_EQ(s.rollback_causes.size(), 1u);  // PHOLD has one message type
      EXPECT_EQ(s.rollback_causes[0].type, "ping");
      primary += s.primary_rollbacks;
      secondary += s.secondary_rollbacks;
    }
  }
  EXPECT_GT(primary, 0u);
  EXPECT_GT(secondary, 0u);  // otherwise the secondary attribution went untested
}

TEST(RollbackCauses, RealThreadsSumsMatch) {
  phold::Params p;
  p.actors = 64;
  p.remote = 1.0;
  p.lookahead = 0.0;
  auto o = options(Mode::optimistic, 2, 16, 20.0, 1);
  o.gvt_interval = 64;
  const RunStats s = run_phold(p, o);
  const Sums t = sum(s);
  EXPECT_EQ(t.primary, s.primary_rollbacks);
  EXPECT_EQ(t.secondary, s.secondary_rollbacks);
  for (const auto& c : s.rollback_causes) {
    EXPECT_EQ(c.type, "ping");
    EXPECT_GT(c.primary + c.secondary, 0u);  // only types that rolled something back
  }
}

// A -> B -> C -> D on their own LPs and workers; a straggler into A cancels the chain: one primary
// and three secondary rollbacks, all of ScriptMsg, which the model leaves unnamed.
TEST(RollbackCauses, CascadeIsOnePrimaryAndThreeSecondaryOfTheUnnamedType) {
  ScriptModel m(5);
  m.init(0, {kSelf, 1.0, 1});
  m.on(1, {{1, 1.0, 2}});
  m.on(2, {{2, 1.0, 3}});
  m.on(3, {{3, 1.0, 4}});
  m.init(4, {0, 0.5, 9});
  Harness h(m, options(Mode::optimistic, 5, 5, 10.0));
  ASSERT_TRUE(h.w(0).step());  // A@1, before the straggler in its inbox
  for (unsigned w = 1; w <= 3; ++w) {
    h.w(w).drain();
    ASSERT_TRUE(h.w(w).step()) << w;
  }
  h.w(0).drain();
  for (unsigned w = 1; w <= 3; ++w) h.w(w).drain();
  h.run_to_end();
  const RunStats s = h.stats();
  ASSERT_EQ(s.primary_rollbacks, 1u);
  ASSERT_EQ(s.secondary_rollbacks, 3u);
  ASSERT_EQ(s.rollback_causes.size(), 1u);
  EXPECT_EQ(s.rollback_causes[0].type, m.message_name(ScriptMsg::kType));
  EXPECT_EQ(s.rollback_causes[0].type, "type 7");
  EXPECT_EQ(s.rollback_causes[0].primary, 1u);
  EXPECT_EQ(s.rollback_causes[0].secondary, 3u);
}

TEST(RollbackCauses, SequentialAndLockstepHaveNone) {
  phold::Params p;
  p.actors = 64;
  EXPECT_TRUE(run_phold(p, options(Mode::sequential)).rollback_causes.empty());
  EXPECT_TRUE(run_phold(p, options(Mode::lockstep, 2, 4)).rollback_causes.empty());
}

TEST(RollbackCauses, StatsJsonListsThem) {
  RunStats s;
  s.rollback_causes = {{"ping", 5, 2}, {"type 9", 0, 1}};
  const auto j = nlohmann::json::parse(uavwarp::stats_json(s));
  EXPECT_EQ(j.at("rollback_causes"),
            nlohmann::json::parse(R"([{"type": "ping", "primary": 5, "secondary": 2},
                                      {"type": "type 9", "primary": 0, "secondary": 1}])"));
  s.rollback_causes.clear();
  EXPECT_EQ(nlohmann::json::parse(uavwarp::stats_json(s)).at("rollback_causes"),
            nlohmann::json::array());
}

// Names come from the model: whatever they hold, the file stays valid JSON and reads back as
// the bytes written (bytes that are not UTF-8 read back as U+FFFD).
TEST(RollbackCauses, StatsJsonEscapesTheNamesItWrites) {
  RunStats s;
  s.model = "odd \"model\" \xc3\xa9";
  const std::string odd = "a\"b\\c\nd\x01\x7f";
  s.rollback_causes = {{odd, 1, 0}, {"bad \xff byte", 0, 1}};
  const std::string text = uavwarp::stats_json(s);
  ASSERT_TRUE(nlohmann::json::accept(text)) << text;
  const auto j = nlohmann::json::parse(text);
  EXPECT_EQ(j.at("model"), s.model);
  EXPECT_EQ(j.at("rollback_causes").at(0).at("type"), odd);
  EXPECT_EQ(j.at("rollback_causes").at(1).at("type"), "bad \xef\xbf\xbd byte");
}

// The UAV model's many message types: every rollback is still attributed, under the model's own
// names (never the kernel's "type N" fallback).
TEST(RollbackCauses, UavTypesAreTheModelsNames) {
  // Two slices of optimism: the automatic window (one slice) would leave nothing to roll back.
  uavwarp::Config c =
      uavtest::small_config({"run.end_time=300.0", "metrics.mnt=1.0", "kernel.window=2.0"});
  RunOptions o = uavwarp::read_run_options(c);
  o.mode = Mode::optimistic;
  o.threads = 2;
  o.lps = 8;
  auto model = uavwarp::models::make_model(c, o);
  c.check_unknown();
  std::set<std::string> names;
  for (uavwarp::MsgType t = 1; t < uavwarp::uav::kMsgKinds; ++t)
    names.insert(model->message_name(t));
  Harness h(*model, o);
  run_skewed(h.cluster, {16, 3});
  ASSERT_FALSE(h.cluster.sh.failure) << *h.cluster.sh.failure;
  const RunStats s = h.stats();
  ASSERT_GT(s.rollbacks, 0u);
  const Sums t = sum(s);
  EXPECT_EQ(t.primary, s.primary_rollbacks);
  EXPECT_EQ(t.secondary, s.secondary_rollbacks);
  EXPECT_GT(s.rollback_causes.size(), 1u);
  for (const auto& rc : s.rollback_causes) EXPECT_EQ(names.count(rc.type), 1u) << rc.type;
}

}  // namespace
}  // namespace uwtest
