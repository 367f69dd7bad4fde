// The optimistic executor's invariants stop the run: each test-only fault (fault_hook.hpp) breaks
// one on purpose, and the run must end at once with an internal error naming it, never with a
// result.
#include <gtest/gtest.h>

#include <string>

#include "fault_hook.hpp"
#include "test_support.hpp"

namespace uwtest {
namespace {

using uavwarp::detail::Fault;

// Sets a fault for one scope: the hook is global, and no other test may see it.
struct FaultScope {
  explicit FaultScope(Fault f) { uavwarp::detail::g_test_fault.store(f); }
  ~FaultScope() { uavwarp::detail::g_test_fault.store(Fault::none); }
  FaultScope(const FaultScope&) = delete;
  FaultScope& operator=(const FaultScope&) = delete;
};

phold::Params busy_phold() {
  phold::Params p;
  p.actors = 64;
  p.remote = 0.5;
  p.lookahead = 0.05;
  p.mean = 0.5;
  return p;
}

struct Case {
  const char* name;
  Fault fault;
  const char* says;  // in the message
};

class Invariant : public ::testing::TestWithParam<Case> {};

// Two workers, one run 8 times as often as the other, so stragglers, rollbacks and anti-messages
// happen on every seed; without the fault the same run completes with the sequential result.
TEST_P(Invariant, ABrokenInvariantStopsTheRunAndNamesIt) {
  const Case c = GetParam();
  const auto p = busy_phold();
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const RunOptions o = options(Mode::optimistic, 2, 8, 3000.0, seed);
    {
      FaultScope f(c.fault);
      const HarnessResult r = run_phold_skewed(p, o);
      EXPECT_FALSE(r.finished);
      EXPECT_NE(r.failure.find("kernel invariant broken"), std::string::npos) << r.failure;
      EXPECT_NE(r.failure.find(c.says), std::string::npos) << r.failure;
      EXPECT_NE(r.failure.find("worker "), std::string::npos) << r.failure;
      EXPECT_GT(r.stats.gvt_violations, 0u);
    }
    const RunOptions short_run = options(Mode::optimistic, 2, 8, 60.0, seed);
    const HarnessResult ok = run_phold_skewed(p, short_run);
    EXPECT_TRUE(ok.finished);
    EXPECT_EQ(ok.failure, "");
    EXPECT_GT(ok.stats.rollbacks, 0u) << "the run must roll back for the faults to bite";
    EXPECT_EQ(ok.fingerprint,
              run_phold(p, options(Mode::sequential, 1, 1, 60.0, seed)).fingerprint);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Faults, Invariant,
    ::testing::Values(Case{"gvt_backwards", Fault::gvt_backwards, "GVT went backwards"},
                      Case{"gvt_too_high", Fault::gvt_too_high, "below GVT"},
                      Case{"anti_mismatch", Fault::anti_mismatch,
                           "anti-message that does not match"},
                      Case{"coast_without_checkpoint", Fault::coast_without_checkpoint,
                           "coast-forward without a checkpoint"},
                      Case{"safe_event_rolled_back", Fault::safe_event_rolled_back,
                           "below the safe horizon was rolled back"}),
    [](const auto& info) { return std::string(info.param.name); });

// Through run(), on real threads: InternalError (a RunError, so the CLI exits 3), whatever
// model error or output the run had.
TEST(Invariant, RunThrowsInternalError) {
  FaultScope f(Fault::gvt_backwards);
  try {
    run_phold(busy_phold(), options(Mode::optimistic, 2, 8, 3000.0, 1));
    ADD_FAILURE() << "the run completed";
  } catch (const uavwarp::InternalError& e) {
    EXPECT_NE(std::string(e.what()).find("GVT went backwards"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace uwtest
