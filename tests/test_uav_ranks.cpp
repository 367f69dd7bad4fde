// The UAV model in a run spread over processes: build_only() builds only this process's actors,
// and finish() computes from every process's final_share() (with the committed records, which
// reach rank 0 from every process) exactly what it computes from the actors themselves.
#include <gtest/gtest.h>

#include <cstddef>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "test_uav_support.hpp"
#include "uav/actors/abs.hpp"
#include "uav/actors/broker.hpp"
#include "uav/actors/gcs.hpp"
#include "uav/actors/obstacle.hpp"
#include "uav/actors/sensor.hpp"
#include "uav/actors/target.hpp"
#include "uav/actors/uav.hpp"
#include "uav/output/share.hpp"
#include "uavwarp/state.hpp"

namespace {

using namespace uavtest;

// small.toml with 2 x 2 sensor and 2 x 1 broker cells: several actors of every kind to deal out.
Config split_config() {
  return small_config({"sensor.cells=[2, 2]", "broker.cells=[2, 1]"});
}

std::unique_ptr<UavModel> make_uav(RunOptions& o) {
  Config c = split_config();
  o = read_run_options(c);
  auto made = models::make_model(c, o);
  c.check_unknown();
  auto* uav = dynamic_cast<UavModel*>(made.get());
  if (uav == nullptr) throw std::logic_error("not the UAV model");
  made.release();
  return std::unique_ptr<UavModel>(uav);
}

// Runs a UavModel and keeps a copy of its committed records: what rank 0's model is handed,
// from every process, in a run spread over processes.
struct KeptRecord {
  EventKey key;
  ActorId actor;
  ChannelId channel;
  std::vector<std::byte> bytes;
};

class Recording final : public Model {
 public:
  explicit Recording(UavModel& m) : m_(m) {}
  std::string_view name() const override { return m_.name(); }
  std::span<ActorBase* const> actors() override { return m_.actors(); }
  Time lookahead() const override { return m_.lookahead(); }
  Time optimism_window() const override { return m_.optimism_window(); }
  std::string message_name(MsgType t) const override { return m_.message_name(t); }
  std::vector<LpId> partition(LpId lps) const override { return m_.partition(lps); }
  void on_commit(const OutputRecord& r) override {
    records.push_back({r.key, r.actor, r.channel, {r.bytes.begin(), r.bytes.end()}});
    m_.on_commit(r);
  }
  std::uint64_t finish() override { return m_.finish(); }

  std::vector<KeptRecord> records;

