// Actors: model entities with their own state and event handler.
//
// A model derives from Actor<State>. Everything that changes while the simulation runs must live
// in `state` (the kernel saves and restores it on rollback); other members are configuration fixed
// before the run. A handler touches nothing but its own actor's state and the Context.
#pragma once

#include <cereal/archives/binary.hpp>
#include <cstdint>
#include <type_traits>

#include "uavwarp/event.hpp"
#include "uavwarp/rng.hpp"
#include "uavwarp/state.hpp"

namespace uavwarp {

class Context;

class ActorBase {
 public:
  virtual ~ActorBase() = default;

  // Called once at time 0 before any event, in actor-id order; may send the initial events.
  virtual void init(Context&) {}
  virtual void on_event(Context& ctx, const Event& ev) = 0;

  ActorId id() const noexcept { return id_; }

  // State saving, implemented by Actor<State>.
  virtual void save_state(StateWriter& w) const = 0;
  virtual void restore_state(StateReader& r) = 0;

  // ---- kernel-owned part of the saved state ----
  ActorId id_ = 0;
  LpId lp_ = 0;                 // the LP that holds this actor
  std::uint64_t send_seq_ = 0;  // tie-break key of the next send
  Rng rng_;                     // counter saved with the state
  // Not saved: the optimistic executor's checkpoint epoch in which this actor's state was last
  // saved. Kept here because the handler touches this cache line anyway.
  std::uint64_t saved_epoch_ = ~std::uint64_t{0};
  // A trivially copyable state's place, as an offset from this base, and size (0: saved through
  // the virtual functions): the executor copies such a state itself, with no call and no stream.
  std::uint32_t trivial_offset_ = 0;
  std::uint32_t trivial_bytes_ = 0;
};

template <class State>
class Actor : public ActorBase {
 public:
  static_assert(std::is_default_constructible_v<State>);
  State state{};

  static constexpr bool kTriviallySaved = std::is_trivially_copyable_v<State>;

  Actor() {
    if constexpr (kTriviallySaved && sizeof(State) > 0) {
      trivial_offset_ = static_cast<std::uint32_t>(
          reinterpret_cast<const std::byte*>(&state) -
          reinterpret_cast<const std::byte*>(static_cast<const ActorBase*>(this)));
      trivial_bytes_ = static_cast<std::uint32_t>(sizeof(State));
    }
  }

  void save_state(StateWriter& w) const final {
    if constexpr (kTriviallySaved) {
      w.write(&state, sizeof(State));
    } else {
      cereal::BinaryOutputArchive ar(w.stream());
      ar(state);
    }
  }
  void restore_state(StateReader& r) final {
    if constexpr (kTriviallySaved) {
      r.read(&state, sizeof(State));
    } else {
      cereal::BinaryInputArchive ar(r.stream());
      ar(state);
    }
  }
};

}  // namespace uavwarp
