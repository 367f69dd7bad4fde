// Real-time pacing (run.realtime): no committed record is delivered before the wall clock reaches
// its time, optimistic execution runs ahead of the clock only within the window, the lag is
// measured, an interrupt does not wait for the clock, and results are those of an unpaced run.
//
// The bounds checked are lower bounds on wall time (the pacer sleeps until a time has come), so
// they hold however loaded the machine is; nothing here asserts that a run is fast.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include "test_support.hpp"
#include "uavwarp/actor.hpp"
#include "uavwarp/context.hpp"

namespace {

using namespace uwtest;

using Clock = std::chrono::steady_clock;

double seconds_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

phold::Params small_phold() {
  phold::Params p;
  p.actors = 64;
  p.lookahead = 0.1;
  return p;
}

struct PacedCase {
  const char* name;
  Mode mode;
  unsigned threads, lps;
  Time checkpoint_every = 0;  // > 0: a run in segments
};

const PacedCase kCases[] = {
    {"sequential", Mode::sequential, 1, 1},
    {"lockstep", Mode::lockstep, 2, 4},
    {"optimistic", Mode::optimistic, 2, 4},
    {"optimistic in segments", Mode::optimistic, 2, 4, 0.5},
};

TEST(Realtime, NoRecordIsDeliveredBeforeTheClockReachesItsTime) {
  constexpr double kFactor = 10.0;  // 2 units of virtual time: 0.2 s of wall time
  constexpr Time kEnd = 2.0;
  const RunStats reference = run_phold(small_phold(), options(Mode::sequential, 1, 1, kEnd));
  for (const PacedCase& c : kCases) {
    SCOPED_TRACE(c.name);
    RunOptions o = options(c.mode, c.threads, c.lps, kEnd);
    o.realtime = kFactor;
    o.checkpoint_every = c.checkpoint_every;
    std::vector<std::pair<Time, Clock::time_point>> delivered;
    o.on_committed_message = [&](const uavwarp::CommittedMessage& m) {
      delivered.emplace_back(m.key.time, Clock::now());
    };
    const Clock::time_point t0 = Clock::now();  // the pacer starts later, inside run()
    const RunStats s = run_phold(small_phold(), o);
    EXPECT_EQ(s.fingerprint, reference.fingerprint);
    EXPECT_EQ(s.events_committed, reference.events_committed);
    ASSERT_EQ(delivered.size(), reference.events_committed);
    std::size_t early = 0;
    Time worst = 0, last = 0;
    for (const auto& [t, at] : delivered) {
      const double ahead = t / kFactor - seconds_between(t0, at);  // > 0: delivered early
      if (ahead > 1e-9) ++early;
      worst = std::max(worst, ahead);
      last = std::max(last, t);
    }
    EXPECT_EQ(early, 0u) << "records delivered before their time, by up to " << worst << " s";
    EXPECT_GT(last, 1.5);  // the run covered most of the paced span
    EXPECT_GE(seconds_between(t0, Clock::now()), last / kFactor);
    EXPECT_EQ(s.realtime, kFactor);
    EXPECT_GE(s.lag_mean, 0.0);
    EXPECT_GE(s.lag_max, s.lag_mean);
  }
}

// An actor that pings a random actor at least the lookahead ahead, and records how far the
// events it runs (rolled back ones included) are ahead of a clock started before the run.
struct ClockPing {
  static constexpr uavwarp::MsgType kType = 1;
  std::uint32_t hop;
};

class ClockModel final : public Model {
 public:
  static constexpr Time kLookahead = 0.25;

  ClockModel(ActorId n, double factor, Clock::time_point t0) : factor_(factor), t0_(t0) {
    for (ActorId a = 0; a < n; ++a) {
      actors_.push_back(std::make_unique<Pinger>(*this));
      ptrs_.push_back(actors_.back().get());
    }
  }
  std::string_view name() const override { return "clock"; }
  std::span<uavwarp::ActorBase* const> actors() override { return ptrs_; }
  Time lookahead() const override { return kLookahead; }
  // The largest (event time - the clock's virtual time) of any event run.
  double max_ahead() const { return max_ahead_.load(); }