 private:
  UavModel& m_;
};

void replay(UavModel& m, const std::vector<KeptRecord>& records) {
  for (const KeptRecord& r : records) m.on_commit(OutputRecord{r.key, r.actor, r.channel, r.bytes});
}

// Every state `to` has built, copied from the same actor of `from`.
void copy_states(UavModel& from, UavModel& to) {
  const auto src = from.actors();
  const auto dst = to.actors();
  ASSERT_EQ(src.size(), dst.size());
  std::vector<std::byte> buf;
  StateReader in;
  for (std::size_t i = 0; i < dst.size(); ++i) {
    if (dst[i] == nullptr) continue;
    buf.clear();
    StateWriter out(buf);
    src[i]->save_state(out);
    in.reset(buf.data(), buf.size());
    dst[i]->restore_state(in);
    ASSERT_EQ(in.consumed(), buf.size()) << "actor " << i;
  }
}

// Adds something different, per actor and per field, to every counter finish() reads of the
// actors built in `m`, so that a counter the share left out, or an actor counted twice or not at
// all, changes the metrics.
void bump(SendCounters& s, ActorId id) {
  for (std::size_t t = 0; t < s.physical.size(); ++t) {
    s.physical[t] += 3 * id + static_cast<std::uint32_t>(t) + 1;
    s.logical[t] += 5 * id + 2 * static_cast<std::uint32_t>(t) + 1;
  }
  for (std::size_t k = 0; k < s.radio.size(); ++k)
    s.radio[k] += 7 * id + static_cast<std::uint32_t>(k) + 1;
}

template <class A>
void bump_actor(ActorBase* a, ActorId id) {
  if (a == nullptr) return;
  auto* actor = dynamic_cast<A*>(a);
  ASSERT_NE(actor, nullptr) << "actor " << id;
  bump(actor->state.sent, id);
  if constexpr (std::is_same_v<A, UavActor>) {
    actor->state.contacts_dropped += 11 * id + 1;
    actor->state.known.evicted += 13 * id + 2;
    auto& c = actor->state.team.counts;
    const auto k = static_cast<std::uint32_t>(id);
    c.calls += k + 1;
    c.bids += 2 * k + 1;
    c.awards += 3 * k + 1;
    c.declines += 4 * k + 1;
    c.reassignments += 5 * k + 1;
    c.decommits += 6 * k + 1;
    c.secessions += 7 * k + 1;
  }
}

void perturb(UavModel& m) {
  const Layout& l = m.scenario().layout;
  const auto a = m.actors();
  for (std::uint32_t i = 0; i < l.uavs; ++i) bump_actor<UavActor>(a[l.uav(i)], l.uav(i));
  for (std::uint32_t j = 0; j < l.targets; ++j)
    bump_actor<TargetActor>(a[l.target(j)], l.target(j));
  for (std::uint32_t k = 0; k < l.obstacles(); ++k)
    bump_actor<ObstacleActor>(a[l.obstacle(k)], l.obstacle(k));
  bump_actor<GcsActor>(a[l.gcs()], l.gcs());
  bump_actor<AbsActor>(a[l.abs()], l.abs());
  for (std::uint32_t c = 0; c < l.sensor_cells; ++c)
    bump_actor<SensorCellActor>(a[l.sensor(c)], l.sensor(c));
  for (std::uint32_t c = 0; c < l.broker_cells; ++c)
    bump_actor<BrokerCellActor>(a[l.broker(c)], l.broker(c));
}

bool even(ActorId id) {
  return id % 2 == 0;
}
bool odd(ActorId id) {
  return id % 2 == 1;
}

// The two halves of `full`'s actors, built apart (even ids, odd ids) with `full`'s states.
struct Halves {
  std::unique_ptr<UavModel> even, odd;
};
Halves split(UavModel& full, bool perturbed) {
  RunOptions o;
  Halves h{make_uav(o), make_uav(o)};
  h.even->build_only(even);
  h.odd->build_only(odd);
  copy_states(full, *h.even);
  copy_states(full, *h.odd);
  if (perturbed) {
    perturb(*h.even);
    perturb(*h.odd);
  }
  return h;
}

// A model that builds none of the actors, fed the records of a run and the given shares, as
// rank 0 would be, then finished.
std::unique_ptr<UavModel> finish_from_shares(const std::vector<KeptRecord>& records,
                                             const std::vector<std::vector<std::byte>>& shares) {
  RunOptions o;
  auto d = make_uav(o);
  d->build_only([](ActorId) { return false; });
  d->prepare(o);
  for (const auto& s : shares) d->absorb_share(s);
  replay(*d, records);
  d->finish();
  for (ActorBase* a : d->actors()) EXPECT_EQ(a, nullptr);
  return d;
}

void expect_same_metrics(const Metrics& got, const Metrics& want) {
  EXPECT_EQ(metrics_json(got), metrics_json(want));
  EXPECT_EQ(got.kernel_messages_by_type, want.kernel_messages_by_type);
  EXPECT_EQ(got.result_fingerprint, want.result_fingerprint);
}

// One whole run of split_config(), its records kept.
struct FullRun {
  std::unique_ptr<UavModel> model;
  std::vector<KeptRecord> records;
};
FullRun full_run() {
  RunOptions o;
  FullRun r{make_uav(o), {}};
  r.model->prepare(o);
  Recording rec(*r.model);
  run(rec, o);
  r.records = std::move(rec.records);
  return r;
}

std::uint64_t total(const Counts& c) {
  std::uint64_t n = 0;
  for (const auto& [name, k] : c) n += k;
  return n;
}

// A built actor (nullptr: not built here) is of kind A.
template <class A>
void expect_kind(ActorBase* a, ActorId id) {
  if (a != nullptr) {
    EXPECT_NE(dynamic_cast<A*>(a), nullptr) << "actor " << id;
  }
}

TEST(UavRanks, ActorCountIsKnownBeforeAnyActorIsBuilt) {
  RunOptions o;
  auto m = make_uav(o);
  const Layout& l = m->scenario().layout;
  EXPECT_EQ(m->actor_count(), l.actors());
  EXPECT_EQ(l.sensor_cells, 4u);
  EXPECT_EQ(l.broker_cells, 2u);
  // The spatial partition needs the scenario only.
  EXPECT_EQ(m->partition(3).size(), l.actors());
  // Without build_only, every actor.
  const auto a = m->actors();
  ASSERT_EQ(a.size(), l.actors());
  for (ActorBase* p : a) EXPECT_NE(p, nullptr);
  EXPECT_THROW(m->build_only(even), std::logic_error);  // too late: built
}

TEST(UavRanks, BuildOnlyBuildsTheLocalActorsAndLeavesNullForTheOthers) {
  RunOptions o;
  auto m = make_uav(o);
  const Layout& l = m->scenario().layout;
  auto local = [](ActorId id) { return id % 3 == 1; };
  m->build_only(local);
  EXPECT_EQ(m->actor_count(), l.actors());
  const auto a = m->actors();
  ASSERT_EQ(a.size(), l.actors());
  for (ActorId id = 0; id < a.size(); ++id) EXPECT_EQ(a[id] != nullptr, local(id)) << id;
  EXPECT_EQ(m->actors().data(), a.data());  // built once
  // The ids and kinds of the full model.
  for (std::uint32_t i = 0; i < l.uavs; ++i) {
    expect_kind<UavActor>(a[l.uav(i)], l.uav(i));
    if (auto* u = dynamic_cast<UavActor*>(a[l.uav(i)])) {
      EXPECT_EQ(u->index(), i);
    }
  }
  for (std::uint32_t j = 0; j < l.targets; ++j)
    expect_kind<TargetActor>(a[l.target(j)], l.target(j));
  for (std::uint32_t k = 0; k < l.obstacles(); ++k)
    expect_kind<ObstacleActor>(a[l.obstacle(k)], l.obstacle(k));
  expect_kind<GcsActor>(a[l.gcs()], l.gcs());
  expect_kind<AbsActor>(a[l.abs()], l.abs());
  for (std::uint32_t c = 0; c < l.sensor_cells; ++c)
    expect_kind<SensorCellActor>(a[l.sensor(c)], l.sensor(c));
  for (std::uint32_t c = 0; c < l.broker_cells; ++c)
    expect_kind<BrokerCellActor>(a[l.broker(c)], l.broker(c));
  EXPECT_THROW(m->build_only(local), std::logic_error);  // at most once
}

TEST(UavRanks, TheSharesOfTwoHalvesGiveTheMetricsOfTheWholeRun) {
  FullRun a = full_run();
  const Metrics& want = a.model->metrics();
  ASSERT_GT(total(want.messages_by_type), 0u);
  ASSERT_GT(total(want.radio_messages_by_kind), 0u);

  Halves h = split(*a.model, false);
  // The totals of the halves add up to the whole model's.
  ActorTotals sum = ActorTotals::from_bytes(h.even->final_share());
  sum.add(ActorTotals::from_bytes(h.odd->final_share()));
  EXPECT_EQ(sum, ActorTotals::from_bytes(a.model->final_share()));

  // Rank 0 (holding no actor here) finishes from both shares, in rank order.
  auto d = finish_from_shares(a.records, {h.even->final_share(), h.odd->final_share()});
  expect_same_metrics(d->metrics(), want);
}

TEST(UavRanks, EveryCounterTheMetricsReadTravelsInTheShare) {
  FullRun a = full_run();
  // The truth: a model that has every actor, with states changed in every counter finish()
  // reads, finished by walking its actors.
  RunOptions o;
  auto e = make_uav(o);
  copy_states(*a.model, *e);
  perturb(*e);
  e->prepare(o);
  replay(*e, a.records);
  e->finish();
  const Metrics& want = e->metrics();
  // The changes show in the metrics (else this test could not fail).
  EXPECT_NE(want.contacts_dropped, a.model->metrics().contacts_dropped);
  EXPECT_NE(want.knowledge_evicted, a.model->metrics().knowledge_evicted);
  EXPECT_NE(want.messages_by_type, a.model->metrics().messages_by_type);
  EXPECT_NE(want.radio_messages_by_kind, a.model->metrics().radio_messages_by_kind);
  EXPECT_NE(want.kernel_messages_by_type, a.model->metrics().kernel_messages_by_type);
  EXPECT_NE(want.contract_net, a.model->metrics().contract_net);

  // The same changes, made in two halves built apart, reach rank 0 through their shares.
  Halves h = split(*a.model, true);
  auto d = finish_from_shares(a.records, {h.odd->final_share(), h.even->final_share()});
  expect_same_metrics(d->metrics(), want);
  EXPECT_EQ(d->metrics().contacts_dropped, want.contacts_dropped);
  EXPECT_EQ(d->metrics().knowledge_evicted, want.knowledge_evicted);
}

TEST(UavRanks, FinishRefusesSharesThatDoNotCoverEveryActorOnce) {
  FullRun a = full_run();
  Halves h = split(*a.model, false);
  EXPECT_THROW(finish_from_shares(a.records, {h.even->final_share()}), RunError);
  EXPECT_THROW(finish_from_shares(a.records, {h.even->final_share(), h.even->final_share()}),
               RunError);
  // Nothing absorbed, and not every actor built here: no metrics from half the counters.
  RunOptions o;
  auto m = make_uav(o);
  m->build_only(even);
  m->prepare(o);
  replay(*m, a.records);
  EXPECT_THROW(m->finish(), RunError);
  // Bytes the model did not write.
  std::vector<std::byte> bad = h.odd->final_share();
  bad.pop_back();
  EXPECT_THROW(m->absorb_share(bad), RunError);
  bad = h.odd->final_share();
  bad[0] ^= std::byte{1};
  EXPECT_THROW(m->absorb_share(bad), RunError);
}

}  // namespace
