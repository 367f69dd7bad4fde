// The Context handed to every handler: the current time, sends, the actor's random stream, and
// committed-only output.
#pragma once

#include <cmath>
#include <span>
#include <string>
#include <type_traits>

#include "uavwarp/actor.hpp"
#include "uavwarp/event.hpp"
#include "uavwarp/message.hpp"

namespace uavwarp {

// The executor side of a Context. Each executor implements it; models never see it.
class Engine {
 public:
  virtual Event* allocate(std::size_t payload_bytes) = 0;
  virtual void send(Event* ev, Time delay) = 0;
  virtual void emit(ChannelId channel, std::span<const std::byte> record) = 0;
  // A model error found on the event path: the run stops with this message (if the event that
  // raised it commits) instead of throwing through the kernel.
  virtual void fail(std::string message) = 0;

 protected:
  ~Engine() = default;
};

class Context {
 public:
  Time now() const noexcept { return key_.time; }
  ActorId self() const noexcept { return actor_->id(); }
  ActorId actor_count() const noexcept { return actor_count_; }
  Rng& rng() noexcept { return actor_->rng_; }
  // The key of the event being handled (time, generation, sender, sequence).
  const EventKey& current_key() const noexcept { return key_; }

  // Sends `msg` to `dst`, received at now() + delay (delay >= 0; 0 orders after this event).
  template <Message M>
  void send(ActorId dst, Time delay, const M& msg) {
    const std::uint64_t seq = actor_->send_seq_++;
    if (silent_) return;  // coast-forward: the original execution already sent it
    if (!(delay >= 0.0) || !std::isfinite(delay) || dst >= actor_count_) {
      bad_send(dst, delay, M::kType);
      return;
    }
    Event* e = engine_->allocate(sizeof(M));
    const Time t = key_.time + delay;
    e->key_ = EventKey{t, t == key_.time ? key_.gen + 1 : 0u, actor_->id(), seq};
    e->dst_ = dst;
    e->type_ = M::kType;
    e->size_ = sizeof(M);
    std::memcpy(e->payload_data(), &msg, sizeof(M));
    e->digest_ = message_digest(msg);
    engine_->send(e, delay);
  }

  // Committed-only output: the record reaches the model's on_commit() once this event can no
  // longer be rolled back, in event order; a rolled-back event's records are dropped.
  template <class R>
  void emit(ChannelId channel, const R& record) {
    static_assert(std::is_trivially_copyable_v<R>);
    if (silent_) return;
    engine_->emit(channel, {reinterpret_cast<const std::byte*>(&record), sizeof(R)});
  }
  void emit_bytes(ChannelId channel, std::span<const std::byte> record) {
    if (!silent_) engine_->emit(channel, record);
  }

  // Stops the run with a model error (reported once the event commits).
  void fail(std::string message) {
    if (!silent_) engine_->fail(std::move(message));
  }

  // ---- kernel side ----
  Context(Engine& engine, ActorId actor_count) : engine_(&engine), actor_count_(actor_count) {}
  void bind(ActorBase& actor, const EventKey& key, bool silent = false) noexcept {
    actor_ = &actor;
    key_ = key;
    silent_ = silent;
  }

 private:
  void bad_send(ActorId dst, Time delay, MsgType type);

  Engine* engine_;
  ActorBase* actor_ = nullptr;
  EventKey key_{};
  ActorId actor_count_;
  bool silent_ = false;
};

}  // namespace uavwarp
