// Events as bytes, for a transport between processes (MPI): what a positive or an anti-message
// carries to another rank, and how the receiver turns it back into a pooled Event.
//
// A record is a fixed 48-byte header (the key, the payload's digest, the destination, the
// payload's size and type, the anti-message bit and the GVT round) followed by the payload,
// padded to 8 bytes. Payloads are already bytes (Context::send copies a message into the event),
// so a trivially copyable message travels as it is and a Cereal-saved one as its archive. An
// anti-message travels without payload: its address of the twin is meaningful only in the
// sender's process, and the receiver finds its own copy of the positive by the id the two share,
// (key, destination) (comm/remote_twins.hpp). Every rank runs the same binary on the same kind of
// machine, so the header is in host byte order.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <type_traits>
#include <vector>

#include "uavwarp/event.hpp"

namespace uavwarp::detail::wire {

struct Header {
  Time time;
  std::uint32_t gen;
  ActorId src;
  std::uint64_t seq;
  std::uint64_t digest;
  ActorId dst;
  std::uint32_t size;  // payload bytes that follow (0 for an anti-message)
  MsgType type;
  std::uint8_t flags;  // Event::kAnti or 0: cancellation marks are local to a process
  std::uint8_t reserved;
  std::uint32_t round;
};
static_assert(sizeof(Header) == 48);
static_assert(std::is_trivially_copyable_v<Header>);

constexpr std::size_t padded(std::size_t n) {
  return (n + 7) & ~std::size_t{7};
}

// Bytes one event takes on the wire.
inline std::size_t record_bytes(const Event& e) {
  return sizeof(Header) + ((e.flags_ & Event::kAnti) ? 0 : padded(e.size_));
}

// Appends e's record to out.
inline void append(const Event& e, std::vector<std::byte>& out) {
  const bool anti = (e.flags_ & Event::kAnti) != 0;
  const Header h{e.key_.time,
                 e.key_.gen,
                 e.key_.src,
                 e.key_.seq,
                 e.digest_,
                 e.dst_,
                 anti ? 0u : e.size_,
                 e.type_,
                 static_cast<std::uint8_t>(anti ? Event::kAnti : 0),
                 0,
                 e.round_};
  const std::size_t at = out.size();
  out.resize(at + record_bytes(e));
  std::memcpy(out.data() + at, &h, sizeof h);
  if (!anti && e.size_ != 0) std::memcpy(out.data() + at + sizeof h, e.payload_data(), e.size_);
}

enum class DecodeStatus { ok, truncated };

// Turns every record of `bytes` into an event from allocate(payload_bytes) and hands it to
// deliver(Event*), in order. An anti-message gets room for its twin's address, left null for the
// receiver to fill. Returns truncated (having delivered the whole records before) when the bytes
// end inside a record: a transport that frames its messages never sees that, so it is a fault.
template <class Allocate, class Deliver>
DecodeStatus decode(std::span<const std::byte> bytes, Allocate&& allocate, Deliver&& deliver) {
  std::size_t at = 0;
  while (at < bytes.size()) {
    Header h;
    if (bytes.size() - at < sizeof h) return DecodeStatus::truncated;
    std::memcpy(&h, bytes.data() + at, sizeof h);
    const bool anti = (h.flags & Event::kAnti) != 0;
    const std::size_t body = anti ? 0 : padded(h.size);
    if (bytes.size() - at - sizeof h < body) return DecodeStatus::truncated;
    Event* e = allocate(anti ? sizeof(Event*) : std::size_t{h.size});
    e->key_ = EventKey{h.time, h.gen, h.src, h.seq};
    e->digest_ = h.digest;
    e->dst_ = h.dst;
    e->size_ = anti ? 0 : h.size;  // an anti-message's twin address is not payload
    e->type_ = h.type;
    e->round_ = h.round;
    e->flags_ = anti ? Event::kAnti : 0;
    if (anti) {
      e->set_twin(nullptr);
    } else if (h.size != 0) {
      std::memcpy(e->payload_data(), bytes.data() + at + sizeof h, h.size);
    }
    at += sizeof h + body;
    deliver(e);
  }
  return DecodeStatus::ok;
}

}  // namespace uavwarp::detail::wire