 private:
  struct Pinger final : uavwarp::Actor<std::uint64_t> {
    explicit Pinger(ClockModel& m) : model(m) {}
    void init(uavwarp::Context& ctx) override { ctx.send(ctx.self(), kLookahead, ClockPing{0}); }
    void on_event(uavwarp::Context& ctx, const uavwarp::Event& ev) override {
      model.note(ctx.now());
      state += ev.as<ClockPing>().hop;
      const auto dst = static_cast<ActorId>(ctx.rng().below(ctx.actor_count()));
      ctx.send(dst, kLookahead + ctx.rng().exponential(0.5), ClockPing{ev.as<ClockPing>().hop + 1});
    }
    ClockModel& model;
  };

  void note(Time t) {
    const double ahead = t - seconds_between(t0_, Clock::now()) * factor_;
    double seen = max_ahead_.load(std::memory_order_relaxed);
    while (ahead > seen && !max_ahead_.compare_exchange_weak(seen, ahead)) {
    }
  }

  double factor_;
  Clock::time_point t0_;
  std::atomic<double> max_ahead_{-1e300};
  std::vector<std::unique_ptr<Pinger>> actors_;
  std::vector<uavwarp::ActorBase*> ptrs_;
};

TEST(Realtime, OptimisticRunsAheadOfTheClockOnlyWithinTheWindow) {
  constexpr double kFactor = 20.0;
  constexpr Time kEnd = 4.0;
  // window 1.5: the window bounds the lead; 0 (unbounded): the lookahead does.
  for (const double window : {1.5, 0.0}) {
    SCOPED_TRACE(window);
    const double ahead = window > 0 ? window : ClockModel::kLookahead;
    RunOptions o = options(Mode::optimistic, 2, 8, kEnd);
    o.window = window;
    o.realtime = kFactor;
    const Clock::time_point t0 = Clock::now();
    ClockModel paced(64, kFactor, t0);
    const RunStats s = uavwarp::run(paced, o);
    EXPECT_LE(paced.max_ahead(), ahead + 1e-9);
    EXPECT_GT(s.events_committed, 0u);

    // The same run unpaced: it does run ahead of that clock, so the bound above is the pacer's.
    RunOptions u = o;
    u.realtime = 0;
    ClockModel unpaced(64, kFactor, Clock::now());
    const RunStats r = uavwarp::run(unpaced, u);
    EXPECT_GT(unpaced.max_ahead(), ahead + 1.0);
    EXPECT_EQ(r.fingerprint, s.fingerprint);
    EXPECT_EQ(r.realtime, 0.0);
    EXPECT_EQ(r.lag_max, 0.0);
  }
}

TEST(Realtime, TheLagIsMeasuredWhenTheRunFallsBehind) {
  // A million units of virtual time per wall second: no run keeps up, in any mode.
  for (const PacedCase& c : kCases) {
    SCOPED_TRACE(c.name);
    RunOptions o = options(c.mode, c.threads, c.lps, 5.0);
    o.realtime = 1e6;
    o.checkpoint_every = c.checkpoint_every;
    const RunStats s = run_phold(small_phold(), o);
    EXPECT_GT(s.lag_max, 0.0);
    EXPECT_GT(s.lag_mean, 0.0);
    EXPECT_GE(s.lag_max, s.lag_mean);
    const std::string json = uavwarp::stats_json(s);
    EXPECT_NE(json.find("\"realtime\": 1000000.0"), std::string::npos) << json;
    EXPECT_NE(json.find("\"lag_max\": "), std::string::npos) << json;
    EXPECT_NE(json.find("\"lag_mean\": "), std::string::npos) << json;
  }
}

TEST(Realtime, AnInterruptDoesNotWaitForTheClock) {
  // A hundredth of real time: the run to 10 would take 1,000 s; the interrupt ends it at once.
  for (const PacedCase& c : kCases) {
    SCOPED_TRACE(c.name);
    std::atomic<bool> interrupt{false};
    RunOptions o = options(c.mode, c.threads, c.lps, 10.0);
    o.realtime = 0.01;
    o.checkpoint_every = c.checkpoint_every;
    o.interrupt = &interrupt;
    std::jthread signal([&] {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      interrupt.store(true);
    });
    const RunStats s = run_phold(small_phold(), o);
    EXPECT_TRUE(s.interrupted);
    EXPECT_LT(s.gvt_reached, 10.0);
  }
}

}  // namespace
