// Events: what travels between actors, and the total order the kernel executes them in.
#pragma once

#include <cassert>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <new>
#include <span>

namespace uavwarp {

using Time = double;              // virtual time
using ActorId = std::uint32_t;    // stable actor address, 0..actors-1
using LpId = std::uint32_t;       // logical process (rollback unit)
using MsgType = std::uint16_t;    // model-defined message type tag
using ChannelId = std::uint16_t;  // model-defined output channel (committed-only output)

inline constexpr std::size_t kPayloadAlign = 16;

// The total order on events. Ties on time are broken by keys that depend only on the sender's
// own history, never on arrival order, thread or LP placement:
//   gen  - 0 when the event is later than its cause, cause.gen + 1 when it has the same time,
//          so an event never orders before the event that caused it (zero-delay chains);
//   src  - the sending actor;
//   seq  - the sender's send counter (part of the sender's saved state).
// (src, seq) is unique on any one execution path, so the order is total.
struct EventKey {
  Time time = 0.0;
  std::uint32_t gen = 0;
  ActorId src = 0;
  std::uint64_t seq = 0;

  friend bool operator==(const EventKey&, const EventKey&) = default;
  friend bool operator<(const EventKey& a, const EventKey& b) noexcept {
    if (a.time != b.time) return a.time < b.time;
    if (a.gen != b.gen) return a.gen < b.gen;
    if (a.src != b.src) return a.src < b.src;
    return a.seq < b.seq;
  }
  friend bool operator>(const EventKey& a, const EventKey& b) noexcept { return b < a; }
  friend bool operator<=(const EventKey& a, const EventKey& b) noexcept { return !(b < a); }
  friend bool operator>=(const EventKey& a, const EventKey& b) noexcept { return !(a < b); }
};

// An event lives in pooled storage: this header followed by the payload bytes. Models read it
// through the accessors; the fields below them belong to the kernel.
struct Event {
  const EventKey& key() const noexcept { return key_; }
  Time time() const noexcept { return key_.time; }
  ActorId src() const noexcept { return key_.src; }
  ActorId dst() const noexcept { return dst_; }
  MsgType type() const noexcept { return type_; }
  std::span<const std::byte> payload() const noexcept { return {payload_data(), size_}; }

  template <class M>
  bool is() const noexcept {
    return type_ == M::kType;
  }
  template <class M>
  const M& as() const noexcept {
    assert(type_ == M::kType && size_ == sizeof(M));
    return *std::launder(reinterpret_cast<const M*>(payload_data()));
  }

  // ---- kernel fields ----
  // 48 bytes, so that an event with up to 16 bytes of payload (PHOLD's, an anti-message) fills
  // one 64-byte block: one cache line to move between cores, half the memory of a 128-byte one.
  // kTwinned: a positive from another process that its receiver's table of ids still holds
  // (comm/remote_twins.hpp).
  enum Flags : std::uint8_t { kAnti = 1, kCancelled = 2, kTwinned = 4 };

  EventKey key_;
  std::uint64_t digest_ = 0;  // digest of the payload, taken at send (fingerprint input)
  ActorId dst_ = 0;
  std::uint32_t size_ = 0;  // payload bytes
  MsgType type_ = 0;
  std::uint8_t flags_ = 0;
  std::uint8_t size_class_ = 0;  // owned by the EventPool
  std::uint32_t round_ = 0;      // GVT colour: the round in which it was sent

  // An anti-message carries no model payload: its positive twin's address (optimistic mode,
  // shared memory) sits where the payload would.
  Event* twin() const noexcept {
    Event* t;
    std::memcpy(&t, payload_data(), sizeof t);
    return t;
  }
  void set_twin(Event* t) noexcept { std::memcpy(payload_data(), &t, sizeof t); }

  std::byte* payload_data() noexcept { return reinterpret_cast<std::byte*>(this + 1); }
  const std::byte* payload_data() const noexcept {
    return reinterpret_cast<const std::byte*>(this + 1);
  }
};
static_assert(sizeof(Event) % kPayloadAlign == 0, "payload must start aligned");
static_assert(sizeof(Event) == 48, "an event with a small payload fits one cache line");

}  // namespace uavwarp
