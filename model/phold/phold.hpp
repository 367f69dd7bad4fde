// PHOLD, the standard synthetic benchmark of parallel discrete-event simulation.
//
// Each actor starts with `start_events` events. On each event it does `work` units of busy
// floating-point work, then sends one new event: with probability `remote` to a uniformly chosen
// actor, otherwise to itself, at now + lookahead + Exp(mean). `state_bytes` pads the state to
// study state-saving cost. With `trace`, every event emits a committed-only output record
// (written to phold-trace.csv in the output directory).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "uavwarp/actor.hpp"
#include "uavwarp/config.hpp"
#include "uavwarp/model.hpp"
#include "uavwarp/output.hpp"

namespace uavwarp::phold {

struct Params {
  std::uint32_t actors = 16384;
  std::uint32_t start_events = 1;
  double remote = 0.25;
  double lookahead = 0.1;
  double mean = 0.9;
  std::uint32_t work = 0;
  std::uint32_t state_bytes = 0;
  bool trace = false;
};

Params read_params(Config& config);

struct Ping {
  static constexpr MsgType kType = 1;
  std::uint64_t hops;  // how many events led to this one
};

// The record emitted per event when tracing.
struct TraceRecord {
  std::uint64_t hops;
  ActorId next;  // where the event this one caused went
  std::uint32_t pad = 0;
};

class PholdModel final : public Model {
 public:
  explicit PholdModel(const Params& p);
  ~PholdModel() override;

  std::string_view name() const override { return "phold"; }
  std::span<ActorBase* const> actors() override;
  std::size_t actor_count() const override { return params_.actors; }
  void build_only(const std::function<bool(ActorId)>& local) override;
  bool relocatable() const override { return true; }
  void rebuild_only(const std::function<bool(ActorId)>& local) override;
  std::vector<std::byte> final_share() const override;
  void absorb_share(std::span<const std::byte> share) override;
  Time lookahead() const override { return params_.lookahead; }
  std::string message_name(MsgType t) const override;
  void open_outputs(const std::string& out_dir) override;
  void on_commit(const OutputRecord& r) override;
  std::uint64_t finish() override;
  void interrupted(Time) override { trace_.close(); }
  // Its only commit-side state is the trace's size.
  bool resumable() const override { return true; }
  std::vector<std::byte> checkpoint_outputs() override;
  void resume_outputs(const std::string& out_dir, std::span<const std::byte> saved) override;

  const Params& params() const { return params_; }
  // Sum over actors of events received (a check on the final state).
  std::uint64_t total_received() const;

 private:
  void build(const std::function<bool(ActorId)>& local);

  Params params_;
  std::vector<std::unique_ptr<ActorBase>> owned_;  // the actors built here
  std::vector<ActorBase*> ptrs_;                   // by id; null where another process runs it
  bool built_ = false;
  // Across processes, at rank 0: every actor's final state from the shares, by id.
  struct Final {
    std::uint64_t received = 0;
    double acc = 0;
    std::vector<std::uint8_t> pad;
  };
  std::vector<Final> finals_;
  bool absorbed_ = false;
  OutputStream trace_;
};

}  // namespace uavwarp::phold
