// check_determinism (uavwarp/check.hpp), the model author's check: it must find a planted bug, a
// counter kept outside the actor's state, and name the actor that keeps it; and pass a correct
// model, with rollbacks proven to have happened.
#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "phold/phold.hpp"
#include "uavwarp/actor.hpp"
#include "uavwarp/check.hpp"
#include "uavwarp/context.hpp"

namespace {

using uavwarp::ActorBase;
using uavwarp::ActorId;
using uavwarp::Context;
using uavwarp::Event;

struct Hop {
  static constexpr uavwarp::MsgType kType = 1;
  std::uint64_t tag;
};
struct HopState {
  std::uint64_t received = 0;
};

// Actors pass hops around at random. One actor, `culprit`, stamps what it sends with a counter
// kept in the actor object instead of its state: a rolled-back and re-run event sees the counter
// already advanced, so the re-sent hop carries another tag than in the sequential run.
class HopActor final : public uavwarp::Actor<HopState> {
 public:
  HopActor(ActorId n, bool leaky) : n_(n), leaky_(leaky) {}
  void init(Context& ctx) override {
    ctx.send(ctx.self(), 0.1 + ctx.rng().exponential(1.0), Hop{0});
  }
  void on_event(Context& ctx, const Event& ev) override {
    ++state.received;
    const std::uint64_t tag = leaky_ ? ++outside_state_ : ev.as<Hop>().tag + 1;
    ctx.send(static_cast<ActorId>(ctx.rng().below(n_)), 0.1 + ctx.rng().exponential(1.0), Hop{tag});
  }

 private:
  ActorId n_;
  bool leaky_;
  std::uint64_t outside_state_ = 0;  // the bug: not in `state`, so rollback does not restore it
};

class HopModel final : public uavwarp::Model {
 public:
  HopModel(ActorId n, std::optional<ActorId> culprit) {
    for (ActorId i = 0; i < n; ++i) {
      owned_.push_back(std::make_unique<HopActor>(n, culprit && *culprit == i));
      ptrs_.push_back(owned_.back().get());
    }
  }
  std::string_view name() const override { return "hop"; }
  std::span<ActorBase* const> actors() override { return ptrs_; }
  uavwarp::Time lookahead() const override { return 0.1; }
  std::string message_name(uavwarp::MsgType t) const override {
    return t == Hop::kType ? "hop" : Model::message_name(t);
  }

 private:
  std::vector<std::unique_ptr<ActorBase>> owned_;
  std::vector<ActorBase*> ptrs_;
};

uavwarp::RunOptions options(std::uint64_t seed) {
  uavwarp::RunOptions o;
  o.seed = seed;
  o.end_time = 200.0;
  return o;
}

TEST(CheckDeterminism, FindsACounterOutsideTheStateAndNamesItsActor) {
  int caught = 0;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    SCOPED_TRACE(seed);
    const ActorId culprit = static_cast<ActorId>(seed * 5 % 64);
    const auto report = uavwarp::check_determinism(
        [&] { return std::make_unique<HopModel>(64, culprit); }, options(seed));
    if (report.rollbacks == 0) continue;  // nothing re-ran: this schedule could not show it
    ASSERT_FALSE(report.passed()) << report.describe();
    ASSERT_TRUE(report.first.has_value()) << report.describe();
    EXPECT_EQ(report.first->message.key.src, culprit) << report.describe();
    EXPECT_EQ(report.first->type_name, "hop");
    EXPECT_NE(report.describe().find("actor " + std::to_string(culprit) + "'s handler"),
              std::string::npos)
        << report.describe();
    ++caught;
    if (caught == 1) RecordProperty("report", report.describe());
  }
  RecordProperty("caught", caught);
  EXPECT_GT(caught, 0) << "no seed rolled back: the check was never exercised";
}

TEST(CheckDeterminism, PassesCorrectModelsWithRollbacks) {
  std::uint64_t rollbacks = 0;
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    SCOPED_TRACE(seed);
    const auto hop = uavwarp::check_determinism(
        [] { return std::make_unique<HopModel>(64, std::nullopt); }, options(seed));
    EXPECT_TRUE(hop.passed()) << hop.describe();
    EXPECT_GT(hop.messages, 1000u);
    rollbacks += hop.rollbacks;
    uavwarp::phold::Params p;
    p.actors = 256;
    auto o = options(seed);
    o.end_time = 50.0;
    const auto phold = uavwarp::check_determinism(
        [&] { return std::make_unique<uavwarp::phold::PholdModel>(p); }, o);
    EXPECT_TRUE(phold.passed()) << phold.describe();
    rollbacks += phold.rollbacks;
  }
  EXPECT_GT(rollbacks, 0u);
}

}  // namespace
