// A regional cell: what a Sensor Simulator cell and an Active Broker cell share. The area is split
// into a grid of cells (grid.hpp); objects register with the cells around them every slice, and
// half a slice after the registrations of slice t arrive (at t + 1.5) the cell flushes: it acts on
// what it gathered, sends its results one slice later, and schedules its next flush. Mission
// complete stops the flushes. What a cell gathers and what its flush does is the cell kind's:
//
//   struct Kind {
//     using State = ...;                      // saved state: with `stopped` and `sent`
//     static constexpr const char* kName;     // "sensor", "broker" (error messages)
//     Kind(const Scenario&, std::uint32_t cell);
//     bool take(const Event&, State&);        // a message to gather; false: not one of its kind
//     void flush(Context&, State&);           // act on what was gathered, then forget it
//   };
#pragma once

#include <cstdint>
#include <string>

#include "uav/common/counters.hpp"
#include "uav/common/messages.hpp"
#include "uav/scenario/scenario.hpp"
#include "uavwarp/actor.hpp"
#include "uavwarp/context.hpp"

namespace uavwarp::uav {

// A flush's sends: counted in the cell's state, one slice later, as every message of the model.
class CellSender {
 public:
  CellSender(Context& ctx, const Scenario& sc, SendCounters& sent)
      : ctx_(ctx), sc_(sc), sent_(sent) {}
  template <Message M>
  void send(ActorId to, const M& m) {
    counted_send(ctx_, sent_, to, sc_.dt(), m);
  }
  Context& context() { return ctx_; }
  const Scenario& scenario() const { return sc_; }

 private:
  Context& ctx_;
  const Scenario& sc_;
  SendCounters& sent_;
};

template <class Kind>
class RegionalCellActor final : public Actor<typename Kind::State> {
 public:
  RegionalCellActor(const Scenario& sc, std::uint32_t cell)
      : sc_(sc), cell_(cell), kind_(sc, cell) {}

  void init(Context& ctx) override {
    counted_send(ctx, this->state.sent, ctx.self(), 1.5 * sc_.dt(), Flush{});
  }

  void on_event(Context& ctx, const Event& ev) override {
    switch (ev.type()) {
      case kFlushMsg:
        if (this->state.stopped) return;
        kind_.flush(ctx, this->state);
        counted_send(ctx, this->state.sent, ctx.self(), sc_.dt(), Flush{});
        return;
      case kMissionCompleteMsg:
        this->state.stopped = true;
        return;
      default:
        if (!kind_.take(ev, this->state))
          ctx.fail(std::string(Kind::kName) + " cell " + std::to_string(cell_) +
                   ": unexpected message type " + std::to_string(ev.type()));
    }
  }

 private:
  const Scenario& sc_;
  std::uint32_t cell_;
  Kind kind_;  // its scratch buffers: nothing in them outlives a flush
};

}  // namespace uavwarp::uav
